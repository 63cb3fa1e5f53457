//! The jobs on a scene with `discretization.n_u` (shapes without axial
//! symmetry, [`crate::model::surface`]): the relaxation from a guess of
//! [`crate::jobs::surface_guess`] with its certificate (the 2-D Hessian's
//! inertia) and its re-evaluation on a finer rule ([`relax`]).

use crate::error::{Error, Result};
pub use crate::jobs::surface_guess::{start, NamedSurface, SurfaceGuess};
use crate::model::surface::{RuleCheck, SurfaceModel};
use crate::model::surface_samples;
use crate::numerics::minimize::{self, Relaxation};
use crate::numerics::Silent;
use crate::scene::Scene;

/// A relaxed 2-D shape: its model, the relaxation, the energy's terms, the
/// inertia of the Hessian at it, and its re-evaluation on a finer rule.
pub struct SurfaceRelaxed {
    pub surface: SurfaceModel,
    pub relaxation: Relaxation,
    pub breakdown: [f64; 6],
    /// Eigenvalues of `H v = λ M v` below 0 (`M` the u-averaged L² metric), by
    /// the inertia of `H`'s banded `LDLᵀ`; `None` where it could not be
    /// factorized.
    pub negative: Option<usize>,
    /// The state on twice the Gauss points per span in `u` and `v`, and
    /// turned half a knot spacing about the axis.
    pub rule: RuleCheck,
    /// The energy's relative difference on the finer rule above which the
    /// state is not resolved (reported, and not certified a minimum); the
    /// turned state's above it is warned of.
    pub rule_tolerance: f64,
    pub seconds: f64,
}

/// The relative energy difference on the finer rule above which a 2-D
/// state is not resolved (and turned half a knot spacing about the axis,
/// above which it is warned of): the artifacts of an under-integrated rule
/// differ by percents (tests/surface_relax.rs), resolved minima by 1e-4 or
/// less.
pub const RULE_TOLERANCE: f64 = 1e-3;

impl SurfaceRelaxed {
    /// A certified minimum: converged, no negative pivot in the Hessian's
    /// `LDLᵀ`, positive definite beyond rounding, and the finer rule within
    /// [`RULE_TOLERANCE`].
    pub fn is_minimum(&self) -> bool {
        self.relaxation.is_minimum() && self.negative == Some(0) && self.resolved()
    }

    /// Why the state is not a certified minimum (`None` where it is one).
    pub fn not_minimum(&self) -> Option<String> {
        let rel = &self.relaxation;
        if !rel.status.accepted() {
            Some(format!("the relaxation did not converge: {}", rel.status))
        } else if let Some(why) = self.rule.unresolved(self.rule_tolerance) {
            Some(why)
        } else if self.is_minimum() {
            None
        } else {
            Some(format!(
                "a critical point but not a minimum ({} negative eigenvalues of the 2-D Hessian, smallest {:.3e})",
                self.negative.map_or("?".to_string(), |k| k.to_string()),
                rel.spectrum.lowest
            ))
        }
    }

    /// Whether the finer rule agrees with the model's energy to the
    /// tolerance ([`RuleCheck::resolved`]).
    pub fn resolved(&self) -> bool {
        self.rule.resolved(self.rule_tolerance)
    }
}

/// Relaxes the 2-D scene `scene` from `guess` ([`relax_from`]).
pub fn relax(scene: &Scene, guess: &SurfaceGuess) -> Result<SurfaceRelaxed> {
    let t = std::time::Instant::now();
    let surface = SurfaceModel::new(scene)?;
    let y0 = start(scene, &surface, guess)?;
    relax_from(scene, surface, y0, t)
}

/// Relaxes `surface` (the model of `scene`) from the free coefficients `y0`
/// by the endpoint finder in the surface's norms (steps in the u-averaged H²
/// metric, the gradient in the L² dual), then counts the Hessian's negative
/// eigenvalues by its inertia and re-evaluates the state on the finer rule;
/// `started` is when the job began (for its `seconds`).
pub fn relax_from(
    scene: &Scene,
    surface: SurfaceModel,
    y0: Vec<f64>,
    started: std::time::Instant,
) -> Result<SurfaceRelaxed> {
    let relaxation = minimize::relax(
        &surface,
        &surface.norms()?,
        y0,
        &scene.solver,
        None::<Silent>,
    )?;
    surface.check_admissible(&relaxation.x)?;
    let breakdown = surface_samples::breakdown(&surface, &relaxation.x).ok_or_else(|| {
        Error::Shape("the relaxed surface is singular at a quadrature point".into())
    })?;
    let negative = crate::numerics::landscape::Landscape::hessian(&surface, &relaxation.x)
        .and_then(|(_, _, h)| h.count_below(&surface.l2_metric(), 0.0));
    let rule = surface.rule_check(&relaxation.x, scene)?;
    Ok(SurfaceRelaxed {
        surface,
        relaxation,
        breakdown,
        negative,
        rule,
        rule_tolerance: RULE_TOLERANCE,
        seconds: started.elapsed().as_secs_f64(),
    })
}
