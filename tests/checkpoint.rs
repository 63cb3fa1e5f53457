//! Checkpoints of `pellicle neb` and `continue`: SIGTERM at a random band
//! iteration (branch step) stops the job with a checkpoint (exit 4), and
//! `--resume` (once with one thread) ends at the uninterrupted job's path
//! (branch) file, every dataset equal to the bit but the wall times; a SIGKILL at a random moment while
//! checkpoints are written every iteration leaves the previous checkpoint
//! whole, and the job resumes from it to the same file; bad checkpoint keys
//! and files are refused with their names.

mod common;
use common::{assert_exit, bin, tmpdir, Rng};
use pellicle::files::checkpointfile;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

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

/// Every dataset of the HDF5 file `path` by its full name, but the wall times.
fn datasets(path: &Path) -> BTreeMap<String, Vec<f64>> {
    fn walk(g: &hdf5::Group, at: &str, out: &mut BTreeMap<String, Vec<f64>>) {
        for name in g.member_names().unwrap() {
            let full = format!("{at}/{name}");
            if let Ok(d) = g.dataset(&name) {
                if let Ok(v) = d.read_raw::<f64>() {
                    out.insert(full, v);
                }
            } else if let Ok(sub) = g.group(&name) {
                walk(&sub, &full, out);
            }
        }
    }
    let f = hdf5::File::open(path).unwrap();
    let mut out = BTreeMap::new();
    walk(&f, "", &mut out);
    out.retain(|k, _| !k.ends_with("/seconds"));
    out
}

/// Asserts that the file `out` has the datasets `expected`, each equal to the
/// bit (`what` names the run in a failure).
fn same_datasets(expected: &BTreeMap<String, Vec<f64>>, out: &Path, what: &str) {
    let got = datasets(out);
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        expected.keys().collect::<Vec<_>>(),
        "{what}"
    );
    for (k, v) in expected {
        assert!(got[k] == *v, "{what}: `{k}` differs");
    }
}

/// Band iterations done so far according to the checkpoint at `path` (none
/// while it cannot be read).
fn progress(path: &Path) -> Option<usize> {
    let c = checkpointfile::read(path).ok()?;
    Some(
        c.finished.iter().map(|b| b.iterations + 1).sum::<usize>()
            + c.current.map_or(0, |s| s.iteration),
    )
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(child.id().to_string())
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -{sig}");
}

/// Waits for `child` at most a minute.
fn wait(mut child: Child) -> std::process::Output {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(t0.elapsed() < Duration::from_secs(60), "the job hangs");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.wait_with_output().unwrap()
}

/// Waits (at most a minute) for the checkpoint `path` to appear; the moment
/// it did.
fn first_checkpoint(path: &Path) -> Instant {
    let t0 = Instant::now();
    while !path.exists() {
        assert!(t0.elapsed() < Duration::from_secs(60), "no checkpoint");
        std::thread::sleep(Duration::from_millis(1));
    }
    Instant::now()
}

/// Resumes the `job` stopped in `checkpoint` (with `threads` threads where
/// given) and asserts that it ends well, removes its checkpoint and writes
/// `out` with the datasets `expected` (`what` names the run in a failure).
fn assert_resumed(
    job: &str,
    checkpoint: &Path,
    threads: Option<&str>,
    (expected, out): (&BTreeMap<String, Vec<f64>>, &Path),
    what: &str,
) {
    let mut c = bin();
    c.arg(job).arg("--resume").arg(checkpoint);
    if let Some(n) = threads {
        c.env("RAYON_NUM_THREADS", n);
    }
    assert_exit(&c.output().unwrap(), 0);
    assert!(
        !checkpoint.exists(),
        "{what}: the resumed job removes its checkpoint"
    );
    same_datasets(expected, out, what);
}

fn resume(checkpoint: &Path) -> std::process::Output {
    bin()
        .arg("neb")
        .arg("--resume")
        .arg(checkpoint)
        .output()
        .unwrap()
}

#[test]
fn sigterm_at_a_random_iteration_then_resume_ends_at_the_uninterrupted_path() {
    let dir = tmpdir("checkpoint-term");
    let scene = scene(&dir);
    let reference = dir.join("reference.h5");
    assert_exit(&neb(&scene, &reference).output().unwrap(), 0);
    assert!(
        !dir.join("reference.checkpoint.h5").exists(),
        "a finished job removes its checkpoint"
    );
    let expected = datasets(&reference);
    let mut rng = Rng(15);
    for round in 0..3 {
        let out = dir.join(format!("run{round}.h5"));
        let checkpoint = dir.join(format!("run{round}.checkpoint.h5"));
        let target = 2 + ((rng.next() + 1.0) * 30.0) as usize;
        let child = neb(&scene, &out)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        while progress(&checkpoint).is_none_or(|k| k < target) {
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "no checkpoint at {target}"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        signal(&child, "TERM");
        let stopped = wait(child);
        let stderr = assert_exit(&stopped, 4);
        assert!(stderr.contains("--resume"), "{stderr}");
        assert!(!out.exists(), "a stopped job writes no path file");
        let at = progress(&checkpoint).expect("the checkpoint reads back");
        assert!(
            at >= target,
            "stopped at {at}, before the signal at {target}"
        );
        // the last round resumes with one thread: the images' evaluations are
        // ordered, so the band does not depend on the number of threads
        let threads = (round == 2).then_some("1");
        assert_resumed(
            "neb",
            &checkpoint,
            threads,
            (&expected, &out),
            &format!("round {round} (stopped at iteration {at})"),
        );
        println!(
            "round {round}: SIGTERM after iteration {target}, stopped at {at}, resumed to the bit"
        );
    }
}

#[test]
fn sigkill_while_checkpoints_are_written_leaves_the_previous_one_whole() {
    let dir = tmpdir("checkpoint-kill");
    let scene = scene(&dir);
    let reference = dir.join("reference.h5");
    // how long the bands take: from the first checkpoint to the end
    let child = neb(&scene, &reference)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let first = first_checkpoint(&dir.join("reference.checkpoint.h5"));
    assert_exit(&wait(child), 0);
    let bands = first.elapsed();
    let expected = datasets(&reference);
    let mut rng = Rng(16);
    let mut resumed_runs = 0;
    for round in 0..8 {
        if resumed_runs == 4 {
            break;
        }
        let out = dir.join(format!("run{round}.h5"));
        let checkpoint = dir.join(format!("run{round}.checkpoint.h5"));
        let child = neb(&scene, &out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // once the first checkpoint exists, a random moment of the bands' time:
        // checkpoints are written every iteration, so most moments fall during
        // or between writes
        first_checkpoint(&checkpoint);
        std::thread::sleep(bands.mul_f64(0.45 * (rng.next() + 1.0)));
        signal(&child, "KILL");
        let killed = wait(child);
        if killed.status.code() == Some(0) {
            // the job had finished: no moment to test
            continue;
        }
        assert_eq!(killed.status.code(), None, "killed by the signal");
        let c = checkpointfile::read(&checkpoint).expect("the last checkpoint reads back whole");
        let r = resume(&checkpoint);
        assert_exit(&r, 0);
        let got = datasets(&out);
        for (k, v) in &expected {
            assert!(
                got.get(k) == Some(v),
                "round {round}: `{k}` differs after the resume"
            );
        }
        resumed_runs += 1;
        println!(
            "round {round}: SIGKILL with {} band run(s) finished, resumed to the bit",
            c.finished.len()
        );
    }
    assert_eq!(resumed_runs, 4);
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
/// a checkpoint every band iteration and branch step: SIGTERM while the first
/// branch is followed, and while the barrier bands run; `--resume` ends at
/// the uninterrupted job's branch file, every dataset to the bit.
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
    let expected = datasets(&reference);
    // (bands finished, branches finished, points of the branch in progress)
    let progress = |p: &Path| {
        checkpointfile::read(p).ok().map(|c| {
            (
                c.finished.len(),
                c.branches.len(),
                c.current_branch.map_or(0, |s| s.points.len()),
            )
        })
    };
    let mut rng = Rng(17);
    type Reached = Box<dyn Fn((usize, usize, usize)) -> bool>;
    let targets: [Reached; 2] = [
        {
            let k = 3 + ((rng.next() + 1.0) * 8.0) as usize;
            Box::new(move |(_, branches, points)| branches > 0 || points >= k)
        },
        {
            let k = 2 + ((rng.next() + 1.0) * 5.0) as usize;
            Box::new(move |(bands, _, _)| bands >= k)
        },
    ];
    for (round, reached) in targets.iter().enumerate() {
        let out = dir.join(format!("run{round}.h5"));
        let checkpoint = dir.join(format!("run{round}.checkpoint.h5"));
        let child = job(&out)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        while !progress(&checkpoint).is_some_and(reached) {
            assert!(t0.elapsed() < Duration::from_secs(60), "no checkpoint");
            std::thread::sleep(Duration::from_millis(1));
        }
        signal(&child, "TERM");
        let stderr = assert_exit(&wait(child), 4);
        assert!(stderr.contains("continue --resume"), "{stderr}");
        let at = progress(&checkpoint).expect("the checkpoint reads back");
        assert_resumed(
            "continue",
            &checkpoint,
            None,
            (&expected, &out),
            &format!("round {round} (stopped at {at:?})"),
        );
        println!(
            "round {round}: stopped at (bands, branches, points) = {at:?}, resumed to the bit"
        );
    }
    // a neb checkpoint is not resumed by continue
    let neb_dir = tmpdir("checkpoint-continue-neb");
    let neb_scene = self::scene(&neb_dir);
    let child = neb(&neb_scene, &neb_dir.join("p.h5"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    first_checkpoint(&neb_dir.join("p.checkpoint.h5"));
    signal(&child, "TERM");
    let _ = wait(child);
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
