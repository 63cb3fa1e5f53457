//! The transition-path job for a scene: relax and check the two endpoints, run the
//! band in the scene's metric, and read off the profile and the saddle.

use crate::error::{Error, Result};
use crate::jobs::guess::{self, Guess};
pub use crate::jobs::norms::{metric, solver_norms};
use crate::model::Model;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::{same_point, BandedMetric, Metric};
use crate::numerics::minimize::{LbfgsState, NewtonState, Relaxation};
use crate::numerics::neb::precondition::Preconditioning;
use crate::numerics::neb::profile::{profile, Profile};
use crate::numerics::neb::refine::{refine_off, Refinement};
use crate::numerics::neb::saddle::{analyse_off, Saddle};
use crate::numerics::neb::{self, Band, BandObserver};
use crate::scene::{BandPreconditioner, Scene};
use argmin::core::observers::Observe;

/// A relaxed endpoint.
#[derive(Clone, Debug)]
pub struct Endpoint {
    /// How it was made (a guess or a file name).
    pub origin: String,
    pub relaxation: Relaxation,
}

impl Endpoint {
    /// The distance in `metric` between this endpoint's shape and the point `x`.
    pub fn distance_to(&self, metric: &dyn Metric, x: &[f64]) -> f64 {
        let d: Vec<f64> = self
            .relaxation
            .x
            .iter()
            .zip(x)
            .map(|(a, b)| a - b)
            .collect();
        metric.norm(&d)
    }
}

/// A finished (or stopped) band with its analysis.
#[derive(Clone)]
pub struct Transition {
    pub band: Band,
    pub profile: Profile,
    /// The Hessian analysis of the climbing (or highest) image.
    pub saddle: Saddle,
    /// `‖∇E‖` in the band's metric at the saddle image (`√(gᵀM⁻¹g)`).
    pub saddle_force: f64,
    /// The exact-Hessian refinement of the climbing image (a converged band with a
    /// climbing image only). Where it succeeded, the band's climbing image is the
    /// refined saddle and the barriers are its energy minus the endpoints'.
    pub refinement: Option<Refinement>,
}

/// The tolerance of the saddle refinement on `‖g‖_{M⁻¹}`.
pub const SADDLE_TOL: f64 = 1e-10;

/// Newton steps the saddle refinement may take.
pub const SADDLE_MAX_ITER: usize = 50;

/// Refines the climbing image `c` of a converged `band` on the exact Hessian and,
/// where that succeeds, puts the refined saddle in its place.
fn refine_climber(
    landscape: &dyn Landscape,
    metric: &dyn Metric,
    band: &mut Band,
    max_step: f64,
    symmetry: Option<&Symmetry<'_>>,
) -> Option<Refinement> {
    let c = band.climbing.filter(|_| band.converged)?;
    let tangent: Vec<f64> = band.images[c + 1]
        .iter()
        .zip(&band.images[c - 1])
        .map(|(a, b)| a - b)
        .collect();
    let flat = symmetry.and_then(|f| f(&band.images[c]));
    let r = refine_off(
        landscape,
        metric,
        &band.images[c],
        (&tangent, flat.as_deref()),
        SADDLE_TOL,
        max_step,
        SADDLE_MAX_ITER,
    )?;
    if r.stop.succeeded() {
        band.images[c] = r.x.clone();
        band.energies[c] = r.energy;
        band.gradients[c] = r.gradient.clone();
    }
    Some(r)
}

/// Adds to the interior images of a linear band a fixed smooth perturbation of
/// metric size `amplitude · sin(π i/(N+1))`, so that a band between mirror twins is
/// not held in the mirror-symmetric subspace. Its direction is smooth in `v` (each
/// field gets `Σ_{k=1}^{3} c_k sin(kπv/L0)` with fixed pseudo-random `c_k`), so that
/// it costs little bending energy.
fn perturb(
    band: &mut [Vec<f64>],
    scene: &Scene,
    model: &Model,
    metric: &dyn Metric,
    amplitude: f64,
) {
    if amplitude == 0.0 {
        return;
    }
    let mut state = 0x2545F4914F6CDD1Du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let grev = model.basis().knots.greville();
    let fields: Vec<Vec<f64>> = (0..scene.field_names().len())
        .map(|_| {
            let c = [next(), next(), next()];
            grev.iter()
                .map(|v| {
                    (1..=3)
                        .map(|k| c[k - 1] * (k as f64 * std::f64::consts::PI * v / scene.l0).sin())
                        .sum()
                })
                .collect()
        })
        .collect();
    let xi = model.dofs().free_of(&fields);
    let scale = amplitude / metric.norm(&xi);
    let m = band.len();
    for (i, x) in band.iter_mut().enumerate().take(m - 1).skip(1) {
        let w = scale * (std::f64::consts::PI * i as f64 / (m - 1) as f64).sin();
        x.iter_mut().zip(&xi).for_each(|(a, b)| *a += w * b);
    }
}

/// The mean of the two endpoints' Hessians, positive definite at two minima: a
/// preconditioner for the band optimizer.
pub fn endpoint_hessian(
    landscape: &dyn Landscape,
    from: &Endpoint,
    to: &Endpoint,
) -> Result<BandedMetric> {
    let hess = |e: &Endpoint| {
        landscape
            .hessian(&e.relaxation.x)
            .map(|h| h.2)
            .ok_or_else(|| Error::Shape("the Hessian of an endpoint is undefined".into()))
    };
    let (mut mean, other) = (hess(from)?, hess(to)?);
    for i in 0..mean.n() {
        for j in i..(i + mean.kd() + 1).min(mean.n()) {
            mean.add(i, j, 0.5 * (other.get(i, j) - mean.get(i, j)));
        }
    }
    BandedMetric::new(mean).ok_or_else(|| Error::Solver("the endpoints' mean Hessian is not positive definite: use neb.preconditioner = \"none\"".into()))
}

/// Relaxes the endpoint `guess` and refuses it unless it is a minimum; a built-in
/// guess of a stiff scene through softened stretching ([`crate::jobs::stiffen::relax`]).
pub fn endpoint<O>(
    scene: &Scene,
    model: &Model,
    guess: &Guess,
    observer: Option<O>,
) -> Result<Endpoint>
where
    O: Observe<NewtonState> + Observe<LbfgsState> + 'static,
{
    let x0 = guess::start(scene, model, guess)?;
    if matches!(guess, Guess::Shape(_)) {
        return endpoint_at(scene, model, x0, guess.to_string(), observer);
    }
    admissible_unconstrained(scene, model, &x0)?;
    let relaxation = crate::jobs::stiffen::relax(scene, model, x0, observer)?
        .nested
        .relaxation;
    minimum(guess.to_string(), relaxation)
}

/// Where a band's two endpoints come from.
pub enum EndpointSource {
    /// Two guesses: the scene's `neb.from` and `neb.to` ([`guess::band_ends`]), or
    /// two saved shapes ([`Guess::Shape`]).
    Guesses(Guess, Guess),
    /// The first and last images of a stored band (read from the path file
    /// `label`), which also starts the band.
    Band {
        images: Vec<Vec<f64>>,
        label: String,
    },
}

/// The two endpoints of `source`, each relaxed to a minimum (refused
/// otherwise; the first endpoint's refusal is reported where both fail) with
/// the observer `observer(origin)` makes, and the stored band where the source
/// is one. The two relaxations run in parallel; each is deterministic, so the
/// result does not depend on the number of threads.
pub fn endpoints<O>(
    scene: &Scene,
    model: &Model,
    source: EndpointSource,
    mut observer: impl FnMut(&str) -> Option<O>,
) -> Result<(Endpoint, Endpoint, Option<Vec<Vec<f64>>>)>
where
    O: Observe<NewtonState> + Observe<LbfgsState> + Send + 'static,
{
    match source {
        EndpointSource::Guesses(from, to) => {
            let (oa, ob) = (observer(&from.to_string()), observer(&to.to_string()));
            let (a, b) = rayon::join(
                || endpoint(scene, model, &from, oa),
                || endpoint(scene, model, &to, ob),
            );
            Ok((a?, b?, None))
        }
        EndpointSource::Band { images, label } => {
            let (first, last) = (format!("{label}:first"), format!("{label}:last"));
            let (x0, x1) = (images[0].clone(), images[images.len() - 1].clone());
            let (oa, ob) = (observer(&first), observer(&last));
            let (a, b) = rayon::join(
                || endpoint_at(scene, model, x0, first.clone(), oa),
                || endpoint_at(scene, model, x1, last.clone(), ob),
            );
            Ok((a?, b?, Some(images)))
        }
    }
}

/// Refuses a start that is not a shape, and a scene with a height constraint.
fn admissible_unconstrained(scene: &Scene, model: &Model, x0: &[f64]) -> Result<()> {
    model.check_admissible(x0)?;
    if scene.boundary.height.is_some() {
        return Err(Error::Refused(format!(
            "scene `{}`: the band does not hold the reduced model's height constraint (presets b and c) yet; relax its shapes with `pellicle relax`",
            scene.name
        )));
    }
    Ok(())
}

/// The endpoint `relaxation` (made as `origin` says), refused unless it is a
/// minimum.
fn minimum(origin: String, relaxation: Relaxation) -> Result<Endpoint> {
    relaxation.require_minimum(|why| {
        format!("endpoint `{origin}` is not a minimum ({why}): a band needs two stable shapes")
    })?;
    Ok(Endpoint { origin, relaxation })
}

/// Relaxes an endpoint from the free coefficients `x0` (made as `origin` says) and
/// refuses it unless it is a minimum.
pub fn endpoint_at<O>(
    scene: &Scene,
    model: &Model,
    x0: Vec<f64>,
    origin: String,
    observer: Option<O>,
) -> Result<Endpoint>
where
    O: Observe<NewtonState> + Observe<LbfgsState> + 'static,
{
    admissible_unconstrained(scene, model, &x0)?;
    let relaxation = crate::jobs::nested::relax(scene, model, x0, observer)?.relaxation;
    minimum(origin, relaxation)
}

/// Runs the band between `from` and `to` and analyses the result. The initial band
/// is `initial` (a stored path, whose ends are replaced by the relaxed endpoints) or
/// the linear interpolation of the free coefficients with the scene's perturbation.
pub fn run(
    scene: &Scene,
    model: &Model,
    from: &Endpoint,
    to: &Endpoint,
    initial: Option<Vec<Vec<f64>>>,
    observer: &mut dyn BandObserver,
) -> Result<Transition> {
    let metric = metric(scene, model)?;
    if same_point(metric.as_ref(), &from.relaxation.x, &to.relaxation.x) {
        let distance = from.distance_to(metric.as_ref(), &to.relaxation.x);
        return Err(Error::Refused(format!(
            "the endpoints `{}` and `{}` relax to the same minimum (E = {:.12}, metric distance {distance:.1e}): there is no transition between them; name two distinct minima (neb.from and neb.to, or --from and --to)",
            from.origin, to.origin, from.relaxation.energy
        )));
    }
    let settings = scene.neb.settings;
    // a stored band as it is; else the straight band, grown from one movable
    // image unless the scene says `neb.grow = false`
    let grown = initial.is_none() && scene.neb.grow;
    let start = match initial {
        Some(mut band) => {
            let m = band.len();
            band[0] = from.relaxation.x.clone();
            band[m - 1] = to.relaxation.x.clone();
            band
        }
        None => {
            let movable = if grown { 1 } else { scene.neb.images };
            let mut band = neb::interpolate(&from.relaxation.x, &to.relaxation.x, movable);
            perturb(
                &mut band,
                scene,
                model,
                metric.as_ref(),
                scene.neb.perturbation,
            );
            band
        }
    };
    let mean_hessian;
    let preconditioning = match scene.neb.preconditioner {
        BandPreconditioner::None => Preconditioning::None,
        BandPreconditioner::Hessian => {
            mean_hessian = endpoint_hessian(model.landscape(), from, to)?;
            Preconditioning::Fixed(&mean_hessian)
        }
        BandPreconditioner::Local { shift, refresh } => Preconditioning::Local { shift, refresh },
    };
    let landscape = model.landscape();
    let band = if grown {
        neb::grow::run(
            landscape,
            metric.as_ref(),
            preconditioning,
            start,
            scene.neb.images,
            &settings,
            observer,
        )?
    } else {
        neb::run(
            landscape,
            metric.as_ref(),
            preconditioning,
            start,
            &settings,
            observer,
        )?
    };
    analysed(landscape, metric.as_ref(), band, settings.max_step, None)
}

/// The generator at a state of a continuous symmetry of the continuum (a
/// flat direction of its energy there, which the discretization pins), or
/// `None` where the state has none (it is its own image under the symmetry).
pub type Symmetry<'a> = dyn Fn(&[f64]) -> Option<Vec<f64>> + 'a;

/// The finished (or stopped) `band` on `landscape` analysed: its climbing
/// image refined on the exact Hessian (steps up to `max_step` in `metric`)
/// and put in its place, the profile, and the Hessian analysis of the
/// climbing (or highest) image; where the landscape has a continuous
/// `symmetry`, the saddle's index counted on the states orthogonal to its
/// direction there, in the refinement and the check
/// ([`crate::numerics::neb::saddle::analyse_off`]).
pub fn analysed(
    landscape: &dyn Landscape,
    metric: &dyn Metric,
    mut band: Band,
    max_step: f64,
    symmetry: Option<&Symmetry<'_>>,
) -> Result<Transition> {
    let refinement = refine_climber(landscape, metric, &mut band, max_step, symmetry);
    let mut profile = profile(metric, &band.images, &band.energies, &band.gradients);
    if let (Some(c), Some(r)) = (band.climbing, &refinement) {
        if r.stop.succeeded() {
            profile.set_saddle(c, r.energy);
        }
    }
    let image = band.climbing.unwrap_or(profile.image_max.0);
    let x = &band.images[image];
    let flat = symmetry.and_then(|f| f(x));
    let saddle = analyse_off(landscape, metric, x, image, flat.as_deref()).ok_or_else(|| {
        Error::Shape("the Hessian at the highest image could not be analysed".into())
    })?;
    let g = &band.gradients[image];
    let saddle_force = metric.norm(&metric.raise(g));
    Ok(Transition {
        band,
        profile,
        saddle,
        saddle_force,
        refinement,
    })
}
