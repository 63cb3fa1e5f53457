//! Newton's method in a trust region, with the landscape's exact banded Hessian,
//! as an argmin [`Solver`].

use super::problem::LandscapeProblem;
use super::subproblem;
use crate::banded::SymBanded;
use crate::landscape::{norm, Landscape};
use argmin::core::{
    Error, IterState, Problem, Solver, State, TerminationReason, TerminationStatus, KV,
};
use argmin::kv;

/// The iteration state of [`NewtonTrustRegion`].
pub type NewtonState = IterState<Vec<f64>, Vec<f64>, (), SymBanded, (), f64>;

/// Trust-region Newton: each iteration solves the subproblem on the exact
/// Hessian nearly exactly, accepts the step if the actual decrease is at least
/// `ETA` of the predicted one, and adapts the radius. A trial point outside the
/// landscape's domain is a rejected step (the radius shrinks).
#[derive(Clone, Debug)]
pub struct NewtonTrustRegion {
    radius: f64,
    max_radius: f64,
    gradient_tol: f64,
}

/// Minimum ratio of actual to predicted decrease for a step to be accepted.
const ETA: f64 = 1e-4;

/// Reason text when the trust region has collapsed.
pub const NO_PROGRESS: &str =
    "no progress: the trust region collapsed below 1e-14 without an acceptable step";

impl NewtonTrustRegion {
    /// A solver with initial radius `radius` that stops when `‖∇Π‖ ≤ gradient_tol`.
    pub fn new(radius: f64, gradient_tol: f64) -> Self {
        NewtonTrustRegion {
            radius,
            max_radius: 1e3 * radius,
            gradient_tol,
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
        let x = state.take_param().unwrap();
        let g = state.take_gradient().unwrap();
        let h = state.take_hessian().unwrap();
        let f = state.get_cost();
        let step = subproblem::solve(&h, &g, self.radius);
        let pnorm = norm(&step.p);
        let trial: Vec<f64> = x.iter().zip(&step.p).map(|(a, b)| a + b).collect();
        let new = evaluate(problem, &trial)?;
        let gnorm = norm(&g);
        // Near convergence the decrease is lost in rounding; then accept a step that
        // reduces the gradient instead.
        let rounding = 1e3 * f64::EPSILON * f.abs().max(1.0);
        let (accept, rho) = match &new {
            None => (false, f64::NEG_INFINITY),
            Some((fnew, gnew, _)) => {
                let rho = (f - fnew) / step.predicted.max(f64::MIN_POSITIVE);
                if step.predicted <= rounding && (f - fnew).abs() <= rounding {
                    (norm(gnew) < gnorm, rho)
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
        let kv = kv!("radius" => self.radius; "rho" => rho; "gradient_norm" => gnorm; "step" => pnorm; "lambda" => step.lambda;);
        let state = if accept {
            let (fnew, gnew, hnew) = new.unwrap();
            state.param(trial).cost(fnew).gradient(gnew).hessian(hnew)
        } else {
            state.param(x).cost(f).gradient(g).hessian(h)
        };
        Ok((state, Some(kv)))
    }

    fn terminate(&mut self, state: &NewtonState) -> TerminationStatus {
        let gnorm = state
            .get_gradient()
            .map(|g| norm(g))
            .unwrap_or(f64::INFINITY);
        if gnorm <= self.gradient_tol {
            return TerminationStatus::Terminated(TerminationReason::SolverConverged);
        }
        let scale = state.get_param().map(|x| norm(x)).unwrap_or(0.0).max(1.0);
        if self.radius < 1e-14 * scale {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                NO_PROGRESS.into(),
            ));
        }
        TerminationStatus::NotTerminated
    }
}
