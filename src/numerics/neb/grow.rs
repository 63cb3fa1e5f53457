//! A band grown from one movable image: the straight band between two minima of a
//! stiff landscape passes through states far up its walls, and a full band
//! relaxed from there can settle with its images in different valleys (a band
//! that doubles back on itself). A band of one movable image finds its valley;
//! each later stage puts new images halfway along the longest segments of a band
//! already near its path, on the cubic through the neighbouring images (a
//! straight midpoint leaves a curved stiff valley by the square of the spacing,
//! at energies of 1e5 at K = 1e8, which then take hundreds of iterations to
//! relax).
//!
//! Stages: 1, 3, 7, 15 … movable images (each segment halved), the last stage
//! stopping at the requested count (the longest segments halved). Every stage but
//! the last relaxes without climbing until its largest perpendicular force is
//! below `climb_threshold`, at most [`STAGE_ITER`] iterations; the last runs with
//! the given settings and whatever the earlier stages left of `max_iter`. The
//! iterations and the history are those of all stages together.

use super::precondition::Preconditioning;
use super::stop::{falling, Stop};
use super::Result;
use super::{distances, spacing_ratio, Band, BandObserver, HistoryRow, NebSettings};
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;

/// Iteration cap of each stage but the last.
pub const STAGE_ITER: usize = 50;

/// The band `band` with `count` more images: the `midpoint`s of its `count`
/// longest segments (in `metric`; at most one per segment, ties to the earlier
/// segment).
pub fn insert_midpoints(metric: &dyn Metric, band: &[Vec<f64>], count: usize) -> Vec<Vec<f64>> {
    let dist = distances(metric, band);
    let mut order: Vec<usize> = (0..dist.len()).collect();
    order.sort_by(|&a, &b| dist[b].total_cmp(&dist[a]).then(a.cmp(&b)));
    let mut split = vec![false; dist.len()];
    order.iter().take(count).for_each(|&k| split[k] = true);
    let mut out = vec![band[0].clone()];
    for (k, w) in band.windows(2).enumerate() {
        if split[k] {
            out.push(midpoint(band, k));
        }
        out.push(w[1].clone());
    }
    out
}

/// The point halfway between `band[k]` and `band[k + 1]` on the interpolating
/// polynomial through them and their outer neighbours (cubic, uniform parameter:
/// `(−x₋ + 9x₀ + 9x₁ − x₂)/16`; quadratic at an end of the band, straight for a
/// band of two). Where the path bends, as along the curved floor of a stiff valley,
/// it lies off the path by the fourth power of the spacing, the straight midpoint
/// by its square.
fn midpoint(band: &[Vec<f64>], k: usize) -> Vec<f64> {
    let m = band.len();
    if m == 2 {
        return band[k]
            .iter()
            .zip(&band[k + 1])
            .map(|(a, b)| 0.5 * (a + b))
            .collect();
    }
    let weights: Vec<(usize, f64)> = if k >= 1 && k + 2 < m {
        vec![
            (k - 1, -1.0 / 16.0),
            (k, 9.0 / 16.0),
            (k + 1, 9.0 / 16.0),
            (k + 2, -1.0 / 16.0),
        ]
    } else if k == 0 {
        vec![(0, 3.0 / 8.0), (1, 6.0 / 8.0), (2, -1.0 / 8.0)]
    } else {
        vec![(k - 1, -1.0 / 8.0), (k, 6.0 / 8.0), (k + 1, 3.0 / 8.0)]
    };
    let mut x = vec![0.0; band[0].len()];
    for (i, w) in weights {
        x.iter_mut().zip(&band[i]).for_each(|(a, b)| *a += w * b);
    }
    x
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

    fn begin(&mut self) -> super::Begin {
        self.inner.begin()
    }

    fn state(&mut self, state: &dyn Fn() -> super::BandState) -> super::Flow {
        self.inner.state(state)
    }

    fn end(&mut self, band: &Band) {
        self.inner.end(band)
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
    use crate::numerics::metric::Euclidean;

    #[test]
    fn midpoints_go_into_the_longest_segments() {
        // segments of lengths 1, 3, 2 along a line
        let band: Vec<Vec<f64>> = [0.0, 1.0, 4.0, 6.0].iter().map(|&x| vec![x]).collect();
        let two = insert_midpoints(&Euclidean, &band, 2);
        assert_eq!(two.len(), 6);
        // the new points sit inside the second and third segments
        assert!(two[2][0] > 1.0 && two[2][0] < 4.0 && two[4][0] > 4.0 && two[4][0] < 6.0);
        assert_eq!((&two[1], &two[3], &two[5]), (&band[1], &band[2], &band[3]));
        assert_eq!(insert_midpoints(&Euclidean, &band, 3).len(), 7);
        assert_eq!(insert_midpoints(&Euclidean, &band, 0), band);
    }

    #[test]
    fn midpoints_lie_on_the_interpolating_polynomial() {
        // a cubic curve at a uniform parameter: interior midpoints are exact
        let cubic = |t: f64| vec![t, t * t - 2.0 * t, 0.5 * t * t * t];
        let band: Vec<Vec<f64>> = (0..5).map(|i| cubic(i as f64)).collect();
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        for k in 1..3 {
            assert!(close(&midpoint(&band, k), &cubic(k as f64 + 0.5)), "{k}");
        }
        // at the ends the quadratic through three points: exact on a parabola
        let parabola = |t: f64| vec![t, 3.0 * t * t - t];
        let band: Vec<Vec<f64>> = (0..4).map(|i| parabola(i as f64)).collect();
        assert!(close(&midpoint(&band, 0), &parabola(0.5)));
        assert!(close(&midpoint(&band, 2), &parabola(2.5)));
        // a band of two: the straight midpoint
        let two = vec![vec![0.0, 2.0], vec![1.0, 4.0]];
        assert!(close(&midpoint(&two, 0), &[0.5, 3.0]));
    }
}
