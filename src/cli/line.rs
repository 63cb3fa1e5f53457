//! The command line: the program's commands with their help ([`Cli`], each
//! command's arguments defined in its own module), and the dispatch of a
//! parsed line to the command's body ([`run`]).

use crate::cli::argv::Global;
use crate::cli::{branch, compare, converge, inspect, minima, neb, relax, sweep};
use crate::error::{Error, Exit, Result};

/// `pellicle`: its global options and one command.
#[derive(clap::Parser, Debug, PartialEq)]
#[command(
    name = "pellicle",
    version,
    about = "Stable shapes of euglenid pellicles from the B-spline elastic energy"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    #[command(flatten)]
    pub global: Global,
}

/// The commands.
#[derive(clap::Subcommand, Debug, PartialEq)]
pub enum Command {
    /// Relax one shape of SCENE and write it to an HDF5 shape file.
    ///
    /// Exit status: 0 a minimum; 2 not converged (the file is written, marked so);
    /// 3 converged to a critical point that is not a minimum, or (with
    /// discretization.n_u) a state the rule or the mesh around the cell does not
    /// resolve (written, marked so); 1 bad input or a failure (nothing written).
    Relax(relax::Args),
    /// Follow the branch of critical points through a shape of SCENE as one
    /// numeric scene key varies, with its folds and branch points, and the
    /// branches that leave the branch points; write them to a branch file.
    ///
    /// Exit status: 0 the first branch reached --to; 2 it stopped before (the file
    /// is written); 4 stopped by SIGTERM or SIGINT with a checkpoint written
    /// (continue with --resume); 1 bad input or a failure (nothing written).
    Continue(branch::Args),
    /// Find the distinct minima of SCENE (guess scans, the minima's mirror and
    /// flip images, minima carried from even moduli, deflation, and the minima
    /// beside the saddles of bands), group them up to the scene's symmetries,
    /// and run a band between each and its nearest neighbours; write the
    /// transition network and its disconnectivity tree to a network file.
    ///
    /// Exit status: 0 done; 1 bad input or a failure (nothing written).
    Minima(minima::Args),
    /// Run a parameter sweep: every point of SWEEP.toml (a base scene, axes over
    /// numeric scene keys, a job) as its own process, skipping the points already
    /// done, then write the sweep's summary.
    ///
    /// Inside a Slurm array job the share is the task's (SLURM_ARRAY_TASK_ID).
    /// On SIGTERM or SIGINT no further point starts, the running ones are
    /// killed (they stay missing) and the summary is written. Exit status: 0
    /// every point of the share is done; 2 some failed (recorded in the
    /// summary; the others ran); 4 stopped by a signal (resubmit to finish);
    /// 1 bad input.
    Sweep(sweep::Args),
    /// Relax the two endpoints a scene names and the band between them (NEB).
    ///
    /// With --from/--to the endpoints are two saved shapes (of SCENE, or of the scene
    /// stored in the first file). Exit status: 0 converged to a first-order saddle;
    /// 2 not converged (the file is written, marked so); 3 converged but the highest
    /// image is not a first-order saddle, or (with discretization.n_u) an image is
    /// not resolved by the rule or the mesh around the cell (written); 4 stopped by SIGTERM or
    /// SIGINT with a checkpoint written (continue with --resume); 1 bad input
    /// or a failure.
    Neb(neb::Args),
    /// Print the barrier table and a text profile of a path file.
    Inspect(inspect::Args),
    /// Refine one knob at a time and report error against run time.
    ///
    /// Knobs: n (coefficients), p (degree), q (Gauss points), tol (the gradient or
    /// force tolerance), images (neb). Prints a markdown table and writes the same
    /// as CSV (and HDF5) beside OUTPUT.
    Converge(converge::Args),
    /// Compare the full model with stiff stretching against the reduced model.
    ///
    /// SCENE is a reduced scene with γ fixed at both ends; for each K the full
    /// family-d scene with R_base = R0√(1+γ₀²), R_top = R0√(1+γ_L²) and
    /// K_rod = K_con = K is relaxed from the reduced minimum. Prints a table.
    Compare(compare::Args),
}

/// Runs the command of `cli` under its global options.
pub fn run(cli: Cli) -> Result<Exit> {
    let hours = cli.global.max_hours;
    if !(hours > 0.0 && hours.is_finite()) {
        return Err(Error::Argument(format!(
            "--max-hours: must be a finite number of hours > 0 (got {hours})"
        )));
    }
    crate::scene::resources::set_max_hours(hours);
    match cli.command {
        Command::Relax(a) => relax::run(a),
        Command::Continue(a) => branch::run(a),
        Command::Minima(a) => minima::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Neb(a) => neb::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Converge(a) => converge::run(a),
        Command::Compare(a) => compare::run(a),
    }
}
