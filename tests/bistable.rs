//! Family b of the default scene is bistable: mirror-twin twisted minima, below the
//! untwisted compressed state (MODEL.md §6).

mod common;
use common::{default_scene, relax};
use pellicle::jobs::guess::Guess;
use pellicle::numerics::minimize::{Method, Status};
use std::f64::consts::PI;

#[test]
fn right_and_left_twists_are_mirror_twin_minima_below_the_compressed_state() {
    let sc = default_scene(16);
    let (model, right) = relax(&sc, Guess::Twist(2.0));
    let (_, left) = relax(&sc, Guess::Twist(-2.0));
    for (name, r) in [("right", &right), ("left", &left)] {
        assert_eq!(r.status, Status::Converged, "{name}");
        assert!(r.gradient_norm <= sc.solver.gradient_tol, "{name}");
        assert!(
            r.spectrum.lowest > 0.0,
            "{name}: smallest eigenvalue {}",
            r.spectrum.lowest
        );
        assert!(r.is_minimum());
    }
    assert!(
        (right.energy - left.energy).abs() <= 1e-9 * right.energy,
        "{} vs {}",
        right.energy,
        left.energy
    );
    let psi_top = |x: &[f64]| model.surface(x, &[sc.l0]).unwrap()[0].psi[0];
    let (pr, pl) = (psi_top(&right.x), psi_top(&left.x));
    println!(
        "end rotations: right {pr:.9}, left {pl:.9}; energies {:.12} {:.12}",
        right.energy, left.energy
    );
    assert!(
        pr > 0.1,
        "the right-handed twist turns the top positively: {pr}"
    );
    assert!(
        (pr + pl).abs() <= 1e-7 * pr.abs(),
        "end rotations not opposite: {pr} vs {pl}"
    );

    // The untwisted compressed state: closed form, and what the finder reports from it.
    let compressed = 2.0 * PI * sc.r0 * sc.l0 * sc.moduli.k_rod / 2.0 * (0.5f64 / sc.l0).powi(2);
    let (_, flat) = relax(&sc, Guess::Compressed);
    assert!((flat.energy - compressed).abs() < 1e-12 * compressed);
    assert!(
        !flat.is_minimum(),
        "the compressed state is a critical point with unstable directions"
    );
    assert!(flat.spectrum.lowest < 0.0);
    assert!(
        right.energy < compressed,
        "twisted {} vs compressed {compressed}",
        right.energy
    );
}

#[test]
fn lbfgs_finds_the_same_minimum_as_newton() {
    let mut sc = default_scene(16);
    let (_, newton) = relax(&sc, Guess::Twist(1.5));
    sc.solver.method = Method::Lbfgs;
    sc.solver.gradient_tol = 1e-5;
    sc.solver.max_iter = 5000;
    let (_, lbfgs) = relax(&sc, Guess::Twist(1.5));
    println!(
        "L-BFGS: {} after {} iterations, |grad| {:.2e}",
        lbfgs.status, lbfgs.iterations, lbfgs.gradient_norm
    );
    assert_eq!(lbfgs.status, Status::Converged);
    assert!(lbfgs.is_minimum());
    assert!(
        (lbfgs.energy - newton.energy).abs() < 1e-10 * newton.energy,
        "{} vs {}",
        lbfgs.energy,
        newton.energy
    );
}

#[test]
fn iteration_cap_is_reported_as_such() {
    let mut sc = default_scene(16);
    sc.solver.max_iter = 2;
    let (_, r) = relax(&sc, Guess::Twist(2.0));
    assert_eq!(r.status, Status::IterationCap);
    assert_eq!(r.iterations, 2);
    assert!(
        !r.is_minimum(),
        "an unconverged result is not called a minimum"
    );
}
