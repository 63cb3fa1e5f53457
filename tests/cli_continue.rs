//! `pellicle continue` through the binary: exit 2 when the first branch stops
//! short, `--step`, `--max-step`, `--max-points`, `--no-switch`,
//! `--switch-all`, `--barriers`, `--checkpoint`, and nothing written after a
//! failure. Each on the default scene's compression `δ` from 0.01 (its
//! pitchfork at `δ_c = 4/101`) or the thesis's radius kinematics (1, 2, 1)
//! with its snap-throughs, at n = 16.

mod common;
use common::{assert_exit, bin, tmpdir, Pause};
use std::path::Path;

const DEFAULT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml");
const RADIUS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/configs/thesis/radius-1-2-1.toml"
);

/// `continue DEFAULT --param boundary.delta --from 0.01 --to TO` with `extra`
/// into `out`.
fn delta(to: &str, extra: &[&str], out: &Path) -> std::process::Output {
    bin()
        .args([
            "continue",
            DEFAULT,
            "--param",
            "boundary.delta",
            "--from",
            "0.01",
            "--to",
            to,
        ])
        .args(extra)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

/// One branch of a branch file: its parameter, arclength steps, unstable
/// directions and the parameters of its bifurcations.
struct Branch {
    parameter: Vec<f64>,
    step: Vec<f64>,
    unstable: Vec<f64>,
    bifurcations: Vec<f64>,
}

fn branches(path: &Path) -> Vec<Branch> {
    let f = hdf5::File::open(path).unwrap();
    let g = f.group("branches").unwrap();
    let read = |d: &str| -> Vec<f64> {
        g.dataset(d)
            .map(|d| d.read_raw().unwrap())
            .unwrap_or_default()
    };
    // the points of every branch stacked branch by branch (format 3)
    let (first, points) = (read("first_point"), read("points"));
    let (parameter, step, unstable) = (read("parameter"), read("step"), read("unstable"));
    let (of, at) = (
        read("bifurcations/branch_index"),
        read("bifurcations/parameter"),
    );
    (0..first.len())
        .map(|k| {
            let rows = first[k] as usize..(first[k] + points[k]) as usize;
            Branch {
                parameter: parameter[rows.clone()].to_vec(),
                step: step[rows.clone()].to_vec(),
                unstable: unstable[rows].to_vec(),
                bifurcations: of
                    .iter()
                    .zip(&at)
                    .filter(|(b, _)| **b == k as f64)
                    .map(|(_, p)| *p)
                    .collect(),
            }
        })
        .collect()
}

/// `--max-points 5` stops the first branch short of `--to`: exit 2 with the
/// warning, the file written with 5 points; without the cap it reaches `--to`
/// (exit 0), its steps starting at 0.02 (the default first step) and none
/// above 0.1 (the default largest).
#[test]
fn continue_exits_2_at_the_cap_on_points_and_keeps_the_default_steps() {
    let dir = tmpdir("cli-continue-cap");
    let out = dir.join("b.h5");
    let stderr = assert_exit(&delta("0.06", &["--max-points", "5"], &out), 2);
    assert!(
        stderr.contains("the branch stopped at the cap on points"),
        "{stderr}"
    );
    let b = branches(&out);
    assert_eq!(b[0].parameter.len(), 5);
    assert!(b.iter().all(|b| b.parameter.len() <= 5));
    assert!(b[0].parameter[4] < 0.06);
    assert_exit(&delta("0.06", &[], &out), 0);
    let b = branches(&out);
    assert!((b[0].parameter[b[0].parameter.len() - 1] - 0.06).abs() < 1e-12);
    assert_eq!(b[0].step[1], 0.02);
    assert!(b.iter().all(|b| b.step.iter().all(|s| *s <= 0.1 + 1e-15)));
}

/// `--step 0.005 --max-step 0.01`: the first step is 0.005 and none is above
/// 0.01, so the branch takes more points to the same end.
#[test]
fn continue_step_and_max_step_set_the_arclength_steps() {
    let dir = tmpdir("cli-continue-step");
    let (coarse, fine) = (dir.join("coarse.h5"), dir.join("fine.h5"));
    assert_exit(&delta("0.06", &["--no-switch"], &coarse), 0);
    assert_exit(
        &delta(
            "0.06",
            &["--no-switch", "--step", "0.005", "--max-step", "0.01"],
            &fine,
        ),
        0,
    );
    let (c, f) = (&branches(&coarse)[0], &branches(&fine)[0]);
    println!("steps {:?} … and {:?} …", &c.step[..4], &f.step[..4]);
    assert_eq!(f.step[1], 0.005);
    assert!(f.step.iter().all(|s| *s <= 0.01 + 1e-15), "{:?}", f.step);
    assert!(
        f.step.iter().any(|s| (*s - 0.01).abs() < 1e-12),
        "the largest step is reached"
    );
    assert!(c.step.iter().any(|s| *s > 0.01));
    assert!(f.parameter.len() > 2 * c.parameter.len());
    assert_eq!(
        f.parameter[f.parameter.len() - 1],
        c.parameter[c.parameter.len() - 1]
    );
}

/// Which branch points get side branches: by default those where a minimum
/// loses stability (on `δ` up to 0.3 the compressed branch has four branch
/// points, the first at the pitchfork, where it is a minimum: two side
/// branches, from there); `--switch-all` every one (two side branches each,
/// each starting at its branch point); `--no-switch` none.
#[test]
fn continue_no_switch_and_switch_all_choose_the_branch_points_followed() {
    let dir = tmpdir("cli-continue-switch");
    let out = dir.join("b.h5");
    assert_exit(&delta("0.3", &[], &out), 0);
    let default = branches(&out);
    let points = &default[0].bifurcations;
    println!("branch points at {points:?}");
    assert_eq!(points.len(), 4);
    assert!((points[0] - 4.0 / 101.0).abs() < 1e-8);
    assert_eq!(default.len(), 3);
    let starts = |b: &[Branch]| -> Vec<f64> { b[1..].iter().map(|b| b.parameter[0]).collect() };
    for s in starts(&default) {
        assert!((s - points[0]).abs() < 1e-12, "{s}");
    }
    // stable before the first branch point, unstable after it
    let first = &default[0];
    for (p, u) in first.parameter.iter().zip(&first.unstable) {
        if (p - points[0]).abs() > 1e-9 {
            assert_eq!(*u == 0.0, *p < points[0], "{p}: {u}");
        }
    }
    assert_exit(&delta("0.3", &["--switch-all"], &out), 0);
    let all = branches(&out);
    assert_eq!(all.len(), 1 + 2 * points.len());
    for (k, s) in starts(&all).iter().enumerate() {
        assert!((s - points[k / 2]).abs() < 1e-12, "branch {}: {s}", k + 1);
    }
    assert_exit(&delta("0.3", &["--no-switch"], &out), 0);
    assert_eq!(branches(&out).len(), 1);
    // the two options exclude each other
    let run = bin()
        .args([
            "continue",
            DEFAULT,
            "--param",
            "boundary.delta",
            "--to",
            "0.1",
            "--no-switch",
            "--switch-all",
        ])
        .output()
        .unwrap();
    assert_exit(&run, 2);
}

/// `--barriers N`: on the radius kinematics' two snap-throughs, no barrier
/// rows with 0, two per snap-through with 2 (each a first-order band at a
/// parameter before its fold, the forward barrier falling toward the fold).
#[test]
fn continue_barriers_sets_the_bands_per_snap_through() {
    let dir = tmpdir("cli-continue-barriers");
    let rows = |n: &str| {
        let out = dir.join(format!("r{n}.h5"));
        let run = bin()
            .args([
                "continue",
                RADIUS,
                "--param",
                "boundary.R_base",
                "--to",
                "2.3",
                "--barriers",
                n,
                "-o",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert_exit(&run, 0);
        let f = hdf5::File::open(&out).unwrap();
        let j = f.group("jumps").unwrap();
        let folds: Vec<f64> = j.dataset("fold").unwrap().read_raw().unwrap();
        // every jump's barrier rows stacked jump by jump (format 3)
        let b = j.group("barriers").unwrap();
        let read = |d: &str| -> Vec<f64> { b.dataset(d).unwrap().read_raw().unwrap() };
        let of = read("jump_index");
        let (parameter, forward, first) = (read("parameter"), read("forward"), read("first_order"));
        let mine = |k: usize, v: &[f64]| -> Vec<f64> {
            of.iter()
                .zip(v)
                .filter(|(j, _)| **j == k as f64)
                .map(|(_, x)| *x)
                .collect()
        };
        folds
            .iter()
            .enumerate()
            .map(|(k, fold)| {
                (
                    *fold,
                    mine(k, &parameter),
                    mine(k, &forward),
                    mine(k, &first),
                )
            })
            .collect::<Vec<_>>()
    };
    let none = rows("0");
    assert_eq!(none.len(), 2);
    assert!(none.iter().all(|(_, p, _, _)| p.is_empty()));
    let two = rows("2");
    for (fold, p, forward, first) in &two {
        println!("fold at {fold}: barrier rows at {p:?}: {forward:?}");
        assert_eq!(p.len(), 2);
        assert!(first.iter().all(|f| *f == 1.0));
        // before the fold (the parameter grows toward it)
        assert!(p.iter().all(|x| x < fold), "{p:?} against the fold {fold}");
        assert!(forward.iter().all(|b| *b > 0.0));
        // the barrier vanishes toward the fold: the row nearer it is lower
        let (near, far) = if p[0] > p[1] { (0, 1) } else { (1, 0) };
        assert!(forward[near] < forward[far], "{forward:?}");
    }
}

/// `--checkpoint FILE`: a SIGTERM at a branch step writes the checkpoint there
/// (not beside the output), of a `continue` job, with the branch in progress;
/// `continue --resume FILE` removes it and writes the uninterrupted job's
/// branch file.
#[test]
fn continue_checkpoint_writes_the_job_at_the_path_named() {
    use pellicle::files::checkpointfile::{self, Job};
    let dir = tmpdir("cli-continue-checkpoint");
    let (reference, out, ck) = (
        dir.join("reference.h5"),
        dir.join("b.h5"),
        dir.join("elsewhere/ck.h5"),
    );
    assert_exit(&delta("0.06", &[], &reference), 0);
    let pause = Pause::new(&dir, "pause");
    let mut child = pause
        .at(&mut bin(), "top:4")
        .args([
            "continue",
            DEFAULT,
            "--param",
            "boundary.delta",
            "--from",
            "0.01",
            "--to",
            "0.06",
            "-o",
        ])
        .arg(&out)
        .arg("--checkpoint")
        .arg(&ck)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    pause.wait(&mut child);
    pause.signal(&mut child, libc::SIGTERM, 1);
    pause.go();
    let stderr = assert_exit(&common::finished(child), 4);
    assert!(stderr.contains("continue --resume"), "{stderr}");
    assert!(!out.exists() && !dir.join("b.checkpoint.h5").exists());
    let c = checkpointfile::read(&ck).unwrap();
    let Job::Continue(j) = &c.job else {
        panic!("a continue job")
    };
    assert_eq!(
        (j.request.key.as_str(), j.request.to, j.request.from),
        ("boundary.delta", 0.06, Some(0.01))
    );
    assert_eq!(j.output, out);
    assert!(c.current_branch.is_some() && c.branches.is_empty());
    let run = bin()
        .args(["continue", "--resume"])
        .arg(&ck)
        .output()
        .unwrap();
    assert_exit(&run, 0);
    assert!(!ck.exists());
    let reference = common::contents::contents(&reference);
    common::contents::same_contents(&reference, &out, "the resumed branch file");
}

/// A job that fails (its guess has no shape: a neck deeper than the radius;
/// its parameter no numeric key) exits 1 naming why, writes no branch file,
/// leaves an existing one as it was and keeps no checkpoint.
#[test]
fn continue_writes_nothing_after_a_failure() {
    let dir = tmpdir("cli-continue-fail");
    let out = dir.join("b.h5");
    std::fs::write(&out, "old").unwrap();
    for (extra, why) in [
        (
            vec![
                "--param",
                "boundary.delta",
                "--to",
                "0.1",
                "--guess",
                "bulge:-1.5",
            ],
            "bulge:-1.5",
        ),
        (
            vec!["--param", "moduli.stiffness", "--to", "0.1"],
            "moduli.stiffness",
        ),
    ] {
        let run = bin()
            .arg("continue")
            .arg(DEFAULT)
            .args(&extra)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        let stderr = assert_exit(&run, 1);
        assert!(stderr.contains(why), "{stderr}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        assert_eq!(left, ["b.h5"], "{extra:?}");
    }
}
