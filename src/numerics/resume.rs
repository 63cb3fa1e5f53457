//! How a run that can be resumed (a band, a branch) begins and whether it goes
//! on: its observer may give it back finished ([`Begin::Done`]), start it from a
//! state an earlier run kept ([`Begin::Resume`]), or let it start afresh; at the
//! top of every iteration it may stop it ([`Flow::Stop`]), keeping its state.

/// How a run begins: `S` its state at the top of an iteration, `D` what it
/// returns when done.
pub enum Begin<S, D> {
    /// From its start.
    Fresh,
    /// From a state taken by an earlier run of the same job.
    Resume(S),
    /// Not at all: it finished in an earlier run of the job with this result.
    Done(D),
}

/// Whether a run goes on after the top of an iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    Go,
    /// Stop now (the observer has kept the state): the run returns its
    /// error's `Stopped` variant, whose message is [`STOPPED`].
    Stop,
}

/// The message of a run stopped by its observer.
pub const STOPPED: &str = "stopped by its observer (its state was kept to resume it)";
