//! The endpoint finder: minimizes any [`Landscape`] with argmin, from a given
//! start, and reports why it stopped and whether the result is a minimum.

mod lbfgs;
mod newton;
mod norms;
mod problem;
pub mod subproblem;

pub use lbfgs::{Lbfgs, LbfgsState};
pub use newton::{NewtonState, NewtonTrustRegion};
pub use norms::{gradient_floor, gradient_floor_with, Norms, FLOOR_FACTOR};
pub use problem::LandscapeProblem;

use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{Executor, IterState, Solver, State, TerminationReason};
use serde::Deserialize;

/// Why the endpoint finder gave no minimum, each kind with its cause.
#[derive(Debug, thiserror::Error)]
pub enum MinimizeError {
    /// A start the finder cannot take (another dimension than the
    /// landscape's, an inadmissible shape).
    #[error("{0}")]
    Start(String),
    /// The finder failed on the way or at its end (the solver's failure, no
    /// point, an inadmissible result, a Hessian without finite spectrum).
    #[error("{0}")]
    Failed(String),
    /// It ended at a point that is not a minimum
    /// ([`Relaxation::require_minimum`]).
    #[error("{0}")]
    NotMinimum(String),
}

/// Results of the endpoint finder.
pub type Result<T> = std::result::Result<T, MinimizeError>;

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
    /// Stop when the dual metric norm of the gradient, `‖∇Π‖_{M⁻¹}`, is at most this.
    pub gradient_tol: f64,
    /// Iteration cap.
    pub max_iter: u64,
    /// Number of correction pairs kept by L-BFGS.
    pub lbfgs_memory: usize,
    /// Initial trust-region radius (Newton) or longest step (L-BFGS), metric norm.
    pub initial_radius: f64,
}

/// Why the endpoint finder stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// The gradient's dual metric norm fell to the tolerance.
    Converged,
    /// The method stopped (the reason says how) with the gradient at the rounding
    /// floor of double precision, `‖∇Π‖_{M⁻¹} ≤ FLOOR_FACTOR · ε ‖|H||x|‖_{M⁻¹}`:
    /// no step can reduce it further. Accepted as converged.
    RoundingFloor(String),
    /// The iteration cap was reached first.
    IterationCap,
    /// The method could make no further progress (the reason says how).
    NoProgress(String),
}

impl Status {
    /// Whether the point is accepted as converged: to the tolerance, or at the
    /// rounding floor.
    pub fn accepted(&self) -> bool {
        matches!(self, Status::Converged | Status::RoundingFloor(_))
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            Status::Converged => f.write_str("converged"),
            Status::RoundingFloor(why) => write!(f, "converged to the rounding floor ({why})"),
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
    /// `‖∇Π‖_{M⁻¹}` at `x`.
    pub gradient_norm: f64,
    pub gradient_tol: f64,
    /// The rounding floor's estimate `ε ‖|H||x|‖_{M⁻¹}`: the size of the rounding
    /// error of the gradient's terms, below which no gradient can be resolved.
    pub floor_estimate: f64,
    pub iterations: u64,
    /// Energy evaluations of any order (each Newton evaluation includes the Hessian).
    pub evaluations: u64,
    pub status: Status,
    pub method: Method,
    /// The Hessian's spectrum at `x`.
    pub spectrum: Spectrum,
}

/// The smallest eigenvalue in the step norm certifies a minimum when it exceeds
/// this multiple of `ε max |λ|` (see [`Spectrum::certifies_minimum`]).
pub const CERTIFICATE_FACTOR: f64 = 4.0;

impl Relaxation {
    /// Whether the finder stopped with the gradient at the rounding floor of
    /// double precision (see [`Status::RoundingFloor`]); the energy is then within
    /// about `‖∇Π‖²_{M⁻¹}/λ_min` of the minimum's.
    pub fn at_rounding_floor(&self) -> bool {
        matches!(self.status, Status::RoundingFloor(_))
    }

    /// Whether `x` is a strict local minimum: accepted as converged (to the
    /// tolerance or at the rounding floor), and the Hessian positive definite
    /// beyond rounding ([`Spectrum::certifies_minimum`]).
    pub fn is_minimum(&self) -> bool {
        self.status.accepted() && self.spectrum.certifies_minimum()
    }

    /// `Ok` where this is a minimum ([`Relaxation::is_minimum`]); otherwise the
    /// error that `context` makes of the reason (the status and the smallest
    /// Hessian eigenvalue, e.g. "converged; smallest Hessian eigenvalue -3.1e0").
    pub fn require_minimum(&self, context: impl FnOnce(&str) -> String) -> Result<()> {
        if self.is_minimum() {
            return Ok(());
        }
        let why = format!(
            "{}; smallest Hessian eigenvalue {:.3e}",
            self.status, self.spectrum.lowest
        );
        Err(MinimizeError::NotMinimum(context(&why)))
    }
}

/// The Hessian's spectrum at a point, relative to the finder's two norms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spectrum {
    /// Smallest eigenvalue of `H v = λ M v` (`M` the residual metric; for the
    /// pellicle the stiffness of the softest mode per squared L² amplitude).
    pub lowest: f64,
    /// Smallest eigenvalue of `H v = λ A v` (`A` the step norm, H² for the
    /// pellicle). Same sign as `lowest` (Sylvester's law of inertia).
    pub lowest_step: f64,
    /// Largest eigenvalue magnitude of `H v = λ A v`. Where `A` is the energy
    /// space of `H`, it stays bounded as the mesh is refined, so
    /// `highest_step / lowest_step` is the condition number that rounding sees.
    pub highest_step: f64,
}

impl Spectrum {
    /// The condition number `highest_step / |lowest_step|`.
    pub fn condition(&self) -> f64 {
        self.highest_step / self.lowest_step.abs().max(f64::MIN_POSITIVE)
    }

    /// Whether `H` is positive definite beyond rounding: `lowest_step >
    /// CERTIFICATE_FACTOR · ε · highest_step`, the bound on the banded
    /// factorization's backward error measured in the step norm.
    pub fn certifies_minimum(&self) -> bool {
        self.lowest_step > CERTIFICATE_FACTOR * f64::EPSILON * self.highest_step
    }
}

/// Relative accuracy of the largest eigenvalue in [`hessian_spectrum`]: it enters
/// only the condition number (printed to two digits) and the certificate's
/// rounding bound.
const HIGHEST_REL: f64 = 1e-3;

/// The spectrum of the Hessian `h` in `norms` ([`Spectrum`]), from banded
/// factorizations alone ([`crate::numerics::slicing`]: Sylvester inertia counts and inverse
/// iteration, `O(dim · kd²)` each): the smallest eigenvalues to about `1e-12`
/// relative to the largest diagonal ratio, the largest magnitude to
/// [`HIGHEST_REL`].
pub fn hessian_spectrum(h: &SymBanded, norms: &Norms) -> Result<Spectrum> {
    let failed = || {
        MinimizeError::Failed(
            "the Hessian at the result has no finite spectrum (non-finite entries)".into(),
        )
    };
    if !h.is_finite() {
        return Err(failed());
    }
    let lowest = |m: &SymBanded| {
        crate::numerics::slicing::lowest_modes(h, m, 1, crate::numerics::slicing::resolution(h, m))
            .and_then(|modes| modes.first().map(|mode| mode.lambda))
            .ok_or_else(failed)
    };
    let a = norms.step.matrix();
    let lowest_step = lowest(a)?;
    let highest = crate::numerics::slicing::highest_eigenvalue(
        h,
        a,
        HIGHEST_REL,
        crate::numerics::slicing::resolution(h, a),
    )
    .ok_or_else(failed)?;
    Ok(Spectrum {
        lowest: lowest(norms.residual.matrix())?,
        lowest_step,
        highest_step: highest.abs().max(lowest_step.abs()),
    })
}

/// What [`drive`] returns: the final point, iterations, why it stopped, the
/// number of landscape evaluations, and the solver's energy, gradient and
/// Hessian at the final point where it keeps them.
type Driven<H> = (
    Vec<f64>,
    u64,
    Option<TerminationReason>,
    u64,
    Option<(f64, Vec<f64>, H)>,
);

/// Runs `solver` through argmin's executor ([`Driven`]).
fn drive<L, S, H, O>(
    landscape: &L,
    solver: S,
    x0: Vec<f64>,
    max_iter: u64,
    observer: Option<O>,
) -> Result<Driven<H>>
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
        .map_err(|e| MinimizeError::Failed(format!("minimizer failed: {e}")))?;
    let evaluations = res.state.get_func_counts().values().sum();
    let reason = res.state.get_termination_reason().cloned();
    let cost = res.state.get_cost();
    let last = match (res.state.take_gradient(), res.state.take_hessian()) {
        (Some(g), Some(h)) => Some((cost, g, h)),
        _ => None,
    };
    Ok((
        res.state
            .take_param()
            .ok_or_else(|| MinimizeError::Failed("the minimizer ended without a point".into()))?,
        res.state.get_iter(),
        reason,
        evaluations,
        last,
    ))
}

/// How a run that ended for `reason` with the gradient norm `gradient_norm`
/// stands: converged to the tolerance; at the iteration cap; else at the
/// rounding floor (`floor_estimate`) or without progress, with what limits it.
fn status(
    reason: Option<TerminationReason>,
    gradient_norm: f64,
    floor_estimate: f64,
    spectrum: &Spectrum,
    settings: &SolverSettings,
) -> Status {
    if gradient_norm <= settings.gradient_tol {
        Status::Converged
    } else {
        match reason {
            Some(TerminationReason::MaxItersReached) => Status::IterationCap,
            Some(other) => {
                let why = match other {
                    TerminationReason::SolverExit(why) => why,
                    other => other.text().to_string(),
                };
                // Say what limits a stalled run: the rounding floor of the gradient,
                // set by the size of its terms, and the Hessian's condition number.
                let why = format!(
                    "{why}; |grad|_M^-1 = {gradient_norm:.3e} > {:.1e}, rounding floor estimate eps·|H||x| = {floor_estimate:.1e}, Hessian condition number {:.1e}",
                    settings.gradient_tol,
                    spectrum.condition()
                );
                if gradient_norm <= FLOOR_FACTOR * floor_estimate {
                    Status::RoundingFloor(why)
                } else {
                    Status::NoProgress(why)
                }
            }
            None => Status::NoProgress("stopped without a reason".into()),
        }
    }
}

/// Where a descent ended: the point, iterations, why it stopped, the
/// landscape evaluations, and the energy, gradient and Hessian there.
struct Descent {
    x: Vec<f64>,
    iterations: u64,
    reason: Option<TerminationReason>,
    evaluations: u64,
    last: (f64, Vec<f64>, SymBanded),
}

/// The minimizer of `settings` run from `x0` ([`relax`] without its
/// certificate).
fn descend<L, O>(
    landscape: &L,
    norms: &Norms,
    x0: Vec<f64>,
    settings: &SolverSettings,
    observer: Option<O>,
) -> Result<Descent>
where
    L: Landscape + ?Sized,
    O: Observe<NewtonState> + Observe<LbfgsState> + 'static,
{
    if x0.len() != landscape.dim() {
        return Err(MinimizeError::Start(format!(
            "initial guess has {} coordinates, the landscape {}",
            x0.len(),
            landscape.dim()
        )));
    }
    if landscape.energy(&x0).is_none() {
        return Err(MinimizeError::Start(
            "the initial guess is not an admissible shape (singular strains at a quadrature point)"
                .into(),
        ));
    }
    // The Newton solver keeps the energy, gradient and Hessian of its final point;
    // L-BFGS has no Hessian, so it is evaluated once more there.
    let (x, iterations, reason, evaluations, last) = match settings.method {
        Method::Newton => drive(
            landscape,
            NewtonTrustRegion::new(
                settings.initial_radius,
                settings.gradient_tol,
                norms.clone(),
            ),
            x0,
            settings.max_iter,
            observer,
        )?,
        Method::Lbfgs => {
            let (x, iterations, reason, evaluations, _) = drive(
                landscape,
                Lbfgs::new(
                    settings.lbfgs_memory,
                    settings.initial_radius,
                    settings.gradient_tol,
                    norms.clone(),
                ),
                x0,
                settings.max_iter,
                observer,
            )?;
            (x, iterations, reason, evaluations, None)
        }
    };
    let (energy, g, h) = match last {
        Some(last) => last,
        None => landscape.hessian(&x).ok_or_else(|| {
            MinimizeError::Failed("the result is not an admissible shape (singular strains)".into())
        })?,
    };
    Ok(Descent {
        x,
        iterations,
        reason,
        evaluations,
        last: (energy, g, h),
    })
}

/// The minimizer of `settings` run from `x0` to its gradient tolerance,
/// without [`relax`]'s spectrum: for a start already beside a certified
/// minimum (the same minimum on a refined mesh), where the certificate's
/// spectrum slicing would cost many times the descent (progress to
/// `observer`, as for [`relax`]). The point, its
/// energy and the iterations; refused where neither the tolerance nor the
/// rounding floor (within [`FLOOR_FACTOR`] of [`gradient_floor`]) is
/// reached.
pub fn converge<L, O>(
    landscape: &L,
    norms: &Norms,
    x0: Vec<f64>,
    settings: &SolverSettings,
    observer: Option<O>,
) -> Result<(Vec<f64>, f64, u64)>
where
    L: Landscape + ?Sized,
    O: Observe<NewtonState> + Observe<LbfgsState> + 'static,
{
    let d = descend(landscape, norms, x0, settings, observer)?;
    let (_, g, h) = &d.last;
    let gradient_norm = norms.residual.dual_norm(g);
    let floor = gradient_floor(h, &norms.residual, &d.x);
    if gradient_norm > settings.gradient_tol && gradient_norm > FLOOR_FACTOR * floor {
        return Err(MinimizeError::Failed(format!(
            "stopped at |grad|_M^-1 = {gradient_norm:.3e} above the tolerance {:.1e} and the rounding floor estimate {floor:.1e} after {} iterations",
            settings.gradient_tol, d.iterations
        )));
    }
    Ok((d.x, d.last.0, d.iterations))
}

/// Minimizes `landscape` from `x0` with `settings`, steps measured in
/// `norms.step` and the gradient in `norms.residual`'s dual norm (the stop on
/// `‖∇Π‖_{M⁻¹}`, the minimum check on `H v = λ M v`), reporting progress to
/// `observer`.
pub fn relax<L, O>(
    landscape: &L,
    norms: &Norms,
    x0: Vec<f64>,
    settings: &SolverSettings,
    observer: Option<O>,
) -> Result<Relaxation>
where
    L: Landscape + ?Sized,
    O: Observe<NewtonState> + Observe<LbfgsState> + 'static,
{
    let Descent {
        x,
        iterations,
        reason,
        evaluations,
        last: (energy, g, h),
    } = descend(landscape, norms, x0, settings, observer)?;
    let metric = &norms.residual;
    let gradient_norm = metric.dual_norm(&g);
    let spectrum = hessian_spectrum(&h, norms)?;
    let floor_estimate = gradient_floor(&h, metric, &x);
    let status = status(reason, gradient_norm, floor_estimate, &spectrum, settings);
    Ok(Relaxation {
        x,
        energy,
        gradient_norm,
        gradient_tol: settings.gradient_tol,
        floor_estimate,
        iterations,
        evaluations,
        status,
        method: settings.method,
        spectrum,
    })
}
