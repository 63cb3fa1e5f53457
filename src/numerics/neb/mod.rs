//! The nudged elastic band: a chain of images between two fixed endpoints on any
//! [`Landscape`], relaxed along NEB forces (improved tangent, springs along the
//! tangent, climbing image) by a band optimizer, with the images' energies and
//! gradients evaluated in parallel. It knows nothing of pellicles.
//!
//! Every band runs in one loop, [`skeleton::drive`] (resume, evaluate, stop
//! rule, checkpoint offer, finish); the step is the part that differs, a
//! [`skeleton::Step`]: the Newton band's ([`newton::NewtonBand`]) or the
//! force-following optimizers' ([`following::Following`], FIRE or L-BFGS of
//! [`optimizer`] with a preconditioner of [`precondition`]).

pub mod checkpoint;
pub mod following;
pub mod forces;
pub mod grow;
pub mod local;
pub mod newton;
pub mod optimizer;
pub mod precondition;
pub mod profile;
pub mod refine;
pub mod saddle;
pub mod saddle_free;
pub mod skeleton;
pub mod stop;

use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use crate::numerics::vector::axpy;
pub use checkpoint::{BandState, Begin, Flow};
use optimizer::{optimizer, OptimizerKind};
use precondition::Preconditioning;
use rayon::prelude::*;

/// A failure of the band engine, with its cause.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NebError(pub String);

/// Results of the band engine.
pub type Result<T> = std::result::Result<T, NebError>;

/// Settings of a band run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NebSettings {
    /// Spring constant (force per unit of distance difference, metric units).
    pub spring: f64,
    /// Whether the highest image climbs once the band is near the path.
    pub climb: bool,
    /// The climbing image switches on when the largest perpendicular force is below this.
    pub climb_threshold: f64,
    /// Converged when the largest perpendicular force and the climbing image's force are below this.
    pub force_tol: f64,
    /// Iteration cap.
    pub max_iter: usize,
    pub optimizer: OptimizerKind,
    /// Largest displacement of one image per iteration (metric norm); the Newton
    /// band's initial trust radius.
    pub max_step: f64,
    /// The Newton band's shift `μ` of its local models `|H| + μM` (energy per
    /// squared metric length; not used by the other optimizers).
    pub shift: f64,
}

/// One row of the optimization history.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HistoryRow {
    pub iteration: usize,
    /// Largest NEB force norm that the convergence test looks at.
    pub max_force: f64,
    pub max_energy: f64,
    /// Seconds since the start.
    pub seconds: f64,
}

/// Follows a band run (e.g. a progress bar) and may keep its state to resume it
/// ([`checkpoint`]): a run asks [`BandObserver::begin`] how to begin, offers its
/// state at the top of every iteration ([`BandObserver::state`]) and shows the
/// observer the band it ends with ([`BandObserver::end`]). The defaults start
/// afresh, keep nothing and never stop.
pub trait BandObserver {
    fn iteration(&mut self, row: &HistoryRow, climbing: Option<usize>);

    /// How the run begins.
    fn begin(&mut self) -> Begin {
        Begin::Fresh
    }

    /// At the top of an iteration: `state` makes the run's state there (called
    /// only if the observer keeps it). [`Flow::Stop`] stops the run.
    fn state(&mut self, _state: &dyn Fn() -> BandState) -> Flow {
        Flow::Go
    }

    /// The band the run ends with.
    fn end(&mut self, _band: &Band) {}
}

/// A relaxed (or stopped) band.
#[derive(Clone, Debug)]
pub struct Band {
    /// All images, endpoints included.
    pub images: Vec<Vec<f64>>,
    pub energies: Vec<f64>,
    /// Euclidean gradients at every image.
    pub gradients: Vec<Vec<f64>>,
    /// `−∇E·τ` at the movable images (zero at the endpoints).
    pub tangential: Vec<f64>,
    /// `‖F⊥‖` at the movable images (zero at the endpoints).
    pub perpendicular: Vec<f64>,
    /// Index (into `images`) of the climbing image, if it was on at the end.
    pub climbing: Option<usize>,
    pub converged: bool,
    pub iterations: usize,
    /// Why the run stopped.
    pub reason: String,
    pub history: Vec<HistoryRow>,
}

impl Band {
    /// The band a run ends with: its `images` and `energies`, the endpoints'
    /// gradients `ends` around the movable images' `inner` ones, the per-image
    /// `(tangential, perpendicular)` forces, the `climber`, why it stopped, and its
    /// `(iterations, history)`.
    #[allow(clippy::too_many_arguments)]
    fn stopped(
        images: Vec<Vec<f64>>,
        energies: Vec<f64>,
        ends: [&Vec<f64>; 2],
        inner: impl Iterator<Item = Vec<f64>>,
        (tangential, perpendicular): (Vec<f64>, Vec<f64>),
        climber: Option<usize>,
        stop: stop::Stop,
        (iterations, history): (usize, Vec<HistoryRow>),
    ) -> Band {
        let gradients = std::iter::once(ends[0].clone())
            .chain(inner)
            .chain(std::iter::once(ends[1].clone()))
            .collect();
        Band {
            images,
            energies,
            gradients,
            tangential,
            perpendicular,
            climbing: climber,
            converged: matches!(stop, stop::Stop::Converged | stop::Stop::AtFloor { .. }),
            iterations,
            reason: stop.to_string(),
            history,
        }
    }
}

/// The index of the highest movable image of a band with `energies` (the
/// last of equal ones).
fn highest_movable(energies: &[f64]) -> usize {
    #[allow(
        clippy::expect_used,
        reason = "a band run refuses fewer than 3 images before it evaluates one"
    )]
    (1..energies.len() - 1)
        .max_by(|&i, &j| energies[i].total_cmp(&energies[j]))
        .expect("one movable image")
}

/// The linear interpolation with `images` movable images between `a` and `b`.
pub fn interpolate(a: &[f64], b: &[f64], images: usize) -> Vec<Vec<f64>> {
    (0..images + 2)
        .map(|i| axpy(a, i as f64 / (images + 1) as f64, &axpy(b, -1.0, a)))
        .collect()
}

/// The neighbour distances (in `metric`) along the polyline `points`.
pub fn distances(metric: &dyn Metric, points: &[Vec<f64>]) -> Vec<f64> {
    points
        .windows(2)
        .map(|w| metric.norm(&axpy(&w[1], -1.0, &w[0])))
        .collect()
}

/// [`distances`] into `out` (made one shorter than `points`), with `scratch`
/// for each difference.
fn distances_into(
    metric: &dyn Metric,
    points: &[Vec<f64>],
    out: &mut Vec<f64>,
    scratch: &mut Vec<f64>,
) {
    out.clear();
    for w in points.windows(2) {
        scratch.clear();
        scratch.extend(w[1].iter().zip(&w[0]).map(|(a, b)| a + -1.0 * b));
        out.push(metric.norm(scratch));
    }
}

/// `count` (≥ 2) points at equal arclength in `metric` along the polyline
/// `points` (at least two), its first and last point included: the start of a band
/// on part of another one, and the string method's reparametrization.
pub fn resample(metric: &dyn Metric, points: &[Vec<f64>], count: usize) -> Vec<Vec<f64>> {
    assert!(count >= 2 && points.len() >= 2, "resample: too few points");
    let mut s = vec![0.0];
    for d in distances(metric, points) {
        s.push(s[s.len() - 1] + d);
    }
    let total = s[points.len() - 1];
    let mut seg = 0;
    (0..count)
        .map(|i| {
            if i == count - 1 {
                return points[points.len() - 1].clone();
            }
            let target = total * i as f64 / (count - 1) as f64;
            while seg + 2 < points.len() && s[seg + 1] < target {
                seg += 1;
            }
            let width = s[seg + 1] - s[seg];
            let t = if width > 0.0 {
                ((target - s[seg]) / width).clamp(0.0, 1.0)
            } else {
                0.0
            };
            axpy(&points[seg], t, &axpy(&points[seg + 1], -1.0, &points[seg]))
        })
        .collect()
}

/// Energies and gradients of `xs` in parallel (in order, so the result does not
/// depend on the number of threads); `None` if any is outside the landscape.
fn evaluate<L: Landscape + ?Sized>(landscape: &L, xs: &[Vec<f64>]) -> Option<Vec<(f64, Vec<f64>)>> {
    xs.par_iter().map(|x| landscape.gradient(x)).collect()
}

/// [`evaluate`] into `evals` (one per point, each gradient of the landscape's
/// dimension), in parallel; false if a point is outside the landscape.
fn evaluate_into<L: Landscape + ?Sized>(
    landscape: &L,
    xs: &[Vec<f64>],
    evals: &mut [(f64, Vec<f64>)],
) -> bool {
    evals
        .par_iter_mut()
        .zip(xs)
        .map(|((e, g), x)| landscape.gradient_into(x, g).map(|v| *e = v).is_some())
        .reduce(|| true, |a, b| a && b)
}

/// The ratio of the largest to the smallest of the neighbour distances `dist`.
pub fn spacing_ratio(dist: &[f64]) -> f64 {
    let (lo, hi) = dist
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), d| (a.min(*d), b.max(*d)));
    hi / lo.max(f64::MIN_POSITIVE)
}

/// Relaxes the band `start` (endpoints first and last, held fixed) on `landscape`
/// by the optimizer `settings.optimizer`, in the one band loop
/// ([`skeleton::drive`]) with that optimizer's [`skeleton::Step`]: the Newton
/// band ([`newton::NewtonBand`], which ignores `preconditioning`) or a
/// force-following optimizer ([`following::Following`]), which follows the
/// directions of `preconditioning` instead of the forces `F` (which still
/// decide convergence): an SPD approximation of the Hessian makes the steps of
/// stiff landscapes Newton-like.
pub fn run<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    preconditioning: Preconditioning,
    start: Vec<Vec<f64>>,
    settings: &NebSettings,
    observer: &mut dyn BandObserver,
) -> Result<Band> {
    let m = start.len();
    if m < 3 {
        return Err(NebError("a band needs at least one movable image".into()));
    }
    match optimizer(settings.optimizer) {
        None => {
            let newton = newton::NewtonBand::new(landscape, metric, &start, settings);
            skeleton::drive(landscape, newton, start, settings, observer)
        }
        Some(opt) => {
            let following =
                following::Following::new(landscape, metric, (opt, preconditioning), settings, m);
            skeleton::drive(landscape, following, start, settings, observer)
        }
    }
}
