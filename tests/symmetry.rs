//! Symmetries of the energy (MODEL.md §3): the mirror `ψ → −ψ` with the default
//! spontaneous strains, and rotation `ψ → ψ + c`.

mod common;
use common::{scene, Rng};
use pellicle::model::Model;

fn explicit_scene(psi_base: f64, spont: &str) -> pellicle::scene::Scene {
    scene(&format!(
        "[geometry]\nR0 = 1.2\nL0 = 3.5\n[moduli]\nrho = 1.0\nK_rod = 80.0\nK_con = 60.0\nB1 = 1.5\nB2 = 2.0\nT = 1.3\nB_con = 0.8\n{spont}\n\
         [boundary.base]\nr = 1.2\npsi = {psi_base}\nz = 0.0\n[boundary.top]\nr = 1.2\nz = 3.1\n[discretization]\nn = 11\n"
    ))
}

/// A random shape near the reference cylinder: full coefficient arrays `[r, ψ, z]`.
fn random_coefficients(model: &Model, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng(seed);
    let g = model.basis().knots.greville();
    vec![
        g.iter().map(|_| 1.2 + 0.15 * rng.next()).collect(),
        g.iter().map(|v| 0.4 * v + 0.3 * rng.next()).collect(),
        g.iter().map(|v| 0.9 * v + 0.05 * rng.next()).collect(),
    ]
}

/// The energies of the shape with coefficients `c = [r, ψ, z]` and of its mirror
/// image `[r, −ψ, z]`.
fn energy_and_mirrored(model: &Model, c: &[Vec<f64>]) -> (f64, f64) {
    let mirrored = [
        c[0].clone(),
        c[1].iter().map(|x| -x).collect(),
        c[2].clone(),
    ];
    let energy = |c: &[Vec<f64>]| model.landscape().energy(&model.dofs().free_of(c)).unwrap();
    (energy(c), energy(&mirrored))
}

#[test]
fn mirror_symmetry_with_default_spontaneous_strains() {
    let sc = explicit_scene(0.0, "");
    let model = Model::new(&sc);
    for seed in 1..=5 {
        let c = random_coefficients(&model, seed);
        let (e, em) = energy_and_mirrored(&model, &c);
        assert!((e - em).abs() <= 1e-13 * e, "seed {seed}: {e} vs {em}");
        // and it is not trivially even: the shape is twisted
        assert!(c[1].iter().any(|x| x.abs() > 0.1));
    }
}

#[test]
fn mirror_symmetry_is_broken_by_a_spontaneous_twist() {
    let sc = explicit_scene(0.0, "[spontaneous]\ntau = 0.2\n");
    let model = Model::new(&sc);
    let c = random_coefficients(&model, 7);
    let (e, em) = energy_and_mirrored(&model, &c);
    assert!(
        (e - em).abs() > 1e-6 * e,
        "a spontaneous twist must distinguish the handedness: {e} vs {em}"
    );
}

#[test]
fn rotation_about_the_axis_leaves_the_energy_unchanged() {
    for c_shift in [0.37, -2.1, 10.0] {
        let (a, b) = (
            Model::new(&explicit_scene(0.0, "")),
            Model::new(&explicit_scene(c_shift, "")),
        );
        let c = random_coefficients(&a, 3);
        let shifted = vec![
            c[0].clone(),
            c[1].iter().map(|x| x + c_shift).collect(),
            c[2].clone(),
        ];
        let (e, es) = (
            a.landscape().energy(&a.dofs().free_of(&c)).unwrap(),
            b.landscape().energy(&b.dofs().free_of(&shifted)).unwrap(),
        );
        assert!((e - es).abs() <= 1e-13 * e, "shift {c_shift}: {e} vs {es}");
    }
}
