//! `relax --adapt TOL` on a scene with `discretization.n_u` (issue 40): the
//! mesh refined level by level until the minimum's estimated discretization
//! error ([`crate::jobs::surface_estimate::minimum`], against every span
//! bisected along and around the cell) is at most `TOL`.
//!
//! The 2-D mesh has periodic uniform knots around the cell and the scene's
//! clamped knots along it (`n` graded, or listed by `discretization.knots`),
//! and a level refines a whole direction: `n_u` doubled, every span along
//! the cell bisected (`n` graded anew, or each listed span cut at its
//! midpoint), or both.
//! The choice follows what each direction is worth to the bisected minimum
//! `x_f` (energy `E_f`): interpolated back to the level's mesh around the
//! cell, its spans along the cell kept bisected, its energy rises by `ΔE_u`;
//! interpolated back along the cell, `n_u` kept doubled, by `ΔE_v`. A
//! direction is refined where its rise is at least [`SHARE`] of the larger
//! (an axisymmetric state has `ΔE_u` at rounding: only the spans along the
//! cell are bisected). Along the cell the spans bisected are those the
//! energy lost to the bisection marks, span by span, as on an axisymmetric
//! scene ([`indicators_along`], [`crate::jobs::adapt::spans_to_bisect`]).
//! The next level starts from `x_f` interpolated to its
//! mesh (`x_f` itself where both directions are refined), and is certified
//! as every 2-D relaxation is ([`crate::jobs::surface::SurfaceRelaxed`]).
//! `neb --adapt` runs its band on a mesh that holds both its ends' adapted
//! meshes ([`band_ends`]).

use crate::error::{Error, Result};
use crate::jobs::adapt::{spans_to_bisect, MARKED_FRACTION};
use crate::jobs::outcome::Estimate;
use crate::jobs::surface::{self, SurfaceGuess, SurfaceRelaxed};
use crate::jobs::surface_band::certified;
use crate::jobs::surface_estimate::{
    bisected_minimum, bisected_scene, carry, indicators_along, singular, Bisected,
};
use crate::jobs::transition::Endpoint;
use crate::model::surface::SurfaceModel;
use crate::numerics::landscape::Landscape;
use crate::scene::{resources, Scene};
use std::time::Instant;

/// The least share of the larger energy rise (`ΔE_u` or `ΔE_v`) for which a
/// direction is refined: a direction worth a quarter of the other is worth
/// its cost, one worth less is left for a later level.
pub const SHARE: f64 = 0.25;

/// One level of the refinement.
#[derive(Clone, Debug)]
pub struct SurfaceLevel {
    /// Coefficients per field along the cell (`n`) and around it (`n_u`).
    pub n: usize,
    pub n_u: usize,
    /// The level's minimum energy, and that with every span bisected in both
    /// directions (energy units).
    pub energy: f64,
    pub fine_energy: f64,
    /// The estimated relative energy error ([`Estimate::relative`]).
    pub estimate: f64,
    /// `ΔE_u`, `ΔE_v`: the bisected minimum's energy rise when interpolated
    /// back to the level's mesh around the cell and along it (energy units;
    /// `None` where the interpolated state is outside the landscape: that
    /// direction is refined).
    pub coarsened: [Option<f64>; 2],
    /// Whether the next level refined the mesh around the cell and along
    /// it (neither for the last level).
    pub refined: [bool; 2],
    /// The level's spans along the cell, and how many of them the next
    /// level bisected.
    pub spans_along: usize,
    pub bisected_along: usize,
    /// Wall time since the start of the refinement [s].
    pub seconds: f64,
}

/// The result: the last level's scene (its `n` or knots along the cell and
/// its `n_u` in the source), minimum and estimate, every level, and why the
/// refinement stopped.
pub struct SurfaceAdapted {
    pub scene: Scene,
    pub relaxed: SurfaceRelaxed,
    pub estimate: Estimate,
    pub levels: Vec<SurfaceLevel>,
    /// Whether the last level's estimate is at most the tolerance (or at the
    /// energies' rounding floor).
    pub converged: bool,
    pub reason: String,
    pub tolerance: f64,
}

/// `relax --adapt tol` of the 2-D scene `scene` from `guess`: levels until
/// the estimate is at most `tol`, or the next level would have more than
/// `max_n` coefficients per field in a direction or be beyond the resource
/// limits (stopped short, with the reason). `show` sees each level when it
/// is done. A level that is not a certified minimum is an error naming it.
pub fn adapt(
    scene: &Scene,
    guess: &SurfaceGuess,
    (tol, max_n): (f64, usize),
    show: &mut dyn FnMut(&SurfaceLevel),
) -> Result<SurfaceAdapted> {
    let t0 = Instant::now();
    let mut scene = scene.clone();
    let mut relaxed = surface::relax(&scene, guess)?;
    let mut levels = vec![];
    loop {
        let (n, n_u) = (scene.discretization.n, relaxed.surface.n_u());
        if let Some(why) = relaxed.not_minimum() {
            return Err(Error::Solver(format!(
                "relax --adapt: the level with n = {n}, n_u = {n_u} is not a certified minimum: {why}"
            )));
        }
        let b = bisected_minimum(&scene, &relaxed.surface, &relaxed.relaxation)?;
        let coarsened = coarsened(&scene, &b)?;
        let level = SurfaceLevel {
            n,
            n_u,
            energy: relaxed.relaxation.energy,
            fine_energy: b.estimate.fine_energy,
            estimate: b.estimate.relative,
            coarsened,
            refined: [false; 2],
            spans_along: scene.discretization.knots(scene.l0).spans(),
            bisected_along: 0,
            seconds: t0.elapsed().as_secs_f64(),
        };
        let next = if b.estimate.relative <= tol {
            Err((
                true,
                format!("the estimate is at most the tolerance {tol:e}"),
            ))
        } else if b.estimate.at_floor {
            Err((
                true,
                "the estimate is at the energies' rounding floor".into(),
            ))
        } else {
            let eta = || indicators_along(&relaxed.surface, &b.surface, &[(&b.carried, &b.x)]);
            let refinement = Refinement::chosen(&scene, coarsened, (eta, MARKED_FRACTION))?;
            refined_scene(&scene, &refinement, max_n, resources::Job::Shape)
                .map(|next| (next, refinement))
                .map_err(|why| (false, why))
        };
        let (next, refined) = match next {
            Ok(next) => next,
            Err((converged, reason)) => {
                show(&level);
                levels.push(level);
                return Ok(SurfaceAdapted {
                    scene,
                    relaxed,
                    estimate: b.estimate,
                    levels,
                    converged,
                    reason,
                    tolerance: tol,
                });
            }
        };
        let level = SurfaceLevel {
            refined: refined.directions(),
            bisected_along: refined.along.len(),
            ..level
        };
        show(&level);
        levels.push(level);
        let surface = SurfaceModel::new(&next)?;
        let start = onto(&b.surface, &surface, b.x)?;
        relaxed = surface::relax_from(&next, surface, start, t0)?;
        scene = next;
    }
}

/// The state `x` of `from` on the mesh of `to`: itself where the meshes are
/// the same, else interpolated ([`carry`]).
pub fn onto(from: &SurfaceModel, to: &SurfaceModel, x: Vec<f64>) -> Result<Vec<f64>> {
    if from.n_u() == to.n_u() && from.n_v() == to.n_v() {
        Ok(x)
    } else {
        carry(from, to, &x).ok_or_else(singular)
    }
}

/// `ΔE_u` and `ΔE_v` of the bisected minimum `b` of `scene` ([`SurfaceLevel::coarsened`]).
fn coarsened(scene: &Scene, b: &Bisected) -> Result<[Option<f64>; 2]> {
    let [u, v] = halfway(scene, &b.scene)?;
    let rise = |m: &SurfaceModel| -> Result<Option<f64>> {
        let x = carry(&b.surface, m, &b.x).ok_or_else(singular)?;
        Ok(m.energy(&x).map(|e| e - b.estimate.fine_energy))
    };
    Ok([rise(&u)?, rise(&v)?])
}

/// The models of the two meshes between `scene`'s and its bisection `fine`:
/// back to `scene`'s mesh around the cell (`fine`'s `n`, `scene`'s `n_u`),
/// and back along it (`scene`'s `n`, `fine`'s `n_u`).
pub fn halfway(scene: &Scene, fine: &Scene) -> Result<[SurfaceModel; 2]> {
    let mesh = |along: &Scene, around: &Scene| -> Result<SurfaceModel> {
        let mut s = along.clone();
        s.discretization.around = around.discretization.around;
        SurfaceModel::new(&s)
    };
    Ok([mesh(fine, scene)?, mesh(scene, fine)?])
}

/// Which directions, around the cell and along it, to refine after the
/// rises `[ΔE_u, ΔE_v]` ([`SHARE`]; a direction whose rise is undefined is
/// refined, both where neither rises).
pub fn directions([du, dv]: [Option<f64>; 2]) -> [bool; 2] {
    let (du, dv) = (du.unwrap_or(f64::INFINITY), dv.unwrap_or(f64::INFINITY));
    let top = du.max(dv);
    if top > 0.0 && top.is_finite() {
        [du >= SHARE * top, dv >= SHARE * top]
    } else if top > 0.0 {
        [du.is_infinite(), dv.is_infinite()]
    } else {
        [true, true]
    }
}

/// What a level refines: `n_u` doubled where `around`, and the spans along
/// the cell `along` (their indices in increasing order: none, some or every
/// one) bisected.
#[derive(Clone, Debug, PartialEq)]
pub struct Refinement {
    pub around: bool,
    pub along: Vec<usize>,
}

impl Refinement {
    /// `n_u` doubled where `around`, every span along the cell of `scene`
    /// bisected where `along`.
    pub fn whole(scene: &Scene, [around, along]: [bool; 2]) -> Self {
        let spans = scene.discretization.knots(scene.l0).spans();
        let along = if along { (0..spans).collect() } else { vec![] };
        Refinement { around, along }
    }

    /// The directions after the rises `[ΔE_u, ΔE_v]` ([`directions`]), and
    /// along the cell the spans of `scene` that the indicators `eta` (one
    /// per span, made only where the spans along the cell are refined)
    /// choose ([`crate::jobs::adapt::spans_to_bisect`]: the spans holding
    /// the fraction `share` of them, and neighbour balance, as on an
    /// axisymmetric scene).
    pub fn chosen(
        scene: &Scene,
        rises: [Option<f64>; 2],
        (eta, share): (impl FnOnce() -> Result<Vec<f64>>, f64),
    ) -> Result<Self> {
        let [around, along] = directions(rises);
        let along = if along {
            spans_to_bisect(&scene.discretization.knots(scene.l0), &eta()?, share)
        } else {
            vec![]
        };
        Ok(Refinement { around, along })
    }

    /// Whether it refines around the cell and along it.
    pub fn directions(&self) -> [bool; 2] {
        [self.around, !self.along.is_empty()]
    }
}

/// The next level's scene after `scene` with the refinement `r`: `n_u`
/// doubled where it says, the spans it lists along the cell bisected (every
/// span of a scene with `n` graded: `n` graded anew; else the knots listed,
/// `discretization.knots`, each bisected span cut at its midpoint). `Err`
/// with the reason where it would have more than `max_n` coefficients per
/// field in a direction, or it (for `job`) or its bisection (for its own
/// estimate) is beyond the resource limits.
pub fn refined_scene(
    scene: &Scene,
    r: &Refinement,
    max_n: usize,
    job: resources::Job,
) -> std::result::Result<Scene, String> {
    let d = &scene.discretization;
    let knots = d.knots(scene.l0);
    let n_u = d.around.map_or(0, |a| a.n);
    let n = d.n + r.along.len();
    let n_u = if r.around { 2 * n_u } else { n_u };
    if n.max(n_u) > max_n {
        return Err(format!(
            "the next level (n = {n}, n_u = {n_u}) would have more than --max-n {max_n} coefficients per field in a direction"
        ));
    }
    let graded = d.interior.is_none() && (r.along.is_empty() || r.along.len() == knots.spans());
    let next = if graded {
        scene.with_mesh(n, n_u)
    } else if r.along.is_empty() {
        scene.with_n_u(n_u)
    } else {
        let (bisected, _) = knots.bisect(&r.along, &[]);
        scene
            .with_knots(bisected.interior())
            .and_then(|s| s.with_n_u(n_u))
    }
    .map_err(|e| e.to_string())?;
    resources::check(&next, job)
        .and_then(|()| bisected_scene(&next).map(|_| ()))
        .map_err(|e| {
            format!("the next level (n = {n}, n_u = {n_u}) is beyond the resource limits: {e}")
        })?;
    Ok(next)
}

/// A scene whose mesh along the cell holds the meshes of `a` and `b`, two
/// refinements of one scene: the one that holds the other, else the union
/// of their knots (knots closer than 1e-9 L0 taken as one: a graded mesh
/// bisected whole and its spans cut at their midpoints place the same knot
/// to rounding).
fn along_both(a: &Scene, b: &Scene) -> Result<Scene> {
    let (ka, kb) = (a.discretization.knots(a.l0), b.discretization.knots(b.l0));
    let mut union: Vec<f64> = ka.interior().iter().chain(kb.interior()).copied().collect();
    union.sort_by(f64::total_cmp);
    union.dedup_by(|x, y| (*x - *y).abs() <= 1e-9 * a.l0);
    if union.len() == ka.interior().len() {
        Ok(a.clone())
    } else if union.len() == kb.interior().len() {
        Ok(b.clone())
    } else {
        a.with_knots(&union)
    }
}

/// The two ends of `neb --adapt` on a 2-D scene: each guess refined as
/// `relax --adapt` refines it ([`adapt`]), a mesh that holds both (along
/// the cell the union of their knots, around it the larger `n_u`: the
/// coarser mesh's splines are the finer one's), and both ends relaxed
/// again there from their adapted minima and certified.
pub struct AdaptedEnds {
    /// The scene on the common mesh (its `n` or knots and its `n_u` in the
    /// source).
    pub scene: Scene,
    pub surface: SurfaceModel,
    pub from: Endpoint,
    pub to: Endpoint,
    /// Each end's refinement.
    pub adapted: [SurfaceAdapted; 2],
}

/// [`AdaptedEnds`] of `scene` from the guesses `from` and `to` (refined side
/// by side, each deterministic), to `tol` with at most `max_n` coefficients
/// per field in a direction; `show` sees each level with the end's name
/// (`from`, `to`).
pub fn band_ends(
    scene: &Scene,
    (from, to): (&SurfaceGuess, &SurfaceGuess),
    (tol, max_n): (f64, usize),
    show: &(dyn Fn(&str, &SurfaceLevel) + Sync),
) -> Result<AdaptedEnds> {
    let end = |guess: &SurfaceGuess, name: &str| {
        adapt(scene, guess, (tol, max_n), &mut |l: &SurfaceLevel| {
            show(name, l)
        })
    };
    let (a, b) = rayon::join(|| end(from, "from"), || end(to, "to"));
    let (a, b) = (a?, b?);
    let n_u = a.relaxed.surface.n_u().max(b.relaxed.surface.n_u());
    let common = along_both(&a.scene, &b.scene)?.with_n_u(n_u)?;
    let n = common.discretization.n;
    resources::check(&common, resources::Job::Band)?;
    let surface = SurfaceModel::new(&common)?;
    let relaxed = |ad: &SurfaceAdapted| -> Result<SurfaceRelaxed> {
        let start = onto(
            &ad.relaxed.surface,
            &surface,
            ad.relaxed.relaxation.x.clone(),
        )?;
        surface::relax_from(&common, surface.clone(), start, Instant::now())
    };
    let (ra, rb) = rayon::join(|| relaxed(&a), || relaxed(&b));
    let origin = |guess: &SurfaceGuess| format!("{guess} (adapted, n = {n}, n_u = {n_u})");
    let from = certified(origin(from), ra?)?;
    let to = certified(origin(to), rb?)?;
    Ok(AdaptedEnds {
        scene: common,
        surface,
        from,
        to,
        adapted: [a, b],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `configs/surface/turned.toml` on `n` coefficients along the cell and
    /// 8 around it.
    fn turned(n: usize) -> Scene {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/configs/surface/turned.toml"
        ))
        .expect("the shipped scene is readable");
        let scene = Scene::from_toml(&text, "turned", "test").expect("the shipped scene is valid");
        scene.with_mesh(n, 8).expect("a mesh of the shipped scene")
    }

    /// The interior knots along the cell of `scene`.
    fn interior(scene: &Scene) -> Vec<f64> {
        scene.discretization.knots(scene.l0).interior().to_vec()
    }

    /// Two ends refined in different spans band on the union of their
    /// knots; an end whose mesh holds the other's is taken as it is; and a
    /// graded mesh bisected whole (`n` = 13) meets the same mesh cut at its
    /// midpoints (listed knots) as one mesh, its knots equal to rounding.
    #[test]
    fn the_ends_mesh_along_the_cell_holds_both() {
        let scene = turned(8);
        let knots = scene.discretization.knots(scene.l0);
        let cut = |spans: &[usize]| {
            let (k, _) = knots.bisect(spans, &[]);
            scene.with_knots(k.interior()).expect("bisected knots")
        };
        let (a, b) = (cut(&[0]), cut(&[3, 4]));
        let both = along_both(&a, &b).expect("the union");
        assert_eq!(interior(&both), interior(&cut(&[0, 3, 4])));
        let holds = along_both(&a, &cut(&[0, 1])).expect("the finer");
        assert_eq!(interior(&holds), interior(&cut(&[0, 1])));
        let every = cut(&[0, 1, 2, 3, 4]);
        let graded = turned(13);
        let one = along_both(&graded, &every).expect("one mesh");
        assert_eq!(one.discretization.interior, None);
        assert_eq!(one.discretization.n, 13);
        for (x, y) in interior(&graded).iter().zip(&interior(&every)) {
            assert!((x - y).abs() <= 1e-12, "{x} against {y}");
        }
    }
}
