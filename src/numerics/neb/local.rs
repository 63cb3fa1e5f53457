//! An image's local quadratic model `E(x + d) ≈ E + g·d + ½ dᵀH d` in banded
//! storage, and the steps the band takes from it. Every operation is a banded
//! product or a banded Cholesky solve, `O(dim · kd²)`: no dense matrix is formed.
//!
//! The exact Hessian `H` may be indefinite. Its positive definite modification
//! `P = H + σM` (the least shift `σ ≥ 0` that leaves every eigenvalue of
//! `P v = λ M v` at least the margin, see [`SymBanded::positive_definite_shift`])
//! serves as the preconditioner of a conjugate-gradient solve on the exact `H`, and
//! its inverse iteration finds the lowest mode.

use crate::numerics::banded::{BandCholesky, SymBanded};
use crate::numerics::vector::dot;

/// The second-order part of one image's local model: its exact Hessian, the band
/// metric `M` (a copy: it is small) and the factor of `P = H + σM`. The gradient is given to each use.
pub struct LocalModel {
    pub h: SymBanded,
    m: SymBanded,
    /// The shift `σ` of the positive definite modification (energy per squared
    /// metric length; 0 where `H` is positive definite with the margin).
    pub sigma: f64,
    p: BandCholesky,
}

/// How a constrained Newton solve ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solve {
    /// Conjugate-gradient iterations.
    pub iterations: usize,
    /// Whether `H` showed negative curvature on the constraint's complement (the
    /// step is then the last iterate before it, or the preconditioned gradient).
    pub negative_curvature: bool,
}

impl LocalModel {
    /// The model with Hessian `h` in the metric `m`, with the positive definite
    /// modification's `margin` (> 0); `None` if `h` has non-finite entries.
    pub fn new(h: SymBanded, m: &SymBanded, margin: f64) -> Option<Self> {
        if !h.is_finite() {
            return None;
        }
        let (sigma, p) = h.positive_definite_shift(m, margin)?;
        let m = m.clone();
        Some(LocalModel { h, m, sigma, p })
    }

    /// `P⁻¹ c` for a covector `c`.
    pub fn solve(&self, c: &[f64]) -> Vec<f64> {
        self.p.solve(c)
    }

    /// `‖a‖_M`.
    pub fn norm(&self, a: &[f64]) -> f64 {
        dot(a, &self.m.mul_vec(a)).max(0.0).sqrt()
    }

    /// The lowest mode of `H v = λ M v` by `iterations` steps of inverse iteration
    /// with `P` from `start`: the unit (in `M`) vector `v` and its Rayleigh quotient
    /// `λ = vᵀH v`. Each step shrinks the other modes by `(λ₁ + σ)/(λⱼ + σ)`, which is
    /// small where `σ` was needed (`λ₁ + σ` is then about the margin).
    pub fn lowest_mode(&self, start: &[f64], iterations: usize) -> (Vec<f64>, f64) {
        let mut v = start.to_vec();
        let n = self.norm(&v);
        v.iter_mut().for_each(|x| *x /= n);
        for _ in 0..iterations {
            v = self.solve(&self.m.mul_vec(&v));
            let n = self.norm(&v);
            v.iter_mut().for_each(|x| *x /= n);
        }
        let lambda = dot(&v, &self.h.mul_vec(&v));
        (v, lambda)
    }

    /// The step `d = a e + z` that moves by `a` along the unit (in `M`) direction `e`
    /// and minimizes the model with gradient `grad` and Hessian `H + stiffness·M`
    /// over the rest
    /// (`eᵀM z = 0`): Newton's step on the complement of `e`. `z` comes from
    /// conjugate gradients on the exact model, preconditioned by `P` restricted to
    /// the complement (Gould, Hribar & Nocedal, SIAM J. Sci. Comput. 23, 1376,
    /// 2001), stopped when the preconditioned residual `‖r‖_{P⁻¹}` has fallen by
    /// `min(rtol, √‖r₀‖)` (with `rtol < 1` an inexact Newton step, superlinear near
    /// the solution), at 100 iterations, or at negative curvature.
    pub fn constrained_newton(
        &self,
        grad: &[f64],
        e: &[f64],
        a: f64,
        stiffness: f64,
        rtol: f64,
    ) -> (Vec<f64>, Solve) {
        let n = e.len();
        let me = self.m.mul_vec(e);
        let w = self.solve(&me);
        let emw = dot(&me, &w);
        let hess = |x: &[f64]| {
            let mut y = self.h.mul_vec(x);
            if stiffness > 0.0 {
                let mx = self.m.mul_vec(x);
                y.iter_mut().zip(&mx).for_each(|(a, b)| *a += stiffness * b);
            }
            y
        };
        // The preconditioned residual: argmin over eᵀM y = 0 of ½yᵀPy − r·y.
        let project = |r: &[f64]| {
            let mut y = self.solve(r);
            let c = dot(&me, &y) / emw;
            y.iter_mut().zip(&w).for_each(|(a, b)| *a -= c * b);
            y
        };
        let he = hess(e);
        let mut r: Vec<f64> = grad.iter().zip(&he).map(|(g, h)| -(g + a * h)).collect();
        let mut z = vec![0.0; n];
        let mut y = project(&r);
        let mut ry = dot(&r, &y);
        let mut solve = Solve {
            iterations: 0,
            negative_curvature: false,
        };
        if ry > 0.0 {
            let target = ry.sqrt() * ry.sqrt().sqrt().min(rtol);
            let mut p = y.clone();
            for it in 0..100 {
                let hp = hess(&p);
                let curvature = dot(&p, &hp);
                solve.iterations = it + 1;
                if curvature <= 0.0 {
                    solve.negative_curvature = true;
                    if it == 0 {
                        z = y;
                    }
                    break;
                }
                let alpha = ry / curvature;
                z.iter_mut().zip(&p).for_each(|(a, b)| *a += alpha * b);
                r.iter_mut().zip(&hp).for_each(|(a, b)| *a -= alpha * b);
                y = project(&r);
                let next = dot(&r, &y);
                if next.max(0.0).sqrt() <= target {
                    break;
                }
                let beta = next / ry;
                p.iter_mut().zip(&y).for_each(|(a, b)| *a = b + beta * *a);
                ry = next;
            }
        }
        let d = z.iter().zip(e).map(|(zi, ei)| zi + a * ei).collect();
        (d, solve)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: usize = 6;

    /// A tridiagonal SPD metric and a pentadiagonal symmetric `H` with one negative
    /// eigenvalue (its first diagonal entry lowered).
    fn matrices() -> (SymBanded, SymBanded) {
        let (mut m, mut h) = (SymBanded::zeros(N, 1), SymBanded::zeros(N, 2));
        for i in 0..N {
            m.add(i, i, 2.0 + 0.1 * i as f64);
            h.add(i, i, 5.0 + i as f64);
            if i + 1 < N {
                m.add(i, i + 1, 0.4);
                h.add(i, i + 1, -1.0);
            }
            if i + 2 < N {
                h.add(i, i + 2, 0.3);
            }
        }
        h.add(0, 0, -12.0);
        (m, h)
    }

    /// The dense generalized eigenpairs of `H v = λ M v`, ascending, `VᵀMV = I`.
    fn eigen(h: &SymBanded, m: &SymBanded) -> (Vec<f64>, nalgebra::DMatrix<f64>) {
        let li = m.to_dense().cholesky().unwrap().l().try_inverse().unwrap();
        let a = &li * h.to_dense() * li.transpose();
        let e = ((&a + a.transpose()) * 0.5).symmetric_eigen();
        let mut order: Vec<usize> = (0..N).collect();
        order.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
        let v = li.transpose() * e.eigenvectors.select_columns(&order);
        (order.iter().map(|&i| e.eigenvalues[i]).collect(), v)
    }

    #[test]
    fn inverse_iteration_finds_the_lowest_mode() {
        let (m, h) = matrices();
        let (lambda, v) = eigen(&h, &m);
        assert!(lambda[0] < 0.0 && lambda[1] > 0.0, "{lambda:?}");
        let model = LocalModel::new(h, &m, 1e-6).unwrap();
        assert!(model.sigma > -lambda[0]);
        let (mode, l) = model.lowest_mode(&[1.0, 1.0, 1.0, 1.0, 1.0, 1.0], 4);
        assert!(
            (l - lambda[0]).abs() < 1e-10 * lambda[0].abs(),
            "{l} vs {}",
            lambda[0]
        );
        let overlap: f64 = dot(&mode, &m.mul_vec(v.column(0).as_slice()));
        assert!((overlap.abs() - 1.0).abs() < 1e-10, "{overlap}");
    }

    #[test]
    fn the_constrained_newton_step_is_exact_on_the_complement() {
        let (m, h) = matrices();
        let (lambda, v) = eigen(&h, &m);
        let grad = vec![0.4, -1.0, 0.2, 0.7, -0.3, 0.1];
        let model = LocalModel::new(h.clone(), &m, 1e-6).unwrap();
        // Along the unstable mode e: the step is Newton's step d = −H⁻¹g exactly
        // (a = −(g·e)/λ₁ on e, Newton on the positive definite rest).
        let e: Vec<f64> = v.column(0).iter().cloned().collect();
        let a = -dot(&grad, &e) / lambda[0];
        let (d, solve) = model.constrained_newton(&grad, &e, a, 0.0, 1e-14);
        assert!(!solve.negative_curvature);
        let hd = h.mul_vec(&d);
        let residual: f64 = hd
            .iter()
            .zip(&grad)
            .map(|(x, g)| (x + g).abs())
            .fold(0.0, f64::max);
        assert!(
            residual < 1e-9,
            "H d + g = {residual:e} after {} iterations",
            solve.iterations
        );
        // Along any unit e with a given a: it moves by a along e and Hd + g + s·Md is
        // parallel to M e (stationary on the complement), with stiffness s (on a
        // positive definite H, which has no negative curvature anywhere).
        let mut h = h;
        h.add_diagonal(20.0);
        let model = LocalModel::new(h.clone(), &m, 1e-6).unwrap();
        let t: Vec<f64> = vec![1.0, 0.5, -0.2, 0.1, 0.0, 0.3];
        let n = model.norm(&t);
        let e: Vec<f64> = t.iter().map(|x| x / n).collect();
        for s in [0.0, 2.5] {
            let (d, _) = model.constrained_newton(&grad, &e, 0.3, s, 1e-14);
            let me = m.mul_vec(&e);
            assert!((dot(&me, &d) - 0.3).abs() < 1e-12);
            let md = m.mul_vec(&d);
            let r: Vec<f64> = h
                .mul_vec(&d)
                .iter()
                .zip(&grad)
                .zip(&md)
                .map(|((x, g), y)| x + g + s * y)
                .collect();
            // remove the M e component: the rest must vanish
            let c = dot(&r, &e) / dot(&me, &e);
            let rest = r
                .iter()
                .zip(&me)
                .map(|(x, y)| (x - c * y).abs())
                .fold(0.0, f64::max);
            assert!(rest < 1e-8, "s = {s}: {rest:e}");
        }
    }
}
