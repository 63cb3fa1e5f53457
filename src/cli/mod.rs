//! What the command line shows: text summaries ([`report`]) and progress bars
//! ([`progress`]), observers of the solvers.

pub mod progress;
pub mod report;
