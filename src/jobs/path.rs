//! The NEB job from two relaxed endpoints: the band (through the softened
//! stages of [`crate::jobs::stiffen_band`] where the scene is stiff and no stored
//! band is given), the chain of bands through intermediate minima
//! ([`crate::jobs::chain`]), and the lowest path through a network of minima
//! ([`crate::jobs::lowest`]). (The barrier's discretization error estimate,
//! [`crate::jobs::adapt::chain_barrier_estimate`], is made while the path file
//! is written.)

use crate::error::Result;
use crate::jobs::chain::{self, Chain};
use crate::jobs::lowest::{self, Graph};
use crate::jobs::stiffen_band::{self, Stage};
use crate::jobs::transition::Endpoint;
use crate::model::Model;
use crate::numerics::neb::BandObserver;
use crate::scene::Scene;

/// Who follows the bands of a job and hears what it does.
pub struct Followers<'a> {
    /// Makes the observer of each softened stage's band (for its factor).
    pub stage: &'a mut dyn FnMut(f64) -> Box<dyn BandObserver>,
    /// Shown the softened stages when they are over.
    pub stages_done: &'a mut dyn FnMut(&[Stage]),
    /// Makes the observer of each band at the scene's moduli.
    pub bar: &'a mut dyn FnMut() -> Box<dyn BandObserver>,
    /// Follows the bands of the network around the minima the straight band
    /// met (its stop ends the job).
    pub network: &'a mut dyn BandObserver,
    /// Told what the job does: the minima the network starts from before it
    /// is built, and why the chain is kept where it is.
    pub told: &'a mut dyn FnMut(String),
}

/// The path between `a` and `b`: through `network` where given, its lowest
/// path ([`lowest::path`]); else the chain from the stored `band` (or the
/// straight one), with its stiffening stages, and where that chain met
/// intermediate minima (or its band did not converge and its dips relax to
/// minima, [`chain::stalled_minima`]) and the scene asks for it
/// (`neb.lowest_path`), the lowest path through the network around them
/// ([`lowest::seeds`], [`lowest::prefer`]). Its bands followed, and what it
/// does told, by `f`.
pub fn run_with(
    scene: &Scene,
    model: &Model,
    a: &Endpoint,
    b: &Endpoint,
    (band, network): (Option<Vec<Vec<f64>>>, Option<&Graph>),
    f: Followers,
) -> Result<Chain> {
    if let Some(graph) = network {
        return lowest::path(scene, model, (a, b), graph, (f.bar)().as_mut());
    }
    let chain = run(scene, model, a, b, band, f.stage, f.stages_done, f.bar)?;
    if !scene.neb.lowest_path {
        return Ok(chain);
    }
    let Some((seeds, what)) = lowest::seeds(&chain::Axisymmetric::new(scene, model)?, &chain)
    else {
        return Ok(chain);
    };
    (f.told)(what);
    let network = crate::jobs::minima::around(scene, seeds, lowest::NEIGHBOURS, f.network)?;
    let low = lowest::path(
        scene,
        model,
        (a, b),
        &Graph::from(&network),
        (f.bar)().as_mut(),
    );
    match lowest::prefer(&chain, low, |c| c, &network)? {
        Ok(mut low) => {
            low.stiffening = chain.stiffening;
            Ok(low)
        }
        Err(why) => {
            (f.told)(why);
            Ok(chain)
        }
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
