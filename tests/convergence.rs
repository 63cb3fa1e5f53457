//! Convergence of the default scene's minimum energy under refinement of `n`, and
//! insensitivity of the energy of a fixed shape to the number of Gauss points.

mod common;
use common::{default_scene, relax};
use pellicle::jobs::guess::Guess;
use pellicle::model::Model;

/// On uniform cubic knots with 8, 16, 32, 64 spans (`n = p + spans`: each space
/// nested in the next, `h` halved), the minimum energy falls at every level and
/// the observed order of its last differences is within 0.5 of `2(p − 1) = 4`.
#[test]
fn minimum_energy_converges_at_order_4_on_halved_nested_meshes() {
    let levels = [11usize, 19, 35, 67];
    let energies: Vec<f64> = levels
        .iter()
        .map(|&n| {
            let (_, rel) = relax(&default_scene(n), Guess::Twist(2.0));
            assert!(rel.status.accepted(), "n = {n}: {}", rel.status);
            assert!(rel.is_minimum(), "n = {n}");
            println!("n = {n:3}: minimum energy {:.15}", rel.energy);
            rel.energy
        })
        .collect();
    // Differences of successive levels: d_k = E(n_k) − E(n_{k+1}) ~ C h^order.
    let d: Vec<f64> = energies.windows(2).map(|w| w[0] - w[1]).collect();
    let orders: Vec<f64> = d.windows(2).map(|w| (w[0] / w[1]).abs().log2()).collect();
    println!("successive differences {d:?}, observed orders {orders:.2?} (theory 2(p-1) = 4)");
    // A minimum of a finer (nested) space has lower energy.
    assert!(
        d.iter().all(|x| *x > 0.0),
        "energies must decrease under refinement: {energies:?}"
    );
    let last = orders[orders.len() - 1];
    assert!((last - 4.0).abs() < 0.5, "observed order {orders:?}");
}

/// Issue 10: the endpoint finder in function-space norms. From `twist:2` the
/// default scene relaxes and is certified a minimum at every `n = 16 … 1024`, the
/// Newton iterations at most twice those at `n = 16`, and the energies at
/// `n = 512, 1024` agree with the Richardson limit (order 4): that of
/// `n = 256, 512` with that of `n = 128, 256`, and `n = 1024` with it to twice its
/// predicted discretization error plus a rounding allowance of 2e-11 (the energy's
/// rounding noise at `n = 1024` is about 1e-11).
#[test]
fn iterations_do_not_grow_with_n_and_fine_minima_match_the_richardson_limit() {
    let levels = [16usize, 32, 64, 128, 256, 512, 1024];
    let mut iterations = vec![];
    let mut energies = vec![];
    for &n in &levels {
        let (_, rel) = relax(&default_scene(n), Guess::Twist(2.0));
        println!(
            "n = {n:4}: {} after {} iterations, E = {:.15}, |g|_M^-1 = {:.2e}, lambda_min = {:.6}",
            rel.status, rel.iterations, rel.energy, rel.gradient_norm, rel.spectrum.lowest
        );
        assert!(rel.status.accepted(), "n = {n}: {}", rel.status);
        assert!(rel.is_minimum(), "n = {n}: not certified");
        iterations.push(rel.iterations);
        energies.push(rel.energy);
    }
    let most = *iterations.iter().max().unwrap();
    assert!(most <= 2 * iterations[0], "iterations {iterations:?}");
    let e = |n: usize| energies[levels.iter().position(|&m| m == n).unwrap()];
    // Richardson at order 4: the differences fall by 2⁴ …
    let (d1, d2, d3) = (e(64) - e(128), e(128) - e(256), e(256) - e(512));
    for (a, b) in [(d1, d2), (d2, d3)] {
        assert!(
            (a / b).log2() > 3.7 && (a / b).log2() < 4.3,
            "{d1:e} {d2:e} {d3:e}"
        );
    }
    // … the limits from (128, 256) and (256, 512) agree to a tenth of the first's
    // correction, and n = 1024 lies above the second by its predicted error.
    let (coarse, limit) = (e(256) - d2 / 15.0, e(512) - d3 / 15.0);
    assert!(
        (coarse - limit).abs() < 0.1 * d2 / 15.0,
        "{coarse} vs {limit}"
    );
    let predicted = d3 / 15.0 / 16.0;
    let error = e(1024) - limit;
    println!("n = 1024: E - E_inf = {error:.3e}, predicted {predicted:.3e}");
    assert!(
        error.abs() <= 2.0 * predicted + 2e-11,
        "{error:e} vs {predicted:e}"
    );
}

#[test]
fn more_gauss_points_than_p_plus_1_change_a_fixed_shape_by_less_than_1e_8() {
    let sc = default_scene(16);
    let (model, rel) = relax(&sc, Guess::Twist(2.0));
    let e4 = model.landscape().energy(&rel.x).unwrap();
    for q in [5, 6, 8, 12] {
        let mut sq = sc.clone();
        sq.discretization.q = q;
        let e = Model::new(&sq).landscape().energy(&rel.x).unwrap();
        println!(
            "q = {q:2}: energy {e:.15} (relative change {:.2e})",
            (e - e4).abs() / e4
        );
        assert!((e - e4).abs() < 1e-8 * e4, "q = {q}: {e} vs {e4}");
    }
}

/// Nested iteration (`solver.nested`, the default on uniform knots): on every
/// thesis set at n = 1024 the relaxation on the scene's own mesh, started from the
/// minimum carried over from half the spans, takes at most twice the Newton
/// iterations of the direct relaxation at n = 16 (in fact 1 or 2), reaches the
/// minimum that the direct relaxation at n = 1024 reaches (energies within their
/// rounding noise, 1e-10 relative), and is certified a minimum.
#[test]
fn nested_iteration_needs_no_more_fine_iterations_than_a_coarse_mesh() {
    for name in [
        "default",
        "chiral-100-1-1",
        "chiral-1-100-1",
        "chiral-1-1-100",
    ] {
        let at = |n: usize| {
            let text = common::config(name)
                .source
                .replace("n = 16", &format!("n = {n}"));
            pellicle::scene::Scene::from_toml(&text, name, "x.toml").unwrap()
        };
        let (coarse, fine) = (at(16), at(1024));
        let (_, direct16) = relax(&coarse, Guess::Twist(2.0));
        let (model, direct) = relax(&fine, Guess::Twist(2.0));
        let x0 = pellicle::jobs::guess::start(&fine, &model, &Guess::Twist(2.0)).unwrap();
        assert!(fine.solver_nested);
        let nested =
            pellicle::jobs::nested::relax(&fine, &model, x0, None::<common::Quiet>).unwrap();
        let r = &nested.relaxation;
        let levels: Vec<(usize, u64)> = nested.levels.iter().map(|l| (l.n, l.iterations)).collect();
        println!(
            "{name}: n = 16 direct {} iterations; n = 1024 direct {}, nested {} after {levels:?}; E {:.13} / {:.13}",
            direct16.iterations, direct.iterations, r.iterations, direct.energy, r.energy
        );
        assert!(
            r.status.accepted() && r.is_minimum(),
            "{name}: {}",
            r.status
        );
        assert!(r.iterations <= 2 * direct16.iterations, "{name}");
        assert!(
            (r.energy - direct.energy).abs() <= 1e-10 * direct.energy.abs(),
            "{name}: {} against {}",
            r.energy,
            direct.energy
        );
        assert_eq!(levels.first().map(|l| l.0 - 3 <= 16), Some(true));
    }
}
