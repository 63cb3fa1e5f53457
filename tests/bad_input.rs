//! Bad scenes and guesses are refused before any work, with an error that names the
//! key and the reason, and a failed run leaves an existing output file untouched.

mod common;
use pellicle::scene::Scene;
use std::path::Path;

const GOOD: &str = include_str!("../configs/default.toml");

/// The error message for scene text `text`, which must be refused.
fn refusal(text: &str) -> String {
    match Scene::from_toml(text, "bad", "bad.toml") {
        Ok(_) => panic!("accepted a bad scene:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_refused(text: &str, key: &str, reason: &str) {
    let msg = refusal(text);
    assert!(
        msg.contains(key) && msg.contains(reason),
        "expected `{key}` and `{reason}` in: {msg}"
    );
}

#[test]
fn the_default_scene_is_accepted() {
    let s = Scene::from_toml(GOOD, "default", "default.toml").unwrap();
    assert_eq!(
        (s.discretization.n, s.discretization.p, s.discretization.q),
        (16, 3, 4)
    );
    assert_eq!(s.boundary.top, [Some(1.0), None, Some(3.5)]);
}

#[test]
fn unknown_keys_are_refused_by_name() {
    assert_refused(
        &GOOD.replace("B_con = 1.0", "B_con = 1.0\nK_rood = 3.0"),
        "moduli.K_rood",
        "unknown field",
    );
    assert_refused(
        &format!("colour = \"red\"\n{GOOD}"),
        "colour",
        "unknown field",
    );
    assert_refused(
        &GOOD.replace("q = 4", "q = 4\nquadrature = 3"),
        "discretization.quadrature",
        "unknown field",
    );
}

#[test]
fn negative_moduli_are_refused() {
    for key in ["K_rod", "K_con", "B1", "B2", "T", "B_con"] {
        let text = GOOD
            .lines()
            .map(|l| {
                if l.starts_with(&format!("{key} =")) {
                    format!("{key} = -1.0")
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        assert_refused(&text, &format!("moduli.{key}"), "must be ≥ 0");
    }
    assert_refused(
        &GOOD.replace("rho = 1.0", "rho = 0.0"),
        "moduli.rho",
        "must be > 0",
    );
}

#[test]
fn non_positive_geometry_is_refused() {
    assert_refused(
        &GOOD.replace("R0 = 1.0", "R0 = 0.0"),
        "geometry.R0",
        "must be > 0",
    );
    assert_refused(
        &GOOD.replace("R0 = 1.0", "R0 = -2.0"),
        "geometry.R0",
        "must be > 0",
    );
    assert_refused(
        &GOOD.replace("L0 = 4.0", "L0 = nan"),
        "geometry.L0",
        "finite",
    );
}

#[test]
fn too_few_coefficients_or_too_low_a_degree_are_refused() {
    assert_refused(
        &GOOD.replace("n = 16", "n = 3"),
        "discretization.n",
        "n ≥ p + 1 = 4",
    );
    assert_refused(
        &GOOD.replace("p = 3", "p = 5").replace("n = 16", "n = 5"),
        "discretization.n",
        "n ≥ p + 1 = 6",
    );
    assert_refused(&GOOD.replace("p = 3", "p = 2"), "discretization.p", "≥ 3");
    assert_refused(
        &GOOD.replace("q = 4", "q = 0"),
        "discretization.q",
        "at least one",
    );
    for bad in ["0.5", "-2.0", "nan", "inf"] {
        let text = GOOD.replace("q = 4", &format!("q = 4\ngrading = {bad}"));
        let why = if bad == "0.5" || bad == "-2.0" {
            "≥ 1"
        } else {
            "finite"
        };
        assert_refused(&text, "discretization.grading", why);
    }
    assert_refused(
        &GOOD.replace("q = 4", "q = 4\nstretching = \"mixed\""),
        "discretization.stretching",
        "unknown form `mixed`",
    );
}

#[test]
fn compression_beyond_the_length_is_refused() {
    assert_refused(
        &GOOD.replace("delta = 0.5", "delta = 4.0"),
        "boundary.delta",
        "below L0",
    );
    assert_refused(
        &GOOD.replace("delta = 0.5", "delta = 7.5"),
        "boundary.delta",
        "below L0",
    );
}

#[test]
fn boundary_conditions_that_leave_a_gauge_free_are_refused() {
    let explicit = |base: &str, top: &str| {
        GOOD.replace(
            "preset = \"b\"\ndelta = 0.5",
            &format!("[boundary.base]\n{base}\n[boundary.top]\n{top}"),
        )
        .replace("[boundary]\n", "")
    };
    assert_refused(
        &explicit("r = 1.0\nz = 0.0", "r = 1.0\nz = 3.5"),
        "boundary",
        "rotation",
    );
    assert_refused(
        &explicit("r = 1.0\npsi = 0.0", "r = 1.0\npsi = 1.0"),
        "boundary",
        "translation",
    );
    // and one that fixes both gauges is fine
    Scene::from_toml(
        &explicit("r = 1.0\npsi = 0.0\nz = 0.0", "z = 3.5"),
        "ok",
        "ok.toml",
    )
    .unwrap();
}

#[test]
fn other_impossible_boundary_conditions_are_refused() {
    assert_refused(
        &GOOD.replace(
            "preset = \"b\"\ndelta = 0.5",
            "preset = \"d\"\nR_base = 1.2\nR_top = -0.1",
        ),
        "boundary.R_top",
        "must be > 0",
    );
    assert_refused(
        &GOOD.replace("preset = \"b\"\ndelta = 0.5", "preset = \"a\""),
        "boundary.R_base",
        "missing",
    );
    assert_refused(
        &GOOD.replace("preset = \"b\"", "preset = \"e\""),
        "boundary.preset",
        "unknown variant",
    );
    assert_refused(
        &GOOD.replace(
            "preset = \"b\"\ndelta = 0.5",
            "preset = \"a\"\nR_base = 1.3\ndelta = 0.5",
        ),
        "boundary.delta",
        "not used by preset a",
    );
    assert_refused(
        &GOOD.replace(
            "[boundary]\npreset = \"b\"\ndelta = 0.5",
            "[boundary.base]\nr = 1.0\npsi = 0.0\nz = 1.0\n[boundary.top]\nz = 0.5",
        ),
        "boundary.top.z",
        "above the base",
    );
}

#[test]
fn bad_spontaneous_tables_are_refused() {
    let with = |sp: &str| GOOD.replace("[boundary]", &format!("[spontaneous]\n{sp}\n[boundary]"));
    assert_refused(
        &with("kappa2 = { v = [0.0, 2.0], value = [0.1, 0.2] }"),
        "spontaneous.kappa2.v",
        "cover [0, L0]",
    );
    assert_refused(
        &with("tau = { v = [0.0, 3.0, 2.0, 4.0], value = [0.0, 0.0, 0.0, 0.0] }"),
        "spontaneous.tau.v",
        "increase strictly",
    );
    assert_refused(
        &with("tau = { v = [0.0, 4.0], value = [0.0] }"),
        "spontaneous.tau",
        "same length",
    );
    assert_refused(
        &with("tau = \"twisted\""),
        "spontaneous.tau",
        "must be a number or a table",
    );
    // a good table is accepted and interpolated
    let s = Scene::from_toml(
        &with("kappa_con = { v = [0.0, 4.0], value = [-1.0, -0.5] }"),
        "t",
        "t.toml",
    )
    .unwrap();
    assert!((s.spontaneous_at(1.0)[3] + 0.875).abs() < 1e-15);
}

// ---- the command line -------------------------------------------------------

use common::bin;

use common::tmpdir;

fn relax(scene: &Path, guess: &str, out: &Path) -> std::process::Output {
    bin()
        .arg("relax")
        .arg(scene)
        .args(["--guess", guess, "-o"])
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn a_failed_run_leaves_an_existing_output_untouched() {
    let dir = tmpdir("untouched");
    let out = dir.join("precious.h5");
    std::fs::write(&out, b"an earlier result").unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, GOOD.replace("K_rod = 100.0", "K_rod = -5.0")).unwrap();
    let run = relax(&bad, "twist:2", &out);
    assert_eq!(run.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("moduli.K_rod") && stderr.contains("≥ 0"),
        "{stderr}"
    );
    // a guess that cannot be made fails too, after the scene was read
    let good = dir.join("good.toml");
    std::fs::write(&good, GOOD).unwrap();
    let run = relax(&good, "bulge:-2.0", &out);
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("radius would be"));
    assert_eq!(std::fs::read(&out).unwrap(), b"an earlier result");
    assert!(
        std::fs::read_dir(&dir).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains(".tmp")),
        "no temporary file is left behind"
    );
}

#[test]
fn a_saved_shape_is_read_back_and_one_from_another_scene_is_refused() {
    let dir = tmpdir("guessfile");
    let scene = dir.join("default.toml");
    std::fs::write(&scene, GOOD).unwrap();
    let first = dir.join("first.h5");
    let run = relax(&scene, "twist:2", &first);
    common::assert_exit(&run, 0);
    let e1 = pellicle::files::shapefile::read_shape(&first)
        .unwrap()
        .energy;

    // restarting from the saved minimum converges at once to the same energy
    let second = dir.join("second.h5");
    let run = relax(&scene, first.to_str().unwrap(), &second);
    assert_eq!(run.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&run.stdout).contains("after 0 iterations"));
    let e2 = pellicle::files::shapefile::read_shape(&second)
        .unwrap()
        .energy;
    assert!((e1 - e2).abs() <= 1e-14 * e1);

    // another discretization, or other moduli, is refused with the reason; the output stays
    for (what, text) in [
        ("discretization", GOOD.replace("n = 16", "n = 20")),
        (
            "discretization",
            GOOD.replace("q = 4", "q = 4\ngrading = 4.0"),
        ),
        (
            "discretization",
            GOOD.replace("q = 4", "q = 4\nstretching = \"projected\""),
        ),
        ("moduli", GOOD.replace("B2 = 2.0", "B2 = 3.0")),
    ] {
        let other = dir.join(format!("other-{what}.toml"));
        std::fs::write(&other, text).unwrap();
        let before = std::fs::read(&second).unwrap();
        let run = relax(&other, first.to_str().unwrap(), &second);
        assert_eq!(run.status.code(), Some(1));
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(
            stderr.contains("another scene") && stderr.contains(what),
            "{stderr}"
        );
        assert_eq!(std::fs::read(&second).unwrap(), before);
    }

    // a file that is not a shape file
    let junk = dir.join("junk.h5");
    std::fs::write(&junk, b"not hdf5").unwrap();
    let run = relax(&scene, junk.to_str().unwrap(), &dir.join("out.h5"));
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("cannot open as HDF5"));
}

#[test]
fn exit_status_says_whether_the_result_is_a_minimum() {
    let dir = tmpdir("status");
    let scene = dir.join("default.toml");
    std::fs::write(&scene, GOOD).unwrap();
    // the compressed state is a critical point with unstable directions: written, status 3
    let out = dir.join("flat.h5");
    let run = relax(&scene, "compressed", &out);
    assert_eq!(run.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&run.stdout).contains("NOT a minimum"));
    assert!(out.exists());
    // an iteration cap: written, status 2
    let capped = dir.join("capped.toml");
    std::fs::write(&capped, GOOD.replace("max_iter = 500", "max_iter = 2")).unwrap();
    let run = relax(&capped, "twist:2", &dir.join("capped.h5"));
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stdout).contains("iteration cap reached"));
}

#[test]
fn reduced_scenes_refuse_what_the_reduced_model_does_not_have() {
    let red = include_str!("../configs/reduced-d.toml");
    Scene::from_toml(red, "r", "r.toml").unwrap();
    assert_refused(
        &red.replace("B_con = 1.0", "B_con = 1.0\nK_rod = 100.0"),
        "moduli.K_rod",
        "not used by the reduced model",
    );
    assert_refused(
        &red.replace("gamma = 0.4", "gamma = 0.4\nr = 1.0"),
        "boundary.base.r",
        "only field is `gamma`",
    );
    assert_refused(
        &red.replace(
            "[boundary.base]\ngamma = 0.4\n\n[boundary.top]\ngamma = 1.0",
            "[boundary]\npreset = \"cone\"\nA = 0.1\nB = 1.0\ndelta = 0.5",
        ),
        "boundary.delta",
        "not used by the reduced model",
    );
    // preset b is the reduced model's height constraint; preset d is not its own
    assert_refused(
        &red.replace(
            "[boundary.base]\ngamma = 0.4\n\n[boundary.top]\ngamma = 1.0",
            "[boundary]\npreset = \"d\"\nR_base = 1.1\nR_top = 1.2",
        ),
        "boundary.R_base",
        "not used by the reduced model",
    );
    assert_refused(
        &red.replace(
            "[boundary.base]\ngamma = 0.4\n\n[boundary.top]\ngamma = 1.0",
            "[boundary]\npreset = \"cone\"\nA = -0.1\nB = 1.0",
        ),
        "boundary.A",
        "≥ 0",
    );
    // and the full model refuses the reduced model's keys
    assert_refused(
        &GOOD.replace(
            "preset = \"b\"\ndelta = 0.5",
            "preset = \"cone\"\nA = 0.1\nB = 0.2",
        ),
        "boundary.A",
        "reduced model",
    );
    assert_refused(
        &GOOD.replace("K_con = 100.0\n", ""),
        "moduli.K_con",
        "missing",
    );
}

#[test]
fn band_optimizer_settings_are_checked() {
    use pellicle::numerics::neb::optimizer::OptimizerKind;
    use pellicle::scene::BandPreconditioner;
    let newton = GOOD.lines().find(|l| l.starts_with("optimizer =")).unwrap();
    let shift = GOOD.lines().find(|l| l.starts_with("shift =")).unwrap();
    // the Newton band (the default) has no springs and builds its own models
    for (extra, key) in [
        ("spring = 3.0", "neb.spring"),
        ("preconditioner = \"local\"", "neb.preconditioner"),
        ("refresh = 5", "neb.refresh"),
    ] {
        assert_refused(
            &GOOD.replace(newton, &format!("{newton}\n{extra}")),
            key,
            "not used by `optimizer = \"newton\"`",
        );
    }
    assert_refused(
        &GOOD.replace(shift, "shift = -1.0"),
        "neb.shift",
        "must be > 0",
    );
    assert_refused(
        &GOOD.replace(shift, "shift = 0.0"),
        "neb.shift",
        "must be > 0",
    );
    let s = Scene::from_toml(&GOOD.replace(shift, ""), "default", "default.toml").unwrap();
    assert_eq!(s.neb.settings.optimizer, OptimizerKind::Newton);
    assert_eq!(s.neb.settings.shift, 10.0, "the default shift");
    // FIRE with the local preconditioner: its settings are checked as before
    let fire = GOOD
        .replace(
            newton,
            "optimizer = \"fire\"\nspring = 3.0\npreconditioner = \"local\"",
        )
        .replace(shift, "");
    let with = |extra: &str| fire.replace("spring = 3.0", &format!("spring = 3.0\n{extra}"));
    assert_refused(&with("shift = -1.0"), "neb.shift", "must be > 0");
    assert_refused(&with("refresh = 0"), "neb.refresh", "at least 1");
    let hessian = fire.replace(
        "preconditioner = \"local\"",
        "preconditioner = \"hessian\"\nshift = 3.0",
    );
    assert_refused(
        &hessian,
        "neb.shift",
        "only used with `preconditioner = \"local\"`",
    );
    let s = Scene::from_toml(&fire, "default", "default.toml").unwrap();
    assert_eq!(
        s.neb.preconditioner,
        BandPreconditioner::Local {
            shift: 10.0 * s.neb.settings.spring,
            refresh: 10
        }
    );
}

/// Every checked key of `[solver]`, `[output]` and `[neb]`, keys only used with a
/// preset, and guesses that do not parse: each refused with its key (or guess)
/// and the reason.
#[test]
fn solver_output_neb_preset_keys_and_guesses_are_refused_by_name() {
    let with = |table: &str, line: &str| {
        GOOD.replace(&format!("[{table}]"), &format!("[{table}]\n{line}"))
    };
    for (text, key, reason) in [
        (
            with("solver", "gradient_tol = 0.0").replace("gradient_tol = 1e-9\n", ""),
            "solver.gradient_tol",
            "must be > 0",
        ),
        (
            GOOD.replacen("max_iter = 500", "max_iter = 0", 1),
            "solver.max_iter",
            "must be ≥ 1",
        ),
        (
            with("solver", "lbfgs_memory = 0"),
            "solver.lbfgs_memory",
            "must be ≥ 1",
        ),
        (
            with("solver", "initial_radius = -1.0"),
            "solver.initial_radius",
            "must be > 0",
        ),
        (
            GOOD.replace("samples_v = 201", "samples_v = 1"),
            "output.samples_v",
            "needs ≥ 2 samples",
        ),
        (
            GOOD.replace("samples_u = 65", "samples_u = 2"),
            "output.samples_u",
            "needs ≥ 3 samples",
        ),
        (
            GOOD.replace("images = 15", "images = 0"),
            "neb.images",
            "at least one movable image",
        ),
        (
            with("neb", "spring = 2.0"),
            "neb.spring",
            "not used by `optimizer = \"newton\"`",
        ),
        (
            GOOD.replace(
                "optimizer = \"newton\"",
                "optimizer = \"fire\"\nspring = -1.0",
            ),
            "neb.spring",
            "must be > 0",
        ),
        (
            GOOD.replace("climb_threshold = 0.1", "climb_threshold = 0.0"),
            "neb.climb_threshold",
            "must be > 0",
        ),
        (
            GOOD.replace("force_tol = 1e-5", "force_tol = -1e-5"),
            "neb.force_tol",
            "must be > 0",
        ),
        (
            GOOD.replace("max_step = 0.2", "max_step = 0.0"),
            "neb.max_step",
            "must be > 0",
        ),
        (
            GOOD.replace("perturbation = 0.05", "perturbation = -0.1"),
            "neb.perturbation",
            "must be ≥ 0",
        ),
        (
            with("boundary", "R_base = 1.2"),
            "boundary.R_base",
            "not used by preset b",
        ),
        (
            with("boundary", "A = 1.0"),
            "boundary.A",
            "only used by the reduced model's preset `cone`",
        ),
    ] {
        let msg = refusal(&text);
        assert!(
            msg.contains(key) && msg.contains(reason),
            "expected `{key}` and `{reason}` in: {msg}"
        );
    }
    for (guess, reason) in [
        ("twist:x", "the amplitude must be a finite number"),
        ("twist:inf", "the amplitude must be a finite number"),
        ("spiral", "expected cylinder, compressed"),
    ] {
        let err = guess
            .parse::<pellicle::jobs::guess::Guess>()
            .expect_err(guess)
            .to_string();
        assert!(
            err.contains(guess) && err.contains(reason),
            "{guess}: {err}"
        );
    }
}
