//! Parameter sweeps: a sweep file's points ([`plan`]), each run as a process of
//! this program in a share of the sweep and resumable from the files it leaves
//! ([`run`]), and the rows of the summary of all points ([`run::rows`]; its
//! file is [`crate::files::sweepfile`]).

pub mod plan;
pub mod run;
