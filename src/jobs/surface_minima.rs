//! The `minima` job on a scene with `discretization.n_u` (shapes without
//! axial symmetry, issue 40): the minima the 2-D model reaches and the bands
//! between neighbours, by the search of [`crate::jobs::minima`] less the
//! parts that belong to the axisymmetric model (the flip and the carrying
//! through even moduli):
//!
//! 1. **guesses** ([`SurfaceGuess`]: axisymmetric guesses embedded,
//!    `mode:M:A`, saved 2-D shapes) relaxed by the 2-D endpoint finder;
//! 2. **mirror images** ([`SurfaceModel::mirrored`]) of every minimum,
//!    relaxed: its twin where the mirror is a symmetry, a nearby start
//!    where it is not;
//! 3. **deflation** ([`crate::numerics::deflation`]) from every minimum and
//!    the guesses' starts, round after round until `quiet` rounds in a row
//!    find nothing new;
//! 4. **bands** (2-D chains, [`crate::jobs::surface_band`]) from each
//!    minimum to its mirror twin and its nearest others; the minima they
//!    pass and those beside their saddles go through 2 to 4 again (at most
//!    [`PASSES`] passes).
//!
//! **No state the rule or the mesh does not resolve is a minimum here:**
//! every state is re-evaluated on the finer rule and turned half a knot
//! spacing ([`SurfaceModel::rule_check`]); one that differs by more than
//! [`RULE_TOLERANCE`] either way is set aside with a note, and so is a
//! band that passes one (its barrier is the mesh's).
//!
//! **Turned copies are one minimum.** Where the actuation does not depend
//! on `u`, every rotation about the axis is a symmetry of the continuum: a
//! non-axisymmetric minimum is one of a circle of them, of which the mesh
//! pins some. A minimum is a turned copy of a known one where their energies
//! agree to [`RULE_TOLERANCE`] relative and the known one turned by the best
//! angle ([`best_turn`]) lies within [`ORBIT`](crate::jobs::turns::ORBIT) of it, relative to its
//! non-axisymmetric part; the copies are counted, not kept. The same holds
//! for the saddles: one on a minimum's circle (where the mesh pins the
//! circle's states, minima and saddles alternate) counts as the minimum's
//! copy, and turned copies of one saddle are listed once.

use crate::error::{Error, Result};
use crate::jobs::chain::Segments;
use crate::jobs::minima::{ascending, beside_saddle, Edge, Network, Report, PASSES};
use crate::jobs::surface::{self, SurfaceGuess, RULE_TOLERANCE};
use crate::jobs::surface_band::{self, Start, Surface, SurfacePath};
use crate::jobs::turns::best_turn;
use crate::model::surface::{RuleCheck, SurfaceModel};
use crate::numerics::deflation::{self, Critical, Settings};
use crate::numerics::metric::{same_point, BandedMetric, Metric};
use crate::numerics::minimize::{self, Norms};
use crate::numerics::neb::BandObserver;
use crate::numerics::vector::axpy;
use crate::numerics::Silent;
use crate::scene::Scene;
use rayon::prelude::*;

/// The guesses `minima` starts from on a 2-D scene unless told otherwise:
/// the axisymmetric states and the lowest modes 1 and 2 of the compressed
/// one (a family of 161 twists, as on axisymmetric scenes, would cost 161
/// 2-D relaxations).
pub const SURFACE_GUESSES: &str = "compressed,cylinder,twist:-2,twist:2,mode:1:0.05,mode:2:0.05";

/// What `minima` asks for on a 2-D scene.
pub struct SurfaceRequest {
    pub guesses: Vec<SurfaceGuess>,
    /// Bands from each minimum to its this many nearest others (0: none).
    pub neighbours: usize,
    /// Rounds of deflated Newton at most.
    pub rounds: usize,
    /// The deflation stops after this many rounds in a row found nothing new.
    pub quiet: usize,
}

/// A minimum of a 2-D network.
#[derive(Clone, Debug)]
pub struct SurfaceMinimum {
    pub critical: Critical,
    /// Minima the mirror maps onto each other (where it is a symmetry)
    /// share a class.
    pub class: usize,
    /// `ψ(L0)` averaged over `u` (rad).
    pub end_rotation: f64,
    /// Full 2-D coefficient arrays `[r, ψ, z]`, each `n_v n_u` (index
    /// `jv n_u + iu`).
    pub coefficients: [Vec<f64>; 3],
    /// Its re-evaluation on the finer rule and turned.
    pub rule: RuleCheck,
    /// Turned copies of it the search met (and did not keep).
    pub turned_copies: usize,
}

impl crate::jobs::minima::NetworkMinimum for SurfaceMinimum {
    fn critical(&self) -> &Critical {
        &self.critical
    }
}

/// The minima of a 2-D scene, its other critical points (the resolved
/// ones), and the bands between neighbours; its symmetries `mirror`
/// (discrete, joins classes) and `turn` (every rotation about the axis:
/// turned copies are one minimum).
pub type SurfaceNetwork = Network<SurfaceMinimum, &'static str>;

/// A minimum found, with its check and how it was found.
struct Found {
    critical: Critical,
    rule: RuleCheck,
    copies: usize,
}

/// The minima found so far (each once, turned copies counted), the other
/// critical points, and the states set aside as unresolved.
struct Pool<'a> {
    scene: &'a Scene,
    surface: &'a SurfaceModel,
    metric: &'a BandedMetric,
    norms: &'a Norms,
    /// Whether every rotation about the axis is a symmetry (the actuation
    /// does not depend on `u`).
    turns: bool,
    minima: Vec<Found>,
    saddles: Vec<Critical>,
    /// The states set aside and their energies.
    set_aside: Vec<(Vec<f64>, f64)>,
    /// Pairs of minima whose band is known (the straight band of
    /// [`around`] and its segments): not banded again.
    banded: Vec<(usize, usize)>,
    notes: Vec<String>,
}

impl<'a> Pool<'a> {
    /// An empty pool of the 2-D model `surface` of `scene`.
    fn new(
        scene: &'a Scene,
        surface: &'a SurfaceModel,
        metric: &'a BandedMetric,
        norms: &'a Norms,
    ) -> Self {
        Pool {
            scene,
            surface,
            metric,
            norms,
            turns: !scene.actuation_depends_on_u(),
            minima: vec![],
            saddles: vec![],
            set_aside: vec![],
            banded: vec![],
            notes: vec![],
        }
    }

    /// The index of the minimum at `x` (or of which `x` is a turned copy),
    /// and whether `x` is a copy.
    fn index(&self, x: &[f64]) -> Option<(usize, bool)> {
        if let Some(i) = self
            .minima
            .iter()
            .position(|f| same_point(self.metric, &f.critical.x, x))
        {
            return Some((i, false));
        }
        let known: Vec<&Critical> = self.minima.iter().map(|f| &f.critical).collect();
        self.turned_copy(&known, x).map(|i| (i, true))
    }

    /// Where every turn is a symmetry, the index among `known` of the
    /// critical point of which `x` is a turned copy: energies within
    /// [`RULE_TOLERANCE`], within [`ORBIT`](crate::jobs::turns::ORBIT) up to the best turn.
    fn turned_copy(&self, known: &[&Critical], x: &[f64]) -> Option<usize> {
        if !self.turns {
            return None;
        }
        let energy = crate::numerics::landscape::Landscape::energy(self.surface, x)?;
        known.iter().position(|c| {
            (energy - c.energy).abs() <= RULE_TOLERANCE * c.energy.abs()
                && best_turn(self.surface, self.metric, &c.x, x).is_some_and(|t| t.copies())
        })
    }

    /// The resolution check of `x` (found as `how`), or a note why it is
    /// set aside (not resolved by the rule or the mesh, or singular): once
    /// for each state, and where every turn is a symmetry once for the
    /// states of one energy (to 1e-9 relative: the cyclic shifts of one).
    fn resolved(&mut self, x: &[f64], how: &str, energy: f64) -> Option<RuleCheck> {
        let noted = self.set_aside.iter().any(|(y, e)| {
            same_point(self.metric, x, y) || (self.turns && (e - energy).abs() <= 1e-9 * e.abs())
        });
        if noted {
            return None;
        }
        let why = match self.surface.rule_check(x, self.scene) {
            Ok(rule) => match rule
                .unresolved(RULE_TOLERANCE)
                .or_else(|| rule.turn_warning(RULE_TOLERANCE))
            {
                None => return Some(rule),
                Some(why) => why,
            },
            Err(e) => e.to_string(),
        };
        self.notes.push(format!(
            "a critical point ({how}, E = {energy:.10}) is set aside: {why}"
        ));
        self.set_aside.push((x.to_vec(), energy));
        None
    }

    /// Adds the critical point `c` (a minimum or another) if it is new and
    /// resolved; whether a minimum was added.
    fn add_critical(&mut self, c: Critical) -> bool {
        if c.unstable > 0 {
            // a saddle on a minimum's circle of turned copies (where the mesh
            // pins them, minima and saddles alternate) is one of its copies
            if let Some((i, true)) = self.index(&c.x) {
                self.minima[i].copies += 1;
                return false;
            }
            let saddles: Vec<&Critical> = self.saddles.iter().collect();
            let known = saddles.iter().any(|s| same_point(self.metric, &s.x, &c.x))
                || self.turned_copy(&saddles, &c.x).is_some();
            if !known && self.resolved(&c.x, &c.found, c.energy).is_some() {
                self.saddles.push(c);
            }
            return false;
        }
        if let Some((i, copy)) = self.index(&c.x) {
            self.minima[i].copies += usize::from(copy);
            return false;
        }
        self.push_minimum(c)
    }

    /// Adds the minimum `c`, known to be new, if it is resolved; whether it
    /// was added.
    fn push_minimum(&mut self, c: Critical) -> bool {
        let Some(rule) = self.resolved(&c.x, &c.found, c.energy) else {
            return false;
        };
        self.minima.push(Found {
            critical: c,
            rule,
            copies: 0,
        });
        true
    }

    /// Adds the minimum at `x` (found as `how`) if it is new, resolved and
    /// one by the Hessian's inertia; whether it was added.
    fn add(&mut self, x: Vec<f64>, how: String) -> bool {
        if let Some((i, copy)) = self.index(&x) {
            self.minima[i].copies += usize::from(copy);
            return false;
        }
        match deflation::critical(self.surface, self.metric, x, how) {
            Some(c) if c.unstable == 0 => self.push_minimum(c),
            _ => false,
        }
    }

    /// The 2-D endpoint finder from `x0`: a minimum (converged, positive
    /// definite, admissible), or `None`.
    fn relax(&self, x0: Vec<f64>) -> Option<Vec<f64>> {
        let r = minimize::relax(
            self.surface,
            self.norms,
            x0,
            &self.scene.solver,
            None::<Silent>,
        )
        .ok()?;
        (r.status.accepted() && r.is_minimum() && self.surface.check_admissible(&r.x).is_ok())
            .then_some(r.x)
    }

    /// The mirror images of the minima from `from` on (and of those they
    /// add), relaxed; the number of minima added.
    fn images(&mut self, from: usize) -> usize {
        let before = self.minima.len();
        let mut k = from;
        while k < self.minima.len() {
            let image = self.surface.mirrored(&self.minima[k].critical.x);
            if self.index(&image).is_none() {
                if let Some(x) = self.relax(image) {
                    self.add(x, format!("mirror image of minimum {k}"));
                }
            }
            k += 1;
        }
        self.minima.len() - before
    }
}

/// Finds the minima of the 2-D scene `scene` (the module's search) and the
/// bands between each and its `request.neighbours` nearest others.
pub fn run(scene: &Scene, request: &SurfaceRequest) -> Result<SurfaceNetwork> {
    let surface = SurfaceModel::new(scene)?;
    if request.neighbours > 0 {
        // a band setting the 2-D band refuses, refused before the search
        Surface::new(scene, &surface)?;
    }
    let metric = surface.metric()?;
    let norms = surface.norms()?;
    let mut pool = Pool::new(scene, &surface, &metric, &norms);
    let starts = guess_starts(&mut pool, &request.guesses);
    if pool.minima.is_empty() {
        return Err(Error::Argument(format!(
            "no guess relaxes to a resolved minimum of the 2-D scene: give other --guesses{}",
            pool.notes
                .first()
                .map_or(String::new(), |n| format!(" (first: {n})"))
        )));
    }
    let report = Report {
        guesses: request.guesses.len(),
        from_guesses: pool.minima.len(),
        settled: true,
        ..Report::default()
    };
    let guesses = request.guesses.iter().map(|g| g.to_string()).collect();
    let (pool, edges, report) = searched(pool, starts, request, (vec![], report), &mut Silent)?;
    Ok(finish(pool, edges, guesses, report))
}

/// The network of the 2-D model `surface` of `scene` around the minima
/// `seeds` (each with how it was found; one the rule or the mesh does not
/// resolve is set aside with a note) and the straight band between two of
/// them where given, `straight` (from its first minimum to its last; its
/// converged segments are edges, and neither its ends' pair nor a
/// segment's is banded again): the seeds, their mirror images, and the bands (2-D
/// chains) between each and its `neighbours` nearest others and its mirror
/// twin, with the minima those pass and find beside their saddles (at most
/// [`PASSES`] passes); no deflation. The network a 2-D band makes of the
/// minima it met ([`crate::jobs::surface_lowest`]). Its bands are followed
/// by `observer`, whose stop (by a signal) ends the search with
/// [`Error::Stopped`].
pub fn around(
    scene: &Scene,
    surface: &SurfaceModel,
    seeds: Vec<(Vec<f64>, String)>,
    neighbours: usize,
    straight: Option<&SurfacePath>,
    observer: &mut dyn BandObserver,
) -> Result<SurfaceNetwork> {
    Surface::new(scene, surface)?;
    let metric = surface.metric()?;
    let norms = surface.norms()?;
    let mut pool = Pool::new(scene, surface, &metric, &norms);
    for (x, how) in seeds {
        pool.add(x, how);
    }
    let report = Report {
        from_guesses: pool.minima.len(),
        settled: true,
        ..Report::default()
    };
    let mut edges = vec![];
    if let Some(straight) = straight {
        banded(&mut pool, straight, &mut edges);
    }
    let request = SurfaceRequest {
        guesses: vec![],
        neighbours,
        rounds: 0,
        quiet: 0,
    };
    let (pool, edges, report) = searched(pool, vec![], &request, (edges, report), observer)?;
    Ok(finish(pool, edges, vec![], report))
}

/// The straight band `straight` between two minima of the pool recorded
/// ([`record`]; nothing where an end is not among them), and the pairs of
/// minima it joins (its ends, each segment's) marked banded.
fn banded(pool: &mut Pool, straight: &SurfacePath, edges: &mut Vec<Edge>) {
    let minima = &straight.chain.minima;
    let index = |pool: &Pool, k: usize| pool.index(&minima[k].relaxation.x).map(|(i, _)| i);
    let (Some(i), Some(j)) = (index(pool, 0), index(pool, minima.len() - 1)) else {
        return;
    };
    let at = record(pool, (i, j), straight, edges);
    let pair = |a: usize, b: usize| (a.min(b), a.max(b));
    pool.banded.push(pair(i, j));
    for w in at.windows(2) {
        if let [Some(a), Some(b)] = *w {
            pool.banded.push(pair(a, b));
        }
    }
}

/// Steps 2 to 4 of the search from the minima in `pool`: their mirror
/// images, then pass after pass (at most [`PASSES`]) deflation from
/// `starts` (the first pass) and the minima new to the pass (none where
/// `request.rounds` is 0) and bands to `request.neighbours` nearest others,
/// until a pass finds no new minimum; the pool, and the `edges` and
/// `report` given filled in. The bands are followed by `observer`; its stop
/// ends the search ([`Error::Stopped`]).
fn searched<'a>(
    mut pool: Pool<'a>,
    starts: Vec<Vec<f64>>,
    request: &SurfaceRequest,
    (mut edges, mut report): (Vec<Edge>, Report),
    observer: &mut dyn BandObserver,
) -> Result<(Pool<'a>, Vec<Edge>, Report)> {
    let (surface, metric) = (pool.surface, pool.metric);
    report.from_images += pool.images(0);
    let settings = Settings {
        tol: pool.scene.solver.gradient_tol,
        max_rounds: request.rounds,
        quiet_rounds: request.quiet,
        ..Settings::default()
    };
    let (mut searched, mut banded) = (0, 0);
    for pass in 1..=PASSES {
        let before = pool.minima.len();
        let mut from: Vec<Vec<f64>> = if pass == 1 { starts.clone() } else { vec![] };
        from.extend(pool.minima[searched..].iter().map(|f| f.critical.x.clone()));
        searched = pool.minima.len();
        if request.rounds > 0 {
            let minimizer = |x0: &[f64]| pool.relax(x0.to_vec());
            let found = deflation::search(surface, metric, &from, &minimizer, &settings);
            report.rounds += found.rounds;
            report.settled &= found.settled(&settings);
            for c in found.found {
                pool.add_critical(c);
            }
        }
        report.from_deflation += pool.minima.len() - before;
        report.from_images += pool.images(before);
        let before = pool.minima.len();
        report.passes = pass;
        bands(
            &mut pool,
            (banded, request.neighbours),
            &mut edges,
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
    Ok((pool, edges, report))
}

/// Each guess's start, relaxed (in parallel) and added to the pool; the
/// starts (deflation's, besides the minima). A guess that gives no start
/// or no minimum is noted.
fn guess_starts(pool: &mut Pool, guesses: &[SurfaceGuess]) -> Vec<Vec<f64>> {
    let (scene, surface) = (pool.scene, pool.surface);
    let shared: &Pool = pool;
    let relaxed: Vec<(String, Result<Vec<f64>>, Option<Vec<f64>>)> = guesses
        .par_iter()
        .map(|g| {
            let y0 = surface::start(scene, surface, g);
            let x = y0.as_ref().ok().and_then(|y| shared.relax(y.clone()));
            (g.to_string(), y0, x)
        })
        .collect();
    let mut starts = vec![];
    for (name, y0, x) in relaxed {
        match (y0, x) {
            (Err(e), _) => pool.notes.push(format!("guess {name} gives no start: {e}")),
            (Ok(y0), x) => {
                starts.push(y0);
                match x {
                    Some(x) => {
                        pool.add(x, format!("guess {name}"));
                    }
                    None => pool
                        .notes
                        .push(format!("guess {name} relaxes to no minimum")),
                }
            }
        }
    }
    starts
}

/// The bands (2-D chains) from each minimum from `from` on to its mirror
/// twin and to its `k` nearest others (none for `k = 0`), each pair once
/// (pairs banded before left out).
fn bands(
    pool: &mut Pool,
    (from, k): (usize, usize),
    edges: &mut Vec<Edge>,
    observer: &mut dyn BandObserver,
) -> Result<()> {
    let n = pool.minima.len();
    if k == 0 {
        return Ok(());
    }
    let xs: Vec<Vec<f64>> = pool.minima.iter().map(|f| f.critical.x.clone()).collect();
    let twin = |i: usize| pool.index(&pool.surface.mirrored(&xs[i])).map(|(j, _)| j);
    let distance = |i: usize, j: usize| pool.metric.norm(&axpy(&xs[i], -1.0, &xs[j]));
    let mut pairs: Vec<(usize, usize)> = vec![];
    let mut push = |(a, b): (usize, usize)| {
        let pair = (a.min(b), a.max(b));
        if a != b && !pairs.contains(&pair) && !pool.banded.contains(&pair) {
            pairs.push(pair);
        }
    };
    for i in from..n {
        if let Some(j) = twin(i) {
            push((i, j));
        }
        let mut others: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        others.sort_by(|&a, &b| distance(i, a).total_cmp(&distance(i, b)));
        for &j in others.iter().take(k) {
            push((i, j));
        }
    }
    pairs.sort_unstable();
    for pair in pairs {
        band(pool, pair, edges, observer)?;
    }
    Ok(())
}

/// The 2-D chain from minimum `i` to `j`, recorded ([`record`]); followed
/// by `observer`, whose stop passes through.
fn band(
    pool: &mut Pool,
    (i, j): (usize, usize),
    edges: &mut Vec<Edge>,
    observer: &mut dyn BandObserver,
) -> Result<()> {
    let (scene, surface) = (pool.scene, pool.surface);
    let path = Surface::new(scene, surface).and_then(|segments| {
        let end = |k: usize| {
            segments.minimum_at(pool.minima[k].critical.x.clone(), format!("minimum {k}"))
        };
        let (a, b) = (end(i)?, end(j)?);
        surface_band::run(scene, surface, (&a, &b), Start::Straight, observer)
    });
    let path = match path {
        Ok(p) => p,
        Err(Error::Stopped) => return Err(Error::Stopped),
        Err(e) => {
            pool.notes.push(format!("band {i} - {j} failed: {e}"));
            return Ok(());
        }
    };
    record(pool, (i, j), &path, edges);
    Ok(())
}

/// The 2-D chain `path` from minimum `i` to `j` of the pool: its converged
/// segments as edges (none where an image of the path is not resolved),
/// the minima it passes and those beside its saddles added to the pool;
/// the pool's index of each minimum along it (`None` for one set aside).
fn record(
    pool: &mut Pool,
    (i, j): (usize, usize),
    path: &SurfacePath,
    edges: &mut Vec<Edge>,
) -> Vec<Option<usize>> {
    let c = &path.chain;
    let at: Vec<Option<usize>> = c
        .minima
        .iter()
        .map(|m| {
            let x = &m.relaxation.x;
            if pool.index(x).is_none() {
                pool.add(x.clone(), format!("passed by band {i} - {j}"));
            }
            pool.index(x).map(|(k, _)| k)
        })
        .collect();
    let unresolved = path.rules.iter().find_map(|r| {
        r.unresolved(RULE_TOLERANCE)
            .or_else(|| r.turn_warning(RULE_TOLERANCE))
    });
    if let Some(why) = &unresolved {
        pool.notes.push(format!(
            "band {i} - {j} passes a state the rule or the mesh does not resolve ({why}): no barrier is kept"
        ));
    }
    for (s, t) in c.segments.iter().enumerate() {
        let (Some(a), Some(b)) = (at[s], at[s + 1]) else {
            continue;
        };
        if !t.band.converged {
            pool.notes.push(format!(
                "band {a} - {b} (of {i} - {j}) did not converge ({} iterations: {}); no barrier is kept",
                t.band.iterations, t.band.reason
            ));
            continue;
        }
        if unresolved.is_none() {
            edges.push(Edge::of_segment(t, (a, b)));
        }
        for pushed in beside_saddle(t) {
            if let Some(x) = pool.relax(pushed) {
                pool.add(x, format!("beside the saddle of band {a} - {b}"));
            }
        }
    }
    at
}

/// The network from the pool: the minima ascending in energy with their
/// classes under the mirror (where it is a symmetry), the edges renumbered,
/// the tree.
fn finish(pool: Pool, edges: Vec<Edge>, guesses: Vec<String>, report: Report) -> SurfaceNetwork {
    let Pool {
        scene,
        surface,
        metric,
        turns,
        minima,
        saddles,
        notes,
        ..
    } = pool;
    let xs: Vec<Vec<f64>> = minima.iter().map(|f| f.critical.x.clone()).collect();
    let mirror = !xs.is_empty() && surface.mirror_is_symmetry(&xs);
    let energies: Vec<f64> = minima.iter().map(|f| f.critical.energy).collect();
    let (order, rank) = ascending(&energies);
    let sorted: Vec<&Found> = order.iter().map(|&k| &minima[k]).collect();
    let sorted_xs: Vec<Vec<f64>> = sorted.iter().map(|f| f.critical.x.clone()).collect();
    let reflect = |x: &[f64]| surface.mirrored(x);
    let maps: Vec<deflation::Symmetry> = if mirror {
        vec![&reflect as deflation::Symmetry]
    } else {
        vec![]
    };
    let class = deflation::classes(metric, &sorted_xs, &maps);
    let renumber = |s: &str| renumbered(s, &rank);
    let minima: Vec<SurfaceMinimum> = sorted
        .into_iter()
        .zip(class)
        .map(|(f, class)| SurfaceMinimum {
            critical: Critical {
                found: renumber(&f.critical.found),
                ..f.critical.clone()
            },
            class,
            end_rotation: end_rotation(surface, &f.critical.x),
            coefficients: surface.coefficients(&f.critical.x),
            rule: f.rule,
            turned_copies: f.copies,
        })
        .collect();
    let edges: Vec<Edge> = edges.into_iter().map(|e| e.renumbered(&rank)).collect();
    let mut symmetries = vec![];
    if mirror {
        symmetries.push("mirror");
    }
    if turns {
        symmetries.push("turn");
    }
    Network::new(
        scene, guesses, minima, saddles, edges, symmetries, report, notes,
    )
}

/// `ψ(L0)` of the state `x` averaged over `u`: the mean of the last ring
/// of `ψ`'s coefficients (clamped in `v`, so the ring is the end's values;
/// the mean of a uniform periodic spline's coefficients is its mean).
fn end_rotation(surface: &SurfaceModel, x: &[f64]) -> f64 {
    let n_u = surface.n_u();
    let psi = &surface.coefficients(x)[1];
    psi[psi.len() - n_u..].iter().sum::<f64>() / n_u as f64
}

/// `how` (an account of how a minimum was found, naming minima by their
/// order of discovery as `minimum K` or `band A - B`) with those numbers
/// made the network's (ascending energy: `rank`).
fn renumbered(how: &str, rank: &[usize]) -> String {
    let mut out = String::new();
    let mut rest = how;
    while let Some(at) = rest.find(|c: char| c.is_ascii_digit()) {
        let (head, tail) = rest.split_at(at);
        let len = tail
            .find(|c: char| !c.is_ascii_digit())
            .unwrap_or(tail.len());
        let number: usize = tail[..len].parse().unwrap_or(usize::MAX);
        let names_minimum =
            head.ends_with("minimum ") || head.ends_with("band ") || head.ends_with(" - ");
        out += head;
        match rank.get(number) {
            Some(r) if names_minimum => out += &r.to_string(),
            _ => out += &tail[..len],
        }
        rest = &tail[len..];
    }
    out + rest
}
