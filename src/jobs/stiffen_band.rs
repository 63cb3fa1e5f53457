//! The band of a scene with stiff stretching through softened stages
//! ([`crate::jobs::stiffen`]): each stage's band from the stage before, the
//! softest from the straight band, the last one the start of the band at the
//! scene's own stiffness.

use crate::error::Result;
use crate::jobs::stiffen::{factors, softened};
use crate::jobs::transition::{self, Endpoint};
use crate::model::Model;
use crate::numerics::neb::BandObserver;
use crate::scene::Scene;

/// One softened stage of the band.
#[derive(Clone, Debug)]
pub struct Stage {
    /// The factor on the scene's `K_rod` and `K_con`.
    pub factor: f64,
    /// Band iterations of this stage.
    pub iterations: usize,
    /// Whether the stage's band converged.
    pub converged: bool,
    /// Why the stage's band stopped.
    pub reason: String,
    /// The stage's forward barrier (energy units).
    pub forward_barrier: f64,
}

/// Runs the softened stages between the minima `from` and `to` of `scene` (each
/// stage's endpoints relaxed again from theirs, its band from the stage before,
/// the softest from the straight band) and returns the last stage's band, to
/// start the band at the scene's own stiffness, with the stages. `None` if
/// [`factors`] is empty. `observer` is made for each stage from its factor. A
/// stage that does not converge is recorded and its band carried on: it is still
/// closer to the stiffer path than the straight band.
pub fn run(
    scene: &Scene,
    from: &Endpoint,
    to: &Endpoint,
    observer: &mut dyn FnMut(f64) -> Box<dyn BandObserver>,
) -> Result<Option<(Vec<Vec<f64>>, Vec<Stage>)>> {
    let factors = factors(scene);
    if factors.is_empty() {
        return Ok(None);
    }
    let mut band: Option<Vec<Vec<f64>>> = None;
    let mut stages = vec![];
    for factor in factors {
        let soft = softened(scene, factor);
        let model = Model::new(&soft);
        let end = |e: &Endpoint| {
            transition::endpoint_at(
                &soft,
                &model,
                e.relaxation.x.clone(),
                e.origin.clone(),
                None::<crate::numerics::Silent>,
            )
        };
        let (a, b) = (end(from)?, end(to)?);
        let mut obs = observer(factor);
        let t = transition::run(&soft, &model, &a, &b, band.take(), obs.as_mut())?;
        stages.push(Stage {
            factor,
            iterations: t.band.iterations,
            converged: t.band.converged,
            reason: t.band.reason.clone(),
            forward_barrier: t.profile.forward_barrier,
        });
        band = Some(t.band.images);
    }
    Ok(band.map(|b| (b, stages)))
}
