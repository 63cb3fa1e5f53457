//! The `pellicle` command line.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

use clap::{Parser, Subcommand};
use pellicle::cli;
use pellicle::error::{Exit, Result};
use pellicle::scene::resources;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "pellicle",
    version,
    about = "Stable shapes of euglenid pellicles from the B-spline elastic energy"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Refuse a job whose typical run time is estimated above HOURS (the
    /// estimate counts the mesh, the images and the samples; see the README's
    /// "Hostile input and faults").
    #[arg(
        long,
        global = true,
        value_name = "HOURS",
        default_value_t = 24.0,
        allow_hyphen_values = true
    )]
    max_hours: f64,
}

#[derive(Subcommand)]
enum Command {
    /// Relax one shape of SCENE and write it to an HDF5 shape file.
    ///
    /// Exit status: 0 a minimum; 2 not converged (the file is written, marked so);
    /// 3 converged to a critical point that is not a minimum (written, marked so);
    /// 1 bad input or a failure (nothing written).
    Relax {
        /// Scene file (TOML), e.g. configs/default.toml.
        scene: PathBuf,
        /// Initial guess: cylinder, compressed, twist:AMPLITUDE, bulge:AMPLITUDE or FILE.h5.
        #[arg(long, default_value = "compressed", allow_hyphen_values = true)]
        guess: String,
        /// Output file (default: the scene's `output.path`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Refine the knots until the estimated relative energy error is at most
        /// TOL (each level against its bisection); the file stores the adapted
        /// knots in its scene. Exit status 2 if the cap --max-n stops it first.
        #[arg(long, value_name = "TOL", allow_hyphen_values = true)]
        adapt: Option<f64>,
        /// With --adapt: the most coefficients per field a level may have.
        #[arg(long, default_value_t = 4096, requires = "adapt")]
        max_n: usize,
        /// Skip the discretization error estimate (a second relaxation with every
        /// knot span bisected, from the minimum carried over).
        #[arg(long, conflicts_with = "adapt")]
        no_estimate: bool,
    },
    /// Follow the branch of critical points through a shape of SCENE as one
    /// numeric scene key varies, with its folds and branch points, and the
    /// branches that leave the branch points; write them to a branch file.
    ///
    /// Exit status: 0 the first branch reached --to; 2 it stopped before (the file
    /// is written); 4 stopped by SIGTERM or SIGINT with a checkpoint written
    /// (continue with --resume); 1 bad input or a failure (nothing written).
    Continue {
        /// Scene file (TOML), e.g. configs/default.toml.
        #[arg(required_unless_present = "resume")]
        scene: Option<PathBuf>,
        /// The dotted scene key that varies, e.g. boundary.delta, moduli.T,
        /// spontaneous.tau (a number of [geometry], [moduli], [spontaneous] or [boundary]).
        #[arg(long, required_unless_present = "resume")]
        param: Option<String>,
        /// Its last value.
        #[arg(long, allow_hyphen_values = true, required_unless_present = "resume")]
        to: Option<f64>,
        /// Its first value (default: the scene's).
        #[arg(long, allow_hyphen_values = true)]
        from: Option<f64>,
        /// The start shape at the first value, relaxed as by `relax --guess`:
        /// cylinder, compressed, twist:A, bulge:A or FILE.h5.
        #[arg(long, default_value = "compressed", allow_hyphen_values = true)]
        guess: String,
        /// Output branch file (default: the scene's output.path with `-branch` before `.h5`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// The first arclength step (the coefficients' L2 norm and fractions of
        /// the range |to - from| together; default 0.02).
        #[arg(long)]
        step: Option<f64>,
        /// The largest arclength step (default 0.1).
        #[arg(long)]
        max_step: Option<f64>,
        /// Points per branch at most (default 2000).
        #[arg(long)]
        max_points: Option<usize>,
        /// Do not follow the branches that leave the branch points.
        #[arg(long)]
        no_switch: bool,
        /// Follow the branches of every branch point, not only of those where a
        /// minimum loses stability.
        #[arg(long, conflicts_with = "no_switch")]
        switch_all: bool,
        /// Bands (NEB runs) per snap-through for its barrier against the
        /// parameter, at the stable points before the fold (0: none).
        #[arg(long, default_value_t = 8)]
        barriers: usize,
        /// Checkpoint file (default: OUTPUT's stem + `.checkpoint.h5` beside it),
        /// written on SIGTERM/SIGINT and as the scene's `[checkpoint]` asks;
        /// removed when the job has written its branch file.
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Continue the job stopped in this checkpoint file (its scene, arguments
        /// and output are the checkpoint's).
        #[arg(long, value_name = "CHECKPOINT", conflicts_with_all = ["scene", "param", "to", "from", "guess", "output", "step", "max_step", "max_points", "no_switch", "switch_all", "checkpoint"])]
        resume: Option<PathBuf>,
    },
    /// Find the distinct minima of SCENE (guess scans, the minima's mirror and
    /// flip images, minima carried from even moduli, deflation, and the minima
    /// beside the saddles of bands), group them up to the scene's symmetries,
    /// and run a band between each and its nearest neighbours; write the
    /// transition network and its disconnectivity tree to a network file.
    ///
    /// Exit status: 0 done; 1 bad input or a failure (nothing written).
    Minima {
        /// Scene file (TOML), e.g. configs/default.toml.
        scene: PathBuf,
        /// Output network file (default: the scene's output.path with `-minima` before `.h5`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Comma-separated start guesses (as for relax --guess); NAME:A..B/STEP is a family (twist:-8..8/0.1).
        #[arg(long, default_value = pellicle::jobs::minima::DEFAULT_GUESSES, allow_hyphen_values = true)]
        guesses: String,
        /// Bands from each minimum to this many nearest others (and to its symmetric twins; 0: no bands).
        #[arg(long, default_value_t = 2)]
        neighbours: usize,
        /// Rounds of deflated Newton at most.
        #[arg(long, default_value_t = 8)]
        rounds: usize,
        /// The deflation stops after this many rounds in a row found nothing new.
        #[arg(long, default_value_t = 2)]
        quiet: usize,
    },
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
    Sweep {
        /// Sweep file (TOML).
        sweep: PathBuf,
        /// Points run at once on this machine.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Run only the I-th of N shares (points with index % N == I; 0-based).
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Only list what is done, missing and failed.
        #[arg(long, conflicts_with_all = ["merge", "shard"])]
        status: bool,
        /// Only write the summary from the points done so far.
        #[arg(long, conflicts_with = "shard")]
        merge: bool,
    },
    /// Relax the two endpoints a scene names and the band between them (NEB).
    ///
    /// With --from/--to the endpoints are two saved shapes (of SCENE, or of the scene
    /// stored in the first file). Exit status: 0 converged to a first-order saddle;
    /// 2 not converged (the file is written, marked so); 3 converged but the highest
    /// image is not a first-order saddle (written); 4 stopped by SIGTERM or
    /// SIGINT with a checkpoint written (continue with --resume); 1 bad input
    /// or a failure.
    Neb {
        /// Scene file (TOML), e.g. configs/default.toml.
        scene: Option<PathBuf>,
        /// Start from this saved shape (with --to).
        #[arg(long, requires = "to")]
        from: Option<PathBuf>,
        /// End at this saved shape (with --from).
        #[arg(long, requires = "from")]
        to: Option<PathBuf>,
        /// Start from the band of this path file (its ends are relaxed again).
        #[arg(long, conflicts_with_all = ["from", "to"])]
        initial: Option<PathBuf>,
        /// Run the lowest path between the endpoints through this network file
        /// (written by `pellicle minima` of the same scene): the chain of its
        /// bands whose highest saddle is lowest.
        #[arg(long, value_name = "NETWORK", conflicts_with = "initial")]
        network: Option<PathBuf>,
        /// Output path file (default: the scene's `output.path`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Adapt the knots of both endpoints (as `relax --adapt TOL`) and run the
        /// band on the union of their knots (stored in the path file's scene).
        #[arg(long, value_name = "TOL", allow_hyphen_values = true, conflicts_with_all = ["from", "to", "initial", "network"])]
        adapt: Option<f64>,
        /// With --adapt: the most coefficients per field a level may have.
        #[arg(long, default_value_t = 4096, requires = "adapt")]
        max_n: usize,
        /// Skip the barrier's discretization error estimate (the saddle and the
        /// start refined again with every knot span bisected).
        #[arg(long)]
        no_estimate: bool,
        /// Checkpoint file (default: OUTPUT's stem + `.checkpoint.h5` beside it),
        /// written on SIGTERM/SIGINT and as the scene's `neb.checkpoint_every` /
        /// `neb.checkpoint_seconds` ask; removed when the job has written its path
        /// file.
        #[arg(long, conflicts_with = "adapt")]
        checkpoint: Option<PathBuf>,
        /// Continue the job stopped in this checkpoint file (its scene, arguments
        /// and output are the checkpoint's).
        #[arg(long, value_name = "CHECKPOINT", conflicts_with_all = ["scene", "from", "to", "initial", "network", "output", "adapt", "no_estimate", "checkpoint"])]
        resume: Option<PathBuf>,
    },
    /// Print the barrier table and a text profile of a path file.
    Inspect {
        /// Path file written by `pellicle neb`.
        path: PathBuf,
    },
    /// Refine one knob at a time and report error against run time.
    ///
    /// Knobs: n (coefficients), p (degree), q (Gauss points), tol (the gradient or
    /// force tolerance), images (neb). Prints a markdown table and writes the same
    /// as CSV (and HDF5) beside OUTPUT.
    Converge {
        /// Scene file (TOML).
        scene: PathBuf,
        /// What to measure: the minimum energy (relax) or the barrier (neb).
        #[arg(long, value_enum, default_value_t = cli::studies::StudyJob::Relax)]
        job: cli::studies::StudyJob,
        /// Knobs to refine, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "n,p,q,tol")]
        knobs: Vec<String>,
        /// Output file stem: writes STEM.csv and STEM.h5 (default paths/<scene>-converge).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Compare the full model with stiff stretching against the reduced model.
    ///
    /// SCENE is a reduced scene with γ fixed at both ends; for each K the full
    /// family-d scene with R_base = R0√(1+γ₀²), R_top = R0√(1+γ_L²) and
    /// K_rod = K_con = K is relaxed from the reduced minimum. Prints a table.
    Compare {
        /// Reduced scene file (TOML), e.g. configs/reduced-d.toml.
        scene: PathBuf,
        /// Stiffnesses K, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "1e2,1e3,1e4,1e5,1e6")]
        k: Vec<f64>,
    },
}

fn main() -> ExitCode {
    pellicle::cli::panic::install();
    let cli = Cli::parse();
    if !(cli.max_hours > 0.0 && cli.max_hours.is_finite()) {
        eprintln!(
            "error: --max-hours: must be a finite number of hours > 0 (got {})",
            cli.max_hours
        );
        return Exit::Failed.into();
    }
    resources::set_max_hours(cli.max_hours);
    // The command runs on a thread of the pool, so that its parallel parts
    // start there and a parallel call with one task (a band of one movable
    // image) runs inline instead of waking a worker and waiting for it.
    finish(rayon::scope(|_| run(cli.command)))
}

/// Runs `command`.
fn run(command: Command) -> Result<Exit> {
    match command {
        Command::Relax {
            scene,
            guess,
            output,
            adapt,
            max_n,
            no_estimate,
        } => cli::relax::run(
            &scene,
            &guess,
            output,
            adapt.map(|tol| (tol, max_n)),
            !no_estimate,
        ),
        Command::Compare { scene, k } => cli::studies::compare(&scene, &k),
        Command::Converge {
            scene,
            job,
            knobs,
            output,
        } => cli::studies::converge(&scene, job, &knobs, output),
        Command::Neb {
            scene,
            from,
            to,
            initial,
            network,
            output,
            adapt,
            max_n,
            no_estimate,
            checkpoint,
            resume,
        } => cli::neb::run(cli::neb::NebArgs {
            scene,
            from,
            to,
            initial,
            network,
            output,
            adapt: adapt.map(|t| (t, max_n)),
            estimate: !no_estimate,
            checkpoint,
            resume,
        }),
        Command::Inspect { path } => cli::studies::inspect(&path),
        Command::Sweep {
            sweep,
            jobs,
            shard,
            status,
            merge,
        } => cli::sweep::run(&sweep, jobs, shard.as_deref(), status, merge),
        Command::Minima {
            scene,
            output,
            guesses,
            neighbours,
            rounds,
            quiet,
        } => cli::minima::run(&scene, output, &guesses, neighbours, (rounds, quiet)),
        Command::Continue {
            scene,
            param,
            to,
            from,
            guess,
            output,
            step,
            max_step,
            max_points,
            no_switch,
            switch_all,
            barriers,
            checkpoint,
            resume,
        } => cli::branch::run(cli::branch::ContinueArgs {
            scene,
            guess,
            output,
            request: param
                .zip(to)
                .map(|(key, to)| pellicle::jobs::branch::Request {
                    key,
                    from,
                    to,
                    step,
                    max_step,
                    max_points,
                    switch: !no_switch,
                    switch_all,
                    barriers,
                }),
            checkpoint,
            resume,
        }),
    }
}

/// The exit status of a command's `result`, its error printed.
fn finish(result: Result<Exit>) -> ExitCode {
    result
        .unwrap_or_else(|e| {
            eprintln!("error: {e}");
            Exit::Failed
        })
        .into()
}
