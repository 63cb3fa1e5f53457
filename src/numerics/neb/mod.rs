//! The nudged elastic band: a chain of images between two fixed endpoints on any
//! [`Landscape`], relaxed along NEB forces (improved tangent, springs along the
//! tangent, climbing image) by a band optimizer, with the images' energies and
//! gradients evaluated in parallel. It knows nothing of pellicles.
//!
//! Every band runs in one loop, [`skeleton::drive`] (resume, evaluate, stop
//! rule, checkpoint offer, finish); the step is the part that differs, a
//! [`skeleton::Step`]: the Newton band's ([`newton::NewtonBand`]) or the
//! force-following optimizers' ([`following::Following`], FIRE or L-BFGS of
//! [`optimizer`] with a preconditioner of [`precondition`]).

pub mod band;
pub mod checkpoint;
pub mod following;
pub mod forces;
pub mod grow;
pub mod local;
pub mod newton;
pub mod optimizer;
pub mod polyline;
pub mod precondition;
pub mod profile;
pub mod refine;
pub mod saddle;
pub mod saddle_free;
pub mod skeleton;
pub mod stop;

pub use band::{Band, HistoryRow, NebError, NebSettings, Result};
pub use checkpoint::{BandState, Begin, Flow};
pub use polyline::{distances, interpolate, resample, spacing_ratio};
pub use skeleton::BandObserver;

use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use optimizer::optimizer;
use precondition::Preconditioning;

/// Relaxes the band `start` (endpoints first and last, held fixed) on `landscape`
/// by the optimizer `settings.optimizer`, in the one band loop
/// ([`skeleton::drive`]) with that optimizer's [`skeleton::Step`]: the Newton
/// band ([`newton::NewtonBand`], which ignores `preconditioning`) or a
/// force-following optimizer ([`following::Following`]), which follows the
/// directions of `preconditioning` instead of the forces `F` (which still
/// decide convergence): an SPD approximation of the Hessian makes the steps of
/// stiff landscapes Newton-like.
pub fn run<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    preconditioning: Preconditioning,
    start: Vec<Vec<f64>>,
    settings: &NebSettings,
    observer: &mut dyn BandObserver,
) -> Result<Band> {
    let m = start.len();
    if m < 3 {
        return Err(NebError::Band(
            "a band needs at least one movable image".into(),
        ));
    }
    match optimizer(settings.optimizer) {
        None => {
            let newton = newton::NewtonBand::new(landscape, metric, &start, settings);
            skeleton::drive(landscape, newton, start, settings, observer)
        }
        Some(opt) => {
            let following =
                following::Following::new(landscape, metric, (opt, preconditioning), settings, m);
            skeleton::drive(landscape, following, start, settings, observer)
        }
    }
}
