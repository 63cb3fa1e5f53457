//! `pellicle sweep` (issue 15): points of a product or zipped grid, each a
//! process, named by the hash of its scene; resumable, sharded, failures
//! recorded without stopping the others; the summary against direct runs.

mod common;

use pellicle::sweep::plan::{hash, Sweep};
use pellicle::sweep::run::Shard;
use std::path::Path;

/// A sweep file in `dir` over the default scene with `axes` (TOML lines).
fn sweep_file(dir: &Path, name: &str, guess: &str, grid: &str, axes: &str) -> std::path::PathBuf {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/default.toml");
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "scene = {scene:?}\njob = \"relax\"\noutput = {name:?}\ngrid = {grid:?}\nguess = {guess:?}\n[axes]\n{axes}\n"
        ),
    )
    .unwrap();
    path
}

fn sweep(args: &[&str], file: &Path) -> (i32, String) {
    let out = common::bin()
        .arg("sweep")
        .arg(file)
        .args(args)
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code().unwrap_or(-1), text)
}

/// `(index, status, energy)` of each row of a relax sweep's summary.
fn summary(path: &Path) -> Vec<(f64, f64, f64)> {
    let f = hdf5::File::open(path).unwrap();
    let col = |n: &str| f.dataset(n).unwrap().read_raw::<f64>().unwrap();
    let (i, s, e) = (col("index"), col("status"), col("energy"));
    (0..i.len()).map(|k| (i[k], s[k], e[k])).collect()
}

const AXES: &str =
    "\"boundary.delta\" = [0.3, 0.5]\n\"moduli.T\" = { from = 1.0, to = 2.0, steps = 2 }";

#[test]
fn a_product_sweep_agrees_with_direct_relaxations_and_resumes() {
    let dir = common::tmpdir("sweep-product");
    let file = sweep_file(&dir, "grid", "twist:2", "product", AXES);
    let (code, text) = sweep(&["--jobs", "2"], &file);
    assert_eq!(code, 0, "{text}");
    let s = Sweep::load(&file).unwrap();
    assert_eq!(s.points.len(), 4);
    let rows = summary(&s.output.join("summary.h5"));
    for (p, row) in s.points.iter().zip(&rows) {
        // the point's scene: the base with its axis values, named by its hash
        assert_eq!(p.scene.boundary.top[2], Some(p.scene.l0 - p.values[0]));
        assert_eq!(p.scene.moduli.t, p.values[1]);
        let stored = std::fs::read_to_string(s.output.join(format!("{}.toml", p.name()))).unwrap();
        assert_eq!(hash(&stored), p.hash);
        let (_, rel) = common::relax(&p.scene, "twist:2".parse().unwrap());
        assert_eq!(row.1, 0.0);
        assert!(
            (row.2 - rel.energy).abs() < 1e-10 * rel.energy,
            "{} against {}",
            row.2,
            rel.energy
        );
    }
    // a rerun runs nothing and leaves the points' files as they were: every
    // file dated back (so that a rewrite, even within the file system's time
    // granularity, shows as a new date), then the same file (inode), date and
    // bytes after the rerun; the summary is written again, equal
    let old = std::time::UNIX_EPOCH + std::time::Duration::from_secs(1_000_000_000);
    let files = || -> std::collections::BTreeMap<String, (u64, std::time::SystemTime, Vec<u8>)> {
        use std::os::unix::fs::MetadataExt;
        std::fs::read_dir(&s.output)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.file_name().unwrap() != "summary.h5")
            .map(|p| {
                let m = std::fs::metadata(&p).unwrap();
                let name = p.file_name().unwrap().to_string_lossy().to_string();
                (
                    name,
                    (m.ino(), m.modified().unwrap(), std::fs::read(&p).unwrap()),
                )
            })
            .collect()
    };
    for p in std::fs::read_dir(&s.output).unwrap() {
        let f = std::fs::File::options()
            .append(true)
            .open(p.unwrap().path())
            .unwrap();
        f.set_modified(old).unwrap();
    }
    let before = files();
    assert!(before.len() >= 4 * 3, "{:?}", before.keys());
    assert!(before.values().all(|(_, t, _)| *t == old));
    let (code, text) = sweep(&[], &file);
    assert_eq!(code, 0);
    assert!(text.contains("ran 0 points (4 skipped as done)"), "{text}");
    let after = files();
    assert_eq!(
        after.keys().collect::<Vec<_>>(),
        before.keys().collect::<Vec<_>>()
    );
    for (name, was) in &before {
        assert!(after[name] == *was, "{name} was touched by the rerun");
    }
    assert_eq!(summary(&s.output.join("summary.h5")), rows);
    let result = s.output.join(format!("{}.h5", s.points[0].name()));
    // a result removed is redone, and only it
    std::fs::remove_file(&result).unwrap();
    let (_, text) = sweep(&["--status"], &file);
    assert!(
        text.contains("3 of 4 points done, 1 missing") && text.contains("missing: [0]"),
        "{text}"
    );
    let (_, text) = sweep(&[], &file);
    assert!(text.contains("ran 1 points (3 skipped as done)"), "{text}");
    assert_eq!(summary(&s.output.join("summary.h5")), rows);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn shards_together_give_the_whole_sweep() {
    let dir = common::tmpdir("sweep-shards");
    let whole = sweep_file(&dir, "whole", "twist:2", "product", AXES);
    let parts = sweep_file(&dir, "parts", "twist:2", "product", AXES);
    assert_eq!(sweep(&["--jobs", "2"], &whole).0, 0);
    let (code, text) = sweep(&["--shard", "0/2"], &parts);
    assert_eq!(code, 0, "{text}");
    assert!(
        text.contains("2 of 4 points done, 2 missing") && text.contains("missing: [1, 3]"),
        "{text}"
    );
    assert_eq!(sweep(&["--shard", "1/2"], &parts).0, 0);
    let (_, text) = sweep(&["--merge"], &parts);
    assert!(text.contains("4 of 4 points done"), "{text}");
    let (a, b) = (
        summary(&dir.join("whole/summary.h5")),
        summary(&dir.join("parts/summary.h5")),
    );
    assert_eq!(a, b);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failing_point_is_recorded_and_the_others_run() {
    let dir = common::tmpdir("sweep-fail");
    // a neck of 0.8 is too deep for R0 = 0.5
    let file = sweep_file(
        &dir,
        "f",
        "bulge:-0.8",
        "zip",
        "\"geometry.R0\" = [1.0, 0.5, 1.0]\n\"moduli.T\" = [1.0, 1.0, 2.0]",
    );
    let (code, text) = sweep(&[], &file);
    assert_eq!(code, 2, "{text}");
    assert!(
        text.contains("2 of 3 points done, 0 missing, 1 failed"),
        "{text}"
    );
    let f = hdf5::File::open(dir.join("f/summary.h5")).unwrap();
    let status: Vec<f64> = f.dataset("status").unwrap().read_raw().unwrap();
    assert_eq!(status, [0.0, 1.0, 0.0]);
    let done: Vec<u8> = f.dataset("done").unwrap().read_raw().unwrap();
    assert_eq!(done, [1, 0, 1]);
    let reasons: Vec<hdf5::types::VarLenUnicode> = f.dataset("reason").unwrap().read_raw().unwrap();
    assert!(
        reasons[1].as_str().contains("the radius would be"),
        "{}",
        reasons[1]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_sweeps_are_refused_naming_the_key_before_anything_runs() {
    let dir = common::tmpdir("sweep-bad");
    for (name, grid, axes, expected) in [
        (
            "zip",
            "zip",
            "\"moduli.T\" = [1.0, 2.0]\n\"moduli.B1\" = [1.0]",
            "axes.moduli.T",
        ),
        (
            "unknown",
            "product",
            "\"moduli.nope\" = [1.0]",
            "moduli.nope",
        ),
        (
            "negative",
            "product",
            "\"moduli.T\" = [1.0, -1.0]",
            "moduli.T",
        ),
        (
            "table",
            "product",
            "\"solver.max_iter\" = [10.0]",
            "solver.max_iter",
        ),
        (
            "steps",
            "product",
            "\"moduli.T\" = { from = 1.0, to = 2.0, steps = 0 }",
            "steps",
        ),
    ] {
        let file = sweep_file(&dir, name, "compressed", grid, axes);
        let (code, text) = sweep(&[], &file);
        assert_eq!(code, 1, "{name}: {text}");
        assert!(text.contains(expected), "{name}: {text}");
        assert!(
            !dir.join(name).exists(),
            "{name}: the sweep's folder was made"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_slurm_array_task_takes_its_share() {
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    };
    assert!(Shard::from_slurm(env(&[])).is_none());
    let s = Shard::from_slurm(env(&[
        ("SLURM_ARRAY_TASK_ID", "5"),
        ("SLURM_ARRAY_TASK_MIN", "4"),
        ("SLURM_ARRAY_TASK_MAX", "7"),
    ]));
    assert_eq!(s.unwrap().unwrap(), Shard { index: 1, count: 4 });
    let s = Shard::from_slurm(env(&[
        ("SLURM_ARRAY_TASK_ID", "2"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ]));
    assert_eq!(s.unwrap().unwrap(), Shard { index: 2, count: 3 });
    assert!(Shard::from_slurm(env(&[
        ("SLURM_ARRAY_TASK_ID", "9"),
        ("SLURM_ARRAY_TASK_COUNT", "3")
    ]))
    .unwrap()
    .is_err());
    assert!(Shard::parse("2/2").is_err() && Shard::parse("x").is_err());
    assert_eq!(Shard::parse("1/3").unwrap(), Shard { index: 1, count: 3 });
    let sh = Shard { index: 1, count: 3 };
    assert_eq!(
        (0..7).filter(|&i| sh.contains(i)).collect::<Vec<_>>(),
        [1, 4]
    );
}

#[test]
fn a_neb_sweep_records_the_barriers() {
    let dir = common::tmpdir("sweep-neb");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/default.toml");
    let file = dir.join("neb.toml");
    std::fs::write(
        &file,
        format!(
            "scene = {scene:?}\njob = \"neb\"\noutput = \"neb\"\n[axes]\n\"moduli.T\" = [1.0]\n"
        ),
    )
    .unwrap();
    let (code, text) = sweep(&[], &file);
    assert_eq!(code, 0, "{text}");
    let f = hdf5::File::open(dir.join("neb/summary.h5")).unwrap();
    let forward: Vec<f64> = f.dataset("forward_barrier").unwrap().read_raw().unwrap();
    // the barrier of a band between the same endpoints run directly
    let direct = common::band(&common::config("default"), "twist:2", "twist:-2")
        .profile
        .forward_barrier;
    assert!(
        (forward[0] - direct).abs() < 1e-9 * direct,
        "{forward:?} against {direct}"
    );
    // a guess belongs to relax only
    std::fs::write(&file, format!("scene = {scene:?}\njob = \"neb\"\noutput = \"neb\"\nguess = \"twist:1\"\n[axes]\n\"moduli.T\" = [1.0]\n")).unwrap();
    let (code, text) = sweep(&[], &file);
    assert!(code == 1 && text.contains("guess"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGTERM (as Slurm sends before a time limit) stops a sweep: no further point
/// starts, the running job is killed and leaves no temporary file, the summary
/// is written, and the exit status is 4; a rerun finishes the sweep.
#[test]
fn sigterm_stops_a_sweep_which_a_rerun_finishes() {
    let dir = common::tmpdir("sweep-sigterm");
    let scene = dir.join("scene.toml");
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap();
    std::fs::write(&scene, text.replace("n = 16", "n = 64")).unwrap();
    let file = dir.join("slow.toml");
    std::fs::write(&file, "scene = \"scene.toml\"\njob = \"neb\"\noutput = \"slow\"\n[axes]\n\"moduli.T\" = [1.0, 1.1, 1.2, 1.3]\n").unwrap();
    // the first point's job pauses at its third band iteration (the sweep
    // passes its environment on), and the sweep gets SIGTERM there
    let pause = common::Pause::new(&dir, "pause");
    let mut child = pause
        .at(&mut common::bin(), "top:3")
        .arg("sweep")
        .arg(&file)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    pause.wait(&mut child);
    let sweep_pid = child.id();
    // acknowledged by the job: the sweep passed the signal on
    pause.signal_to(&mut child, sweep_pid, libc::SIGTERM, 1);
    pause.go();
    let out = common::finished(child);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(4), "{stdout}");
    assert!(stdout.contains("stopped by a signal"), "{stdout}");
    assert!(dir.join("slow/summary.h5").exists());
    // no further point started: one log, of the stopped point, which stays
    // missing
    let logs = std::fs::read_dir(dir.join("slow"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "log")
        })
        .count();
    assert_eq!(logs, 1, "{stdout}");
    assert!(stdout.contains("0 of 4 points done, 4 missing"), "{stdout}");
    let names: Vec<String> = std::fs::read_dir(dir.join("slow"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert!(!names.iter().any(|n| n.contains(".tmp")), "{names:?}");
    let (code, text) = sweep(&["--status"], &file);
    assert_eq!(code, 0);
    assert!(text.contains("missing"), "{text}");
    let (code, text) = sweep(&[], &file);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("4 of 4 points done"), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A neb point stopped mid-band by the sweep's SIGTERM keeps its checkpoint;
/// `--status` lists it as resumable, and the rerun resumes its job from the
/// checkpoint to the barrier of the point's job run without a stop, to the bit.
#[test]
fn a_stopped_neb_point_resumes_from_its_checkpoint() {
    let dir = common::tmpdir("sweep-resume");
    let scene = dir.join("scene.toml");
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap()
            .replace("n = 16", "n = 256")
            + "\n[checkpoint]\nevery = 1\n";
    std::fs::write(&scene, text).unwrap();
    let file = dir.join("resume.toml");
    std::fs::write(
        &file,
        "scene = \"scene.toml\"\njob = \"neb\"\noutput = \"resume\"\n[axes]\n\"moduli.T\" = [1.0]\n",
    )
    .unwrap();
    // the point's job pauses at the top of its 20th band iteration, where the
    // sweep gets SIGTERM and passes it on
    let pause = common::Pause::new(&dir, "pause");
    let mut child = pause
        .at(&mut common::bin(), "top:20")
        .arg("sweep")
        .arg(&file)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    pause.wait(&mut child);
    let sweep_pid = child.id();
    pause.signal_to(&mut child, sweep_pid, libc::SIGTERM, 1);
    pause.go();
    let out = common::finished(child);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(4), "{stdout}");
    let at = std::fs::read_dir(dir.join("resume"))
        .unwrap()
        .map(|f| f.unwrap().path())
        .find(|p| p.to_string_lossy().ends_with(".checkpoint.h5"))
        .expect("the stopped point's checkpoint");
    // stopped mid-band, at the top the signal came at
    let c = pellicle::files::checkpointfile::read(&at).unwrap();
    assert_eq!(
        c.finished.iter().map(|b| b.iterations + 1).sum::<usize>()
            + c.current.as_ref().map_or(0, |s| s.iteration),
        19
    );
    assert!(at.exists(), "the stopped point keeps its checkpoint");
    let (code, text) = sweep(&["--status"], &file);
    assert_eq!(code, 0);
    assert!(
        text.contains("resumable from their checkpoints: [0]"),
        "{text}"
    );
    let (code, text) = sweep(&[], &file);
    assert_eq!(code, 0, "{text}");
    let name = at
        .file_name()
        .unwrap()
        .to_string_lossy()
        .replace(".checkpoint.h5", "");
    let log = std::fs::read_to_string(dir.join(format!("resume/{name}.log"))).unwrap();
    assert!(log.contains("resuming from"), "{log}");
    assert!(!at.exists(), "the finished point's checkpoint is removed");
    // the point's job run directly, without a stop
    let direct = dir.join("direct.h5");
    let run = common::bin()
        .arg("neb")
        .arg(dir.join(format!("resume/{name}.toml")))
        .arg("-o")
        .arg(&direct)
        .output()
        .unwrap();
    common::assert_exit(&run, 0);
    let barrier = |p: &Path| -> Vec<f64> {
        let f = hdf5::File::open(p).unwrap();
        ["forward_barrier", "backward_barrier"]
            .iter()
            .map(|a| f.attr(a).unwrap().read_scalar::<f64>().unwrap())
            .collect()
    };
    assert_eq!(
        barrier(&dir.join(format!("resume/{name}.h5"))),
        barrier(&direct)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A `continue` sweep in `T`: each point's first branch point is the closed
/// form `δ_c = L0 T/(K_rod R0² + T)` (tests/continuation.rs), and a rerun
/// finds every point done (its branch file keeps the scene as given).
#[test]
fn a_continue_sweep_locates_each_points_pitchfork() {
    let dir = common::tmpdir("sweep-continue");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/default.toml");
    let file = dir.join("c.toml");
    std::fs::write(
        &file,
        format!(
            "scene = {scene:?}\njob = \"continue\"\noutput = \"c\"\ncontinue = {{ param = \"boundary.delta\", to = 0.1, from = 0.01 }}\n[axes]\n\"moduli.T\" = [1.0, 2.0]\n"
        ),
    )
    .unwrap();
    let (code, text) = sweep(&["--jobs", "2"], &file);
    assert_eq!(code, 0, "{text}");
    let s = Sweep::load(&file).unwrap();
    for p in &s.points {
        let t = p.values[0];
        let f = hdf5::File::open(s.output.join(format!("{}.h5", p.name()))).unwrap();
        let at: Vec<f64> = f
            .dataset("branches/bifurcations/parameter")
            .unwrap()
            .read_raw()
            .unwrap();
        let closed = 4.0 * t / (100.0 + t);
        assert!(
            (at[0] - closed).abs() < 1e-8,
            "T = {t}: {} against {closed}",
            at[0]
        );
    }
    let (_, text) = sweep(&[], &file);
    assert!(text.contains("ran 0 points (2 skipped as done)"), "{text}");
    // the [continue] table belongs to job = "continue" only, and its parameter is no axis
    for (job, table, axis, expected) in [
        (
            "relax",
            "continue = { param = \"boundary.delta\", to = 0.1 }\n",
            "moduli.T",
            "only used by job",
        ),
        ("continue", "", "moduli.T", "needs a [continue] table"),
        (
            "continue",
            "continue = { param = \"moduli.T\", to = 2.0 }\n",
            "moduli.T",
            "also an axis",
        ),
    ] {
        std::fs::write(&file, format!("scene = {scene:?}\njob = {job:?}\noutput = \"x\"\n{table}[axes]\n{axis:?} = [1.0]\n")).unwrap();
        let (code, text) = sweep(&[], &file);
        assert!(code == 1 && text.contains(expected), "{job}: {text}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
