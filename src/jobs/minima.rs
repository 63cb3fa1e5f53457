//! The `minima` job: every minimum of a scene it can reach, the transition
//! network between them, and the network's disconnectivity tree. The search
//! combines, until nothing new turns up:
//!
//! 1. **scans** of guess families ([`crate::jobs::scan`]): every guess relaxed
//!    by the route `relax` takes;
//! 2. **images** of every minimum under the mirror and the flip
//!    ([`crate::jobs::symmetry`]), relaxed: the twins a symmetry implies and,
//!    where it is no symmetry, nearby starts;
//! 3. **carried minima**: where the scene's bending and twist moduli are
//!    uneven (the largest over 10 × the smallest), the minima of the scene
//!    with all three at the smallest, relaxed step by step (geometric, 12
//!    steps) to the scene's values: shapes that a continuation in the moduli
//!    brings to the scene;
//! 4. **deflation** ([`crate::numerics::deflation`]) from a few guesses
//!    ([`DEFLATION_STARTS`]) and from every minimum, round after round until
//!    [`Request::quiet`] rounds in a row find nothing new;
//! 5. **bands** (chains: a band that meets an intermediate minimum is split
//!    there, [`crate::jobs::chain`]) from each minimum to its mirror twin and
//!    its nearest others, and the minima on both sides of every saddle they
//!    find (the saddle pushed along its unstable mode and relaxed); minima
//!    found by bands go through 2 and 5 again (at most [`PASSES`] passes).
//!
//! Minima that a symmetry of the scene maps onto each other share a class;
//! each minimum is checked against non-axisymmetric modes where the scene
//! asks for it ([`crate::jobs::stability`]).

use crate::error::{Error, Result};
use crate::jobs::chain;
use crate::jobs::guess::Guess;
use crate::jobs::scan;
use crate::jobs::symmetry::Map;
use crate::jobs::transition;
use crate::model::Model;
use crate::numerics::deflation::{self, Critical, Settings};
use crate::numerics::metric::{same_point, Metric};
use crate::numerics::minimize::{self, Norms};
use crate::numerics::neb::BandObserver;
use crate::numerics::network::{self, Join};
use crate::numerics::vector::axpy;
use crate::numerics::Silent;
use crate::scene::Scene;

/// The guesses `minima` starts from unless told otherwise.
pub const DEFAULT_GUESSES: &str = "compressed,cylinder,twist:-8..8/0.1,bulge:-0.5..0.5/0.1";

/// Passes of bands and the searches their new minima start, at most.
pub const PASSES: usize = 3;

/// The metric size of the push off a band's saddle along its unstable mode
/// before the endpoint finder relaxes it.
pub const SADDLE_PUSH: f64 = 0.05;

/// What `minima` asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    pub guesses: Vec<Guess>,
    /// Bands from each minimum to its this many nearest others.
    pub neighbours: usize,
    /// Rounds of deflated Newton at most.
    pub rounds: usize,
    /// The deflation stops after this many rounds in a row found nothing new.
    pub quiet: usize,
}

/// A minimum of the network.
#[derive(Clone, Debug)]
pub struct Minimum {
    pub critical: Critical,
    /// Its class: minima a symmetry of the scene maps onto each other share one.
    pub class: usize,
    /// `ψ(L0)` (rad).
    pub end_rotation: f64,
    /// Full coefficient arrays `[field][i]`.
    pub coefficients: Vec<Vec<f64>>,
    /// Whether its profile turns back along the axis (`z' < 0` at one of the
    /// scene's `output.samples_v` points): a fold that may pass through itself,
    /// which the energy does not forbid.
    pub folds_back: bool,
    /// Its check against non-axisymmetric modes, where the scene asks for one.
    pub stability: Option<crate::jobs::stability::Stability>,
}

/// A converged band (a segment of a chain) between two minima.
#[derive(Clone, Debug, PartialEq)]
pub struct Edge {
    /// Indices into the minima.
    pub from: usize,
    pub to: usize,
    /// Saddle energy minus each end's energy.
    pub forward: f64,
    pub backward: f64,
    pub saddle_energy: f64,
    /// The band's saddle is first-order (only converged bands are kept).
    pub first_order: bool,
    pub iterations: usize,
    /// The band (from, to) this one is the image of under a symmetry, where
    /// its barriers are that band's (and no band of its own was run).
    pub mirrored: Option<(usize, usize)>,
    /// The converged band's images (free coefficients), `from` first: a
    /// band's image under the symmetry where `mirrored`.
    pub band: Vec<Vec<f64>>,
}

impl Edge {
    /// The edge with its minima renumbered by `rank` (`rank[old] = new`).
    pub fn renumbered(self, rank: &[usize]) -> Edge {
        Edge {
            from: rank[self.from],
            to: rank[self.to],
            mirrored: self.mirrored.map(|(a, b)| (rank[a], rank[b])),
            ..self
        }
    }

    /// The edge `a – b` of the converged band `t` (a band of its own).
    pub fn of_segment(t: &transition::Transition, (a, b): (usize, usize)) -> Edge {
        Edge {
            from: a,
            to: b,
            forward: t.profile.forward_barrier,
            backward: t.profile.backward_barrier,
            saddle_energy: t.profile.interpolated_max.1,
            first_order: t.saddle.is_first_order(),
            iterations: t.band.iterations,
            mirrored: None,
            band: t.band.images.clone(),
        }
    }
}

/// The starts beside the saddle of the band `t`: its saddle image pushed
/// both ways along its unstable mode by [`SADDLE_PUSH`] (relaxed, the
/// minima the saddle separates).
pub fn beside_saddle(t: &transition::Transition) -> [Vec<f64>; 2] {
    let saddle = &t.band.images[t.saddle.image];
    [1.0, -1.0].map(|side| axpy(saddle, side * SADDLE_PUSH, &t.saddle.unstable_mode))
}

/// How the search went: what each of its parts added.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Guesses relaxed, and the distinct minima they reached.
    pub guesses: usize,
    pub from_guesses: usize,
    /// Minima added by the images, by carrying, by deflation, and by the bands
    /// (their intermediate minima and the minima beside their saddles).
    pub from_images: usize,
    pub carried: usize,
    pub from_deflation: usize,
    pub from_bands: usize,
    /// Deflation rounds run in all, and whether every deflation stopped
    /// because `quiet` rounds in a row found nothing (not at the cap).
    pub rounds: usize,
    pub settled: bool,
    /// Passes of bands run, and whether the last found no new minimum.
    pub passes: usize,
    pub closed: bool,
}

/// A minimum of a network as the lowest path sees it: its critical point
/// (of the axisymmetric model, [`Minimum`], or of the surface model).
pub trait NetworkMinimum {
    fn critical(&self) -> &Critical;
}

impl NetworkMinimum for Minimum {
    fn critical(&self) -> &Critical {
        &self.critical
    }
}

/// A scene's minima, its other critical points found on the way, and the
/// bands between neighbouring minima: of the axisymmetric model (minima
/// [`Minimum`], the symmetries [`Map`]s) or of the surface model
/// ([`crate::jobs::surface_minima::SurfaceNetwork`]).
#[derive(Clone, Debug)]
pub struct Network<M = Minimum, S = Map> {
    pub scene: Scene,
    pub guesses: Vec<String>,
    /// Ascending in energy.
    pub minima: Vec<M>,
    /// The critical points with unstable directions, ascending in energy.
    pub saddles: Vec<Critical>,
    pub edges: Vec<Edge>,
    /// The symmetries of the scene (those that map minima onto each other
    /// join classes).
    pub symmetries: Vec<S>,
    /// The disconnectivity tree of the minima and edges.
    pub tree: Vec<Join>,
    pub report: Report,
    /// Guesses that gave no start (with the reason) and bands that failed.
    pub notes: Vec<String>,
}

impl<M, S> Network<M, S> {
    /// The network of `scene` from its parts: the `minima` ascending in
    /// energy (and `edges` numbered so), the `saddles` sorted here, the tree
    /// built.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        scene: &Scene,
        guesses: Vec<String>,
        minima: Vec<M>,
        mut saddles: Vec<Critical>,
        edges: Vec<Edge>,
        symmetries: Vec<S>,
        report: Report,
        notes: Vec<String>,
    ) -> Self {
        saddles.sort_by(|a, b| a.energy.total_cmp(&b.energy));
        let tree = network::tree(minima.len(), &graph_edges(&edges));
        Network {
            scene: scene.clone(),
            guesses,
            minima,
            saddles,
            edges,
            symmetries,
            tree,
            report,
            notes,
        }
    }

    /// The network's edges as the generic network's.
    pub fn graph_edges(&self) -> Vec<network::Edge> {
        graph_edges(&self.edges)
    }
}

impl Network {
    /// Whether the mirror `ψ → −ψ` is one of the scene's symmetries.
    pub fn mirror(&self) -> bool {
        self.symmetries.contains(&Map::Mirror)
    }
}

/// The order of `energies` ascending (`order[new] = old`) and its inverse
/// (`rank[old] = new`): how a network numbers the minima it found.
pub fn ascending(energies: &[f64]) -> (Vec<usize>, Vec<usize>) {
    let mut order: Vec<usize> = (0..energies.len()).collect();
    order.sort_by(|&a, &b| energies[a].total_cmp(&energies[b]));
    let mut rank = vec![0; energies.len()];
    for (new, &old) in order.iter().enumerate() {
        rank[old] = new;
    }
    (order, rank)
}

/// `edges` as the generic network's (each band's ends and saddle energy).
pub fn graph_edges(edges: &[Edge]) -> Vec<network::Edge> {
    edges
        .iter()
        .map(|e| network::Edge {
            a: e.from,
            b: e.to,
            top: e.saddle_energy,
        })
        .collect()
}

/// How a minimum was found (indices into the pool, renumbered when the
/// network is sorted).
#[derive(Clone, Debug)]
enum Origin {
    Guess(String),
    Image(Map, usize),
    Carried(f64),
    /// The deflation's own account (its round).
    Deflation(String),
    Passed(usize, usize),
    Beside(usize, usize),
    /// A minimum the caller gave (of a chain).
    Given(String),
}

impl Origin {
    /// The account of the origin with the minima numbered by `rank`.
    fn describe(&self, rank: &[usize]) -> String {
        match self {
            Origin::Guess(g) => format!("guess {g}"),
            Origin::Image(m, k) => format!("{} image of minimum {}", m.name(), rank[*k]),
            Origin::Carried(low) => {
                format!("carried from a minimum at (B1, B2, T) all {low}")
            }
            Origin::Deflation(how) => match how.rfind("round ") {
                Some(i) if how.starts_with("deflated") => format!("deflation, {}", &how[i..]),
                _ => "deflation, below a saddle it found".to_string(),
            },
            Origin::Passed(a, b) => format!("passed by band {} - {}", rank[*a], rank[*b]),
            Origin::Beside(a, b) => {
                format!("beside the saddle of band {} - {}", rank[*a], rank[*b])
            }
            Origin::Given(how) => how.clone(),
        }
    }
}

/// The minima found so far, each once with its origin, and the other
/// critical points.
struct Pool<'a> {
    model: &'a Model,
    metric: &'a dyn Metric,
    norms: &'a Norms,
    scene: &'a Scene,
    minima: Vec<Critical>,
    origins: Vec<Origin>,
    saddles: Vec<Critical>,
}

impl Pool<'_> {
    /// The index of the minimum at `x`, if known.
    fn index(&self, x: &[f64]) -> Option<usize> {
        self.minima
            .iter()
            .position(|c| same_point(self.metric, &c.x, x))
    }

    /// Adds the minimum at `x` (found as `how`) if it is new and is one;
    /// whether it was added.
    fn add(&mut self, x: Vec<f64>, how: Origin) -> bool {
        if self.index(&x).is_some() {
            return false;
        }
        match deflation::critical(self.model, self.metric, x, String::new()) {
            Some(c) if c.unstable == 0 => {
                self.minima.push(c);
                self.origins.push(how);
                true
            }
            _ => false,
        }
    }

    /// Adds a critical point the deflation found: a minimum, or another.
    fn add_critical(&mut self, c: Critical) -> bool {
        if c.unstable == 0 {
            if self.index(&c.x).is_some() {
                return false;
            }
            self.origins.push(Origin::Deflation(c.found.clone()));
            self.minima.push(c);
            true
        } else {
            if !self
                .saddles
                .iter()
                .any(|s| same_point(self.metric, &s.x, &c.x))
            {
                self.saddles.push(c);
            }
            false
        }
    }

    /// The endpoint finder from `x0` on the scene's own mesh: a minimum, or
    /// `None`.
    fn relax(&self, x0: Vec<f64>) -> Option<Vec<f64>> {
        let r = minimize::relax(
            self.model.landscape(),
            self.norms,
            x0,
            &self.scene.solver,
            None::<Silent>,
        )
        .ok()?;
        (r.status.accepted() && r.is_minimum()).then_some(r.x)
    }

    /// The images under both maps of the minima from `from` on (and of the
    /// minima they add), relaxed; the number of minima added.
    fn images(&mut self, from: usize) -> usize {
        let before = self.minima.len();
        let mut k = from;
        while k < self.minima.len() {
            for map in Map::ALL {
                let image = map.apply(self.model, &self.minima[k].x);
                if self.index(&image).is_some() {
                    continue;
                }
                if let Some(x) = self.relax(image) {
                    self.add(x, Origin::Image(map, k));
                }
            }
            k += 1;
        }
        self.minima.len() - before
    }
}

/// Finds the minima of `scene` (the module's search) and the network of bands
/// between each and its `request.neighbours` nearest others.
pub fn run(scene: &Scene, request: &Request) -> Result<Network> {
    if scene.boundary.height.is_some() {
        return Err(Error::Refused(
            "minima does not support a height held by an axial force (the reduced model's presets b and c)".into(),
        ));
    }
    let model = Model::new(scene);
    let metric = model.metric(scene.r0)?;
    let norms = transition::solver_norms(scene, &model)?;
    let mut notes = vec![];
    let mut pool = Pool {
        model: &model,
        metric: &metric,
        norms: &norms,
        scene,
        minima: vec![],
        origins: vec![],
        saddles: vec![],
    };
    let mut report = Report {
        guesses: request.guesses.len(),
        settled: true,
        ..Report::default()
    };
    for r in scan::minima(scene, &model, &metric, &request.guesses) {
        pool.add(r.x, Origin::Guess(r.guess.to_string()));
    }
    report.from_guesses = pool.minima.len();
    if pool.minima.is_empty() {
        return Err(Error::Argument(
            "no guess relaxes to a minimum: give other --guesses".into(),
        ));
    }
    report.from_images += pool.images(0);
    let before = pool.minima.len();
    report.carried = carry(scene, &mut pool)?;
    report.from_images += pool.images(before);
    let settings = Settings {
        tol: scene.solver.gradient_tol,
        max_rounds: request.rounds,
        quiet_rounds: request.quiet,
        ..Settings::default()
    };
    let mut searched = 0;
    let mut edges: Vec<Edge> = vec![];
    let mut banded = 0;
    for pass in 1..=PASSES {
        // deflation from the minima not searched from yet (and, the first
        // time, from a few of the guesses themselves)
        let before = pool.minima.len();
        let mut searches: Vec<Vec<Vec<f64>>> = vec![];
        if pass == 1 {
            searches.push(deflation_guesses(scene, &model));
        }
        searches.push(
            pool.minima[searched..]
                .iter()
                .map(|c| c.x.clone())
                .collect(),
        );
        searched = pool.minima.len();
        for starts in searches {
            let minimizer = |x0: &[f64]| pool.relax(x0.to_vec());
            let found = deflation::search(&model, &metric, &starts, &minimizer, &settings);
            report.rounds += found.rounds;
            report.settled &= found.settled(&settings);
            for c in found.found {
                pool.add_critical(c);
            }
        }
        report.from_deflation += pool.minima.len() - before;
        report.from_images += pool.images(before);
        // bands from the minima not banded yet
        let before = pool.minima.len();
        report.passes = pass;
        let (from, k) = (banded, request.neighbours);
        bands(&mut pool, (from, k), &mut edges, &mut notes, &mut Silent)?;
        banded = before;
        let added = pool.minima.len() - before;
        report.from_bands += added;
        report.from_images += pool.images(before);
        report.closed = pool.minima.len() == before;
        if report.closed {
            break;
        }
    }
    finish(scene, &model, &metric, pool, edges, request, report, notes)
}

/// The network around the minima `seeds` (each with how it was found): the
/// seeds, their images, and the bands (chains) between each and its
/// `neighbours` nearest others and twins, with the minima those pass and find
/// beside their saddles (at most [`PASSES`] passes) — no scans, no
/// deflation. The network a band between two minima makes of the minima it
/// met. Its bands are followed by `observer`, whose stop (by a signal) ends
/// the search with [`Error::Stopped`].
pub fn around(
    scene: &Scene,
    seeds: Vec<(Vec<f64>, String)>,
    neighbours: usize,
    observer: &mut dyn BandObserver,
) -> Result<Network> {
    let model = Model::new(scene);
    let metric = model.metric(scene.r0)?;
    let norms = transition::solver_norms(scene, &model)?;
    let mut pool = Pool {
        model: &model,
        metric: &metric,
        norms: &norms,
        scene,
        minima: vec![],
        origins: vec![],
        saddles: vec![],
    };
    for (x, how) in seeds {
        pool.add(x, Origin::Given(how));
    }
    let mut report = Report {
        from_guesses: pool.minima.len(),
        settled: true,
        ..Report::default()
    };
    report.from_images = pool.images(0);
    let (mut edges, mut notes, mut banded) = (vec![], vec![], 0);
    for pass in 1..=PASSES {
        let before = pool.minima.len();
        report.passes = pass;
        bands(
            &mut pool,
            (banded, neighbours),
            &mut edges,
            &mut notes,
            observer,
        )?;
        banded = before;
        report.from_bands += pool.minima.len() - before;
        report.from_images += pool.images(before);
        report.closed = pool.minima.len() == before;
        if report.closed {
            break;
        }
    }
    let request = Request {
        guesses: vec![],
        neighbours,
        rounds: 0,
        quiet: 0,
    };
    finish(scene, &model, &metric, pool, edges, &request, report, notes)
}

/// The starts of deflated Newton besides the minima: the guesses of
/// [`DEFLATION_STARTS`] (shapes far from every minimum, from which deflated
/// Newton reaches critical points the endpoint finder does not).
fn deflation_guesses(scene: &Scene, model: &Model) -> Vec<Vec<f64>> {
    DEFLATION_STARTS
        .split(',')
        .filter_map(|g| g.parse::<Guess>().ok())
        .filter_map(|g| crate::jobs::guess::start(scene, model, &g).ok())
        .collect()
}

/// The guesses deflated Newton starts from besides the minima.
pub const DEFLATION_STARTS: &str =
    "compressed,cylinder,twist:0.5,twist:-0.5,twist:1,twist:-1,twist:2,twist:-2,twist:4,twist:-4,twist:8,twist:-8,bulge:0.3,bulge:-0.3";

/// The network from the pool: the minima in ascending energy with their
/// classes under the maps that are symmetries, the edges renumbered, the
/// tree.
#[allow(clippy::too_many_arguments)]
fn finish(
    scene: &Scene,
    model: &Model,
    metric: &dyn Metric,
    pool: Pool,
    edges: Vec<Edge>,
    request: &Request,
    report: Report,
    notes: Vec<String>,
) -> Result<Network> {
    let Pool {
        mut minima,
        origins,
        saddles,
        ..
    } = pool;
    let xs: Vec<Vec<f64>> = minima.iter().map(|c| c.x.clone()).collect();
    let symmetries: Vec<Map> = Map::ALL
        .into_iter()
        .filter(|m| m.is_symmetry(model, &xs))
        .collect();
    let energies: Vec<f64> = minima.iter().map(|c| c.energy).collect();
    let (order, rank) = ascending(&energies);
    for (c, o) in minima.iter_mut().zip(&origins) {
        c.found = o.describe(&rank);
    }
    let sorted: Vec<Critical> = order.iter().map(|&k| minima[k].clone()).collect();
    let sorted_xs: Vec<Vec<f64>> = sorted.iter().map(|c| c.x.clone()).collect();
    let maps: Vec<Box<dyn Fn(&[f64]) -> Vec<f64> + '_>> = symmetries
        .iter()
        .map(|&m| Box::new(move |x: &[f64]| m.apply(model, x)) as Box<dyn Fn(&[f64]) -> Vec<f64>>)
        .collect();
    let refs: Vec<deflation::Symmetry> = maps
        .iter()
        .map(|b| b.as_ref() as deflation::Symmetry)
        .collect();
    let class = deflation::classes(metric, &sorted_xs, &refs);
    let m = scene.output.samples_v;
    let vs: Vec<f64> = (0..m)
        .map(|i| scene.l0 * i as f64 / (m - 1) as f64)
        .collect();
    let checks: Vec<Option<crate::jobs::stability::Stability>> = if scene.stability.modes > 0 {
        sorted
            .iter()
            .map(|c| crate::jobs::stability::check(scene, model, &c.x).map(Some))
            .collect::<Result<_>>()?
    } else {
        vec![None; sorted.len()]
    };
    let minima: Vec<Minimum> = sorted
        .into_iter()
        .zip(class)
        .zip(checks)
        .map(|((c, class), stability)| {
            let surface = model.surface(&c.x, &vs)?;
            Ok(Minimum {
                coefficients: model.dofs().fields_of(&c.x),
                end_rotation: surface[m - 1].psi[0],
                folds_back: surface.iter().any(|p| p.z[1] < 0.0),
                critical: c,
                class,
                stability,
            })
        })
        .collect::<Result<_>>()?;
    let edges: Vec<Edge> = edges.into_iter().map(|e| e.renumbered(&rank)).collect();
    Ok(Network::new(
        scene,
        request.guesses.iter().map(|g| g.to_string()).collect(),
        minima,
        saddles,
        edges,
        symmetries,
        report,
        notes,
    ))
}

/// Where the scene's bending and twist moduli are uneven (the largest over 10
/// × the smallest), the minima of the scene with all three at the smallest,
/// carried to the scene's values by relaxing each at 12 geometric steps; the
/// number of minima added.
fn carry(scene: &Scene, pool: &mut Pool) -> Result<usize> {
    let m = scene.moduli;
    let (low, high) = (m.b1.min(m.b2).min(m.t), m.b1.max(m.b2).max(m.t));
    if !(low > 0.0 && high > 10.0 * low) {
        return Ok(0);
    }
    const STEPS: usize = 12;
    let at = |s: f64| {
        let mut sc = scene.clone();
        let f = |v: f64| low * (v / low).powf(s);
        sc.moduli.b1 = f(m.b1);
        sc.moduli.b2 = f(m.b2);
        sc.moduli.t = f(m.t);
        sc
    };
    let soft = at(0.0);
    let soft_model = Model::new(&soft);
    let soft_metric = soft_model.metric(scene.r0)?;
    let guesses = scan::parse_families(DEFAULT_GUESSES)?;
    let start = scan::minima(&soft, &soft_model, &soft_metric, &guesses);
    let stages: Vec<(Model, Norms, Scene)> = (1..STEPS)
        .map(|k| {
            let sc = at(k as f64 / STEPS as f64);
            let model = Model::new(&sc);
            let norms = transition::solver_norms(&sc, &model)?;
            Ok((model, norms, sc))
        })
        .collect::<Result<_>>()?;
    let before = pool.minima.len();
    for r in start {
        let mut x = r.x;
        let carried = stages.iter().all(|(model, norms, sc)| {
            match minimize::relax(
                model.landscape(),
                norms,
                x.clone(),
                &sc.solver,
                None::<Silent>,
            ) {
                Ok(rel) if rel.status.accepted() => {
                    x = rel.x;
                    true
                }
                _ => false,
            }
        });
        if carried {
            if let Some(y) = pool.relax(x) {
                pool.add(y, Origin::Carried(low));
            }
        }
    }
    Ok(pool.minima.len() - before)
}

/// The image of each minimum of `pool` under each map of `maps` among the
/// minima (`None` where it is not one of them).
fn twins(pool: &Pool, maps: &[Map]) -> Vec<Vec<Option<usize>>> {
    maps.iter()
        .map(|m| {
            pool.minima
                .iter()
                .map(|c| pool.index(&m.apply(pool.model, &c.x)))
                .collect()
        })
        .collect()
}

/// The bands (chains) from each minimum from `from` on to its twins under the
/// maps that are symmetries and to its `k` nearest others (none at all for
/// `k = 0`), each pair once
/// (pairs banded before left out): their converged segments are `edges`, the
/// minima they pass and those beside their saddles join the pool. A pair whose
/// image under a symmetry has an edge gets that edge's barriers instead of a
/// band of its own.
fn bands(
    pool: &mut Pool,
    (from, k): (usize, usize),
    edges: &mut Vec<Edge>,
    notes: &mut Vec<String>,
    observer: &mut dyn BandObserver,
) -> Result<()> {
    let n = pool.minima.len();
    if k == 0 {
        return Ok(());
    }
    let xs: Vec<Vec<f64>> = pool.minima.iter().map(|c| c.x.clone()).collect();
    let maps: Vec<Map> = Map::ALL
        .into_iter()
        .filter(|m| m.is_symmetry(pool.model, &xs))
        .collect();
    let twins = twins(pool, &maps);
    let distance = |i: usize, j: usize| pool.metric.norm(&axpy(&xs[i], -1.0, &xs[j]));
    let mut pairs: Vec<(usize, usize)> = vec![];
    let mut push = |pair: (usize, usize)| {
        let pair = (pair.0.min(pair.1), pair.0.max(pair.1));
        if pair.0 != pair.1 && !pairs.contains(&pair) {
            pairs.push(pair);
        }
    };
    for i in from..n {
        for t in &twins {
            if let Some(j) = t[i] {
                push((i, j));
            }
        }
        let mut others: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        others.sort_by(|&a, &b| distance(i, a).total_cmp(&distance(i, b)));
        for &j in others.iter().take(k) {
            push((i, j));
        }
    }
    pairs.sort_unstable();
    for (i, j) in pairs {
        if let Some(e) = image_edge(pool.model, edges, (&maps, &twins), i, j) {
            edges.push(e);
            continue;
        }
        band(pool, (i, j), (edges, notes), observer)?;
    }
    Ok(())
}

/// The edge `i – j` as the image under a symmetry (`maps`, with each
/// minimum's image under it in `twins`) of an edge there is, its band mapped.
fn image_edge(
    model: &Model,
    edges: &[Edge],
    (maps, twins): (&[Map], &[Vec<Option<usize>>]),
    i: usize,
    j: usize,
) -> Option<Edge> {
    for (map, t) in maps.iter().zip(twins) {
        for e in edges.iter().filter(|e| e.mirrored.is_none()) {
            let (a, b) = (
                t.get(e.from).copied().flatten(),
                t.get(e.to).copied().flatten(),
            );
            let forward = (a, b) == (Some(i), Some(j));
            if forward || (a, b) == (Some(j), Some(i)) {
                let mut band: Vec<Vec<f64>> = e.band.iter().map(|x| map.apply(model, x)).collect();
                if !forward {
                    band.reverse();
                }
                return Some(Edge {
                    from: i,
                    to: j,
                    forward: if forward { e.forward } else { e.backward },
                    backward: if forward { e.backward } else { e.forward },
                    mirrored: Some((e.from, e.to)),
                    band,
                    ..e.clone()
                });
            }
        }
    }
    None
}

/// The chain from minimum `i` to `j`: its converged segments as edges, the
/// minima it passes and those on both sides of its saddles added to the pool.
fn band(
    pool: &mut Pool,
    (i, j): (usize, usize),
    (edges, notes): (&mut Vec<Edge>, &mut Vec<String>),
    observer: &mut dyn BandObserver,
) -> Result<()> {
    let (scene, model) = (pool.scene, pool.model);
    let end = |k: usize| {
        transition::endpoint_at(
            scene,
            model,
            pool.minima[k].x.clone(),
            format!("minimum {k}"),
            None::<Silent>,
        )
    };
    let c = match end(i)
        .and_then(|a| Ok((a, end(j)?)))
        .and_then(|(a, b)| chain::run(scene, model, &a, &b, None, observer))
    {
        Ok(c) => c,
        Err(Error::Stopped) => return Err(Error::Stopped),
        Err(e) => {
            notes.push(format!("band {i} - {j} failed: {e}"));
            return Ok(());
        }
    };
    // the chain's minima among the pool's (its intermediate ones added)
    let at: Vec<usize> = c
        .minima
        .iter()
        .map(|m| {
            let x = &m.relaxation.x;
            pool.index(x).unwrap_or_else(|| {
                pool.add(x.clone(), Origin::Passed(i, j));
                pool.index(x).unwrap_or(i)
            })
        })
        .collect();
    for (s, t) in c.segments.iter().enumerate() {
        let (a, b) = (at[s], at[s + 1]);
        if !t.band.converged {
            notes.push(format!(
                "band {a} - {b} (of {i} - {j}) did not converge ({} iterations: {}); no barrier is kept",
                t.band.iterations, t.band.reason
            ));
            continue;
        }
        edges.push(Edge::of_segment(t, (a, b)));
        for pushed in beside_saddle(t) {
            if let Some(x) = pool.relax(pushed) {
                pool.add(x, Origin::Beside(a, b));
            }
        }
    }
    Ok(())
}
