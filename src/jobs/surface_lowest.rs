//! The lowest path of a 2-D band (`neb.lowest_path`, as on an axisymmetric
//! scene, [`crate::jobs::path`]): where the straight band between two 2-D
//! minima met intermediate minima (its chain has several segments), or did
//! not converge and its dips relax to minima other than its ends
//! ([`lowest::seeds`]), the network around the ends and those
//! minima ([`surface_minima::around`]: the straight band's converged
//! segments, the minima's mirror images and the bands between each and its
//! two nearest others) is built and its lowest path run
//! ([`crate::jobs::lowest::path_on`], each leg from the network's band).
//! That path is reported where it converged or the straight band's did
//! not, and unless it fails (an endpoint not a resolved minimum of the
//! network, or no chain of converged bands joining them); else the straight
//! band's chain is ([`lowest::prefer`], as on an axisymmetric scene).

use crate::error::Result;
use crate::jobs::lowest::{self, Graph};
use crate::jobs::surface_band::{self, Start, Surface, SurfacePath};
use crate::jobs::surface_minima;
use crate::jobs::transition::Endpoint;
use crate::model::surface::SurfaceModel;
use crate::numerics::neb::BandObserver;
use crate::scene::Scene;

/// The path from `a` to `b` on `surface` (the model of `scene`) from
/// `start` ([`surface_band::run`]); where that is the straight band, the
/// lowest path where the scene asks for it and the band calls for it
/// ([`after`]). Its bands followed by `observer` (the network's by
/// `network`); `told` is told what is done.
pub fn run(
    scene: &Scene,
    surface: &SurfaceModel,
    (a, b): (&Endpoint, &Endpoint),
    start: Start,
    (observer, network): (&mut dyn BandObserver, &mut dyn BandObserver),
    told: &mut dyn FnMut(String),
) -> Result<SurfacePath> {
    let straight = matches!(start, Start::Straight);
    let path = surface_band::run(scene, surface, (a, b), start, observer)?;
    if !straight {
        return Ok(path);
    }
    after(scene, surface, (a, b), path, (observer, network), told)
}

/// What is reported after the straight band `path` from `a` to `b`: where
/// it met intermediate minima or did not converge and its dips relax to
/// other minima, and the scene asks for it (`neb.lowest_path`), the lowest
/// path through the network around them (`told` is told what is done: the
/// minima the network starts from before it is built, and why the straight
/// band's chain is kept where it is), the network's bands followed by
/// `network` (whose stop ends it with [`crate::error::Error::Stopped`]), the
/// lowest path's by `observer`, and the straight band's iterations counted
/// in its `split_iterations`; else `path`.
pub fn after(
    scene: &Scene,
    surface: &SurfaceModel,
    (a, b): (&Endpoint, &Endpoint),
    path: SurfacePath,
    (observer, network): (&mut dyn BandObserver, &mut dyn BandObserver),
    told: &mut dyn FnMut(String),
) -> Result<SurfacePath> {
    if !scene.neb.lowest_path {
        return Ok(path);
    }
    let Some((seeds, what)) = lowest::seeds(&Surface::new(scene, surface)?, &path.chain) else {
        return Ok(path);
    };
    told(what);
    let neighbours = lowest::NEIGHBOURS;
    let network = surface_minima::around(scene, surface, seeds, neighbours, Some(&path), network)?;
    let graph = Graph::from(&network);
    let low = surface_band::run(scene, surface, (a, b), Start::Network(&graph), observer);
    match lowest::prefer(&path.chain, low, |p| &mut p.chain, &network)? {
        Ok(low) => Ok(low),
        Err(why) => {
            told(why);
            Ok(path)
        }
    }
}
