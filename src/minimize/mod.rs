//! The endpoint finder: minimizes any [`Landscape`] with argmin, from a given
//! start, and reports why it stopped and whether the result is a minimum.

mod lbfgs;
mod newton;
mod problem;
pub mod subproblem;

pub use lbfgs::{Lbfgs, LbfgsState};
pub use newton::{NewtonState, NewtonTrustRegion};
pub use problem::LandscapeProblem;

use crate::banded::SymBanded;
use crate::error::{Error, Result};
use crate::landscape::{norm, Landscape};
use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{Executor, IterState, Solver, State, TerminationReason};
use serde::Deserialize;

/// Which minimizer to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Newton's method in a trust region with the exact (banded) Hessian.
    Newton,
    /// L-BFGS with a backtracking (Armijo) line search.
    Lbfgs,
}

/// Settings of the endpoint finder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    pub method: Method,
    /// Stop when the Euclidean norm of the gradient is at most this.
    pub gradient_tol: f64,
    /// Iteration cap.
    pub max_iter: u64,
    /// Number of correction pairs kept by L-BFGS.
    pub lbfgs_memory: usize,
    /// Initial trust-region radius (Newton) or longest step (L-BFGS), Euclidean.
    pub initial_radius: f64,
}

/// Why the endpoint finder stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// The gradient norm fell to the tolerance.
    Converged,
    /// The iteration cap was reached first.
    IterationCap,
    /// The method could make no further progress (the reason says how).
    NoProgress(String),
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            Status::Converged => f.write_str("converged"),
            Status::IterationCap => f.write_str("iteration cap reached"),
            Status::NoProgress(why) => write!(f, "no progress ({why})"),
        }
    }
}

/// What the endpoint finder found.
#[derive(Clone, Debug)]
pub struct Relaxation {
    pub x: Vec<f64>,
    pub energy: f64,
    pub gradient_norm: f64,
    pub gradient_tol: f64,
    pub iterations: u64,
    /// Energy evaluations of any order (each Newton evaluation includes the Hessian).
    pub evaluations: u64,
    pub status: Status,
    pub method: Method,
    /// Smallest eigenvalue of the Hessian at `x`.
    pub min_eigenvalue: f64,
    /// Largest eigenvalue magnitude of the Hessian at `x`.
    pub max_abs_eigenvalue: f64,
}

impl Relaxation {
    /// Whether the finder stalled with the gradient at the rounding floor of double
    /// precision, `‖∇Π‖ ≤ 100 ε max|λ(H)| max(1, ‖x‖)`: no step can reduce it
    /// further, and the energy is then within `‖∇Π‖²/λ_min` of the minimum's.
    pub fn at_rounding_floor(&self) -> bool {
        let scale = self.x.iter().map(|v| v * v).sum::<f64>().sqrt().max(1.0);
        matches!(self.status, Status::NoProgress(_))
            && self.gradient_norm <= 100.0 * f64::EPSILON * self.max_abs_eigenvalue * scale
    }

    /// Whether `x` is a strict local minimum: converged (or stalled at the rounding
    /// floor, see [`Relaxation::at_rounding_floor`]), and the smallest Hessian
    /// eigenvalue is positive beyond rounding (`> 1e-10 · max |eigenvalue|`).
    pub fn is_minimum(&self) -> bool {
        (self.status == Status::Converged || self.at_rounding_floor())
            && self.min_eigenvalue > 1e-10 * self.max_abs_eigenvalue
    }
}

/// The extreme eigenvalues `(min, max |·|)` of `landscape`'s Hessian at `x`, from
/// banded factorizations alone ([`crate::slicing`]: Sylvester inertia counts and
/// inverse iteration, `O(dim · kd²)` each): the smallest to about `1e-12`
/// relative, the largest magnitude to `1e-6`.
pub fn hessian_spectrum<L: Landscape + ?Sized>(landscape: &L, x: &[f64]) -> Result<(f64, f64)> {
    let (_, _, h) = landscape.hessian(x).ok_or_else(|| {
        Error::Numerics("the Hessian is undefined at the result (singular shape)".into())
    })?;
    let failed = || {
        Error::Numerics(
            "the Hessian at the result has no finite spectrum (non-finite entries)".into(),
        )
    };
    if !h.is_finite() {
        return Err(failed());
    }
    let n = h.n();
    let mut identity = SymBanded::zeros(n, 0);
    identity.add_diagonal(1.0);
    let scale = (0..n)
        .map(|i| h.get(i, i).abs())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let resolution = 1e-12 * scale;
    let min = crate::slicing::lowest_modes(&h, &identity, 1, resolution)
        .and_then(|modes| modes.first().map(|mode| mode.lambda))
        .ok_or_else(failed)?;
    let max =
        crate::slicing::highest_eigenvalue(&h, &identity, 1e-6, resolution).ok_or_else(failed)?;
    Ok((min, max.abs().max(min.abs())))
}

/// Runs `solver` through argmin's executor: the final point, iterations, why it
/// stopped, and the number of landscape evaluations.
fn drive<L, S, H, O>(
    landscape: &L,
    solver: S,
    x0: Vec<f64>,
    max_iter: u64,
    observer: Option<O>,
) -> Result<(Vec<f64>, u64, Option<TerminationReason>, u64)>
where
    L: Landscape + ?Sized,
    S: for<'a> Solver<LandscapeProblem<'a, L>, IterState<Vec<f64>, Vec<f64>, (), H, (), f64>>,
    H: Clone,
    O: Observe<IterState<Vec<f64>, Vec<f64>, (), H, (), f64>> + 'static,
{
    let mut exec = Executor::new(LandscapeProblem(landscape), solver)
        .configure(|s| s.param(x0).max_iters(max_iter).counting(true))
        .ctrlc(false);
    if let Some(o) = observer {
        exec = exec.add_observer(o, ObserverMode::Always);
    }
    let mut res = exec
        .run()
        .map_err(|e| Error::Numerics(format!("minimizer failed: {e}")))?;
    let evaluations = res.state.get_func_counts().values().sum();
    let reason = res.state.get_termination_reason().cloned();
    Ok((
        res.state.take_param().expect("the solver keeps its point"),
        res.state.get_iter(),
        reason,
        evaluations,
    ))
}

/// Minimizes `landscape` from `x0` with `settings`, reporting progress to `observer`.
pub fn relax<L, O>(
    landscape: &L,
    x0: Vec<f64>,
    settings: &SolverSettings,
    observer: Option<O>,
) -> Result<Relaxation>
where
    L: Landscape + ?Sized,
    O: Observe<NewtonState> + Observe<LbfgsState> + 'static,
{
    if x0.len() != landscape.dim() {
        return Err(Error::Numerics(format!(
            "initial guess has {} coordinates, the landscape {}",
            x0.len(),
            landscape.dim()
        )));
    }
    if landscape.energy(&x0).is_none() {
        return Err(Error::Numerics(
            "the initial guess is not an admissible shape (singular strains at a quadrature point)"
                .into(),
        ));
    }
    let (x, iterations, reason, evaluations) = match settings.method {
        Method::Newton => drive(
            landscape,
            NewtonTrustRegion::new(settings.initial_radius, settings.gradient_tol),
            x0,
            settings.max_iter,
            observer,
        )?,
        Method::Lbfgs => drive(
            landscape,
            Lbfgs::new(
                settings.lbfgs_memory,
                settings.initial_radius,
                settings.gradient_tol,
            ),
            x0,
            settings.max_iter,
            observer,
        )?,
    };
    let (energy, g) = landscape
        .gradient(&x)
        .ok_or_else(|| Error::Numerics("the result is not an admissible shape".into()))?;
    let gradient_norm = norm(&g);
    let status = if gradient_norm <= settings.gradient_tol {
        Status::Converged
    } else {
        match reason {
            Some(TerminationReason::MaxItersReached) => Status::IterationCap,
            Some(TerminationReason::SolverExit(why)) => Status::NoProgress(why),
            Some(other) => Status::NoProgress(other.text().to_string()),
            None => Status::NoProgress("stopped without a reason".into()),
        }
    };
    let (min_eigenvalue, max_abs_eigenvalue) = hessian_spectrum(landscape, &x)?;
    // Say what limits a stalled run: the conditioning of the Hessian sets the
    // gradient norm that double precision can reach.
    let status = match status {
        Status::NoProgress(why) => Status::NoProgress(format!(
            "{why}; |grad| = {gradient_norm:.3e} > {:.1e} with Hessian condition number {:.1e}",
            settings.gradient_tol,
            max_abs_eigenvalue / min_eigenvalue.abs().max(f64::MIN_POSITIVE)
        )),
        other => other,
    };
    Ok(Relaxation {
        x,
        energy,
        gradient_norm,
        gradient_tol: settings.gradient_tol,
        iterations,
        evaluations,
        status,
        method: settings.method,
        min_eigenvalue,
        max_abs_eigenvalue,
    })
}
