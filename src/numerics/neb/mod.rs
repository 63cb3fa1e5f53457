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

use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use crate::numerics::vector::axpy;
pub use checkpoint::{BandState, Begin, Flow};
use forces::{image_force_into, tangent_at_into, ImageForce};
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

/// The NEB forces on the movable images of a force-following band: each image's
/// force with its unit tangent, `−∇E·τ` and `‖F⊥‖` per image (zero at the
/// endpoints), the largest perpendicular force of the images that do not climb and
/// the climbing image's force (zero if none climbs).
#[derive(Default)]
struct SpringForces {
    parts: Vec<(ImageForce, Vec<f64>)>,
    tangential: Vec<f64>,
    perpendicular: Vec<f64>,
    max_perp: f64,
    climb_force: f64,
    /// work vectors: a metric gradient and a difference
    raised: Vec<f64>,
    minus: Vec<f64>,
}

impl SpringForces {
    /// The forces of `images` with `energies` and the movable images'
    /// energies and gradients `evals`, springs `spring`, `climber` climbing, in
    /// place (no allocation after the first for a band of one shape).
    fn update(
        &mut self,
        metric: &dyn Metric,
        (images, energies): (&[Vec<f64>], &[f64]),
        evals: &[(f64, Vec<f64>)],
        spring: f64,
        climber: Option<usize>,
    ) {
        let (m, dim) = (images.len(), images[0].len());
        self.parts.resize_with(m - 2, || {
            let force = ImageForce {
                force: vec![0.0; dim],
                perpendicular: 0.0,
                tangential: 0.0,
                spring: 0.0,
                climbing: false,
            };
            (force, vec![0.0; dim])
        });
        for v in [&mut self.tangential, &mut self.perpendicular] {
            v.clear();
            v.resize(m, 0.0);
        }
        for v in [&mut self.raised, &mut self.minus] {
            v.resize(dim, 0.0);
        }
        (self.max_perp, self.climb_force) = (0.0, 0.0);
        for i in 1..m - 1 {
            let (f, tau) = &mut self.parts[i - 1];
            tangent_at_into(metric, images, energies, i, tau, &mut self.minus);
            let grad = &evals[i - 1].1;
            metric.raise_into(grad, &mut self.raised);
            image_force_into(
                metric,
                [&images[i - 1], &images[i], &images[i + 1]],
                (tau, grad, &self.raised),
                (spring, climber == Some(i)),
                f,
                &mut self.minus,
            );
            if climber == Some(i) {
                self.climb_force = metric.norm(&f.force);
            } else {
                self.max_perp = self.max_perp.max(f.perpendicular);
            }
            self.tangential[i] = f.tangential;
            self.perpendicular[i] = f.perpendicular;
        }
    }
}

/// The band `images` moved by `dr` (the movable images' steps, concatenated) into
/// `trial` and evaluated there into `trial_evals`; a step that leaves the
/// landscape's domain is halved until it does not (an error once it is below
/// `1e-12 × max_step`). Returns whether the step was shortened.
fn take_step<L: Landscape + ?Sized>(
    landscape: &L,
    space: &BandSpace,
    (images, dr, max_step): (&[Vec<f64>], &mut [f64], f64),
    trial: &mut [Vec<f64>],
    trial_evals: &mut [(f64, Vec<f64>)],
) -> Result<bool> {
    let (m, dim) = (images.len(), space.dim);
    let mut shortened = false;
    loop {
        for (i, t) in trial.iter_mut().enumerate() {
            t.clear();
            if i == 0 || i == m - 1 {
                t.extend_from_slice(&images[i]);
            } else {
                let d = &dr[(i - 1) * dim..i * dim];
                t.extend(images[i].iter().zip(d).map(|(x, y)| x + 1.0 * y));
            }
        }
        if evaluate_into(landscape, &trial[1..m - 1], trial_evals) {
            return Ok(shortened);
        }
        if dr.iter().all(|x| x.abs() < 1e-300)
            || shortened && space.max_block_norm(dr) < 1e-12 * max_step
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
    let hessian = |x: &[f64], g: &mut Vec<f64>, h: &mut SymBanded| {
        if g.len() == dim {
            return landscape.hessian_into(x, g, h).is_some();
        }
        // the first: the shapes from the allocating form
        match landscape.hessian(x) {
            Some((_, grad, hess)) => {
                (*g, *h) = (grad, hess);
                true
            }
            None => false,
        }
    };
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
    let mut evals = vec![(0.0, vec![0.0; dim]); m - 2];
    if !evaluate_into(landscape, &images[1..m - 1], &mut evals) {
        return Err(NebError("an image of the initial band is outside the landscape's domain (try more images or another initial path)".into()));
    }
    // every thread of the pool evaluates a gradient now, so that its
    // evaluations' work arrays are made before the first iteration, not at
    // the first image a thread takes (which may come at any iteration)
    rayon::broadcast(|_| {
        let mut g = vec![0.0; dim];
        let _ = landscape.gradient_into(&images[1], &mut g);
    });
    // the work arrays of the iterations: made here and in the first one, then
    // reused (the history has room for every row the cap allows)
    let (mut trial, mut trial_evals) = (images.clone(), evals.clone());
    let (mut energies, mut band) = (Vec::with_capacity(m), SpringForces::default());
    let (mut directions, mut dr) = (vec![0.0; (m - 2) * dim], vec![0.0; (m - 2) * dim]);
    let (mut dist, mut difference) = (Vec::with_capacity(m), Vec::with_capacity(dim));
    history.reserve(settings.max_iter.saturating_sub(iteration) + 2);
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
        energies.clear();
        energies.push(ends[0].0);
        energies.extend(evals.iter().map(|e| e.0));
        energies.push(ends[1].0);
        let highest = highest_movable(&energies);
        let climber = climbing_on.then_some(highest);
        band.update(
            metric,
            (&images, &energies),
            &evals,
            settings.spring,
            climber,
        );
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
        distances_into(metric, &images, &mut dist, &mut difference);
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
                (
                    std::mem::take(&mut band.tangential),
                    std::mem::take(&mut band.perpendicular),
                ),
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
        for ((i, (f, tau)), out) in band
            .parts
            .iter()
            .enumerate()
            .zip(directions.chunks_mut(dim))
        {
            precond.direction(i, (f, tau, &evals[i].1), settings.spring, out);
        }
        let space = BandSpace {
            metric,
            geometry: precond.as_ref(),
            dim,
        };
        opt.step(&space, &directions, settings.max_step, &mut dr);
        let shortened = take_step(
            landscape,
            &space,
            (&images, &mut dr, settings.max_step),
            &mut trial,
            &mut trial_evals,
        )?;
        if shortened {
            opt.reset();
        }
        std::mem::swap(&mut images, &mut trial);
        std::mem::swap(&mut evals, &mut trial_evals);
        iteration += 1;
    }
}
