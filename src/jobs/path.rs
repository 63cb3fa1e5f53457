//! The NEB job from two relaxed endpoints: the band (through the softened
//! stages of [`crate::jobs::stiffen_band`] where the scene is stiff and no stored
//! band is given), the chain of bands through intermediate minima
//! ([`crate::jobs::chain`]), and the lowest path through a network of minima
//! ([`crate::jobs::lowest`]). (The barrier's discretization error estimate,
//! [`crate::jobs::adapt::chain_barrier_estimate`], is made while the path file
//! is written.)

use crate::error::{Error, Result};
use crate::jobs::chain::{self, Chain};
use crate::jobs::lowest::{self, Graph};
use crate::jobs::stiffen_band::{self, Stage};
use crate::jobs::transition::Endpoint;
use crate::model::Model;
use crate::numerics::neb::BandObserver;
use crate::scene::Scene;

/// The path between `a` and `b`: through `network` where given, its lowest
/// path ([`lowest::path`]); else the chain from the stored `band` (or the
/// straight one), with its stiffening stages (each followed by the observer
/// `stage(factor)` makes; `stages_done` is shown them when they are over),
/// and where that chain met intermediate minima (or its band did not converge
/// and its dips relax to minima, [`chain::stalled_minima`]) and the scene
/// asks for it (`neb.lowest_path`), the lowest path through the network
/// around them. The observer `bar()` makes follows the bands at the scene's
/// moduli.
#[allow(clippy::too_many_arguments)]
pub fn run_with(
    scene: &Scene,
    model: &Model,
    a: &Endpoint,
    b: &Endpoint,
    (band, network): (Option<Vec<Vec<f64>>>, Option<&Graph>),
    stage: &mut dyn FnMut(f64) -> Box<dyn BandObserver>,
    stages_done: &mut dyn FnMut(&[Stage]),
    bar: &mut dyn FnMut() -> Box<dyn BandObserver>,
) -> Result<Chain> {
    if let Some(graph) = network {
        return lowest::path(scene, model, (a, b), graph, bar().as_mut());
    }
    let chain = run(scene, model, a, b, band, stage, stages_done, bar)?;
    if !scene.neb.lowest_path {
        return Ok(chain);
    }
    // the minima the chain passes, or those the dips of a band that did not
    // converge relax to
    let seeds = if chain.segments.len() >= 2 {
        chain.minima.clone()
    } else if chain.converged() {
        return Ok(chain);
    } else {
        let met = chain::stalled_minima(&chain::Axisymmetric::new(scene, model)?, &chain);
        if met.is_empty() {
            return Ok(chain);
        }
        [vec![a.clone()], met, vec![b.clone()]].concat()
    };
    let graph = lowest::around(scene, &seeds)?;
    match lowest::path(scene, model, (a, b), &graph, bar().as_mut()) {
        // stopped by a signal in the lowest path: the checkpoint, not the chain
        Err(Error::Stopped) => Err(Error::Stopped),
        Ok(mut low) if low.converged() || !chain.converged() => {
            low.split_iterations += chain.iterations_in_all();
            low.stiffening = chain.stiffening;
            Ok(low)
        }
        _ => Ok(chain),
    }
}

/// The chain between `a` and `b` from the stored `band` (or the straight one),
/// with its stiffening stages (each followed by the observer `stage(factor)`
/// makes; `stages_done` is shown them when they are over). The observer
/// `bar()` makes follows the band at the scene's moduli.
#[allow(clippy::too_many_arguments)]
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
        None => match stiffen_band::run(scene, a, b, stage)? {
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
