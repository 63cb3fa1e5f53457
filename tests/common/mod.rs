//! Shared helpers of the integration tests.
#![allow(dead_code)]

pub mod contents;
pub mod cylinder;
pub mod source;

use pellicle::jobs::guess::{self, Guess};
use pellicle::model::Model;
use pellicle::numerics::minimize::{self, Relaxation};
use pellicle::scene::Scene;

/// A scene from TOML text.
pub fn scene(text: &str) -> Scene {
    Scene::from_toml(text, "test", "test scene").expect("valid test scene")
}

/// A family-b scene with the given moduli, compression and discretization.
#[allow(clippy::too_many_arguments)]
pub fn family_b(
    r0: f64,
    l0: f64,
    delta: f64,
    k: f64,
    b1: f64,
    b2: f64,
    t: f64,
    bcon: f64,
    n: usize,
    p: usize,
) -> Scene {
    scene(&format!(
        "[geometry]\nR0 = {r0}\nL0 = {l0}\n[moduli]\nrho = 1.0\nK_rod = {k}\nK_con = {k}\nB1 = {b1}\nB2 = {b2}\nT = {t}\nB_con = {bcon}\n\
         [boundary]\npreset = \"b\"\ndelta = {delta}\n[discretization]\nn = {n}\np = {p}\n[solver]\ngradient_tol = 1e-10\nmax_iter = 500\n"
    ))
}

/// The scene `configs/NAME.toml`.
pub fn config(name: &str) -> Scene {
    Scene::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/{name}.toml")),
    )
    .unwrap()
}

/// The default scene (configs/default.toml) with `n` coefficients per field.
pub fn default_scene(n: usize) -> Scene {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap();
    let text = text.replace("n = 16", &format!("n = {n}"));
    Scene::from_toml(&text, "default", "configs/default.toml").unwrap()
}

/// An observer that does nothing (the tests need no progress display).
pub use pellicle::numerics::Silent as Quiet;

/// The free coefficients of `guess` in `scene`.
pub fn start(scene: &Scene, model: &Model, guess: &Guess) -> Vec<f64> {
    guess::start(scene, model, guess).unwrap()
}

/// Relaxes `scene` from `guess` with the scene's solver settings.
pub fn relax(scene: &Scene, guess: Guess) -> (Model, Relaxation) {
    let model = Model::new(scene);
    let x0 = start(scene, &model, &guess);
    let rel = minimize::relax(
        model.landscape(),
        &pellicle::jobs::norms::solver_norms(scene, &model).unwrap(),
        x0,
        &scene.solver,
        None::<Quiet>,
    )
    .unwrap();
    (model, rel)
}

/// A deterministic pseudo-random number in [-1, 1) (SplitMix64), for reproducible "random" shapes.
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// The range `(min, max)` of `R0 γγ'` of a relaxed reduced shape `x` at
/// `samples + 1` evenly spaced points of `[0, L0]`.
pub fn shear_product_range(scene: &Scene, model: &Model, x: &[f64], samples: usize) -> (f64, f64) {
    let gamma = model.dofs().field(x, 0);
    (0..=samples)
        .map(|i| {
            let v = scene.l0 * i as f64 / samples as f64;
            let [g, dg, _] = model.basis().knots.evaluate(&gamma, v);
            scene.r0 * g * dg
        })
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        })
}

/// The band of `scene` between the relaxed guesses `from` and `to`.
pub fn band(scene: &Scene, from: &str, to: &str) -> pellicle::jobs::transition::Transition {
    use pellicle::jobs::transition;
    let model = Model::new(scene);
    let end = |g: &str| {
        transition::endpoint(scene, &model, &g.parse::<Guess>().unwrap(), None::<Quiet>).unwrap()
    };
    let (a, b) = (end(from), end(to));
    transition::run(scene, &model, &a, &b, None, &mut pellicle::numerics::Silent).unwrap()
}

/// Relaxes the surface model `surface` of `scene` from `y` by the endpoint
/// finder with the scene's solver settings, in the model's own norms.
pub fn relax_surface(
    surface: &pellicle::model::surface::SurfaceModel,
    scene: &Scene,
    y: Vec<f64>,
) -> Relaxation {
    minimize::relax(
        surface,
        &surface.norms().unwrap(),
        y,
        &scene.solver,
        None::<Quiet>,
    )
    .unwrap()
}

/// The `pellicle` binary of this build.
pub fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_pellicle"))
}

/// A fresh folder under the system's temporary folder, named for `name` and
/// this test process.
pub fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("pellicle-test-{name}-{}", std::process::id()));
    // empty: a folder of an earlier run whose process had the same id (ids
    // are reused) would hold its files
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Asserts that the command `run` exited with `code`, showing its stderr if not;
/// returns its stderr.
pub fn assert_exit(run: &std::process::Output, code: i32) -> String {
    let stderr = String::from_utf8_lossy(&run.stderr).to_string();
    assert_eq!(run.status.code(), Some(code), "{stderr}");
    stderr
}

/// Asserts that the command `run` exited with 0, or with 3 for the one reason
/// that its axisymmetric result (a minimum, a first-order saddle) is unstable
/// in a non-axisymmetric mode (the `[stability]` check); returns its stderr.
pub fn assert_axisymmetric_success(run: &std::process::Output) -> String {
    let stderr = String::from_utf8_lossy(&run.stderr).to_string();
    let three_d = stderr.contains("not a transition path in three dimensions")
        || stderr.contains("unstable in a non-axisymmetric mode");
    assert!(
        run.status.code() == Some(0) || (run.status.code() == Some(3) && three_d),
        "exit {:?}: {stderr}",
        run.status.code()
    );
    stderr
}

/// The stdout of the 2-D command `run`, which must have exited 3 for the one
/// reason that the mesh around the cell does not resolve a state it
/// reports (turned half a knot spacing about the axis, its energy changes:
/// the warning names it); the file is written.
pub fn unresolved_around_stdout(run: &std::process::Output) -> String {
    let stderr = String::from_utf8_lossy(&run.stderr).to_string();
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert_eq!(run.status.code(), Some(3), "{stdout}{stderr}");
    assert_eq!(stderr.matches("warning:").count(), 1, "{stderr}");
    assert!(
        stderr.contains("not resolved by the mesh around the cell"),
        "{stderr}"
    );
    stdout
}

/// Runs the binary in the repository's root with `args`, then `-o out`.
pub fn run_to(args: &[&str], out: &std::path::Path) -> std::process::Output {
    bin()
        .args(args)
        .arg("-o")
        .arg(out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

/// The stdout of the command `run`, which must have succeeded (its stdout and
/// stderr are shown if not).
pub fn success_stdout(run: &std::process::Output) -> String {
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    stdout
}

/// The least-squares slope of `log y` against `log x` (a fitted exponent).
pub fn log_slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// The Rust source files under `dir`, recursively.
pub fn rust_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = vec![];
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(rust_files(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    out
}

/// The longest a test waits for an event of a job it runs (a marker file, an
/// exit): far above any run here, only a hang reaches it.
pub const PATIENCE: std::time::Duration = std::time::Duration::from_secs(180);

/// Waits (at most [`PATIENCE`]) until `done()` holds, failing with `what` if
/// `child` ends first or the time runs out.
pub fn wait_for(child: &mut std::process::Child, what: &str, mut done: impl FnMut() -> bool) {
    let t0 = std::time::Instant::now();
    while !done() {
        if let Some(exit) = child.try_wait().unwrap() {
            if done() {
                return;
            }
            panic!("the job ended ({exit}) before {what}");
        }
        assert!(t0.elapsed() < PATIENCE, "no {what} after {PATIENCE:?}");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

/// Waits (at most [`PATIENCE`]) for `child` to end; its output.
pub fn finished(mut child: std::process::Child) -> std::process::Output {
    let t0 = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > PATIENCE {
            let _ = child.kill();
            panic!("the job ran longer than {PATIENCE:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.wait_with_output().unwrap()
}

/// Sends the signal `sig` to the process `pid`.
pub fn send(pid: u32, sig: i32) {
    // SAFETY: kill(2) has no memory effects.
    let r = unsafe { libc::kill(pid as libc::pid_t, sig) };
    assert_eq!(r, 0, "kill({pid}, {sig})");
}

/// A pause of a job at one point (`src/control/testhook.rs`): the folder of its
/// marker files.
pub struct Pause(pub std::path::PathBuf);

impl Pause {
    /// A pause with the marker folder `dir/name` (made empty).
    pub fn new(dir: &std::path::Path, name: &str) -> Pause {
        let d = dir.join(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Pause(d)
    }

    /// `cmd` pausing at `point` (`top:K`, `relaxation`, `bands-done`, `written`).
    pub fn at<'a>(
        &self,
        cmd: &'a mut std::process::Command,
        point: &str,
    ) -> &'a mut std::process::Command {
        cmd.env("PELLICLE_TEST_PAUSE", point)
            .env("PELLICLE_TEST_PAUSE_DIR", &self.0)
    }

    /// `cmd` spawned pausing at `point` (its output piped), once it has
    /// paused.
    pub fn spawned(&self, cmd: &mut std::process::Command, point: &str) -> std::process::Child {
        use std::process::Stdio;
        let mut child = self
            .at(cmd, point)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        self.wait(&mut child);
        child
    }

    /// Waits until the job `child` (or a process it started) has paused.
    pub fn wait(&self, child: &mut std::process::Child) {
        let marker = self.0.join("paused");
        wait_for(child, "the pause", || marker.exists());
    }

    /// Sends `sig` to `pid` and waits until the paused job has acknowledged it
    /// as its `n`-th signal (its handlers have run).
    pub fn signal_to(&self, child: &mut std::process::Child, pid: u32, sig: i32, n: usize) {
        send(pid, sig);
        let marker = self.0.join(format!("signal-{n}"));
        wait_for(child, "the signal's acknowledgement", || marker.exists());
    }

    /// [`Pause::signal_to`] the job `child` itself.
    pub fn signal(&self, child: &mut std::process::Child, sig: i32, n: usize) {
        let pid = child.id();
        self.signal_to(child, pid, sig, n)
    }

    /// Lets the paused job go on.
    pub fn go(&self) {
        std::fs::write(self.0.join("go"), "").unwrap();
    }

    /// Sends `sig` to the paused job `child` as its first signal, lets it go
    /// on and asserts that it stops with a checkpoint (exit 4, "stopped by a
    /// signal: checkpoint"); its stderr.
    pub fn stopped_by(&self, mut child: std::process::Child, sig: i32) -> String {
        self.signal(&mut child, sig, 1);
        self.go();
        let stderr = assert_exit(&finished(child), 4);
        assert!(
            stderr.contains("stopped by a signal: checkpoint"),
            "{stderr}"
        );
        stderr
    }
}

/// Stops the running child `pid` (SIGSTOP) and waits until it has stopped;
/// false if it had ended instead (it is then reaped).
pub fn stop(pid: u32) -> bool {
    send(pid, libc::SIGSTOP);
    let mut status = 0;
    // SAFETY: waitpid(2) on our own child writes only `status`.
    let r = unsafe { libc::waitpid(pid as libc::pid_t, &mut status, libc::WUNTRACED) };
    assert_eq!(r, pid as libc::pid_t);
    libc::WIFSTOPPED(status)
}

/// `configs/surface/bent.toml` on a small mesh (n = n_u = 8, 5 movable
/// images, 21 × 17 samples) written to `dir/small.toml` with `extra` (TOML)
/// after it: the 2-D scene of the command-line tests (a relax in a fraction
/// of a second, a band in about ten).
pub fn small_bent(dir: &std::path::Path, extra: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/surface/bent.toml"),
    )
    .unwrap()
    .replace("n = 16", "n = 8")
    .replace("n_u = 16", "n_u = 8")
    .replace("images = 15", "images = 5")
    .replace("samples_v = 101", "samples_v = 21")
    .replace("samples_u = 65", "samples_u = 17");
    let p = dir.join("small.toml");
    std::fs::write(&p, format!("{text}\n{extra}")).unwrap();
    p
}

/// `configs/surface/turned.toml` (the buckled cylinder, its rods actuated
/// by `κ2* = a cos(2u/R0)`) as TOML text with `a` (no actuation where
/// `None`) and `n`, `n_u` of its own.
pub fn turned_scene(a: Option<f64>, n: usize, n_u: usize) -> String {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/surface/turned.toml"),
    )
    .unwrap();
    let around = "[[spontaneous.around]]\nstrain = \"kappa2\"\nm = 2\ncos = 0.02\n";
    assert!(text.contains(around) && text.contains("\nn = 16\n") && text.contains("\nn_u = 12\n"));
    let actuated = a.map_or(String::new(), |a| around.replace("0.02", &format!("{a:e}")));
    text.replace(around, &actuated)
        .replace("\nn = 16\n", &format!("\nn = {n}\n"))
        .replace("\nn_u = 12\n", &format!("\nn_u = {n_u}\n"))
}
