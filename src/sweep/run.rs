//! Running a sweep's points, each as a process of this program (`pellicle relax`,
//! `neb` or `continue` on the point's scene file), so that a point that fails or crashes
//! never stops the others; the shares of a sweep (`--shard I/N`, or a Slurm
//! array task's); and what is done, read back from the files beside each point.
//!
//! A point `pNNNN-HASH` has, in the sweep's folder: `NAME.toml` (its scene),
//! `NAME.h5` (the job's result), `NAME.log` (the job's output) and
//! `NAME.status` (exit code, seconds, reason: written when the job ends). A
//! point counts as **done** when its result file exists, stores a scene whose
//! hash is the point's, and its status says the job finished (exit 0, 2 or 3);
//! a rerun skips it and redoes the rest. A neb or continue point also has
//! `NAME.checkpoint.h5` while its job runs, and after it was stopped; its next run
//! resumes from it. A stop (SIGTERM, SIGINT) passes SIGTERM to the running jobs
//! (a neb or continue job writes its checkpoint and ends), whose points stay
//! missing.

use crate::error::{Error, Exit, Result};
use crate::files::h5;
use crate::files::sweepfile::{self, Row};
use crate::sweep::plan::{hash, ContinueFile, Job, Point, Sweep};
use serde::{Deserialize, Serialize};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The `index`-th of `count` shares of a sweep's points: those with
/// `point % count == index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// `I/N` with `0 ≤ I < N`.
    pub fn parse(text: &str) -> Result<Shard> {
        let bad = || {
            Error::Argument(format!(
                "--shard {text}: give I/N with 0 ≤ I < N (e.g. 0/4)"
            ))
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The share of a Slurm array task: `SLURM_ARRAY_TASK_ID` against
    /// `SLURM_ARRAY_TASK_MIN` (default 0) and `SLURM_ARRAY_TASK_COUNT` (or
    /// `SLURM_ARRAY_TASK_MAX − MIN + 1`); `None` outside an array job.
    pub fn from_slurm(var: impl Fn(&str) -> Option<String>) -> Option<Result<Shard>> {
        let id = var("SLURM_ARRAY_TASK_ID")?;
        let num = |name: &str| -> Result<Option<usize>> {
            var(name)
                .map(|v| {
                    v.trim().parse::<usize>().map_err(|_| {
                        Error::Environment(format!("{name} = {v:?} is not a task number"))
                    })
                })
                .transpose()
        };
        Some((|| {
            let id: usize = id.trim().parse().map_err(|_| {
                Error::Environment(format!("SLURM_ARRAY_TASK_ID = {id:?} is not a task number"))
            })?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let count = match num("SLURM_ARRAY_TASK_COUNT")? {
                Some(c) => c,
                None => num("SLURM_ARRAY_TASK_MAX")?
                    .map(|max| max + 1 - min)
                    .ok_or_else(|| Error::Environment("a Slurm array task without SLURM_ARRAY_TASK_COUNT or SLURM_ARRAY_TASK_MAX".into()))?,
            };
            if id < min || id - min >= count {
                return Err(Error::Environment(format!(
                    "SLURM_ARRAY_TASK_ID = {id} is outside the array ({min} … {})",
                    min + count - 1
                )));
            }
            Ok(Shard {
                index: id - min,
                count,
            })
        })())
    }

    /// Whether point `index` is in this share.
    pub fn contains(&self, index: usize) -> bool {
        index % self.count == self.index
    }
}

/// What a point's status file says.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Status {
    /// The job's exit code (`None`: killed by a signal).
    pub exit_code: Option<i32>,
    /// Wall time of the job (s).
    pub seconds: f64,
    /// Why it failed, if it did (the job's last line on stderr, or the signal).
    pub reason: String,
}

impl Status {
    /// Whether the job finished with a result (exit 0, 2 or 3,
    /// [`Exit::finished`]).
    pub fn finished(&self) -> bool {
        self.exit_code.is_some_and(Exit::finished)
    }
}

/// Where a point stands.
#[derive(Clone, Debug, PartialEq)]
pub enum State {
    Done(Status),
    Failed(Status),
    Missing,
}

/// The files of a point.
pub struct Files {
    pub scene: PathBuf,
    pub result: PathBuf,
    pub log: PathBuf,
    pub status: PathBuf,
    /// The neb or continue job's checkpoint while it runs or after it was stopped.
    pub checkpoint: PathBuf,
}

/// The files of `point` in `sweep`'s folder.
pub fn files(sweep: &Sweep, point: &Point) -> Files {
    let at = |ext: &str| sweep.output.join(format!("{}.{ext}", point.name()));
    Files {
        scene: at("toml"),
        result: at("h5"),
        log: at("log"),
        status: at("status"),
        checkpoint: at("checkpoint.h5"),
    }
}

/// Whether `point` has a checkpoint of its own job (its stored scene's hash
/// is the point's), from which its job resumes.
pub fn resumable(sweep: &Sweep, point: &Point) -> bool {
    let f = files(sweep, point);
    sweep.job != Job::Relax
        && crate::files::checkpointfile::read(&f.checkpoint)
            .is_ok_and(|c| hash(c.job.scene()) == point.hash)
}

/// The hash of the scene stored in the result file `path`, if it has one (of
/// a branch file: the scene as given, `given_scene`).
fn stored_hash(path: &Path) -> Option<String> {
    let file = hdf5::File::open(path).ok()?;
    h5::read_str(&file, "given_scene")
        .or_else(|_| h5::read_str(&file, "scene"))
        .ok()
        .map(|s| hash(&s))
}

/// Where `point` stands, from its files.
pub fn state(sweep: &Sweep, point: &Point) -> State {
    let f = files(sweep, point);
    let Some(status) = std::fs::read_to_string(&f.status)
        .ok()
        .and_then(|t| toml::from_str::<Status>(&t).ok())
    else {
        return State::Missing;
    };
    if status.finished() && stored_hash(&f.result).as_deref() == Some(point.hash.as_str()) {
        State::Done(status)
    } else if status.finished() {
        State::Missing
    } else {
        State::Failed(status)
    }
}

/// Writes `text` to `path` through a temporary file beside it.
fn write_atomically(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| Error::file(path, e.to_string()))
}

/// How long a stopped job may take to write its checkpoint and end before it
/// is killed.
pub const GRACE: std::time::Duration = std::time::Duration::from_secs(30);

/// Sends SIGTERM to the process `pid`.
fn terminate(pid: u32) {
    if let Ok(pid) = libc::pid_t::try_from(pid) {
        // SAFETY: kill(2) with a valid signal number has no memory effects; a
        // process that has already ended makes it fail harmlessly (ESRCH).
        unsafe {
            libc::kill(pid, libc::SIGTERM);
        }
    }
}

/// What one point's process is asked to do; the caller turns it into this
/// program's command line ([`Program::line`]) from the commands' own
/// definitions.
#[derive(Clone, Copy, Debug)]
pub enum Invocation<'a> {
    /// Continue the point's job stopped in `checkpoint`.
    Resume { job: Job, checkpoint: &'a Path },
    /// Run `job` on the point's `scene` file with its result to `result`, its
    /// checkpoint (neb, continue) to `checkpoint`, from the sweep's `guess`
    /// (relax, continue) along its `continuation` (continue).
    Start {
        job: Job,
        scene: &'a Path,
        result: &'a Path,
        checkpoint: Option<&'a Path>,
        guess: Option<&'a str>,
        continuation: Option<&'a ContinueFile>,
    },
}

/// The program that runs a sweep's points: its executable and the command
/// line (after the program's name) of an [`Invocation`].
pub struct Program<'a> {
    pub exe: &'a Path,
    pub line: &'a (dyn Fn(&Invocation) -> Result<Vec<OsString>> + Sync),
}

/// What `point`'s process is asked: to resume from its own checkpoint
/// ([`resumable`]), or to start (a stale checkpoint removed first).
fn invocation<'a>(sweep: &'a Sweep, point: &Point, f: &'a Files) -> Invocation<'a> {
    if resumable(sweep, point) {
        return Invocation::Resume {
            job: sweep.job,
            checkpoint: &f.checkpoint,
        };
    }
    let _ = std::fs::remove_file(&f.checkpoint);
    Invocation::Start {
        job: sweep.job,
        scene: &f.scene,
        result: &f.result,
        checkpoint: (sweep.job != Job::Relax).then_some(f.checkpoint.as_path()),
        guess: sweep
            .guess
            .as_deref()
            .filter(|_| matches!(sweep.job, Job::Relax | Job::Continue)),
        continuation: sweep.continuation.as_ref(),
    }
}

/// Runs `point`'s job with `program`: its scene file, the job's output in the
/// log (appended to), then its status file. A neb or continue job keeps a
/// checkpoint beside the point's files and resumes from it when one of its
/// own is there ([`resumable`]). When `stop` is set while the job runs, the
/// job gets SIGTERM (a neb or continue job then writes its checkpoint and ends) and is
/// killed if it has not ended within [`GRACE`]; its temporary output is
/// removed and no status written (the point stays missing); `Ok(None)` then.
pub fn run_point(
    sweep: &Sweep,
    point: &Point,
    program: &Program,
    stop: &AtomicBool,
) -> Result<Option<Status>> {
    let exe = program.exe;
    let f = files(sweep, point);
    write_atomically(&f.scene, &point.scene.source)?;
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&f.log)
        .map_err(|e| Error::file(&f.log, e.to_string()))?;
    let err = log
        .try_clone()
        .map_err(|e| Error::file(&f.log, e.to_string()))?;
    let line = (program.line)(&invocation(sweep, point, &f))?;
    let t0 = Instant::now();
    let mut child = std::process::Command::new(exe)
        .args(line)
        .stdout(log)
        .stderr(err)
        .spawn()
        .map_err(|e| Error::file(exe, format!("cannot run the job: {e}")))?;
    let exit = wait_or_stop(&mut child, stop).map_err(|e| Error::file(exe, e.to_string()))?;
    // a job stopped by a signal (its own exit status, or killed while the
    // sweep stops) leaves its point missing; one that finished before it heard
    // the signal has its result
    let finished = exit.filter(|e| e.code().is_some_and(Exit::finished));
    let stopped = exit.is_none_or(|e| e.code() == Some(Exit::Stopped as i32))
        || (stop.load(Ordering::Relaxed) && finished.is_none());
    let Some(exit) = exit.filter(|_| !stopped) else {
        // the job's temporary files beside its result and checkpoint
        for out in [&f.result, &f.checkpoint] {
            let _ = std::fs::remove_file(h5::temporary(out, child.id()));
        }
        return Ok(None);
    };
    let status = Status {
        exit_code: exit.code(),
        seconds: t0.elapsed().as_secs_f64(),
        reason: reason(exit, &f.log),
    };
    let text = toml::to_string(&status).map_err(|e| Error::Solver(e.to_string()))?;
    write_atomically(&f.status, &text)?;
    Ok(Some(status))
}

/// Waits for `child` to end; when `stop` is set first, sends it SIGTERM and
/// waits up to [`GRACE`] before killing it. Its exit status, `None` if it
/// could not be had.
fn wait_or_stop(
    child: &mut std::process::Child,
    stop: &AtomicBool,
) -> std::io::Result<Option<std::process::ExitStatus>> {
    loop {
        if let Some(exit) = child.try_wait()? {
            return Ok(Some(exit));
        }
        if stop.load(Ordering::Relaxed) {
            terminate(child.id());
            let asked = Instant::now();
            let ended = loop {
                match child.try_wait() {
                    Ok(Some(exit)) => break Some(exit),
                    Ok(None) if asked.elapsed() < GRACE => std::thread::sleep(POLL),
                    _ => break None,
                }
            };
            return Ok(ended.or_else(|| {
                let _ = child.kill();
                child.wait().ok()
            }));
        }
        std::thread::sleep(POLL);
    }
}

/// Why a job that ended with `exit` did not finish (empty if it did): its
/// exit status and the last error line of its log `log`.
fn reason(exit: std::process::ExitStatus, log: &Path) -> String {
    if exit.code().is_some_and(Exit::finished) {
        return String::new();
    }
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let last = text
        .lines()
        .rev()
        .find(|l| l.starts_with("error"))
        .unwrap_or("");
    match exit.code() {
        Some(c) => format!("exit status {c}: {last}"),
        None => format!("killed by a signal ({exit})"),
    }
}

/// How often a running job is checked for its end or a stop.
const POLL: std::time::Duration = std::time::Duration::from_millis(20);

/// Runs the points of `shard` that are not done, `jobs` at a time, with the
/// program `exe`; `seen` is told each point's status as it ends. When `stop`
/// is set (SIGTERM, SIGINT) no further point starts and the running jobs are
/// killed (those points stay missing). Returns the points that ended with
/// their statuses (a point whose job could not even start carries the error
/// as its reason).
pub fn run(
    sweep: &Sweep,
    (shard, jobs): (Shard, usize),
    program: &Program,
    stop: &AtomicBool,
    seen: &(dyn Fn(&Point, &Status) + Sync),
) -> Result<Vec<(usize, Status)>> {
    std::fs::create_dir_all(&sweep.output).map_err(|e| {
        Error::file(
            &sweep.output,
            format!("cannot create the sweep's folder: {e}"),
        )
    })?;
    let todo: Vec<&Point> = sweep
        .points
        .iter()
        .filter(|p| shard.contains(p.index) && !matches!(state(sweep, p), State::Done(_)))
        .collect();
    let next = AtomicUsize::new(0);
    let done = Mutex::new(vec![]);
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(todo.len().max(1)) {
            s.spawn(|| loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(p) = todo.get(k) else { break };
                let status = match run_point(sweep, p, program, stop) {
                    Ok(Some(status)) => status,
                    Ok(None) => break,
                    Err(e) => Status {
                        exit_code: Some(1),
                        seconds: 0.0,
                        reason: e.to_string(),
                    },
                };
                seen(p, &status);
                done.lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .push((p.index, status));
            });
        }
    });
    let mut done = done
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    done.sort_by_key(|(i, _)| *i);
    Ok(done)
}

/// Every point's row, from its files.
pub fn rows(sweep: &Sweep) -> Vec<Row> {
    sweep
        .points
        .iter()
        .map(|p| {
            let result = files(sweep, p).result;
            let name = result
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default();
            let (status, reason, seconds, file, numbers) = match state(sweep, p) {
                State::Done(s) => (
                    s.exit_code.unwrap_or(-2),
                    s.reason,
                    s.seconds,
                    name,
                    sweepfile::numbers(sweep.job, &result),
                ),
                State::Failed(s) => (
                    s.exit_code.unwrap_or(-2),
                    s.reason,
                    s.seconds,
                    String::new(),
                    None,
                ),
                State::Missing => (-1, String::new(), 0.0, String::new(), None),
            };
            Row {
                index: p.index,
                values: p.values.clone(),
                status,
                reason,
                seconds,
                file,
                numbers,
            }
        })
        .collect()
}

/// The summary's path: `summary.h5` in the sweep's folder.
pub fn summary_path(sweep: &Sweep) -> PathBuf {
    sweep.output.join("summary.h5")
}
