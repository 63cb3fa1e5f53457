//! Shared helpers of the integration tests.
#![allow(dead_code)]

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
        &pellicle::jobs::transition::solver_norms(scene, &model).unwrap(),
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
