//! The lowest path between two minima through a network of minima and the
//! converged bands between them: the minimax path
//! ([`crate::numerics::network::minimax_path`], the route whose highest
//! saddle is lowest), run again as a chain of bands from the network's own
//! bands. The network is a stored one (`neb --network`, from `minima`) or the
//! one around the minima a straight band met ([`seeds`];
//! [`crate::jobs::minima::around`], [`crate::jobs::surface_minima::around`]),
//! whose lowest path is reported where [`prefer`] says.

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

/// The nearest others each minimum of the network around a straight band's
/// minima is banded to.
pub const NEIGHBOURS: usize = 2;

/// Minima a network starts from: the free coefficients of each, with how it
/// was found.
pub type Seeds = Vec<(Vec<f64>, String)>;

/// The minima the network around the straight band's `chain` starts from
/// (its ends first and last, each with how it was found) and what is said of
/// them: the minima the chain passes, or those its dips relax to where its
/// one band did not converge ([`chain::stalled_minima`]); `None` where it
/// converged as one band, or its dips relax to no other minimum.
pub fn seeds(segments_of: &dyn Segments, chain: &Chain) -> Option<(Seeds, String)> {
    let (minima, why) = if chain.segments.len() >= 2 {
        (chain.minima.clone(), "met")
    } else if chain.converged() {
        return None;
    } else {
        let met = chain::stalled_minima(segments_of, chain);
        if met.is_empty() {
            return None;
        }
        let (a, b) = (&chain.minima[0], &chain.minima[1]);
        let minima = [vec![a.clone()], met, vec![b.clone()]].concat();
        (minima, "did not converge and its dips relax to")
    };
    let told = format!(
        "the band {why} {} other minima: the lowest path through the network around them and the ends (neb.lowest_path)",
        minima.len() - 2
    );
    let seeds = minima
        .into_iter()
        .map(|m| (m.relaxation.x, m.origin))
        .collect();
    Some((seeds, told))
}

/// Which path is reported, the lowest path `low` (a path of which
/// `chain_of` gives the chain) or the straight band's `chain`: `low` where it
/// converged or `chain` did not, with the straight band's iterations counted
/// in its `split_iterations`; else why `chain` is kept, described with the
/// `network` the lowest path ran through. A stop by signal passes through.
pub fn prefer<P, M, S>(
    chain: &Chain,
    low: Result<P>,
    chain_of: fn(&mut P) -> &mut Chain,
    network: &Network<M, S>,
) -> Result<std::result::Result<P, String>> {
    let why = match low {
        Err(Error::Stopped) => return Err(Error::Stopped),
        Err(e) => format!("no lowest path ({e})"),
        Ok(mut low) => {
            let own = chain_of(&mut low);
            if own.converged() || !chain.converged() {
                own.split_iterations += chain.iterations_in_all();
                return Ok(Ok(low));
            }
            "the lowest path did not converge".to_string()
        }
    };
    let notes = network.notes.first().map_or(String::new(), |n| {
        format!("; {} notes, the first: {n}", network.notes.len())
    });
    Ok(Err(format!(
        "{why}; the straight band's chain is kept. The network has {} minima and {} converged bands{notes}",
        network.minima.len(),
        network.edges.len(),
    )))
}
