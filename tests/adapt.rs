//! Explicit knots (`discretization.knots`) and adaptive refinement
//! (`relax --adapt TOL`, issue 11 item 2): explicit knots equal to the uniform
//! ones give the same landscape, bad knots are refused by name, and the adapted
//! minimum's estimated error is near its true error against a fine uniform
//! reference computed here.

mod common;
use common::{default_scene, relax};
use pellicle::jobs::guess::Guess;
use pellicle::model::Model;
use pellicle::scene::Scene;

fn default_text() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml")).unwrap()
}

/// The default scene with its `n = 16` line replaced by `discretization`.
fn with_discretization(discretization: &str) -> Result<Scene, String> {
    let text = default_text().replace("n = 16", discretization);
    Scene::from_toml(&text, "default", "test").map_err(|e| e.to_string())
}

#[test]
fn explicit_uniform_knots_give_the_uniform_landscape() {
    let uniform = default_scene(16);
    let interior: Vec<String> = (1..13)
        .map(|i| format!("{:?}", 4.0 * i as f64 / 13.0))
        .collect();
    let explicit = with_discretization(&format!("knots = [{}]", interior.join(", "))).unwrap();
    assert_eq!(explicit.discretization.n, 16);
    let (a, b) = (Model::new(&uniform), Model::new(&explicit));
    let ka = &a.basis().knots.knots;
    let kb = &b.basis().knots.knots;
    assert!(
        ka.iter().zip(kb).all(|(x, y)| (x - y).abs() < 1e-15),
        "{ka:?} {kb:?}"
    );
    let (_, rel) = relax(&uniform, Guess::Twist(2.0));
    let (ea, eb) = (
        a.landscape().energy(&rel.x).unwrap(),
        b.landscape().energy(&rel.x).unwrap(),
    );
    assert!((ea - eb).abs() < 1e-13 * ea, "{ea} {eb}");
    // `n` may be given too when it agrees
    let both = with_discretization(&format!("n = 16\nknots = [{}]", interior.join(", "))).unwrap();
    assert_eq!(both.discretization, explicit.discretization);
}

#[test]
fn bad_knots_are_refused_by_name() {
    for (text, key, reason) in [
        (
            "knots = [1.0, 0.5]",
            "discretization.knots",
            "strictly increasing",
        ),
        (
            "knots = [1.0, 1.0]",
            "discretization.knots",
            "strictly increasing",
        ),
        (
            "knots = [0.0, 1.0]",
            "discretization.knots",
            "strictly between 0 and L0",
        ),
        (
            "knots = [1.0, 4.0]",
            "discretization.knots",
            "strictly between 0 and L0",
        ),
        (
            "knots = [1.0, nan]",
            "discretization.knots",
            "strictly between 0 and L0",
        ),
        (
            "n = 9\nknots = [1.0, 2.0]",
            "discretization.n",
            "give one of n and knots",
        ),
        (
            "knots = [1.0, 2.0]\ngrading = 2.0",
            "discretization.grading",
            "cannot be combined",
        ),
        ("", "discretization.n", "missing"),
    ] {
        let err = with_discretization(text).expect_err(text);
        assert!(err.contains(key) && err.contains(reason), "{text}: {err}");
    }
}

#[test]
fn a_scene_rewritten_with_knots_differs_only_in_its_discretization() {
    let s = default_scene(16);
    let knots = [0.5, 1.0, 2.0, 3.5];
    let t = s.with_knots(&knots).unwrap();
    assert_eq!(t.discretization.interior.as_deref(), Some(&knots[..]));
    assert_eq!(t.discretization.n, knots.len() + 4);
    assert_eq!(
        s.differences(&t),
        vec!["discretization (n, p, q, grading, knots, stretching, n_u, p_u, q_u)"]
    );
    assert_eq!(t.name, s.name);
    // its stored text reads back as the same scene
    let back = Scene::from_toml(&t.source, "other", "stored").unwrap();
    assert!(back.differences(&t).is_empty());
    assert_eq!(back.name, t.name);
    // a change made after reading is kept, not reverted to the source's value
    let mut q5 = default_scene(16);
    q5.discretization.q = 5;
    assert_eq!(q5.with_knots(&knots).unwrap().discretization.q, 5);
    assert!(s.with_knots(&[2.0, 1.0]).is_err());
}

/// Default scene from `twist:2`: the refinement stops with an estimate below the
/// tolerance, the estimate is within a factor 2 of the true error against a
/// uniform minimum on 512 spans (error 1.9e-10 at order 4, README), and the last
/// level has fewer coefficients than the uniform mesh with the same true error
/// would need (`n − 3 ∝ error^(−1/4)` from the n = 16 level).
#[test]
fn adapted_minimum_meets_its_tolerance_against_a_fine_reference() {
    let tol = 1e-7;
    let scene = default_scene(16);
    let model = Model::new(&scene);
    let x0 = pellicle::jobs::guess::start(&scene, &model, &Guess::Twist(2.0)).unwrap();
    let a = pellicle::jobs::adapt::adapt(&scene, x0, tol, 4096, &mut |_| {}).unwrap();
    let (_, reference) = relax(&default_scene(515), Guess::Twist(2.0));
    let last = a.levels.last().unwrap();
    let truth = (a.relaxation.energy - reference.energy) / reference.energy;
    let (_, coarse) = relax(&scene, Guess::Twist(2.0));
    let coarse_error = (coarse.energy - reference.energy) / reference.energy;
    let uniform_spans = 13.0 * (coarse_error / truth).powf(0.25);
    println!(
        "{} levels, n = {}, estimate {:.3e}, true {truth:.3e}; uniform would need about {uniform_spans:.0} spans",
        a.levels.len(),
        last.n,
        last.estimate
    );
    assert!(a.converged, "{}", a.reason);
    assert!(last.estimate <= tol);
    assert!(truth > 0.0 && truth <= 2.0 * tol, "true error {truth}");
    assert!(
        (0.5..=2.0).contains(&(truth / last.estimate)),
        "estimate {} against true {truth}",
        last.estimate
    );
    assert!(
        ((last.n - 3) as f64) < uniform_spans,
        "{} coefficients",
        last.n
    );
    // the estimates fall from level to level by at least a third on average
    let first = a.levels[0].estimate;
    let rate = (last.estimate / first).powf(1.0 / (a.levels.len() - 1).max(1) as f64);
    assert!(rate < 0.67, "mean ratio of estimates {rate}");
    // every indicator is finite and non-negative; their signed terms sum to the
    // energy lost, so their magnitudes sum to at least that
    assert_eq!(a.indicators.len(), a.model.basis().knots.spans());
    assert!(a.indicators.iter().all(|x| x.is_finite() && *x >= 0.0));
    let lost = last.energy - last.fine_energy;
    let sum: f64 = a.indicators.iter().sum();
    assert!(sum >= 0.999 * lost, "indicators {sum} against {lost}");
}

use common::bin;

/// `relax --adapt` writes the adapted knots into the file's scene, which reads
/// back as a guess for that scene (same energy) and is refused by the original.
#[test]
fn adapted_shape_files_carry_their_knots() {
    let dir = std::env::temp_dir().join(format!("pellicle-adapt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("adapted.h5");
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml");
    let run = bin()
        .args(["relax", cfg, "--guess", "twist:2", "--adapt", "1e-6", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains("adaptive refinement") && stdout.contains("≤ tolerance"),
        "{stdout}"
    );
    let saved = pellicle::files::shapefile::read_shape(&out).unwrap();
    let interior = saved
        .scene
        .discretization
        .interior
        .clone()
        .expect("explicit knots");
    assert_eq!(saved.coefficients[0].len(), interior.len() + 4);
    // the stored scene, written out, takes the file as its guess
    let stored = dir.join("adapted.toml");
    std::fs::write(&stored, &saved.scene.source).unwrap();
    let again = dir.join("again.h5");
    let rerun = bin()
        .arg("relax")
        .arg(&stored)
        .arg("--guess")
        .arg(&out)
        .arg("-o")
        .arg(&again)
        .output()
        .unwrap();
    assert!(
        rerun.status.success(),
        "{}",
        String::from_utf8_lossy(&rerun.stderr)
    );
    let e2 = pellicle::files::shapefile::read_shape(&again)
        .unwrap()
        .energy;
    assert!(
        (e2 - saved.energy).abs() < 1e-12 * saved.energy,
        "{e2} {}",
        saved.energy
    );
    // the original scene refuses it, naming the discretization
    let refused = bin()
        .args(["relax", cfg, "--guess"])
        .arg(&out)
        .arg("-o")
        .arg(dir.join("refused.h5"))
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("knots"));
    // a cap below what the tolerance needs: exit 2, the file written and marked so
    let capped = dir.join("capped.h5");
    let run = bin()
        .args([
            "relax", cfg, "--guess", "twist:2", "--adapt", "1e-12", "--max-n", "24", "-o",
        ])
        .arg(&capped)
        .output()
        .unwrap();
    common::assert_exit(&run, 2);
    assert!(String::from_utf8_lossy(&run.stderr).contains("cap 24"));
    let f = hdf5::File::open(&capped).unwrap();
    let converged: u8 = f
        .group("adapt")
        .unwrap()
        .attr("converged")
        .unwrap()
        .read_scalar()
        .unwrap();
    assert_eq!(converged, 0);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_tolerances_and_uniform_knobs_on_explicit_knots_are_refused() {
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml");
    for tol in ["0", "-1e-3", "nan", "inf"] {
        let run = bin()
            .args(["relax", cfg, "--adapt", tol, "-o", "/nonexistent/never.h5"])
            .output()
            .unwrap();
        assert_eq!(run.status.code(), Some(1), "--adapt {tol}");
        assert!(
            String::from_utf8_lossy(&run.stderr).contains("positive number"),
            "--adapt {tol}"
        );
    }
    let explicit = default_scene(16).with_knots(&[1.0, 2.0, 3.0]).unwrap();
    let err =
        pellicle::jobs::converge::levels(&explicit, pellicle::jobs::converge::Job::Relax, "n")
            .unwrap_err();
    assert!(err.to_string().contains("relax --adapt"), "{err}");
}

/// The default scene with `K_rod = K_con = k` and `discretization` for `n = 16`.
fn stiff(k: f64, discretization: &str) -> Scene {
    let text = default_text()
        .replace("K_rod = 100.0", &format!("K_rod = {k:?}"))
        .replace("K_con = 100.0", &format!("K_con = {k:?}"))
        .replace("n = 16", discretization);
    Scene::from_toml(&text, "default", "test").unwrap()
}

/// Nearly inextensible scenes (K = 1e6, 1e8), where n = 16 uniform is 7e-3 and
/// 1.07 (relative) off: `--adapt 1e-3` stops within 1.5e-3 of a reference on 256
/// coefficients graded 64:1 toward the ends (an independent discretization), with
/// an estimate within a factor 2 of its true error and at most 100 coefficients.
#[test]
fn adaptation_resolves_the_stiff_end_layer() {
    for k in [1e6, 1e8] {
        let scene = stiff(k, "n = 16");
        let model = Model::new(&scene);
        let x0 = pellicle::jobs::guess::start(&scene, &model, &Guess::Twist(2.0)).unwrap();
        let a = pellicle::jobs::adapt::adapt(&scene, x0, 1e-3, 4096, &mut |_| {}).unwrap();
        let (_, reference) = relax(&stiff(k, "n = 256\ngrading = 64.0"), Guess::Twist(2.0));
        let last = a.levels.last().unwrap();
        let truth = (a.relaxation.energy - reference.energy) / reference.energy;
        println!(
            "K = {k:e}: {} levels, n = {}, energy {:.8}, estimate {:.3e}, true {truth:.3e} (reference {:.8})",
            a.levels.len(),
            last.n,
            a.relaxation.energy,
            last.estimate,
            reference.energy
        );
        assert!(a.converged, "{}", a.reason);
        assert!(
            truth > 0.0 && truth <= 1.5e-3,
            "K = {k:e}: true error {truth}"
        );
        assert!(
            (0.5..=2.0).contains(&(truth / last.estimate)),
            "K = {k:e}: estimate {} against true {truth}",
            last.estimate
        );
        assert!(last.n <= 100, "K = {k:e}: {} coefficients", last.n);
    }
}

/// Runs `pellicle relax` on the scene text `text` with `args`; returns the exit
/// code, stdout, stderr and the written file.
fn relax_cli(
    text: &str,
    tag: &str,
    args: &[&str],
) -> (Option<i32>, String, String, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("pellicle-estimate-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("scene.toml");
    std::fs::write(&cfg, text).unwrap();
    let out = dir.join("shape.h5");
    let run = bin()
        .arg("relax")
        .arg(&cfg)
        .args(args)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    (
        run.status.code(),
        String::from_utf8_lossy(&run.stdout).into_owned(),
        String::from_utf8_lossy(&run.stderr).into_owned(),
        out,
    )
}

fn solver_attr<T: hdf5::H5Type>(path: &std::path::Path, name: &str) -> Option<T> {
    let f = hdf5::File::open(path).unwrap();
    f.group("solver")
        .unwrap()
        .attr(name)
        .ok()
        .map(|a| a.read_scalar().unwrap())
}

/// A plain `relax` estimates its discretization error against the bisected knots:
/// on the default scene within a factor 1.5 of the true error (against 512
/// spans); at K = 1e8 on n = 16 (locked: 1.07 off) it warns; at the rounding
/// floor (p = 4, 256 spans) it says the error is below the noise; `--no-estimate`
/// leaves it out.
#[test]
fn relax_estimates_its_discretization_error_and_warns() {
    let (code, stdout, stderr, out) =
        relax_cli(&default_text(), "default", &["--guess", "twist:2"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stdout.contains("discretization error: estimated"),
        "{stdout}"
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    let estimate: f64 = solver_attr(&out, "error_estimate").unwrap();
    let energy = pellicle::files::shapefile::read_shape(&out).unwrap().energy;
    let (_, reference) = relax(&default_scene(515), Guess::Twist(2.0));
    let truth = (energy - reference.energy) / reference.energy;
    println!("default: estimate {estimate:.3e}, true {truth:.3e}");
    assert!(
        (truth / estimate - 1.0).abs() < 0.5,
        "{estimate} against {truth}"
    );

    // locked stretching, 98 % off on its own knots: with auto_adapt off the
    // estimate says so in a warning; by default the knots are adapted by
    // themselves, in one line, to the scene's tolerance
    let locked = stiff(1e8, "n = 16");
    let own = format!(
        "{}\n",
        locked
            .source
            .replace("[discretization]", "[discretization]\nauto_adapt = false")
    );
    let (code, _, stderr, out) = relax_cli(&own, "locked", &["--guess", "twist:2"]);
    assert!(matches!(code, Some(0 | 3)), "{stderr}");
    assert!(
        stderr.contains("warning: the estimated discretization error")
            && stderr.contains("relax --adapt"),
        "{stderr}"
    );
    assert!(solver_attr::<f64>(&out, "error_estimate").unwrap() > 0.5);
    let (code, stdout, stderr, out) = relax_cli(&locked.source, "locked", &["--guess", "twist:2"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stdout.contains("over 10 × discretization.tolerance = 1e-3: the knots were adapted"),
        "{stdout}"
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    let f = hdf5::File::open(&out).unwrap();
    let estimates: Vec<f64> = f.dataset("adapt/estimate").unwrap().read_raw().unwrap();
    assert!(*estimates.last().unwrap() <= 1e-3, "{estimates:?}");

    let floor = default_text()
        .replace("n = 16", "n = 260")
        .replace("p = 3", "p = 4")
        .replace("q = 4", "q = 5");
    let (code, stdout, stderr, out) = relax_cli(&floor, "floor", &["--guess", "twist:2"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stdout.contains("the same within the rounding noise"),
        "{stdout}"
    );
    assert_eq!(solver_attr::<u8>(&out, "error_estimate_at_floor"), Some(1));

    let (code, stdout, _, out) = relax_cli(
        &default_text(),
        "none",
        &["--guess", "twist:2", "--no-estimate"],
    );
    assert_eq!(code, Some(0));
    assert!(!stdout.contains("discretization error"), "{stdout}");
    assert!(solver_attr::<f64>(&out, "error_estimate").is_none());
}

/// `pellicle neb` on the default scene with `n` coefficients and `extra`
/// arguments, in `dir`: the forward barrier, the stored barrier estimate and
/// stdout (exit status 0 asserted).
fn neb_at(dir: &std::path::Path, n: usize, extra: &[&str]) -> (f64, Option<f64>, String) {
    let cfg = dir.join(format!("n{n}.toml"));
    std::fs::write(&cfg, default_text().replace("n = 16", &format!("n = {n}"))).unwrap();
    let out = dir.join(format!("n{n}-{}.h5", extra.len()));
    let run = bin()
        .arg("neb")
        .arg(&cfg)
        .args(extra)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    common::assert_exit(&run, 0);
    let f = hdf5::File::open(&out).unwrap();
    let barrier: f64 = f.attr("forward_barrier").unwrap().read_scalar().unwrap();
    let estimate = f
        .attr("barrier_error_estimate")
        .ok()
        .map(|a| a.read_scalar().unwrap());
    (
        barrier,
        estimate,
        String::from_utf8_lossy(&run.stdout).into_owned(),
    )
}

/// `neb --adapt 1e-4`: the endpoints adapted on common knots, then the knots
/// refined where the barrier needs them: the path file's scene holds the
/// knots, the saddle is first order, the stored estimate is at most 1e-4 and
/// the barrier within 2e-4 of the barrier on 64 uniform coefficients (whose
/// own error is 1e-6, README), where 16 uniform coefficients are 9e-4 off.
#[test]
fn neb_adapt_refines_the_knots_for_the_barrier() {
    let dir = std::env::temp_dir().join(format!("pellicle-neb-adapt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("path.h5");
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml");
    let run = bin()
        .args(["neb", cfg, "--adapt", "1e-4", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("adapt: band on n ="), "{stderr}");
    let f = hdf5::File::open(&out).unwrap();
    let text: hdf5::types::VarLenUnicode = f.attr("scene").unwrap().read_scalar().unwrap();
    let scene = Scene::from_toml(text.as_str(), "stored", "path file").unwrap();
    let interior = scene.discretization.interior.expect("explicit knots");
    let barrier: f64 = f.attr("forward_barrier").unwrap().read_scalar().unwrap();
    let first_order: u8 = f
        .group("saddle")
        .unwrap()
        .attr("is_first_order")
        .unwrap()
        .read_scalar()
        .unwrap();
    println!("n = {}, barrier {barrier:.8}", interior.len() + 4);
    assert_eq!(first_order, 1);
    let (fine, coarse) = (neb_at(&dir, 64, &[]).0, neb_at(&dir, 16, &[]).0);
    println!("n = 64: {fine:.8}, n = 16: {coarse:.8}");
    let estimate: f64 = f
        .attr("barrier_error_estimate")
        .unwrap()
        .read_scalar()
        .unwrap();
    println!(
        "estimate {estimate:.3e}, true {:.3e}",
        (barrier - fine).abs() / fine
    );
    assert!(estimate <= 1e-4);
    assert!((barrier - fine).abs() < 2e-4 * fine, "{barrier}");
    assert!((coarse - fine).abs() > 5e-4 * fine, "{coarse}");
    // the path file, with its explicit knots, restarts a band of its own stored
    // scene (`neb --initial`) at the same saddle, and `inspect` reads it
    let stored = dir.join("stored.toml");
    std::fs::write(&stored, text.as_str()).unwrap();
    let again = dir.join("again.h5");
    let rerun = bin()
        .arg("neb")
        .arg(&stored)
        .arg("--initial")
        .arg(&out)
        .arg("-o")
        .arg(&again)
        .output()
        .unwrap();
    common::assert_exit(&rerun, 0);
    let g = hdf5::File::open(&again).unwrap();
    let barrier2: f64 = g.attr("forward_barrier").unwrap().read_scalar().unwrap();
    assert!(
        (barrier2 - barrier).abs() < 1e-9 * barrier,
        "{barrier2} against {barrier}"
    );
    let inspect = bin().arg("inspect").arg(&out).output().unwrap();
    assert!(
        inspect.status.success(),
        "{}",
        String::from_utf8_lossy(&inspect.stderr)
    );
    // --adapt does not combine with saved endpoints
    let refused = bin()
        .args([
            "neb", cfg, "--adapt", "1e-6", "--from", "a.h5", "--to", "b.h5",
        ])
        .output()
        .unwrap();
    assert_eq!(
        refused.status.code(),
        Some(2),
        "clap refuses the combination"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `neb` estimates its barrier's discretization error against the bisected
/// knots: within 20 % of the true error of n = 16 and n = 32 against the barrier
/// on 64 coefficients (whose own error is 50 times smaller, README), stored in the
/// path file; `--no-estimate` leaves it out.
#[test]
fn neb_estimates_its_barrier_error() {
    let dir = std::env::temp_dir().join(format!("pellicle-neb-estimate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (reference, _, _) = neb_at(&dir, 64, &[]);
    for n in [16, 32] {
        let (barrier, estimate, stdout) = neb_at(&dir, n, &[]);
        let truth = (barrier - reference).abs() / reference;
        let estimate = estimate.expect("an estimate");
        println!("n = {n}: estimate {estimate:.3e}, true {truth:.3e}");
        assert!(
            stdout.contains("barrier discretization error: estimated"),
            "{stdout}"
        );
        assert!(
            (estimate / truth - 1.0).abs() < 0.2,
            "n = {n}: {estimate} against {truth}"
        );
    }
    let (_, none, stdout) = neb_at(&dir, 16, &["--no-estimate"]);
    assert!(none.is_none() && !stdout.contains("barrier discretization error"));
    std::fs::remove_dir_all(&dir).ok();
}
