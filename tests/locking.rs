//! Stiff stretching without locking (issue 11 items 1 and 4): on few
//! coefficients cubic splines lock (two stretching constraints per Gauss point
//! against three fields); the projected stretching form does not, nor do
//! degrees 5 to 7, and with adapted knots the default scene's minimum is within
//! 1e-3 of its limit on at most 64 coefficients per field from K = 1e2 to 1e10.

use pellicle::jobs::guess::{self, Guess};
use pellicle::model::Model;
use pellicle::scene::Scene;

fn config(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/configs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// Least-squares slope of `log|y|` against `log x`.
fn loglog_slope(points: &[(f64, f64)]) -> f64 {
    let (xs, ys): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.abs().ln())).unzip();
    let m = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / m, ys.iter().sum::<f64>() / m);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// Family d (`configs/reduced-d.toml` on 32 coefficients): with degree 5 the full
/// model at K = 1e8 is within 1e-5 of the reduced one and the gap falls like
/// `K^(−0.93)` over 1e3 … 1e8; cubics on the same coefficients overshoot the
/// reduced energy from K = 1e6 on (locking).
#[test]
fn degree_five_does_not_lock_in_family_d() {
    let ks = [1e3, 1e4, 1e5, 1e6, 1e7, 1e8];
    let scene = |p: usize| {
        let text = config("reduced-d")
            .replace("n = 64", "n = 32")
            .replace("p = 3", &format!("p = {p}"));
        Scene::from_toml(&text, "reduced-d", "test").unwrap()
    };
    let quintic = pellicle::jobs::compare::full_versus_reduced(&scene(5), &ks).unwrap();
    let last = quintic.last().unwrap();
    let relative = last.gap.abs() / last.reduced_energy;
    let slope = loglog_slope(&quintic.iter().map(|r| (r.k, r.gap)).collect::<Vec<_>>());
    println!("p = 5, n = 32: gap at K = 1e8 {relative:.3e} relative, slope {slope:.3}");
    assert!(
        quintic.iter().all(|r| r.gap < 0.0),
        "the full minimum lies below the reduced one"
    );
    assert!(relative < 1e-5, "gap {relative}");
    assert!((slope + 1.0).abs() < 0.1, "slope {slope}");
    let cubic = pellicle::jobs::compare::full_versus_reduced(&scene(3), &[1e8]).unwrap();
    println!("p = 3, n = 32: gap at K = 1e8 {:.3e}", cubic[0].gap);
    assert!(
        cubic[0].gap > 1e-3,
        "cubics on 32 coefficients lock: {}",
        cubic[0].gap
    );
}

/// Family d on 32 cubic coefficients with `stretching = "projected"` (the
/// strains' moments against the quadratic splines, `crate::discretization::projection`): the
/// full model at K = 1e8 is within 1e-5 of the reduced one, where the standard
/// form on the same mesh is 4e-3 above it (the test above); the full minimum
/// lies below the reduced one at every K; and the K-dependent part of the gap
/// (the gap less its value at K = 1e10, this mesh's inextensible limit) falls
/// like `1/K` over K = 1e5 … 1e8.
#[test]
fn projected_stretching_does_not_lock_in_family_d() {
    let ks = [1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e10];
    let text = config("reduced-d").replace("n = 64", "n = 32\nstretching = \"projected\"");
    let scene = Scene::from_toml(&text, "reduced-d", "test").unwrap();
    let rows = pellicle::jobs::compare::full_versus_reduced(&scene, &ks).unwrap();
    for r in &rows {
        println!("K = {:e}: gap {:.4e}", r.k, r.gap);
    }
    assert!(
        rows.iter().all(|r| r.gap < 0.0),
        "the full minimum lies below the reduced one"
    );
    let at = |k: f64| rows.iter().find(|r| r.k == k).unwrap();
    let relative = at(1e8).gap.abs() / at(1e8).reduced_energy;
    assert!(relative < 1e-5, "gap at K = 1e8: {relative:.3e} relative");
    let limit = at(1e10).gap;
    let tail: Vec<(f64, f64)> = [1e5, 1e6, 1e7, 1e8]
        .iter()
        .map(|&k| (k, at(k).gap - limit))
        .collect();
    let slope = loglog_slope(&tail);
    println!("slope of the K-dependent gap over 1e5 … 1e8: {slope:.3}");
    assert!((slope + 1.0).abs() < 0.1, "slope {slope}");
}

/// The default scene with `K_rod = K_con = k` and degree `p` (rule `p + 1`).
fn stiff(k: f64, p: usize) -> Scene {
    let text = config("default")
        .replace("K_rod = 100.0", &format!("K_rod = {k:?}"))
        .replace("K_con = 100.0", &format!("K_con = {k:?}"))
        .replace("p = 3", &format!("p = {p}"))
        .replace("q = 4", &format!("q = {}", p + 1));
    Scene::from_toml(&text, "default", "test").unwrap()
}

fn adapted(scene: &Scene, tol: f64) -> pellicle::jobs::adapt::Adapted {
    let model = Model::new(scene);
    let x0 = guess::start(scene, &model, &Guess::Twist(2.0)).unwrap();
    pellicle::jobs::adapt::adapt(scene, x0, tol, 4096, &mut |_| {}).unwrap()
}

/// Degree 7 with `--adapt 5e-4`: at most 64 coefficients per field and within
/// 1e-3 of a degree-5 minimum adapted to 1e-7 (a different space and a
/// tolerance 5000 times tighter), at K = 1e4, 1e8 and 1e10.
#[test]
fn degree_seven_on_adapted_knots_meets_1e_3_on_64_coefficients() {
    for k in [1e4, 1e8, 1e10] {
        let a = adapted(&stiff(k, 7), 5e-4);
        let reference = adapted(&stiff(k, 5), 1e-7).relaxation.energy;
        let n = a.levels.last().unwrap().n;
        let error = (a.relaxation.energy - reference) / reference;
        println!(
            "K = {k:e}: n = {n}, energy {:.8}, error {error:.2e} (reference {reference:.10})",
            a.relaxation.energy
        );
        assert!(a.converged, "{}", a.reason);
        assert!(n <= 64, "K = {k:e}: {n} coefficients");
        assert!(error > 0.0 && error < 1e-3, "K = {k:e}: error {error}");
    }
}

/// The default scene on 16 uniform cubic coefficients: with the projected form
/// the minimum energy stays bounded as K grows from 1e8 to 1e10 (it changes by
/// less than 1e-2 and stays below the inextensible limit, the reduced model
/// with the height constraint), where the standard form's grows with K
/// (locking: 14.6 at 1e8, 692 at 1e10).
#[test]
fn projected_stretching_does_not_lock_on_the_default_scene() {
    let limit = {
        let scene = Scene::from_toml(&config("reduced-b"), "reduced-b", "test").unwrap();
        let model = Model::new(&scene);
        let x0 = guess::start(&scene, &model, &Guess::Twist(1.0)).unwrap();
        pellicle::jobs::inextensible::relax_scene(&scene, &model, x0)
            .unwrap()
            .energy
    };
    let energy = |k: f64, stretching: &str| {
        let text = config("default")
            .replace("K_rod = 100.0", &format!("K_rod = {k:?}"))
            .replace("K_con = 100.0", &format!("K_con = {k:?}"))
            .replace("max_iter = 500", "max_iter = 2000")
            .replace("n = 16", &format!("n = 16\nstretching = \"{stretching}\""));
        let scene = Scene::from_toml(&text, "default", "test").unwrap();
        let model = Model::new(&scene);
        let x0 = guess::start(&scene, &model, &Guess::Twist(2.0)).unwrap();
        let rel =
            pellicle::jobs::nested::relax(&scene, &model, x0, None::<pellicle::numerics::Silent>)
                .unwrap()
                .relaxation;
        assert!(rel.is_minimum(), "K = {k:e}, {stretching}: {}", rel.status);
        rel.energy
    };
    let (p8, p10) = (energy(1e8, "projected"), energy(1e10, "projected"));
    let (s8, s10) = (energy(1e8, "standard"), energy(1e10, "standard"));
    println!("limit {limit:.6}; projected {p8:.6} → {p10:.6}; standard {s8:.6} → {s10:.6}");
    assert!(
        (p10 - p8).abs() < 1e-2 && p10 < limit,
        "projected: {p8} → {p10}, limit {limit}"
    );
    assert!(s10 > 10.0 * s8 && s8 > limit, "standard: {s8} → {s10}");
}

/// The error bracket of projected stretching (`adapt::projection_bracket`): the
/// projected minimum and the standard form's energy of the same shape enclose
/// the limit, here a standard-form minimum on 128 coefficients graded 16:1 (at
/// K = 1e4 on 32 graded coefficients, where the bracket is 2.4e-4 wide, and at
/// K = 1e6 on 32 uniform ones, 2.5e-2 wide).
#[test]
fn the_projection_bracket_encloses_the_limit() {
    for (k, mesh) in [(1e4, "n = 32\ngrading = 16.0"), (1e6, "n = 32")] {
        let minimum = |discretization: &str| {
            let text = config("default")
                .replace("K_rod = 100.0", &format!("K_rod = {k:?}"))
                .replace("K_con = 100.0", &format!("K_con = {k:?}"))
                .replace("n = 16", discretization);
            let scene = Scene::from_toml(&text, "default", "test").unwrap();
            let model = Model::new(&scene);
            let x0 = guess::start(&scene, &model, &Guess::Twist(2.0)).unwrap();
            let rel = pellicle::jobs::stiffen::relax(
                &scene,
                &model,
                x0,
                None::<pellicle::numerics::Silent>,
            )
            .unwrap()
            .nested
            .relaxation;
            assert!(rel.is_minimum(), "{discretization}: {}", rel.status);
            (scene, rel)
        };
        let (scene, rel) = minimum(&format!("{mesh}\nstretching = \"projected\""));
        let b = pellicle::jobs::adapt::projection_bracket(&scene, &rel)
            .unwrap()
            .unwrap();
        let (_, reference) = minimum("n = 128\ngrading = 16.0");
        println!(
            "K = {k:e}: [{:.10}, {:.10}] (width {:.2e}), limit {:.10}",
            rel.energy, b.standard_energy, b.width, reference.energy
        );
        assert!(rel.energy < reference.energy && reference.energy < b.standard_energy);
        assert!(b.width < 3e-2);
    }
}
