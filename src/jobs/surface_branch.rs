//! `continue` on a scene with `discretization.n_u` (shapes without axial
//! symmetry, issue 40): the branch of 2-D critical points through the state
//! the 2-D `relax` reaches from a guess, followed by the same pseudo-arclength
//! continuation as the axisymmetric one ([`crate::numerics::continuation`])
//! with the 2-D Hessian's inertia as every point's stability; its folds and
//! branch points located, optionally the branches that leave its branch points
//! (the non-axisymmetric bifurcations of an axisymmetric branch among them,
//! switched onto along their critical mode), and past each fold where a
//! minimum disappears, the minimum the cell snaps to. Every point, and every
//! snapped minimum, is re-evaluated on the finer rule.

use crate::error::{Error, Result};
use crate::jobs::branch::{self, BarriersStop, BranchRecord, Continuation, Jump, Origin, Request};
use crate::jobs::surface::{self, SurfaceGuess};
use crate::model::surface::{RuleCheck, SurfaceModel};
use crate::model::surface_samples;
use crate::numerics::continuation::{Branch, ContinuationObserver, Family, Settings};
use crate::scene::Scene;
use rayon::prelude::*;

/// The 2-D scenes of `base` with `key` varied: the one-parameter family of
/// surface models.
pub struct SurfaceFamily<'a> {
    base: &'a Scene,
    key: &'a str,
    /// Which coefficients of the base scene's model are fixed.
    fixed: Vec<bool>,
}

impl<'a> SurfaceFamily<'a> {
    /// The family of `base` in `key` (which [`Scene::value`] accepts).
    pub fn new(base: &'a Scene, key: &'a str) -> Result<Self> {
        base.value(key)?;
        Ok(SurfaceFamily {
            base,
            key,
            fixed: branch::fixed_of(SurfaceModel::new(base)?.dofs()),
        })
    }

    /// The scene and surface model at `lambda`; an error where the scene
    /// refuses the value or its free coefficients differ from the base's.
    pub fn at_value(&self, lambda: f64) -> Result<(Scene, SurfaceModel)> {
        let scene = self.base.with_value(self.key, lambda)?;
        let surface = SurfaceModel::new(&scene)?;
        if branch::fixed_of(surface.dofs()) != self.fixed {
            return Err(Error::Argument(format!(
                "`{}` = {lambda} changes which coefficients are free (a boundary condition that fixes or frees an end): a branch cannot cross it",
                self.key
            )));
        }
        Ok((scene, surface))
    }
}

impl Family for SurfaceFamily<'_> {
    type At = SurfaceModel;
    fn at(&self, lambda: f64) -> Option<SurfaceModel> {
        self.at_value(lambda).ok().map(|(_, surface)| surface)
    }
}

/// A snapped minimum: its 2-D free coefficients and its checks.
pub type Landed = (Vec<f64>, RuleCheck);

/// A 2-D `continue`: the branches as the axisymmetric job records them (each
/// point's energy terms the 2-D state's, its coefficients, samples and end
/// rotation its `u`-average's), with every point's 2-D state and finer rule,
/// and each snapped minimum's 2-D state.
pub struct SurfaceContinuation {
    pub continuation: Continuation,
    /// The 2-D free coefficients of every point, branch by branch.
    pub states: Vec<Vec<f64>>,
    /// Every point re-evaluated on the finer rule, in the same order.
    pub rules: Vec<RuleCheck>,
    /// The 2-D free coefficients of each jump's snapped minimum, and its
    /// re-evaluation on the finer rule and turned.
    pub landed: Vec<Landed>,
    /// The 2-D critical eigenvector (free coefficients, unit in the
    /// u-averaged L² metric) of every bifurcation, branch by branch (the
    /// records hold their `u`-averages).
    pub modes: Vec<Vec<f64>>,
    /// The model of the start scene (the basis every state is on).
    pub surface: SurfaceModel,
}

/// Follows the branch through the 2-D critical point that `relax` reaches
/// from `guess` in `scene` with `request.key` at its first value, to its last;
/// with `request.switch` also the branches that leave its branch points. No
/// bands are run across the snap-throughs (`request.barriers` is the
/// axisymmetric job's).
pub fn run(
    scene: &Scene,
    guess: &SurfaceGuess,
    request: &Request,
    observer: &mut dyn ContinuationObserver,
) -> Result<SurfaceContinuation> {
    let key = request.key.as_str();
    let (from, start_scene) = branch::start(scene, request)?;
    let relaxed = surface::relax(&start_scene, guess)?;
    if !relaxed.relaxation.status.accepted() {
        return Err(Error::Solver(format!(
            "the start of the branch did not converge: {}",
            relaxed.relaxation.status
        )));
    }
    let family = SurfaceFamily::new(&start_scene, key)?;
    let metric = relaxed.surface.metric()?;
    let settings = branch::settings(&start_scene, request, from);
    let branch::Switched {
        branches,
        failed: failed_switches,
    } = branch::follow_all(
        (&family, &metric, &settings),
        &relaxed.relaxation.x,
        request,
        observer,
    )?;
    let (jumps, landed) = snap_throughs(&family, &settings, &branches)?;
    let states: Vec<Vec<f64>> = branches
        .iter()
        .flat_map(|(_, b)| b.points.iter().map(|p| p.x.clone()))
        .collect();
    let rules = branches
        .iter()
        .flat_map(|(_, b)| b.points.iter().map(|p| p.lambda))
        .zip(&states)
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|(lambda, x)| {
            let (scene, surface) = family.at_value(lambda)?;
            surface.rule_check(x, &scene)
        })
        .collect::<Result<Vec<_>>>()?;
    let modes: Vec<Vec<f64>> = branches
        .iter()
        .flat_map(|(_, b)| b.bifurcations.iter().map(|x| x.mode.clone()))
        .collect();
    let branches = branches
        .into_iter()
        .map(|(origin, branch)| record(&family, origin, branch))
        .collect::<Result<Vec<_>>>()?;
    Ok(SurfaceContinuation {
        continuation: Continuation {
            scene: start_scene,
            given: scene.source.clone(),
            key: key.to_string(),
            guess: guess.to_string(),
            settings,
            branches,
            failed_switches,
            jumps,
            modes: None,
        },
        states,
        rules,
        landed,
        modes,
        surface: relaxed.surface,
    })
}

/// The snap-throughs of `branches`: past each fold where a minimum
/// disappears (stable before it, unstable after), the minimum the 2-D
/// relaxation reaches from the fold's state at [`branch::PAST_FOLD`] of the range
/// beyond it; with their 2-D states.
fn snap_throughs(
    family: &SurfaceFamily,
    settings: &Settings,
    branches: &[(Origin, Branch)],
) -> Result<(Vec<Jump>, Vec<Landed>)> {
    let (mut jumps, mut landed) = (vec![], vec![]);
    for (k, (_, branch)) in branches.iter().enumerate() {
        for j in branch::vanishing_folds(branch) {
            let (jump, x, rule) = landing(family, settings, (k, branch), j)?;
            jumps.push(jump);
            landed.push((x, rule));
        }
    }
    Ok((jumps, landed))
}

/// The snap-through past fold `j` of `branch` (number `k`): the certified
/// 2-D minimum relaxed from the fold's state just past it, and its checks.
fn landing(
    family: &SurfaceFamily,
    settings: &Settings,
    (k, branch): (usize, &Branch),
    j: usize,
) -> Result<(Jump, Vec<f64>, RuleCheck)> {
    let (fold, past) = branch::past_fold(settings, branch, j);
    let (scene, surface) = family.at_value(past)?;
    let axis = surface.axisymmetric.clone();
    let r = surface::relax_from(&scene, surface, fold.x.clone(), std::time::Instant::now())?;
    if let Some(why) = r.not_minimum() {
        return Err(Error::Solver(format!(
            "the snap-through past the fold at {} (fold {j} of branch {k}) found no certified minimum: {why}",
            fold.lambda
        )));
    }
    let (fold_scene, fold_surface) = family.at_value(fold.lambda)?;
    let x = r.relaxation.x;
    let mean = r.surface.mean_over_u(&x);
    let jump = Jump {
        branch: k,
        bifurcation: j,
        fold: fold.lambda,
        past,
        fold_energy: fold.energy,
        fold_end_rotation: mean_end_rotation(&fold_scene, &fold_surface, &fold.x)?,
        energy: r.relaxation.energy,
        end_rotation: mean_end_rotation(&scene, &r.surface, &x)?,
        coefficients: axis.dofs().fields_of(&mean),
        barriers: vec![],
        barriers_stop: BarriersStop::NotAsked,
    };
    Ok((jump, x, r.rule))
}

/// The end rotation `ψ(L0)` of the `u`-average of the 2-D state `x`.
fn mean_end_rotation(scene: &Scene, surface: &SurfaceModel, x: &[f64]) -> Result<f64> {
    let mean = surface.mean_over_u(x);
    Ok(surface.axisymmetric.surface(&mean, &[scene.l0])?[0].psi[0])
}

/// Every point of the 2-D `branch` as the axisymmetric job records it: the
/// 2-D energy's terms, and the coefficients, samples and end rotation of its
/// `u`-average; its bifurcations' critical modes replaced by their
/// `u`-averages.
fn record(family: &SurfaceFamily, origin: Origin, mut branch: Branch) -> Result<BranchRecord> {
    let (_, base) = family.at_value(family.base.value(family.key)?)?;
    for b in &mut branch.bifurcations {
        b.mode = base.mean_over_u(&b.mode);
    }
    let mut terms = vec![];
    let mut end_rotation = vec![];
    let mut coefficients = vec![];
    let mut samples = vec![];
    for p in &branch.points {
        let (scene, surface) = family.at_value(p.lambda)?;
        terms.push(surface_samples::breakdown(&surface, &p.x).ok_or_else(|| {
            Error::Shape(format!(
                "the branch's shape at {} is singular at a quadrature point",
                p.lambda
            ))
        })?);
        let mean = surface.mean_over_u(&p.x);
        let (rotation, sampled) = branch::profile_samples(&scene, &surface.axisymmetric, &mean)?;
        end_rotation.push(rotation);
        samples.push(sampled);
        coefficients.push(surface.axisymmetric.dofs().fields_of(&mean));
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
