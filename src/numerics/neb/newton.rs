//! The Newton band: every movable image takes a Newton-like step of its own local
//! model each iteration, with a trust radius of its own: across the path toward
//! its valley floor, and along it toward even spacing.
//!
//! - **Each image's step** minimizes `½ dᵀP d + ∇E·d` among the steps whose
//!   component along its unit tangent `τ` is its move to even spacing `s`
//!   (`τᵀM d = s`, [`spacing_moves`]), with `P = |H| + (μ + t)M`: the image's exact
//!   Hessian with its eigenvalues' magnitudes (in the metric `M`), the shift `μ`
//!   (`neb.shift`) and the stiffness `t = |∇E·τ|/d` that the tangent's turning adds
//!   (`d` the nearer neighbour's distance). Where `H` is positive definite across
//!   the path this is Newton's step on the perpendicular force, and the move
//!   along the path is the one that its model finds cheapest, which follows a
//!   curved valley where a move along the straight tangent would climb its walls.
//! - **Spacing**: the springs of the NEB are replaced by the string method's
//!   reparametrization (E, Ren & Vanden-Eijnden, J. Chem. Phys. 126, 164103,
//!   2007), taken as the moves `s` above: the arclength (metric, along the band's
//!   polyline) between fixed images (the endpoints and the climbing image) is
//!   shared equally, with no spring constant to tune. A band counts as converged
//!   only when no image is more than [`UNEVEN`] of the mean neighbour distance
//!   from its even place.
//! - **The climbing image** (the highest) moves along its lowest Hessian mode
//!   where that mode is negative, else along `τ`: Newton up to the maximum along
//!   it where the curvature is negative, else `slope/(curvature + μ)` uphill; the
//!   same `P`-Newton step on the rest. It switches on when the largest
//!   perpendicular force is below `neb.climb_threshold`, or has not halved over the
//!   last [`STAGNATION`] iterations while the highest energy has settled.
//! - **Trust radii**: each step is at most its image's radius (metric norm, at most
//!   the distance to the nearer neighbour). A step whose energy change the exact
//!   quadratic model mispredicts by more than the model's own size, or (climbing
//!   image) that more than doubles its Newton decrement `√(gᵀP⁻¹g)`, is refused and
//!   the radius quartered; a good prediction at the radius doubles it. (The
//!   decrement, not `‖g‖_{M⁻¹}`: in a stiff valley a short step along the saddle's
//!   mode leaves the curved floor and raises the gradient's stiff part
//!   quadratically, by far more than the energy; the next step takes it away.)
//!   A mispredicted step of another image first gets one second-order
//!   correction (the same model's Newton step across the path from the trial
//!   point), and is refused only if the corrected point is mispredicted too.
//! - **Convergence**: every image's perpendicular force (the climbing image's
//!   whole force) at most `force_tol`, or within [`FLOOR_FACTOR`] of its rounding
//!   floor `ε‖|H||x|‖_{M⁻¹}` where that is larger ([`stop::Stop::AtFloor`]), and the
//!   spacing within [`UNEVEN`].
//! - **Images beside the saddle**: a climbing image next to an endpoint leaves one
//!   side of the saddle without an image; the band then moves images there
//!   ([`images_beside`], at most [`MAX_MOVES`] times).
//!
//! Each iteration costs one energy (a gradient at the climbing image) per image
//! for the trust test, and one energy, gradient and Hessian per moved image with
//! the banded `P` ([`SaddleFree`]: spectrum slicing of the negative modes,
//! `O(dim kd²)` per factorization, started from the image's modes of the
//! iteration before), images in parallel: one task per image
//! does its whole iteration ([`move_image`]), so the thread pool is woken once
//! per iteration, not once per phase.

use super::forces::tangent_at;
use super::saddle_free::SaddleFree;
use super::stop::{self, least_force};
use super::{
    band_energies, checkpoint, distances, resample, spacing_ratio, Band, BandObserver, BandState,
    Flow, HistoryRow, NebSettings,
};
use super::{NebError, Result};
use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use crate::numerics::minimize::{gradient_floor, FLOOR_FACTOR};
use crate::numerics::slicing::Mode;
use crate::numerics::vector::axpy;
use crate::numerics::vector::dot;
use rayon::prelude::*;
use std::time::Instant;

/// Iterations without a halving of the largest perpendicular force, and with the
/// highest energy changed by at most [`SETTLED`] relative, after which the climbing
/// image switches on even above the threshold.
pub const STAGNATION: usize = 10;

/// Relative change of the band's highest energy over [`STAGNATION`] iterations
/// below which the band counts as settled.
pub const SETTLED: f64 = 1e-3;

/// The largest move to even spacing, over the mean neighbour distance, that a
/// converged band may leave (its largest/smallest neighbour distance is then at
/// most about 1.1).
pub const UNEVEN: f64 = 0.02;

/// A trial position's energy and, for the climbing image, its Newton decrement
/// there; `None` outside the landscape's domain.
type Trial = Option<(f64, Option<f64>)>;

/// Energy, gradient and Hessian of one image.
type Point = (f64, Vec<f64>, SymBanded);

/// Energies, gradients and Hessians of `xs` in parallel, in order; `None` if any is
/// outside the landscape.
fn evaluate<L: Landscape + ?Sized>(landscape: &L, xs: &[Vec<f64>]) -> Vec<Option<Point>> {
    xs.par_iter().map(|x| landscape.hessian(x)).collect()
}

/// The signed distance each image of `band` has to move along the band (metric
/// arclength of its polyline; positive toward the last image) to reach equal
/// neighbour distances between the fixed images: the endpoints and the climbing
/// image, if any (the string method's reparametrization, E, Ren & Vanden-Eijnden,
/// J. Chem. Phys. 126, 164103, 2007). Zero at the fixed images.
pub fn spacing_moves(metric: &dyn Metric, band: &[Vec<f64>], climber: Option<usize>) -> Vec<f64> {
    let m = band.len();
    let mut s = vec![0.0];
    for d in distances(metric, band) {
        s.push(s[s.len() - 1] + d);
    }
    let mut fixed = vec![0, m - 1];
    fixed.extend(climber);
    fixed.sort_unstable();
    let mut moves = vec![0.0; m];
    for w in fixed.windows(2) {
        let (lo, hi) = (w[0], w[1]);
        for k in lo + 1..hi {
            let target = s[lo] + (s[hi] - s[lo]) * (k - lo) as f64 / (hi - lo) as f64;
            moves[k] = target - s[k];
        }
    }
    moves
}

/// How many times a band moves images beside a climbing image that sits next to
/// an endpoint (see [`images_beside`]).
pub const MAX_MOVES: usize = 3;

/// The band `band` with its climbing image `c` (next to an endpoint) moved to the
/// index that shares the movable images between its two sides in proportion to
/// their arclengths, with at least one on each side (index 2 … m − 3), each side
/// resampled at equal arclength along its old polyline ([`resample`]).
pub fn images_beside(metric: &dyn Metric, band: &[Vec<f64>], c: usize) -> Vec<Vec<f64>> {
    let m = band.len();
    let dist = distances(metric, band);
    let (left, total): (f64, f64) = (dist[..c].iter().sum(), dist.iter().sum());
    let target = ((m - 1) as f64 * left / total.max(f64::MIN_POSITIVE)).round() as usize;
    let to = target.clamp(2, m - 3);
    let mut out = resample(metric, &band[..=c], to + 1);
    out.extend(resample(metric, &band[c..], m - to).into_iter().skip(1));
    out
}

/// How far the quadratic model at a point (energy `e0`, gradient `g0`, Hessian
/// `h0`) mispredicts the energy `e` after the step `d`: the error over the size of
/// the model's terms, `|ΔE − g·d − ½dᵀHd| / (|g·d| + ½|dᵀHd|)` (with a rounding
/// allowance of `1e-12 |E|`).
fn model_error(e0: f64, g0: &[f64], h0: &SymBanded, d: &[f64], e: f64) -> f64 {
    let (linear, quadratic) = (dot(g0, d), 0.5 * dot(d, &h0.mul_vec(d)));
    let rounding = 1e-12 * (e0.abs() + e.abs()) + f64::MIN_POSITIVE;
    (e - e0 - linear - quadratic).abs() / (linear.abs() + quadratic.abs() + rounding)
}

/// The climbing image's step, at most `radius` along its direction: along its
/// lowest mode `v` when that is negative, else along `tau`, Newton up to the
/// maximum where the curvature is negative, else `slope/(curvature + shift)`
/// uphill; the `P`-Newton step on the rest.
fn climbing_step(
    spectrum: &SaddleFree,
    shift: f64,
    metric: &dyn Metric,
    grad: &[f64],
    tau: &[f64],
    radius: f64,
) -> Vec<f64> {
    let (e, curvature) = match spectrum.lowest_negative() {
        Some((v, lambda)) => (v.to_vec(), lambda),
        None => (tau.to_vec(), spectrum.curvature(tau)),
    };
    let slope = dot(grad, &e);
    let a = if curvature < 0.0 {
        -slope / curvature
    } else {
        slope / (curvature + shift)
    }
    .clamp(-radius, radius);
    spectrum.constrained_step(grad, &metric.lower(&e), a)
}

/// The forces on a band: the movable images' unit tangents `taus`, the neighbour
/// distances `dist` (`m − 1`), `−∇E·τ` and `‖F⊥‖` per image (zero at the
/// endpoints), the largest perpendicular force of the images that do not climb,
/// and the climbing image's `‖M⁻¹∇E‖_M` (zero if none climbs).
struct Forces {
    taus: Vec<Vec<f64>>,
    dist: Vec<f64>,
    tangential: Vec<f64>,
    perpendicular: Vec<f64>,
    max_perp: f64,
    climb_force: f64,
    /// Each image's move along the band to even spacing ([`spacing_moves`]).
    along: Vec<f64>,
    /// The largest of these moves over the mean neighbour distance.
    uneven: f64,
    /// Each image's rounding floor of the gradient, `ε ‖|H||x|‖_{M⁻¹}`
    /// ([`gradient_floor`]; zero at the endpoints).
    floor: Vec<f64>,
}

impl Forces {
    /// The force below which image `i` counts as converged: `force_tol`, or
    /// [`FLOOR_FACTOR`] × its rounding floor where that is larger (as for the
    /// endpoint finder).
    fn tolerance(&self, i: usize, force_tol: f64) -> f64 {
        force_tol.max(FLOOR_FACTOR * self.floor[i])
    }
}

/// The [`Forces`] of the band `images` with `energies` and the movable images'
/// `points`, `climber` the climbing image if any.
fn forces(
    metric: &dyn Metric,
    images: &[Vec<f64>],
    energies: &[f64],
    points: &[Point],
    climber: Option<usize>,
) -> Forces {
    let m = images.len();
    let taus: Vec<Vec<f64>> = (1..m - 1)
        .map(|i| tangent_at(metric, images, energies, i))
        .collect();
    let dist = distances(metric, images);
    let (mut tangential, mut perpendicular) = (vec![0.0; m], vec![0.0; m]);
    let (mut max_perp, mut climb_force) = (0.0f64, 0.0);
    let mut floor = vec![0.0; m];
    for i in 1..m - 1 {
        let (g, tau) = (&points[i - 1].1, &taus[i - 1]);
        floor[i] = gradient_floor(&points[i - 1].2, metric, &images[i]);
        let grad_m = metric.raise(g);
        let along = dot(g, tau);
        tangential[i] = -along;
        perpendicular[i] = metric.norm(&axpy(&grad_m, -along, tau));
        if climber == Some(i) {
            climb_force = metric.norm(&grad_m);
        } else {
            max_perp = max_perp.max(perpendicular[i]);
        }
    }
    let along = spacing_moves(metric, images, climber);
    let mean = dist.iter().sum::<f64>() / dist.len() as f64;
    let uneven = along.iter().fold(0.0f64, |a, s| a.max(s.abs())) / mean.max(f64::MIN_POSITIVE);
    Forces {
        floor,
        along,
        uneven,
        taus,
        dist,
        tangential,
        perpendicular,
        max_perp,
        climb_force,
    }
}

/// Whether the band has settled before its climbing image is on: its largest
/// perpendicular force has not halved over the last [`STAGNATION`] iterations
/// while its highest energy (`highest` now) changed by at most [`SETTLED`]
/// relative.
fn settled(history: &[HistoryRow], highest: f64) -> bool {
    history.len() > 2 * STAGNATION && {
        let split = history.len() - STAGNATION;
        let then = history[split - 1].max_energy;
        least_force(&history[split..]) > 0.5 * least_force(&history[..split])
            && (highest - then).abs() <= SETTLED * (highest.abs() + then.abs())
    }
}

/// The local model `P = |H| + (μ + t)M` of the movable image `i` with its
/// `point` ([`SaddleFree`], its negative modes from `guess`, the image's of the
/// iteration before); the climbing image has no tangent stiffness `t`.
fn local_model(
    m_banded: &SymBanded,
    shift: f64,
    (point, guess): (&Point, &[Mode]),
    forces: &Forces,
    i: usize,
    climber: Option<usize>,
) -> Option<SaddleFree> {
    let (taus, dist) = (&forces.taus, &forces.dist);
    let stiffness = if climber == Some(i) {
        0.0
    } else {
        dot(&point.1, &taus[i - 1]).abs() / dist[i - 1].min(dist[i])
    };
    SaddleFree::near(&point.2, m_banded, shift + stiffness, guess)
}

/// Each movable image's negative modes back to back, as a checkpoint stores
/// them: per image the count `k`, then `k` times the eigenvalue and the vector.
fn flat_modes(modes: &[Vec<Mode>]) -> Vec<f64> {
    let mut out = vec![];
    for image in modes {
        out.push(image.len() as f64);
        for mode in image {
            out.push(mode.lambda);
            out.extend_from_slice(&mode.v);
        }
    }
    out
}

/// The `images` movable images' negative modes saved by [`flat_modes`] in
/// `memory` (none where a state saved before they were kept has no
/// `modes`), refused unless they fit vectors of `dim` entries.
fn saved_modes(memory: &checkpoint::Memory, images: usize, dim: usize) -> Result<Vec<Vec<Mode>>> {
    if !memory.iter().any(|(name, _)| name == "modes") {
        return Ok(vec![vec![]; images]);
    }
    let flat = checkpoint::entry(memory, "modes", None)?;
    let bad = || {
        NebError(format!(
            "the band's saved `modes` do not fit {images} images of dimension {dim}"
        ))
    };
    let mut rest = flat;
    let mut out = Vec::with_capacity(images);
    for _ in 0..images {
        let (&k, tail) = rest.split_first().ok_or_else(bad)?;
        let k = checkpoint::as_count(k, "modes")?;
        if tail.len() < k * (dim + 1) {
            return Err(bad());
        }
        let (these, tail) = tail.split_at(k * (dim + 1));
        out.push(
            these
                .chunks(dim + 1)
                .map(|c| Mode {
                    lambda: c[0],
                    v: c[1..].to_vec(),
                })
                .collect(),
        );
        rest = tail;
    }
    if rest.is_empty() {
        Ok(out)
    } else {
        Err(bad())
    }
}

/// `d` shortened to metric length `r` if it is longer.
fn cap(metric: &dyn Metric, d: Vec<f64>, r: f64) -> Vec<f64> {
    let n = metric.norm(&d);
    if n > r {
        d.iter().map(|x| x * r / n).collect()
    } else {
        d
    }
}

/// What one movable image's part of an iteration leaves: its position, its
/// energy, gradient and Hessian there if it moved (`None` if it stayed, or its
/// accepted position left the domain and it stays), its trust radius, and the
/// negative modes of its local model (the next iteration's guess).
type Moved = (Vec<f64>, Option<Point>, f64, Vec<Mode>);

/// One iteration's move of the movable image `i` of the band `images` (its
/// `point`, its trust `radius`, its negative modes of the iteration before,
/// the band's `forces`, the climbing image `climber`): the step of its local
/// model (the climbing image's [`climbing_step`], the others' model step with
/// their spacing move, at most
/// `radius`), the trust test of its energy (the climbing image's gradient too),
/// one second-order correction of a mispredicted step (not the climbing
/// image's: the Newton step of the same model `P` from the trial point, across
/// the path; in a curved stiff valley a straight step leaves the floor by a
/// distance quadratic in its length, at an energy the quadratic model does not
/// see, and the correction takes it back, as in SQP against the Maratos
/// effect), the radius update, and the evaluation where it moved. `None` if
/// its local model cannot be made.
#[allow(clippy::too_many_arguments)]
fn move_image<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    (m_banded, shift): (&SymBanded, f64),
    images: &[Vec<f64>],
    i: usize,
    (point, radius, guess): (&Point, f64, &[Mode]),
    forces: &Forces,
    climber: Option<usize>,
) -> Option<Moved> {
    let spectrum = local_model(m_banded, shift, (point, guess), forces, i, climber)?;
    let (e0, g0, h0) = point;
    let tau = &forces.taus[i - 1];
    let climbing = climber == Some(i);
    let d = if climbing {
        climbing_step(&spectrum, shift, metric, g0, tau, radius)
    } else {
        spectrum.constrained_step(g0, &metric.lower(tau), forces.along[i])
    };
    let moved = axpy(&images[i], 1.0, &cap(metric, d, radius));
    // the step is tested against its model (energy alone; the climbing
    // image's gradient too, for its Newton decrement there)
    let tested: Trial = if climbing {
        landscape
            .gradient(&moved)
            .map(|(e, g)| (e, Some(dot(&g, &spectrum.solve(&g)).max(0.0).sqrt())))
    } else {
        landscape.energy(&moved).map(|e| (e, None))
    };
    let d = axpy(&moved, -1.0, &images[i]);
    let bad = tested.is_none_or(|(e, _)| model_error(*e0, g0, h0, &d, e) > 1.0);
    let correction = if climbing || !bad {
        None
    } else {
        landscape.gradient(&moved).and_then(|(_, g)| {
            let c = spectrum.constrained_step(&g, &metric.lower(tau), 0.0);
            let x = axpy(&moved, 1.0, &cap(metric, c, radius));
            landscape.energy(&x).map(|e| (x, e))
        })
    };
    // the climbing image's Newton decrement `√(gᵀP⁻¹g)` before its step
    let decrement = climbing.then(|| dot(g0, &spectrum.solve(g0)).max(0.0).sqrt());
    let length = metric.norm(&d);
    let (target, trial) = match correction {
        Some((x, e)) => (x, Some((e, None))),
        None => (moved, tested),
    };
    let mut radius = radius;
    let dist = &forces.dist;
    let good = trial.is_some_and(|(e, gnorm)| {
        let q = model_error(*e0, g0, h0, &d, e);
        if q < 0.25 && length >= 0.8 * radius {
            // no step longer than the distance to the nearer neighbour
            radius = (2.0 * radius).min(dist[i - 1].min(dist[i]));
        } else if q > 0.5 {
            radius = 0.5 * length;
        }
        // The climbing image seeks a saddle: its Newton decrement (the
        // gradient in the norm of its local model, which discounts the stiff
        // directions) may not more than double.
        q <= 1.0 && gnorm.is_none_or(|g| decrement.is_some_and(|d0| g < 2.0 * d0))
    });
    if !good {
        radius = (0.25 * length).max(f64::MIN_POSITIVE);
    }
    // the image is evaluated where it now is (one whose accepted position
    // leaves the domain stays where it was)
    let modes = spectrum.modes().to_vec();
    Some(match good && target != images[i] {
        true => match landscape.hessian(&target) {
            Some(p) => (target, Some(p), radius, modes),
            None => (images[i].clone(), None, radius, modes),
        },
        false => (images[i].clone(), None, radius, modes),
    })
}

/// One iteration's move of the band `images` (the movable images' `points`, their
/// trust `radius` and negative `modes`, the band's `forces`, the climbing image
/// `climber`): each movable image's [`move_image`], in parallel, one task per
/// image (a task does the whole of its image's iteration, so that the threads
/// are woken once per iteration). Updates `points`, `radius` and `modes`;
/// returns the new images.
#[allow(clippy::too_many_arguments)]
fn step<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    m_banded: &SymBanded,
    shift: f64,
    images: &[Vec<f64>],
    (points, radius, modes): (&mut [Point], &mut [f64], &mut [Vec<Mode>]),
    forces: &Forces,
    climber: Option<usize>,
) -> Result<Vec<Vec<f64>>> {
    let m = images.len();
    let moved: Vec<Moved> = (1..m - 1)
        .into_par_iter()
        .map(|i| {
            move_image(
                landscape,
                metric,
                (m_banded, shift),
                images,
                i,
                (&points[i - 1], radius[i - 1], &modes[i - 1]),
                forces,
                climber,
            )
        })
        .collect::<Option<_>>()
        .ok_or_else(|| NebError("the Hessian of an image has non-finite entries (or its negative modes could not be bracketed): the band cannot take a Newton step".into()))?;
    let mut next = Vec::with_capacity(m);
    next.push(images[0].clone());
    for (k, (x, p, r, v)) in moved.into_iter().enumerate() {
        next.push(x);
        if let Some(p) = p {
            points[k] = p;
        }
        radius[k] = r;
        modes[k] = v;
    }
    next.push(images[m - 1].clone());
    Ok(next)
}

/// Relaxes the band `start` (endpoints first and last, held fixed) on `landscape`
/// by Newton steps with the shift `settings.shift` (`μ`, energy per squared metric
/// length; see the module's documentation). `settings.spring` and `optimizer` are
/// not used; `max_step` is the initial trust radius (metric norm).
pub fn run<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    start: Vec<Vec<f64>>,
    settings: &NebSettings,
    observer: &mut dyn BandObserver,
) -> Result<Band> {
    let shift = settings.shift;
    let m = start.len();
    if m < 3 {
        return Err(NebError("a band needs at least one movable image".into()));
    }
    let resume = match checkpoint::resolve(observer.begin(), &start)? {
        Ok(resume) => resume,
        Err(done) => return Ok(done),
    };
    let dim = landscape.dim();
    let m_banded = metric.banded(dim);
    let length: f64 = distances(metric, &start).iter().sum();
    let mut radius = vec![settings.max_step.min(length); m - 2];
    let (mut climbing_on, mut moves, mut history, mut iteration) = (false, 0, vec![], 0);
    // each movable image's negative modes of the iteration before
    let mut modes: Vec<Vec<Mode>> = vec![vec![]; m - 2];
    let mut images = start;
    if let Some(state) = resume {
        radius = checkpoint::entry(&state.memory, "radius", Some(m - 2))?.to_vec();
        moves = checkpoint::count(&state.memory, "moves")?;
        modes = saved_modes(&state.memory, m - 2, dim)?;
        (images, climbing_on, history, iteration) = (
            state.images,
            state.climbing_on,
            state.history,
            state.iteration,
        );
    }
    let ends = [&images[0], &images[m - 1]]
        .map(|x| landscape.gradient(x))
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| {
            NebError("an endpoint of the band is outside the landscape's domain".into())
        })?;
    let mut points: Vec<Point> = evaluate(landscape, &images[1..m - 1])
        .into_iter()
        .collect::<Option<_>>()
        .ok_or_else(|| NebError("an image of the initial band is outside the landscape's domain (try more images or another initial path)".into()))?;
    let (t0, before) = (Instant::now(), history.last().map_or(0.0, |r| r.seconds));
    loop {
        let state = || BandState {
            images: images.clone(),
            iteration,
            history: history.clone(),
            climbing_on,
            memory: vec![
                ("radius".into(), radius.clone()),
                ("moves".into(), vec![moves as f64]),
                ("modes".into(), flat_modes(&modes)),
            ],
        };
        if observer.state(&state) == Flow::Stop {
            return Err(checkpoint::stopped());
        }
        let (energies, highest) = band_energies(ends[0].0, points.iter().map(|p| p.0), ends[1].0);
        let climber = climbing_on.then_some(highest);
        if let Some(c) = climber.filter(|&c| (c == 1 || c == m - 2) && m >= 5) {
            if moves < MAX_MOVES {
                // The climbing image sits next to an endpoint: that side of the
                // saddle has no image. Move images to it.
                moves += 1;
                images = images_beside(metric, &images, c);
                modes.iter_mut().for_each(Vec::clear);
                points = evaluate(landscape, &images[1..m - 1])
                    .into_iter()
                    .collect::<Option<_>>()
                    .ok_or_else(|| NebError("an image moved beside the climbing image is outside the landscape's domain".into()))?;
                let dist = distances(metric, &images);
                for (k, r) in radius.iter_mut().enumerate() {
                    *r = r.min(dist[k].min(dist[k + 1]));
                }
                continue;
            }
        }
        let band = forces(metric, &images, &energies, &points, climber);
        let (max_perp, climb_force) = (band.max_perp, band.climb_force);
        let max_force = max_perp.max(climb_force);
        let row = HistoryRow {
            iteration,
            max_force,
            max_energy: energies[highest],
            seconds: before + t0.elapsed().as_secs_f64(),
        };
        history.push(row);
        observer.iteration(&row, climber);
        let tol = |i: usize| band.tolerance(i, settings.force_tol);
        let relaxed = (1..m - 1)
            .filter(|&i| climber != Some(i))
            .all(|i| band.perpendicular[i] <= tol(i));
        let climbed = match climber {
            Some(c) => climb_force <= tol(c),
            None => !settings.climb,
        };
        let converged = relaxed && climbed && band.uneven <= UNEVEN;
        // images whose force is above `force_tol`, within their rounding floor
        let at_floor: Vec<usize> = (1..m - 1)
            .filter(|&i| {
                let force = if climber == Some(i) {
                    climb_force
                } else {
                    band.perpendicular[i]
                };
                force > settings.force_tol
            })
            .collect();
        let stop = stop::decide(
            settings,
            &history,
            converged,
            (iteration, spacing_ratio(&band.dist)),
            Some(stop::STALL_WINDOW),
        )
        .map(|stop| match stop {
            stop::Stop::Converged if !at_floor.is_empty() => stop::Stop::AtFloor {
                images: at_floor.len(),
                floor: at_floor
                    .iter()
                    .map(|&i| FLOOR_FACTOR * band.floor[i])
                    .fold(0.0, f64::max),
            },
            other => other,
        });
        if let Some(stop) = stop {
            let band = Band::stopped(
                images,
                energies,
                [&ends[0].1, &ends[1].1],
                points.iter().map(|p| p.1.clone()),
                (band.tangential, band.perpendicular),
                climber,
                stop,
                (iteration, history),
            );
            observer.end(&band);
            return Ok(band);
        }
        if settings.climb
            && !climbing_on
            && (max_perp <= settings.climb_threshold || settled(&history, energies[highest]))
        {
            climbing_on = true;
            history.pop();
            continue;
        }
        images = step(
            landscape,
            metric,
            &m_banded,
            shift,
            &images,
            (&mut points, &mut radius, &mut modes),
            &band,
            climber,
        )?;
        iteration += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::metric::Euclidean;

    /// The arclength coordinate of the point `p` on the polyline `band`.
    fn arclength_of(band: &[Vec<f64>], p: &[f64]) -> f64 {
        let mut s = 0.0;
        for w in band.windows(2) {
            let seg = axpy(&w[1], -1.0, &w[0]);
            let len = Euclidean.norm(&seg);
            let t = dot(&axpy(p, -1.0, &w[0]), &seg) / (len * len);
            let foot = axpy(&w[0], t.clamp(0.0, 1.0), &seg);
            if Euclidean.norm(&axpy(p, -1.0, &foot)) < 1e-12 {
                return s + t.clamp(0.0, 1.0) * len;
            }
            s += len;
        }
        panic!("{p:?} is not on the polyline");
    }

    /// The images' negative modes come back from their checkpoint form as
    /// they were; a form that does not fit the band is refused, and a state
    /// without them resumes without guesses.
    #[test]
    fn saved_modes_round_trip_and_refuse_what_does_not_fit() {
        let mode = |lambda: f64, x: f64| Mode {
            lambda,
            v: vec![x, -x, 2.0 * x],
        };
        let modes = vec![
            vec![],
            vec![mode(-3.0, 0.5), mode(-1.0, 0.25)],
            vec![mode(-7.0, 1.0)],
        ];
        let memory = |v: Vec<f64>| vec![("modes".to_string(), v)];
        let flat = flat_modes(&modes);
        let back = saved_modes(&memory(flat.clone()), 3, 3).unwrap();
        assert_eq!(back.len(), 3);
        for (a, b) in back.iter().zip(&modes) {
            assert_eq!(a.len(), b.len());
            for (x, y) in a.iter().zip(b) {
                assert_eq!((x.lambda, &x.v), (y.lambda, &y.v));
            }
        }
        let short = flat[..flat.len() - 1].to_vec();
        let long = [flat.clone(), vec![0.0]].concat();
        let mut fraction = flat.clone();
        fraction[0] = 0.5;
        for bad in [short, long, fraction] {
            assert!(saved_modes(&memory(bad), 3, 3).is_err());
        }
        assert!(
            saved_modes(&memory(flat), 3, 4).is_err(),
            "another dimension"
        );
        let none = saved_modes(&vec![("radius".to_string(), vec![1.0])], 3, 3).unwrap();
        assert!(none.iter().all(Vec::is_empty));
    }

    #[test]
    fn spacing_moves_share_the_arclength_between_fixed_images() {
        // a bent polyline in the plane with uneven spacing (arclength 5)
        let band: Vec<Vec<f64>> = [
            [0.0, 0.0],
            [0.1, 0.0],
            [1.5, 0.0],
            [2.0, 0.0],
            [2.0, 0.3],
            [2.0, 2.0],
            [2.0, 3.0],
        ]
        .iter()
        .map(|p| p.to_vec())
        .collect();
        let s: Vec<f64> = band.iter().map(|p| arclength_of(&band, p)).collect();
        for climber in [None, Some(3)] {
            let moves = spacing_moves(&Euclidean, &band, climber);
            assert_eq!((moves[0], moves[6]), (0.0, 0.0));
            let segments: &[(usize, usize)] = match climber {
                None => &[(0, 6)],
                Some(c) => {
                    assert_eq!(moves[c], 0.0);
                    &[(0, 3), (3, 6)]
                }
            };
            for &(lo, hi) in segments {
                for i in lo..=hi {
                    let even = s[lo] + (s[hi] - s[lo]) * (i - lo) as f64 / (hi - lo) as f64;
                    assert!(
                        (s[i] + moves[i] - even).abs() < 1e-12,
                        "{climber:?}: {moves:?}"
                    );
                }
            }
        }
        // an evenly spaced band stays
        let line: Vec<Vec<f64>> = (0..5).map(|i| vec![i as f64, 0.5 * i as f64]).collect();
        assert!(spacing_moves(&Euclidean, &line, None)
            .iter()
            .all(|m| m.abs() < 1e-12));
    }

    #[test]
    fn images_move_beside_a_climbing_image_next_to_an_endpoint() {
        // a straight band of 9 points with the climbing image at index 7 (next to
        // the end); its left side is 7/8 of the arclength
        let band: Vec<Vec<f64>> = (0..9).map(|i| vec![i as f64, 0.0]).collect();
        let moved = images_beside(&Euclidean, &band, 7);
        assert_eq!(moved.len(), 9);
        assert_eq!((&moved[0], &moved[8]), (&band[0], &band[8]));
        // the climbing image keeps its place and gets one image on its short side
        let c = moved.iter().position(|p| p == &band[7]).expect("kept");
        assert_eq!(c, 6);
        let d: Vec<f64> = moved
            .windows(2)
            .map(|w| Euclidean.norm(&axpy(&w[1], -1.0, &w[0])))
            .collect();
        assert!(
            spacing_ratio(&d[..c]) < 1.0 + 1e-12 && spacing_ratio(&d[c..]) < 1.0 + 1e-12,
            "{d:?}"
        );
        // next to the start, likewise
        let moved = images_beside(&Euclidean, &band, 1);
        assert_eq!(moved.iter().position(|p| p == &band[1]), Some(2));
    }
}
