//! `pellicle continue` on the default scene (issue 14): the untwisted compressed
//! state continued in `δ` loses stability to the two mirror twisted branches at
//! the closed-form critical compression, which grow as `(δ − δ_c)^{1/2}`.
//!
//! Closed form (MODEL.md §2–3, helix): about the compressed cylinder
//! `r = R0, z = (1 − ε)v` the energy's second variation in `ψ` alone (the mirror
//! symmetry decouples it from `r` and `z`) is
//! `½ ∫ [(T − K_rod R0² ε/(1 − ε)) ψ'² + B1 R0² ψ''²/(1 − ε)²] dv` (times
//! `2πR0ρ`). With the top's rotation free the uniform twist `ψ = a v` (no `ψ''`,
//! and exactly a spline) goes unstable first, at `ε_c/(1 − ε_c) = T/(K_rod R0²)`:
//! `δ_c = L0 T/(K_rod R0² + T)`, on every mesh (4/101 on the default scene).

mod common;

use pellicle::jobs::branch::{self, Origin, Request, SceneFamily};
use pellicle::jobs::guess::Guess;
use pellicle::model::Model;
use pellicle::numerics::continuation::{Kind, Stop};
use pellicle::numerics::landscape::Landscape;
use pellicle::numerics::minimize;
use pellicle::numerics::Silent;

fn request(from: f64, to: f64) -> Request {
    Request {
        key: "boundary.delta".into(),
        from: Some(from),
        to,
        step: None,
        max_step: None,
        max_points: None,
        switch: true,
        switch_all: true,
        barriers: 8,
    }
}

/// The default scene with a tighter corrector tolerance.
fn scene() -> pellicle::scene::Scene {
    let text = common::config("default")
        .source
        .replace("gradient_tol = 1e-9", "gradient_tol = 1e-11");
    pellicle::scene::Scene::from_toml(&text, "default", "x.toml").unwrap()
}

/// The default scene's branches from the compressed state over δ = 0.01 … 0.1
/// (through the pitchfork), followed once for the tests that read them.
fn pitchfork() -> &'static branch::Continuation {
    static C: std::sync::OnceLock<branch::Continuation> = std::sync::OnceLock::new();
    C.get_or_init(|| {
        branch::run(
            &scene(),
            &Guess::Compressed,
            &request(0.01, 0.1),
            &mut Silent,
            &mut quiet,
        )
        .unwrap()
    })
}

#[test]
fn the_compressed_state_loses_stability_to_two_mirror_twisted_branches() {
    let scene = scene();
    let c = pitchfork();
    let (r0, l0) = (scene.r0, scene.l0);
    let (k, t) = (scene.moduli.k_rod, scene.moduli.t);
    let compressed = |d: f64| std::f64::consts::PI * r0 * k * d * d / l0;
    let delta_c = l0 * t / (k * r0 * r0 + t);

    // the compressed branch: the closed-form energy, a minimum below δ_c only
    let first = &c.branches[0];
    assert_eq!(first.branch.stop, Stop::Reached);
    for (i, p) in first.branch.points.iter().enumerate() {
        let e = compressed(p.lambda);
        assert!(
            (p.energy - e).abs() <= 1e-12 * e,
            "{} against {e}",
            p.energy
        );
        assert!(first.end_rotation[i].abs() < 1e-12);
        if (p.lambda - delta_c).abs() > 1e-6 {
            assert_eq!(p.unstable == 0, p.lambda < delta_c, "{p:?}");
        }
    }
    let b = &first.branch.bifurcations[0];
    assert_eq!((b.kind, b.crossing), (Kind::BranchPoint, 0));
    let at = first.branch.points[b.index].lambda;
    assert!(
        (at - delta_c).abs() < 1e-8,
        "branch point at {at}, closed form {delta_c}"
    );

    // the two side branches of the first branch point: mirror twins
    let sides: Vec<_> = c
        .branches
        .iter()
        .filter(|r| matches!(r.origin, Origin::Switched { bifurcation: 0, .. }))
        .collect();
    assert_eq!(sides.len(), 2);
    let (plus, minus) = (sides[0], sides[1]);
    for side in [plus, minus] {
        assert_eq!(side.branch.stop, Stop::Reached);
        let points = &side.branch.points;
        assert_eq!(points[0].lambda, at);
        for p in &points[1..] {
            assert!(p.lambda > at && p.unstable == 0, "{p:?}");
            // below the compressed state, which it meets at δ_c
            assert!(p.energy < compressed(p.lambda), "{p:?}");
        }
        let p = &points[1];
        let gap = compressed(p.lambda) - p.energy;
        assert!(
            gap < 1e-2 * (compressed(p.lambda) - compressed(at)),
            "energy gap {gap} at δ − δ_c = {}",
            p.lambda - at
        );
        let near: Vec<(f64, f64)> = points[1..]
            .iter()
            .zip(&side.end_rotation[1..])
            .filter(|(p, _)| p.lambda - at < 5e-3)
            .map(|(p, psi)| (p.lambda - at, psi.abs()))
            .collect();
        assert!(near.len() >= 4, "{near:?}");
        let slope = common::log_slope(&near);
        assert!((slope - 0.5).abs() < 0.05, "exponent {slope}: {near:?}");
    }
    let (a, z) = (
        plus.end_rotation.last().unwrap(),
        minus.end_rotation.last().unwrap(),
    );
    assert!(*a > 0.1 && (a + z).abs() < 1e-9 * a, "{a} and {z}");
    let (ea, ez) = (
        plus.branch.points.last().unwrap().energy,
        minus.branch.points.last().unwrap().energy,
    );
    assert!((ea - ez).abs() < 1e-10 * ea, "{ea} and {ez}");
}

#[test]
fn branch_points_agree_with_the_endpoint_finder_from_the_same_shape() {
    let c = pitchfork();
    let family = SceneFamily::new(&c.scene, "boundary.delta").unwrap();
    let twisted = &c.branches[1].branch;
    for p in [
        &twisted.points[3],
        &twisted.points[twisted.points.len() - 1],
    ] {
        let at = family.scene_at(p.lambda).unwrap();
        let model = Model::new(&at);
        let norms = pellicle::jobs::norms::solver_norms(&at, &model).unwrap();
        let rel = minimize::relax(
            model.landscape(),
            &norms,
            p.x.clone(),
            &at.solver,
            None::<Silent>,
        )
        .unwrap();
        assert!(rel.is_minimum());
        let dx = rel
            .x
            .iter()
            .zip(&p.x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(dx < 1e-10, "coefficients differ by {dx}");
        let e = model.energy(&rel.x).unwrap();
        assert!((e - p.energy).abs() < 1e-10 * e, "{e} against {}", p.energy);
    }
}

#[test]
fn bad_parameters_are_refused_naming_the_key() {
    let scene = common::config("default");
    for (key, to, expected) in [
        ("discretization.n", 32.0, "a parameter is a numeric key"),
        ("boundary.nope", 1.0, "does not set it"),
        ("boundary.preset", 1.0, "not a number"),
        ("moduli.K_rod", -1.0, "moduli.K_rod"),
        ("boundary.delta", 0.5, "two different"),
    ] {
        let mut r = request(0.5, to);
        r.key = key.into();
        r.from = None;
        let err = branch::run(&scene, &Guess::Compressed, &r, &mut Silent, &mut quiet)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(expected) && (expected == "two different" || err.contains(key)),
            "{key}: {err}"
        );
    }
}

#[test]
fn the_cli_writes_a_branch_file() {
    let dir = common::tmpdir("continue");
    let out = dir.join("b.h5");
    let run = common::run_to(
        &[
            "continue",
            "configs/default.toml",
            "--param",
            "boundary.delta",
            "--from",
            "0.01",
            "--to",
            "0.06",
        ],
        &out,
    );
    let stdout = common::success_stdout(&run);
    assert!(
        stdout.contains("bifurcation 0: branch point at boundary.delta = 0.0396039603"),
        "{stdout}"
    );
    let file = hdf5::File::open(&out).unwrap();
    let g = file.group("branches").unwrap();
    let read = |name: &str| -> Vec<f64> { g.dataset(name).unwrap().read_raw().unwrap() };
    let (psi, delta, of) = (
        read("end_rotation"),
        read("parameter"),
        read("branch_index"),
    );
    assert_eq!(psi.len(), delta.len());
    // branch 1 (twisted) ends twisted: its last point is the one before branch 2's first
    let (first, points) = (read("first_point"), read("points"));
    assert_eq!(first[1] + points[1], first[2]);
    let last = first[2] as usize - 1;
    assert_eq!(of[last], 1.0);
    assert!(psi[last].abs() > 0.1);
    let r = file.dataset("branches/coefficients/r").unwrap();
    assert_eq!(r.shape(), [psi.len(), 16]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Thesis Fig. 4.2: increasing the basal radius, the (1, 2, 1) set's twisted
/// minimum disappears at a fold and snaps through to another (the "not smooth"
/// kinematics), with a barrier between the two that vanishes as
/// `(R_c − R)^{3/2}` toward the fold; the (100, 1, 1) set's kinematics is smooth.
#[test]
fn the_thesis_radius_kinematics_snaps_through_for_1_2_1_and_is_smooth_for_100_1_1() {
    let radius = |set: &str, to: f64| {
        let scene = common::config(&format!("thesis/radius-{set}"));
        let r = Request {
            key: "boundary.R_base".into(),
            from: None,
            to,
            switch_all: false,
            ..request(0.0, 0.0)
        };
        branch::run(&scene, &Guess::Compressed, &r, &mut Silent, &mut quiet).unwrap()
    };
    let smooth = radius("100-1-1", 3.0);
    assert!(
        smooth.branches.len() >= 3,
        "the twisted branches are followed"
    );
    for b in &smooth.branches {
        assert_eq!(b.branch.stop, Stop::Reached);
        assert!(b.branch.bifurcations.iter().all(|x| x.kind != Kind::Fold));
    }
    assert!(smooth.jumps.is_empty());

    let c = radius("1-2-1", 2.3);
    // each twisted twin folds once in this range, where its minimum disappears
    assert_eq!(c.jumps.len(), 2, "{:?}", c.jumps);
    for j in &c.jumps {
        let b = &c.branches[j.branch].branch;
        let fold = &b.bifurcations[j.bifurcation];
        assert_eq!(fold.kind, Kind::Fold);
        assert!(b.points[fold.index].slope.abs() < 1e-3 * b.points[fold.index - 1].slope.abs());
        assert!(j.past > j.fold && j.energy < j.fold_energy, "{j:?}");
        // it lands on a distinct minimum: the end rotation changes
        assert!((j.end_rotation - j.fold_end_rotation).abs() > 1e-2, "{j:?}");
        let rows = &j.barriers;
        assert!(rows.len() >= 3, "{}", j.barriers_stop);
        assert!(rows
            .iter()
            .all(|r| r.first_order && r.forward > 0.0 && r.backward > 0.0));
        assert!(
            rows.windows(2).all(|w| w[1].forward > w[0].forward),
            "{rows:?}"
        );
        let near: Vec<(f64, f64)> = rows[..3]
            .iter()
            .map(|r| (j.fold - r.lambda, r.forward))
            .collect();
        let slope = common::log_slope(&near);
        assert!(
            (slope - 1.5).abs() < 0.1,
            "barrier exponent {slope}: {near:?}"
        );
    }
    // the mirror twins jump alike
    let (a, b) = (&c.jumps[0], &c.jumps[1]);
    assert!((a.fold - b.fold).abs() < 1e-9 && (a.energy - b.energy).abs() < 1e-9 * a.energy);
    assert!((a.end_rotation + b.end_rotation).abs() < 1e-9);
}

/// A branch of minima in a modulus from a saved shape: it starts at the shape's
/// energy, and its energy changes by the envelope theorem, `dE/dT = ∂E/∂T =
/// E_twist/T` (the energy is linear in `T` at a fixed shape), checked by the
/// trapezoid rule between consecutive points. A spontaneous strain, absent from
/// the file, is refused until the file sets it.
#[test]
fn a_branch_in_a_modulus_from_a_saved_shape_obeys_the_envelope_theorem() {
    let dir = common::tmpdir("continue-modulus");
    let shape = dir.join("s.h5");
    let relax = common::run_to(
        &[
            "relax",
            "configs/default.toml",
            "--guess",
            "twist:2",
            "--no-estimate",
        ],
        &shape,
    );
    common::success_stdout(&relax);
    let scene = common::config("default");
    let r = Request {
        key: "moduli.T".into(),
        from: None,
        to: 3.0,
        ..request(0.0, 0.0)
    };
    let c = branch::run(
        &scene,
        &pellicle::files::shapefile::resolve(pellicle::jobs::guess::Named::File(shape.clone()))
            .unwrap(),
        &r,
        &mut Silent,
        &mut quiet,
    )
    .unwrap();
    let b = &c.branches[0];
    assert_eq!(b.branch.stop, Stop::Reached);
    // the saved shape's energy, read back
    let saved = pellicle::files::shapefile::read_shape(&shape)
        .unwrap()
        .energy;
    assert!(
        (b.branch.points[0].energy - saved).abs() < 1e-10 * saved,
        "{} against {saved}",
        b.branch.points[0].energy
    );
    let twist = pellicle::physics::energy::TERM_NAMES
        .iter()
        .position(|t| *t == "twist")
        .unwrap();
    for (w, t) in b.branch.points.windows(2).zip(b.terms.windows(2)) {
        let (p, q) = (&w[0], &w[1]);
        assert_eq!((p.unstable, q.unstable), (0, 0));
        let slope = (q.energy - p.energy) / (q.lambda - p.lambda);
        let trapezoid = 0.5 * (t[0][twist] / p.lambda + t[1][twist] / q.lambda);
        assert!(
            (slope - trapezoid).abs() < 1e-3 * trapezoid,
            "{slope} against {trapezoid}"
        );
    }
    let mut r = r;
    r.key = "spontaneous.tau".into();
    let err = branch::run(&scene, &Guess::Compressed, &r, &mut Silent, &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("spontaneous.tau") && err.contains("does not set it"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A silent observer for the bands of snap-throughs.
fn quiet() -> Box<dyn pellicle::numerics::neb::BandObserver> {
    Box::new(Silent)
}
