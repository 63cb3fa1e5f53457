//! The lowest path of a 2-D band (`neb.lowest_path`, as on an axisymmetric
//! scene, [`crate::jobs::path`]): where the straight band between two 2-D
//! minima met intermediate minima (its chain has several segments), or did
//! not converge and its dips relax to minima other than its ends
//! ([`chain::stalled_minima`]), the network around the ends and those
//! minima ([`surface_minima::around`]: the straight band's converged
//! segments, the minima's mirror images and the bands between each and its
//! two nearest others) is built and its lowest path run
//! ([`crate::jobs::lowest::path_on`], each leg from the network's band).
//! That path is reported where it converged or the straight band's did
//! not, and unless it fails (an endpoint not a resolved minimum of the
//! network, or no chain of converged bands joining them); else the straight
//! band's chain is.

use crate::error::{Error, Result};
use crate::jobs::chain;
use crate::jobs::lowest::Graph;
use crate::jobs::surface_band::{self, Start, Surface, SurfacePath};
use crate::jobs::surface_minima;
use crate::jobs::transition::Endpoint;
use crate::model::surface::SurfaceModel;
use crate::numerics::neb::BandObserver;
use crate::scene::Scene;

/// Minima a network starts from, each with how it was found.
type Seeds = Vec<(Vec<f64>, String)>;

/// The nearest others each minimum of the network is banded to.
pub const NEIGHBOURS: usize = 2;

/// The path from `a` to `b` on `surface` (the model of `scene`) from
/// `start` ([`surface_band::run`]); where that is the straight band, it met
/// intermediate minima or did not converge and its dips relax to other
/// minima, and the scene asks for it (`neb.lowest_path`), the lowest path
/// through the network around them (`told` is told what is done: the
/// minima the network starts from before it is built, and why the straight
/// band's chain is kept where it is). Every band followed by `observer`;
/// the straight band's iterations counted in the lowest path's
/// `split_iterations`.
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
    if !straight || !scene.neb.lowest_path {
        return Ok(path);
    }
    let Some((seeds, why)) = seeds(scene, surface, &path)? else {
        return Ok(path);
    };
    told(format!(
        "the band {why} {} other minima: the lowest path through the network around them and the ends (neb.lowest_path)",
        seeds.len() - 2
    ));
    let network = surface_minima::around(scene, surface, seeds, NEIGHBOURS, Some(&path))?;
    let graph = Graph::from(&network);
    let low = surface_band::run(scene, surface, (a, b), Start::Network(&graph), observer);
    let kept = |why: String| {
        format!(
            "{why}; the straight band's chain is kept. The network has {} minima and {} converged bands{}",
            network.minima.len(),
            network.edges.len(),
            network.notes.first().map_or(String::new(), |n| format!(
                "; {} notes, the first: {n}",
                network.notes.len()
            ))
        )
    };
    match low {
        Ok(mut low) if low.chain.converged() || !path.chain.converged() => {
            low.chain.split_iterations += path.chain.iterations_in_all();
            Ok(low)
        }
        Ok(_) => {
            told(kept("the lowest path did not converge".into()));
            Ok(path)
        }
        Err(Error::Stopped) => Err(Error::Stopped),
        Err(e) => {
            told(kept(format!("no lowest path ({e})")));
            Ok(path)
        }
    }
}

/// The minima the network around the straight band `path` starts from (its
/// ends first and last, each with how it was found) and what the band did
/// to meet them: the minima its chain passes, or those its dips relax to
/// where its one band did not converge; `None` where it converged as one
/// band, or its dips relax to no other minimum.
fn seeds(
    scene: &Scene,
    surface: &SurfaceModel,
    path: &SurfacePath,
) -> Result<Option<(Seeds, &'static str)>> {
    let chain = &path.chain;
    let (minima, why) = if chain.segments.len() >= 2 {
        (chain.minima.clone(), "met")
    } else if chain.converged() {
        return Ok(None);
    } else {
        let met = chain::stalled_minima(&Surface::new(scene, surface)?, chain);
        if met.is_empty() {
            return Ok(None);
        }
        let (a, b) = (&chain.minima[0], &chain.minima[1]);
        let minima = [vec![a.clone()], met, vec![b.clone()]].concat();
        (minima, "did not converge and its dips relax to")
    };
    let seeds = minima
        .into_iter()
        .map(|m| (m.relaxation.x, m.origin))
        .collect();
    Ok(Some((seeds, why)))
}
