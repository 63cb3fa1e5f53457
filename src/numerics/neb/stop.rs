//! Why a band run stops, in one vocabulary for every band optimizer.

use super::band::{HistoryRow, NebSettings};
use std::fmt;

/// The band stops as stalled when its largest force has not fallen below 0.9 × its
/// least value before the last `STALL_WINDOW` iterations.
pub const STALL_WINDOW: usize = 200;

/// Why a band run stopped (its `Display` is the message).
#[derive(Clone, Debug, PartialEq)]
pub enum Stop {
    /// The largest perpendicular force, and the climbing image's force, are at most
    /// the tolerance.
    Converged,
    /// Converged, with `images` images whose force is above the tolerance but
    /// within [`crate::numerics::minimize::FLOOR_FACTOR`] × their rounding floor (the
    /// largest such bound `floor`).
    AtFloor { images: usize, floor: f64 },
    /// The iteration cap was reached with largest force `force` above `tol`;
    /// `falling` as [`falling`] says, `spacing` the ratio of the largest to the
    /// smallest neighbour distance (reported when above 1.5).
    IterationCap {
        cap: usize,
        force: f64,
        tol: f64,
        spacing: f64,
        falling: bool,
    },
    /// The largest force has not fallen below 0.9 × its least earlier value over
    /// the last `iterations` iterations.
    Stalled {
        iterations: usize,
        force: f64,
        tol: f64,
        spacing: f64,
    },
}

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let uneven = |s: f64| {
            if s > 1.5 {
                format!(
                    "; the images are unevenly spaced (largest/smallest neighbour distance {s:.2})"
                )
            } else {
                String::new()
            }
        };
        match self {
            Stop::Converged => write!(f, "converged"),
            Stop::AtFloor { images, floor } => write!(
                f,
                "converged, {images} image(s) at the rounding floor of their gradient (force within {floor:.1e}, 100 × eps·|H||x|)"
            ),
            Stop::IterationCap {
                cap,
                force,
                tol,
                spacing,
                falling,
            } => write!(
                f,
                "iteration cap {cap} reached with largest force {force:.3e} > {tol:.1e}: {}{}",
                if *falling {
                    "the largest force was still falling (more iterations may converge)"
                } else {
                    "the band stalled"
                },
                uneven(*spacing)
            ),
            Stop::Stalled { iterations, force, tol, spacing } => write!(
                f,
                "the band stalled: its largest force ({force:.3e} > {tol:.1e}) has not fallen below 0.9 × its least value over the last {iterations} iterations{}",
                uneven(*spacing)
            ),
        }
    }
}

/// The least largest force of `rows`.
pub fn least_force(rows: &[HistoryRow]) -> f64 {
    rows.iter()
        .map(|r| r.max_force)
        .fold(f64::INFINITY, f64::min)
}

/// Whether the largest force was still falling over `history`: its least value over
/// the second half of the run below half its least value over the first half.
pub fn falling(history: &[HistoryRow]) -> bool {
    let half = history.len() / 2;
    least_force(&history[half..]) < 0.5 * least_force(&history[..half])
}

/// Whether (and why) a band stops after `history` at `iteration`: converged, at the
/// iteration cap, or (with a `stall_window`) stalled: its largest force has not
/// fallen below 0.9 × its least earlier value over the last `stall_window`
/// iterations. `spacing` is the ratio of its largest to its smallest neighbour
/// distance. The Newton band uses [`STALL_WINDOW`]; the force-following optimizers
/// none (L-BFGS on Müller–Brown plateaus for longer, then converges).
pub fn decide(
    settings: &NebSettings,
    history: &[HistoryRow],
    converged: bool,
    (iteration, spacing): (usize, f64),
    stall_window: Option<usize>,
) -> Option<Stop> {
    let force = history[history.len() - 1].max_force;
    let stalled = stall_window.filter(|&window| {
        history.len() > window && {
            let split = history.len() - window;
            least_force(&history[split..]) >= 0.9 * least_force(&history[..split])
        }
    });
    if converged {
        Some(Stop::Converged)
    } else if iteration >= settings.max_iter {
        Some(Stop::IterationCap {
            cap: settings.max_iter,
            force,
            tol: settings.force_tol,
            spacing,
            falling: falling(history),
        })
    } else if let Some(window) = stalled {
        Some(Stop::Stalled {
            iterations: window,
            force,
            tol: settings.force_tol,
            spacing,
        })
    } else {
        None
    }
}
