//! The nudged elastic band: a chain of images between two fixed endpoints on any
//! [`Landscape`], relaxed along NEB forces (improved tangent, springs along the
//! tangent, climbing image) by a band optimizer, with the images' energies and
//! gradients evaluated in parallel. It knows nothing of pellicles.

pub mod forces;
pub mod local;
pub mod metric;
pub mod newton;
pub mod optimizer;
pub mod precondition;
pub mod profile;
pub mod refine;
pub mod saddle;
pub mod saddle_free;
pub mod stop;

use crate::error::{Error, Result};
use crate::landscape::Landscape;
use forces::{axpy, image_force, tangent_at};
use metric::Metric;
use optimizer::{optimizer, BandSpace, OptimizerKind};
use precondition::{preconditioner, Preconditioning};
use rayon::prelude::*;
use std::time::Instant;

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
#[derive(Clone, Copy, Debug)]
pub struct HistoryRow {
    pub iteration: usize,
    /// Largest NEB force norm that the convergence test looks at.
    pub max_force: f64,
    pub max_energy: f64,
    /// Seconds since the start.
    pub seconds: f64,
}

/// Follows a band run (e.g. a progress bar).
pub trait BandObserver {
    fn iteration(&mut self, row: &HistoryRow, climbing: Option<usize>);
}

/// An observer that ignores everything.
pub struct NoObserver;
impl BandObserver for NoObserver {
    fn iteration(&mut self, _row: &HistoryRow, _climbing: Option<usize>) {}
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

/// The energies of a band: the endpoints' `first` and `last` around the movable
/// images' `inner`, and the index of the highest movable image.
fn band_energies(first: f64, inner: impl Iterator<Item = f64>, last: f64) -> (Vec<f64>, usize) {
    let energies: Vec<f64> = std::iter::once(first)
        .chain(inner)
        .chain(std::iter::once(last))
        .collect();
    let highest = (1..energies.len() - 1)
        .max_by(|&i, &j| energies[i].total_cmp(&energies[j]))
        .expect("one movable image");
    (energies, highest)
}

/// The linear interpolation with `images` movable images between `a` and `b`.
pub fn interpolate(a: &[f64], b: &[f64], images: usize) -> Vec<Vec<f64>> {
    (0..images + 2)
        .map(|i| axpy(a, i as f64 / (images + 1) as f64, &axpy(b, -1.0, a)))
        .collect()
}

/// `count` (≥ 2) points at equal arclength in `metric` along the polyline
/// `points` (at least two), its first and last point included: the start of a band
/// on part of another one.
pub fn resample(metric: &dyn Metric, points: &[Vec<f64>], count: usize) -> Vec<Vec<f64>> {
    assert!(count >= 2 && points.len() >= 2, "resample: too few points");
    let mut s = vec![0.0; points.len()];
    for j in 1..points.len() {
        s[j] = s[j - 1] + metric.norm(&axpy(&points[j], -1.0, &points[j - 1]));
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

/// Relaxes the band `start` (endpoints first and last, held fixed) on `landscape`.
/// The Newton band ([`newton`]) has its own loop and ignores `preconditioning`; the
/// force-following optimizers follow the directions of `preconditioning` instead of the forces
/// `F` (which still decide convergence): an SPD approximation of the Hessian makes
/// the steps of stiff landscapes Newton-like.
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
        return Err(Error::Numerics(
            "a band needs at least one movable image".into(),
        ));
    }
    let dim = landscape.dim();
    let mut images = start;
    let ends =
        evaluate(landscape, &[images[0].clone(), images[m - 1].clone()]).ok_or_else(|| {
            Error::Numerics("an endpoint of the band is outside the landscape's domain".into())
        })?;
    let mut evals = evaluate(landscape, &images[1..m - 1])
        .ok_or_else(|| Error::Numerics("an image of the initial band is outside the landscape's domain (try more images or another initial path)".into()))?;
    let mut precond = preconditioner(preconditioning, metric, dim);
    let hessian = |x: &[f64]| landscape.hessian(x).map(|h| h.2);
    let mut climbing_on = false;
    let mut last_climber = None;
    let mut history = vec![];
    let t0 = Instant::now();
    let mut iteration = 0;
    loop {
        let (energies, highest) = band_energies(ends[0].0, evals.iter().map(|e| e.0), ends[1].0);
        let mut parts = Vec::with_capacity(m - 2);
        let (mut tangential, mut perpendicular) = (vec![0.0; m], vec![0.0; m]);
        let mut max_perp = 0.0f64;
        let mut climb_force = 0.0;
        for i in 1..m - 1 {
            let tau = tangent_at(metric, &images, &energies, i);
            let grad = &evals[i - 1].1;
            let f = image_force(
                metric,
                &images[i],
                &images[i - 1],
                &images[i + 1],
                &tau,
                grad,
                &metric.raise(grad),
                settings.spring,
                climbing_on && i == highest,
            );
            if climbing_on && i == highest {
                climb_force = metric.norm(&f.force);
            } else {
                max_perp = max_perp.max(f.perpendicular);
            }
            tangential[i] = f.tangential;
            perpendicular[i] = f.perpendicular;
            parts.push((f, tau));
        }
        let max_force = max_perp.max(climb_force);
        // The forces change character when another image starts to climb.
        if climbing_on && last_climber != Some(highest) {
            opt.reset();
            last_climber = Some(highest);
        }
        let row = HistoryRow {
            iteration,
            max_force,
            max_energy: energies[highest],
            seconds: t0.elapsed().as_secs_f64(),
        };
        history.push(row);
        observer.iteration(&row, climbing_on.then_some(highest));
        let converged = max_perp <= settings.force_tol
            && (!settings.climb || (climbing_on && climb_force <= settings.force_tol));
        let stop = if converged {
            Some(stop::Stop::Converged)
        } else if iteration >= settings.max_iter {
            let dist: Vec<f64> = images
                .windows(2)
                .map(|w| metric.norm(&axpy(&w[1], -1.0, &w[0])))
                .collect();
            Some(stop::Stop::IterationCap {
                cap: settings.max_iter,
                force: max_force,
                tol: settings.force_tol,
                spacing: spacing_ratio(&dist),
                falling: stop::falling(&history),
            })
        } else {
            None
        };
        if let Some(stop) = stop {
            let mut gradients = vec![ends[0].1.clone()];
            gradients.extend(evals.iter().map(|e| e.1.clone()));
            gradients.push(ends[1].1.clone());
            return Ok(Band {
                images,
                energies,
                gradients,
                tangential,
                perpendicular,
                climbing: climbing_on.then_some(highest),
                converged,
                iterations: iteration,
                reason: stop.to_string(),
                history,
            });
        }
        if settings.climb && !climbing_on && max_perp <= settings.climb_threshold {
            // Recompute this iteration's forces with the climbing image on.
            climbing_on = true;
            opt.reset();
            history.pop();
            continue;
        }
        // Step; a step that leaves the landscape's domain is halved (up to 30 times).
        precond.prepare(&hessian, &images[1..m - 1], iteration)?;
        let directions: Vec<f64> = parts
            .iter()
            .enumerate()
            .flat_map(|(i, (f, tau))| precond.direction(i, f, tau, &evals[i].1, settings.spring))
            .collect();
        let space = BandSpace {
            metric,
            geometry: precond.as_ref(),
            dim,
        };
        let mut dr = opt.step(&space, &directions, settings.max_step);
        let mut shortened = false;
        let (new_images, new_evals) = loop {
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
                break (trial, e);
            }
            if dr.iter().all(|x| x.abs() < 1e-300)
                || shortened && space.max_block_norm(&dr) < 1e-12 * settings.max_step
            {
                return Err(Error::Numerics(
                    "the band cannot move without leaving the landscape's domain".into(),
                ));
            }
            dr.iter_mut().for_each(|x| *x *= 0.5);
            shortened = true;
        };
        if shortened {
            opt.reset();
        }
        images = new_images;
        evals = new_evals;
        iteration += 1;
    }
}
