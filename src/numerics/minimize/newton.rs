//! Newton's method in a trust region, with the landscape's exact banded Hessian,
//! as an argmin [`Solver`].

use super::norms::{gradient_floor, Norms, FLOOR_FACTOR};
use super::problem::LandscapeProblem;
use super::subproblem;
use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use argmin::core::{
    Error, IterState, Problem, Solver, State, TerminationReason, TerminationStatus, KV,
};
use argmin::kv;

/// The iteration state of [`NewtonTrustRegion`].
pub type NewtonState = IterState<Vec<f64>, Vec<f64>, (), SymBanded, (), f64>;

/// Trust-region Newton: each iteration solves the subproblem on the exact
/// Hessian nearly exactly, accepts the step if the actual decrease is at least
/// `ETA` of the predicted one, and adapts the radius. A trial point outside the
/// landscape's domain is a rejected step (the radius shrinks). Radii are measured
/// in the step norm and the gradient in the residual's dual norm ([`Norms`]), so
/// that on a refined mesh of a function space both mean the same.
///
/// It stops when `‖g‖_{M⁻¹} ≤ gradient_tol`, or at the rounding floor: once a
/// Newton step (`H` positive definite, inside the region) predicts a decrease
/// lost in the energy's rounding (`≤ 1e3 ε max(|Π|, 1)`) while `‖g‖_{M⁻¹}` is
/// within [`FLOOR_FACTOR`] of its rounding floor ([`gradient_floor`]),
/// that step is the last (taken if it lowers `‖g‖_{M⁻¹}`).
#[derive(Clone, Debug)]
pub struct NewtonTrustRegion {
    radius: f64,
    max_radius: f64,
    gradient_tol: f64,
    norms: Norms,
    /// The predicted decrease of the last Newton step and the gradient's rounding
    /// floor, once the step was lost in the energy's rounding and the gradient at
    /// the floor.
    resolved: Option<(f64, f64)>,
}

/// Minimum ratio of actual to predicted decrease for a step to be accepted.
const ETA: f64 = 1e-4;

/// Reason text when the trust region has collapsed.
pub const NO_PROGRESS: &str =
    "no progress: the trust region collapsed below 1e-14 without an acceptable step";

impl NewtonTrustRegion {
    /// A solver with initial radius `radius` (step norm) that stops when
    /// `‖∇Π‖_{M⁻¹} ≤ gradient_tol` (residual norm) or at the rounding floor.
    pub fn new(radius: f64, gradient_tol: f64, norms: Norms) -> Self {
        NewtonTrustRegion {
            radius,
            max_radius: 1e3 * radius,
            gradient_tol,
            norms,
            resolved: None,
        }
    }
}

fn evaluate<L: Landscape + ?Sized>(
    problem: &mut Problem<LandscapeProblem<'_, L>>,
    x: &[f64],
) -> Result<Option<(f64, Vec<f64>, SymBanded)>, Error> {
    problem.problem("hessian_count", |p| Ok(p.0.hessian(x)))
}

impl<L: Landscape + ?Sized> Solver<LandscapeProblem<'_, L>, NewtonState> for NewtonTrustRegion {
    fn name(&self) -> &str {
        "Newton trust region"
    }

    fn init(
        &mut self,
        problem: &mut Problem<LandscapeProblem<'_, L>>,
        mut state: NewtonState,
    ) -> Result<(NewtonState, Option<KV>), Error> {
        let x = state
            .take_param()
            .ok_or_else(|| Error::msg("no initial guess"))?;
        let (f, g, h) = evaluate(problem, &x)?.ok_or_else(|| {
            Error::msg(
                "the initial guess is not an admissible shape (the strains are singular somewhere)",
            )
        })?;
        Ok((
            state.param(x).cost(f).gradient(g).hessian(h),
            Some(kv!("radius" => self.radius;)),
        ))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<LandscapeProblem<'_, L>>,
        mut state: NewtonState,
    ) -> Result<(NewtonState, Option<KV>), Error> {
        let lost = || Error::msg("the Newton state lost its point, gradient or Hessian");
        let x = state.take_param().ok_or_else(lost)?;
        let g = state.take_gradient().ok_or_else(lost)?;
        let h = state.take_hessian().ok_or_else(lost)?;
        let f = state.get_cost();
        let step = subproblem::solve(&h, &self.norms.step, &g, self.radius);
        let pnorm = step.length;
        let trial: Vec<f64> = x.iter().zip(&step.p).map(|(a, b)| a + b).collect();
        let new = evaluate(problem, &trial)?;
        let gnorm = self.norms.residual.dual_norm(&g);
        // Near convergence the decrease is lost in rounding; then accept a step that
        // reduces the gradient instead.
        let rounding = 1e3 * f64::EPSILON * f.abs().max(1.0);
        let (accept, rho) = match &new {
            None => (false, f64::NEG_INFINITY),
            Some((fnew, gnew, _)) => {
                let rho = (f - fnew) / step.predicted.max(f64::MIN_POSITIVE);
                if step.predicted <= rounding {
                    (self.norms.residual.dual_norm(gnew) < gnorm, rho)
                } else {
                    (rho > ETA, rho)
                }
            }
        };
        if !accept || !(rho > 0.25) {
            self.radius = 0.25 * pnorm.max(f64::MIN_POSITIVE).min(self.radius);
        } else if rho > 0.75 && pnorm >= 0.9 * self.radius {
            self.radius = (2.0 * self.radius).min(self.max_radius);
        }
        if step.lambda == 0.0 && step.predicted <= rounding {
            let floor = gradient_floor(&h, &self.norms.residual, &x);
            if gnorm <= FLOOR_FACTOR * floor {
                self.resolved = Some((step.predicted, floor));
            }
        }
        let kv = kv!("radius" => self.radius; "rho" => rho; "gradient_norm" => gnorm; "step" => pnorm; "lambda" => step.lambda;);
        let state = match new.filter(|_| accept) {
            Some((fnew, gnew, hnew)) => state.param(trial).cost(fnew).gradient(gnew).hessian(hnew),
            None => state.param(x).cost(f).gradient(g).hessian(h),
        };
        Ok((state, Some(kv)))
    }

    fn terminate(&mut self, state: &NewtonState) -> TerminationStatus {
        let gnorm = state
            .get_gradient()
            .map(|g| self.norms.residual.dual_norm(g))
            .unwrap_or(f64::INFINITY);
        if gnorm <= self.gradient_tol {
            return TerminationStatus::Terminated(TerminationReason::SolverConverged);
        }
        if let Some((predicted, floor)) = self.resolved {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(format!(
                "the Newton step predicts a decrease of {predicted:.1e}, lost in the energy's rounding, with |grad|_M^-1 within {FLOOR_FACTOR} x its rounding floor {floor:.1e}"
            )));
        }
        let scale = state
            .get_param()
            .map(|x| self.norms.step.norm(x))
            .unwrap_or(0.0)
            .max(1.0);
        if self.radius < 1e-14 * scale {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                NO_PROGRESS.into(),
            ));
        }
        TerminationStatus::NotTerminated
    }
}
