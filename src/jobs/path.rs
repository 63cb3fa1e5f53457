//! The NEB job from two relaxed endpoints: the band (through the softened
//! stages of [`crate::jobs::stiffen`] where the scene is stiff and no stored
//! band is given), the chain of bands through intermediate minima
//! ([`crate::jobs::chain`]). (The barrier's discretization error estimate,
//! [`crate::jobs::adapt::chain_barrier_estimate`], is made while the path file
//! is written.)

use crate::error::Result;
use crate::jobs::chain::{self, Chain};
use crate::jobs::stiffen::{self, Stage};
use crate::jobs::transition::Endpoint;
use crate::model::Model;
use crate::numerics::neb::BandObserver;
use crate::scene::Scene;

/// The chain between `a` and `b` from the stored `band` (or the straight one),
/// with its stiffening stages (each followed by the observer `stage(factor)`
/// makes; `stages_done` is shown them when they are over). The observer
/// `bar()` makes follows the band at the scene's moduli.
pub fn run(
    scene: &Scene,
    model: &Model,
    a: &Endpoint,
    b: &Endpoint,
    band: Option<Vec<Vec<f64>>>,
    stage: &mut dyn FnMut(f64) -> Box<dyn BandObserver>,
    stages_done: &mut dyn FnMut(&[Stage]),
    bar: &mut dyn FnMut() -> Box<dyn BandObserver>,
) -> Result<Chain> {
    let (band, stiffening) = match band {
        Some(band) => (Some(band), vec![]),
        None => match stiffen::run(scene, a, b, stage)? {
            Some((images, stages)) => {
                stages_done(&stages);
                (Some(images), stages)
            }
            None => (None, vec![]),
        },
    };
    let mut chain = chain::run(scene, model, a, b, band, bar().as_mut())?;
    chain.stiffening = stiffening;
    Ok(chain)
}
