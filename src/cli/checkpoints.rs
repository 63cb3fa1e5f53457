//! Checkpoints of the `neb` job, kept by an observer of its band runs: every
//! band run the job begins is numbered; a checkpoint
//! ([`crate::files::checkpointfile`]) holds the runs finished so far and the
//! state of the one in progress. It is written when the scene asks
//! (`neb.checkpoint_every` iterations, `neb.checkpoint_seconds` seconds) and when
//! SIGTERM or SIGINT arrives, which then stops the band. A job resumed from a
//! checkpoint runs again from its start (the endpoints' relaxations are
//! deterministic and comparatively cheap), takes each finished run as it was
//! instead of running it, and continues the run in progress from its state.

use crate::files::checkpointfile::{self, Checkpoint, NebJob};
use crate::numerics::neb::{Band, BandObserver, BandState, Begin, Flow, HistoryRow};
use crate::scene::CheckpointEvery;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// The checkpoints of one job.
pub struct Recorder {
    path: PathBuf,
    job: NebJob,
    every: CheckpointEvery,
    /// Band runs finished before the job was resumed, to give back in order.
    saved: Vec<Band>,
    /// The state of the run in progress when the job was stopped.
    resume: Option<BandState>,
    /// Band runs finished in this job (given back ones included).
    finished: Vec<Band>,
    /// Band runs begun.
    begun: usize,
    stop: Arc<AtomicBool>,
    /// When the last checkpoint was written, and band iterations since.
    last: (Instant, usize),
    /// Whether the job was stopped by a signal (its checkpoint written).
    stopped: bool,
}

/// Shared by the observers of every band run of a job.
pub type Shared = Rc<RefCell<Recorder>>;

impl Recorder {
    /// The recorder of a job (`job`) that writes its checkpoints to `path` as
    /// `every` says, and stops when `stop` is set; resumed from `from` if given.
    pub fn new(
        path: PathBuf,
        job: NebJob,
        every: CheckpointEvery,
        stop: Arc<AtomicBool>,
        from: Option<Checkpoint>,
    ) -> Shared {
        let (saved, resume) = from.map_or((vec![], None), |c| (c.finished, c.current));
        Rc::new(RefCell::new(Recorder {
            path,
            job,
            every,
            saved,
            resume,
            finished: vec![],
            begun: 0,
            stop,
            last: (Instant::now(), 0),
            stopped: false,
        }))
    }

    /// Whether a signal stopped the job.
    pub fn stopped(&self) -> bool {
        self.stopped
    }

    /// The checkpoint file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn begin(&mut self) -> Begin {
        let k = self.begun;
        self.begun += 1;
        if let Some(band) = self.saved.get(k) {
            self.finished.push(band.clone());
            return Begin::Done(band.clone());
        }
        match self.resume.take() {
            Some(state) if k == self.saved.len() => Begin::Resume(state),
            _ => Begin::Fresh,
        }
    }

    fn state(&mut self, state: &dyn Fn() -> BandState) -> Flow {
        self.last.1 += 1;
        if self.stop.load(Ordering::Relaxed) {
            match self.write(Some(state())) {
                Ok(()) => eprintln!(
                    "stopped by a signal: checkpoint {} written; continue with `pellicle neb --resume {}`",
                    self.path.display(),
                    self.path.display()
                ),
                Err(e) => eprintln!("stopped by a signal; the checkpoint could not be written: {e}"),
            }
            self.stopped = true;
            return Flow::Stop;
        }
        let due = self.every.iterations.is_some_and(|n| self.last.1 >= n)
            || self
                .every
                .seconds
                .is_some_and(|s| self.last.0.elapsed().as_secs_f64() >= s);
        if due {
            if let Err(e) = self.write(Some(state())) {
                eprintln!("warning: checkpoint not written (the band goes on): {e}");
            }
        }
        Flow::Go
    }

    fn write(&mut self, current: Option<BandState>) -> crate::error::Result<()> {
        self.last = (Instant::now(), 0);
        checkpointfile::write(
            &self.path,
            &Checkpoint {
                job: self.job.clone(),
                finished: self.finished.clone(),
                current,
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

    fn begin(&mut self) -> Begin {
        self.recorder.borrow_mut().begin()
    }

    fn state(&mut self, state: &dyn Fn() -> BandState) -> Flow {
        self.recorder.borrow_mut().state(state)
    }

    fn end(&mut self, band: &Band) {
        self.recorder.borrow_mut().finished.push(band.clone());
    }
}

/// The default checkpoint of the output path file `out`: `NAME.checkpoint.h5`
/// beside it.
pub fn default_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "neb".into());
    out.with_file_name(format!("{stem}.checkpoint.h5"))
}
