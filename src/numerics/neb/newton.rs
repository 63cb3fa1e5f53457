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
//! iteration before), images in parallel: a thread does an image's whole
//! iteration ([`move_image`]) and then takes the next image, the costliest
//! first ([`step`]), so the thread pool is woken once per iteration, not once
//! per phase, and its threads finish together. An image keeps only its state from one
//! iteration to the next (point, radius, negative modes); the work arrays of
//! its iteration, `P` among them, are its thread's, so that they stay hot in
//! cache, and an iteration after a band's first allocates nothing.

use super::band::{HistoryRow, NebError, NebSettings, Result};
use super::checkpoint::{self, Memory};
use super::forces::tangent_at_into;
use super::polyline::{distances, distances_into, resample, spacing_ratio};
use super::saddle_free::SaddleFree;
use super::skeleton::{Assessment, Ending, Step};
use super::stop::{self, least_force, Stop};
use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
#[cfg(doc)]
use crate::numerics::minimize::gradient_floor;
use crate::numerics::minimize::{gradient_floor_with, FLOOR_FACTOR};
use crate::numerics::slicing::Mode;
use crate::numerics::vector::dot;
use rayon::prelude::*;
use std::cell::RefCell;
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

/// One movable image's state, kept from one iteration to the next.
#[derive(Default)]
struct Image {
    /// Energy, gradient and Hessian at the image.
    e: f64,
    g: Vec<f64>,
    h: SymBanded,
    /// The metric gradient `M⁻¹∇E` there, and the gradient's rounding floor
    /// `ε ‖|H||x|‖_{M⁻¹}` ([`gradient_floor`]): made where the image is
    /// evaluated, in its parallel task, for the band's forces.
    raised: Vec<f64>,
    floor: f64,
    /// Trust radius (metric norm).
    radius: f64,
    /// The negative modes of its last local model (the next one's guesses),
    /// and spare modes kept for their vectors' storage.
    modes: Vec<Mode>,
    spare: Vec<Mode>,
    /// Where it moved this iteration, if it moved (`moved`).
    moved: bool,
    next: Vec<f64>,
    /// How long its last move took (seconds): the order of the next one's
    /// ([`step`]).
    cost: f64,
}

/// The work arrays of an image's iteration, one set per thread: they hold
/// nothing from one image's turn to the next, so the images a thread moves
/// share them, hot in cache, and a band iteration after the first allocates
/// nothing (an image's own arrays would be cold at each of its turns, and
/// every image of every band stage would touch fresh pages).
#[derive(Default)]
struct Scratch {
    /// The local model `P`, with the modes of the image it serves swapped in.
    spectrum: SaddleFree,
    /// The gradient and Hessian at the point an image moves to (swapped with
    /// the image's when it moves).
    next_g: Vec<f64>,
    next_h: SymBanded,
    /// The step, `Mτ`, the climbing direction and its covector, a trial point
    /// and its gradient, a solve, a correction.
    d: Vec<f64>,
    m_tau: Vec<f64>,
    direction: Vec<f64>,
    m_direction: Vec<f64>,
    trial: Vec<f64>,
    trial_g: Vec<f64>,
    solved: Vec<f64>,
    correction: Vec<f64>,
}

impl Scratch {
    /// The arrays sized for images of dimension `n` with Hessians of
    /// half-bandwidth `kd` (no allocation where they are already).
    fn fit(&mut self, n: usize, kd: usize) {
        for v in [
            &mut self.next_g,
            &mut self.d,
            &mut self.m_tau,
            &mut self.direction,
            &mut self.m_direction,
            &mut self.trial,
            &mut self.trial_g,
            &mut self.solved,
            &mut self.correction,
        ] {
            v.resize(n, 0.0);
        }
        if (self.next_h.n(), self.next_h.kd()) != (n, kd) {
            self.next_h.reset(n, kd);
        }
        self.spectrum.reserve(n, kd);
    }
}

thread_local! {
    /// Each thread's [`Scratch`]. An image's iteration never starts another
    /// (nothing in it runs on the thread pool), so the borrow is never nested.
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

impl Image {
    /// Evaluates the image at `x` (energy, gradient, Hessian, and what the
    /// forces need of them); false outside the landscape's domain. The first
    /// evaluation learns the Hessian's shape from [`Landscape::hessian`] and
    /// sizes the image's arrays.
    fn evaluate<L: Landscape + ?Sized>(
        &mut self,
        landscape: &L,
        metric: &dyn Metric,
        x: &[f64],
    ) -> bool {
        let n = landscape.dim();
        if self.g.len() != n {
            let Some((e, g, h)) = landscape.hessian(x) else {
                return false;
            };
            (self.e, self.g, self.h) = (e, g, h);
            self.raised = vec![0.0; n];
            self.next = vec![0.0; n];
        } else {
            match landscape.hessian_into(x, &mut self.g, &mut self.h) {
                Some(e) => self.e = e,
                None => return false,
            }
        }
        SCRATCH.with_borrow_mut(|s| {
            s.fit(n, self.h.kd());
            self.floor = derive(metric, (x, &self.g, &self.h), &mut self.raised, s);
        });
        true
    }
}

/// What the band's forces need of an image at `x` with gradient `g` and
/// Hessian `h`: its metric gradient `M⁻¹g` into `raised`, and its gradient's
/// rounding floor, returned.
fn derive(
    metric: &dyn Metric,
    (x, g, h): (&[f64], &[f64], &SymBanded),
    raised: &mut [f64],
    s: &mut Scratch,
) -> f64 {
    metric.raise_into(g, raised);
    gradient_floor_with(h, metric, x, [&mut s.trial, &mut s.solved])
}

/// Evaluates every movable image of `images` in `work` (in parallel; a result
/// that does not depend on the number of threads); false if one is outside the
/// landscape.
fn evaluate<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    images: &[Vec<f64>],
    work: &mut [Image],
) -> bool {
    let m = images.len();
    work.par_iter_mut()
        .zip(&images[1..m - 1])
        .map(|(w, x)| w.evaluate(landscape, metric, x))
        .reduce(|| true, |a, b| a && b)
}

/// The signed distance each image of `band` has to move along the band (metric
/// arclength of its polyline; positive toward the last image) to reach equal
/// neighbour distances between the fixed images: the endpoints and the climbing
/// image, if any (the string method's reparametrization, E, Ren & Vanden-Eijnden,
/// J. Chem. Phys. 126, 164103, 2007). Zero at the fixed images.
pub fn spacing_moves(metric: &dyn Metric, band: &[Vec<f64>], climber: Option<usize>) -> Vec<f64> {
    let mut moves = vec![0.0; band.len()];
    spacing_moves_into(&distances(metric, band), climber, &mut moves);
    moves
}

/// [`spacing_moves`] of a band with neighbour distances `dist` into `moves`
/// (one longer than `dist`).
fn spacing_moves_into(dist: &[f64], climber: Option<usize>, moves: &mut [f64]) {
    let m = moves.len();
    // the arclength of each image first
    moves[0] = 0.0;
    for (k, d) in dist.iter().enumerate() {
        moves[k + 1] = moves[k] + d;
    }
    let mut fixed = [0, m - 1, m - 1];
    let count = match climber {
        Some(c) => {
            fixed = [0, c, m - 1];
            3
        }
        None => {
            fixed[1] = m - 1;
            2
        }
    };
    let fixed = &mut fixed[..count];
    fixed.sort_unstable();
    for w in fixed.windows(2) {
        let (lo, hi) = (w[0], w[1]);
        let (s_lo, s_hi) = (moves[lo], moves[hi]);
        for k in lo + 1..hi {
            let target = s_lo + (s_hi - s_lo) * (k - lo) as f64 / (hi - lo) as f64;
            moves[k] = target - moves[k];
        }
    }
    for &k in fixed.iter() {
        moves[k] = 0.0;
    }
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
    let (linear, quadratic) = (dot(g0, d), 0.5 * h0.bilinear(d, d));
    let rounding = 1e-12 * (e0.abs() + e.abs()) + f64::MIN_POSITIVE;
    (e - e0 - linear - quadratic).abs() / (linear.abs() + quadratic.abs() + rounding)
}

/// The climbing image's step into `s.d` (gradient `g`, Hessian `h`, the one
/// `s.spectrum` was made from), at most `radius`
/// along its direction: along its lowest mode `v` when that is negative, else
/// along `tau`, Newton up to the maximum where the curvature is negative, else
/// `slope/(curvature + shift)` uphill; the `P`-Newton step on the rest.
fn climbing_step(
    s: &mut Scratch,
    (g, h): (&[f64], &SymBanded),
    shift: f64,
    metric: &dyn Metric,
    tau: &[f64],
    radius: f64,
) {
    let curvature = match s.spectrum.lowest_negative() {
        Some((v, lambda)) => {
            s.direction.copy_from_slice(v);
            lambda
        }
        None => {
            s.direction.copy_from_slice(tau);
            h.bilinear(tau, tau)
        }
    };
    let slope = dot(g, &s.direction);
    let a = if curvature < 0.0 {
        -slope / curvature
    } else {
        slope / (curvature + shift)
    }
    .clamp(-radius, radius);
    metric.lower_into(&s.direction, &mut s.m_direction);
    s.spectrum
        .constrained_step_into(g, &s.m_direction, a, &mut s.d);
}

/// The forces on a band, in arrays kept from one iteration to the next: the
/// movable images' unit tangents `taus`, the neighbour distances `dist`
/// (`m − 1`), `−∇E·τ` and `‖F⊥‖` per image (zero at the endpoints), the largest
/// perpendicular force of the images that do not climb, and the climbing
/// image's `‖M⁻¹∇E‖_M` (zero if none climbs).
#[derive(Default)]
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
    /// Work vectors.
    scratch: [Vec<f64>; 2],
}

impl Forces {
    /// The force below which image `i` counts as converged: `force_tol`, or
    /// [`FLOOR_FACTOR`] × its rounding floor where that is larger (as for the
    /// endpoint finder).
    fn tolerance(&self, i: usize, force_tol: f64) -> f64 {
        force_tol.max(FLOOR_FACTOR * self.floor[i])
    }

    /// The forces of the band `images` with `energies` and the movable images
    /// `work`, `climber` the climbing image if any.
    fn update(
        &mut self,
        metric: &dyn Metric,
        images: &[Vec<f64>],
        energies: &[f64],
        work: &[Image],
        climber: Option<usize>,
    ) {
        let (m, n) = (images.len(), images[0].len());
        self.taus.resize_with(m - 2, Vec::new);
        for v in self.taus.iter_mut().chain(&mut self.scratch) {
            v.resize(n, 0.0);
        }
        let [a, b] = &mut self.scratch;
        for (i, tau) in (1..m - 1).zip(&mut self.taus) {
            tangent_at_into(metric, images, energies, i, tau, a);
        }
        distances_into(metric, images, &mut self.dist, a);
        for v in [
            &mut self.tangential,
            &mut self.perpendicular,
            &mut self.floor,
            &mut self.along,
        ] {
            v.clear();
            v.resize(m, 0.0);
        }
        let (mut max_perp, mut climb_force) = (0.0f64, 0.0);
        for i in 1..m - 1 {
            let (w, tau) = (&work[i - 1], &self.taus[i - 1]);
            self.floor[i] = w.floor;
            let along = dot(&w.g, tau);
            self.tangential[i] = -along;
            b.clear();
            b.extend(w.raised.iter().zip(tau).map(|(x, t)| x + -along * t));
            self.perpendicular[i] = metric.norm(b);
            if climber == Some(i) {
                climb_force = metric.norm(&w.raised);
            } else {
                max_perp = max_perp.max(self.perpendicular[i]);
            }
        }
        spacing_moves_into(&self.dist, climber, &mut self.along);
        let mean = self.dist.iter().sum::<f64>() / self.dist.len() as f64;
        self.uneven =
            self.along.iter().fold(0.0f64, |a, s| a.max(s.abs())) / mean.max(f64::MIN_POSITIVE);
        (self.max_perp, self.climb_force) = (max_perp, climb_force);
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

/// Each movable image's negative modes back to back, as a checkpoint stores
/// them: per image the count `k`, then `k` times the eigenvalue and the vector.
fn flat_modes<'a>(modes: impl Iterator<Item = &'a [Mode]>) -> Vec<f64> {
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
        NebError::Saved(format!(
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
fn cap(metric: &dyn Metric, d: &mut [f64], r: f64) {
    let n = metric.norm(d);
    if n > r {
        d.iter_mut().for_each(|x| *x = *x * r / n);
    }
}

/// `out = a + d` (`out`, `a`, `d` of one length).
fn moved_by(out: &mut [f64], a: &[f64], d: &[f64]) {
    out.iter_mut()
        .zip(a.iter().zip(d))
        .for_each(|(o, (x, y))| *o = x + 1.0 * y);
}

/// One iteration's move of the movable image `i` of the band `images` (its
/// state `w`: point, trust radius, the negative modes of its local model of
/// the iteration before; the band's `forces`, the climbing image `climber`),
/// in the thread's [`Scratch`]: the step of its local model
/// `P = |H| + (μ + t)M` ([`SaddleFree`]; the climbing image, which has no
/// tangent stiffness `t`, takes [`climbing_step`], the others their model step
/// with their spacing move), at most its radius, the trust test of its energy
/// (the climbing image's gradient too), one second-order correction of a
/// mispredicted step (not the climbing image's: the Newton step of the same
/// model `P` from the trial point, across the path; in a curved stiff valley a
/// straight step leaves the floor by a distance quadratic in its length, at an
/// energy the quadratic model does not see, and the correction takes it back,
/// as in SQP against the Maratos effect), the radius update, and the
/// evaluation where it moved (into `w.next`, `w.moved` set). `None` if its
/// local model cannot be made.
fn move_image<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    model: (&SymBanded, f64),
    at: (&[Vec<f64>], usize),
    w: &mut Image,
    forces: &Forces,
    climber: Option<usize>,
) -> Option<()> {
    SCRATCH.with_borrow_mut(|s| {
        s.fit(w.g.len(), w.h.kd());
        s.spectrum.swap_modes(&mut w.modes, &mut w.spare);
        let moved = move_with(landscape, metric, model, at, (w, s), forces, climber);
        s.spectrum.swap_modes(&mut w.modes, &mut w.spare);
        moved
    })
}

/// [`move_image`] in the work arrays `s`, the image's modes in `s.spectrum`.
fn move_with<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    model: (&SymBanded, f64),
    (images, i): (&[Vec<f64>], usize),
    (w, s): (&mut Image, &mut Scratch),
    forces: &Forces,
    climber: Option<usize>,
) -> Option<()> {
    let climbing = climber == Some(i);
    let x = &images[i];
    let radius = w.radius;
    model_step(metric, model, (x, i), (w, s), forces, climbing)?;
    let (trial, decrement) = trust_test(landscape, metric, x, (w, s), climbing, radius);
    let length = metric.norm(&s.d);
    let nearer = forces.dist[i - 1].min(forces.dist[i]);
    let (good, radius) = judge(w, &s.d, (trial, decrement), (radius, length, nearer));
    w.radius = radius;
    // the image is evaluated where it now is (one whose accepted position
    // leaves the domain stays where it was)
    w.moved = good && w.next != *x && evaluate_moved(landscape, metric, w, s);
    Some(())
}

/// The step of the local model `P = |H| + (μ + t)M` of the movable image `i`
/// at `x` (state `w`; `model` the metric's matrix `M` and the shift `μ`; the
/// tangent stiffness `t = |∇E·τ|/d`, zero for the climbing image) into `s.d`,
/// capped at the image's radius, and the point it leads to into `w.next`
/// (`Mτ` into `s.m_tau`): the climbing image's [`climbing_step`], the others'
/// model step with their spacing move. `None` if `P` cannot be made.
fn model_step(
    metric: &dyn Metric,
    (m_banded, shift): (&SymBanded, f64),
    (x, i): (&[f64], usize),
    (w, s): (&mut Image, &mut Scratch),
    forces: &Forces,
    climbing: bool,
) -> Option<()> {
    let (taus, dist) = (&forces.taus, &forces.dist);
    let tau = &taus[i - 1];
    let stiffness = if climbing {
        0.0
    } else {
        dot(&w.g, tau).abs() / dist[i - 1].min(dist[i])
    };
    if !s.spectrum.update(&w.h, m_banded, shift + stiffness) {
        return None;
    }
    let radius = w.radius;
    metric.lower_into(tau, &mut s.m_tau);
    if climbing {
        climbing_step(s, (&w.g, &w.h), shift, metric, tau, radius);
    } else {
        s.spectrum
            .constrained_step_into(&w.g, &s.m_tau, forces.along[i], &mut s.d);
    }
    cap(metric, &mut s.d, radius);
    moved_by(&mut w.next, x, &s.d);
    Some(())
}

/// The test of the step from `x` to `w.next` (the step taken, after the cap,
/// into `s.d`): the energy there (the climbing image's Newton decrement
/// `√(gᵀP⁻¹g)` there too), `None` outside the domain; where the model
/// mispredicts it (not for the climbing image), the energy after one
/// second-order correction (the model's Newton step across the path from
/// there, capped at `radius`), whose point then replaces `w.next`. With the
/// climbing image's Newton decrement before its step.
fn trust_test<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    x: &[f64],
    (w, s): (&mut Image, &mut Scratch),
    climbing: bool,
    radius: f64,
) -> (Option<(f64, Option<f64>)>, Option<f64>) {
    // the step is tested against its model (energy alone; the climbing
    // image's gradient too, for its Newton decrement there)
    let tested: Option<(f64, Option<f64>)> = if climbing {
        landscape.gradient_into(&w.next, &mut s.trial_g).map(|e| {
            s.spectrum.solve_into(&s.trial_g, &mut s.solved);
            (e, Some(dot(&s.trial_g, &s.solved).max(0.0).sqrt()))
        })
    } else {
        landscape.energy(&w.next).map(|e| (e, None))
    };
    // the step taken, after the cap
    s.d.iter_mut()
        .zip(w.next.iter().zip(x))
        .for_each(|(d, (a, b))| *d = a + -1.0 * b);
    let bad = tested.is_none_or(|(e, _)| model_error(w.e, &w.g, &w.h, &s.d, e) > 1.0);
    let corrected = if climbing || !bad {
        None
    } else {
        landscape
            .gradient_into(&w.next, &mut s.trial_g)
            .and_then(|_| {
                s.spectrum
                    .constrained_step_into(&s.trial_g, &s.m_tau, 0.0, &mut s.correction);
                cap(metric, &mut s.correction, radius);
                moved_by(&mut s.trial, &w.next, &s.correction);
                landscape.energy(&s.trial)
            })
    };
    // the climbing image's Newton decrement `√(gᵀP⁻¹g)` before its step
    let decrement = climbing.then(|| {
        s.spectrum.solve_into(&w.g, &mut s.solved);
        dot(&w.g, &s.solved).max(0.0).sqrt()
    });
    let trial = match corrected {
        Some(e) => {
            // the corrected point is the one tested
            std::mem::swap(&mut w.next, &mut s.trial);
            Some((e, None))
        }
        None => tested,
    };
    (trial, decrement)
}

/// Whether the step `d` of image `w` (metric length `length`, from trust
/// radius `radius`) is accepted on its `trial` (see [`trust_test`]; with the
/// climbing image's Newton decrement before it), and the radius after it:
/// doubled (to at most `nearer`, the distance to the nearer neighbour) after
/// a good prediction at the radius, half the step's length after a poor one,
/// a quarter of it after a refused one.
fn judge(
    w: &Image,
    d: &[f64],
    (trial, decrement): (Option<(f64, Option<f64>)>, Option<f64>),
    (radius, length, nearer): (f64, f64, f64),
) -> (bool, f64) {
    let mut radius = radius;
    let good = trial.is_some_and(|(e, gnorm)| {
        let q = model_error(w.e, &w.g, &w.h, d, e);
        if q < 0.25 && length >= 0.8 * radius {
            // no step longer than the distance to the nearer neighbour
            radius = (2.0 * radius).min(nearer);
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
    (good, radius)
}

/// Evaluates image `w` where it moved (`w.next`): its energy, gradient,
/// Hessian and what the forces need of them, its old gradient and Hessian
/// arrays becoming the scratch's; false (the image unchanged) where that is
/// outside the domain.
fn evaluate_moved<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    w: &mut Image,
    s: &mut Scratch,
) -> bool {
    match landscape.hessian_into(&w.next, &mut s.next_g, &mut s.next_h) {
        Some(e) => {
            w.e = e;
            std::mem::swap(&mut w.g, &mut s.next_g);
            std::mem::swap(&mut w.h, &mut s.next_h);
            w.floor = derive(metric, (&w.next, &w.g, &w.h), &mut w.raised, s);
            true
        }
        None => false,
    }
}

/// The movable images' states of a band, shared by the threads of one
/// iteration's move, each of which takes the image of an index no other takes.
struct Shared(*mut Image);

// SAFETY: the threads reach the images only through `Shared::image`, whose
// callers take each index once (see `step`); an `Image` is `Send`.
unsafe impl Sync for Shared {}

impl Shared {
    /// The image at `k`.
    ///
    /// # Safety
    /// `k` is within the slice `Shared` was made of, which outlives the
    /// reference, and no other reference to that image exists meanwhile.
    #[allow(clippy::mut_from_ref)]
    unsafe fn image(&self, k: usize) -> &mut Image {
        // SAFETY: as the caller promises
        unsafe { &mut *self.0.add(k) }
    }
}

/// One iteration's move of the band `images` (the movable images' states
/// `work`, the band's `forces`, the climbing image `climber`): each movable
/// image's [`move_image`], in parallel, then the images that moved take their
/// new places. The threads of the pool take the images one at a time in
/// `order`, rearranged here so that the images whose last moves took longest
/// come first (longest processing time first: the threads then finish
/// together, where in the images' own order one may still move a costly image
/// while the other has nothing left). A thread's task takes images until none
/// is left, so the pool is woken once per iteration. The result does not
/// depend on the order or on the threads: each image's move reads the band
/// and writes its own state only. Allocates nothing.
#[allow(clippy::too_many_arguments)]
fn step<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    m_banded: &SymBanded,
    shift: f64,
    images: &mut [Vec<f64>],
    (work, order): (&mut [Image], &mut [usize]),
    forces: &Forces,
    climber: Option<usize>,
) -> Result<()> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let band: &[Vec<f64>] = images;
    order.sort_unstable_by(|&a, &b| work[b].cost.total_cmp(&work[a].cost).then(a.cmp(&b)));
    let (next, failed) = (AtomicUsize::new(0), AtomicBool::new(false));
    // the indices the tasks take are within `work` (a permutation of them)
    assert_eq!(order.len(), work.len(), "one place in the order per image");
    let shared = Shared(work.as_mut_ptr());
    let order: &[usize] = order;
    (0..rayon::current_num_threads().min(order.len()))
        .into_par_iter()
        .for_each(|_| {
            while let Some(&k) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                // SAFETY: `order` is a permutation of the images' indices, and
                // the counter hands each of its places to one task only, so that
                // no image is reached twice; `work` outlives the tasks.
                let w = unsafe { shared.image(k) };
                let t = Instant::now();
                let moved = move_image(
                    landscape,
                    metric,
                    (m_banded, shift),
                    (band, k + 1),
                    w,
                    forces,
                    climber,
                );
                w.cost = t.elapsed().as_secs_f64();
                if moved.is_none() {
                    failed.store(true, Ordering::Relaxed);
                }
            }
        });
    if failed.into_inner() {
        return Err(NebError::Step("the Hessian of an image has non-finite entries (or its negative modes could not be bracketed): the band cannot take a Newton step".into()));
    }
    for (x, w) in images[1..].iter_mut().zip(work.iter_mut()) {
        if w.moved {
            std::mem::swap(x, &mut w.next);
        }
    }
    Ok(())
}

/// The Newton band of `m` images as the band loop ([`super::skeleton`]) drives
/// it: its movable images' states (in the order their threads take them,
/// [`step`]), its forces, the metric in banded storage, and how many times it
/// moved images beside the climbing image. An iteration after the first
/// allocates nothing (no heap allocation), unless an image's Hessian has more
/// negative modes than before, images are moved beside the climbing image, or
/// the observer keeps the band's state.
pub struct NewtonBand<'a, L: ?Sized> {
    landscape: &'a L,
    metric: &'a dyn Metric,
    /// `neb.shift` (`μ`), `neb.force_tol` and `neb.climb`.
    shift: f64,
    force_tol: f64,
    climb: bool,
    m_banded: SymBanded,
    work: Vec<Image>,
    order: Vec<usize>,
    forces: Forces,
    moves: usize,
}

impl<'a, L: Landscape + ?Sized> NewtonBand<'a, L> {
    /// The Newton band `start` on `landscape` in `metric` with the shift
    /// `settings.shift` (`μ`, energy per squared metric length; see the
    /// module's documentation). `settings.spring` and `optimizer` are not
    /// used; `max_step` is the initial trust radius (metric norm, at most the
    /// band's length).
    pub fn new(
        landscape: &'a L,
        metric: &'a dyn Metric,
        start: &[Vec<f64>],
        settings: &NebSettings,
    ) -> Self {
        let m = start.len();
        let length: f64 = distances(metric, start).iter().sum();
        let mut work: Vec<Image> = (0..m - 2).map(|_| Image::default()).collect();
        for w in &mut work {
            w.radius = settings.max_step.min(length);
        }
        NewtonBand {
            landscape,
            metric,
            shift: settings.shift,
            force_tol: settings.force_tol,
            climb: settings.climb,
            m_banded: metric.banded(landscape.dim()),
            work,
            order: (0..m - 2).collect(),
            forces: Forces::default(),
            moves: 0,
        }
    }
}

impl<L: Landscape + ?Sized> Step for NewtonBand<'_, L> {
    const STALL_WINDOW: Option<usize> = Some(stop::STALL_WINDOW);

    fn memory(&self) -> Memory {
        let work = &self.work;
        vec![
            ("radius".into(), work.iter().map(|w| w.radius).collect()),
            ("moves".into(), vec![self.moves as f64]),
            (
                "modes".into(),
                flat_modes(work.iter().map(|w| w.modes.as_slice())),
            ),
        ]
    }

    fn restore(&mut self, memory: &Memory) -> Result<()> {
        let images = self.work.len();
        let radius = checkpoint::entry(memory, "radius", Some(images))?;
        self.moves = checkpoint::count(memory, "moves")?;
        let modes = saved_modes(memory, images, self.landscape.dim())?;
        for ((w, &r), modes) in self.work.iter_mut().zip(radius).zip(modes) {
            (w.radius, w.modes) = (r, modes);
        }
        Ok(())
    }

    fn evaluate(&mut self, images: &[Vec<f64>]) -> bool {
        evaluate(self.landscape, self.metric, images, &mut self.work)
    }

    fn warm(&self, _: &[Vec<f64>]) {
        let (dim, kd) = (self.landscape.dim(), self.work[0].h.kd());
        rayon::broadcast(|_| SCRATCH.with_borrow_mut(|s| s.fit(dim, kd)));
    }

    fn energies(&self, out: &mut [f64]) {
        for (e, w) in out.iter_mut().zip(&self.work) {
            *e = w.e;
        }
    }

    fn rearrange(&mut self, images: &mut Vec<Vec<f64>>, climber: Option<usize>) -> Result<bool> {
        let m = images.len();
        let Some(c) = climber.filter(|&c| (c == 1 || c == m - 2) && m >= 5) else {
            return Ok(false);
        };
        if self.moves >= MAX_MOVES {
            return Ok(false);
        }
        // The climbing image sits next to an endpoint: that side of the
        // saddle has no image. Move images to it.
        self.moves += 1;
        *images = images_beside(self.metric, images, c);
        for w in &mut self.work {
            w.spare.append(&mut w.modes);
        }
        if !evaluate(self.landscape, self.metric, images, &mut self.work) {
            return Err(NebError::Step(
                "an image moved beside the climbing image is outside the landscape's domain".into(),
            ));
        }
        let dist = distances(self.metric, images);
        for (k, w) in self.work.iter_mut().enumerate() {
            w.radius = w.radius.min(dist[k].min(dist[k + 1]));
        }
        Ok(true)
    }

    fn forces(
        &mut self,
        images: &[Vec<f64>],
        energies: &[f64],
        climber: Option<usize>,
    ) -> Assessment {
        let m = images.len();
        let band = &mut self.forces;
        band.update(self.metric, images, energies, &self.work, climber);
        let tol = |i: usize| band.tolerance(i, self.force_tol);
        let relaxed = (1..m - 1)
            .filter(|&i| climber != Some(i))
            .all(|i| band.perpendicular[i] <= tol(i));
        let climbed = match climber {
            Some(c) => band.climb_force <= tol(c),
            None => !self.climb,
        };
        Assessment {
            max_perp: band.max_perp,
            climb_force: band.climb_force,
            converged: relaxed && climbed && band.uneven <= UNEVEN,
            spacing: spacing_ratio(&band.dist),
        }
    }

    /// A band converged with images whose force is above `force_tol` but
    /// within their rounding floor stops [`stop::Stop::AtFloor`]: how many,
    /// and the largest floor.
    fn refine(&self, stop: Stop, climber: Option<usize>) -> Stop {
        let band = &self.forces;
        let m = band.perpendicular.len();
        let above_tol = |i: &usize| {
            let force = if climber == Some(*i) {
                band.climb_force
            } else {
                band.perpendicular[*i]
            };
            force > self.force_tol
        };
        match stop {
            Stop::Converged if (1..m - 1).any(|i| above_tol(&i)) => Stop::AtFloor {
                images: (1..m - 1).filter(above_tol).count(),
                floor: (1..m - 1)
                    .filter(above_tol)
                    .map(|i| FLOOR_FACTOR * band.floor[i])
                    .fold(0.0, f64::max),
            },
            other => other,
        }
    }

    fn settled(&self, history: &[HistoryRow], highest: f64) -> bool {
        settled(history, highest)
    }

    fn step(&mut self, images: &mut Vec<Vec<f64>>, climber: Option<usize>, _: usize) -> Result<()> {
        step(
            self.landscape,
            self.metric,
            &self.m_banded,
            self.shift,
            images,
            (&mut self.work, &mut self.order),
            &self.forces,
            climber,
        )
    }

    fn finish(self) -> Ending {
        Ending {
            gradients: self.work.iter().map(|w| w.g.clone()).collect(),
            forces: (self.forces.tangential, self.forces.perpendicular),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::metric::Euclidean;
    use crate::numerics::vector::axpy;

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
        let flat = flat_modes(modes.iter().map(Vec::as_slice));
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
