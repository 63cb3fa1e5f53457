//! The trust-region subproblem `min gᵀp + ½ pᵀHp` subject to `‖p‖ ≤ Δ`, solved
//! nearly exactly by the Moré–Sorensen iteration on the secular equation with banded
//! Cholesky factorizations of `H + λI` (Nocedal & Wright, *Numerical Optimization*,
//! Algorithm 4.3), so every factorization costs `O(dim · kd²)`.

use crate::banded::SymBanded;
use crate::landscape::{dot, norm};

/// A step of the subproblem.
#[derive(Clone, Debug)]
pub struct Step {
    pub p: Vec<f64>,
    /// Predicted decrease `−(gᵀp + ½ pᵀHp)` of the quadratic model (≥ 0).
    pub predicted: f64,
    /// The shift `λ ≥ 0` with `(H + λI) p = −g`.
    pub lambda: f64,
}

/// Relative tolerance on `‖p‖ = Δ` when the step lies on the boundary.
const BOUNDARY_TOL: f64 = 0.05;
/// Iteration cap of the secular-equation iteration.
const MAX_ITER: usize = 100;

/// Solves the subproblem for Hessian `h`, gradient `g` and radius `delta > 0`.
pub fn solve(h: &SymBanded, g: &[f64], delta: f64) -> Step {
    let n = g.len();
    let gnorm = norm(g);
    // Safeguards (Moré & Sorensen 1983): λ_lo ≤ λ* ≤ λ_hi with ‖H‖₁ bounding the spectrum.
    let mut hnorm = 0.0f64;
    let mut min_diag = f64::INFINITY;
    for i in 0..n {
        let row: f64 = (i.saturating_sub(h.kd())..(i + h.kd() + 1).min(n))
            .map(|j| h.get(i, j).abs())
            .sum();
        hnorm = hnorm.max(row);
        min_diag = min_diag.min(h.get(i, i));
    }
    let mut lam_lo = 0.0f64.max(-min_diag).max(gnorm / delta - hnorm);
    let mut lam_hi = gnorm / delta + hnorm;
    let shifted = |lam: f64| {
        let mut a = h.clone();
        a.add_diagonal(lam);
        a
    };
    let finish = |p: Vec<f64>, lam: f64| {
        let hp = h.mul_vec(&p);
        let predicted = -(dot(g, &p) + 0.5 * dot(&p, &hp));
        Step {
            p,
            predicted: predicted.max(0.0),
            lambda: lam,
        }
    };
    let neg = |g: &[f64]| g.iter().map(|x| -x).collect::<Vec<_>>();

    // The Newton step, if H is positive definite and the step fits.
    let mut lam = if let Some(chol) = h.cholesky() {
        let p = chol.solve(&neg(g));
        if norm(&p) <= delta {
            return finish(p, 0.0);
        }
        0.0
    } else {
        lam_lo.max((lam_lo * lam_hi).sqrt()).max(1e-3 * lam_hi)
    };
    let mut best: Option<(Vec<f64>, f64)> = None;
    let bisect = |lo: f64, hi: f64| ((lo * hi).sqrt()).max(lo + 0.01 * (hi - lo));
    for _ in 0..MAX_ITER {
        if lam_hi - lam_lo <= 1e-12 * lam_hi.max(f64::MIN_POSITIVE) && best.is_some() {
            break;
        }
        let Some(chol) = shifted(lam).cholesky() else {
            lam_lo = lam_lo.max(lam);
            lam = bisect(lam_lo, lam_hi);
            continue;
        };
        let p = chol.solve(&neg(g));
        let pn = norm(&p);
        if (pn - delta).abs() <= BOUNDARY_TOL * delta {
            return finish(p, lam);
        }
        if pn < delta {
            lam_hi = lam_hi.min(lam);
            best = Some((p.clone(), lam));
        } else {
            lam_lo = lam_lo.max(lam);
        }
        let q = chol.solve_lower(&p);
        let next = lam + (pn / norm(&q)).powi(2) * (pn - delta) / delta;
        lam = if next > lam_lo && next < lam_hi && next.is_finite() {
            next
        } else {
            bisect(lam_lo, lam_hi)
        };
    }
    // The hard case: the gradient has (almost) no component along the lowest
    // eigenvector, so no shift puts p(λ) on the boundary. Add the lowest
    // eigenvector z (by inverse iteration on H + λI) to reach it: ‖p + τz‖ = Δ.
    match best {
        Some((p, lam)) => {
            let pn = norm(&p);
            if pn >= (1.0 - BOUNDARY_TOL) * delta || lam_lo <= 0.0 {
                return finish(p, lam);
            }
            let Some(chol) = shifted(lam).cholesky() else {
                return finish(p, lam);
            };
            let mut z: Vec<f64> = (0..n)
                .map(|i| 1.0 + 0.1 * ((i * 7919) % 13) as f64)
                .collect();
            for _ in 0..8 {
                z = chol.solve(&z);
                let zn = norm(&z);
                z.iter_mut().for_each(|v| *v /= zn);
            }
            // τ solves ‖p‖² + 2τ pᵀz + τ² = Δ²; take the root with the lower model value.
            let pz = dot(&p, &z);
            let disc = (pz * pz + delta * delta - pn * pn).sqrt();
            let candidates = [-pz + disc, -pz - disc].map(|tau| {
                p.iter()
                    .zip(&z)
                    .map(|(a, b)| a + tau * b)
                    .collect::<Vec<f64>>()
            });
            let model = |q: &Vec<f64>| dot(g, q) + 0.5 * dot(q, &h.mul_vec(q));
            let [a, b] = candidates;
            finish(if model(&a) <= model(&b) { a } else { b }, lam)
        }
        None => {
            let t = delta / gnorm.max(f64::MIN_POSITIVE);
            finish(g.iter().map(|x| -t * x).collect(), f64::INFINITY)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(h: &SymBanded, g: &[f64], p: &[f64]) -> f64 {
        dot(g, p) + 0.5 * dot(p, &h.mul_vec(p))
    }

    #[test]
    fn interior_newton_step_when_it_fits() {
        let mut h = SymBanded::zeros(3, 1);
        h.add(0, 0, 2.0);
        h.add(1, 1, 3.0);
        h.add(2, 2, 4.0);
        h.add(0, 1, 0.5);
        let g = [0.1, -0.2, 0.3];
        let s = solve(&h, &g, 10.0);
        let r = h.mul_vec(&s.p);
        for i in 0..3 {
            assert!((r[i] + g[i]).abs() < 1e-14);
        }
        assert_eq!(s.lambda, 0.0);
    }

    #[test]
    fn boundary_step_of_an_indefinite_model_beats_sampled_steps() {
        let mut h = SymBanded::zeros(2, 1);
        h.add(0, 0, -1.0);
        h.add(1, 1, 2.0);
        let g = [0.3, 0.5];
        let delta = 0.7;
        let s = solve(&h, &g, delta);
        assert!((norm(&s.p) - delta).abs() <= BOUNDARY_TOL * delta);
        let m = quad(&h, &g, &s.p);
        // No point on a fine sample of the ball does better than ~1% of the model value.
        for i in 0..400 {
            let t = i as f64 / 400.0 * std::f64::consts::TAU;
            for rho in [0.25, 0.5, 0.75, 1.0] {
                let p = [rho * delta * t.cos(), rho * delta * t.sin()];
                assert!(
                    quad(&h, &g, &p) >= m - 0.02 * m.abs(),
                    "{:?} beats {:?}",
                    p,
                    s.p
                );
            }
        }
        assert!((s.predicted + m).abs() < 1e-14);
    }
}
