//! The lowest path between two minima through a network of minima and the
//! converged bands between them: the minimax path
//! ([`crate::numerics::network::minimax_path`], the route whose highest
//! saddle is lowest), run again as a chain of bands from the network's own
//! bands. The network is a stored one (`neb --network`, from `minima`) or the
//! one around the minima a straight band met ([`crate::jobs::minima::around`]).

use crate::error::{Error, Result};
use crate::jobs::chain::{self, Axisymmetric, Chain, Segments};
use crate::jobs::minima::{Network, NetworkMinimum};
use crate::jobs::transition::Endpoint;
use crate::model::Model;
use crate::numerics::metric::same_point;
use crate::numerics::neb::BandObserver;
use crate::numerics::network::{self, Edge};
use crate::scene::Scene;

/// A network of minima: their free coefficients and the converged bands
/// between them, each with its images (free coefficients, from `edge.a` to
/// `edge.b`).
#[derive(Clone, Debug, Default)]
pub struct Graph {
    pub minima: Vec<Vec<f64>>,
    pub edges: Vec<(Edge, Vec<Vec<f64>>)>,
}

impl<M: NetworkMinimum, S> From<&Network<M, S>> for Graph {
    fn from(n: &Network<M, S>) -> Self {
        Graph {
            minima: n.minima.iter().map(|m| m.critical().x.clone()).collect(),
            edges: n
                .graph_edges()
                .into_iter()
                .zip(&n.edges)
                .filter(|(_, full)| full.mirrored.is_none())
                .map(|(e, full)| (e, full.band.clone()))
                .collect(),
        }
    }
}

/// The lowest path from `a` to `b` through `graph` as a chain (each leg
/// started from the network's band, which may split it further), seen by
/// `observer`. Refused where an endpoint is not one of the network's minima
/// or no chain of the network's bands joins them.
pub fn path(
    scene: &Scene,
    model: &Model,
    ends: (&Endpoint, &Endpoint),
    graph: &Graph,
    observer: &mut dyn BandObserver,
) -> Result<Chain> {
    path_on(&Axisymmetric::new(scene, model)?, ends, graph, observer)
}

/// [`path`] on the model `segments_of` (axisymmetric or 2-D): the network's
/// minima on the way relaxed and certified by it.
pub fn path_on(
    segments_of: &dyn Segments,
    (a, b): (&Endpoint, &Endpoint),
    graph: &Graph,
    observer: &mut dyn BandObserver,
) -> Result<Chain> {
    let metric = segments_of.metric();
    let find = |e: &Endpoint| {
        graph
            .minima
            .iter()
            .position(|x| same_point(metric, x, &e.relaxation.x))
            .ok_or_else(|| {
                Error::Solver(format!(
                    "the endpoint {} is not among the network's {} minima: run `pellicle minima` on this scene (with a guess that reaches it)",
                    e.origin,
                    graph.minima.len()
                ))
            })
    };
    let (from, to) = (find(a)?, find(b)?);
    let edges: Vec<Edge> = graph.edges.iter().map(|(e, _)| *e).collect();
    let (nodes, used) =
        network::minimax_path(graph.minima.len(), &edges, from, to).ok_or_else(|| {
            Error::Solver(format!(
            "no chain of the network's converged bands joins its minima {from} ({}) and {to} ({})",
            a.origin, b.origin
        ))
        })?;
    let mut stops = vec![a.clone()];
    for &k in &nodes[1..nodes.len() - 1] {
        stops.push(segments_of.minimum_at(
            graph.minima[k].clone(),
            format!("minimum {k} of the network"),
        )?);
    }
    stops.push(b.clone());
    let bands = used
        .iter()
        .zip(&nodes)
        .map(|(&k, &at)| {
            let (e, band) = &graph.edges[k];
            let mut band = band.clone();
            if e.a != at {
                band.reverse();
            }
            (band.len() >= 3).then_some(band)
        })
        .collect();
    chain::through_on(segments_of, &stops, bands, observer)
}

/// The network around `minima` (their images under the scene's symmetries,
/// bands between neighbours, the minima those meet).
pub fn around(scene: &Scene, minima: &[Endpoint]) -> Result<Graph> {
    let seeds = minima
        .iter()
        .map(|m| (m.relaxation.x.clone(), m.origin.clone()))
        .collect();
    Ok(Graph::from(&crate::jobs::minima::around(scene, seeds, 2)?))
}
