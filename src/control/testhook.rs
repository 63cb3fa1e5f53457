//! Test-only pauses (issue 39): points where the program waits for the test
//! that runs it, so that the tests of signals, kills and checkpoints sequence
//! on events instead of sleeping for a guessed time.
//!
//! With `PELLICLE_TEST_PAUSE=POINT` and `PELLICLE_TEST_PAUSE_DIR=DIR` in the
//! environment, the process, the first time it reaches `POINT`, writes the
//! file `DIR/paused` (holding `POINT`) and waits until the file `DIR/go`
//! exists (at most [`LONGEST`], then it goes on by itself). While it waits,
//! each SIGTERM or SIGINT it notices is acknowledged by a file
//! `DIR/signal-N` (`N` = 1, 2, …) once the program's own handlers have run;
//! the signals act as they always do (the first sets the job's stop flag, a
//! second ends it with status 1). The points:
//!
//! - `top:K`: the top of the job's `K`-th band iteration or branch step
//!   (`neb`, `continue`; counted from 1 over the whole job by its checkpoint
//!   recorder), before the recorder looks at its stop flag, so that a signal
//!   sent during the pause stops the job at exactly that top;
//! - `relaxation`: the first iteration of a relaxation that a spinner shows
//!   (in `neb`, one of the endpoints');
//! - `network`: in `neb`, the top of the first iteration of a band of the
//!   network around the minima a straight band met (`neb.lowest_path`),
//!   before the job looks at its stop flag;
//! - `bands-done`: in `neb`, after the last band run, before the barrier's
//!   error estimate and the path file;
//! - `written`: once `relax` or `neb` has put its output file in place,
//!   before it prints its report and exits.
//!
//! Without `PELLICLE_TEST_PAUSE` (as outside the tests) nothing happens: the
//! variable is read once per process and every point returns at once.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// The variable naming the pause point.
pub const PAUSE: &str = "PELLICLE_TEST_PAUSE";
/// The variable naming the folder of the marker files.
pub const PAUSE_DIR: &str = "PELLICLE_TEST_PAUSE_DIR";

/// How long a pause waits for `go` at most (a test that died leaves no
/// process waiting for ever).
pub const LONGEST: Duration = Duration::from_secs(120);

/// The point and folder asked for, if any.
fn asked() -> Option<&'static (String, PathBuf)> {
    static ASKED: OnceLock<Option<(String, PathBuf)>> = OnceLock::new();
    ASKED
        .get_or_init(|| {
            let point = std::env::var(PAUSE).ok()?;
            let dir = std::env::var_os(PAUSE_DIR)?;
            Some((point, PathBuf::from(dir)))
        })
        .as_ref()
}

/// Pauses at `point` if the environment asks for it (the first time only).
pub fn reached(point: &str) {
    static DONE: AtomicBool = AtomicBool::new(false);
    let Some((asked, dir)) = asked() else {
        return;
    };
    if asked != point || DONE.swap(true, Ordering::SeqCst) {
        return;
    }
    // the acknowledgements' own flag, registered after the program's handlers
    // (signal-hook runs them in order), so that an acknowledged signal has
    // already acted
    // (only where the program handles the signal: one it leaves at its
    // default action still ends it)
    let signalled = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        if handled(sig) {
            let _ = signal_hook::flag::register(sig, signalled.clone());
        }
    }
    let _ = std::fs::write(dir.join("paused"), point);
    let (t0, mut count) = (Instant::now(), 0);
    while !dir.join("go").exists() && t0.elapsed() < LONGEST {
        if signalled.swap(false, Ordering::SeqCst) {
            count += 1;
            let _ = std::fs::write(dir.join(format!("signal-{count}")), point);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Whether the program has a handler for the signal `sig`.
fn handled(sig: libc::c_int) -> bool {
    // SAFETY: sigaction(2) with a null new action only reads the current one
    // into `old`, a zeroed plain C struct it may overwrite.
    unsafe {
        let mut old: libc::sigaction = std::mem::zeroed();
        libc::sigaction(sig, std::ptr::null(), &mut old) == 0
            && old.sa_sigaction != libc::SIG_DFL
            && old.sa_sigaction != libc::SIG_IGN
    }
}

/// [`reached`] at the top of the job's next band iteration or branch step
/// (`top:K` for the `K`-th).
pub fn top() {
    static TOPS: AtomicUsize = AtomicUsize::new(0);
    if asked().is_some() {
        let k = TOPS.fetch_add(1, Ordering::SeqCst) + 1;
        reached(&format!("top:{k}"));
    }
}
