//! The inextensible limit of the default scene (issue 11 item 3): the reduced
//! model with preset b holds the height `L0 − δ` by an axial force, with preset c
//! also the end rotation `ψ(L0) = 0`. Tested: the constraints to 1e-12, the force
//! against a central difference of the minimum energy in `δ`, the Lagrangian's
//! exact derivatives against finite differences, convergence under refinement,
//! mirror twins, the full model at growing stretching stiffness staying below its
//! own inextensible limit, and the refusals.

mod common;
use common::Rng;
use pellicle::jobs::guess::{self, Guess};
use pellicle::jobs::inextensible;
use pellicle::model::Model;
use pellicle::numerics::landscape::Landscape;
use pellicle::scene::Scene;

/// The reduced default scene: family b, `δ = delta`, `n` coefficients.
fn reduced_b(delta: f64, n: usize) -> Scene {
    reduced("b", delta, n)
}

/// The reduced default scene with `preset` (b or c), `δ = delta`, `n` coefficients.
fn reduced(preset: &str, delta: f64, n: usize) -> Scene {
    let text = format!(
        "name = \"reduced-{preset}\"\nmodel = \"reduced\"\n[geometry]\nR0 = 1.0\nL0 = 4.0\n[moduli]\nrho = 1.0\nB1 = 1.0\nB2 = 2.0\nT = 1.0\nB_con = 1.0\n\
         [boundary]\npreset = \"{preset}\"\ndelta = {delta:?}\n[discretization]\nn = {n}\n[solver]\ngradient_tol = 1e-10\n[neb]\nfrom = \"twist:1\"\n"
    );
    Scene::from_toml(&text, "reduced", "test").unwrap()
}

fn constrained(scene: &Scene, guess: Guess) -> inextensible::Constrained {
    let model = Model::new(scene);
    let x0 = guess::start(scene, &model, &guess).unwrap();
    inextensible::relax(scene, &model, x0).unwrap()
}

#[test]
fn the_height_is_held_and_the_force_is_minus_the_energys_slope() {
    let scene = reduced_b(0.5, 32);
    let c = constrained(&scene, Guess::Twist(1.0));
    println!(
        "Π = {:.12}, force {:.10}, height {:.15}, {} values of μ",
        c.relaxation.energy, c.force, c.height, c.outer
    );
    assert!(
        (c.height - 3.5).abs() <= 1e-12 * scene.l0,
        "height {}",
        c.height
    );
    assert!(c.relaxation.is_minimum());
    assert!(c.force > 0.0, "a compression needs a compressive force");
    // the energy is Π alone: the sum of its terms
    let model = Model::new(&scene);
    let terms: f64 = model.breakdown(&c.relaxation.x).unwrap().iter().sum();
    assert!((terms - c.relaxation.energy).abs() < 1e-12 * terms);
    // dΠ*/dδ = −dΠ*/dH = μ
    let eps = 1e-4;
    let e = |d: f64| {
        constrained(&reduced_b(d, 32), Guess::Twist(1.0))
            .relaxation
            .energy
    };
    let slope = (e(0.5 + eps) - e(0.5 - eps)) / (2.0 * eps);
    println!("central difference {slope:.10}");
    assert!(
        (slope - c.force).abs() < 1e-6 * c.force,
        "{slope} against {}",
        c.force
    );
    // the mirror twin: same energy and force
    let m = constrained(&scene, Guess::Twist(-1.0));
    assert!((m.relaxation.energy - c.relaxation.energy).abs() < 1e-10 * c.relaxation.energy);
    assert!((m.force - c.force).abs() < 1e-8 * c.force);
}

#[test]
fn the_lagrangian_has_exact_derivatives() {
    let scene = reduced_b(0.5, 12);
    let Model::Reduced(mut m) = Model::new(&scene) else {
        unreachable!()
    };
    m.density.axial = 2.7;
    let mut rng = Rng(7);
    let x: Vec<f64> = (0..m.dim()).map(|_| 0.3 * rng.next()).collect();
    let (e, g, h) = m.hessian(&x).unwrap();
    let (e2, g2) = m.gradient(&x).unwrap();
    assert!((e - e2).abs() < 1e-13 * e.abs().max(1.0));
    assert!(g
        .iter()
        .zip(&g2)
        .all(|(a, b)| (a - b).abs() < 1e-12 * a.abs().max(1.0)));
    let step = 1e-6;
    for i in 0..m.dim() {
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[i] += step;
        xm[i] -= step;
        let fd = (m.energy(&xp).unwrap() - m.energy(&xm).unwrap()) / (2.0 * step);
        assert!(
            (fd - g[i]).abs() < 1e-6 * g[i].abs().max(1.0),
            "gradient {i}: {fd} vs {}",
            g[i]
        );
        let (gp, gm) = (m.gradient(&xp).unwrap().1, m.gradient(&xm).unwrap().1);
        for j in 0..m.dim() {
            let fd = (gp[j] - gm[j]) / (2.0 * step);
            let exact = h.get(i, j);
            assert!(
                (fd - exact).abs() < 1e-5 * exact.abs().max(1.0),
                "Hessian ({i}, {j}): {fd} vs {exact}"
            );
        }
    }
}

/// The constrained minimum converges at order 4 and its finest levels agree to
/// 1e-8 with the Richardson limit.
#[test]
fn the_constrained_minimum_converges_under_refinement() {
    let (study, order) = refined("b", 259.0);
    assert_eq!(study.reference_kind, "richardson");
    assert!((order - 4.0).abs() < 0.5, "order {order}");
}

/// The `n` study of the reduced default scene with `preset` from n = 16: its
/// levels with at least `converged_from` coefficients lie within 1e-8 of the
/// Richardson limit (asserted); the study and its observed order.
fn refined(preset: &str, converged_from: f64) -> (pellicle::jobs::converge::Study, f64) {
    use pellicle::jobs::converge;
    let scene = reduced(preset, 0.5, 16);
    let starts = converge::starts(
        &scene,
        converge::Job::Relax,
        pellicle::files::shapefile::resolve,
    )
    .unwrap();
    let study = converge::study(&scene, &starts, "n").unwrap();
    let order = study.observed_order.expect("an order");
    println!("order {order:.3}, limit {:.12}", study.reference);
    for level in study.levels.iter().filter(|l| l.value >= converged_from) {
        assert!(
            level.error.abs() < 1e-8 * study.reference,
            "n = {}: {}",
            level.value,
            level.error
        );
    }
    (study, order)
}

/// The full model's minimum lies below its inextensible limit at every K (a
/// shape of the constrained reduced model is a shape of the full one with no
/// stretching energy) and rises toward it as K grows; the gap is printed.
#[test]
fn the_full_model_rises_toward_its_inextensible_limit() {
    let limit = constrained(&reduced_b(0.5, 64), Guess::Twist(1.0))
        .relaxation
        .energy;
    full_model_rises_toward("b", Guess::Twist(2.0), limit);
}

/// The full model of the default scene with `preset`, relaxed from `guess` with
/// knots adapted to 1e-5 at `K_rod = K_con = K` for K = 1e2 … 1e8: below `limit`
/// and rising with K (the gap printed).
fn full_model_rises_toward(preset: &str, guess: Guess, limit: f64) {
    let default =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap()
            .replace("preset = \"b\"", &format!("preset = \"{preset}\""));
    let mut last = 0.0;
    for k in [1e2, 1e4, 1e6, 1e8] {
        let text = default
            .replace("K_rod = 100.0", &format!("K_rod = {k:?}"))
            .replace("K_con = 100.0", &format!("K_con = {k:?}"));
        let scene = Scene::from_toml(&text, "default", "test").unwrap();
        let model = Model::new(&scene);
        let x0 = guess::start(&scene, &model, &guess).unwrap();
        let a = pellicle::jobs::adapt::adapt(&scene, x0, 1e-5, 4096, &mut |_| {}).unwrap();
        let e = a.relaxation.energy;
        println!(
            "K = {k:e}: full {e:.8} (n = {}), gap to the limit {:.4e}",
            a.levels.last().unwrap().n,
            limit - e
        );
        assert!(e < limit, "K = {k:e}: {e} not below {limit}");
        assert!(e > last, "K = {k:e}: {e} does not rise");
        last = e;
    }
}

#[test]
fn unsupported_constraints_and_bad_compressions_are_refused_by_name() {
    let base = reduced_b(0.5, 16).source;
    for (from, to, key, reason) in [
        (
            "delta = 0.5",
            "delta = 4.0",
            "boundary.delta",
            "strictly between 0 and L0",
        ),
        (
            "delta = 0.5",
            "delta = -0.1",
            "boundary.delta",
            "strictly between 0 and L0",
        ),
        ("delta = 0.5", "", "boundary.delta", "missing"),
    ] {
        let text = base.replace(from, to);
        let err = Scene::from_toml(&text, "x", "test")
            .expect_err(to)
            .to_string();
        assert!(err.contains(key) && err.contains(reason), "{to}: {err}");
    }
    // the band does not hold the constraint: refused with the reason
    let scene = reduced_b(0.5, 16);
    let model = Model::new(&scene);
    let err = pellicle::jobs::transition::endpoint(
        &scene,
        &model,
        &Guess::Twist(1.0),
        None::<common::Quiet>,
    )
    .err()
    .expect("refused")
    .to_string();
    assert!(err.contains("height constraint"), "{err}");
}

/// Preset c: the height and the end rotation held to 1e-12 (the rotation also
/// from the surface integrated independently), a constrained minimum in the whole
/// space, the force against a central difference, above preset b's minimum (one
/// constraint more), and the mirror twin.
#[test]
fn preset_c_holds_the_height_and_the_end_rotation() {
    let scene = reduced("c", 0.5, 32);
    let c = constrained(&scene, Guess::Twist(1.0));
    let rotation = c.rotation.expect("preset c holds the rotation");
    println!(
        "Π = {:.12}, force {:.10}, height {:.15}, ψ(L0) = {:.2e}, {} values of μ",
        c.relaxation.energy, c.force, c.height, rotation.value, c.outer
    );
    assert!(
        (c.height - 3.5).abs() <= 1e-12 * scene.l0,
        "height {}",
        c.height
    );
    assert!(rotation.value.abs() <= 1e-12, "ψ(L0) = {}", rotation.value);
    assert_eq!(rotation.unstable, 0);
    assert!(c.relaxation.is_minimum() && c.force > 0.0);
    let model = Model::new(&scene);
    let Model::Reduced(m) = &model else {
        unreachable!()
    };
    let top = pellicle::model::reduced::surface_points(m, &c.relaxation.x, &[scene.l0]).unwrap();
    assert!(top[0].psi[0].abs() < 1e-12, "ψ(L0) = {}", top[0].psi[0]);
    // the constraint holds the Gauss rule's ∫ z', the surface integrates z' adaptively
    assert!((top[0].z[0] - 3.5).abs() < 1e-9, "z(L0) = {}", top[0].z[0]);
    // the shape is not the untwisted state: it rotates in the middle
    let mid =
        pellicle::model::reduced::surface_points(m, &c.relaxation.x, &[0.5 * scene.l0]).unwrap();
    println!("ψ(L0/2) = {:.6}", mid[0].psi[0]);
    assert!(mid[0].psi[0].abs() > 0.1);
    let terms: f64 = model.breakdown(&c.relaxation.x).unwrap().iter().sum();
    assert!((terms - c.relaxation.energy).abs() < 1e-12 * terms);
    let b = constrained(&reduced_b(0.5, 32), Guess::Twist(1.0));
    assert!(c.relaxation.energy > b.relaxation.energy);
    let eps = 1e-4;
    let e = |d: f64| {
        constrained(&reduced("c", d, 32), Guess::Twist(1.0))
            .relaxation
            .energy
    };
    let slope = (e(0.5 + eps) - e(0.5 - eps)) / (2.0 * eps);
    println!("central difference {slope:.10}");
    assert!(
        (slope - c.force).abs() < 1e-6 * c.force,
        "{slope} against {}",
        c.force
    );
    let m = constrained(&scene, Guess::Twist(-1.0));
    assert!((m.relaxation.energy - c.relaxation.energy).abs() < 1e-10 * c.relaxation.energy);
    let mirrored: Vec<f64> = c.relaxation.x.iter().map(|x| -x).collect();
    assert!(m
        .relaxation
        .x
        .iter()
        .zip(&mirrored)
        .all(|(a, b)| (a - b).abs() < 1e-6));
}

/// Preset c's minimum converges, and its finest levels agree to 1e-8 with the
/// Richardson limit. The order is below preset b's 4: the S-shaped shear crosses
/// 0 in the middle, where no strain depends on `γ''` (`r''`, `ψ''`, `z''` lose
/// their `γ''` terms at `γ = 0`), so the Euler–Lagrange equation degenerates there
/// and `γ''` jumps, inside a knot span of the C² cubic splines.
#[test]
fn preset_c_converges_under_refinement() {
    let (_, order) = refined("c", 515.0);
    assert!(order > 3.0 && order < 4.5, "order {order}");
}

/// The full model in family c lies below the reduced preset c minimum and rises
/// toward it as K grows.
#[test]
fn the_full_model_in_family_c_rises_toward_its_limit() {
    let limit = constrained(&reduced("c", 0.5, 64), Guess::Twist(1.0))
        .relaxation
        .energy;
    full_model_rises_toward("c", Guess::Twist(1.0), limit);
}

/// Preset c refuses knots that are not symmetric about the middle, spontaneous
/// strains that break the symmetry, and a guess with no antisymmetric shear.
#[test]
fn preset_c_refuses_what_breaks_its_symmetry() {
    let base = reduced("c", 0.5, 16).source;
    for (from, to, reason) in [
        (
            "n = 16",
            "knots = [0.5, 1.0, 2.0, 3.0]",
            "knots must be symmetric",
        ),
        (
            "[solver]",
            "[spontaneous]\nkappa2 = { v = [0.0, 4.0], value = [0.0, 0.5] }\n[solver]",
            "not symmetric",
        ),
        (
            "[solver]",
            "[spontaneous]\ntau = 0.3\n[solver]",
            "not symmetric",
        ),
    ] {
        let scene = Scene::from_toml(&base.replace(from, to), "x", "test").unwrap();
        let model = Model::new(&scene);
        let x0 = guess::start(&scene, &model, &Guess::Twist(1.0)).unwrap();
        let err = inextensible::relax(&scene, &model, x0)
            .expect_err(to)
            .to_string();
        println!("{to}: {err}");
        assert!(err.contains(reason), "{to}: {err}");
    }
    // κ1* is even under the symmetry (the mirror and the turn each reverse κ1)
    let text = base.replace("[solver]", "[spontaneous]\nkappa1 = 0.3\n[solver]");
    let scene = Scene::from_toml(&text, "x", "test").unwrap();
    let c = constrained(&scene, Guess::Twist(1.0));
    assert_eq!(c.rotation.map(|r| r.unstable), Some(0));
    let scene = reduced("c", 0.5, 16);
    let model = Model::new(&scene);
    let x0 = guess::start(&scene, &model, &Guess::Cylinder).unwrap();
    let err = inextensible::relax(&scene, &model, x0)
        .expect_err("γ ≡ 0")
        .to_string();
    assert!(err.contains("twist:1"), "{err}");
}
