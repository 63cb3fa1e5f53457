//! The sparse factorizations of wide banded matrices
//! (`src/numerics/sparse.rs`: inertia counts, Cholesky and indefinite
//! factors) against dense algebra (nalgebra's symmetric eigendecomposition
//! and LU), on a textbook matrix: the 5-point Laplacian of a grid; and a
//! band on a wide mesh against the same band with every factor banded.

mod common;
use pellicle::numerics::banded::SymBanded;
use pellicle::numerics::sparse::{count_below, Cholesky, Indefinite, Kind};

/// The half-bandwidth from which every factorization is sparse.
fn wide() -> usize {
    [Kind::Inertia, Kind::Cholesky, Kind::Indefinite]
        .map(Kind::from)
        .into_iter()
        .fold(0, usize::max)
}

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

/// On a grid as wide as [`wide`] the count (by the sparse factor)
/// is the number of eigenvalues below `θ` of the dense symmetric
/// eigendecomposition, with `b` the identity and with a diagonal `b`,
/// at shifts between eigenvalues.
#[test]
fn the_sparse_count_is_the_dense_spectrum_s_below_the_shift() {
    let a = grid(3, wide() + 4);
    assert!(a.kd() >= wide());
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

/// A vector that is no eigenvector of anything here.
fn rhs(n: usize) -> Vec<f64> {
    (0..n).map(|i| (i as f64 * 1.3).sin() + 0.1).collect()
}

/// The largest relative difference between `x` and `y`, by `y`'s largest
/// entry.
fn relative_difference(x: &[f64], y: &[f64]) -> f64 {
    let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    x.iter()
        .zip(y)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
        / scale
}

/// The diagonal matrix with entries `1 + ½ cos(0.3 i)`, half-bandwidth 0.
fn diagonal(n: usize) -> SymBanded {
    let mut b = SymBanded::zeros(n, 0);
    for i in 0..n {
        b.add(i, i, 1.0 + 0.5 * (i as f64 * 0.3).cos());
    }
    b
}

/// `a + s b` as a dense matrix.
fn dense_sum(a: &SymBanded, s: f64, b: &SymBanded) -> nalgebra::DMatrix<f64> {
    a.to_dense() + b.to_dense() * s
}

/// On a grid as wide as [`wide`] the Cholesky factor (sparse: the type
/// itself, and `SymBanded::cholesky` and its shifted form, which use it)
/// solves as nalgebra's dense LU does, its quadratic form `xᵀA⁻¹x` is the
/// dense one, and a matrix with a negative eigenvalue has no factor (and
/// solves to NaN).
#[test]
fn the_sparse_cholesky_solves_as_dense_algebra_and_refuses_the_indefinite() {
    let a = grid(3, wide() + 4);
    let n = a.n();
    let b = diagonal(n);
    let x = rhs(n);
    for s in [0.0, 0.7] {
        let exact = dense_sum(&a, s, &b)
            .lu()
            .solve(&nalgebra::DVector::from_vec(x.clone()));
        let exact: Vec<f64> = exact.expect("nonsingular").iter().copied().collect();
        let mut direct = Cholesky::default();
        let rows = |j: usize| (a.upper_row(j), b.upper_row(j));
        assert_eq!(direct.factor(n, &rows, s), Some(true));
        let mut y = x.clone();
        direct.solve_in_place(&mut y);
        assert!(relative_difference(&y, &exact) < 1e-12, "s = {s}");
        let banded = a.cholesky_shifted(s, &b).expect("positive definite");
        let y = banded.solve(&x);
        assert!(relative_difference(&y, &exact) < 1e-12, "s = {s}");
        let form: f64 = x.iter().zip(&exact).map(|(p, q)| p * q).sum();
        assert!(
            (banded.inverse_form(&x) - form).abs() < 1e-12 * form,
            "s = {s}"
        );
    }
    // shifted just past its least eigenvalue, positive definite; short of
    // it, not
    let least = a.to_dense().symmetric_eigenvalues().min();
    let lifted = |s: f64| a.cholesky_shifted(s, &diagonal_identity(n));
    assert!(lifted(-least + 1e-3).is_some());
    assert!(lifted(-least - 1e-3).is_none());
    let mut direct = Cholesky::default();
    let identity = diagonal_identity(n);
    let rows = |j: usize| (a.upper_row(j), identity.upper_row(j));
    assert_eq!(direct.factor(n, &rows, -least - 1e-3), Some(false));
    // a factor that failed solves to NaN, never to a number
    let mut y = x.clone();
    direct.solve_in_place(&mut y);
    assert!(y.iter().all(|v| v.is_nan()));
}

/// The identity, half-bandwidth 0.
fn diagonal_identity(n: usize) -> SymBanded {
    let mut b = SymBanded::zeros(n, 0);
    b.add_diagonal(1.0);
    b
}

/// On a grid as wide as [`wide`], shifted into the middle of its spectrum
/// and next to an eigenvalue (as inverse iteration shifts it), the
/// indefinite factor (the type itself, and `SymBanded::lu`, which uses it)
/// solves as nalgebra's dense LU does, to the condition number's share.
#[test]
fn the_sparse_indefinite_factor_solves_as_dense_algebra() {
    let a = grid(3, wide() + 4);
    let n = a.n();
    let mut lambda: Vec<f64> = a
        .to_dense()
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .collect();
    lambda.sort_by(f64::total_cmp);
    let x = rhs(n);
    let identity = diagonal_identity(n);
    for (theta, tol) in [
        (0.5 * (lambda[n / 2] + lambda[n / 2 + 1]), 1e-11),
        (lambda[n / 3] + 1e-7, 1e-5),
    ] {
        let mut shifted = a.clone();
        shifted.add_scaled(-theta, &identity);
        let dense = shifted.to_dense();
        let exact = dense
            .clone()
            .lu()
            .solve(&nalgebra::DVector::from_vec(x.clone()));
        let exact: Vec<f64> = exact.expect("nonsingular").iter().copied().collect();
        let mut direct = Indefinite::default();
        assert_eq!(direct.factor(n, &|j| shifted.upper_row(j)), Some(true));
        let mut y = x.clone();
        direct.solve_in_place(&mut y);
        assert!(relative_difference(&y, &exact) < tol, "θ = {theta}");
        let y = shifted.lu().expect("nonsingular").solve(&x);
        assert!(relative_difference(&y, &exact) < tol, "θ = {theta}");
        // the backward error ‖Ay − x‖∞ / (‖A‖∞ ‖y‖∞) is rounding's, whatever
        // the conditioning
        let r = shifted.mul_vec(&y);
        let norm = dense
            .row_iter()
            .map(|row| row.abs().sum())
            .fold(0.0, f64::max);
        let y_max = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let x_max = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let backward = relative_difference(&r, &x) * x_max / (norm * y_max);
        assert!(backward < 1e-15, "θ = {theta}: backward error {backward:e}");
    }
}

/// Runs `pellicle neb scene --no-estimate -o out`, every factor banded
/// where `banded` (`PELLICLE_BANDED`), and returns the file.
fn neb(scene: &std::path::Path, out: &std::path::Path, banded: bool) -> hdf5::File {
    let mut c = common::bin();
    c.arg("neb")
        .arg(scene)
        .arg("--no-estimate")
        .arg("-o")
        .arg(out);
    if banded {
        c.env("PELLICLE_BANDED", "1");
    } else {
        c.env_remove("PELLICLE_BANDED");
    }
    common::success_stdout(&c.output().unwrap());
    hdf5::File::open(out).unwrap()
}

/// The turned twins on a mesh wide enough for sparse factors (n = 8,
/// n_u = 24: half-bandwidth 287): the band with the sparse factors is the
/// band with the banded ones (`PELLICLE_BANDED`), an independent
/// factorization of every matrix: the same iterations, the images' energies
/// and the barrier to 1e-10 relative, the saddle's order and its lowest
/// eigenvalues (the spectrum slicing's) to 1e-8.
#[test]
fn a_wide_band_with_sparse_factors_is_the_band_with_banded_ones() {
    let dir = common::tmpdir("sparse-band");
    let scene = dir.join("turned.toml");
    std::fs::write(&scene, common::turned_scene(Some(0.02), 8, 24)).unwrap();
    let sparse = neb(&scene, &dir.join("sparse.h5"), false);
    let banded = neb(&scene, &dir.join("banded.h5"), true);
    let count =
        |g: &hdf5::Location, name: &str| g.attr(name).unwrap().read_scalar::<u64>().unwrap();
    assert_eq!(count(&sparse.group("around").unwrap(), "n_u"), 24);
    assert_eq!(count(&sparse, "iterations"), count(&banded, "iterations"));
    let close = |x: &[f64], y: &[f64], tol: f64, what: &str| {
        assert_eq!(x.len(), y.len(), "{what}");
        for (a, b) in x.iter().zip(y) {
            assert!((a - b).abs() <= tol * b.abs(), "{what}: {a} against {b}");
        }
    };
    let data = |f: &hdf5::File, name: &str| f.dataset(name).unwrap().read_raw::<f64>().unwrap();
    let attr =
        |f: &hdf5::File, name: &str| vec![f.attr(name).unwrap().read_scalar::<f64>().unwrap()];
    close(
        &data(&sparse, "images/energy"),
        &data(&banded, "images/energy"),
        1e-10,
        "energies",
    );
    close(
        &attr(&sparse, "forward_barrier"),
        &attr(&banded, "forward_barrier"),
        1e-10,
        "barrier",
    );
    let (s, b) = (
        sparse.group("saddle").unwrap(),
        banded.group("saddle").unwrap(),
    );
    assert_eq!(count(&s, "negative_eigenvalues"), 1);
    assert_eq!(count(&b, "negative_eigenvalues"), 1);
    let lowest = |g: &hdf5::Group| g.dataset("eigenvalues").unwrap().read_raw::<f64>().unwrap();
    close(&lowest(&s), &lowest(&b), 1e-8, "the saddle's eigenvalues");
}
