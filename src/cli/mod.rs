//! What the command line shows: text summaries ([`report`]) and progress bars
//! ([`progress`]), observers of the solvers; and the `neb` job's checkpoints
//! ([`checkpoints`]), kept by an observer of its bands.

pub mod checkpoints;
pub mod progress;
pub mod report;
