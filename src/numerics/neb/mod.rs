//! The nudged elastic band: a chain of images between two fixed endpoints on any
//! [`Landscape`], relaxed along NEB forces (improved tangent, springs along the
//! tangent, climbing image) by a band optimizer, with the images' energies and
//! gradients evaluated in parallel. It knows nothing of pellicles.

pub mod checkpoint;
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
pub mod stop;

use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use crate::numerics::vector::axpy;
pub use checkpoint::{BandState, Begin, Flow};
use forces::{image_force, tangent_at};
use optimizer::{optimizer, BandSpace, OptimizerKind};
use precondition::{preconditioner, Preconditioning};
use rayon::prelude::*;
use std::time::Instant;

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

/// The energies of a band: the endpoints' `first` and `last` around the movable
/// images' `inner`, and the index of the highest movable image.
fn band_energies(first: f64, inner: impl Iterator<Item = f64>, last: f64) -> (Vec<f64>, usize) {
    let energies: Vec<f64> = std::iter::once(first)
        .chain(inner)
        .chain(std::iter::once(last))
        .collect();
    let highest = highest_movable(&energies);
    (energies, highest)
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

/// The ratio of the largest to the smallest of the neighbour distances `dist`.
pub fn spacing_ratio(dist: &[f64]) -> f64 {
    let (lo, hi) = dist
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), d| (a.min(*d), b.max(*d)));
    hi / lo.max(f64::MIN_POSITIVE)
}

/// The NEB forces on the movable images of a force-following band: each image's
/// force with its unit tangent, `−∇E·τ` and `‖F⊥‖` per image (zero at the
/// endpoints), the largest perpendicular force of the images that do not climb and
/// the climbing image's force (zero if none climbs).
struct SpringForces {
    parts: Vec<(forces::ImageForce, Vec<f64>)>,
    tangential: Vec<f64>,
    perpendicular: Vec<f64>,
    max_perp: f64,
    climb_force: f64,
}

/// The [`SpringForces`] of `images` with `energies` and the movable images'
/// energies and gradients `evals`, springs `spring`, `climber` climbing.
fn spring_forces(
    metric: &dyn Metric,
    images: &[Vec<f64>],
    energies: &[f64],
    evals: &[(f64, Vec<f64>)],
    spring: f64,
    climber: Option<usize>,
) -> SpringForces {
    let m = images.len();
    let mut out = SpringForces {
        parts: Vec::with_capacity(m - 2),
        tangential: vec![0.0; m],
        perpendicular: vec![0.0; m],
        max_perp: 0.0,
        climb_force: 0.0,
    };
    for i in 1..m - 1 {
        let tau = tangent_at(metric, images, energies, i);
        let grad = &evals[i - 1].1;
        let f = image_force(
            metric,
            &images[i],
            &images[i - 1],
            &images[i + 1],
            &tau,
            grad,
            &metric.raise(grad),
            spring,
            climber == Some(i),
        );
        if climber == Some(i) {
            out.climb_force = metric.norm(&f.force);
        } else {
            out.max_perp = out.max_perp.max(f.perpendicular);
        }
        out.tangential[i] = f.tangential;
        out.perpendicular[i] = f.perpendicular;
        out.parts.push((f, tau));
    }
    out
}

/// The band `images` moved by `dr` (the movable images' steps, concatenated) and
/// evaluated there; a step that leaves the landscape's domain is halved until it
/// does not (an error once it is below `1e-12 × max_step`). Returns the new
/// images, their evaluations and whether the step was shortened.
fn take_step<L: Landscape + ?Sized>(
    landscape: &L,
    space: &BandSpace,
    images: &[Vec<f64>],
    mut dr: Vec<f64>,
    max_step: f64,
) -> Result<(Vec<Vec<f64>>, Vec<(f64, Vec<f64>)>, bool)> {
    let (m, dim) = (images.len(), space.dim);
    let mut shortened = false;
    loop {
        let trial: Vec<Vec<f64>> = (0..m)
            .map(|i| {
                if i == 0 || i == m - 1 {
                    images[i].clone()
                } else {
                    axpy(&images[i], 1.0, &dr[(i - 1) * dim..i * dim])
                }
            })
            .collect();
        if let Some(e) = evaluate(landscape, &trial[1..m - 1]) {
            return Ok((trial, e, shortened));
        }
        if dr.iter().all(|x| x.abs() < 1e-300)
            || shortened && space.max_block_norm(&dr) < 1e-12 * max_step
        {
            return Err(NebError(
                "the band cannot move without leaving the landscape's domain".into(),
            ));
        }
        dr.iter_mut().for_each(|x| *x *= 0.5);
        shortened = true;
    }
}

/// Relaxes the band `start` (endpoints first and last, held fixed) on `landscape`.
/// The Newton band ([`newton`]) has its own loop and ignores `preconditioning`; the
/// force-following optimizers follow the directions of `preconditioning` instead of the forces
/// `F` (which still decide convergence): an SPD approximation of the Hessian makes
/// the steps of stiff landscapes Newton-like. The stop rule is [`stop::decide`]
/// without a stall window.
pub fn run<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    preconditioning: Preconditioning,
    start: Vec<Vec<f64>>,
    settings: &NebSettings,
    observer: &mut dyn BandObserver,
) -> Result<Band> {
    let Some(mut opt) = optimizer(settings.optimizer) else {
        return newton::run(landscape, metric, start, settings, observer);
    };
    let m = start.len();
    if m < 3 {
        return Err(NebError("a band needs at least one movable image".into()));
    }
    let resume = match checkpoint::resolve(observer.begin(), &start)? {
        Ok(resume) => resume,
        Err(done) => return Ok(done),
    };
    let dim = landscape.dim();
    let mut precond = preconditioner(preconditioning, metric, dim);
    let hessian = |x: &[f64]| landscape.hessian(x).map(|h| h.2);
    let (mut climbing_on, mut last_climber, mut history, mut iteration) = (false, None, vec![], 0);
    let mut images = start;
    if let Some(state) = resume {
        let memory = &state.memory;
        opt.restore(memory, (m - 2) * dim)?;
        last_climber = checkpoint::optional(memory, "last_climber")?
            .map(|c| checkpoint::as_count(c, "last_climber"))
            .transpose()?;
        let anchor = checkpoint::rows(memory, "anchor_images", dim)?;
        if let Some(at) = checkpoint::optional(memory, "anchor_iteration")? {
            precond.prepare(
                &hessian,
                &anchor,
                checkpoint::as_count(at, "anchor_iteration")?,
            )?;
        }
        (images, climbing_on, history, iteration) = (
            state.images,
            state.climbing_on,
            state.history,
            state.iteration,
        );
    }
    let ends =
        evaluate(landscape, &[images[0].clone(), images[m - 1].clone()]).ok_or_else(|| {
            NebError("an endpoint of the band is outside the landscape's domain".into())
        })?;
    let mut evals = evaluate(landscape, &images[1..m - 1])
        .ok_or_else(|| NebError("an image of the initial band is outside the landscape's domain (try more images or another initial path)".into()))?;
    let (t0, before) = (Instant::now(), history.last().map_or(0.0, |r| r.seconds));
    loop {
        let state = || {
            let mut memory = opt.memory();
            let anchor = precond.anchor();
            memory.extend([
                (
                    "last_climber".into(),
                    last_climber.map(|c| c as f64).into_iter().collect(),
                ),
                (
                    "anchor_iteration".into(),
                    anchor.map(|(i, _)| i as f64).into_iter().collect(),
                ),
                (
                    "anchor_images".into(),
                    anchor.map_or(vec![], |(_, x)| x.concat()),
                ),
            ]);
            BandState {
                images: images.clone(),
                iteration,
                history: history.clone(),
                climbing_on,
                memory,
            }
        };
        if observer.state(&state) == Flow::Stop {
            return Err(checkpoint::stopped());
        }
        let (energies, highest) = band_energies(ends[0].0, evals.iter().map(|e| e.0), ends[1].0);
        let climber = climbing_on.then_some(highest);
        let band = spring_forces(metric, &images, &energies, &evals, settings.spring, climber);
        let max_perp = band.max_perp;
        // The forces change character when another image starts to climb.
        if climbing_on && last_climber != Some(highest) {
            opt.reset();
            last_climber = Some(highest);
        }
        let row = HistoryRow {
            iteration,
            max_force: max_perp.max(band.climb_force),
            max_energy: energies[highest],
            seconds: before + t0.elapsed().as_secs_f64(),
        };
        history.push(row);
        observer.iteration(&row, climber);
        let converged = max_perp <= settings.force_tol
            && (!settings.climb || (climbing_on && band.climb_force <= settings.force_tol));
        let dist = distances(metric, &images);
        if let Some(stop) = stop::decide(
            settings,
            &history,
            converged,
            (iteration, spacing_ratio(&dist)),
            None,
        ) {
            let band = Band::stopped(
                images,
                energies,
                [&ends[0].1, &ends[1].1],
                evals.into_iter().map(|e| e.1),
                (band.tangential, band.perpendicular),
                climber,
                stop,
                (iteration, history),
            );
            observer.end(&band);
            return Ok(band);
        }
        if settings.climb && !climbing_on && max_perp <= settings.climb_threshold {
            // Recompute this iteration's forces with the climbing image on.
            climbing_on = true;
            opt.reset();
            history.pop();
            continue;
        }
        precond.prepare(&hessian, &images[1..m - 1], iteration)?;
        let directions: Vec<f64> = band
            .parts
            .iter()
            .enumerate()
            .flat_map(|(i, (f, tau))| precond.direction(i, f, tau, &evals[i].1, settings.spring))
            .collect();
        let space = BandSpace {
            metric,
            geometry: precond.as_ref(),
            dim,
        };
        let dr = opt.step(&space, &directions, settings.max_step);
        let (new_images, new_evals, shortened) =
            take_step(landscape, &space, &images, dr, settings.max_step)?;
        if shortened {
            opt.reset();
        }
        images = new_images;
        evals = new_evals;
        iteration += 1;
    }
}
