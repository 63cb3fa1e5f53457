//! A band grown from one movable image: the straight band between two minima of a
//! stiff landscape passes through states far up its walls, and a full band
//! relaxed from there can settle with its images in different valleys (a band
//! that doubles back on itself). A band of one movable image finds its valley;
//! each later stage puts new images at the midpoints of the longest segments of
//! a band already near its path, where the straight segments are short.
//!
//! Stages: 1, 3, 7, 15 … movable images (each segment halved), the last stage
//! stopping at the requested count (the longest segments halved). Every stage but
//! the last relaxes without climbing until its largest perpendicular force is
//! below `climb_threshold`, at most [`STAGE_ITER`] iterations; the last runs with
//! the given settings and whatever the earlier stages left of `max_iter`. The
//! iterations and the history are those of all stages together.

use super::forces::axpy;
use super::precondition::Preconditioning;
use super::stop::{falling, Stop};
use super::{distances, spacing_ratio, Band, BandObserver, HistoryRow, NebSettings};
use crate::error::Result;
use crate::landscape::Landscape;
use crate::metric::Metric;

/// Iteration cap of each stage but the last.
pub const STAGE_ITER: usize = 50;

/// The band `band` with `count` more images: the midpoints of its `count` longest
/// segments (in `metric`; at most one per segment, ties to the earlier segment).
pub fn insert_midpoints(metric: &dyn Metric, band: &[Vec<f64>], count: usize) -> Vec<Vec<f64>> {
    let dist = distances(metric, band);
    let mut order: Vec<usize> = (0..dist.len()).collect();
    order.sort_by(|&a, &b| dist[b].total_cmp(&dist[a]).then(a.cmp(&b)));
    let mut split = vec![false; dist.len()];
    order.iter().take(count).for_each(|&k| split[k] = true);
    let mut out = vec![band[0].clone()];
    for (k, w) in band.windows(2).enumerate() {
        if split[k] {
            out.push(axpy(&w[0], 0.5, &axpy(&w[1], -1.0, &w[0])));
        }
        out.push(w[1].clone());
    }
    out
}

/// Passes a stage's rows on with the iterations and seconds of the earlier stages
/// added.
struct Offset<'a> {
    inner: &'a mut dyn BandObserver,
    iterations: usize,
    seconds: f64,
}

impl BandObserver for Offset<'_> {
    fn iteration(&mut self, row: &HistoryRow, climbing: Option<usize>) {
        let row = HistoryRow {
            iteration: row.iteration + self.iterations,
            seconds: row.seconds + self.seconds,
            ..*row
        };
        self.inner.iteration(&row, climbing);
    }
}

/// Relaxes a band of `images` movable images grown from `start` (endpoints and
/// one movable image) by the stages of the module's documentation, each run by
/// [`super::run`] with `preconditioning`.
pub fn run<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    preconditioning: Preconditioning,
    start: Vec<Vec<f64>>,
    images: usize,
    settings: &NebSettings,
    observer: &mut dyn BandObserver,
) -> Result<Band> {
    let total = images + 2;
    let mut band = start;
    let mut history: Vec<HistoryRow> = vec![];
    let mut iterations = 0;
    while band.len() < total {
        let mut stage = *settings;
        stage.climb = false;
        stage.force_tol = settings.climb_threshold.max(settings.force_tol);
        stage.max_iter = STAGE_ITER.min(settings.max_iter - iterations);
        let relaxed = run_stage(
            landscape,
            metric,
            preconditioning,
            band,
            &stage,
            observer,
            (&mut history, &mut iterations),
        )?;
        band = insert_midpoints(
            metric,
            &relaxed.images,
            (relaxed.images.len() - 1).min(total - relaxed.images.len()),
        );
    }
    let mut last = *settings;
    last.max_iter = settings.max_iter - iterations;
    let mut relaxed = run_stage(
        landscape,
        metric,
        preconditioning,
        band,
        &last,
        observer,
        (&mut history, &mut iterations),
    )?;
    if !relaxed.converged && iterations >= settings.max_iter {
        // the cap is the whole band's, and so is the trend of its force
        relaxed.reason = Stop::IterationCap {
            cap: settings.max_iter,
            force: history.last().map_or(0.0, |r| r.max_force),
            tol: settings.force_tol,
            spacing: spacing_ratio(&distances(metric, &relaxed.images)),
            falling: falling(&history),
        }
        .to_string();
    }
    Ok(relaxed)
}

/// One stage: the band `band` relaxed with `settings`, its rows appended to
/// `history` after the `iterations` of the earlier stages (both updated); the
/// returned band holds the iterations and history of all stages so far.
fn run_stage<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    preconditioning: Preconditioning,
    band: Vec<Vec<f64>>,
    settings: &NebSettings,
    observer: &mut dyn BandObserver,
    (history, iterations): (&mut Vec<HistoryRow>, &mut usize),
) -> Result<Band> {
    let seconds = history.last().map_or(0.0, |r| r.seconds);
    let mut offset = Offset {
        inner: observer,
        iterations: *iterations,
        seconds,
    };
    let mut relaxed = super::run(
        landscape,
        metric,
        preconditioning,
        band,
        settings,
        &mut offset,
    )?;
    history.extend(relaxed.history.iter().map(|r| HistoryRow {
        iteration: r.iteration + *iterations,
        seconds: r.seconds + seconds,
        ..*r
    }));
    *iterations += relaxed.iterations;
    relaxed.iterations = *iterations;
    relaxed.history = history.clone();
    Ok(relaxed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metric::Euclidean;

    #[test]
    fn midpoints_go_into_the_longest_segments() {
        // segments of lengths 1, 3, 2 along a line
        let band: Vec<Vec<f64>> = [0.0, 1.0, 4.0, 6.0].iter().map(|&x| vec![x]).collect();
        let two = insert_midpoints(&Euclidean, &band, 2);
        let xs: Vec<f64> = two.iter().map(|p| p[0]).collect();
        assert_eq!(xs, vec![0.0, 1.0, 2.5, 4.0, 5.0, 6.0]);
        let all = insert_midpoints(&Euclidean, &band, 3);
        assert_eq!(all.len(), 7);
        assert_eq!(all[1][0], 0.5);
        assert_eq!(insert_midpoints(&Euclidean, &band, 0), band);
    }
}
