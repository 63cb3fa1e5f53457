//! `neb --adapt TOL` on a scene with `discretization.n_u` (issue 40): the
//! band itself, not only its ends, on a 2-D mesh refined level by level
//! until the barrier's estimated discretization error
//! ([`crate::jobs::surface_estimate::estimate`], against every span bisected
//! along and around the cell) is at most `TOL`.
//!
//! The first level runs on the ends' adapted mesh
//! ([`crate::jobs::surface_adapt::band_ends`]). After each band:
//! - an image the mesh around the cell does not resolve (turned half a knot
//!   spacing, its energy changes by more than
//!   [`crate::jobs::surface::RULE_TOLERANCE`]) doubles `n_u`: the estimate
//!   of such a path is the mesh's, not the continuum's;
//! - an image the finer rule does not resolve refines both directions (the
//!   Gauss points per span are kept, so both double the rule's points);
//! - both also where the band did not converge: a band through states its
//!   mesh does not resolve may stall for the mesh's sake, and the finer
//!   mesh's band starts from it;
//! - otherwise the estimate is made, and where it is above `TOL` the
//!   directions are chosen as `relax --adapt` chooses them
//!   ([`crate::jobs::surface_adapt::directions`]), from how much the
//!   bisected barrier (refined saddle minus relaxed first end) changes when
//!   both are interpolated back to the level's mesh around the cell
//!   (`ΔB_u`) and along it (`ΔB_v`), in magnitude; along the cell the spans
//!   bisected are those the energy lost to the bisection by the saddle and
//!   by the first end marks ([`crate::jobs::surface_adapt::Refinement::chosen`]).
//!
//! The next level starts from the whole band interpolated to its mesh, its
//! two ends relaxed there and certified. The refinement stops without
//! reaching `TOL` where a band through resolved states does not converge to
//! first-order saddles,
//! the estimate cannot be made, or the next level would exceed `--max-n` or
//! the resource limits; the last level's path is the result. Where the next
//! level cannot start (an end not certified there) or its band fails, the
//! band before it is the result, with the reason.

use crate::error::{Error, Result};
use crate::jobs::adapt::{richardson_of, MARKED_FRACTION};
use crate::jobs::surface;
use crate::jobs::surface_adapt::{halfway, onto, refined_scene, AdaptedEnds, Refinement};
use crate::jobs::surface_band::{self, certified, Start, SurfacePath};
use crate::jobs::surface_estimate::{
    carry, estimate_on_bisected, indicators_along, singular, BisectedPath, SurfaceEstimate,
};
use crate::jobs::transition::Endpoint;
use crate::model::surface::{RuleCheck, SurfaceModel};
use crate::numerics::landscape::Landscape;
use crate::numerics::neb::BandObserver;
use crate::scene::{resources, Scene};
use std::time::Instant;

/// One band of the refinement.
#[derive(Clone, Debug)]
pub struct BandLevel {
    /// Coefficients per field along the cell (`n`) and around it (`n_u`).
    pub n: usize,
    pub n_u: usize,
    /// The level's forward barrier (energy units).
    pub barrier: f64,
    /// The largest relative energy change over the images turned half a
    /// knot spacing, and over the images on the finer rule.
    pub turned: f64,
    pub finer_rule: f64,
    /// The barrier's estimated relative error, where it was made.
    pub estimate: Option<f64>,
    /// `|ΔB_u|`, `|ΔB_v|` of the bisected barrier where the estimate was
    /// made (energy units; `None` where an interpolated state is outside the
    /// landscape: that direction is refined).
    pub coarsened: Option<[Option<f64>; 2]>,
    /// Whether the next level refined the mesh around the cell and along
    /// it (neither for the last level).
    pub refined: [bool; 2],
    /// The level's spans along the cell, and how many of them the next
    /// level bisected.
    pub spans_along: usize,
    pub bisected_along: usize,
    /// Wall time since the band's refinement began [s].
    pub seconds: f64,
}

/// The result: the last level's scene (its `n` and `n_u` in the source),
/// model, path and estimate, every level, and why the refinement stopped.
pub struct AdaptedPath {
    pub scene: Scene,
    pub surface: SurfaceModel,
    pub path: SurfacePath,
    /// The last level's estimate (an `Err` where it could not be made, `None`
    /// where the path was not one to estimate).
    pub estimate: Option<std::result::Result<SurfaceEstimate, String>>,
    pub levels: Vec<BandLevel>,
    /// Whether the last level's estimate is at most the tolerance.
    pub converged: bool,
    pub reason: String,
    pub tolerance: f64,
}

/// What a level's path asks of the next.
enum Next {
    /// Stop here: whether the tolerance is met, and why.
    Stop(bool, String),
    /// Refine so, for this reason.
    Refine(Refinement, String),
}

/// The bands of `neb --adapt tol` from the adapted `ends`, with at most
/// `max_n` coefficients per field in a direction; each band followed by
/// `observer`, each level shown to `show` when it is done.
pub fn adapt(
    ends: AdaptedEnds,
    (tol, max_n): (f64, usize),
    observer: &mut dyn BandObserver,
    show: &mut dyn FnMut(&BandLevel),
) -> Result<AdaptedPath> {
    let t0 = Instant::now();
    let AdaptedEnds {
        mut scene,
        mut surface,
        mut from,
        mut to,
        ..
    } = ends;
    let mut start = Start::Straight;
    let mut levels: Vec<BandLevel> = vec![];
    let mut before: Option<Done> = None;
    loop {
        let path = match surface_band::run(&scene, &surface, (&from, &to), start, observer) {
            Ok(path) => path,
            Err(err) => {
                // a band that fails after the first leaves the one before it
                let kept = if matches!(err, Error::Stopped) {
                    None
                } else {
                    before.take()
                };
                let Some(done) = kept else {
                    return Err(err);
                };
                let why = format!(
                    "the band on n = {}, n_u = {} failed: {err}",
                    scene.discretization.n,
                    surface.n_u()
                );
                return Ok(done.into_result(levels, (false, why), tol));
            }
        };
        let (mut level, next, estimate) = judge(&scene, &surface, &path, tol)?;
        level.seconds = t0.elapsed().as_secs_f64();
        let next = match next {
            Next::Refine(r, why) => refined_scene(&scene, &r, max_n, resources::Job::Band)
                .map(|s| (s, r))
                .map_err(|e| (false, format!("{why}, but {e}"))),
            Next::Stop(converged, reason) => Err((converged, reason)),
        };
        let done = Done {
            scene,
            surface,
            path,
            estimate,
        };
        let (next, dirs) = match next {
            Ok(next) => next,
            Err(stop) => {
                show(&level);
                levels.push(level);
                return Ok(done.into_result(levels, stop, tol));
            }
        };
        level.refined = dirs.directions();
        level.bisected_along = dirs.along.len();
        show(&level);
        levels.push(level);
        let images = done.path.chain.whole.band.images.clone();
        let started = next_level(&next, &done.surface, (&from, &to), images);
        let (fine, ends, images) = match started {
            Ok(started) => started,
            Err(err) => {
                let why = format!("the next level could not start: {err}");
                return Ok(done.into_result(levels, (false, why), tol));
            }
        };
        (from, to) = ends;
        start = Start::Band(images);
        (scene, surface) = (next, fine);
        before = Some(done);
    }
}

/// A level's band, kept until the next one has run.
struct Done {
    scene: Scene,
    surface: SurfaceModel,
    path: SurfacePath,
    estimate: Option<std::result::Result<SurfaceEstimate, String>>,
}

impl Done {
    /// The refinement's result with this band the last, after `levels`,
    /// stopped (`converged` or not) for `reason`.
    fn into_result(
        self,
        levels: Vec<BandLevel>,
        (converged, reason): (bool, String),
        tolerance: f64,
    ) -> AdaptedPath {
        AdaptedPath {
            scene: self.scene,
            surface: self.surface,
            path: self.path,
            estimate: self.estimate,
            levels,
            converged,
            reason,
            tolerance,
        }
    }
}

/// A level ready to run: its model, its two ends and its starting band.
type Started = (SurfaceModel, (Endpoint, Endpoint), Vec<Vec<f64>>);

/// The next level on `scene`: its model, the ends `from` and `to` there
/// ([`relaxed_ends`]) and the band `images` of the model `coarse`
/// interpolated to it.
fn next_level(
    scene: &Scene,
    coarse: &SurfaceModel,
    (from, to): (&Endpoint, &Endpoint),
    images: Vec<Vec<f64>>,
) -> Result<Started> {
    let fine = SurfaceModel::new(scene)?;
    let images = images
        .into_iter()
        .map(|x| onto(coarse, &fine, x))
        .collect::<Result<Vec<_>>>()?;
    let ends = relaxed_ends(scene, &fine, (from, to), &images)?;
    Ok((fine, ends, images))
}

/// The level of `path` on `surface` (the model of `scene`), what it asks of
/// the next, and its estimate where made.
#[allow(clippy::type_complexity)]
fn judge(
    scene: &Scene,
    surface: &SurfaceModel,
    path: &SurfacePath,
    tol: f64,
) -> Result<(
    BandLevel,
    Next,
    Option<std::result::Result<SurfaceEstimate, String>>,
)> {
    let worst = |f: fn(&RuleCheck) -> f64| RuleCheck::worst(&path.rules, f).1;
    let chain = &path.chain;
    let mut level = BandLevel {
        n: scene.discretization.n,
        n_u: surface.n_u(),
        barrier: chain.whole.profile.forward_barrier,
        turned: worst(|r| r.turn_difference),
        finer_rule: worst(|r| r.relative_difference),
        estimate: None,
        coarsened: None,
        refined: [false; 2],
        spans_along: scene.discretization.knots(scene.l0).spans(),
        bisected_along: 0,
        seconds: 0.0,
    };
    let on = format!("on n = {}, n_u = {}", level.n, level.n_u);
    // a band through states its mesh does not resolve is the mesh's, whether
    // or not it converged: the finer mesh decides
    let stalled = if chain.converged() {
        String::new()
    } else {
        format!(
            "the band did not converge ({}), and ",
            chain.whole.band.reason
        )
    };
    if !path.resolved() {
        let why = format!(
            "{on}, {stalled}an image of the path differs by more than {:.0e} relative on the finer rule",
            surface::RULE_TOLERANCE
        );
        let both = Refinement::whole(scene, [true, true]);
        return Ok((level, Next::Refine(both, why), None));
    }
    if let Some(turn) = path.turn_warning() {
        let why = format!("{on}, {stalled}{turn}");
        let around = Refinement::whole(scene, [true, false]);
        return Ok((level, Next::Refine(around, why), None));
    }
    if !chain.converged() {
        let why = format!(
            "{on}, the band did not converge: {}",
            chain.whole.band.reason
        );
        return Ok((level, Next::Stop(false, why), None));
    }
    if !chain.first_order() {
        let why = format!(
            "{on}, a saddle of the path is not first order (the highest has {} negative eigenvalues)",
            chain.whole.saddle.negative
        );
        return Ok((level, Next::Stop(false, why), None));
    }
    let Some(made) = estimate_on_bisected(scene, surface, chain) else {
        let why = format!("{on}, the band did not end at first-order saddles");
        return Ok((level, Next::Stop(false, why), None));
    };
    let (e, bisected) = match made {
        Ok(made) => made,
        Err(err) => {
            let why = format!("{on}, no barrier error estimate: {err}");
            return Ok((level, Next::Stop(false, why), Some(Err(err.to_string()))));
        }
    };
    level.estimate = Some(e.relative);
    let next = if e.relative <= tol {
        Next::Stop(
            true,
            format!(
                "{on}, the barrier's estimate {:.2e} is at most the tolerance {tol:e}",
                e.relative
            ),
        )
    } else {
        let rises = coarsened(scene, &bisected, e.fine_barrier)?;
        level.coarsened = Some(rises);
        let why = format!(
            "{on}, the barrier's estimate {:.2e} is above the tolerance {tol:e}",
            e.relative
        );
        let [saddle, start] = &bisected.carried;
        let pairs: [(&[f64], &[f64]); 2] = [(saddle, &bisected.saddle), (start, &bisected.start)];
        let eta = || indicators_along(surface, &bisected.surface, &pairs);
        let share = share_to_meet(e.relative, tol, scene);
        Next::Refine(Refinement::chosen(scene, rises, (eta, share))?, why)
    };
    Ok((level, next, Some(Ok(e))))
}

/// The share of the indicators whose spans along the cell a band level
/// bisects, after its estimate `estimate` against the tolerance `tol`: a
/// level costs a whole band, so as many spans as would bring the estimate
/// to `tol` were each bisected span's share to fall by the asymptotic
/// factor `2^r` (`r = 2(p − 1)`, the lower degree of `scene`), `(1 −
/// tol/estimate) · 2^r/(2^r − 1)`; at least [`MARKED_FRACTION`] (as `relax
/// --adapt` marks), at most all.
fn share_to_meet(estimate: f64, tol: f64, scene: &Scene) -> f64 {
    let p = scene.discretization.p.min(
        scene
            .discretization
            .around
            .map_or(scene.discretization.p, |a| a.p),
    );
    let share = (1.0 - tol / estimate) * richardson_of(p);
    share.clamp(MARKED_FRACTION, 1.0)
}

/// `|ΔB_u|` and `|ΔB_v|`: how the bisected barrier `fine_barrier` (of
/// `b`'s saddle and first end) changes when both are interpolated back to
/// `scene`'s mesh around the cell and along it ([`halfway`]).
fn coarsened(scene: &Scene, b: &BisectedPath, fine_barrier: f64) -> Result<[Option<f64>; 2]> {
    let [u, v] = halfway(scene, &b.scene)?;
    let change = |m: &SurfaceModel| -> Result<Option<f64>> {
        let s = carry(&b.surface, m, &b.saddle).ok_or_else(singular)?;
        let a = carry(&b.surface, m, &b.start).ok_or_else(singular)?;
        Ok(m.energy(&s)
            .zip(m.energy(&a))
            .map(|(s, a)| (s - a - fine_barrier).abs()))
    };
    Ok([change(&u)?, change(&v)?])
}

/// The ends `from` and `to` on the next level `fine` (the model of
/// `scene`): the first and last of its interpolated `images` relaxed there
/// side by side and certified.
fn relaxed_ends(
    scene: &Scene,
    fine: &SurfaceModel,
    (from, to): (&Endpoint, &Endpoint),
    images: &[Vec<f64>],
) -> Result<(Endpoint, Endpoint)> {
    let relaxed =
        |x: &Vec<f64>| surface::relax_from(scene, fine.clone(), x.clone(), Instant::now());
    let (a, b) = rayon::join(
        || relaxed(&images[0]),
        || relaxed(&images[images.len() - 1]),
    );
    let n = (scene.discretization.n, fine.n_u());
    let origin = |e: &Endpoint| {
        let base = e.origin.split(" (adapted").next().unwrap_or(&e.origin);
        format!("{base} (adapted, n = {}, n_u = {})", n.0, n.1)
    };
    Ok((certified(origin(from), a?)?, certified(origin(to), b?)?))
}
