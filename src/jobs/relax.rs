//! The `relax` job: one shape of a scene from a guess, by the route the scene
//! needs — the reduced model's constraints ([`crate::jobs::inextensible`]),
//! adaptive knots ([`crate::jobs::adapt`]), or the endpoint finder through the
//! softened stages of a stiff scene ([`crate::jobs::stiffen`]) and nested
//! levels ([`crate::jobs::nested`]) — with the energy's terms, its error
//! estimate (or, for projected stretching, its bracket) and, for a minimum,
//! its check against non-axisymmetric modes ([`crate::jobs::stability`]).

use crate::error::{Error, Result};
use crate::jobs::adapt::{self, AdaptLevel, Adapted, Bracket, Estimate};
use crate::jobs::guess::{self, Guess};
use crate::jobs::inextensible::{self, Constrained};
use crate::jobs::nested::Nested;
use crate::jobs::stability::{self, Stability};
use crate::jobs::stiffen::RelaxStage;
use crate::model::Model;
use crate::numerics::minimize::{LbfgsState, NewtonState, Relaxation};
use crate::scene::Scene;
use argmin::core::observers::Observe;

/// How the shape was relaxed.
pub enum Route {
    /// The reduced model under its height constraint (presets b and c).
    Constrained(Constrained),
    /// The endpoint finder: softened stages where the scene is stiff and the
    /// guess is built in (`stages`, and why they were given up if they were),
    /// then nested levels.
    Finder {
        stages: Vec<RelaxStage>,
        given_up: Option<String>,
        nested: Nested,
    },
    /// Adaptive knots (`relax --adapt`).
    Adapted(Adapted),
}

/// A relaxed shape: the scene and model it lives on (with adapted knots, the
/// last level's), the relaxation, the route, the six energy terms (energy
/// units) and the error estimate or bracket where one was made (`Err` where
/// making it failed: reported, not fatal).
pub struct RelaxedShape {
    pub scene: Scene,
    pub model: Model,
    pub relaxation: Relaxation,
    pub route: Route,
    pub breakdown: [f64; 6],
    pub estimate: Option<Result<Estimate>>,
    pub bracket: Option<Result<Bracket>>,
    /// The check against non-axisymmetric modes `1 ..= stability.modes` of a
    /// minimum among axisymmetric shapes, where the scene asks for one
    /// (`Err` where making it failed).
    pub stability: Option<Result<Stability>>,
    /// Why the knots were adapted without `--adapt`, where they were (the
    /// estimate far above `discretization.tolerance`).
    pub auto: Option<String>,
}

/// The most coefficients per field the knots adapted without `--adapt` may
/// reach (`relax --adapt`'s default cap).
pub const AUTO_MAX_N: usize = 4096;

impl RelaxedShape {
    /// The constrained minimum, where the route was the height constraint.
    pub fn constrained(&self) -> Option<&Constrained> {
        match &self.route {
            Route::Constrained(c) => Some(c),
            _ => None,
        }
    }

    /// The adaptive refinement, where the route was `--adapt`.
    pub fn adapted(&self) -> Option<&Adapted> {
        match &self.route {
            Route::Adapted(a) => Some(a),
            _ => None,
        }
    }
}

/// Relaxes `scene` from `guess`: with `adapt = Some((tol, max_n))` by adaptive
/// knots (each finished level passed to `level`), else by the route the scene
/// needs, the endpoint finder followed by the observer `observer()` makes; with `estimate`, the discretization error
/// estimate of a minimum (not for adapted knots, which carry their own, nor for
/// projected stretching, which gets the bracket instead).
pub fn run<O>(
    scene: Scene,
    guess: &Guess,
    adapt: Option<(f64, usize)>,
    estimate: bool,
    observer: impl FnOnce() -> Option<O>,
    level: &mut dyn FnMut(&AdaptLevel),
) -> Result<RelaxedShape>
where
    O: Observe<NewtonState> + Observe<LbfgsState> + 'static,
{
    let model = Model::new(&scene);
    let x0 = guess::start(&scene, &model, guess)?;
    let start = x0.clone();
    let (scene, model, relaxation, route) = match adapt {
        None if scene.boundary.height.is_some() => {
            let c = inextensible::relax(&scene, &model, x0)?;
            (scene, model, c.relaxation.clone(), Route::Constrained(c))
        }
        None => {
            // a built-in guess of a stiff scene is relaxed at softened stretching first
            let (stages, given_up, nested) = if matches!(guess, Guess::File(_)) {
                (
                    vec![],
                    None,
                    crate::jobs::nested::relax(&scene, &model, x0, observer())?,
                )
            } else {
                let r = crate::jobs::stiffen::relax(&scene, &model, x0, observer())?;
                (r.stages, r.given_up, r.nested)
            };
            let relaxation = nested.relaxation.clone();
            let route = Route::Finder {
                stages,
                given_up,
                nested,
            };
            (scene, model, relaxation, route)
        }
        Some((tol, max_n)) => {
            let a = adapt::adapt(&scene, x0, tol, max_n, level)?;
            (
                a.scene.clone(),
                a.model.clone(),
                a.relaxation.clone(),
                Route::Adapted(a),
            )
        }
    };
    let bracket = adapt::projection_bracket(&scene, &relaxation);
    let adapted = matches!(route, Route::Adapted(_));
    let estimate = (!adapted && estimate && relaxation.is_minimum() && bracket.is_none())
        .then(|| adapt::estimate(&scene, &model, &relaxation));
    // far above the scene's tolerance: the knots adapted as `--adapt` would
    let (scene, model, relaxation, route, estimate, auto) = match &estimate {
        Some(Ok(e)) if scene.accuracy.wants_adapting(e.relative) => {
            let tol = scene.accuracy.tolerance;
            let why = format!(
                "the estimated discretization error {:.1e} is over {} × discretization.tolerance = {tol:.0e}: the knots were adapted to it (as relax --adapt {tol:e}; discretization.auto_adapt = false keeps the scene's knots)",
                e.relative,
                crate::scene::Accuracy::AUTO_FACTOR
            );
            let a = adapt::adapt(&scene, start, tol, AUTO_MAX_N, level)?;
            (
                a.scene.clone(),
                a.model.clone(),
                a.relaxation.clone(),
                Route::Adapted(a),
                None,
                Some(why),
            )
        }
        _ => (scene, model, relaxation, route, estimate, None),
    };
    let breakdown = model.breakdown(&relaxation.x).ok_or_else(|| {
        Error::Shape("the relaxed shape is singular at a quadrature point".into())
    })?;
    let stability = (scene.stability.modes > 0 && relaxation.is_minimum())
        .then(|| stability::check(&scene, &model, &relaxation.x));
    Ok(RelaxedShape {
        auto,
        stability,
        scene,
        model,
        relaxation,
        route,
        breakdown,
        estimate,
        bracket,
    })
}
