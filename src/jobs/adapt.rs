//! Discretization error estimates against the bisected knots, and adaptive
//! knot refinement of minima (`relax --adapt TOL`) and bands (`neb --adapt TOL`).
//!
//! Each level relaxes the shape on its knots, then on the knots with every span
//! bisected, started from the same spline carried over exactly by knot
//! insertion. The two spaces are nested, so with exact integrals the finer
//! minimum is at most as high, and the level's error estimate is the change of
//! the minimum energy, `|Π_h − Π_{h/2}|` (a magnitude: Gauss quadrature can make
//! the finer minimum higher where its error exceeds the discretization's), times
//! the Richardson factor `2^r/(2^r − 1)` (`r = 2(p − 1)`, the energy's
//! order: 16/15 for cubics), relative to the bisected energy. Where
//! the levels are in the asymptotic range this is the true error `Π_h − Π`;
//! before it (the bisected level no better than the coarse one) it is an
//! underestimate. The indicator of span `s` is the energy the bisection took out
//! of it, `η_s = |∫_s (w_h − w_{h/2}) dv|`, both shapes on the fine quadrature
//! (the signed terms sum to the energy lost). If the estimate is at most `TOL`
//! the level is the result; else the spans holding half the indicator (Dörfler
//! marking, the largest first) are bisected, neighbours are bisected until
//! adjacent spans differ by at most a factor 2, and the next level starts from
//! the carried-over minimum.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::numerics::minimize::Relaxation;
use crate::scene::Scene;
use std::time::Instant;

pub use crate::jobs::outcome::{AdaptLevel, Adapted, Bracket, Estimate};

/// Fraction of the estimate whose spans are bisected (Dörfler's θ).
pub const MARKED_FRACTION: f64 = 0.5;

/// Largest ratio of neighbouring span lengths after a refinement.
const NEIGHBOUR_RATIO: f64 = 2.0;

/// Refines the knots of `scene` from the free coefficients `x0` until the
/// estimated relative energy error is at most `tol`, or until the next bisection
/// would need more than `max_n` coefficients per field. `done` sees each level
/// as it is finished (for progress output).
pub fn adapt(
    scene: &Scene,
    x0: Vec<f64>,
    tol: f64,
    max_n: usize,
    done: &mut dyn FnMut(&AdaptLevel),
) -> Result<Adapted> {
    if !(tol > 0.0 && tol.is_finite()) {
        return Err(Error::Argument(format!(
            "--adapt: the tolerance must be a positive number (a relative energy error), got {tol}"
        )));
    }
    bisection_applies(scene)?;
    let t0 = Instant::now();
    let mut scene = scene.with_knots(scene.discretization.knots(scene.l0).interior())?;
    let mut model = Model::new(&scene);
    let mut x = x0;
    let mut levels = vec![];
    let mut last: Option<Adapted> = None;
    loop {
        let (rel, fine, indicators) = match level(&scene, &model, x) {
            Ok(l) => l,
            Err(e) => match last {
                // a refined level that fails ends the refinement at the level before
                Some(mut a) => {
                    let estimate = a
                        .levels
                        .last()
                        .map(|l| format!("estimated relative error {:.2e} > ", l.estimate))
                        .unwrap_or_default();
                    a.reason =
                        format!("{estimate}tolerance {tol:.1e}, and the next level failed: {e}");
                    return Ok(a);
                }
                None => return Err(e),
            },
        };
        let estimate = fine.relative;
        let knots = model.basis().knots.clone();
        let level = AdaptLevel {
            n: knots.n(),
            energy: rel.energy,
            fine_energy: fine.fine_energy,
            estimate,
            iterations: (rel.iterations, fine.iterations),
            seconds: t0.elapsed().as_secs_f64(),
        };
        done(&level);
        levels.push(level);
        let marked = spans_to_bisect(&knots, &indicators, MARKED_FRACTION);
        let floor = fine.at_floor && estimate > tol;
        let (converged, reason) = if estimate <= tol {
            (
                true,
                format!("estimated relative error {estimate:.2e} ≤ tolerance {tol:.1e}"),
            )
        } else if floor {
            (false, format!("estimated relative error {estimate:.2e} > tolerance {tol:.1e}, but the energy lost to the bisection is within 10 x the rounding noise: no finer level resolves the tolerance"))
        } else {
            (false, format!(
                "estimated relative error {estimate:.2e} > tolerance {tol:.1e}, and the next level would have {} coefficients per field, more than the cap {max_n}",
                knots.n() + marked.len()
            ))
        };
        let next = bisected(&scene, &model, &rel.x, &marked);
        let result = Adapted {
            scene,
            model,
            relaxation: rel,
            levels: levels.clone(),
            indicators,
            converged,
            reason,
            tolerance: tol,
        };
        if converged || floor || knots.n() + marked.len() > max_n {
            return Ok(result);
        }
        (scene, model, x) = next?;
        last = Some(result);
    }
}

/// One level: the minimum on `model`'s knots from `x`, its [`Estimate`], and the
/// indicator per span.
fn level(scene: &Scene, model: &Model, x: Vec<f64>) -> Result<(Relaxation, Estimate, Vec<f64>)> {
    let rel = relax(scene, model, x)?;
    let (e, eta) = estimate_with_indicators(scene, model, &rel)?;
    Ok((rel, e, eta))
}

/// Refuses the bisection estimates for a scene whose energy is not monotone under
/// refinement: with `discretization.stretching = "projected"` the discrete
/// minimum lies below the limit on coarse meshes and can stay nearly unchanged
/// over a bisection before it moves (default scene, `K = 1e4`: 5.85000, 5.85010
/// and 5.86455 on 16, 32 and 64 coefficients against 5.87171), so the change
/// under one bisection does not measure the error.
fn bisection_applies(scene: &Scene) -> Result<()> {
    if scene.discretization.stretching == crate::scene::Stretching::Projected {
        return Err(Error::Refused(
            "no bisection error estimate with discretization.stretching = \"projected\": its minimum approaches the limit from below and can stall over a bisection, so the change does not measure the error; `relax` brackets the limit instead (the standard form's energy of the same shape), or use the standard form for estimates and --adapt".into(),
        ));
    }
    Ok(())
}

/// The [`Bracket`] of the minimum `rel` of `scene`; `None` unless the scene has
/// projected stretching.
pub fn projection_bracket(scene: &Scene, rel: &Relaxation) -> Option<Result<Bracket>> {
    if scene.discretization.stretching != crate::scene::Stretching::Projected {
        return None;
    }
    let mut standard = scene.clone();
    standard.discretization.stretching = crate::scene::Stretching::Standard;
    let energy = Model::new(&standard).landscape().energy(&rel.x);
    Some(
        energy
            .map(|e| Bracket {
                standard_energy: e,
                width: relative(e - rel.energy, rel.energy, 0.0),
            })
            .ok_or_else(|| {
                Error::Shape("the standard form's energy of the shape is undefined".into())
            }),
    )
}

/// Relative error above which `relax` warns (with its [`estimate`]).
pub const WARN_ABOVE: f64 = 1e-3;

/// Estimates the discretization error of the minimum `rel` of `scene` by relaxing
/// again with every knot span bisected, started from `rel` carried over exactly.
pub fn estimate(scene: &Scene, model: &Model, rel: &Relaxation) -> Result<Estimate> {
    Ok(estimate_with_indicators(scene, model, rel)?.0)
}

fn estimate_with_indicators(
    scene: &Scene,
    model: &Model,
    rel: &Relaxation,
) -> Result<(Estimate, Vec<f64>)> {
    bisection_applies(scene)?;
    let all: Vec<usize> = (0..model.basis().knots.spans()).collect();
    let (fine_scene, fine_model, start) = bisected(scene, model, &rel.x, &all)?;
    let fine = relax(&fine_scene, &fine_model, start.clone())?;
    let eta = indicators(model, &fine_model, &fine.x, &start)?;
    // With exact integrals the bisected minimum is not higher; Gauss quadrature
    // can make it higher where its error exceeds the discretization's (a base
    // narrowed to 0.05 R0 on 16 coefficients: 8e-3 higher), so the estimate
    // takes the change's magnitude.
    let change = (rel.energy - fine.energy).abs();
    let noise = crate::numerics::landscape::energy_noise(model.landscape(), &rel.x)
        + crate::numerics::landscape::energy_noise(fine_model.landscape(), &fine.x);
    let e = Estimate {
        fine_energy: fine.energy,
        relative: relative(richardson(scene) * change, fine.energy, noise),
        iterations: fine.iterations,
        at_floor: change <= 10.0 * noise,
    };
    Ok((e, eta))
}

/// [`richardson_of`] the scene's degree.
fn richardson(scene: &Scene) -> f64 {
    richardson_of(scene.discretization.p)
}

/// The Richardson factor `2^r/(2^r − 1)` of the energy's order `r = 2(p −
/// 1)` for splines of degree `p`: the true error over the change under one
/// bisection, in the asymptotic range.
pub fn richardson_of(p: usize) -> f64 {
    let r = 2.0 * (p as f64 - 1.0);
    2f64.powf(r) / (2f64.powf(r) - 1.0)
}

/// `change / |reference|`, with `|reference|` raised to the rounding `noise`
/// where it is smaller (a vanishing energy or barrier), so that the result is
/// finite; 0 where nothing changed.
pub fn relative(change: f64, reference: f64, noise: f64) -> f64 {
    if change == 0.0 {
        0.0
    } else {
        change / reference.abs().max(noise).max(f64::MIN_POSITIVE)
    }
}

/// A band's two endpoints on one knot vector: each guess relaxed with adaptive
/// refinement to `tol` ([`adapt`]), the union of the two knot vectors (on which
/// each minimum is carried over exactly by knot insertion, so both are at least
/// as well resolved there), and both relaxed again there as band endpoints.
pub struct CommonKnots {
    /// The scene with the union of the knots.
    pub scene: Scene,
    pub model: Model,
    pub from: crate::jobs::transition::Endpoint,
    pub to: crate::jobs::transition::Endpoint,
    /// The refinements of the two endpoints.
    pub adapted: [Adapted; 2],
}

/// See [`CommonKnots`].
pub fn common_knots(
    scene: &Scene,
    from: &crate::jobs::guess::Guess,
    to: &crate::jobs::guess::Guess,
    tol: f64,
    max_n: usize,
    done: &mut dyn FnMut(&AdaptLevel),
) -> Result<CommonKnots> {
    let model = Model::new(scene);
    let mut refine = |g: &crate::jobs::guess::Guess| -> Result<Adapted> {
        let a = adapt(
            scene,
            crate::jobs::guess::start(scene, &model, g)?,
            tol,
            max_n,
            done,
        )?;
        if !a.converged {
            return Err(Error::Solver(format!(
                "--adapt: endpoint `{g}`: {}",
                a.reason
            )));
        }
        Ok(a)
    };
    let (a, b) = (refine(from)?, refine(to)?);
    let (ka, kb) = (&a.model.basis().knots, &b.model.basis().knots);
    let (union, ca) = ka.insert(kb.interior(), &a.model.dofs().fields_of(&a.relaxation.x));
    let (other, cb) = kb.insert(ka.interior(), &b.model.dofs().fields_of(&b.relaxation.x));
    debug_assert_eq!(union, other);
    let s = scene.with_knots(union.interior())?;
    let m = Model::new(&s);
    let end = |c: &[Vec<f64>], g: &crate::jobs::guess::Guess| {
        crate::jobs::transition::endpoint_at(
            &s,
            &m,
            m.dofs().free_of(c),
            g.to_string(),
            None::<crate::numerics::Silent>,
        )
    };
    let (ea, eb) = (end(&ca, from)?, end(&cb, to)?);
    Ok(CommonKnots {
        scene: s.clone(),
        model: m.clone(),
        from: ea,
        to: eb,
        adapted: [a, b],
    })
}

/// The discretization error of a band's barrier, estimated against its
/// bisection: the highest saddle and the start, carried over exactly to the
/// knots with every span bisected, are refined there (the saddle on the exact
/// Hessian along its carried-over unstable mode, the start relaxed).
#[derive(Clone, Debug)]
pub struct BarrierEstimate {
    /// The forward barrier (saddle minus start) on the bisected knots.
    pub fine_barrier: f64,
    /// `2^r/(2^r − 1) · |B_h − B_{h/2}| / |B_{h/2}|` (the denominator raised to the rounding noise where smaller), `r = 2(p − 1)`.
    pub relative: f64,
    /// How the saddle refinement on the bisected knots stopped.
    pub refinement: String,
    /// Per span: the energy the bisection took out of it at the saddle plus at
    /// the start (energy units).
    pub indicators: Vec<f64>,
}

/// A band's start relaxed on its knots with every span bisected: the part
/// of the barrier estimate that needs the start alone, made ahead (beside
/// the band, where a core is free) by [`fine_start`].
pub struct FineStart {
    /// The start (free coefficients of the coarse model) it was relaxed from.
    from: Vec<f64>,
    /// Its relaxation on the bisected knots; `None` where that failed (the
    /// estimate then relaxes it again and reports why).
    relaxed: Option<Relaxation>,
}

impl FineStart {
    /// The relaxation made ahead, where it was made from `start` (the same
    /// bits) and succeeded.
    fn of(ahead: Option<&FineStart>, start: &[f64]) -> Option<Relaxation> {
        let same = |f: &&FineStart| {
            f.from.len() == start.len()
                && f.from
                    .iter()
                    .zip(start)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
        };
        ahead.filter(same).and_then(|f| f.relaxed.clone())
    }
}

/// The start `start` (free coefficients of `model`) relaxed on the knots with
/// every span bisected, as the barrier estimate relaxes it; `None` where the
/// scene makes no bisection estimate.
pub fn fine_start(scene: &Scene, model: &Model, start: &[f64]) -> Option<FineStart> {
    bisection_applies(scene).ok()?;
    let all: Vec<usize> = (0..model.basis().knots.spans()).collect();
    let relaxed = bisected(scene, model, start, &all)
        .and_then(|(s, m, a)| relax(&s, &m, a))
        .ok();
    Some(FineStart {
        from: start.to_vec(),
        relaxed,
    })
}

/// See [`BarrierEstimate`]; `saddle` and `start` are free coefficients of
/// `model`, `mode` the saddle's unstable mode, `barrier` the band's; the
/// start's relaxation on the bisected knots taken from `ahead` where it was
/// made from `start` ([`fine_start`]).
pub fn barrier_estimate(
    scene: &Scene,
    model: &Model,
    (saddle, mode): (&[f64], &[f64]),
    start: &[f64],
    barrier: f64,
    ahead: Option<&FineStart>,
) -> Result<BarrierEstimate> {
    bisection_applies(scene)?;
    let all: Vec<usize> = (0..model.basis().knots.spans()).collect();
    let (fine_scene, fine_model, s) = bisected(scene, model, saddle, &all)?;
    let shifted: Vec<f64> = saddle.iter().zip(mode).map(|(a, b)| a + b).collect();
    // a direction, not a shape: the carried-over difference (fixed values cancel)
    let direction: Vec<f64> = carry(model, &fine_model, &all, &shifted)
        .iter()
        .zip(&s)
        .map(|(a, b)| a - b)
        .collect();
    let a = carry(model, &fine_model, &all, start);
    let metric = crate::jobs::transition::metric(&fine_scene, &fine_model)?;
    let refine = || {
        crate::numerics::neb::refine::refine(
            fine_model.landscape(),
            metric.as_ref(),
            &s,
            &direction,
            crate::jobs::transition::SADDLE_TOL,
            scene.neb.settings.max_step,
            crate::jobs::transition::SADDLE_MAX_ITER,
        )
    };
    // the saddle's refinement and the start's relaxation are independent: in
    // parallel (each deterministic, so the result does not depend on threads
    // nor on whether the start was relaxed ahead)
    let (refined, start) = match FineStart::of(ahead, start) {
        Some(relaxed) => (refine(), Ok(relaxed)),
        None => rayon::join(refine, || relax(&fine_scene, &fine_model, a.clone())),
    };
    let refined = refined.ok_or_else(|| {
        Error::Shape(
            "the saddle carried over to the bisected knots is outside the landscape".into(),
        )
    })?;
    if !refined.stop.succeeded() {
        return Err(Error::Solver(format!(
            "the saddle refinement on the bisected knots {}",
            refined.stop
        )));
    }
    let start = start?;
    let fine_barrier = refined.energy - start.energy;
    let noise = crate::numerics::landscape::energy_noise(fine_model.landscape(), &refined.x)
        + crate::numerics::landscape::energy_noise(fine_model.landscape(), &start.x);
    let at_saddle = indicators(model, &fine_model, &refined.x, &s)?;
    let at_start = indicators(model, &fine_model, &start.x, &a)?;
    Ok(BarrierEstimate {
        fine_barrier,
        relative: relative(
            richardson(scene) * (barrier - fine_barrier).abs(),
            fine_barrier,
            noise,
        ),
        refinement: refined.stop.to_string(),
        indicators: at_saddle
            .iter()
            .zip(&at_start)
            .map(|(p, q)| p + q)
            .collect(),
    })
}

/// The barrier error estimate of a chain's highest saddle, `None` unless
/// every band converged to a first-order saddle: [`barrier_estimate`] (the
/// saddle refined again on the bisected knots) where the saddle was refined;
/// where that fails, or the saddle was not refined, [`band_estimate`] (the
/// highest segment's band continued on the bisected knots); an `Err` only
/// where both fail: the barrier is then unresolved.
pub fn chain_barrier_estimate(
    scene: &Scene,
    model: &Model,
    chain: &crate::jobs::chain::Chain,
    ahead: Option<&FineStart>,
) -> Option<Result<BarrierEstimate>> {
    let t = &chain.whole;
    if !(chain.converged() && chain.first_order()) {
        return None;
    }
    let refined = t.refinement.as_ref().is_some_and(|r| r.stop.succeeded());
    let direct = refined.then(|| {
        barrier_estimate(
            scene,
            model,
            (&t.band.images[t.saddle.image], &t.saddle.unstable_mode),
            &t.band.images[0],
            t.profile.forward_barrier,
            ahead,
        )
    });
    Some(match direct {
        Some(Ok(e)) => Ok(e),
        Some(Err(first)) => band_estimate(scene, model, chain, ahead).map_err(|second| {
            Error::Solver(format!(
                "{first}; the band continued on the bisected knots: {second}"
            ))
        }),
        None => band_estimate(scene, model, chain, ahead),
    })
}

/// The barrier error estimate from the band itself on the bisected knots:
/// the highest segment's band carried over exactly to every span bisected
/// (it starts near converged), its ends relaxed there, relaxed as a band with
/// its saddle refined; the forward barrier of the chain is then the highest
/// saddle minus the start, compared with the coarse one as in
/// [`barrier_estimate`]. Refused where that band does not converge to a
/// refined first-order saddle.
pub fn band_estimate(
    scene: &Scene,
    model: &Model,
    chain: &crate::jobs::chain::Chain,
    ahead: Option<&FineStart>,
) -> Result<BarrierEstimate> {
    bisection_applies(scene)?;
    let segment = chain
        .highest_segment()
        .ok_or_else(|| Error::Solver("a chain without segments".into()))?;
    let all: Vec<usize> = (0..model.basis().knots.spans()).collect();
    let start = &chain.whole.band.images[0];
    let (fine_scene, fine_model, fine_start) = bisected(scene, model, start, &all)?;
    let carried: Vec<Vec<f64>> = segment
        .band
        .images
        .iter()
        .map(|x| carry(model, &fine_model, &all, x))
        .collect();
    let end = |x: &Vec<f64>, origin: &str| {
        crate::jobs::transition::endpoint_at(
            &fine_scene,
            &fine_model,
            x.clone(),
            origin.to_string(),
            None::<crate::numerics::Silent>,
        )
    };
    let (a, b) = (
        end(&carried[0], "the segment's start on the bisected knots")?,
        end(
            &carried[carried.len() - 1],
            "the segment's end on the bisected knots",
        )?,
    );
    let t = crate::jobs::transition::run(
        &fine_scene,
        &fine_model,
        &a,
        &b,
        Some(carried.clone()),
        &mut crate::numerics::Silent,
    )?;
    let refined = t.refinement.as_ref().is_some_and(|r| r.stop.succeeded());
    if !(t.band.converged && refined && t.saddle.is_first_order()) {
        return Err(Error::Solver(format!(
            "the band on the bisected knots did not end at a refined first-order saddle ({})",
            t.band.reason
        )));
    }
    // the chain's start on the bisected knots (the segment may start later)
    let first = match FineStart::of(ahead, start) {
        Some(relaxed) => relaxed,
        None => relax(&fine_scene, &fine_model, fine_start.clone())?,
    };
    let saddle = &t.band.images[t.saddle.image];
    let fine_barrier = t.saddle.energy - first.energy;
    let barrier = chain.whole.profile.forward_barrier;
    let noise = crate::numerics::landscape::energy_noise(fine_model.landscape(), saddle)
        + crate::numerics::landscape::energy_noise(fine_model.landscape(), &first.x);
    let coarse_saddle = carry(
        model,
        &fine_model,
        &all,
        &segment.band.images[segment.saddle.image],
    );
    let at_saddle = indicators(model, &fine_model, saddle, &coarse_saddle)?;
    let at_start = indicators(model, &fine_model, &first.x, &fine_start)?;
    Ok(BarrierEstimate {
        fine_barrier,
        relative: relative(
            richardson(scene) * (barrier - fine_barrier).abs(),
            fine_barrier,
            noise,
        ),
        refinement: format!(
            "not used; the band continued on the bisected knots converged after {} iterations",
            t.band.iterations
        ),
        indicators: at_saddle
            .iter()
            .zip(&at_start)
            .map(|(p, q)| p + q)
            .collect(),
    })
}

/// A band refined by [`adapt_band`].
pub struct AdaptedBand {
    /// The last level's scene (explicit knots), model and chain.
    pub scene: Scene,
    pub model: Model,
    pub chain: crate::jobs::chain::Chain,
    /// The last level's barrier estimate.
    pub estimate: Option<BarrierEstimate>,
    /// Per level: coefficients, forward barrier and its estimated relative error.
    pub levels: Vec<(usize, f64, f64)>,
    pub converged: bool,
    pub reason: String,
}

/// A band with adapted knots: the endpoints adapted to `tol` on common knots
/// ([`common_knots`]), then bands whose knots are refined where the barrier
/// loses energy to the bisection (the saddle's and the start's indicators,
/// Dörfler marking and neighbour balance as in [`adapt`]), each started from
/// the previous band carried over exactly, until the barrier's estimate
/// ([`barrier_estimate`]) is at most `tol` or a level would exceed `max_n`.
/// The first band of a stiff scene runs through softened stretching first
/// ([`crate::jobs::stiffen`]).
pub fn adapt_band(
    scene: &Scene,
    from: &crate::jobs::guess::Guess,
    to: &crate::jobs::guess::Guess,
    tol: f64,
    max_n: usize,
    observer: &mut dyn crate::numerics::neb::BandObserver,
    done: &mut dyn FnMut(&AdaptLevel),
) -> Result<AdaptedBand> {
    let c = common_knots(scene, from, to, tol, max_n, done)?;
    let (mut scene, mut model, mut a, mut b) = (c.scene, c.model, c.from, c.to);
    // a stiff scene's first band runs through softened stretching first
    // ([`crate::jobs::stiffen`]); the later levels start from the level before
    let mut quiet = |_: f64| -> Box<dyn crate::numerics::neb::BandObserver> {
        Box::new(crate::numerics::Silent)
    };
    let (mut initial, stiffening) =
        match crate::jobs::stiffen_band::run(&scene, &a, &b, &mut quiet)? {
            Some((band, stages)) => (Some(band), stages),
            None => (None, vec![]),
        };
    let mut levels = vec![];
    loop {
        let mut chain = crate::jobs::chain::run(&scene, &model, &a, &b, initial, observer)?;
        chain.stiffening = stiffening.clone();
        let t = &chain.whole;
        let n = model.basis().n();
        let finish = |chain, estimate, levels, converged, reason: String| AdaptedBand {
            scene: scene.clone(),
            model: model.clone(),
            chain,
            estimate,
            levels,
            converged,
            reason,
        };
        let e = match chain_barrier_estimate(&scene, &model, &chain, None) {
            Some(Ok(e)) => e,
            // the band stands; only its error is unknown
            Some(Err(err)) => {
                let reason = format!("no barrier error estimate on n = {n}: {err}");
                return Ok(finish(chain, None, levels, false, reason));
            }
            None => {
                let reason = format!(
                    "the band on n = {n} did not end at a refined first-order saddle: {}",
                    t.band.reason
                );
                return Ok(finish(chain, None, levels, false, reason));
            }
        };
        levels.push((n, t.profile.forward_barrier, e.relative));
        let knots = model.basis().knots.clone();
        let marked = spans_to_bisect(&knots, &e.indicators, MARKED_FRACTION);
        if e.relative <= tol {
            let reason = format!(
                "the barrier's estimated relative error {:.2e} ≤ tolerance {tol:.1e}",
                e.relative
            );
            return Ok(finish(chain, Some(e), levels, true, reason));
        }
        if n + marked.len() > max_n {
            let reason = format!(
                "the barrier's estimated relative error {:.2e} > tolerance {tol:.1e}, and the next level would have {} coefficients per field, more than the cap {max_n}",
                e.relative,
                n + marked.len()
            );
            return Ok(finish(chain, Some(e), levels, false, reason));
        }
        let (next_scene, next_model, _) = bisected(&scene, &model, &t.band.images[0], &marked)?;
        let carried: Vec<Vec<f64>> = t
            .band
            .images
            .iter()
            .map(|x| carry(&model, &next_model, &marked, x))
            .collect();
        let end = |x: &Vec<f64>, origin: &str| {
            crate::jobs::transition::endpoint_at(
                &next_scene,
                &next_model,
                x.clone(),
                origin.to_string(),
                None::<crate::numerics::Silent>,
            )
        };
        a = end(&carried[0], &a.origin)?;
        b = end(&carried[carried.len() - 1], &b.origin)?;
        initial = Some(carried);
        (scene, model) = (next_scene, next_model);
    }
}

/// Relaxes on one level and refuses a result that is not an accepted minimum.
fn relax(scene: &Scene, model: &Model, x0: Vec<f64>) -> Result<Relaxation> {
    let rel = crate::jobs::inextensible::relax_scene(scene, model, x0)?;
    rel.require_minimum(|why| {
        format!(
            "--adapt: the relaxation with n = {} did not end at a minimum ({why})",
            model.basis().n()
        )
    })?;
    Ok(rel)
}

/// The scene and model with the spans `spans` of `model`'s knots bisected, and
/// the free coefficients `x` carried over exactly.
fn bisected(
    scene: &Scene,
    model: &Model,
    x: &[f64],
    spans: &[usize],
) -> Result<(Scene, Model, Vec<f64>)> {
    let (knots, _) = model.basis().knots.bisect(spans, &[]);
    let s = scene.with_knots(knots.interior())?;
    let m = Model::new(&s);
    let start = carry(model, &m, spans, x);
    Ok((s, m, start))
}

/// The free coefficients `x` of `model` carried over exactly (knot insertion)
/// to `fine`, whose knots are `model`'s with the spans `spans` bisected.
fn carry(model: &Model, fine: &Model, spans: &[usize], x: &[f64]) -> Vec<f64> {
    let (_, coeffs) = model
        .basis()
        .knots
        .bisect(spans, &model.dofs().fields_of(x));
    fine.dofs().free_of(&coeffs)
}

/// `η_s = |∫_s (w(x_h) − w(x_{h/2})) dv|` per span `s` of `coarse`: the energy
/// the bisection took out of span `s`, both shapes integrated on the fine
/// quadrature (`start` is `x_h` carried over to the fine knots).
fn indicators(coarse: &Model, fine: &Model, x_fine: &[f64], start: &[f64]) -> Result<Vec<f64>> {
    let undefined = || Error::Shape("--adapt: a level's energy density is undefined".into());
    let before = fine.point_energies(start).ok_or_else(undefined)?;
    let after = fine.point_energies(x_fine).ok_or_else(undefined)?;
    let ck = &coarse.basis().knots;
    let p = ck.degree;
    let mut eta = vec![0.0; ck.spans()];
    for ((v, a), b) in fine.basis().v.iter().zip(&before).zip(&after) {
        eta[(ck.span(*v) - p).min(ck.spans() - 1)] += a - b;
    }
    Ok(eta.into_iter().map(f64::abs).collect())
}

/// The spans of `knots` a level bisects after the indicators `eta` (one per
/// span): those holding the fraction `share` of their sum, the largest first
/// (Dörfler marking, [`MARKED_FRACTION`] here), and their neighbours where
/// needed so that neighbouring spans differ in length by at most
/// [`NEIGHBOUR_RATIO`]; in increasing order.
pub fn spans_to_bisect(
    knots: &crate::discretization::bspline::Knots,
    eta: &[f64],
    share: f64,
) -> Vec<usize> {
    balance(knots, &mark(eta, share))
}

/// The spans holding at least the fraction `share` of the indicator's sum,
/// the largest first.
fn mark(eta: &[f64], share: f64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..eta.len()).collect();
    order.sort_by(|&a, &b| eta[b].total_cmp(&eta[a]));
    let total: f64 = eta.iter().sum();
    let mut sum = 0.0;
    let mut marked = vec![];
    for s in order {
        if sum >= share * total && !marked.is_empty() {
            break;
        }
        sum += eta[s];
        marked.push(s);
    }
    marked
}

/// `marked` plus the spans that must also be bisected so that after the
/// bisection neighbouring spans differ in length by at most [`NEIGHBOUR_RATIO`].
fn balance(knots: &crate::discretization::bspline::Knots, marked: &[usize]) -> Vec<usize> {
    let p = knots.degree;
    let len: Vec<f64> = (0..knots.spans())
        .map(|k| knots.knots[p + k + 1] - knots.knots[p + k])
        .collect();
    let mut cut = vec![false; len.len()];
    marked.iter().for_each(|&s| cut[s] = true);
    let after = |cut: &[bool], k: usize| if cut[k] { 0.5 * len[k] } else { len[k] };
    loop {
        let mut changed = false;
        for k in 0..len.len() {
            for j in [k.wrapping_sub(1), k + 1] {
                if j < len.len()
                    && !cut[k]
                    && after(&cut, k) > NEIGHBOUR_RATIO * after(&cut, j) * (1.0 + 1e-12)
                {
                    cut[k] = true;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    (0..len.len()).filter(|&k| cut[k]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretization::bspline::Knots;

    /// The start relaxed ahead ([`fine_start`]) is the relaxation the
    /// estimate would make itself, to the bit, and is taken for that start
    /// only: a start one ulp away (or none made) relaxes anew.
    #[test]
    fn a_start_relaxed_ahead_is_taken_for_its_own_start_only() {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
                .unwrap();
        let scene = Scene::from_toml(&text, "default", "test").unwrap();
        let model = Model::new(&scene);
        let guess: crate::jobs::guess::Guess = "twist:2".parse().unwrap();
        let x = crate::jobs::guess::start(&scene, &model, &guess).unwrap();
        let ahead = fine_start(&scene, &model, &x).unwrap();
        let taken = FineStart::of(Some(&ahead), &x).unwrap();
        let all: Vec<usize> = (0..model.basis().knots.spans()).collect();
        let (s, m, a) = bisected(&scene, &model, &x, &all).unwrap();
        let direct = relax(&s, &m, a).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
        assert_eq!(bits(&taken.x), bits(&direct.x));
        assert_eq!(taken.energy.to_bits(), direct.energy.to_bits());
        let mut other = x.clone();
        other[0] = other[0].next_up();
        assert!(FineStart::of(Some(&ahead), &other).is_none());
        assert!(FineStart::of(None, &x).is_none());
    }

    #[test]
    fn marking_takes_the_largest_spans_up_to_half_the_sum() {
        assert_eq!(mark(&[1.0, 5.0, 0.5, 3.0, 0.5], MARKED_FRACTION), vec![1]);
        assert_eq!(
            mark(&[1.0, 4.0, 0.5, 3.0, 1.5], MARKED_FRACTION),
            vec![1, 3]
        );
    }

    #[test]
    fn balancing_keeps_neighbours_within_a_factor_two() {
        // spans 1, 1, 1, 1: bisecting span 0 twice over two rounds
        let k = Knots::clamped(7, 3, 4.0);
        let (k1, _) = k.bisect(&[0], &[vec![0.0; 7]]);
        // spans 0.5, 0.5, 1, 1, 1: cutting spans 0 and 1 would leave 0.25 beside 1
        assert_eq!(balance(&k1, &[0]), vec![0]);
        let cut = balance(&k1, &[0, 1]);
        assert_eq!(cut, vec![0, 1, 2]);
        let (k2, _) = k1.bisect(&cut, &[vec![0.0; 8]]);
        let len: Vec<f64> = k2
            .knots
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|&l| l > 0.0)
            .collect();
        assert!(
            len.windows(2)
                .all(|w| w[0] <= 2.0 * w[1] + 1e-12 && w[1] <= 2.0 * w[0] + 1e-12),
            "{len:?}"
        );
    }
}

/// The estimated relative discretization error of the band's start `start`
/// where it calls for adapting the knots before a band
/// ([`crate::scene::Accuracy::wants_adapting`]); estimated only on scenes
/// whose stretching the band softens first ([`crate::jobs::stiffen`]: where
/// locking makes the standard knots far too coarse), so that other scenes pay
/// nothing; `None` where no estimate is made, it fails, or it is within the
/// margin.
pub fn start_calls_for_adapting(scene: &Scene, model: &Model, start: &Relaxation) -> Option<f64> {
    if !scene.accuracy.auto_adapt || crate::jobs::stiffen::factors(scene).is_empty() {
        return None;
    }
    let e = estimate(scene, model, start).ok()?;
    scene
        .accuracy
        .wants_adapting(e.relative)
        .then_some(e.relative)
}
