//! How a job runs beyond what it computes: the checkpoints of the `neb` and
//! `continue` jobs, kept by observers of their bands and branches, and the
//! signals (SIGTERM, SIGINT) that stop them with their state written
//! ([`checkpoints`]); and the pauses the tests sequence on ([`testhook`]:
//! only with its environment variables set). Above `files` (it writes
//! checkpoint files), below `cli`.

pub mod checkpoints;
pub mod testhook;
