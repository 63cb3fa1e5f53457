//! `pellicle inspect`: what a path file holds, as a barrier table and a text
//! profile.

use crate::cli::report;
use crate::error::{Exit, Result};
use std::io::Write;
use std::path::PathBuf;

/// What `inspect` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct Args {
    /// Path file written by `pellicle neb`.
    pub path: PathBuf,
}

/// `inspect`: the barrier table and a text profile of a path file.
pub fn run(args: Args) -> Result<Exit> {
    let _ = write!(std::io::stdout(), "{}", report::inspect(&args.path)?);
    Ok(Exit::Done)
}
