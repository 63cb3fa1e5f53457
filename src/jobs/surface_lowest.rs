//! The lowest path of a 2-D band that stalled (`neb.lowest_path`, as on an
//! axisymmetric scene, [`crate::jobs::path`]): where the straight band
//! between two 2-D minima does not converge and its dips relax to minima
//! other than its ends ([`chain::stalled_minima`]), the network around the
//! ends and those minima ([`surface_minima::around`]: their mirror images
//! and the bands between each and its two nearest others, but the stalled
//! one) is built and its
//! lowest path run ([`crate::jobs::lowest::path_on`], each leg from the
//! network's band). That path is reported unless it fails (the endpoints
//! not resolved minima of the network, or no chain of converged bands
//! joining them); then the stalled band is. A straight 2-D band that
//! converged, through intermediate minima or not, is kept as it is.

use crate::error::{Error, Result};
use crate::jobs::chain;
use crate::jobs::lowest::Graph;
use crate::jobs::surface_band::{self, Start, Surface, SurfacePath};
use crate::jobs::surface_minima;
use crate::jobs::transition::Endpoint;
use crate::model::surface::SurfaceModel;
use crate::numerics::neb::BandObserver;
use crate::scene::Scene;

/// The nearest others each minimum of the network is banded to.
pub const NEIGHBOURS: usize = 2;

/// The path from `a` to `b` on `surface` (the model of `scene`) from
/// `start` ([`surface_band::run`]); where that is the straight band, it did
/// not converge, its dips relax to other minima and the scene asks for it
/// (`neb.lowest_path`), the lowest path through the network around them
/// (`told` is told what is done: the minima the network starts from before
/// it is built, and why the stalled band is kept where the lowest path
/// fails). Every band followed by `observer`; the iterations of the stalled
/// band counted in the lowest path's `split_iterations`.
pub fn run(
    scene: &Scene,
    surface: &SurfaceModel,
    (a, b): (&Endpoint, &Endpoint),
    start: Start,
    observer: &mut dyn BandObserver,
    told: &mut dyn FnMut(String),
) -> Result<SurfacePath> {
    let straight = matches!(start, Start::Straight);
    let path = surface_band::run(scene, surface, (a, b), start, observer)?;
    if !straight || !scene.neb.lowest_path || path.chain.converged() {
        return Ok(path);
    }
    let met = chain::stalled_minima(&Surface::new(scene, surface)?, &path.chain);
    if met.is_empty() {
        return Ok(path);
    }
    let seeds: Vec<(Vec<f64>, String)> = [vec![a.clone()], met, vec![b.clone()]]
        .concat()
        .into_iter()
        .map(|m| (m.relaxation.x, m.origin))
        .collect();
    told(format!(
        "the band did not converge and its dips relax to {} other minima: the lowest path through the network around them and the ends (neb.lowest_path)",
        seeds.len() - 2
    ));
    let ends = (&a.relaxation.x[..], &b.relaxation.x[..]);
    let network = surface_minima::around(scene, surface, seeds, NEIGHBOURS, ends)?;
    let graph = Graph::from(&network);
    match surface_band::run(scene, surface, (a, b), Start::Network(&graph), observer) {
        Ok(mut low) => {
            low.chain.split_iterations += path.chain.iterations_in_all();
            Ok(low)
        }
        Err(Error::Stopped) => Err(Error::Stopped),
        Err(e) => {
            told(format!(
                "no lowest path ({e}); the stalled band is kept. The network has {} minima and {} converged bands{}",
                network.minima.len(),
                network.edges.len(),
                network.notes.first().map_or(String::new(), |n| format!(
                    "; {} notes, the first: {n}",
                    network.notes.len()
                ))
            ));
            Ok(path)
        }
    }
}
