//! The saddle check: the Hessian at the climbing image must have exactly one
//! negative eigenvalue; its eigenvector (in the band's metric) is the unstable mode.
//! Where the continuum has a continuous symmetry (a flat direction `t` of the
//! energy at the image, which the discretization pins to a small eigenvalue
//! of either sign), the eigenvalues are counted on the states orthogonal to
//! `t` ([`negative_off`]).

use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use crate::numerics::vector::dot;

/// What the Hessian says about a band's highest image.
#[derive(Clone, Debug)]
pub struct Saddle {
    pub image: usize,
    pub energy: f64,
    /// Euclidean norm of the energy gradient there.
    pub gradient_norm: f64,
    /// The [`LOWEST`] lowest eigenvalues of `H v = λ M v` (all, if the dimension is
    /// smaller), ascending (their signs are those of `H`'s).
    pub eigenvalues: Vec<f64>,
    /// How many eigenvalues are negative (of all, by inertia; on the states
    /// `M`-orthogonal to the symmetry's direction where the check was given
    /// one, [`analyse_off`]).
    pub negative: usize,
    /// Negative eigenvalues along that direction, not counted in `negative`
    /// (0 or 1; 0 where no direction was given).
    pub along_symmetry: usize,
    /// The eigenvector of the lowest eigenvalue, unit in the metric.
    pub unstable_mode: Vec<f64>,
}

impl Saddle {
    /// Whether the image is a first-order saddle: exactly one negative eigenvalue.
    pub fn is_first_order(&self) -> bool {
        self.negative == 1
    }
}

/// How many of the lowest eigenvalues a [`Saddle`] keeps.
pub const LOWEST: usize = 8;

/// The generalized eigenproblem `H v = λ M v` at `x`, from banded factorizations
/// alone: the number of negative eigenvalues from the inertia of `LDLᵀ` of `H`
/// (Sylvester), the [`LOWEST`] lowest eigenpairs by spectrum slicing
/// ([`crate::numerics::slicing::lowest_modes`]), `O(dim · kd²)` per factorization.
pub fn analyse<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    x: &[f64],
    image: usize,
) -> Option<Saddle> {
    analyse_off(landscape, metric, x, image, None)
}

/// [`analyse`], the negative eigenvalues counted on the states `M`-orthogonal
/// to `symmetry` where given ([`negative_off`]: a flat direction of the
/// continuum's energy at `x`, such as the generator of a rotation), the one
/// along it, if negative, in [`Saddle::along_symmetry`] (all counted where
/// that count cannot be made). The eigenvalues and the unstable mode are
/// those of the whole space.
pub fn analyse_off<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    x: &[f64],
    image: usize,
    symmetry: Option<&[f64]>,
) -> Option<Saddle> {
    let (energy, g, h) = landscape.hessian(x)?;
    if !h.is_finite() {
        return None;
    }
    let n = x.len();
    let m = metric.banded(n);
    let all = h.count_below(&m, 0.0)?;
    // where the count off the symmetry cannot be made, the whole space's
    let negative = symmetry
        .and_then(|t| negative_off(&h, &m, t, all))
        .unwrap_or(all);
    let resolution = crate::numerics::slicing::resolution(&h, &m);
    let modes = crate::numerics::slicing::lowest_modes(&h, &m, LOWEST, resolution)?;
    let eigenvalues: Vec<f64> = modes.iter().map(|mode| mode.lambda).collect();
    let mut mode = modes.first()?.v.clone();
    // A sign convention: the largest component positive.
    let big = mode
        .iter()
        .cloned()
        .fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
    mode.iter_mut().for_each(|x| *x *= big.signum());
    Some(Saddle {
        image,
        energy,
        gradient_norm: g.iter().map(|x| x * x).sum::<f64>().sqrt(),
        negative,
        along_symmetry: all - negative,
        eigenvalues,
        unstable_mode: mode,
    })
}

/// How many eigenvalues of `H v = λ M v` are negative on the states `v`
/// `M`-orthogonal to `t` (`tᵀ M v = 0`), given `negative`, the count of all
/// (the inertia of `H`), by one banded solve and no projection (Haynsworth):
/// the bordered matrix `K = [[H, Mt], [(Mt)ᵀ, 0]]` has the restriction's
/// negative eigenvalues and one more, and `In(K) = In(H) + In(−s)` with `s =
/// (Mt)ᵀ H⁻¹ (Mt)`, so the restriction has `negative − 1` where `s < 0` (a
/// negative direction along `t`) and `negative` where `s > 0`. `None` where
/// `H` is singular to the solve, or `s` is zero or not finite.
pub fn negative_off(h: &SymBanded, m: &SymBanded, t: &[f64], negative: usize) -> Option<usize> {
    let b = m.mul_vec(t);
    let s = dot(&b, &h.lu()?.solve(&b));
    if !s.is_finite() || s == 0.0 {
        return None;
    }
    if s < 0.0 {
        negative.checked_sub(1)
    } else {
        Some(negative)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// A pseudo-random number in `[-1, 1)` (a fixed linear congruential
    /// sequence).
    fn next(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// A random symmetric banded matrix of dimension `n`, half-bandwidth
    /// `kd`, its diagonal `diagonal(i)` plus noise.
    fn banded(n: usize, kd: usize, s: &mut u64, diagonal: impl Fn(usize) -> f64) -> SymBanded {
        let mut a = SymBanded::zeros(n, kd);
        for i in 0..n {
            a.add(i, i, diagonal(i));
            for j in i + 1..(i + kd + 1).min(n) {
                a.add(i, j, 0.3 * next(s));
            }
        }
        a
    }

    /// The negative eigenvalues of `H v = λ M v` on the `M`-orthogonal
    /// complement of `t`, counted densely: an orthonormal basis `Q` of the
    /// vectors orthogonal to `M t` (a Householder reflector's last columns),
    /// then the inertia of `QᵀHQ` (Sylvester: `QᵀMQ` is positive definite).
    fn dense_count(h: &SymBanded, m: &SymBanded, t: &[f64]) -> usize {
        let n = t.len();
        let c = DVector::from_vec(m.mul_vec(t));
        let mut w = c.clone();
        w[0] -= c.norm();
        let w = w.normalize();
        let reflector = DMatrix::identity(n, n) - 2.0 * &w * w.transpose();
        let q = reflector.columns(1, n - 1).into_owned();
        let restricted = q.transpose() * h.to_dense() * &q;
        restricted
            .symmetric_eigen()
            .eigenvalues
            .iter()
            .filter(|&&l| l < 0.0)
            .count()
    }

    /// The count by one solve (Haynsworth) equals the dense count on the
    /// projected problem for random indefinite Hessians, metrics and
    /// directions, and for a direction near an eigenvector of a small
    /// eigenvalue of either sign (a pinned symmetry): there the count drops
    /// by one exactly where that eigenvalue is negative.
    #[test]
    fn the_count_off_a_direction_is_that_of_the_projected_problem() {
        let mut s = 7;
        let (n, kd) = (14, 3);
        let mut dropped = [0, 0];
        for trial in 0..40 {
            let shift = [0.0, 0.6, 1.2, 2.0][trial % 4];
            let h = banded(n, kd, &mut s, |i| 1.0 + i as f64 * 0.2 - 2.0 * shift);
            let m = banded(n, 1, &mut s, |_| 2.0);
            let t: Vec<f64> = (0..n).map(|_| next(&mut s)).collect();
            let all = h.count_below(&m, 0.0).unwrap();
            let off = negative_off(&h, &m, &t, all).unwrap();
            assert_eq!(off, dense_count(&h, &m, &t), "trial {trial}");
            assert!(off == all || off + 1 == all, "{off} of {all}");
            dropped[all - off] += 1;
        }
        // both cases met: a negative direction along t, and none
        assert!(dropped[0] > 0 && dropped[1] > 0, "{dropped:?}");
        // a diagonal Hessian with eigenvalues −63, ±1e-7 and positive ones, M
        // = I, t the small one's eigenvector slightly perturbed
        for small in [-1.3e-7, 8.1e-9] {
            let mut h = SymBanded::zeros(n, kd);
            let m = banded(n, 0, &mut s, |_| 1.0);
            for i in 0..n {
                h.add(
                    i,
                    i,
                    [-63.0, small].get(i).copied().unwrap_or(i as f64 * 10.0),
                );
            }
            let mut t = vec![0.0; n];
            t[1] = 1.0;
            t.iter_mut().for_each(|x| *x += 1e-3 * next(&mut s));
            let all = h.count_below(&m, 0.0).unwrap();
            let off = negative_off(&h, &m, &t, all).unwrap();
            assert_eq!(off, 1, "λ = {small}: {off} of {all}");
            assert_eq!(off, dense_count(&h, &m, &t));
        }
    }
}
