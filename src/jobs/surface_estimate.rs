//! The barrier's discretization error estimate of a 2-D band (issue 40), as
//! the axisymmetric band's ([`crate::jobs::adapt::barrier_estimate`]) but
//! with every span bisected in both directions: `n_u` doubled around the
//! cell and every knot span along it halved. The highest saddle and the
//! first end are carried over to that mesh ([`carry`]), the saddle refined
//! there on the exact 2-D Hessian along its unstable mode and the end
//! relaxed (where that refinement fails, the highest segment's band is
//! continued there instead, [`band_on_bisected`]); the change of the
//! forward barrier, times the Richardson factor of the lower degree,
//! relative to the bisected barrier, estimates the band's barrier's error.
//! A turn half a knot spacing
//! ([`crate::model::surface::RuleCheck`]) shows only the mesh's pinning.
//! [`minimum`] is the same estimate of a 2-D minimum's energy.

use crate::error::{Error, Result};
use crate::jobs::adapt::{relative, richardson_of};
use crate::jobs::chain::{Chain, Segments};
use crate::jobs::outcome::Estimate;
use crate::jobs::surface_band::Surface;
use crate::jobs::transition::{SADDLE_MAX_ITER, SADDLE_TOL};
use crate::jobs::turns;
use crate::model::surface::SurfaceModel;
use crate::numerics::landscape::energy_noise;
use crate::numerics::metric::same_point;
use crate::numerics::minimize::{self, Relaxation};
use crate::numerics::neb::refine::refine_off;
use crate::numerics::Silent;
use crate::scene::{resources, Scene};

/// A 2-D band's barrier estimate.
#[derive(Clone, Debug)]
pub struct SurfaceEstimate {
    /// Coefficients per field along the cell (`n`) and around it (`n_u`) of
    /// the bisected mesh.
    pub n: usize,
    pub n_u: usize,
    /// The forward barrier (saddle minus first end) there (energy units).
    pub fine_barrier: f64,
    /// `2^r/(2^r − 1) · |B_h − B_{h/2}| / |B_{h/2}|`, `r = 2(min(p, p_u) −
    /// 1)` (the denominator raised to the rounding noise where smaller).
    pub relative: f64,
    /// How the saddle refinement on the bisected mesh stopped.
    pub refinement: String,
}

impl SurfaceEstimate {
    /// The estimate of the band's forward `barrier` on `scene` against
    /// `fine_barrier` on its bisected mesh `fine` (the model of
    /// `fine_scene`), `noise` the rounding of the latter's two energies;
    /// `refinement` says how its saddle was found there.
    fn against(
        scene: &Scene,
        (fine_scene, fine): (&Scene, &SurfaceModel),
        (barrier, fine_barrier, noise): (f64, f64, f64),
        refinement: String,
    ) -> Self {
        let p = scene.discretization.p.min(fine.landscape.u.knots.degree());
        SurfaceEstimate {
            n: fine_scene.discretization.n,
            n_u: fine.n_u(),
            fine_barrier,
            relative: relative(
                richardson_of(p) * (barrier - fine_barrier).abs(),
                fine_barrier,
                noise,
            ),
            refinement,
        }
    }
}

/// `scene` with every knot span bisected: `n − p` spans along the cell
/// become `2(n − p)` (`n` graded as before, or each listed span
/// `discretization.knots` cut at its midpoint), `n_u` around it `2 n_u`
/// (the rules per span kept); refused where one shape of it is beyond the
/// resource limits ([`resources::check`]: the estimate is then not made,
/// the job is).
pub fn bisected_scene(scene: &Scene) -> Result<Scene> {
    let mut fine = scene.clone();
    let d = &mut fine.discretization;
    let around = d.around.as_mut().ok_or_else(|| Error::Scene {
        file: scene.name.clone(),
        key: "discretization.n_u".into(),
        reason: "the 2-D barrier estimate needs a scene with coefficients around the cell".into(),
    })?;
    around.n *= 2;
    if d.interior.is_some() {
        d.interior = Some(listed_knots_bisected(scene));
    }
    d.n = 2 * (d.n - d.p) + d.p;
    resources::check(&fine, resources::Job::Shape)?;
    Ok(fine)
}

/// The interior knots along the cell of `scene` with every span cut at its
/// midpoint (for a scene that lists its knots, `discretization.knots`).
fn listed_knots_bisected(scene: &Scene) -> Vec<f64> {
    let knots = scene.discretization.knots(scene.l0);
    let every: Vec<usize> = (0..knots.spans()).collect();
    knots.bisect(&every, &[]).0.interior().to_vec()
}

/// The state `x` of `coarse` carried over to `fine`: each field interpolated
/// at `fine`'s Greville abscissae, first around the cell ring by ring, then
/// along it column by column (exact where the meshes nest, as uniform knots
/// bisected do: the coarse splines are fine ones). `None` where the
/// periodic interpolation is singular.
pub fn carry(coarse: &SurfaceModel, fine: &SurfaceModel, x: &[f64]) -> Option<Vec<f64>> {
    let (cu, fu) = (&coarse.landscape.u.knots, &fine.landscape.u.knots);
    let (cv, fv) = (&coarse.landscape.v.knots, &fine.landscape.v.knots);
    let (nu, fnu, fnv) = (coarse.n_u(), fine.n_u(), fine.n_v());
    let mut fields: [Vec<f64>; 3] = Default::default();
    for (out, c) in fields.iter_mut().zip(coarse.coefficients(x)) {
        let rings = c
            .chunks(nu)
            .map(|ring| fu.interpolate(|u| cu.evaluate(ring, u)[0]))
            .collect::<Option<Vec<Vec<f64>>>>()?;
        *out = vec![0.0; fnv * fnu];
        for k in 0..fnu {
            let column: Vec<f64> = rings.iter().map(|r| r[k]).collect();
            let along = fv.interpolate(|v| cv.evaluate(&column, v)[0]);
            for (j, value) in along.into_iter().enumerate() {
                out[j * fnu + k] = value;
            }
        }
    }
    Some(fine.free_of(&fields))
}

/// The estimate of the barrier of `chain` (a 2-D band on `surface`, the
/// model of `scene`): `None` unless every band converged to a first-order
/// saddle; an `Err` where the bisected mesh cannot be built, or neither the
/// saddle's refinement there nor the band continued there gives a refined
/// saddle, or the first end's relaxation there fails (the barrier is then
/// unresolved).
pub fn estimate(
    scene: &Scene,
    surface: &SurfaceModel,
    chain: &Chain,
) -> Option<Result<SurfaceEstimate>> {
    estimate_on_bisected(scene, surface, chain).map(|r| r.map(|(e, _)| e))
}

/// The bisected mesh of a 2-D barrier's estimate and its refined saddle and
/// relaxed first end there.
pub struct BisectedPath {
    pub scene: Scene,
    pub surface: SurfaceModel,
    /// The saddle refined there and the first end relaxed there (their free
    /// coefficients).
    pub saddle: Vec<f64>,
    pub start: Vec<f64>,
    /// The level's saddle and first end carried over there, before the
    /// refinement and the relaxation.
    pub carried: [Vec<f64>; 2],
}

/// [`estimate`] with its bisected mesh and states: `None` unless every band
/// converged to a first-order saddle; the highest saddle refined again on
/// the bisected mesh where it was refined, and where that fails, or it was
/// not refined, the highest segment's band continued there
/// ([`band_on_bisected`]); an `Err` only where both fail.
pub fn estimate_on_bisected(
    scene: &Scene,
    surface: &SurfaceModel,
    chain: &Chain,
) -> Option<Result<(SurfaceEstimate, BisectedPath)>> {
    let t = &chain.whole;
    if !(chain.converged() && chain.first_order()) {
        return None;
    }
    let refined = t.refinement.as_ref().is_some_and(|r| r.stop.succeeded());
    let direct = refined.then(|| {
        let saddle = &t.band.images[t.saddle.image];
        let start = &t.band.images[0];
        let barrier = t.profile.forward_barrier;
        bisected(
            scene,
            surface,
            (saddle, &t.saddle.unstable_mode),
            start,
            barrier,
        )
    });
    Some(match direct {
        Some(Ok(made)) => Ok(made),
        Some(Err(first)) => band_on_bisected(scene, surface, chain).map_err(|second| {
            Error::Solver(format!(
                "{first}; the band continued on the bisected mesh: {second}"
            ))
        }),
        None => band_on_bisected(scene, surface, chain),
    })
}

/// The estimate from the band itself on the bisected mesh, where the
/// saddle carried over alone does not refine there (a saddle the coarse
/// mesh resolves poorly can be far from the bisected mesh's): the highest
/// segment's band carried over exactly, its ends relaxed and certified
/// there, relaxed as a band from the carried images with its saddle
/// refined on the exact 2-D Hessian; the forward barrier is then that
/// saddle minus the chain's first end relaxed there, compared with the
/// coarse one as in [`bisected`]. Refused where that band does not end at
/// a refined first-order saddle.
pub fn band_on_bisected(
    scene: &Scene,
    surface: &SurfaceModel,
    chain: &Chain,
) -> Result<(SurfaceEstimate, BisectedPath)> {
    let segment = chain
        .highest_segment()
        .ok_or_else(|| Error::Solver("a chain without segments".into()))?;
    let fine_scene = bisected_scene(scene)?;
    let fine = SurfaceModel::new(&fine_scene)?;
    let carried = segment
        .band
        .images
        .iter()
        .map(|x| carry(surface, &fine, x))
        .collect::<Option<Vec<Vec<f64>>>>()
        .ok_or_else(singular)?;
    let segments = Surface::new(&fine_scene, &fine)?;
    let end = |x: &Vec<f64>, which: &str| {
        segments.minimum_at(
            x.clone(),
            format!("the segment's {which} on the bisected mesh"),
        )
    };
    let (a, b) = rayon::join(
        || end(&carried[0], "start"),
        || end(&carried[carried.len() - 1], "end"),
    );
    let (a, b) = (a?, b?);
    let t = segments.band(&a, &b, Some(carried.clone()), &mut Silent)?;
    let refined = t.refinement.as_ref().is_some_and(|r| r.stop.succeeded());
    if !(t.band.converged && refined && t.saddle.is_first_order()) {
        return Err(Error::Solver(format!(
            "the band on the bisected mesh did not end at a refined first-order saddle ({}; the saddle has {} negative eigenvalues)",
            t.band.reason, t.saddle.negative
        )));
    }
    // the chain's first end on the bisected mesh (the segment may start later)
    let chain_start = carry(surface, &fine, &chain.whole.band.images[0]).ok_or_else(singular)?;
    let (start, start_energy) = if same_point(segments.metric(), &chain_start, &carried[0]) {
        (a.relaxation.x, a.relaxation.energy)
    } else {
        let (x, energy, _) = relaxed_on(&fine_scene, &fine, chain_start.clone())?;
        (x, energy)
    };
    let saddle = t.band.images[t.saddle.image].clone();
    let fine_barrier = t.saddle.energy - start_energy;
    let noise = energy_noise(&fine, &saddle) + energy_noise(&fine, &start);
    let estimate = SurfaceEstimate::against(
        scene,
        (&fine_scene, &fine),
        (chain.whole.profile.forward_barrier, fine_barrier, noise),
        format!(
            "not used; the band continued on the bisected mesh converged after {} iterations",
            t.band.iterations
        ),
    );
    let states = BisectedPath {
        scene: fine_scene,
        surface: fine,
        saddle,
        start,
        carried: [carried[segment.saddle.image].clone(), chain_start],
    };
    Ok((estimate, states))
}

/// [`estimate`] from the `saddle` and its unstable mode, the first end
/// `start` and the band's forward `barrier`.
fn bisected(
    scene: &Scene,
    surface: &SurfaceModel,
    (saddle, mode): (&[f64], &[f64]),
    start: &[f64],
    barrier: f64,
) -> Result<(SurfaceEstimate, BisectedPath)> {
    let fine_scene = bisected_scene(scene)?;
    let fine = SurfaceModel::new(&fine_scene)?;
    let s = carry(surface, &fine, saddle).ok_or_else(singular)?;
    let shifted: Vec<f64> = saddle.iter().zip(mode).map(|(a, b)| a + b).collect();
    // a direction, not a shape: the carried-over difference
    let direction: Vec<f64> = carry(surface, &fine, &shifted)
        .ok_or_else(singular)?
        .iter()
        .zip(&s)
        .map(|(a, b)| a - b)
        .collect();
    let a = carry(surface, &fine, start).ok_or_else(singular)?;
    let metric = fine.metric()?;
    // the saddle's index off the turn where every turn is a symmetry, as the
    // band's refinement counts it ([`Surface`]'s band)
    let flat = (!scene.actuation_depends_on_u())
        .then(|| turns::generator(&fine, &metric, &s))
        .flatten();
    let (refined, relaxed) = rayon::join(
        || {
            refine_off(
                &fine,
                &metric,
                &s,
                (&direction, flat.as_deref()),
                SADDLE_TOL,
                scene.neb.settings.max_step,
                SADDLE_MAX_ITER,
            )
        },
        || relaxed_on(&fine_scene, &fine, a.clone()),
    );
    let refined = refined.ok_or_else(|| {
        Error::Shape("the saddle carried over to the bisected mesh is outside the landscape".into())
    })?;
    if !refined.stop.succeeded() {
        return Err(Error::Solver(format!(
            "the saddle refinement on the bisected mesh {}",
            refined.stop
        )));
    }
    let (start, start_energy, _) = relaxed?;
    let fine_barrier = refined.energy - start_energy;
    let noise = energy_noise(&fine, &refined.x) + energy_noise(&fine, &start);
    let estimate = SurfaceEstimate::against(
        scene,
        (&fine_scene, &fine),
        (barrier, fine_barrier, noise),
        refined.stop.to_string(),
    );
    let states = BisectedPath {
        scene: fine_scene,
        surface: fine,
        saddle: refined.x,
        start,
        carried: [s, a],
    };
    Ok((estimate, states))
}

/// The refusal of a carry whose periodic interpolation is singular.
pub fn singular() -> Error {
    Error::Solver("the periodic interpolation onto the bisected mesh is singular (rounding)".into())
}

/// `start` relaxed on the bisected mesh `fine` (of `fine_scene`) by the
/// scene's solver to its tolerance ([`minimize::converge`]: a start carried
/// over from a certified minimum, whose certificate is the coarse one's):
/// the point, its energy and the iterations.
fn relaxed_on(
    fine_scene: &Scene,
    fine: &SurfaceModel,
    start: Vec<f64>,
) -> Result<(Vec<f64>, f64, u64)> {
    minimize::converge(
        fine,
        &fine.norms()?,
        start,
        &fine_scene.solver,
        None::<Silent>,
    )
    .map_err(|e| Error::Solver(format!("the relaxation on the bisected mesh: {e}")))
}

/// The discretization error estimate of the 2-D minimum `rel` of `surface`
/// (the model of `scene`), as `relax`'s on an axisymmetric scene
/// ([`crate::jobs::adapt::estimate`]) with every span bisected along and
/// around the cell: `rel` carried over exactly and relaxed there, the
/// change times the Richardson factor of the lower degree, relative to the
/// bisected energy.
pub fn minimum(scene: &Scene, surface: &SurfaceModel, rel: &Relaxation) -> Result<Estimate> {
    Ok(bisected_minimum(scene, surface, rel)?.estimate)
}

/// The 2-D minimum `rel` of `surface` relaxed on the bisected mesh, and the
/// estimate [`minimum`] makes of it.
pub struct Bisected {
    pub scene: Scene,
    pub surface: SurfaceModel,
    /// The relaxed state there (its free coefficients).
    pub x: Vec<f64>,
    /// The level's minimum carried over there, before the relaxation.
    pub carried: Vec<f64>,
    pub estimate: Estimate,
}

/// [`minimum`] with the bisected mesh and its relaxed state.
pub fn bisected_minimum(
    scene: &Scene,
    surface: &SurfaceModel,
    rel: &Relaxation,
) -> Result<Bisected> {
    let fine_scene = bisected_scene(scene)?;
    let fine = SurfaceModel::new(&fine_scene)?;
    let start = carry(surface, &fine, &rel.x).ok_or_else(singular)?;
    let (x, energy, iterations) = relaxed_on(&fine_scene, &fine, start.clone())?;
    let change = (rel.energy - energy).abs();
    let noise = energy_noise(surface, &rel.x) + energy_noise(&fine, &x);
    let p = scene.discretization.p.min(fine.landscape.u.knots.degree());
    let estimate = Estimate {
        fine_energy: energy,
        relative: relative(richardson_of(p) * change, energy, noise),
        iterations,
        at_floor: change <= 10.0 * noise,
    };
    Ok(Bisected {
        scene: fine_scene,
        surface: fine,
        x,
        carried: start,
        estimate,
    })
}

/// The indicator of each span along the cell of `coarse`: the energy the
/// bisection took out of it, `η_s = Σ |Σ_{k ∈ s} (e_k(before) − e_k(after))|`
/// over the `pairs` (before, after) of states of `fine` (the bisection of
/// `coarse`), `e_k` the energy of `fine`'s quadrature point `k` (energy
/// units), the points of a ring around the cell summed into the span of
/// their `v` ([`crate::jobs::adapt`]'s indicator, on a surface).
pub fn indicators_along(
    coarse: &SurfaceModel,
    fine: &SurfaceModel,
    pairs: &[(&[f64], &[f64])],
) -> Result<Vec<f64>> {
    let undefined = || Error::Shape("--adapt: a level's energy density is undefined".into());
    let knots = &coarse.landscape.v.knots;
    let (p, spans) = (knots.degree, knots.spans());
    let ring = fine.landscape.u.points();
    let mut eta = vec![0.0; spans];
    for (before, after) in pairs {
        let e = |x: &[f64]| fine.landscape.point_energies(x).ok_or_else(undefined);
        let (b, a) = (e(before)?, e(after)?);
        let mut lost = vec![0.0; spans];
        for (kv, &v) in fine.landscape.v.v.iter().enumerate() {
            let k = kv * ring..(kv + 1) * ring;
            let ring_lost: f64 = b[k.clone()].iter().zip(&a[k]).map(|(b, a)| b - a).sum();
            lost[(knots.span(v) - p).min(spans - 1)] += ring_lost;
        }
        eta.iter_mut().zip(lost).for_each(|(e, l)| *e += l.abs());
    }
    Ok(eta)
}
