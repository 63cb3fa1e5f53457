//! `pellicle sweep`: a sweep's share of points run (or only their states
//! listed, or only the summary written), its summary file and exit status.

use crate::cli::argv::{self, Global};
use crate::cli::{branch, neb, relax};
use crate::error::{Error, Exit, Result};
use crate::sweep::plan::Job;
use crate::sweep::run::Invocation;
use crate::sweep::{plan::Sweep, run};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// What `sweep` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct Args {
    /// Sweep file (TOML).
    pub sweep: PathBuf,
    /// Points run at once on this machine.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Run only the I-th of N shares (points with index % N == I; 0-based).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Only list what is done, missing and failed.
    #[arg(long, conflicts_with_all = ["merge", "shard"])]
    pub status: bool,
    /// Only write the summary from the points done so far.
    #[arg(long, conflicts_with = "shard")]
    pub merge: bool,
}

/// `sweep`: run the share's missing points (unless `--status` or `--merge`),
/// then write the summary (unless `--status`) and list the points' states.
pub fn run(args: Args) -> Result<Exit> {
    let Args {
        sweep: path,
        jobs,
        shard,
        status,
        merge,
    } = args;
    let sweep = Sweep::load(&path)?;
    let shard = match shard.as_deref() {
        Some(s) => run::Shard::parse(s)?,
        None => run::Shard::from_slurm(|v| std::env::var(v).ok())
            .transpose()?
            .unwrap_or(run::Shard::ALL),
    };
    let (failed_now, interrupted) = if !status && !merge {
        run_share(&sweep, shard, jobs)?
    } else {
        (0, false)
    };
    let rows = run::rows(&sweep);
    if !status {
        std::fs::create_dir_all(&sweep.output)
            .map_err(|e| Error::file(&sweep.output, e.to_string()))?;
        let head = crate::files::sweepfile::Head {
            source: &sweep.source,
            job: sweep.job,
            keys: &sweep.keys,
        };
        crate::files::sweepfile::write(&run::summary_path(&sweep), &head, &rows)?;
        println!("wrote {}", run::summary_path(&sweep).display());
    }
    let done = rows.iter().filter(|r| r.numbers.is_some()).count();
    let missing: Vec<usize> = rows
        .iter()
        .filter(|r| r.status == -1)
        .map(|r| r.index)
        .collect();
    let failed: Vec<&crate::files::sweepfile::Row> = rows
        .iter()
        .filter(|r| r.numbers.is_none() && r.status != -1)
        .collect();
    println!(
        "{done} of {} points done, {} missing, {} failed",
        rows.len(),
        missing.len(),
        failed.len()
    );
    if !missing.is_empty() {
        println!("missing: {missing:?}");
        let resumable: Vec<usize> = missing
            .iter()
            .filter(|&&i| run::resumable(&sweep, &sweep.points[i]))
            .copied()
            .collect();
        if !resumable.is_empty() {
            println!("resumable from their checkpoints: {resumable:?}");
        }
    }
    for r in &failed {
        println!("failed: point {}: {}", r.index, r.reason);
    }
    Ok(if interrupted {
        Exit::Stopped
    } else if failed_now > 0 {
        Exit::NotConverged
    } else {
        Exit::Done
    })
}

/// Runs the missing points of the share `shard` of `sweep`, `jobs` at a time,
/// telling each as it ends; how many failed, and whether a signal stopped
/// the share.
fn run_share(sweep: &Sweep, shard: run::Shard, jobs: usize) -> Result<(usize, bool)> {
    let exe = std::env::current_exe()
        .map_err(|e| Error::System(format!("cannot find this program: {e}")))?;
    let share = sweep
        .points
        .iter()
        .filter(|p| shard.contains(p.index))
        .count();
    println!(
        "sweep: {} points ({} job), share {}/{} holds {share}, {jobs} at a time",
        sweep.points.len(),
        sweep.job.name(),
        shard.index,
        shard.count
    );
    let seen = |p: &crate::sweep::plan::Point, s: &run::Status| {
        println!(
            "point {} ({}): {} in {:.2} s",
            p.index,
            p.name(),
            if s.finished() {
                format!("exit {}", s.exit_code.unwrap_or(-2))
            } else {
                format!("FAILED: {}", s.reason)
            },
            s.seconds
        );
    };
    let skipped = sweep
        .points
        .iter()
        .filter(|p| shard.contains(p.index) && matches!(run::state(sweep, p), run::State::Done(_)))
        .count();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(signal, std::sync::Arc::clone(&stop))
            .map_err(|e| Error::System(format!("cannot handle signal {signal}: {e}")))?;
    }
    let program = run::Program {
        exe: &exe,
        line: &point_line,
    };
    let ran = run::run(sweep, (shard, jobs), &program, &stop, &seen)?;
    let failed_now = ran.iter().filter(|(_, s)| !s.finished()).count();
    println!(
        "ran {} points ({skipped} skipped as done), {failed_now} failed",
        ran.len()
    );
    let interrupted = stop.load(std::sync::atomic::Ordering::Relaxed);
    if interrupted {
        println!("stopped by a signal: the running points were stopped and stay missing (neb points resume from their checkpoints)");
    }
    Ok((failed_now, interrupted))
}

/// The command line of a sweep point's process: this process's
/// `--max-hours` and the job's command, built as values of the commands'
/// own `Args` ([`argv::line`]).
pub fn point_line(invocation: &Invocation) -> Result<Vec<OsString>> {
    let global = Global {
        max_hours: crate::scene::resources::max_hours(),
    };
    let path = |p: &Path| Some(p.to_path_buf());
    match *invocation {
        Invocation::Resume { job, checkpoint } => match job {
            Job::Relax => Err(Error::System(
                "a relax point has no checkpoint to resume from".into(),
            )),
            Job::Neb => argv::line(
                &global,
                job.name(),
                &neb::Args {
                    resume: path(checkpoint),
                    ..argv::defaults(&[])?
                },
            ),
            Job::Continue => argv::line(
                &global,
                job.name(),
                &branch::Args {
                    resume: path(checkpoint),
                    ..argv::defaults(&[])?
                },
            ),
        },
        Invocation::Start {
            job,
            scene,
            result,
            checkpoint,
            guess,
            continuation,
        } => match job {
            Job::Relax => {
                let plain: relax::Args = argv::defaults(&[scene.as_os_str()])?;
                let args = relax::Args {
                    guess: guess.map_or(plain.guess.clone(), str::to_string),
                    output: path(result),
                    ..plain
                };
                argv::line(&global, job.name(), &args)
            }
            Job::Neb => argv::line(
                &global,
                job.name(),
                &neb::Args {
                    scene: path(scene),
                    output: path(result),
                    checkpoint: checkpoint.map(Path::to_path_buf),
                    ..argv::defaults(&[])?
                },
            ),
            Job::Continue => {
                let plain: branch::Args = argv::defaults(&[])?;
                let args = branch::Args {
                    scene: path(scene),
                    param: continuation.map(|c| c.param.clone()),
                    to: continuation.map(|c| c.to),
                    from: continuation.and_then(|c| c.from),
                    guess: guess.map_or(plain.guess.clone(), str::to_string),
                    output: path(result),
                    checkpoint: checkpoint.map(Path::to_path_buf),
                    ..plain
                };
                argv::line(&global, job.name(), &args)
            }
        },
    }
}
