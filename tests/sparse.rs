//! The inertia counts of wide banded pencils by the sparse `LDLᵀ`
//! (`src/numerics/sparse.rs`) against a dense symmetric eigendecomposition
//! (nalgebra's), on a textbook matrix: the 5-point Laplacian of a grid.

use pellicle::numerics::banded::SymBanded;
use pellicle::numerics::sparse::{count_below, WIDE};

/// The 5-point Laplacian of a `rows × cols` grid numbered along its
/// rows, with a random-looking diagonal: half-bandwidth `cols`, nearly
/// all of its band zero.
fn grid(rows: usize, cols: usize) -> SymBanded {
    let n = rows * cols;
    let mut a = SymBanded::zeros(n, cols);
    for i in 0..n {
        a.add(i, i, 4.0 + (i as f64 * 0.7).sin());
        if (i + 1) % cols != 0 {
            a.add(i, i + 1, -1.0);
        }
        if i + cols < n {
            a.add(i, i + cols, -1.0);
        }
    }
    a
}

/// On a grid as wide as [`WIDE`] the count (by the sparse factor)
/// is the number of eigenvalues below `θ` of the dense symmetric
/// eigendecomposition, with `b` the identity and with a diagonal `b`,
/// at shifts between eigenvalues.
#[test]
fn the_sparse_count_is_the_dense_spectrum_s_below_the_shift() {
    let a = grid(3, WIDE + 4);
    assert!(a.kd() >= WIDE);
    let n = a.n();
    let (mut identity, mut diagonal) = (SymBanded::zeros(n, 0), SymBanded::zeros(n, 0));
    for i in 0..n {
        identity.add(i, i, 1.0);
        diagonal.add(i, i, 1.0 + 0.5 * (i as f64 * 0.3).cos());
    }
    for b in [&identity, &diagonal] {
        // a − θ b's spectrum by b^{-1/2} a b^{-1/2}
        let scale: Vec<f64> = (0..n).map(|i| 1.0 / b.get(i, i).sqrt()).collect();
        let dense = a.to_dense();
        let sym = nalgebra::DMatrix::from_fn(n, n, |i, j| dense[(i, j)] * scale[i] * scale[j]);
        let mut lambda: Vec<f64> = sym.symmetric_eigenvalues().iter().copied().collect();
        lambda.sort_by(f64::total_cmp);
        for k in [0, 1, 7, n / 3, n / 2, n - 2] {
            let theta = 0.5 * (lambda[k] + lambda[k + 1]);
            let rows = |j: usize| (a.upper_row(j), b.upper_row(j));
            assert_eq!(count_below(n, &rows, theta), Some(k + 1), "θ = {theta}");
            assert_eq!(a.count_below(b, theta), Some(k + 1), "θ = {theta}");
        }
    }
}
