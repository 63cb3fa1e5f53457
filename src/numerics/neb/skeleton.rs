//! The one loop of every band run: how it begins (afresh, from a kept state,
//! or finished before), the evaluation of its initial band, and at the top of
//! every iteration the offer of its state, the forces, the history row, the
//! stop rule ([`stop::decide`]), the climbing switch and the step, until it
//! stops with its [`Band`]. What differs between the Newton band
//! ([`super::newton`]) and the force-following optimizers
//! ([`super::following`]) is a [`Step`]: how the images are evaluated, their
//! forces and convergence, and how the band moves.

use super::band::{Band, HistoryRow, NebError, NebSettings, Result};
use super::checkpoint::{self, BandState, Begin, Flow, Memory};
use super::stop::{self, Stop};
use crate::numerics::landscape::Landscape;
use rayon::prelude::*;
use std::time::Instant;

/// Follows a band run (e.g. a progress bar) and may keep its state to resume it
/// ([`super::checkpoint`]): a run asks [`BandObserver::begin`] how to begin, offers its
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

/// Energies and gradients of `xs` in parallel (in order, so the result does not
/// depend on the number of threads); `None` if any is outside the landscape.
pub fn evaluate<L: Landscape + ?Sized>(
    landscape: &L,
    xs: &[Vec<f64>],
) -> Option<Vec<(f64, Vec<f64>)>> {
    xs.par_iter().map(|x| landscape.gradient(x)).collect()
}

/// [`evaluate`] into `evals` (one per point, each gradient of the landscape's
/// dimension), in parallel; false if a point is outside the landscape.
pub fn evaluate_into<L: Landscape + ?Sized>(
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

/// The band a run ends with: its `images` and `energies`, the endpoints'
/// gradients `ends` around the movable images' `inner` ones, the per-image
/// `(tangential, perpendicular)` forces, the `climber`, why it stopped, and its
/// `(iterations, history)`.
#[allow(clippy::too_many_arguments)]
fn stopped_band(
    images: Vec<Vec<f64>>,
    energies: Vec<f64>,
    ends: [&Vec<f64>; 2],
    inner: impl Iterator<Item = Vec<f64>>,
    (tangential, perpendicular): (Vec<f64>, Vec<f64>),
    climber: Option<usize>,
    stop: Stop,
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

/// The forces of a band at one iteration, as the loop's stop rule needs them.
#[derive(Clone, Copy, Debug)]
pub struct Assessment {
    /// The largest perpendicular force of the images that do not climb.
    pub max_perp: f64,
    /// The climbing image's force (zero if none climbs).
    pub climb_force: f64,
    /// Whether the band counts as converged.
    pub converged: bool,
    /// The ratio of the largest to the smallest neighbour distance.
    pub spacing: f64,
}

/// What a [`Step`] gives the band it ends with: the movable images'
/// gradients and the per-image `(tangential, perpendicular)` forces of its
/// last [`Step::forces`].
pub struct Ending {
    pub gradients: Vec<Vec<f64>>,
    pub forces: (Vec<f64>, Vec<f64>),
}

/// The part of a band run that differs between optimizers. The loop calls,
/// for a band of `m` images (`m ≥ 3`): [`Step::restore`] where it resumes,
/// [`Step::evaluate`] on its initial band, [`Step::warm`]; then per iteration
/// [`Step::memory`] (where the observer keeps the state),
/// [`Step::energies`], [`Step::rearrange`], [`Step::forces`], and either the
/// end ([`Step::refine`], [`Step::finish`]), the climbing switch
/// ([`Step::settled`], [`Step::climbing_on`]) or [`Step::step`].
pub trait Step {
    /// The window of [`stop::decide`]'s stall test (`None`: no such test).
    const STALL_WINDOW: Option<usize>;

    /// Its memory, kept in the band's state (`BandState::memory`).
    fn memory(&self) -> Memory;

    /// Takes up the `memory` of a kept state; refused where it does not fit.
    fn restore(&mut self, memory: &Memory) -> Result<()>;

    /// Evaluates the movable images of `images`; false if one is outside the
    /// landscape's domain.
    fn evaluate(&mut self, images: &[Vec<f64>]) -> bool;

    /// Readies every thread of the pool for the iterations (their work arrays
    /// made now, not at the first image a thread takes).
    fn warm(&self, images: &[Vec<f64>]);

    /// The movable images' energies into `out`.
    fn energies(&self, out: &mut [f64]);

    /// Before the forces, with the climbing image `climber`: may rearrange the
    /// band's images (and evaluate them); true if it did, and the iteration
    /// then begins again.
    fn rearrange(&mut self, images: &mut Vec<Vec<f64>>, climber: Option<usize>) -> Result<bool>;

    /// The forces of `images` with `energies`, `climber` climbing, and what the
    /// stop rule needs of them.
    fn forces(
        &mut self,
        images: &[Vec<f64>],
        energies: &[f64],
        climber: Option<usize>,
    ) -> Assessment;

    /// The stop `stop` as the run reports it.
    fn refine(&self, stop: Stop, climber: Option<usize>) -> Stop {
        let _ = climber;
        stop
    }

    /// Whether the band has settled before its climbing image is on, its
    /// history `history` and its highest energy `highest` (the climbing image
    /// then switches on even above its threshold).
    fn settled(&self, history: &[HistoryRow], highest: f64) -> bool {
        let _ = (history, highest);
        false
    }

    /// The climbing image switches on.
    fn climbing_on(&mut self) {}

    /// Moves the band `images` at `iteration`, `climber` climbing.
    fn step(
        &mut self,
        images: &mut Vec<Vec<f64>>,
        climber: Option<usize>,
        iteration: usize,
    ) -> Result<()>;

    /// What the band ends with.
    fn finish(self) -> Ending;
}

/// The energies and gradients of the band's ends, and the step's first
/// evaluation of its movable images (then warmed); refused where any is
/// outside the landscape's domain.
fn first_evaluation<L: Landscape + ?Sized, S: Step>(
    landscape: &L,
    stepper: &mut S,
    images: &[Vec<f64>],
) -> Result<Vec<(f64, Vec<f64>)>> {
    let m = images.len();
    let ends =
        evaluate(landscape, &[images[0].clone(), images[m - 1].clone()]).ok_or_else(|| {
            NebError::Band("an endpoint of the band is outside the landscape's domain".into())
        })?;
    if !stepper.evaluate(images) {
        return Err(NebError::Band("an image of the initial band is outside the landscape's domain (try more images or another initial path)".into()));
    }
    stepper.warm(images);
    Ok(ends)
}

/// Relaxes the band `start` (endpoints first and last, held fixed, at least
/// one movable image) on `landscape` by the steps of `stepper`, followed (and
/// perhaps begun, kept and stopped) by `observer`.
pub fn drive<L: Landscape + ?Sized, S: Step>(
    landscape: &L,
    mut stepper: S,
    start: Vec<Vec<f64>>,
    settings: &NebSettings,
    observer: &mut dyn BandObserver,
) -> Result<Band> {
    let m = start.len();
    let resume = match checkpoint::resolve(observer.begin(), &start)? {
        Ok(resume) => resume,
        Err(done) => return Ok(done),
    };
    let (mut climbing_on, mut history, mut iteration) = (false, vec![], 0);
    let mut images = start;
    if let Some(state) = resume {
        stepper.restore(&state.memory)?;
        (images, climbing_on, history, iteration) = (
            state.images,
            state.climbing_on,
            state.history,
            state.iteration,
        );
    }
    let ends = first_evaluation(landscape, &mut stepper, &images)?;
    // the history grows by a row per iteration: room for every one the cap allows
    history.reserve(settings.max_iter.saturating_sub(iteration) + 2);
    let mut energies = vec![0.0; m];
    let (t0, before) = (Instant::now(), history.last().map_or(0.0, |r| r.seconds));
    loop {
        let state = || BandState {
            images: images.clone(),
            iteration,
            history: history.clone(),
            climbing_on,
            memory: stepper.memory(),
        };
        if observer.state(&state) == Flow::Stop {
            return Err(NebError::Stopped);
        }
        energies[0] = ends[0].0;
        energies[m - 1] = ends[1].0;
        stepper.energies(&mut energies[1..m - 1]);
        let highest = highest_movable(&energies);
        let climber = climbing_on.then_some(highest);
        if stepper.rearrange(&mut images, climber)? {
            continue;
        }
        let forces = stepper.forces(&images, &energies, climber);
        let row = HistoryRow {
            iteration,
            max_force: forces.max_perp.max(forces.climb_force),
            max_energy: energies[highest],
            seconds: before + t0.elapsed().as_secs_f64(),
        };
        history.push(row);
        observer.iteration(&row, climber);
        let stop = stop::decide(
            settings,
            &history,
            forces.converged,
            (iteration, forces.spacing),
            S::STALL_WINDOW,
        );
        if let Some(stop) = stop {
            let stop = stepper.refine(stop, climber);
            let ending = stepper.finish();
            let band = stopped_band(
                images,
                energies,
                [&ends[0].1, &ends[1].1],
                ending.gradients.into_iter(),
                ending.forces,
                climber,
                stop,
                (iteration, history),
            );
            observer.end(&band);
            return Ok(band);
        }
        if settings.climb
            && !climbing_on
            && (forces.max_perp <= settings.climb_threshold
                || stepper.settled(&history, energies[highest]))
        {
            // this iteration's forces again, with the climbing image on
            climbing_on = true;
            stepper.climbing_on();
            history.pop();
            continue;
        }
        stepper.step(&mut images, climber, iteration)?;
        iteration += 1;
    }
}
