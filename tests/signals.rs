//! Signals to `pellicle neb` (README, Transition paths): SIGINT as SIGTERM
//! (a checkpoint, exit 4, `--resume` to the same file), a second signal
//! ending the job at once with status 1, the `[checkpoint] seconds` trigger,
//! a signal during the endpoints' relaxation (the job stops at the band's
//! first iteration) and one after the last band (the job finishes). Each
//! signal is sent at a pause of the job (`PELLICLE_TEST_PAUSE`,
//! `src/control/testhook.rs`) and acknowledged by it: sequenced on events, not on
//! time. The default scene, n = 16.

mod common;
use common::contents::{contents, differences};
use common::{assert_exit, bin, finished, tmpdir, Pause};
use pellicle::files::checkpointfile;
use std::path::{Path, PathBuf};
use std::process::Command;

const DEFAULT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml");

/// `neb SCENE -o out` (the barrier estimate on).
fn neb(scene: &Path, out: &Path) -> Command {
    let mut c = bin();
    c.arg("neb").arg(scene).arg("-o").arg(out);
    c
}

/// Asserts that the file `out` holds what the uninterrupted job's `reference`
/// holds, but the wall times.
fn same_as(reference: &Path, out: &Path) {
    let diff = differences(&contents(reference), &contents(out), |k| {
        k.ends_with("/seconds") || k.contains("/seconds@")
    });
    assert!(diff.is_empty(), "{:?}", &diff[..diff.len().min(3)]);
}

/// The uninterrupted job's path file in `dir`.
fn reference(dir: &Path) -> PathBuf {
    let out = dir.join("reference.h5");
    assert_exit(&neb(Path::new(DEFAULT), &out).output().unwrap(), 0);
    out
}

/// Resumes the checkpoint `ck`, which must end well and be removed.
fn resumed(ck: &Path) {
    let run = bin().arg("neb").arg("--resume").arg(ck).output().unwrap();
    let stderr = assert_exit(&run, 0);
    assert!(stderr.contains("resuming from"), "{stderr}");
    assert!(!ck.exists());
}

/// SIGINT at the top of the sixth band iteration stops the band there: exit
/// 4, the checkpoint (no `[checkpoint]` keys: the signal's alone) holding the
/// state of that iteration, no path file; the resumed job writes the
/// uninterrupted job's file.
#[test]
fn sigint_stops_neb_at_its_iteration_with_a_checkpoint() {
    let dir = tmpdir("signals-int");
    let reference = reference(&dir);
    let (out, ck) = (dir.join("path.h5"), dir.join("path.checkpoint.h5"));
    let pause = Pause::new(&dir, "pause");
    let child = pause.spawned(&mut neb(Path::new(DEFAULT), &out), "top:6");
    assert!(!ck.exists(), "no checkpoint before the signal");
    pause.stopped_by(child, libc::SIGINT);
    assert!(!out.exists());
    let c = checkpointfile::read(&ck).unwrap();
    assert_eq!(c.current.map(|s| s.iteration), Some(5));
    resumed(&ck);
    same_as(&reference, &out);
}

/// A second signal while the first is being answered ends the program at
/// once with status 1 (SIGINT, then SIGTERM, at a pause at a band
/// iteration): no checkpoint, no path file.
#[test]
fn a_second_signal_ends_neb_at_once_with_status_1() {
    let dir = tmpdir("signals-second");
    let out = dir.join("path.h5");
    let pause = Pause::new(&dir, "pause");
    let mut child = pause.spawned(&mut neb(Path::new(DEFAULT), &out), "top:6");
    pause.signal(&mut child, libc::SIGINT, 1);
    common::send(child.id(), libc::SIGTERM);
    let run = finished(child);
    assert_eq!(
        run.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(!out.exists() && !dir.join("path.checkpoint.h5").exists());
}

/// `[checkpoint] seconds = S`: with S below an iteration's time a checkpoint
/// is written at every top (at the pause at the fourth, the third's state is
/// on file); with an hour none is written in the job's second; either way the
/// finished job removes its checkpoint.
#[test]
fn the_checkpoint_seconds_trigger_writes_checkpoints_when_due() {
    let dir = tmpdir("signals-seconds");
    let text = std::fs::read_to_string(DEFAULT).unwrap();
    for (seconds, due) in [("1e-6", true), ("3600.0", false)] {
        let scene = dir.join(format!("every-{seconds}.toml"));
        std::fs::write(
            &scene,
            format!("{text}\n[checkpoint]\nseconds = {seconds}\n"),
        )
        .unwrap();
        let (out, ck) = (dir.join("path.h5"), dir.join("path.checkpoint.h5"));
        let pause = Pause::new(&dir, &format!("pause-{seconds}"));
        let mut child = pause.spawned(&mut neb(&scene, &out), "top:4");
        assert_eq!(ck.exists(), due, "seconds = {seconds}");
        if due {
            let c = checkpointfile::read(&ck).unwrap();
            assert_eq!(c.current.map(|s| s.iteration), Some(2));
        }
        pause.go();
        let _ = child.stderr.take();
        assert_exit(&finished(child), 0);
        assert!(out.exists() && !ck.exists());
    }
}

/// SIGTERM while the endpoints relax (a pause at the first iteration a
/// spinner shows) stops the job at the band's first iteration: exit 4, a
/// checkpoint with no finished band run and the first run's state at
/// iteration 0; the resumed job writes the uninterrupted job's file.
#[test]
fn a_signal_during_the_endpoints_relaxation_stops_neb_at_the_bands_first_iteration() {
    let dir = tmpdir("signals-endpoints");
    let reference = reference(&dir);
    let (out, ck) = (dir.join("path.h5"), dir.join("path.checkpoint.h5"));
    let pause = Pause::new(&dir, "pause");
    let child = pause.spawned(&mut neb(Path::new(DEFAULT), &out), "relaxation");
    pause.stopped_by(child, libc::SIGTERM);
    let c = checkpointfile::read(&ck).unwrap();
    assert!(c.finished.is_empty());
    assert_eq!(c.current.map(|s| s.iteration), Some(0));
    resumed(&ck);
    same_as(&reference, &out);
}

/// SIGTERM after the last band run (a pause there, before the barrier
/// estimate and the path file) lets the job finish: exit 0, the
/// uninterrupted job's file, no checkpoint left.
#[test]
fn a_signal_after_the_last_band_lets_neb_finish() {
    let dir = tmpdir("signals-after");
    let reference = reference(&dir);
    let out = dir.join("path.h5");
    let pause = Pause::new(&dir, "pause");
    let mut child = pause.spawned(&mut neb(Path::new(DEFAULT), &out), "bands-done");
    pause.signal(&mut child, libc::SIGTERM, 1);
    pause.go();
    assert_exit(&finished(child), 0);
    assert!(!dir.join("path.checkpoint.h5").exists());
    same_as(&reference, &out);
}
