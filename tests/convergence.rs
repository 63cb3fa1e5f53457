//! Convergence of the default scene's minimum energy under refinement of `n`, and
//! insensitivity of the energy of a fixed shape to the number of Gauss points.

mod common;
use common::{default_scene, relax};
use pellicle::guess::Guess;
use pellicle::minimize::Status;
use pellicle::model::Model;

#[test]
fn minimum_energy_converges_at_least_at_third_order_in_n() {
    let levels = [8usize, 16, 32, 64];
    let energies: Vec<f64> = levels
        .iter()
        .map(|&n| {
            let (_, rel) = relax(&default_scene(n), Guess::Twist(2.0));
            assert_eq!(rel.status, Status::Converged, "n = {n}");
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
    assert!(orders[orders.len() - 1] >= 3.0, "observed order {orders:?}");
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
