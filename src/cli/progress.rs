//! Progress display as an argmin observer: a spinner with the iteration, the
//! energy and (where the solver reports it) the gradient norm.

use argmin::core::observers::Observe;
use argmin::core::{Error, State, KV};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::time::Duration;

/// An `indicatif` spinner that follows a minimization. It draws only on a terminal.
pub struct Spinner {
    bar: ProgressBar,
}

impl Spinner {
    /// A spinner labelled `label`.
    pub fn new(label: &str) -> Self {
        Self::with_bar(ProgressBar::new_spinner(), label)
    }

    /// A spinner labelled `label` among the lines of `group`, for
    /// minimizations that run at the same time.
    pub fn in_group(group: &MultiProgress, label: &str) -> Self {
        Self::with_bar(group.add(ProgressBar::new_spinner()), label)
    }

    /// Removes the spinner.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }

    fn with_bar(bar: ProgressBar, label: &str) -> Self {
        bar.set_style(
            ProgressStyle::with_template("{spinner} {prefix} [{elapsed}] {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.set_prefix(label.to_string());
        bar.enable_steady_tick(Duration::from_millis(120));
        Spinner { bar }
    }
}

impl<I: State<Float = f64>> Observe<I> for Spinner {
    fn observe_iter(&mut self, state: &I, kv: &KV) -> Result<(), Error> {
        // a test's pause in a relaxation (nothing unless asked)
        crate::control::testhook::reached("relaxation");
        let g = kv
            .get("gradient_norm")
            .and_then(|v| v.get_float())
            .map(|g| format!("  |grad| {g:.3e}"))
            .unwrap_or_default();
        self.bar.set_message(format!(
            "iteration {}  energy {:.12e}{g}",
            state.get_iter(),
            state.get_cost()
        ));
        Ok(())
    }

    fn observe_final(&mut self, _state: &I) -> Result<(), Error> {
        self.bar.finish_and_clear();
        Ok(())
    }
}

/// An `indicatif` bar for a band run: iteration out of the cap, largest force and
/// highest energy. It draws only on a terminal.
pub struct BandProgress {
    bar: ProgressBar,
}

impl BandProgress {
    /// A bar for at most `max_iter` iterations.
    pub fn new(label: &str, max_iter: usize) -> Self {
        let bar = ProgressBar::new(max_iter as u64);
        bar.set_style(
            ProgressStyle::with_template("{prefix} [{elapsed}] {bar:30} {pos}/{len} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_prefix(label.to_string());
        BandProgress { bar }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Drop for BandProgress {
    /// A bar dropped without [`BandProgress::finish`] (one held as a boxed
    /// observer) is removed too.
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}

impl crate::numerics::neb::BandObserver for BandProgress {
    fn iteration(&mut self, row: &crate::numerics::neb::HistoryRow, climbing: Option<usize>) {
        self.bar.set_position(row.iteration as u64);
        let ci = climbing
            .map(|c| format!("  climbing image {c}"))
            .unwrap_or_default();
        self.bar.set_message(format!(
            "max force {:.3e}  highest energy {:.10}{ci}",
            row.max_force, row.max_energy
        ));
    }
}

impl crate::numerics::continuation::ContinuationObserver for Spinner {
    fn point(&mut self, p: &crate::numerics::continuation::Point) {
        self.bar.set_message(format!(
            "parameter {:.10}  energy {:.10e}  unstable directions {}",
            p.lambda, p.energy, p.unstable
        ));
    }
}

/// Prints one finished refinement level on stderr (`what` names its kind).
pub fn show_level(what: &str, l: &crate::jobs::adapt::AdaptLevel) {
    eprintln!(
        "adapt: {what}n = {}, energy {:.10}, estimated relative error {:.2e} ({:.1} s)",
        l.n, l.energy, l.estimate, l.seconds
    )
}
