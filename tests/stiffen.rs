//! Continuation of the band in the stretching moduli (`pellicle::jobs::stiffen`): the
//! README stiffness table's K = 1e8 row, run where the mesh does not lock
//! (projected stretching on 32 cubic coefficients), converges from the straight
//! band through softened stages, both ways round.

mod common;
use pellicle::jobs::transition;
use pellicle::model::Model;
use pellicle::scene::Scene;

/// The default scene at `K_rod = K_con = 1e8` with projected stretching on 32
/// coefficients.
fn stiff() -> Scene {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap()
            .replace("K_rod = 100.0", "K_rod = 1e8")
            .replace("K_con = 100.0", "K_con = 1e8")
            .replace("n = 16", "n = 32\nstretching = \"projected\"");
    Scene::from_toml(&text, "default", "test").unwrap()
}

/// From `from` to `to`: the softened stages, then the chain at the scene's
/// stretching; the total band iterations and the result.
fn carried(scene: &Scene, from: &str, to: &str) -> (usize, pellicle::jobs::chain::Chain) {
    let model = Model::new(scene);
    let end = |g: &str| {
        transition::endpoint(scene, &model, &g.parse().unwrap(), None::<common::Quiet>).unwrap()
    };
    let (a, b) = (end(from), end(to));
    let mut quiet = |_: f64| -> Box<dyn pellicle::numerics::neb::BandObserver> {
        Box::new(pellicle::numerics::Silent)
    };
    let (band, stages) = pellicle::jobs::stiffen_band::run(scene, &a, &b, &mut quiet)
        .unwrap()
        .expect("stages");
    let factors: Vec<f64> = stages.iter().map(|s| s.factor).collect();
    assert_eq!(factors.len(), 4, "K = 1e4, 1e5, 1e6, 1e7: {factors:?}");
    assert!(stages.iter().all(|s| s.converged), "{stages:?}");
    let chain = pellicle::jobs::chain::run(
        scene,
        &model,
        &a,
        &b,
        Some(band),
        &mut pellicle::numerics::Silent,
    )
    .unwrap();
    let mut chain = chain;
    chain.stiffening = stages;
    (chain.iterations_in_all(), chain)
}

/// At most 500 band iterations in all, a first-order saddle refined to the
/// rounding floor or below 1e-10, neighbour distances within 1.5 of each other on
/// each side of the climbing image, and the same saddle energy both ways round to
/// 1e-8 of the barrier. Without the stages the straight band stalls at a force
/// of 1e5 after 500 iterations on this mesh (README).
#[test]
fn the_k_1e8_band_converges_through_softened_stages_both_ways_round() {
    use pellicle::numerics::neb::refine::RefineStop;
    let scene = stiff();
    let runs = [
        carried(&scene, "twist:2", "twist:-2"),
        carried(&scene, "twist:-2", "twist:2"),
    ];
    for (total, chain) in &runs {
        let t = &chain.whole;
        let r = chain.segments[0].refinement.as_ref().expect("refined");
        println!(
            "{} after {total} iterations in all, barrier {:.10}, refinement {}",
            t.band.reason, t.profile.forward_barrier, r.stop
        );
        assert!(
            chain.converged() && chain.first_order(),
            "{}",
            t.band.reason
        );
        assert!(*total <= 500, "{total} iterations");
        assert!(
            matches!(
                r.stop,
                RefineStop::Converged { .. } | RefineStop::RoundingFloor { .. }
            ),
            "{}",
            r.stop
        );
        // the images evenly spaced on each side of the climbing image
        let model = Model::new(&scene);
        let metric = transition::metric(&scene, &model).unwrap();
        let dist: Vec<f64> = t
            .band
            .images
            .windows(2)
            .map(|w| {
                metric.norm(
                    &w[1]
                        .iter()
                        .zip(&w[0])
                        .map(|(a, b)| a - b)
                        .collect::<Vec<f64>>(),
                )
            })
            .collect();
        let c = t.band.climbing.expect("a climbing image");
        for side in [&dist[..c], &dist[c..]] {
            assert!(
                pellicle::numerics::neb::spacing_ratio(side) <= 1.5,
                "{dist:?}"
            );
        }
    }
    let (e1, e2) = (runs[0].1.whole.saddle.energy, runs[1].1.whole.saddle.energy);
    let barrier = runs[0].1.whole.profile.forward_barrier;
    assert!(
        (e1 - e2).abs() <= 1e-8 * barrier,
        "saddle energies {e1} and {e2}"
    );
}

/// The default scene's text at `K_rod = K_con = 1e8` with degree 7 and 8 Gauss
/// points per span.
fn k1e8_degree_7() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
        .unwrap()
        .replace("K_rod = 100.0", "K_rod = 1e8")
        .replace("K_con = 100.0", "K_con = 1e8")
        .replace("p = 3", "p = 7")
        .replace("q = 4", "q = 8")
}

/// `neb --adapt 1e-3 --max-n 64` at K = 1e8 with degree 7: the endpoints adapt to
/// at most 64 coefficients and the first band, through the softened stages,
/// converges to a first-order saddle within 500 band iterations in all (before
/// the stages the band from `twist:-2` reached the cap with a force of 8e4).
#[test]
fn the_adapted_degree_7_band_at_k_1e8_converges_through_the_stages() {
    let text = k1e8_degree_7();
    let scene = Scene::from_toml(&text, "default", "test").unwrap();
    let (from, to) = ("twist:-2".parse().unwrap(), "twist:2".parse().unwrap());
    let a = pellicle::jobs::adapt::adapt_band(
        &scene,
        &from,
        &to,
        1e-3,
        64,
        &mut pellicle::numerics::Silent,
        &mut |_| {},
    )
    .unwrap();
    let chain = &a.chain;
    let total = chain.iterations_in_all();
    println!(
        "n = {}: {} after {total} iterations in all ({} stages), barrier {:.10}",
        a.model.basis().n(),
        chain.whole.band.reason,
        chain.stiffening.len(),
        chain.whole.profile.forward_barrier
    );
    assert!(a.model.basis().n() <= 64);
    assert_eq!(chain.stiffening.len(), 4);
    assert!(
        chain.converged() && chain.first_order(),
        "{}",
        chain.whole.band.reason
    );
    assert!(total <= 500, "{total} iterations");
}

/// The endpoint finder through the softened stages: at K = 1e10 (projected
/// stretching, 16 coefficients) from `twist:2` every stage ends at a minimum, the
/// whole takes at most 150 Newton iterations, and it ends at the minimum that the
/// direct relaxation reaches after 541 (with its cap raised to 2000).
#[test]
fn a_stiff_relaxation_through_the_stages_reaches_the_direct_minimum() {
    let scene = |max_iter: usize| {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
                .unwrap()
                .replace("K_rod = 100.0", "K_rod = 1e10")
                .replace("K_con = 100.0", "K_con = 1e10")
                .replace("max_iter = 500", &format!("max_iter = {max_iter}"))
                .replace("n = 16", "n = 16\nstretching = \"projected\"");
        Scene::from_toml(&text, "default", "test").unwrap()
    };
    let sc = scene(500);
    let model = Model::new(&sc);
    let x0 = pellicle::jobs::guess::start(&sc, &model, &"twist:2".parse().unwrap()).unwrap();
    let r = pellicle::jobs::stiffen::relax(&sc, &model, x0.clone(), None::<common::Quiet>).unwrap();
    assert!(r.given_up.is_none(), "{:?}", r.given_up);
    assert_eq!(r.stages.len(), 6, "K = 1e4 … 1e9");
    let rel = &r.nested.relaxation;
    let total: u64 = r.stages.iter().map(|s| s.iterations).sum::<u64>() + rel.iterations;
    assert!(rel.is_minimum(), "{}", rel.status);
    assert!(total <= 150, "{total} iterations");
    let long = scene(2000);
    let direct =
        pellicle::jobs::nested::relax(&long, &Model::new(&long), x0, None::<common::Quiet>)
            .unwrap()
            .relaxation;
    println!(
        "stages: {total} iterations, E = {:.12}; direct: {} iterations, E = {:.12}",
        rel.energy, direct.iterations, direct.energy
    );
    assert!(direct.is_minimum() && direct.iterations > 500);
    assert!((rel.energy - direct.energy).abs() <= 1e-10 * direct.energy);
}

/// Issue 11's band at K = 1e8 on at most 64 coefficients per field: degree 7, 64
/// coefficients graded 16:1 toward both ends, through the softened stages. Its
/// barrier is within 1 % of the converged one, which comes from minimizations
/// alone: the band's saddle is the family c minimum (see
/// `the_default_saddle_is_the_minimum_of_family_c` in `tests/neb_pellicle.rs`),
/// so the barrier is the family c minimum less the family b minimum, each on
/// knots adapted to 1e-6 (README: 13.16121). The band's own saddle sits at a
/// rounding floor of `‖g‖_{M⁻¹}` ≈ 0.4 here, which leaves its energy uncertain by
/// about `‖g‖²/|λ_min|` ≈ 1e-2, far less than the 1 %.
#[test]
fn the_graded_degree_7_band_at_k_1e8_is_within_one_percent_of_the_converged_barrier() {
    let text = k1e8_degree_7();
    let minimum = |preset: &str, guess: &str| {
        let scene = Scene::from_toml(&text.replace("\"b\"", preset), "k1e8", "test").unwrap();
        let model = Model::new(&scene);
        let x0 = pellicle::jobs::guess::start(&scene, &model, &guess.parse().unwrap()).unwrap();
        let a = pellicle::jobs::adapt::adapt(&scene, x0, 1e-6, 4096, &mut |_| {}).unwrap();
        assert!(a.converged && a.relaxation.is_minimum(), "{preset}");
        a.relaxation.energy
    };
    let reference = minimum("\"c\"", "twist:1") - minimum("\"b\"", "twist:2");
    let graded = text.replace("n = 16", "n = 64\ngrading = 16.0");
    let scene = Scene::from_toml(&graded, "k1e8", "test").unwrap();
    let (total, chain) = carried(&scene, "twist:2", "twist:-2");
    let barrier = chain.whole.profile.forward_barrier;
    println!(
        "barrier {barrier:.8} after {total} iterations in all, converged reference {reference:.8}: {:+.3} %",
        100.0 * (barrier / reference - 1.0)
    );
    assert!(
        chain.converged() && chain.first_order(),
        "{}",
        chain.whole.band.reason
    );
    assert!((barrier - reference).abs() <= 1e-2 * reference);
}
