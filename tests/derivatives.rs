//! The exact gradient and Hessian of the full energy against central finite
//! differences on random non-trivial shapes.

mod common;
use common::{scene, Rng};
use pellicle::jobs::guess::Guess;
use pellicle::model::Model;

/// The two forms of the stretching energy (`discretization.stretching`).
const STRETCHING: [&str; 2] = ["standard", "projected"];

/// A scene with all six terms, non-default spontaneous strains (one a table) and
/// explicit boundary conditions that leave `r` free at the top, with the
/// stretching energy in the form `stretching`.
fn rich_scene(stretching: &str) -> pellicle::scene::Scene {
    scene(&format!(
        r#"
[geometry]
R0 = 1.3
L0 = 3.0
[moduli]
rho = 1.7
K_rod = 40.0
K_con = 25.0
B1 = 1.5
B2 = 2.5
T = 0.7
B_con = 1.1
[spontaneous]
kappa1 = 0.1
kappa2 = -0.2
tau = 0.3
kappa_con = {{ v = [0.0, 1.0, 3.0], value = [-0.8, -0.6, -0.9] }}
[boundary.base]
r = 1.3
psi = 0.0
z = 0.0
[boundary.top]
z = 2.6
[discretization]
n = 9
p = 3
stretching = "{stretching}"
"#
    ))
}

/// A random perturbation (amplitude `amp`) of a twisted, compressed shape.
fn random_shape(seed: u64, amp: f64, stretching: &str) -> (Model, Vec<f64>) {
    let sc = rich_scene(stretching);
    let model = Model::new(&sc);
    let mut x = common::start(&sc, &model, &Guess::Twist(0.8));
    let mut rng = Rng(seed);
    for xi in x.iter_mut() {
        *xi += amp * rng.next();
    }
    (model, x)
}

/// Relative error `|a − b| / max(|a|, |b|, floor)`.
fn rel(a: f64, b: f64, floor: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(floor)
}

#[test]
fn gradient_matches_central_differences() {
    for (seed, stretching) in (1..=4).flat_map(|s| STRETCHING.map(|f| (s, f))) {
        let (model, x) = random_shape(seed, 0.08, stretching);
        let (e, g) = model.landscape().gradient(&x).expect("admissible shape");
        assert!((e - model.landscape().energy(&x).unwrap()).abs() <= 1e-13 * e.abs());
        // the six terms and the point energies add up to the energy
        let terms: f64 = model.breakdown(&x).unwrap().iter().sum();
        let points: f64 = model.point_energies(&x).unwrap().iter().sum();
        assert!(
            (terms - e).abs() <= 1e-12 * e.abs(),
            "{stretching}: terms {terms} vs {e}"
        );
        assert!(
            (points - e).abs() <= 1e-12 * e.abs(),
            "{stretching}: points {points} vs {e}"
        );
        let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut worst = 0.0f64;
        for i in 0..x.len() {
            let h = 1e-6;
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[i] += h;
            xm[i] -= h;
            let fd = (model.landscape().energy(&xp).unwrap()
                - model.landscape().energy(&xm).unwrap())
                / (2.0 * h);
            worst = worst.max(rel(g[i], fd, 1e-3 * gmax));
        }
        println!("seed {seed}, {stretching}: worst relative gradient error {worst:.2e}");
        assert!(
            worst < 1e-6,
            "seed {seed}, {stretching}: gradient relative error {worst:.2e}"
        );
    }
}

#[test]
fn hessian_matches_central_differences_of_the_gradient() {
    for (seed, stretching) in (11..=13).flat_map(|s| STRETCHING.map(|f| (s, f))) {
        let (model, x) = random_shape(seed, 0.08, stretching);
        let (e, g, hess) = model.landscape().hessian(&x).expect("admissible shape");
        let (e2, g2) = model.landscape().gradient(&x).unwrap();
        assert!((e - e2).abs() <= 1e-13 * e.abs());
        assert!(g
            .iter()
            .zip(&g2)
            .all(|(a, b)| (a - b).abs() <= 1e-12 * (1.0 + b.abs())));
        let hd = hess.to_dense();
        let hmax = hd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut worst = 0.0f64;
        for j in 0..x.len() {
            let h = 1e-6;
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += h;
            xm[j] -= h;
            let (gp, gm) = (
                model.landscape().gradient(&xp).unwrap().1,
                model.landscape().gradient(&xm).unwrap().1,
            );
            for i in 0..x.len() {
                let fd = (gp[i] - gm[i]) / (2.0 * h);
                worst = worst.max(rel(hd[(i, j)], fd, 1e-3 * hmax));
            }
        }
        println!("seed {seed}, {stretching}: worst relative Hessian error {worst:.2e}");
        assert!(
            worst < 1e-6,
            "seed {seed}, {stretching}: Hessian relative error {worst:.2e}"
        );
        // Entries outside the band are structurally zero.
        for i in 0..x.len() {
            for j in 0..x.len() {
                if i.abs_diff(j) > hess.kd() {
                    assert_eq!(hd[(i, j)], 0.0);
                }
            }
        }
    }
}
