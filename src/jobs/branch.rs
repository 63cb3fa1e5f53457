//! The `continue` job: the branch of critical points through a scene's shape as
//! one numeric scene key varies ([`crate::numerics::continuation`] on the family
//! of the scene's landscapes), the branches that leave its branch points, and
//! each point's energy terms, end rotation and coefficients.

use crate::error::{Error, Result};
use crate::jobs::branch_modes::{self, BranchModes};
use crate::jobs::guess::Guess;
use crate::model::Model;
use crate::numerics::continuation::{
    self, Branch, ContinuationObserver, Family, Kind, Point, Settings,
};
use crate::numerics::metric::Metric;
use crate::numerics::neb::BandObserver;
use crate::scene::Scene;

/// The scenes of `base` with `key` set to each parameter value, as landscapes
/// on the free coefficients of `base` (a value that moves a coefficient between
/// fixed and free is outside the family).
pub struct SceneFamily<'a> {
    base: &'a Scene,
    key: &'a str,
    fixed: Vec<bool>,
}

impl<'a> SceneFamily<'a> {
    /// The family of `base` in `key` (which [`Scene::value`] accepts).
    pub fn new(base: &'a Scene, key: &'a str) -> Result<Self> {
        base.value(key)?;
        let model = Model::new(base);
        Ok(SceneFamily {
            base,
            key,
            fixed: fixed_pattern(&model),
        })
    }

    /// The scene at parameter `lambda`.
    pub fn scene_at(&self, lambda: f64) -> Result<Scene> {
        self.base.with_value(self.key, lambda)
    }

    /// The scene and model at parameter `lambda`; an error if the scene
    /// refuses the value or its free coefficients differ from the base scene's.
    pub fn at_value(&self, lambda: f64) -> Result<(Scene, Model)> {
        let scene = self.scene_at(lambda)?;
        let model = Model::new(&scene);
        if fixed_pattern(&model) != self.fixed {
            return Err(Error::Argument(format!(
                "`{}` = {lambda} changes which coefficients are free (a boundary condition that fixes or frees an end): a branch cannot cross it",
                self.key
            )));
        }
        Ok((scene, model))
    }
}

/// Which coefficients of `model` are fixed.
fn fixed_pattern(model: &Model) -> Vec<bool> {
    fixed_of(model.dofs())
}

/// Which coefficients of `d` are fixed (coefficient by coefficient, field by
/// field).
pub fn fixed_of(d: &crate::discretization::dofs::Dofs) -> Vec<bool> {
    (0..d.n())
        .flat_map(|i| (0..d.fields()).map(move |f| d.is_fixed(i, f)))
        .collect()
}

impl Family for SceneFamily<'_> {
    type At = Model;
    fn at(&self, lambda: f64) -> Option<Model> {
        self.at_value(lambda).ok().map(|(_, model)| model)
    }
}

/// How a branch came about.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Origin {
    /// Through the start shape.
    Start,
    /// From branch point `bifurcation` (an index into the first branch's
    /// bifurcations), along its critical mode to the side `side` (`±1`).
    Switched { bifurcation: usize, side: f64 },
}

impl Origin {
    /// A description, as stored in branch files.
    pub fn describe(&self) -> String {
        match self {
            Origin::Start => "through the start shape".into(),
            Origin::Switched { bifurcation, side } => format!(
                "from bifurcation {bifurcation} of branch 0 along {} its critical mode",
                if *side > 0.0 { "+" } else { "-" }
            ),
        }
    }
}

/// A branch with each point's pellicle quantities.
#[derive(Clone, Debug)]
pub struct BranchRecord {
    pub origin: Origin,
    pub branch: Branch,
    /// Each point's energy terms (in [`crate::physics::energy::TERM_NAMES`] order).
    pub terms: Vec<[f64; 6]>,
    /// Each point's end rotation `ψ(L0)` (rad).
    pub end_rotation: Vec<f64>,
    /// Each point's full coefficient arrays `[field][i]` (fixed ones included).
    pub coefficients: Vec<Vec<Vec<f64>>>,
    /// Each point's shape sampled at `output.samples_v` evenly spaced `v` in
    /// `[0, L0]`: `[v, r, ψ, z]`, each of that length.
    pub samples: Vec<[Vec<f64>; 4]>,
}

/// What `continue` asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    /// The dotted scene key that varies.
    pub key: String,
    /// Its first value (default: the scene's).
    pub from: Option<f64>,
    /// Its last value.
    pub to: f64,
    /// The first arclength step, the largest, and the cap on points of a branch
    /// (defaults: [`Settings::new`]).
    pub step: Option<f64>,
    pub max_step: Option<f64>,
    pub max_points: Option<usize>,
    /// Whether to follow the branches that leave the first branch's branch
    /// points where a minimum loses stability (the lowest eigenvalue crosses
    /// zero) …
    pub switch: bool,
    /// … or at every branch point.
    pub switch_all: bool,
    /// Bands (NEB runs) per snap-through at most, for the barrier against the
    /// parameter (0: none).
    pub barriers: usize,
}

/// A finished `continue`: the scene at the start, its settings and branches.
#[derive(Clone, Debug)]
pub struct Continuation {
    /// The scene with the key at its first value.
    pub scene: Scene,
    /// The scene's text as given (before the key was set to its first value).
    pub given: String,
    pub key: String,
    pub guess: String,
    pub settings: Settings,
    /// The first branch, then those switched onto from its branch points.
    pub branches: Vec<BranchRecord>,
    /// Branch points whose side branch could not be started (with the reason).
    pub failed_switches: Vec<String>,
    /// The snap-throughs past the folds where a minimum disappears.
    pub jumps: Vec<Jump>,
    /// Every point's check against the non-axisymmetric modes and the mode
    /// bifurcations (none where the scene asks for no check,
    /// `stability.modes = 0`).
    pub modes: Option<BranchModes>,
}

/// A snap-through: a minimum of a branch that disappears at a fold, and the
/// minimum the shape falls to just past it (the endpoint finder from the fold's
/// shape at [`PAST_FOLD`] of the range beyond it).
#[derive(Clone, Debug)]
pub struct Jump {
    /// The branch (index into the branches) and its bifurcation.
    pub branch: usize,
    pub bifurcation: usize,
    /// The fold's parameter and the parameter just past it.
    pub fold: f64,
    pub past: f64,
    /// The fold's energy and end rotation, and the landed minimum's.
    pub fold_energy: f64,
    pub fold_end_rotation: f64,
    pub energy: f64,
    pub end_rotation: f64,
    /// The landed minimum's full coefficient arrays `[field][i]`.
    pub coefficients: Vec<Vec<f64>>,
    /// The barrier between the minimum that disappears and the one it falls to,
    /// at the branch's stable points before the fold where both exist, nearest
    /// the fold first.
    pub barriers: Vec<BarrierRow>,
    /// Why the barrier rows end (the other minimum no longer exists, a band
    /// failed, or the cap on bands).
    pub barriers_stop: BarriersStop,
}

/// Why a snap-through's barrier rows end.
#[derive(Clone, Debug, PartialEq)]
pub enum BarriersStop {
    /// No bands were asked for.
    NotAsked,
    /// The cap of this many bands was reached.
    Cap(usize),
    /// The branch's stable points before the fold ran out first.
    RanOut,
    /// At this parameter value a minimum is not found.
    NoMinimum(f64),
    /// At this parameter value the minimum it fell to relaxes to the branch's.
    Gone(f64),
    /// At this parameter value the band did not converge, for this reason.
    NotConverged(f64, String),
    /// At this parameter value the band failed with this error.
    Failed(f64, String),
}

impl std::fmt::Display for BarriersStop {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            BarriersStop::NotAsked => write!(f, "no bands asked for"),
            BarriersStop::Cap(bands) => write!(f, "the cap of {bands} bands"),
            BarriersStop::RanOut => write!(f, "the branch's stable points before the fold ran out"),
            BarriersStop::NoMinimum(l) => write!(f, "at {l} a minimum is not found"),
            BarriersStop::Gone(l) => write!(
                f,
                "at {l} the minimum it fell to no longer exists (it relaxes to the branch's)"
            ),
            BarriersStop::NotConverged(l, reason) => {
                write!(f, "at {l} the band did not converge: {reason}")
            }
            BarriersStop::Failed(l, e) => write!(f, "at {l}: {e}"),
        }
    }
}

/// One band across a snap-through's two minima at one parameter value.
#[derive(Clone, Debug, PartialEq)]
pub struct BarrierRow {
    pub lambda: f64,
    /// The saddle's energy minus the energy of the minimum that disappears at
    /// the fold, and minus the other's.
    pub forward: f64,
    pub backward: f64,
    /// The band's saddle is first-order (only converged bands are kept).
    pub first_order: bool,
    pub iterations: usize,
}

/// How far past a fold (in fractions of `|to − from|`) a snap-through is relaxed.
pub const PAST_FOLD: f64 = 1e-3;

/// Follows the branch through the critical point that `relax` finds from
/// `guess` in `scene` with `request.key` at its first value, to its last value;
/// with `request.switch` also the branches that leave its branch points, both
/// sides of each.
pub fn run(
    scene: &Scene,
    guess: &Guess,
    request: &Request,
    observer: &mut dyn ContinuationObserver,
    band: &mut dyn FnMut() -> Box<dyn BandObserver>,
) -> Result<Continuation> {
    let key = request.key.as_str();
    let (from, start_scene) = start(scene, request)?;
    let relaxed = crate::jobs::relax::run(
        start_scene.clone(),
        guess,
        None,
        false,
        || None::<crate::numerics::Silent>,
        &mut |_| {},
    )?;
    let family = SceneFamily::new(&start_scene, key)?;
    let model = Model::new(&start_scene);
    let metric = model.metric(start_scene.r0)?;
    let settings = settings(&start_scene, request, from);
    let Switched {
        branches,
        failed: failed_switches,
    } = follow_all(
        (&family, &metric, &settings),
        &relaxed.relaxation.x,
        request,
        observer,
    )?;
    let jumps = snap_throughs(&family, &settings, &branches, (request.barriers, band))?;
    let branches: Vec<BranchRecord> = branches
        .into_iter()
        .map(|(origin, branch)| record(&family, origin, branch))
        .collect::<Result<_>>()?;
    let modes = check_modes(&family, &branches, (request.to - from).abs())?;
    Ok(Continuation {
        scene: start_scene,
        given: scene.source.clone(),
        key: key.to_string(),
        guess: guess.to_string(),
        settings,
        branches,
        failed_switches,
        jumps,
        modes,
    })
}

/// The first value of `request.key` (`request.from`, or the scene's) and
/// `scene` with the key at it; refused unless the first and last values are
/// two different finite values that the scene accepts, or where the scene
/// holds a height by an axial force.
pub fn start(scene: &Scene, request: &Request) -> Result<(f64, Scene)> {
    let key = request.key.as_str();
    let from = match request.from {
        Some(f) => f,
        None => scene.value(key)?,
    };
    if !(from.is_finite() && request.to.is_finite()) || from == request.to {
        return Err(Error::Argument(format!(
            "continue needs two different finite values of `{key}` (from {from} to {})",
            request.to
        )));
    }
    let start_scene = scene.with_value(key, from)?;
    scene.with_value(key, request.to)?;
    if start_scene.boundary.height.is_some() {
        return Err(Error::Refused(
            "continue does not support a height held by an axial force (the reduced model's presets b and c): its critical points are those of a Lagrangian; continue the full model, or the reduced model with free ends".into(),
        ));
    }
    Ok((from, start_scene))
}

/// The following's settings from `from` to `request.to`: the defaults of
/// [`Settings::new`] with the request's steps and cap on points where it gives
/// them, and the start scene's gradient tolerance.
pub fn settings(start_scene: &Scene, request: &Request, from: f64) -> Settings {
    let defaults = Settings::new(from, request.to);
    Settings {
        tol: start_scene.solver.gradient_tol,
        step: request.step.unwrap_or(defaults.step),
        max_step: request.max_step.unwrap_or(defaults.max_step),
        max_points: request.max_points.unwrap_or(defaults.max_points),
        ..defaults
    }
}

/// The branch through the critical point `x` of `family` and, where `request`
/// asks (`switch`, `switch_all`), the branches that leave its branch points
/// ([`switch_branches`]), followed with `metric` and `settings`: the first
/// branch first.
pub fn follow_all<F: Family>(
    (family, metric, settings): (&F, &dyn Metric, &Settings),
    x: &[f64],
    request: &Request,
    observer: &mut dyn ContinuationObserver,
) -> Result<Switched> {
    let first = continuation::follow(family, metric, settings, x, observer)?;
    if !request.switch {
        return Ok(Switched {
            branches: vec![(Origin::Start, first)],
            failed: vec![],
        });
    }
    let switched = switch_branches(
        (family, metric, settings),
        &first,
        request.switch_all,
        observer,
    )?;
    let mut branches = vec![(Origin::Start, first)];
    branches.extend(switched.branches);
    Ok(Switched {
        branches,
        failed: switched.failed,
    })
}

/// Branches and a reason for each side of a branch point where none could
/// be started.
pub struct Switched {
    pub branches: Vec<(Origin, Branch)>,
    pub failed: Vec<String>,
}

/// The branches that leave the branch points of `first` (those where its
/// lowest eigenvalue crosses zero, or with `all` every one), both sides of
/// each, followed in `family` with `metric` and `settings`.
pub fn switch_branches<F: Family>(
    (family, metric, settings): (&F, &dyn Metric, &Settings),
    first: &Branch,
    all: bool,
    observer: &mut dyn ContinuationObserver,
) -> Result<Switched> {
    let mut switched = vec![];
    let mut failed = vec![];
    for (k, b) in first.bifurcations.iter().enumerate() {
        if b.kind != Kind::BranchPoint || (b.crossing > 0 && !all) {
            continue;
        }
        for side in [1.0, -1.0] {
            match continuation::switch(family, metric, settings, (first, b), side, observer)? {
                Some(branch) => switched.push((
                    Origin::Switched {
                        bifurcation: k,
                        side,
                    },
                    branch,
                )),
                None => failed.push(format!(
                    "bifurcation {k} (λ = {}), side {side:+}: no corrector converged on the side branch",
                    first.points[b.index].lambda
                )),
            }
        }
    }
    Ok(Switched {
        branches: switched,
        failed,
    })
}

/// The snap-throughs of `branches` (in their order, each in the order of its
/// bifurcations): one past each fold where a minimum disappears (stable
/// before it, unstable after), each with up to `bands` bands of its barrier
/// (their observers made by `band`).
fn snap_throughs(
    family: &SceneFamily,
    settings: &Settings,
    branches: &[(Origin, Branch)],
    (bands, band): (usize, &mut dyn FnMut() -> Box<dyn BandObserver>),
) -> Result<Vec<Jump>> {
    let mut jumps = vec![];
    for (k, (_, branch)) in branches.iter().enumerate() {
        for j in vanishing_folds(branch) {
            jumps.push(snap_through(
                family,
                settings,
                (k, branch),
                j,
                (bands, &mut *band),
            )?);
        }
    }
    Ok(jumps)
}

/// Every point's check against the modes `1 ..= stability.modes` of the
/// family's base scene, and the mode bifurcations (`range` = `|to − from|`);
/// none without a check.
fn check_modes(
    family: &SceneFamily,
    branches: &[BranchRecord],
    range: f64,
) -> Result<Option<BranchModes>> {
    let max_mode = family.base.stability.modes;
    if max_mode == 0 {
        return Ok(None);
    }
    let points: Vec<&[Point]> = branches
        .iter()
        .map(|b| b.branch.points.as_slice())
        .collect();
    branch_modes::check(&points, &|l| family.at_value(l), max_mode, range).map(Some)
}

/// The end rotation `ψ(L0)` of `x` in `model` of `scene`.
fn end_rotation(scene: &Scene, model: &Model, x: &[f64]) -> Result<f64> {
    Ok(model.surface(x, &[scene.l0])?[0].psi[0])
}

/// The snap-through past fold `j` of `branch` (number `k`): the endpoint finder
/// from the fold's shape just past it; then, with `bands > 0`, the barrier
/// between the two minima at the branch's stable points before the fold (the
/// other minimum relaxed from its neighbour's, each band started from the
/// previous one), until the other minimum no longer exists, a band fails, or
/// `bands` bands.
fn snap_through(
    family: &SceneFamily,
    settings: &Settings,
    (k, branch): (usize, &Branch),
    j: usize,
    (bands, observer): (usize, &mut dyn FnMut() -> Box<dyn BandObserver>),
) -> Result<Jump> {
    let (mut jump, landed) = landing(family, settings, (k, branch), j)?;
    if bands == 0 {
        return Ok(jump);
    }
    let before = &branch.points[..branch.bifurcations[j].index];
    (jump.barriers, jump.barriers_stop) = barriers(family, before, landed, (bands, observer))?;
    Ok(jump)
}

/// The bifurcations of `branch` (their indices) that are folds where a
/// minimum disappears: stable before the fold, unstable after.
pub fn vanishing_folds(branch: &Branch) -> impl Iterator<Item = usize> + '_ {
    branch
        .bifurcations
        .iter()
        .enumerate()
        .filter(|(_, b)| {
            let before = &branch.points[b.index - 1];
            let after = branch.points.get(b.index + 1);
            b.kind == Kind::Fold && before.unstable == 0 && after.is_some_and(|p| p.unstable > 0)
        })
        .map(|(j, _)| j)
}

/// The point of bifurcation `j` of `branch` and the parameter [`PAST_FOLD`]
/// of the range (`settings`) beyond it, in the direction the branch came.
pub fn past_fold<'b>(settings: &Settings, branch: &'b Branch, j: usize) -> (&'b Point, f64) {
    let b = &branch.bifurcations[j];
    let fold = &branch.points[b.index];
    let before = &branch.points[b.index - 1];
    let direction = (fold.lambda - before.lambda).signum();
    let past = fold.lambda + direction * PAST_FOLD * (settings.to - settings.from).abs();
    (fold, past)
}

/// The snap-through past fold `j` of `branch` (number `k`) without its
/// barriers: the minimum that the endpoint finder reaches from the fold's
/// shape at [`PAST_FOLD`] of the range beyond it, with the fold's and its
/// energies and end rotations; and that minimum's free coefficients.
fn landing(
    family: &SceneFamily,
    settings: &Settings,
    (k, branch): (usize, &Branch),
    j: usize,
) -> Result<(Jump, Vec<f64>)> {
    let (fold, past) = past_fold(settings, branch, j);
    let (scene, model) = family.at_value(past)?;
    let landed = crate::jobs::transition::endpoint_at(
        &scene,
        &model,
        fold.x.clone(),
        format!("fold {j} of branch {k}"),
        None::<crate::numerics::Silent>,
    )
    .map_err(|e| {
        Error::Solver(format!(
            "the snap-through past the fold at {} found no minimum: {e}",
            fold.lambda
        ))
    })?;
    let (fold_scene, fold_model) = family.at_value(fold.lambda)?;
    let jump = Jump {
        branch: k,
        bifurcation: j,
        fold: fold.lambda,
        past,
        fold_energy: fold.energy,
        fold_end_rotation: end_rotation(&fold_scene, &fold_model, &fold.x)?,
        energy: landed.relaxation.energy,
        end_rotation: end_rotation(&scene, &model, &landed.relaxation.x)?,
        coefficients: model.dofs().fields_of(&landed.relaxation.x),
        barriers: vec![],
        barriers_stop: BarriersStop::NotAsked,
    };
    Ok((jump, landed.relaxation.x))
}

/// The barrier rows of a snap-through, at most `bands` (each band's observer
/// made by `observer`), and why they end: at the stable points of `before`
/// (the branch's points before the fold) from the fold back, the band between
/// the branch's minimum and the other one, relaxed from its neighbour's (the
/// first from `fallen`, the landed minimum's free coefficients), each band
/// started from the previous one and, where that does not converge, afresh.
fn barriers(
    family: &SceneFamily,
    before: &[Point],
    fallen: Vec<f64>,
    (bands, observer): (usize, &mut dyn FnMut() -> Box<dyn BandObserver>),
) -> Result<(Vec<BarrierRow>, BarriersStop)> {
    use crate::jobs::transition;
    let mut rows = vec![];
    let mut stop = BarriersStop::Cap(bands);
    let mut other = fallen;
    let mut band: Option<Vec<Vec<f64>>> = None;
    for p in before.iter().rev().take_while(|p| p.unstable == 0) {
        if rows.len() == bands {
            break;
        }
        let (scene, model) = family.at_value(p.lambda)?;
        let quiet = || None::<crate::numerics::Silent>;
        let (Ok(a), Ok(z)) = (
            transition::endpoint_at(&scene, &model, p.x.clone(), "branch".into(), quiet()),
            transition::endpoint_at(&scene, &model, other.clone(), "fallen".into(), quiet()),
        ) else {
            stop = BarriersStop::NoMinimum(p.lambda);
            break;
        };
        let metric = transition::metric(&scene, &model)?;
        if crate::numerics::metric::same_point(metric.as_ref(), &a.relaxation.x, &z.relaxation.x) {
            stop = BarriersStop::Gone(p.lambda);
            break;
        }
        // from the previous band; where that does not converge, afresh
        let mut run =
            |initial| transition::run(&scene, &model, &a, &z, initial, observer().as_mut());
        let t = match run(band.take()) {
            Ok(t) if !t.band.converged && !rows.is_empty() => run(None),
            other => other,
        };
        let t = match t {
            Ok(t) if t.band.converged => t,
            Ok(t) => {
                stop = BarriersStop::NotConverged(p.lambda, t.band.reason);
                break;
            }
            Err(Error::Stopped) => return Err(Error::Stopped),
            Err(e) => {
                stop = BarriersStop::Failed(p.lambda, e.to_string());
                break;
            }
        };
        rows.push(BarrierRow {
            lambda: p.lambda,
            forward: t.profile.forward_barrier,
            backward: t.profile.backward_barrier,
            first_order: t.saddle.is_first_order(),
            iterations: t.band.iterations,
        });
        other = z.relaxation.x;
        band = Some(t.band.images);
    }
    if rows.len() < bands && stop == BarriersStop::Cap(bands) {
        stop = BarriersStop::RanOut;
    }
    Ok((rows, stop))
}

/// The pellicle quantities of every point of `branch`.
fn record(family: &SceneFamily, origin: Origin, branch: Branch) -> Result<BranchRecord> {
    let mut terms = vec![];
    let mut end_rotation = vec![];
    let mut coefficients = vec![];
    let mut samples = vec![];
    for p in &branch.points {
        let (scene, model) = family.at_value(p.lambda)?;
        terms.push(model.breakdown(&p.x).ok_or_else(|| {
            Error::Shape(format!(
                "the branch's shape at {} is singular at a quadrature point",
                p.lambda
            ))
        })?);
        let (rotation, sampled) = profile_samples(&scene, &model, &p.x)?;
        end_rotation.push(rotation);
        samples.push(sampled);
        coefficients.push(model.dofs().fields_of(&p.x));
    }
    Ok(BranchRecord {
        origin,
        branch,
        terms,
        end_rotation,
        coefficients,
        samples,
    })
}

/// The end rotation `ψ(L0)` of `x` in `model` of `scene`, and its shape
/// sampled at `output.samples_v` evenly spaced `v` in `[0, L0]`: `[v, r, ψ,
/// z]`.
pub fn profile_samples(scene: &Scene, model: &Model, x: &[f64]) -> Result<(f64, [Vec<f64>; 4])> {
    let m = scene.output.samples_v;
    let vs: Vec<f64> = (0..m)
        .map(|i| scene.l0 * i as f64 / (m - 1) as f64)
        .collect();
    let surface = model.surface(x, &vs)?;
    let field = |f: fn(&crate::model::pellicle::SurfacePoint) -> f64| {
        surface.iter().map(f).collect::<Vec<f64>>()
    };
    Ok((
        surface[m - 1].psi[0],
        [
            vs.clone(),
            field(|s| s.r[0]),
            field(|s| s.psi[0]),
            field(|s| s.z[0]),
        ],
    ))
}
