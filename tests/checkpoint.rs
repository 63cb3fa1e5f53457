//! Checkpoints of `pellicle neb` and `continue`: a SIGTERM at a chosen band
//! iteration (branch step) stops the job there with a checkpoint (exit 4), and
//! `--resume` (once with one thread) ends at the uninterrupted job's path
//! (branch) file, every dataset and attribute equal to the bit but the wall
//! times (the checks against non-axisymmetric modes included); a SIGKILL at a chosen top of an iteration, and one that lands while
//! a checkpoint is being written, leave the previous checkpoint whole, and the
//! job resumes from it to the same file; bad checkpoint keys and files are
//! refused with their names.
//!
//! The jobs are sequenced on events, never on sleeps: each pauses at the top
//! of its `K`-th band iteration or branch step (`PELLICLE_TEST_PAUSE`,
//! `src/control/testhook.rs`) and the test signals it there; a write is caught by
//! its temporary file, the job stopped (SIGSTOP) and the file seen still
//! there before the SIGKILL.

mod common;
use common::contents::{contents, same_contents};
use common::{assert_exit, bin, finished, tmpdir, Pause, Rng};
use pellicle::files::checkpointfile;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The default scene at `n = 256` (a job of about a second, 100-odd band
/// iterations over four grown band runs) with a checkpoint every iteration.
fn scene(dir: &Path) -> PathBuf {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap()
            .replace("n = 16", "n = 256")
            + "\n[checkpoint]\nevery = 1\n";
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn neb(scene: &Path, out: &Path) -> Command {
    let mut c = bin();
    c.arg("neb")
        .arg(scene)
        .arg("-o")
        .arg(out)
        .arg("--no-estimate");
    c
}

/// Band iterations done so far according to the checkpoint at `path` (none
/// while it cannot be read): the iterations of the finished band runs, each
/// with its last top, and the current run's.
fn progress(path: &Path) -> Option<usize> {
    let c = checkpointfile::read(path).ok()?;
    Some(
        c.finished.iter().map(|b| b.iterations + 1).sum::<usize>()
            + c.current.map_or(0, |s| s.iteration),
    )
}

/// Resumes the `job` stopped in `checkpoint` (with `threads` threads where
/// given) and asserts that it ends with the uninterrupted job's exit status
/// `code`, removes its checkpoint and writes `out` with the contents
/// `expected` (`what` names the run in a failure).
fn assert_resumed(
    (job, code): (&str, i32),
    checkpoint: &Path,
    threads: Option<&str>,
    (expected, out): (&BTreeMap<String, String>, &Path),
    what: &str,
) {
    let mut c = bin();
    c.arg(job).arg("--resume").arg(checkpoint);
    if let Some(n) = threads {
        c.env("RAYON_NUM_THREADS", n);
    }
    let stderr = assert_exit(&c.output().unwrap(), code);
    assert!(stderr.contains("resuming from"), "{what}: {stderr}");
    assert!(
        !checkpoint.exists(),
        "{what}: the resumed job removes its checkpoint"
    );
    same_contents(expected, out, what);
}

fn resume(checkpoint: &Path) -> std::process::Output {
    bin()
        .arg("neb")
        .arg("--resume")
        .arg(checkpoint)
        .output()
        .unwrap()
}

/// A uniform pick in `lo..=hi`.
fn pick(rng: &mut Rng, lo: usize, hi: usize) -> usize {
    lo + (((rng.next() + 1.0) * 0.5 * (hi - lo + 1) as f64) as usize).min(hi - lo)
}

#[test]
fn sigterm_at_a_chosen_iteration_then_resume_ends_at_the_uninterrupted_path() {
    let dir = tmpdir("checkpoint-term");
    let scene = scene(&dir);
    let reference = dir.join("reference.h5");
    assert_exit(&neb(&scene, &reference).output().unwrap(), 0);
    assert!(
        !dir.join("reference.checkpoint.h5").exists(),
        "a finished job removes its checkpoint"
    );
    let expected = contents(&reference);
    // the check against non-axisymmetric modes is part of what resumes
    assert!(expected.contains_key("/stability/lowest_eigenvalues"));
    let mut rng = Rng(15);
    for round in 0..3 {
        let out = dir.join(format!("run{round}.h5"));
        let checkpoint = dir.join(format!("run{round}.checkpoint.h5"));
        let k = pick(&mut rng, 2, 60);
        let pause = Pause::new(&dir, &format!("pause{round}"));
        let child = pause.spawned(&mut neb(&scene, &out), &format!("top:{k}"));
        let before = progress(&checkpoint).expect("a checkpoint of the top before");
        let stderr = pause.stopped_by(child, libc::SIGTERM);
        assert!(stderr.contains("--resume"), "{stderr}");
        assert!(!out.exists(), "a stopped job writes no path file");
        let at = progress(&checkpoint).expect("the checkpoint reads back");
        println!("round {round}: top {k}: checkpoint at {before} before the signal, {at} after");
        // the signal stopped the band at the top it arrived at: the one after
        // the last checkpoint written every iteration
        assert_eq!(at, k - 1, "stopped at {at}, the signal came at top {k}");
        assert_eq!(before + 1, at);
        // the last round resumes with one thread: the images' evaluations are
        // ordered, so the band does not depend on the number of threads
        let threads = (round == 2).then_some("1");
        assert_resumed(
            ("neb", 0),
            &checkpoint,
            threads,
            (&expected, &out),
            &format!("round {round} (stopped at top {k})"),
        );
    }
}

/// SIGKILL at the top of a chosen band iteration (twice), and while a
/// checkpoint is being written (twice: the checkpoint's temporary file seen,
/// the job stopped, the file seen still there, then the kill): the last
/// complete checkpoint is the one before, it reads back whole, and the job
/// resumes from it to the uninterrupted path file.
#[test]
fn sigkill_at_a_top_or_during_a_checkpoint_write_leaves_the_previous_one_whole() {
    let dir = tmpdir("checkpoint-kill");
    let scene = scene(&dir);
    let reference = dir.join("reference.h5");
    assert_exit(&neb(&scene, &reference).output().unwrap(), 0);
    let expected = contents(&reference);
    let mut rng = Rng(16);
    for (round, during_write) in [false, false, true, true].into_iter().enumerate() {
        let out = dir.join(format!("run{round}.h5"));
        let checkpoint = dir.join(format!("run{round}.checkpoint.h5"));
        let k = pick(&mut rng, 2, 60);
        let pause = Pause::new(&dir, &format!("pause{round}"));
        let mut child = pause.spawned(&mut neb(&scene, &out), &format!("top:{k}"));
        let pid = child.id();
        let tmp = dir.join(format!(".run{round}.checkpoint.h5.tmp-{pid}"));
        // writes seen too late (their file gone once the job had stopped)
        let mut seen = 0;
        let before = if during_write {
            pause.go();
            // the next checkpoint's write: its temporary file, still there
            // with the job stopped
            loop {
                if tmp.exists() {
                    assert!(common::stop(pid), "the job ended while a write was caught");
                    if tmp.exists() {
                        break;
                    }
                    seen += 1;
                    common::send(pid, libc::SIGCONT);
                }
                assert!(
                    child.try_wait().unwrap().is_none(),
                    "the job ended before a checkpoint write was caught ({seen} seen too late)"
                );
            }
            progress(&checkpoint).expect("the previous checkpoint reads back")
        } else {
            progress(&checkpoint).expect("a checkpoint before the pause")
        };
        common::send(pid, libc::SIGKILL);
        let killed = child.wait().unwrap();
        assert_eq!(killed.code(), None, "killed by the signal");
        let c = checkpointfile::read(&checkpoint).expect("the last checkpoint reads back whole");
        assert_eq!(progress(&checkpoint), Some(before), "round {round}");
        // the checkpoint of the top before the one killed (iterations count
        // from 0 at the first top): at the pause, the one of top k - 1; a
        // write caught after the pause is that of top k or a later one (a
        // write may also pass unseen between two looks)
        if during_write {
            assert!(before + 2 >= k + seen, "round {round}: {before} at top {k}");
        } else {
            assert_eq!(before + 2, k, "round {round}");
        }
        assert_eq!(
            tmp.exists(),
            during_write,
            "round {round}: the interrupted write's file"
        );
        let _ = std::fs::remove_file(&tmp);
        let r = resume(&checkpoint);
        assert_exit(&r, 0);
        same_contents(&expected, &out, &format!("round {round}"));
        println!(
            "round {round}: SIGKILL at top {k}{} with {} band run(s) finished, the checkpoint at {before}, resumed to the bit",
            if during_write { ", during the next checkpoint's write" } else { "" },
            c.finished.len()
        );
    }
}

#[test]
fn bad_checkpoint_keys_and_files_are_refused_with_their_names() {
    let dir = tmpdir("checkpoint-bad");
    let base =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap();
    for (line, key, why) in [
        ("every = 0", "checkpoint.every", "at least 1"),
        ("seconds = -5.0", "checkpoint.seconds", "> 0"),
        ("seconds = nan", "checkpoint.seconds", "finite"),
        ("every = 2.5", "checkpoint.every", ""),
        ("iterations = 3", "checkpoint.iterations", "unknown field"),
    ] {
        let p = dir.join("bad.toml");
        std::fs::write(&p, format!("{base}\n[checkpoint]\n{line}\n")).unwrap();
        let run = neb(&p, &dir.join("bad.h5")).output().unwrap();
        let stderr = assert_exit(&run, 1);
        assert!(
            stderr.contains(key) && stderr.contains(why),
            "{line}: {stderr}"
        );
    }
    // a path file is not a checkpoint; a missing file is named
    let path = dir.join("path.h5");
    assert_exit(
        &neb(
            Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml")),
            &path,
        )
        .output()
        .unwrap(),
        0,
    );
    let stderr = assert_exit(&resume(&path), 1);
    assert!(
        stderr.contains("not a pellicle checkpoint file") && stderr.contains("pellicle-path"),
        "{stderr}"
    );
    let stderr = assert_exit(&resume(&dir.join("none.h5")), 1);
    assert!(stderr.contains("none.h5"), "{stderr}");
    // --resume takes everything from the checkpoint
    let run = bin()
        .args(["neb", "--resume", "x.h5", "configs/default.toml"])
        .output()
        .unwrap();
    let stderr = assert_exit(&run, 2);
    assert!(stderr.contains("cannot be used with"), "{stderr}");
}

/// `continue` on the thesis's radius kinematics (1, 2, 1) in `R_base` (three
/// branches, a snap-through and its barrier bands: about 20 band runs), with
/// a checkpoint every band iteration and branch step: SIGTERM at a chosen
/// step of the first branch, and at a chosen iteration of the barrier bands;
/// `--resume` ends at the uninterrupted job's branch file, every dataset and
/// attribute to the bit but the wall times. A neb checkpoint is refused by
/// `continue --resume`.
#[test]
fn sigterm_during_a_continuation_then_resume_ends_at_the_uninterrupted_branches() {
    let dir = tmpdir("checkpoint-continue");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/thesis/radius-1-2-1.toml"
    ))
    .unwrap()
        + "\n[checkpoint]\nevery = 1\n";
    let scene = dir.join("radius.toml");
    std::fs::write(&scene, text).unwrap();
    let job = |out: &Path| {
        let mut c = bin();
        c.arg("continue")
            .arg(&scene)
            .args(["--param", "boundary.R_base", "--to", "2.3", "-o"])
            .arg(out);
        c
    };
    let reference = dir.join("reference.h5");
    assert_exit(&job(&reference).output().unwrap(), 0);
    let expected = contents(&reference);
    // every point's modes and their located changes are part of what resumes
    assert!(expected.contains_key("/branches/modes/negative"));
    assert!(expected.contains_key("/branches/mode_bifurcations/vector/a_r"));
    // (bands finished, branches finished, points of the branch in progress,
    // iteration of the band in progress)
    let progress = |p: &Path| {
        checkpointfile::read(p).ok().map(|c| {
            (
                c.finished.len(),
                c.branches.len(),
                c.current_branch.map_or(0, |s| s.points.len()),
                c.current.map(|s| s.iteration),
            )
        })
    };
    let mut rng = Rng(17);
    // the job's tops: the first branch's steps (about 25), the other two
    // branches', then the barrier bands' iterations (from about top 130)
    for (round, k) in [pick(&mut rng, 3, 15), pick(&mut rng, 140, 300)]
        .into_iter()
        .enumerate()
    {
        let out = dir.join(format!("run{round}.h5"));
        let checkpoint = dir.join(format!("run{round}.checkpoint.h5"));
        let pause = Pause::new(&dir, &format!("pause{round}"));
        let child = pause.spawned(&mut job(&out), &format!("top:{k}"));
        let before = progress(&checkpoint).expect("the checkpoint of the top before");
        let stderr = pause.stopped_by(child, libc::SIGTERM);
        assert!(stderr.contains("continue --resume"), "{stderr}");
        let at = progress(&checkpoint).expect("the checkpoint reads back");
        println!("round {round}: SIGTERM at top {k}: (bands, branches, points, band iteration) = {at:?}, {before:?} at the top before");
        // the stop wrote the state of the top it came at, after the one before
        assert!(at != before, "{at:?}");
        if round == 0 {
            assert!(
                at.0 == 0 && at.1 == 0 && at.2 >= before.2 && at.3.is_none(),
                "in the first branch: {at:?}"
            );
        } else {
            assert!(
                at.0 >= 1 && at.1 == 3 && at.3.is_some(),
                "in a barrier band: {at:?}"
            );
        }
        assert_resumed(
            ("continue", 0),
            &checkpoint,
            None,
            (&expected, &out),
            &format!("round {round} (stopped at top {k}: {at:?})"),
        );
    }
    // a neb checkpoint is not resumed by continue
    let neb_dir = tmpdir("checkpoint-continue-neb");
    let neb_scene = self::scene(&neb_dir);
    let pause = Pause::new(&neb_dir, "pause");
    let child = pause.spawned(&mut neb(&neb_scene, &neb_dir.join("p.h5")), "top:2");
    pause.stopped_by(child, libc::SIGTERM);
    let run = bin()
        .arg("continue")
        .arg("--resume")
        .arg(neb_dir.join("p.checkpoint.h5"))
        .output()
        .unwrap();
    let stderr = assert_exit(&run, 1);
    assert!(
        stderr.contains("`neb` job") && stderr.contains("pellicle neb --resume"),
        "{stderr}"
    );
}

/// Shapes without axial symmetry resume as the axisymmetric jobs do: `neb`
/// on the small 2-D scene (a chain of four bands, about 180 iterations)
/// stopped by SIGTERM at a chosen iteration (exit 4, its checkpoint
/// readable), and `continue` of its actuation amplitude
/// (`spontaneous.around.0.cos` from 0.05 to 0.24, before its fold) stopped at
/// a chosen step, each `--resume`d to its uninterrupted file and exit status
/// (3 for the band, whose intermediate minima the mesh around the cell does
/// not resolve), every dataset and attribute to the bit but the wall times
/// (the 2-D group `around` included).
#[test]
fn sigterm_during_2d_jobs_then_resume_ends_at_the_uninterrupted_files() {
    let dir = tmpdir("checkpoint-surface");
    let scene = common::small_bent(&dir, "[checkpoint]\nevery = 1\n");
    let continued = |out: &Path| {
        let mut c = bin();
        c.arg("continue")
            .arg(&scene)
            .args(["--param", "spontaneous.around.0.cos", "--from", "0.05"])
            .args(["--to", "0.24", "--guess", "twist:2", "-o"])
            .arg(out);
        c
    };
    let mut rng = Rng(19);
    for (job, k) in [
        ("neb", pick(&mut rng, 5, 150)),
        ("continue", pick(&mut rng, 3, 8)),
    ] {
        let command = |out: &Path| match job {
            "neb" => {
                let mut c = bin();
                c.arg("neb").arg(&scene).arg("-o").arg(out);
                c
            }
            _ => continued(out),
        };
        let reference = dir.join(format!("{job}-reference.h5"));
        // the band passes minima the mesh around the cell (n_u = 8) does not
        // resolve (tests/cli_surface_neb.rs): exit 3, the file written
        let run = command(&reference).output().unwrap();
        let code = if job == "neb" {
            common::unresolved_around_stdout(&run);
            3
        } else {
            assert_exit(&run, 0);
            0
        };
        let expected = contents(&reference);
        assert!(expected.contains_key("/around/coefficients/r"), "{job}");
        let out = dir.join(format!("{job}.h5"));
        let checkpoint = dir.join(format!("{job}.checkpoint.h5"));
        let pause = Pause::new(&dir, &format!("pause-{job}"));
        let child = pause.spawned(&mut command(&out), &format!("top:{k}"));
        let stderr = pause.stopped_by(child, libc::SIGTERM);
        assert!(stderr.contains(&format!("{job} --resume")), "{stderr}");
        assert!(!out.exists() && checkpoint.exists(), "{job}");
        assert!(
            checkpointfile::read(&checkpoint).is_ok(),
            "{job}: the checkpoint reads back"
        );
        assert_resumed(
            (job, code),
            &checkpoint,
            None,
            (&expected, &out),
            &format!("2-D {job} stopped at top {k}"),
        );
    }
}

/// The rugged scene of tests/rugged.rs (`T = 1e3`, `neb.shift = 10.1`: the
/// straight band stalls and its dips seed the network), checkpointed at
/// every band iteration, in `dir`.
fn rugged(dir: &Path) -> PathBuf {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap()
            .replace("T = 1.0", "T = 1000.0")
            .replace("shift = 10.0", "shift = 10.1")
            + "\n[checkpoint]\nevery = 1\n";
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    scene
}

/// A SIGTERM while the network around the straight band's minima is built
/// (at the first iteration of its first band, the `network` pause; its
/// bands are not kept in checkpoints) stops the job there (exit 4), its
/// checkpoint holding the straight band's runs and none in progress, and
/// `--resume` (which builds the network again) ends at the uninterrupted
/// path file: `neb` on `scene`, whose straight band `did` meet the minima.
fn stopped_while_the_network_is_built(dir: &Path, scene: &Path, did: &str) {
    let reference = dir.join("reference.h5");
    let run = neb(scene, &reference).output().unwrap();
    let code = run.status.code().unwrap();
    let said = String::from_utf8_lossy(&run.stderr).to_string();
    assert!(matches!(code, 0 | 3), "{said}");
    assert!(said.contains(&format!("band: the band {did} ")), "{said}");
    let expected = contents(&reference);
    let out = dir.join("run.h5");
    let checkpoint = dir.join("run.checkpoint.h5");
    let pause = Pause::new(dir, "network");
    let child = pause.spawned(&mut neb(scene, &out), "network");
    let stderr = pause.stopped_by(child, libc::SIGTERM);
    assert!(stderr.contains("(neb.lowest_path)"), "{stderr}");
    assert!(!out.exists(), "a stopped job writes no path file");
    let c = checkpointfile::read(&checkpoint).expect("the checkpoint reads back");
    assert!(c.current.is_none(), "no band run in progress");
    assert!(!c.finished.is_empty(), "the straight band's runs are kept");
    assert_resumed(
        ("neb", code),
        &checkpoint,
        None,
        (&expected, &out),
        "stopped while the network was built",
    );
}

/// [`stopped_while_the_network_is_built`] on the rugged scene, whose
/// straight band stalls.
#[test]
fn sigterm_while_the_network_is_built_stops_the_job_and_resume_ends_at_its_path() {
    let dir = tmpdir("checkpoint-network");
    let scene = rugged(&dir);
    let did = "did not converge and its dips relax to";
    stopped_while_the_network_is_built(&dir, &scene, did);
}

/// A SIGTERM in the lowest path that follows the straight band (the rugged
/// scene of tests/rugged.rs, `T = 1e3` at `neb.shift = 10.1`, where the
/// straight band stalls and its dips seed the network) stops the job there
/// with its checkpoint (exit 4; the stop is not taken for the lowest path's
/// failure, after which the straight band's chain would be written as the
/// result), and `--resume` ends at the uninterrupted path file. The signal
/// comes at a top in the job's last band run, a leg of the lowest path:
/// the tops of the whole job and of that run are read from the
/// uninterrupted job's checkpoint at `bands-done`.
#[test]
fn sigterm_in_the_lowest_path_stops_the_job_and_resume_ends_at_its_path() {
    let dir = tmpdir("checkpoint-lowest");
    let scene = rugged(&dir);
    let reference = dir.join("reference.h5");
    let pause = Pause::new(&dir, "done");
    let child = pause.spawned(&mut neb(&scene, &reference), "bands-done");
    let c = checkpointfile::read(&dir.join("reference.checkpoint.h5")).unwrap();
    let total = progress(&dir.join("reference.checkpoint.h5")).unwrap();
    let last = c.finished.last().unwrap().iterations + 1;
    pause.go();
    let run = finished(child);
    let code = run.status.code().unwrap();
    assert!(
        matches!(code, 0 | 3),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let expected = contents(&reference);
    let f = hdf5::File::open(&reference).unwrap();
    let split: u64 = f
        .group("chain")
        .unwrap()
        .attr("split_iterations")
        .unwrap()
        .read_scalar()
        .unwrap();
    // the straight band's iterations are counted in the lowest path's
    assert!(
        split > 100,
        "the lowest path follows the straight band: {split}"
    );
    let k = total - last + 1 + (last - 1) / 2;
    println!("{total} tops in all, the last band run's {last}: the signal at top {k}");
    let out = dir.join("run.h5");
    let checkpoint = dir.join("run.checkpoint.h5");
    let pause = Pause::new(&dir, "lowest");
    let child = pause.spawned(&mut neb(&scene, &out), &format!("top:{k}"));
    pause.stopped_by(child, libc::SIGTERM);
    assert!(!out.exists(), "a stopped job writes no path file");
    // the last checkpoint is from before the signal (a leg of no band
    // iteration, started at the network's converged band, writes none)
    let at = progress(&checkpoint).expect("the checkpoint reads back");
    assert!(at < k, "checkpoint at {at}, the signal at top {k}");
    assert_resumed(
        ("neb", code),
        &checkpoint,
        None,
        (&expected, &out),
        &format!("stopped at top {k}, in the lowest path"),
    );
}
