//! What the command line shows: text summaries ([`report`]) and progress bars
//! ([`progress`]), observers of the solvers; the `neb` and `continue` jobs'
//! checkpoints ([`checkpoints`]), kept by observers of their bands and
//! branches; what a panic shows ([`panic`]); and the pauses the tests
//! sequence on ([`testhook`]: only with its environment variables set).

pub mod checkpoints;
pub mod panic;
pub mod progress;
pub mod report;
pub mod testhook;
