//! The few lowest eigenpairs of a banded symmetric pencil `H v = λ M v` (`M`
//! positive definite) whose `H − σM` is positive definite for a shift `σ`
//! just below zero, by block Lanczos on the shift-inverted operator
//! `(H − σM)⁻¹ M`: one Cholesky factorization, then a banded solve per basis
//! vector, where spectrum slicing ([`crate::numerics::slicing`]) factors the
//! pencil dozens of times.
//!
//! - **Shift.** `σ = −resolution`: the factorization exists iff every
//!   eigenvalue is above `σ` (none negative beyond the caller's resolution).
//!   Otherwise `None`, and the caller slices.
//! - **Basis.** Blocks of [`BLOCK`] vectors (a block of two holds the exact
//!   pairs of a mode `m ≥ 1` of an axisymmetric state), each new block the
//!   operator applied to the previous one, M-orthogonalized against every
//!   basis vector twice (classical Gram–Schmidt, repeated: full
//!   reorthogonalization); a vector that vanishes there is dropped.
//! - **Ritz pairs.** After each block, Rayleigh–Ritz of `H` on the basis (the
//!   basis is M-orthonormal, so the projected pencil is `(QᵀHQ, I)`, solved
//!   by a dense symmetric eigensolver); it stops when the `k` lowest Ritz
//!   pairs have relative residuals `‖Hv − ρMv‖ / (‖Mv‖ (|ρ| + resolution))`
//!   at most [`RESIDUAL`] (or at the rounding floor of `H v`, [`FLOOR`]),
//!   or gives up (`None`) at [`MAX_BASIS`] vectors.
//! - **Certificate.** Ritz values bound the eigenvalues of their rank from
//!   above, but a start block without a component along an eigenvector never
//!   finds it. So one inertia count at `θ = ρ_k + margin` must equal the
//!   number of Ritz values below `θ`: then no eigenvalue was missed. `None`
//!   where it does not.

use crate::numerics::banded::{BandCholesky, SymBanded};
use crate::numerics::slicing::{ritz_residual, start_vector, Mode};
use crate::numerics::vector::dot;
use nalgebra::{DMatrix, SymmetricEigen};

/// Vectors per block.
pub const BLOCK: usize = 2;

/// The relative residual every returned pair meets. A Ritz value errs by
/// about the square of its vector's residual over the gap to the next
/// eigenvalue (the pencil is symmetric), so the eigenvalues are good to
/// about 1e-12 relative where the vectors are to 1e-6; the callers report
/// eigenvalues (`tests` hold them to 1e-12 against closed forms and to 1e-10
/// against spectrum slicing). At 1e-9 the default scene's lowest four of mode
/// 1 take 1.5 times as long (criterion group `stability check`, n = 16).
pub const RESIDUAL: f64 = 1e-6;

/// The rounding floor of a residual, in units of `ε ‖|H| |v|‖ / ‖Mv‖` (the
/// rounding error of `H v` in its terms' own size): on a fine mesh `H v` of
/// a smooth `v` cancels terms far larger than itself, so no residual falls
/// below a few of these, and a pair there is as converged as its arithmetic
/// allows.
const FLOOR: f64 = 64.0;

/// The most basis vectors before giving up.
pub const MAX_BASIS: usize = 120;

/// The margin above the `k`-th Ritz value at which the certificate counts,
/// relative to `|ρ_k| + resolution`.
const MARGIN: f64 = 1e-6;

/// The `k` lowest eigenpairs of `H v = λ M v`, ascending, M-orthonormal, with
/// multiplicity; `None` where `H + resolution·M` is not positive definite
/// (an eigenvalue at or below `−resolution`), where the residuals do not
/// fall below [`RESIDUAL`] within [`MAX_BASIS`] vectors, or where the
/// inertia count finds an eigenvalue the basis missed.
pub fn lowest_modes(h: &SymBanded, m: &SymBanded, k: usize, resolution: f64) -> Option<Vec<Mode>> {
    let n = h.n();
    let start: Vec<Vec<f64>> = (0..BLOCK.min(n))
        .map(|b| start_vector(n, b).collect())
        .collect();
    lowest_modes_from(h, m, k, resolution, start)
}

/// [`lowest_modes`] from the start block `start` (its vectors of length
/// `n`, at least one).
pub fn lowest_modes_from(
    h: &SymBanded,
    m: &SymBanded,
    k: usize,
    resolution: f64,
    start: Vec<Vec<f64>>,
) -> Option<Vec<Mode>> {
    let n = h.n();
    let k = k.min(n);
    if k == 0 {
        return Some(vec![]);
    }
    let factor = h.cholesky_shifted(resolution, m)?;
    let mut basis = Basis::default();
    let mut block = start;
    // Rayleigh–Ritz from 2k + 4 vectors on, then each time the basis has
    // grown by a quarter (its cost, cubic in the basis, stays a fraction of
    // the last one's)
    let mut next_check = 2 * k + 4;
    loop {
        let mut grown = vec![];
        for v in block {
            if let Some(j) = basis.push(h, m, v) {
                grown.push(j);
            }
        }
        if grown.is_empty() {
            // an invariant subspace: its Ritz pairs are exact
            return basis.finish(h, m, k, resolution, true);
        }
        if basis.len() >= next_check || basis.len() >= n {
            if let Some(modes) = basis.finish(h, m, k, resolution, basis.len() >= n) {
                return Some(modes);
            }
            next_check = basis.len() + basis.len().div_ceil(4).max(BLOCK);
        }
        if basis.len() >= MAX_BASIS.min(n) {
            return None;
        }
        block = grown
            .iter()
            .map(|&j| apply(&factor, m, &basis.q[j]))
            .collect();
    }
}

/// `(H − σM)⁻¹ M v` by the factor of `H − σM`.
fn apply(factor: &BandCholesky, m: &SymBanded, v: &[f64]) -> Vec<f64> {
    let mut w = m.mul_vec(v);
    factor.solve_in_place(&mut w);
    w
}

/// An M-orthonormal basis `q`, with `H q` and `M q` of each vector.
#[derive(Default)]
struct Basis {
    q: Vec<Vec<f64>>,
    hq: Vec<Vec<f64>>,
    mq: Vec<Vec<f64>>,
    /// `qᵢᵀ H qⱼ` for `j ≤ i` (row `i` of the lower triangle).
    projected: Vec<Vec<f64>>,
}

impl Basis {
    fn len(&self) -> usize {
        self.q.len()
    }

    /// Appends `v` M-orthogonalized against the basis (twice) and
    /// M-normalized, and returns its index; `None` (nothing appended) where
    /// it vanishes to rounding there or is not finite.
    fn push(&mut self, h: &SymBanded, m: &SymBanded, mut v: Vec<f64>) -> Option<usize> {
        let before = norm_m(m, &v)?;
        for _ in 0..2 {
            let coefficients: Vec<f64> = self.mq.iter().map(|mq| dot(mq, &v)).collect();
            for (c, q) in coefficients.iter().zip(&self.q) {
                for (x, y) in v.iter_mut().zip(q) {
                    *x -= c * y;
                }
            }
        }
        let after = norm_m(m, &v)?;
        if after.is_nan() || after <= 1e-10 * before {
            return None;
        }
        v.iter_mut().for_each(|x| *x /= after);
        let hv = h.mul_vec(&v);
        let mut row: Vec<f64> = self.q.iter().map(|q| dot(q, &hv)).collect();
        row.push(dot(&v, &hv));
        self.projected.push(row);
        self.hq.push(hv);
        self.mq.push(m.mul_vec(&v));
        self.q.push(v);
        Some(self.q.len() - 1)
    }

    /// The `k` lowest Ritz pairs, if each meets [`RESIDUAL`] or its rounding
    /// floor ([`FLOOR`]) and the inertia
    /// count at the margin above the `k`-th agrees (`complete`: the basis
    /// spans an invariant subspace or everything, so residuals are at
    /// rounding, which is then not required to meet [`RESIDUAL`]).
    fn finish(
        &self,
        h: &SymBanded,
        m: &SymBanded,
        k: usize,
        resolution: f64,
        complete: bool,
    ) -> Option<Vec<Mode>> {
        let s = self.len();
        if s < k {
            return None;
        }
        let p = &self.projected;
        let projected = DMatrix::from_fn(s, s, |i, j| if j <= i { p[i][j] } else { p[j][i] });
        let eigen = SymmetricEigen::new(projected);
        let mut order: Vec<usize> = (0..s).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
        let mut modes = Vec::with_capacity(k);
        for &i in &order[..k] {
            let y = eigen.eigenvectors.column(i);
            let combine = |vectors: &[Vec<f64>]| -> Vec<f64> {
                let mut out = vec![0.0; h.n()];
                for (c, v) in y.iter().zip(vectors) {
                    for (o, x) in out.iter_mut().zip(v) {
                        *o += c * x;
                    }
                }
                out
            };
            let (v, hv, mv) = (combine(&self.q), combine(&self.hq), combine(&self.mq));
            let rho = dot(&v, &hv) / dot(&v, &mv);
            let residual = ritz_residual(&hv, &mv, rho, resolution);
            // the rounding floor, relative as the residual is
            let floor =
                FLOOR * f64::EPSILON * h.abs_mul_vec(&v).iter().map(|x| x * x).sum::<f64>().sqrt()
                    / (dot(&mv, &mv).sqrt() * (rho.abs() + resolution));
            let bound = RESIDUAL.max(floor);
            if !(residual.is_finite() && (complete || residual <= bound)) {
                return None;
            }
            let scale = dot(&v, &mv).sqrt();
            modes.push(Mode {
                lambda: rho,
                v: v.iter().map(|x| x / scale).collect(),
            });
        }
        modes.sort_by(|a, b| a.lambda.total_cmp(&b.lambda));
        let top = modes[k - 1].lambda;
        let theta = top + MARGIN * (top.abs() + resolution);
        let ritz_below = order
            .iter()
            .filter(|&&i| eigen.eigenvalues[i] < theta)
            .count();
        (h.count_below(m, theta)? == ritz_below).then_some(modes)
    }
}

/// `‖v‖_M`, or `None` where it is not finite.
fn norm_m(m: &SymBanded, v: &[f64]) -> Option<f64> {
    let norm = m.bilinear(v, v).max(0.0).sqrt();
    norm.is_finite().then_some(norm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::slicing;
    use std::f64::consts::PI;

    /// The linear finite elements of `−u'' = λ u` on `(0, 1)` with `u = 0` at
    /// both ends, `n` interior nodes: `H = tridiag(−1, 2, −1)/h`, `M =
    /// tridiag(1, 4, 1) h/6`, each of its eigenvalues `copies` times (the
    /// copies interleaved, half-bandwidth `copies`).
    fn elements(n: usize, copies: usize) -> (SymBanded, SymBanded) {
        let h = 1.0 / (n + 1) as f64;
        let size = n * copies;
        let (mut a, mut m) = (
            SymBanded::zeros(size, copies),
            SymBanded::zeros(size, copies),
        );
        for i in 0..n {
            for c in 0..copies {
                let p = i * copies + c;
                a.add(p, p, 2.0 / h);
                m.add(p, p, 4.0 * h / 6.0);
                if i + 1 < n {
                    a.add(p, p + copies, -1.0 / h);
                    m.add(p, p + copies, h / 6.0);
                }
            }
        }
        (a, m)
    }

    /// The closed form of [`elements`]: `λ_j = (6/h²)(1 − cos jπh)/(2 + cos jπh)`.
    fn closed_form(n: usize, j: usize) -> f64 {
        let h = 1.0 / (n + 1) as f64;
        let x = j as f64 * PI * h;
        // 1 − cos x as 2 sin²(x/2): no cancellation on a fine mesh
        6.0 / (h * h) * 2.0 * (0.5 * x).sin().powi(2) / (2.0 + x.cos())
    }

    /// The biharmonic of finite differences, `H = L²/h³` with `L =
    /// tridiag(−1, 2, −1)` and `u = u'' = 0` at both ends, `M = h I`, on `n`
    /// interior nodes: the eigenvalues `(2 sin(jπh/2))⁴ / h⁴`, `h = 1/(n+1)`
    /// (the sines are `L`'s eigenvectors).
    fn biharmonic(n: usize) -> (SymBanded, SymBanded, impl Fn(usize) -> f64) {
        let h = 1.0 / (n + 1) as f64;
        let (mut a, mut m) = (SymBanded::zeros(n, 2), SymBanded::zeros(n, 2));
        for i in 0..n {
            let ends = usize::from(i == 0) + usize::from(i == n - 1);
            a.add(i, i, (6.0 - ends as f64) / h.powi(3));
            if i + 1 < n {
                a.add(i, i + 1, -4.0 / h.powi(3));
            }
            if i + 2 < n {
                a.add(i, i + 2, 1.0 / h.powi(3));
            }
            m.add(i, i, h);
        }
        let exact = move |j: usize| (2.0 * (0.5 * j as f64 * PI * h).sin()).powi(4) / h.powi(4);
        (a, m, exact)
    }

    /// On the biharmonic of 500 nodes `H v` of the smooth lowest mode
    /// cancels terms of size `16/h⁴ ≈ 1e12` against an eigenvalue of 97, and
    /// its residual stays above [`RESIDUAL`]: the pair at the rounding floor
    /// is accepted, and both eigenvalues equal the closed form and spectrum
    /// slicing's to 1e-6 relative (the entries' own rounding moves the
    /// lowest by 3e-7).
    #[test]
    fn a_fine_mesh_is_answered_at_the_rounding_floor() {
        let (h, m, exact) = biharmonic(500);
        let resolution = slicing::resolution(&h, &m);
        let modes = lowest_modes(&h, &m, 2, resolution).expect("the floor's pairs");
        let sliced = slicing::lowest_modes(&h, &m, 2, resolution).unwrap();
        let mut floored = 0;
        for (i, (mode, other)) in modes.iter().zip(&sliced).enumerate() {
            let e = exact(i + 1);
            for reference in [e, other.lambda] {
                assert!(
                    (mode.lambda - reference).abs() <= 1e-6 * e,
                    "{}: {} vs {reference}",
                    i + 1,
                    mode.lambda
                );
            }
            let (hv, mv) = (h.mul_vec(&mode.v), m.mul_vec(&mode.v));
            if ritz_residual(&hv, &mv, mode.lambda, resolution) > RESIDUAL {
                floored += 1;
            }
        }
        assert!(floored > 0, "no pair needed the floor");
    }

    /// The lowest eigenpairs of the elements on 200 nodes equal the closed
    /// form to 1e-12 relative, M-orthonormal, each with its residual; with
    /// every eigenvalue doubled (the pairs of a mode `m ≥ 1`) each comes twice.
    #[test]
    fn the_elements_have_their_closed_form_spectrum_with_multiplicity() {
        for copies in [1, 2] {
            let (h, m) = elements(200, copies);
            let resolution = slicing::resolution(&h, &m);
            let modes = lowest_modes(&h, &m, 6, resolution).unwrap();
            assert_eq!(modes.len(), 6);
            for (i, mode) in modes.iter().enumerate() {
                let exact = closed_form(200, i / copies + 1);
                assert!(
                    (mode.lambda - exact).abs() <= 1e-12 * exact,
                    "{copies}: {} vs {exact}",
                    mode.lambda
                );
                let (hv, mv) = (h.mul_vec(&mode.v), m.mul_vec(&mode.v));
                let r = ritz_residual(&hv, &mv, mode.lambda, resolution);
                assert!(r <= RESIDUAL, "relative residual {r:e}");
                for (j, other) in modes.iter().enumerate() {
                    let g = m.bilinear(&mode.v, &other.v);
                    let expected = if i == j { 1.0 } else { 0.0 };
                    assert!((g - expected).abs() < 1e-10, "{i} {j}: {g}");
                }
            }
        }
    }

    /// On random banded pencils the lowest eigenvalues equal spectrum
    /// slicing's to 1e-10 relative.
    #[test]
    fn random_pencils_agree_with_spectrum_slicing() {
        let mut state = 7_u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for (n, kd) in [(40, 3), (90, 7), (150, 12)] {
            let (mut h, mut m) = (SymBanded::zeros(n, kd), SymBanded::zeros(n, kd));
            for i in 0..n {
                h.add(i, i, 4.0 * kd as f64 + next());
                m.add(i, i, 2.0 * kd as f64 + 1.0);
                for d in 1..=kd.min(n - 1 - i) {
                    h.add(i, i + d, next());
                    m.add(i, i + d, 0.5 * next());
                }
            }
            let resolution = slicing::resolution(&h, &m);
            let mine = lowest_modes(&h, &m, 5, resolution).unwrap();
            let sliced = slicing::lowest_modes(&h, &m, 5, resolution).unwrap();
            for (a, b) in mine.iter().zip(&sliced) {
                assert!(
                    (a.lambda - b.lambda).abs() <= 1e-10 * b.lambda.abs(),
                    "n = {n}: {} vs {}",
                    a.lambda,
                    b.lambda
                );
            }
        }
    }

    /// A start block without a component along the lowest eigenvector never
    /// finds it: the inertia count says so and the answer is `None`, not a
    /// spectrum without its lowest value. The same pencil from a generic
    /// start is answered.
    #[test]
    fn a_missed_eigenvalue_is_caught_by_the_inertia_count() {
        let n = 30;
        let mut h = SymBanded::zeros(n, 1);
        let mut m = SymBanded::zeros(n, 1);
        for i in 0..n {
            h.add(i, i, 1.0 + i as f64);
            m.add(i, i, 1.0);
        }
        let resolution = slicing::resolution(&h, &m);
        let blind: Vec<Vec<f64>> = (0..2)
            .map(|b| {
                (0..n)
                    .map(|i| {
                        if i == 0 {
                            0.0
                        } else {
                            1.0 + (i * (b + 1)) as f64
                        }
                    })
                    .collect()
            })
            .collect();
        assert!(lowest_modes_from(&h, &m, 3, resolution, blind).is_none());
        let modes = lowest_modes(&h, &m, 3, resolution).unwrap();
        let values: Vec<f64> = modes.iter().map(|m| m.lambda).collect();
        for (v, e) in values.iter().zip([1.0, 2.0, 3.0]) {
            assert!((v - e).abs() < 1e-12, "{values:?}");
        }
    }

    /// A pencil with a negative eigenvalue is not factored at the shift: `None`.
    #[test]
    fn an_unstable_pencil_is_left_to_slicing() {
        let (mut h, m) = elements(50, 1);
        h.add(0, 0, -1e4);
        let resolution = slicing::resolution(&h, &m);
        assert!(slicing::lowest_modes(&h, &m, 1, resolution).unwrap()[0].lambda < 0.0);
        assert!(lowest_modes(&h, &m, 3, resolution).is_none());
    }
}
