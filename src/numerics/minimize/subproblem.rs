//! The trust-region subproblem `min gᵀp + ½ pᵀHp` subject to `‖p‖_M ≤ Δ`, the
//! radius measured in a metric `‖p‖_M = √(pᵀMp)` (for the pellicle the L² norm of
//! the shape change, so that a radius means the same on every mesh), solved nearly
//! exactly by the Moré–Sorensen iteration on the secular equation with banded
//! Cholesky factorizations of `H + λM` (Nocedal & Wright, *Numerical
//! Optimization*, Algorithm 4.3, in the metric `M`), so every factorization costs
//! `O(dim · kd²)`.

use crate::numerics::banded::{BandCholesky, SymBanded};
use crate::numerics::metric::{BandedMetric, Metric};
use crate::numerics::vector::dot;
use std::ops::ControlFlow;

/// A step of the subproblem.
#[derive(Clone, Debug)]
pub struct Step {
    pub p: Vec<f64>,
    /// `‖p‖_M`.
    pub length: f64,
    /// Predicted decrease `−(gᵀp + ½ pᵀHp)` of the quadratic model (≥ 0).
    pub predicted: f64,
    /// The shift `λ ≥ 0` with `(H + λM) p = −g`.
    pub lambda: f64,
}

/// Relative tolerance on `‖p‖_M = Δ` when the step lies on the boundary.
const BOUNDARY_TOL: f64 = 0.05;
/// Iteration cap of the secular-equation iteration.
const MAX_ITER: usize = 100;

/// Solves the subproblem for Hessian `h`, gradient `g`, metric `metric` and radius
/// `delta > 0`.
pub fn solve(h: &SymBanded, metric: &BandedMetric, g: &[f64], delta: f64) -> Step {
    let sub = Subproblem {
        h,
        metric,
        g,
        gnorm: metric.dual_norm(g),
        delta,
    };
    // The Newton step, if H is positive definite and the step fits. Otherwise the
    // optimal shift lies in [λ_lo, λ_hi]: λ* ≥ −λ_min(H, M) ≥ max −Hᵢᵢ/Mᵢᵢ (a
    // Rayleigh quotient), and at λ = ‖g‖_{M⁻¹}/Δ + σ, with σ a shift that makes
    // H + σM positive definite, ‖p‖_M ≤ Δ.
    let start = if let Some(chol) = h.cholesky() {
        sub.newton_start(&chol)
    } else {
        sub.shifted_start()
    };
    match start {
        ControlFlow::Break(step) => step,
        ControlFlow::Continue(bracket) => sub.secular(bracket),
    }
}

/// The subproblem: Hessian `h`, metric, gradient `g` (and its dual norm
/// `gnorm = ‖g‖_{M⁻¹}`) and radius `delta`.
struct Subproblem<'a> {
    h: &'a SymBanded,
    metric: &'a BandedMetric,
    g: &'a [f64],
    gnorm: f64,
    delta: f64,
}

/// A bracket `[lo, hi]` of the optimal shift `λ*` and the shift `lam` to try
/// next.
struct Bracket {
    lo: f64,
    hi: f64,
    lam: f64,
}

/// The next shift in `[lo, hi]` where Newton's step on the secular equation
/// leaves it: their geometric mean, at least 1% of the way from `lo`.
fn bisect(lo: f64, hi: f64) -> f64 {
    ((lo * hi).sqrt()).max(lo + 0.01 * (hi - lo))
}

impl Subproblem<'_> {
    /// The Cholesky factor of `H + λM`, if it is positive definite.
    fn factor(&self, lam: f64) -> Option<BandCholesky> {
        self.h.cholesky_shifted(lam, self.metric.matrix())
    }

    /// `−g`.
    fn minus_g(&self) -> Vec<f64> {
        self.g.iter().map(|x| -x).collect()
    }

    /// The step `p` at the shift `lam`, with its length and predicted decrease.
    fn finish(&self, p: Vec<f64>, lam: f64) -> Step {
        let hp = self.h.mul_vec(&p);
        let predicted = -(dot(self.g, &p) + 0.5 * dot(&p, &hp));
        Step {
            length: self.metric.norm(&p),
            p,
            predicted: predicted.max(0.0),
            lambda: lam,
        }
    }

    /// The steepest-descent step to the boundary, `−Δ M⁻¹g / ‖g‖_{M⁻¹}` (shift
    /// `∞`): where no shift is found.
    fn steepest(&self) -> Step {
        let t = self.delta / self.gnorm.max(f64::MIN_POSITIVE);
        self.finish(
            self.metric.raise(self.g).iter().map(|x| -t * x).collect(),
            f64::INFINITY,
        )
    }

    /// Newton's step on the secular equation from the shift `lam`, where `chol`
    /// factors `H + λM` and `p` (of length `pn`) solves `(H + λM) p = −g`:
    /// `φ(λ) = 1/‖p‖_M − 1/Δ` with `‖p‖_M' = −‖q‖²/‖p‖_M`, `‖q‖² =
    /// (Mp)ᵀ (H + λM)⁻¹ Mp` (`q = L⁻¹Mp` for the factor `L Lᵀ`).
    fn newton(&self, chol: &BandCholesky, p: &[f64], pn: f64, lam: f64) -> f64 {
        let q2 = chol.inverse_form(&self.metric.lower(p));
        lam + (pn / q2.sqrt()).powi(2) * (pn - self.delta) / self.delta
    }

    /// With `H` positive definite (`chol` its factor): the Newton step if it
    /// fits, else the bracket `[0, ‖g‖_{M⁻¹}/Δ]` and the first secular step
    /// from `λ = 0`, with the factor at hand.
    fn newton_start(&self, chol: &BandCholesky) -> ControlFlow<Step, Bracket> {
        let p = chol.solve(&self.minus_g());
        let pn = self.metric.norm(&p);
        if pn <= self.delta {
            return ControlFlow::Break(self.finish(p, 0.0));
        }
        let hi = self.gnorm / self.delta;
        let next = self.newton(chol, &p, pn, 0.0);
        ControlFlow::Continue(Bracket {
            lo: 0.0,
            hi,
            lam: if next > 0.0 && next < hi {
                next
            } else {
                0.5 * hi
            },
        })
    }

    /// With `H` not positive definite: a shift `σ` that makes `H + σM` positive
    /// definite, by quadrupling from the Rayleigh bound (the last that failed
    /// a lower bound for `λ*`), and the bracket it makes, tried at `σ`; the
    /// steepest-descent step if no finite shift does.
    fn shifted_start(&self) -> ControlFlow<Step, Bracket> {
        let (h, m) = (self.h, self.metric.matrix());
        let n = self.g.len();
        let mut lo = (0..n)
            .map(|i| -h.get(i, i) / m.get(i, i))
            .fold(0.0, f64::max);
        let scale = (0..n)
            .map(|i| h.get(i, i).abs() / m.get(i, i))
            .fold(0.0, f64::max);
        let mut sigma = (2.0 * lo).max(1e-8 * scale).max(f64::MIN_POSITIVE);
        while self.factor(sigma).is_none() {
            lo = sigma;
            sigma *= 4.0;
            if !sigma.is_finite() {
                return ControlFlow::Break(self.steepest());
            }
        }
        ControlFlow::Continue(Bracket {
            lo,
            hi: self.gnorm / self.delta + sigma,
            lam: sigma,
        })
    }

    /// The Moré–Sorensen iteration on the secular equation from `bracket`: the
    /// step at the first shift that puts `p` on the boundary (within
    /// [`BOUNDARY_TOL`]); else the hard case from the best step inside it, or
    /// the steepest-descent step if there is none.
    fn secular(&self, bracket: Bracket) -> Step {
        let Bracket {
            lo: mut lam_lo,
            hi: mut lam_hi,
            mut lam,
        } = bracket;
        let delta = self.delta;
        let mut best: Option<(Vec<f64>, f64)> = None;
        for _ in 0..MAX_ITER {
            if lam_hi - lam_lo <= 1e-12 * lam_hi.max(f64::MIN_POSITIVE) && best.is_some() {
                break;
            }
            let Some(chol) = self.factor(lam) else {
                lam_lo = lam_lo.max(lam);
                lam = bisect(lam_lo, lam_hi);
                continue;
            };
            let p = chol.solve(&self.minus_g());
            let pn = self.metric.norm(&p);
            if (pn - delta).abs() <= BOUNDARY_TOL * delta {
                return self.finish(p, lam);
            }
            if pn < delta {
                lam_hi = lam_hi.min(lam);
                best = Some((p.clone(), lam));
            } else {
                lam_lo = lam_lo.max(lam);
            }
            let next = self.newton(&chol, &p, pn, lam);
            lam = if next > lam_lo && next < lam_hi && next.is_finite() {
                next
            } else {
                bisect(lam_lo, lam_hi)
            };
        }
        match best {
            Some((p, lam)) => self.hard_case(p, lam, lam_lo),
            None => self.steepest(),
        }
    }

    /// The hard case: the gradient has (almost) no component along the lowest
    /// eigenvector, so no shift puts `p(λ)` on the boundary. Adds the lowest
    /// eigenvector `z` of `H v = λ M v` (by inverse iteration on `H + λM`) to
    /// the best step `p` inside the boundary (at the shift `lam`) to reach it:
    /// `‖p + τz‖_M = Δ`. `p` itself where it is near the boundary, the lower
    /// bound `lam_lo` of the shift is not positive, or `H + λM` does not factor.
    fn hard_case(&self, p: Vec<f64>, lam: f64, lam_lo: f64) -> Step {
        let (metric, delta) = (self.metric, self.delta);
        let pn = metric.norm(&p);
        if pn >= (1.0 - BOUNDARY_TOL) * delta || lam_lo <= 0.0 {
            return self.finish(p, lam);
        }
        let Some(chol) = self.factor(lam) else {
            return self.finish(p, lam);
        };
        let mut z: Vec<f64> = (0..self.g.len())
            .map(|i| 1.0 + 0.1 * ((i * 7919) % 13) as f64)
            .collect();
        for _ in 0..8 {
            z = chol.solve(&metric.lower(&z));
            let zn = metric.norm(&z);
            z.iter_mut().for_each(|v| *v /= zn);
        }
        // τ solves ‖p‖² + 2τ⟨p, z⟩ + τ² = Δ²; take the root with the lower model value.
        let pz = metric.dot(&p, &z);
        let disc = (pz * pz + delta * delta - pn * pn).sqrt();
        let candidates = [-pz + disc, -pz - disc].map(|tau| {
            p.iter()
                .zip(&z)
                .map(|(a, b)| a + tau * b)
                .collect::<Vec<f64>>()
        });
        let model = |q: &Vec<f64>| dot(self.g, q) + 0.5 * dot(q, &self.h.mul_vec(q));
        let [a, b] = candidates;
        self.finish(if model(&a) <= model(&b) { a } else { b }, lam)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::vector::norm;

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
        let s = solve(&h, &BandedMetric::identity(3), &g, 10.0);
        let r = h.mul_vec(&s.p);
        for i in 0..3 {
            assert!((r[i] + g[i]).abs() < 1e-14);
        }
        assert_eq!(s.lambda, 0.0);
    }

    /// A 2 × 2 metric `M = [[4, 1], [1, 1]]` (or the identity) and the points of
    /// its ball of radius `delta` on a polar sample.
    fn ball(metric: &BandedMetric, delta: f64) -> Vec<[f64; 2]> {
        let mut points = Vec::new();
        for i in 0..400 {
            let t = i as f64 / 400.0 * std::f64::consts::TAU;
            let d = [t.cos(), t.sin()];
            let scale = delta / metric.norm(&d);
            for rho in [0.25, 0.5, 0.75, 1.0] {
                points.push([rho * scale * d[0], rho * scale * d[1]]);
            }
        }
        points
    }

    #[test]
    fn boundary_step_of_an_indefinite_model_beats_sampled_steps() {
        let mut h = SymBanded::zeros(2, 1);
        h.add(0, 0, -1.0);
        h.add(1, 1, 2.0);
        h.add(0, 1, 0.4);
        let g = [0.3, 0.5];
        let delta = 0.7;
        let mut m = SymBanded::zeros(2, 1);
        m.add(0, 0, 4.0);
        m.add(1, 1, 1.0);
        m.add(0, 1, 1.0);
        for metric in [BandedMetric::identity(2), BandedMetric::new(m).unwrap()] {
            let s = solve(&h, &metric, &g, delta);
            assert!((metric.norm(&s.p) - delta).abs() <= BOUNDARY_TOL * delta);
            assert!((s.length - metric.norm(&s.p)).abs() < 1e-15);
            // The optimality conditions: (H + λM) p = −g with λ ≥ 0 and H + λM
            // positive semidefinite.
            let mut shifted = h.clone();
            shifted.add_scaled(s.lambda, metric.matrix());
            let r = shifted.mul_vec(&s.p);
            assert!(norm(&[r[0] + g[0], r[1] + g[1]]) < 1e-12, "{r:?}");
            shifted.add_diagonal(1e-12);
            assert!(s.lambda > 0.0 && shifted.cholesky().is_some());
            // No point on a fine sample of the ball does better than ~2% of the model value.
            let q = quad(&h, &g, &s.p);
            for p in ball(&metric, delta) {
                assert!(
                    quad(&h, &g, &p) >= q - 0.02 * q.abs(),
                    "{:?} beats {:?}",
                    p,
                    s.p
                );
            }
            assert!((s.predicted + q).abs() < 1e-14);
        }
    }

    /// The hard case: `g` orthogonal to the lowest eigenvector of an indefinite
    /// `H = diag(−2, 1, 3)`, so no shift `λ > 2` puts `p(λ)` on the boundary. The
    /// step must still reach it (`‖p‖ = Δ` within the tolerance) along the
    /// lowest eigenvector, with `λ` at `2` (`H + λI` singular there, the exact
    /// hard-case solution), and beat every sampled point of the ball.
    #[test]
    fn the_hard_case_reaches_the_boundary_along_the_lowest_mode() {
        let mut h = SymBanded::zeros(3, 1);
        for (i, d) in [-2.0, 1.0, 3.0].into_iter().enumerate() {
            h.add(i, i, d);
        }
        let g = [0.0, 0.3, 0.6];
        let delta = 1.5;
        let metric = BandedMetric::identity(3);
        let s = solve(&h, &metric, &g, delta);
        assert!(
            (s.length - delta).abs() <= BOUNDARY_TOL * delta,
            "|p| = {}",
            s.length
        );
        assert!(
            s.p[0].abs() > 1.0,
            "the step must use the lowest mode: {:?}",
            s.p
        );
        assert!((s.lambda - 2.0).abs() < 1e-3, "λ = {}", s.lambda);
        // the exact solution: p = (±√(Δ² − |p̂|²), −0.3/3, −0.6/5), model value
        let p_hat: [f64; 2] = [-0.3 / 3.0, -0.6 / 5.0];
        let tau = (delta * delta - p_hat[0].powi(2) - p_hat[1].powi(2)).sqrt();
        let exact = quad(&h, &g, &[tau, p_hat[0], p_hat[1]]);
        let q = quad(&h, &g, &s.p);
        assert!(
            q <= exact + 0.1 * exact.abs(),
            "model {q} against the exact {exact}"
        );
        let mut rng = 0x2545F4914F6CDD1Du64;
        for _ in 0..2000 {
            let mut d = [0.0; 3];
            for x in d.iter_mut() {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                *x = (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            }
            let n = norm(&d);
            let p: Vec<f64> = d.iter().map(|x| delta * x / n).collect();
            assert!(
                quad(&h, &g, &p) >= q - 0.1 * q.abs(),
                "{p:?} beats {:?}",
                s.p
            );
        }
    }
}
