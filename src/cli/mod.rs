//! What the command line shows: text summaries ([`report`]) and progress bars
//! ([`progress`]), observers of the solvers; the `neb` and `continue` jobs'
//! checkpoints ([`checkpoints`]), kept by observers of their bands and
//! branches; and what a panic shows ([`panic`]).

pub mod checkpoints;
pub mod panic;
pub mod progress;
pub mod report;
