//! The `minima` job: the distinct minima of a scene from a set of guesses plus
//! deflation ([`crate::numerics::deflation`]), completed by their mirror images
//! and grouped into classes under the mirror `ψ → −ψ` where that is a symmetry
//! of the scene (the fixed coefficients of `ψ` are zero and the energy of every
//! minimum found is that of its image to `1e-10`), and a band between each
//! minimum and its nearest neighbours: a transition network.

use crate::error::{Error, Result};
use crate::jobs::guess::{self, Guess};
use crate::jobs::transition;
use crate::model::Model;
use crate::numerics::deflation::{self, Critical, Settings};
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use crate::numerics::minimize;
use crate::scene::{ModelKind, Scene};

/// The guesses `minima` starts from unless told otherwise.
pub const DEFAULT_GUESSES: &str =
    "compressed,cylinder,twist:0.5,twist:-0.5,twist:1,twist:-1,twist:2,twist:-2,twist:4,twist:-4,twist:8,twist:-8,bulge:0.3,bulge:-0.3";

/// What `minima` asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    pub guesses: Vec<Guess>,
    /// Bands from each minimum to its this many nearest others.
    pub neighbours: usize,
    /// Rounds of deflated Newton at most.
    pub rounds: usize,
}

/// A minimum of the network.
#[derive(Clone, Debug)]
pub struct Minimum {
    pub critical: Critical,
    /// Its class: minima equal up to the mirror share one.
    pub class: usize,
    /// `ψ(L0)` (rad).
    pub end_rotation: f64,
    /// Full coefficient arrays `[field][i]`.
    pub coefficients: Vec<Vec<f64>>,
    /// Whether its profile turns back along the axis (`z' < 0` at one of the
    /// scene's `output.samples_v` points): a fold that may pass through itself,
    /// which the energy does not forbid.
    pub folds_back: bool,
}

/// A converged band between two minima.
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
    /// The band (from, to) this one is the mirror image of, where its barriers
    /// are that band's by symmetry (and no band of its own was run).
    pub mirrored: Option<(usize, usize)>,
}

/// A scene's minima, its other critical points found on the way, and the
/// bands between neighbouring minima.
#[derive(Clone, Debug)]
pub struct Network {
    pub scene: Scene,
    pub guesses: Vec<String>,
    /// Ascending in energy.
    pub minima: Vec<Minimum>,
    /// The critical points with unstable directions, ascending in energy.
    pub saddles: Vec<Critical>,
    pub edges: Vec<Edge>,
    /// Whether the mirror `ψ → −ψ` is a symmetry of the scene (it joins classes
    /// only then).
    pub mirror: bool,
    /// Guesses that gave no start (with the reason) and bands that failed.
    pub notes: Vec<String>,
}

/// The mirror `ψ → −ψ` (the reduced model: `γ → −γ`) on free coefficients.
fn mirror(model: &Model, x: &[f64]) -> Vec<f64> {
    let mut fields = model.dofs().fields_of(x);
    let f = match model {
        Model::Full(_) => 1,
        Model::Reduced(_) => 0,
    };
    fields[f].iter_mut().for_each(|c| *c = -*c);
    model.dofs().free_of(&fields)
}

/// Whether the mirror maps the scene's fixed coefficients to themselves and
/// keeps the energy of `points` (to `1e-10` relative): a symmetry.
fn mirror_is_symmetry(scene: &Scene, model: &Model, points: &[Vec<f64>]) -> bool {
    let d = model.dofs();
    let f = usize::from(scene.model == ModelKind::Full);
    let zero = vec![0.0; d.free()];
    let fixed_even = d.field(&zero, f).iter().all(|c| *c == 0.0);
    fixed_even
        && points.iter().all(
            |x| match (model.energy(x), model.energy(&mirror(model, x))) {
                (Some(a), Some(b)) => (a - b).abs() <= 1e-10 * a.abs().max(1e-300),
                _ => false,
            },
        )
}

/// Finds the minima of `scene` from `request.guesses` plus deflation, and runs
/// a band from each to its `request.neighbours` nearest others (metric
/// distance; each pair once).
pub fn run(scene: &Scene, request: &Request) -> Result<Network> {
    if scene.boundary.height.is_some() {
        return Err(Error::Usage(
            "minima does not support a height held by an axial force (the reduced model's presets b and c)".into(),
        ));
    }
    let model = Model::new(scene);
    let metric = model.metric(scene.r0)?;
    let norms = transition::solver_norms(scene, &model)?;
    let mut notes = vec![];
    let mut starts = vec![];
    let mut guesses = vec![];
    for g in &request.guesses {
        match guess::start(scene, &model, g) {
            Ok(x) => {
                starts.push(x);
                guesses.push(g.to_string());
            }
            Err(e) => notes.push(format!("guess {g} skipped: {e}")),
        }
    }
    if starts.is_empty() {
        return Err(Error::Usage("no guess gives a start shape".into()));
    }
    let minimizer = |x0: &[f64]| {
        let r = minimize::relax(
            model.landscape(),
            &norms,
            x0.to_vec(),
            &scene.solver,
            None::<crate::numerics::Silent>,
        )
        .ok()?;
        (r.status.accepted() && r.is_minimum()).then_some(r.x)
    };
    let settings = Settings {
        tol: scene.solver.gradient_tol,
        max_rounds: request.rounds,
        ..Settings::default()
    };
    let found = deflation::search(&model, &metric, &starts, &minimizer, &settings);
    let (mut minima, mut saddles): (Vec<Critical>, Vec<Critical>) =
        found.into_iter().partition(|c| c.unstable == 0);
    let symmetric = mirror_is_symmetry(
        scene,
        &model,
        &minima.iter().map(|c| c.x.clone()).collect::<Vec<_>>(),
    );
    if symmetric {
        // the mirror images not found are minima too (by symmetry)
        for j in 0..minima.len() {
            let image = mirror(&model, &minima[j].x);
            if !minima
                .iter()
                .any(|c| crate::numerics::metric::same_point(&metric, &c.x, &image))
            {
                let c = &minima[j];
                minima.push(Critical {
                    x: image,
                    mode: mirror(&model, &c.mode),
                    found: format!("mirror image of the one {}", c.found),
                    ..c.clone()
                });
            }
        }
    }
    minima.sort_by(|a, b| a.energy.total_cmp(&b.energy));
    saddles.sort_by(|a, b| a.energy.total_cmp(&b.energy));
    let xs: Vec<Vec<f64>> = minima.iter().map(|c| c.x.clone()).collect();
    let reflect = |x: &[f64]| mirror(&model, x);
    let symmetries: Vec<deflation::Symmetry> = if symmetric { vec![&reflect] } else { vec![] };
    let class = deflation::classes(&metric, &xs, &symmetries);
    let minima: Vec<Minimum> = minima
        .into_iter()
        .zip(class)
        .map(|(c, class)| {
            let m = scene.output.samples_v;
            let vs: Vec<f64> = (0..m)
                .map(|i| scene.l0 * i as f64 / (m - 1) as f64)
                .collect();
            let surface = model.surface(&c.x, &vs)?;
            let coefficients = model.dofs().fields_of(&c.x);
            Ok(Minimum {
                critical: c,
                class,
                end_rotation: surface[m - 1].psi[0],
                coefficients,
                folds_back: surface.iter().any(|p| p.z[1] < 0.0),
            })
        })
        .collect::<Result<_>>()?;
    // each minimum's mirror image among the minima, where the mirror is a symmetry
    let twins: Vec<Option<usize>> = xs
        .iter()
        .map(|x| {
            let image = mirror(&model, x);
            symmetric
                .then(|| {
                    xs.iter()
                        .position(|y| crate::numerics::metric::same_point(&metric, y, &image))
                })
                .flatten()
        })
        .collect();
    let edges = bands(
        (scene, &model, &metric),
        &minima,
        &twins,
        request.neighbours,
        &mut notes,
    );
    Ok(Network {
        scene: scene.clone(),
        guesses,
        minima,
        saddles,
        edges,
        mirror: symmetric,
        notes,
    })
}

/// The bands from each minimum to its mirror twin and to its `k` nearest
/// others, each pair once (in order of the pairs); a pair whose mirror image (`twins`: each minimum's
/// mirror image, where the mirror is a symmetry) has a band already gets that
/// band's barriers, by symmetry, instead of a band of its own.
fn bands(
    (scene, model, metric): (&Scene, &Model, &dyn Metric),
    minima: &[Minimum],
    twins: &[Option<usize>],
    k: usize,
    notes: &mut Vec<String>,
) -> Vec<Edge> {
    let n = minima.len();
    let distance = |i: usize, j: usize| {
        let d: Vec<f64> = minima[i]
            .critical
            .x
            .iter()
            .zip(&minima[j].critical.x)
            .map(|(a, b)| a - b)
            .collect();
        metric.norm(&d)
    };
    // each minimum with its mirror twin (the chiral switch) …
    let mut pairs: Vec<(usize, usize)> = (0..n)
        .filter_map(|i| twins[i].filter(|&j| j > i).map(|j| (i, j)))
        .collect();
    // … and with its nearest others
    for i in 0..n {
        let mut others: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        others.sort_by(|&a, &b| distance(i, a).total_cmp(&distance(i, b)));
        for &j in others.iter().take(k) {
            let pair = (i.min(j), i.max(j));
            if !pairs.contains(&pair) {
                pairs.push(pair);
            }
        }
    }
    pairs.sort_unstable();
    let mut edges = vec![];
    for (i, j) in pairs {
        if let (Some(a), Some(b)) = (twins[i], twins[j]) {
            let image = edges
                .iter()
                .find(|e: &&Edge| (e.from, e.to) == (a, b) || (e.from, e.to) == (b, a))
                .cloned();
            if let Some(e) = image {
                let forward_first = e.from == a;
                edges.push(Edge {
                    from: i,
                    to: j,
                    forward: if forward_first { e.forward } else { e.backward },
                    backward: if forward_first { e.backward } else { e.forward },
                    mirrored: Some((e.from, e.to)),
                    ..e
                });
                continue;
            }
        }
        let end = |m: &Minimum, name: String| {
            transition::endpoint_at(
                scene,
                model,
                m.critical.x.clone(),
                name,
                None::<crate::numerics::Silent>,
            )
        };
        let t = end(&minima[i], format!("minimum {i}"))
            .and_then(|a| Ok((a, end(&minima[j], format!("minimum {j}"))?)))
            .and_then(|(a, b)| {
                transition::run(scene, model, &a, &b, None, &mut crate::numerics::Silent)
            });
        match t {
            Ok(t) if !t.band.converged => notes.push(format!(
                "band {i} - {j} did not converge ({} iterations: {}); no barrier is kept",
                t.band.iterations, t.band.reason
            )),
            Ok(t) => edges.push(Edge {
                from: i,
                to: j,
                forward: t.profile.forward_barrier,
                backward: t.profile.backward_barrier,
                saddle_energy: t.profile.interpolated_max.1,
                first_order: t.saddle.is_first_order(),
                iterations: t.band.iterations,
                mirrored: None,
            }),
            Err(e) => notes.push(format!("band {i} - {j} failed: {e}")),
        }
    }
    edges
}
