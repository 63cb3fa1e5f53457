//! The `continue` job: the branch of critical points through a scene's shape as
//! one numeric scene key varies ([`crate::numerics::continuation`] on the family
//! of the scene's landscapes), the branches that leave its branch points, and
//! each point's energy terms, end rotation and coefficients.

use crate::error::{Error, Result};
use crate::jobs::guess::Guess;
use crate::model::Model;
use crate::numerics::continuation::{self, Branch, ContinuationObserver, Family, Kind, Settings};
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

    /// The model at parameter `lambda`; an error if the scene refuses the value
    /// or its free coefficients differ from the base scene's.
    pub fn model_at(&self, lambda: f64) -> Result<Model> {
        let scene = self.scene_at(lambda)?;
        let model = Model::new(&scene);
        if fixed_pattern(&model) != self.fixed {
            return Err(Error::Usage(format!(
                "`{}` = {lambda} changes which coefficients are free (a boundary condition that fixes or frees an end): a branch cannot cross it",
                self.key
            )));
        }
        Ok(model)
    }
}

/// Which coefficients of `model` are fixed.
fn fixed_pattern(model: &Model) -> Vec<bool> {
    let d = model.dofs();
    (0..d.n())
        .flat_map(|i| (0..d.fields()).map(move |f| d.is_fixed(i, f)))
        .collect()
}

impl Family for SceneFamily<'_> {
    type At = Model;
    fn at(&self, lambda: f64) -> Option<Model> {
        self.model_at(lambda).ok()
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
    /// Whether to follow the branches that leave the first branch's branch points.
    pub switch: bool,
}

/// A finished `continue`: the scene at the start, its settings and branches.
#[derive(Clone, Debug)]
pub struct Continuation {
    /// The scene with the key at its first value.
    pub scene: Scene,
    pub key: String,
    pub guess: String,
    pub settings: Settings,
    /// The first branch, then those switched onto from its branch points.
    pub branches: Vec<BranchRecord>,
    /// Branch points whose side branch could not be started (with the reason).
    pub failed_switches: Vec<String>,
}

/// Follows the branch through the critical point that `relax` finds from
/// `guess` in `scene` with `request.key` at its first value, to its last value;
/// with `request.switch` also the branches that leave its branch points, both
/// sides of each.
pub fn run(
    scene: &Scene,
    guess: &Guess,
    request: &Request,
    observer: &mut dyn ContinuationObserver,
) -> Result<Continuation> {
    let key = request.key.as_str();
    let from = match request.from {
        Some(f) => f,
        None => scene.value(key)?,
    };
    if !(from.is_finite() && request.to.is_finite()) || from == request.to {
        return Err(Error::Usage(format!(
            "continue needs two different finite values of `{key}` (from {from} to {})",
            request.to
        )));
    }
    let start_scene = scene.with_value(key, from)?;
    scene.with_value(key, request.to)?;
    if start_scene.boundary.height.is_some() {
        return Err(Error::Usage(
            "continue does not support a height held by an axial force (the reduced model's presets b and c): its critical points are those of a Lagrangian; continue the full model, or the reduced model with free ends".into(),
        ));
    }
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
    let defaults = Settings::new(from, request.to);
    let settings = Settings {
        tol: start_scene.solver.gradient_tol,
        step: request.step.unwrap_or(defaults.step),
        max_step: request.max_step.unwrap_or(defaults.max_step),
        max_points: request.max_points.unwrap_or(defaults.max_points),
        ..defaults
    };
    let first = continuation::follow(&family, &metric, &settings, &relaxed.relaxation.x, observer)
        .map_err(Error::Solver)?;
    let mut branches = vec![(Origin::Start, first)];
    let mut failed_switches = vec![];
    if request.switch {
        let first = &branches[0].1;
        let mut switched = vec![];
        for (k, b) in first.bifurcations.iter().enumerate() {
            if b.kind != Kind::BranchPoint {
                continue;
            }
            for side in [1.0, -1.0] {
                match continuation::switch(&family, &metric, &settings, (first, b), side, observer) {
                    Some(branch) => switched.push((
                        Origin::Switched {
                            bifurcation: k,
                            side,
                        },
                        branch,
                    )),
                    None => failed_switches.push(format!(
                        "bifurcation {k} (λ = {}), side {side:+}: no corrector converged on the side branch",
                        first.points[b.index].lambda
                    )),
                }
            }
        }
        branches.extend(switched);
    }
    let branches = branches
        .into_iter()
        .map(|(origin, branch)| record(&family, origin, branch))
        .collect::<Result<_>>()?;
    Ok(Continuation {
        scene: start_scene,
        key: key.to_string(),
        guess: guess.to_string(),
        settings,
        branches,
        failed_switches,
    })
}

/// The pellicle quantities of every point of `branch`.
fn record(family: &SceneFamily, origin: Origin, branch: Branch) -> Result<BranchRecord> {
    let mut terms = vec![];
    let mut end_rotation = vec![];
    let mut coefficients = vec![];
    let mut samples = vec![];
    for p in &branch.points {
        let model = family.model_at(p.lambda)?;
        terms.push(model.breakdown(&p.x).ok_or_else(|| {
            Error::Shape(format!(
                "the branch's shape at {} is singular at a quadrature point",
                p.lambda
            ))
        })?);
        let scene = family.scene_at(p.lambda)?;
        let m = scene.output.samples_v;
        let vs: Vec<f64> = (0..m)
            .map(|i| scene.l0 * i as f64 / (m - 1) as f64)
            .collect();
        let surface = model.surface(&p.x, &vs)?;
        end_rotation.push(surface[m - 1].psi[0]);
        let field = |f: fn(&crate::model::pellicle::SurfacePoint) -> f64| {
            surface.iter().map(f).collect::<Vec<f64>>()
        };
        samples.push([
            vs.clone(),
            field(|s| s.r[0]),
            field(|s| s.psi[0]),
            field(|s| s.z[0]),
        ]);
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
