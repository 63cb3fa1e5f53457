//! The `pellicle` command line: parses it ([`pellicle::cli::line`]) and runs
//! the command.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

use clap::Parser;
use pellicle::cli::line::{self, Cli};
use pellicle::error::Exit;
use std::process::ExitCode;

fn main() -> ExitCode {
    pellicle::cli::panic::install();
    let cli = Cli::parse();
    // The command runs on a thread of the pool, so that its parallel parts
    // start there and a parallel call with one task (a band of one movable
    // image) runs inline instead of waking a worker and waiting for it.
    let result = rayon::scope(|_| line::run(cli));
    result
        .unwrap_or_else(|e| {
            eprintln!("error: {e}");
            Exit::Failed
        })
        .into()
}
