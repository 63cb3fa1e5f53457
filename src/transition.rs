//! The transition-path job for a scene: relax and check the two endpoints, run the
//! band in the scene's metric, and read off the profile and the saddle.

use crate::error::{Error, Result};
use crate::guess::{self, Guess};
use crate::minimize::{self, LbfgsState, NewtonState, Relaxation};
use crate::model::Model;
use crate::neb::metric::{BandedMetric, Euclidean, Metric};
use crate::neb::profile::{profile, Profile};
use crate::neb::saddle::{analyse, Saddle};
use crate::neb::{self, Band, BandObserver};
use crate::scene::{MetricKind, Scene};
use argmin::core::observers::Observe;

/// A relaxed endpoint.
#[derive(Clone, Debug)]
pub struct Endpoint {
    /// How it was made (a guess or a file name).
    pub origin: String,
    pub relaxation: Relaxation,
}

/// A finished (or stopped) band with its analysis.
pub struct Transition {
    pub band: Band,
    pub profile: Profile,
    /// The Hessian analysis of the climbing (or highest) image.
    pub saddle: Saddle,
    /// `‖∇E‖` in the band's metric at the saddle image (`√(gᵀM⁻¹g)`).
    pub saddle_force: f64,
}

/// The band's metric for `scene`.
pub fn metric(scene: &Scene, model: &Model) -> Result<Box<dyn Metric>> {
    Ok(match scene.neb.metric {
        MetricKind::Euclidean => Box::new(Euclidean),
        MetricKind::L2 => {
            Box::new(BandedMetric::new(model.l2_metric(scene.r0)).ok_or_else(|| {
                Error::Numerics(
                    "the L² metric is not positive definite (no free coefficients?)".into(),
                )
            })?)
        }
    })
}

/// Relaxes the endpoint `guess` and refuses it unless it is a minimum.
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
    let relaxation = minimize::relax(model.landscape(), x0, &scene.solver, observer)?;
    if !relaxation.is_minimum() {
        return Err(Error::Numerics(format!(
            "endpoint `{guess}` is not a minimum ({}; smallest Hessian eigenvalue {:.3e}): a band needs two stable shapes",
            relaxation.status, relaxation.min_eigenvalue
        )));
    }
    Ok(Endpoint {
        origin: guess.to_string(),
        relaxation,
    })
}

/// Runs the band between `from` and `to` (linear interpolation of the free
/// coefficients) and analyses the result.
pub fn run(
    scene: &Scene,
    model: &Model,
    from: &Endpoint,
    to: &Endpoint,
    observer: &mut dyn BandObserver,
) -> Result<Transition> {
    let metric = metric(scene, model)?;
    let settings = scene.neb.settings;
    let start = neb::interpolate(&from.relaxation.x, &to.relaxation.x, settings.images);
    let band = neb::run(
        model.landscape(),
        metric.as_ref(),
        start,
        &settings,
        observer,
    )?;
    let profile = profile(
        metric.as_ref(),
        &band.images,
        &band.energies,
        &band.gradients,
    );
    let image = band.climbing.unwrap_or(profile.image_max.0);
    let saddle = analyse(
        model.landscape(),
        metric.as_ref(),
        &band.images[image],
        image,
    )
    .ok_or_else(|| {
        Error::Numerics("the Hessian at the highest image could not be analysed".into())
    })?;
    let g = &band.gradients[image];
    let saddle_force = metric.dot(g, &metric.raise(g)).max(0.0).sqrt();
    Ok(Transition {
        band,
        profile,
        saddle,
        saddle_force,
    })
}
