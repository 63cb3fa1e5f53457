//! Stiff scenes: the endpoint finder reaches the rounding floor of double precision
//! and says so, rather than reporting a failure.

mod common;
use common::{default_scene, relax};
use pellicle::guess::Guess;

#[test]
fn stiff_moduli_relax_to_minima_at_the_rounding_floor() {
    for (what, k, b1, t) in [
        ("K = 1e8", 1e8, 1.0, 1.0),
        ("B1 = 1e4", 100.0, 1e4, 1.0),
        ("T = 1e4", 100.0, 1.0, 1e4),
    ] {
        let mut sc = default_scene(16);
        sc.moduli.k_rod = k;
        sc.moduli.k_con = k;
        sc.moduli.b1 = b1;
        sc.moduli.t = t;
        let (_, r) = relax(&sc, Guess::Twist(2.0));
        let condition = r.max_abs_eigenvalue / r.min_eigenvalue;
        println!("{what}: {} after {} iterations, |grad| {:.2e}, condition number {condition:.1e}, floor {}", r.status, r.iterations, r.gradient_norm, r.at_rounding_floor());
        assert!(r.is_minimum(), "{what}: {}", r.status);
        // the energy is then within |grad|²/λ_min of the minimum's
        assert!(
            r.gradient_norm.powi(2) / r.min_eigenvalue < 1e-12 * r.energy,
            "{what}"
        );
        assert!(r.energy.is_finite() && r.min_eigenvalue > 0.0);
    }
}
