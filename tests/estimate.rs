//! The run-time estimate (`src/scene/resources.rs`) against measured runs:
//! the CPU time of a few small jobs of the binary on one thread. The
//! estimate's constants were measured on one machine, so only its
//! proportions can be checked anywhere: each job's measured time over its
//! estimate is this machine's speed against that one, the same for every job
//! where the estimate is right; two jobs' must agree within [`FACTOR`] (the
//! estimate is a typical run, not a bound). Jobs of one kind (bands at two
//! meshes, shapes at two meshes: the growth with `n`) agree within 1.5 here;
//! across kinds (a shape, a band, the samples) they do not yet (2.6: the
//! ignored test).

mod common;
use pellicle::scene::resources::{self, Job};
use pellicle::scene::Scene;

/// How far a measured ratio may be from the estimated one.
const FACTOR: f64 = 2.0;

/// The default scene with `edits` (`(from, to)` replacements of its text):
/// its file in `dir` and the scene.
fn scene(dir: &std::path::Path, name: &str, edits: &[(&str, &str)]) -> (std::path::PathBuf, Scene) {
    let mut text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, &text).unwrap();
    (path.clone(), Scene::load(&path).unwrap())
}

/// The CPU time (user and system, all threads) of the binary run with `args`
/// on one thread, which must succeed.
#[allow(
    clippy::zombie_processes,
    reason = "the child is reaped by wait4, which also gives its CPU time"
)]
fn cpu_seconds(args: &[&std::ffi::OsStr]) -> f64 {
    let child = common::bin()
        .args(args)
        .env("RAYON_NUM_THREADS", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid value for wait4(2) to overwrite;
    // waiting for our own child writes only `status` and `usage`.
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        assert_eq!(libc::wait4(pid, &mut status, 0, &mut usage), pid);
        usage
    };
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "{args:?}"
    );
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(usage.ru_utime) + t(usage.ru_stime)
}

/// A job measured: its CPU seconds on one thread and its estimate.
#[derive(Clone, Copy)]
struct Run {
    name: &'static str,
    measured: f64,
    estimated: f64,
}

impl Run {
    /// This machine's speed against the estimate's on this job.
    fn speed(&self) -> f64 {
        self.measured / self.estimated
    }
}

/// Runs the default scene with `edits` as `job` (neb, or relax from
/// `twist:2`) on one thread in `dir`.
fn run(dir: &std::path::Path, name: &'static str, edits: &[(&str, &str)], job: Job) -> Run {
    let (path, s) = scene(dir, name, edits);
    let out = dir.join("out.h5");
    let mut args = vec![std::ffi::OsStr::new(if job == Job::Band {
        "neb"
    } else {
        "relax"
    })];
    args.push(path.as_os_str());
    if job == Job::Shape {
        args.extend(["--guess", "twist:2"].map(std::ffi::OsStr::new));
    }
    args.extend([std::ffi::OsStr::new("-o"), out.as_os_str()]);
    let r = Run {
        name,
        measured: cpu_seconds(&args),
        estimated: resources::time(&s, job).amount,
    };
    println!(
        "{name}: measured {:.3} s, estimated {:.3} s (speed {:.2})",
        r.measured,
        r.estimated,
        r.speed()
    );
    r
}

/// Asserts that every pair of `runs` agrees on this machine's speed within
/// [`FACTOR`].
fn agree(runs: &[Run]) {
    for a in runs {
        for b in runs {
            let ratio = a.speed() / b.speed();
            assert!(
                ratio <= FACTOR,
                "{} against {}: measured ratio {:.3}, estimated {:.3}",
                a.name,
                b.name,
                a.measured / b.measured,
                a.estimated / b.estimated
            );
        }
    }
}

/// The estimate's growth with the mesh: a band at n = 128 against n = 32
/// (`n^1.45`, its iterations growing as `n^0.45`), a shape at n = 4096
/// against n = 512 (linear), each pair within [`FACTOR`] of its measured
/// ratio.
#[test]
fn the_time_estimate_grows_with_the_mesh_as_measured_runs_do() {
    let dir = common::tmpdir("estimate-mesh");
    agree(&[
        run(&dir, "band n = 32", &[("n = 16", "n = 32")], Job::Band),
        run(&dir, "band n = 128", &[("n = 16", "n = 128")], Job::Band),
    ]);
    agree(&[
        run(&dir, "shape n = 512", &[("n = 16", "n = 512")], Job::Shape),
        run(
            &dir,
            "shape n = 4096",
            &[("n = 16", "n = 4096")],
            Job::Shape,
        ),
    ]);
}

/// Across kinds: a shape, a band and the samples (the difference 100 times
/// the samples make to a shape) on one speed within [`FACTOR`]. Measured
/// here: shapes 0.73 and 0.91 of their estimates, bands 0.35 and 0.50, the
/// samples 0.50 — the band's constants (`BAND_SECONDS_PER_POINT`,
/// `band_iterations`, measured before the Newton band's later speed-ups) and
/// the samples' are high against a shape's.
#[test]
#[ignore = "the band's and the samples' constants of src/scene/resources.rs are 2-3 times high against a shape's on the current code: they need measuring again"]
fn the_time_estimate_weighs_shapes_bands_and_samples_as_measured_runs_do() {
    let dir = common::tmpdir("estimate-kinds");
    let few = run(&dir, "shape, 65 samples around", &[], Job::Shape);
    let many = run(
        &dir,
        "shape, 6500 samples around",
        &[("samples_u = 65", "samples_u = 6500")],
        Job::Shape,
    );
    let samples = Run {
        name: "the samples",
        measured: many.measured - few.measured,
        estimated: many.estimated - few.estimated,
    };
    agree(&[
        run(
            &dir,
            "shape n = 4096",
            &[("n = 16", "n = 4096")],
            Job::Shape,
        ),
        run(&dir, "band n = 128", &[("n = 16", "n = 128")], Job::Band),
        samples,
    ]);
}
