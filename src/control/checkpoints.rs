//! Checkpoints of the `neb` and `continue` jobs, kept by observers of their
//! band runs and branches: every band run and every branch the job begins is
//! numbered (each kind on its own); a checkpoint
//! ([`crate::files::checkpointfile`]) holds those finished so far and the state
//! of the one in progress. It is written when the scene asks
//! (`[checkpoint] every` band iterations or branch steps, `seconds`) and when
//! SIGTERM or SIGINT arrives, which then stops the job. A job resumed from a
//! checkpoint runs again from its start (its relaxations are deterministic and
//! comparatively cheap), takes each finished band run and branch as it was
//! instead of running it, and continues the one in progress from its state.

use crate::files::checkpointfile::{self, Checkpoint, Job};
use crate::numerics::continuation::{self, Branch, ContinuationObserver, FollowState, Point};
use crate::numerics::neb::{self, Band, BandObserver, BandState, HistoryRow};
use crate::numerics::resume::{Begin, Flow};
use crate::scene::CheckpointEvery;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// The runs of one kind (band runs or branches) of a job: those finished
/// before it was resumed, to give back in order, the state of the one then in
/// progress, those finished in this job, and how many have begun.
struct Runs<S, D> {
    saved: Vec<D>,
    resume: Option<S>,
    finished: Vec<D>,
    begun: usize,
}

impl<S, D: Clone> Runs<S, D> {
    fn new(saved: Vec<D>, resume: Option<S>) -> Self {
        Runs {
            saved,
            resume,
            finished: vec![],
            begun: 0,
        }
    }

    /// How the next run begins.
    fn begin(&mut self) -> Begin<S, D> {
        let k = self.begun;
        self.begun += 1;
        if let Some(done) = self.saved.get(k) {
            self.finished.push(done.clone());
            return Begin::Done(done.clone());
        }
        match self.resume.take() {
            Some(state) if k == self.saved.len() => Begin::Resume(state),
            _ => Begin::Fresh,
        }
    }
}

/// The checkpoints of one job.
pub struct Recorder {
    path: PathBuf,
    job: Job,
    every: CheckpointEvery,
    bands: Runs<BandState, Band>,
    branches: Runs<FollowState, Branch>,
    stop: Arc<AtomicBool>,
    /// When the last checkpoint was written, and iterations or steps since.
    last: (Instant, usize),
}

/// Shared by the observers of every band run and branch of a job.
pub type Shared = Rc<RefCell<Recorder>>;

/// The state of the run in progress.
enum Current {
    Band(BandState),
    Branch(FollowState),
}

impl Recorder {
    /// The recorder of `job`, which writes its checkpoints to `path` as `every`
    /// says and stops when `stop` is set; resumed from `from` if given.
    pub fn new(
        path: PathBuf,
        job: Job,
        every: CheckpointEvery,
        stop: Arc<AtomicBool>,
        from: Option<Checkpoint>,
    ) -> Shared {
        let c = from.unwrap_or(Checkpoint {
            job: job.clone(),
            finished: vec![],
            current: None,
            branches: vec![],
            current_branch: None,
            threads: 0,
        });
        Rc::new(RefCell::new(Recorder {
            path,
            job,
            every,
            bands: Runs::new(c.finished, c.current),
            branches: Runs::new(c.branches, c.current_branch),
            stop,
            last: (Instant::now(), 0),
        }))
    }

    /// The checkpoint file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// At the top of an iteration or step with `state`: writes the
    /// checkpoint and stops on a signal, or writes it when it is due.
    fn top(&mut self, state: &dyn Fn() -> Current) -> Flow {
        self.last.1 += 1;
        // a test's pause at this top (`top:K`; nothing unless asked)
        super::testhook::top();
        if self.stop.load(Ordering::Relaxed) {
            return self.stopped(Some(state()));
        }
        let due = self.every.iterations.is_some_and(|n| self.last.1 >= n)
            || self
                .every
                .seconds
                .is_some_and(|s| self.last.0.elapsed().as_secs_f64() >= s);
        if due {
            if let Err(e) = self.write(Some(state())) {
                eprintln!("warning: checkpoint not written (the job goes on): {e}");
            }
        }
        Flow::Go
    }

    /// Stopped by a signal with the run in progress `current` (none between
    /// runs): writes the checkpoint and says so.
    fn stopped(&mut self, current: Option<Current>) -> Flow {
        match self.write(current) {
            Ok(()) => eprintln!(
                "stopped by a signal: checkpoint {} written; continue with `pellicle {} --resume {}`",
                self.path.display(),
                self.job.name(),
                self.path.display()
            ),
            Err(e) => eprintln!("stopped by a signal; the checkpoint could not be written: {e}"),
        }
        Flow::Stop
    }

    fn write(&mut self, current: Option<Current>) -> crate::error::Result<()> {
        self.last = (Instant::now(), 0);
        let (current, current_branch) = match current {
            Some(Current::Band(s)) => (Some(s), None),
            Some(Current::Branch(s)) => (None, Some(s)),
            None => (None, None),
        };
        checkpointfile::write(
            &self.path,
            &Checkpoint {
                job: self.job.clone(),
                finished: self.bands.finished.clone(),
                current,
                branches: self.branches.finished.clone(),
                current_branch,
                threads: rayon::current_num_threads(),
            },
        )
    }
}

/// An observer of one band run: `inner` (a progress bar) sees its rows, the
/// recorder its beginning, states and end.
pub struct Checkpointed {
    inner: Box<dyn BandObserver>,
    recorder: Shared,
}

impl Checkpointed {
    /// `inner` with the recorder's checkpoints, boxed.
    pub fn boxed(inner: Box<dyn BandObserver>, recorder: &Shared) -> Box<dyn BandObserver> {
        Box::new(Checkpointed {
            inner,
            recorder: recorder.clone(),
        })
    }
}

impl BandObserver for Checkpointed {
    fn iteration(&mut self, row: &HistoryRow, climbing: Option<usize>) {
        self.inner.iteration(row, climbing)
    }

    fn begin(&mut self) -> neb::Begin {
        self.recorder.borrow_mut().bands.begin()
    }

    fn state(&mut self, state: &dyn Fn() -> BandState) -> Flow {
        self.recorder.borrow_mut().top(&|| Current::Band(state()))
    }

    fn end(&mut self, band: &Band) {
        self.recorder.borrow_mut().bands.finished.push(band.clone());
    }
}

/// An observer of the bands a job runs without keeping them: those of the
/// network around the minima a straight band met, which a resumed job runs
/// again. At the top of each iteration a signal stops the job, its
/// checkpoint holding the band runs finished so far and none in progress.
pub struct Unkept {
    recorder: Shared,
}

impl Unkept {
    /// The observer of the recorder's job.
    pub fn new(recorder: &Shared) -> Self {
        Unkept {
            recorder: recorder.clone(),
        }
    }
}

impl BandObserver for Unkept {
    fn iteration(&mut self, _row: &HistoryRow, _climbing: Option<usize>) {}

    fn state(&mut self, _state: &dyn Fn() -> BandState) -> Flow {
        // a test's pause here (`network`; nothing unless asked)
        super::testhook::reached("network");
        let mut recorder = self.recorder.borrow_mut();
        if recorder.stop.load(Ordering::Relaxed) {
            return recorder.stopped(None);
        }
        Flow::Go
    }
}

/// An observer of a job's branches: `inner` (a spinner) sees their points,
/// the recorder their beginnings, states and ends.
pub struct Followed<'a> {
    inner: &'a mut dyn ContinuationObserver,
    recorder: Shared,
}

impl<'a> Followed<'a> {
    pub fn new(inner: &'a mut dyn ContinuationObserver, recorder: &Shared) -> Self {
        Followed {
            inner,
            recorder: recorder.clone(),
        }
    }
}

impl ContinuationObserver for Followed<'_> {
    fn point(&mut self, point: &Point) {
        self.inner.point(point)
    }

    fn begin(&mut self) -> continuation::Begin {
        self.recorder.borrow_mut().branches.begin()
    }

    fn state(&mut self, state: &dyn Fn() -> FollowState) -> Flow {
        self.recorder.borrow_mut().top(&|| Current::Branch(state()))
    }

    fn end(&mut self, branch: &Branch) {
        self.recorder
            .borrow_mut()
            .branches
            .finished
            .push(branch.clone());
    }
}

/// The default checkpoint of the output file `out`: `NAME.checkpoint.h5`
/// beside it.
pub fn default_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "job".into());
    out.with_file_name(format!("{stem}.checkpoint.h5"))
}

/// The recorder of a job that begins: says what a resumed job takes from its
/// checkpoint `resumed`, lets SIGTERM and SIGINT stop the job, and keeps its
/// checkpoints at `path` as `every` asks.
pub fn begin(
    path: PathBuf,
    job: Job,
    every: CheckpointEvery,
    resumed: Option<Checkpoint>,
) -> crate::error::Result<Shared> {
    if let Some(c) = &resumed {
        tell_resume(&path, c);
    }
    let stop = Arc::new(AtomicBool::new(false));
    on_signals(&stop)?;
    Ok(Recorder::new(path, job, every, stop, resumed))
}

/// The refusal of the checkpoint `c` (at `path`) by a command of another job.
pub fn other_job(path: &Path, c: &Checkpoint) -> crate::error::Error {
    crate::error::Error::Argument(format!(
        "{}: a checkpoint of a `{}` job: resume it with `pellicle {} --resume`",
        path.display(),
        c.job.name(),
        c.job.name()
    ))
}

/// Removes the checkpoint of a job whose output is written.
pub fn served(recorder: &Shared) -> crate::error::Result<()> {
    let path = recorder.borrow().path().to_path_buf();
    if path.exists() {
        std::fs::remove_file(&path).map_err(|e| {
            crate::error::Error::file(&path, format!("cannot remove the checkpoint: {e}"))
        })?;
    }
    Ok(())
}

/// Tells on stderr what a job resumed from the checkpoint `c` (at `path`)
/// takes from it.
pub fn tell_resume(path: &Path, c: &Checkpoint) {
    let (bands, branches) = (c.finished.len(), c.branches.len());
    let current = match (&c.current, &c.current_branch) {
        (Some(s), _) => format!(", a band run at iteration {}", s.iteration),
        (_, Some(s)) => format!(", a branch at point {}", s.points.len() + 1),
        _ => String::new(),
    };
    eprintln!(
        "resuming from {}: {bands} band run(s) and {branches} branch(es) finished{current}",
        path.display()
    );
    let threads = rayon::current_num_threads();
    if c.threads != threads {
        eprintln!(
            "note: the checkpoint was written with {} threads, this run has {threads}",
            c.threads
        );
    }
}

/// SIGTERM and SIGINT set `stop` (a job stops at its next band iteration or
/// branch step, writing its checkpoint); a second one ends the program at once
/// with status 1.
fn on_signals(stop: &Arc<AtomicBool>) -> crate::error::Result<()> {
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register_conditional_shutdown(sig, 1, stop.clone())
            .and_then(|_| signal_hook::flag::register(sig, stop.clone()))
            .map_err(|e| crate::error::Error::System(format!("cannot handle signals: {e}")))?;
    }
    Ok(())
}

/// `path` made absolute against the working directory (a resumed job may run
/// elsewhere).
pub fn absolute(path: &Path) -> crate::error::Result<PathBuf> {
    std::path::absolute(path).map_err(|e| crate::error::Error::file(path, e.to_string()))
}
