//! The general surface of MODEL.md §7 (`crate::physics::surface`) against the
//! axisymmetric model it must contain: on `u`-independent jets its density,
//! gradient and Hessian are today's, at random admissible points of every
//! shipped scene (its moduli and spontaneous strains, and again with nonzero
//! spontaneous strains), through the full model's and the reduced model's
//! kinematics.

mod common;

use common::Rng;
use pellicle::discretization::assembly::Density;
use pellicle::model::Model;
use pellicle::physics::energy::{self, Moduli, Spontaneous};
use pellicle::physics::kinematics::{Kinematics, Reduced};
use pellicle::physics::strain::Jet;
use pellicle::physics::surface::{self, AXISYMMETRIC};
use pellicle::scene::Scene;

/// Every scene shipped: `configs/*.toml`, `configs/thesis/*.toml`, `configs/stress/*.toml`.
fn shipped_scenes() -> Vec<Scene> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let mut scenes = vec![];
    for dir in [root.clone(), root.join("thesis"), root.join("stress")] {
        let mut paths: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        paths.sort();
        for p in paths {
            scenes.push(Scene::load(&p).unwrap());
        }
    }
    assert!(scenes.len() > 30, "only {} scenes", scenes.len());
    scenes
}

/// A random admissible axisymmetric jet `[r, r', r'', ψ', ψ'', z', z'']`.
fn random_jet(rng: &mut Rng, r0: f64) -> [f64; 7] {
    let r = r0 * (1.0 + 0.6 * rng.next());
    let dz = 0.9 + 0.6 * rng.next();
    [
        r,
        0.8 * rng.next(),
        2.0 * rng.next(),
        1.5 * rng.next() / r0,
        2.0 * rng.next(),
        if rng.next() < -0.8 { -dz } else { dz },
        2.0 * rng.next(),
    ]
}

/// The largest absolute entry of the value, gradient and Hessian, the scale
/// of their comparison.
fn scale(w: f64, g: &[f64], h: &[[f64; 7]; 7]) -> f64 {
    h.iter()
        .flatten()
        .chain(g)
        .fold(w.abs(), |a, b| a.max(b.abs()))
}

/// Asserts that the general density at the `u`-independent jet of `jet`
/// gives `(w, g, h)` by the 7-jet (the general gradient and Hessian read at
/// the 7-jet's entries: the map from the 7-jet to the 18-jet is that
/// injection) to `1e-13` of the largest entry; returns the error over it.
fn compare_at(
    jet: [f64; 7],
    r0: f64,
    moduli: &Moduli,
    spont: &Spontaneous,
    (w, g, h): (f64, [f64; 7], [[f64; 7]; 7]),
    what: &str,
) -> f64 {
    let y = surface::axisymmetric(&Jet::from_array(jet));
    let (gw, gg, gh) = surface::density_hessian(&y, r0, moduli, spont).expect("admissible");
    let s = scale(w, &g, &h);
    let mut worst = (gw - w).abs();
    for i in 0..7 {
        worst = worst.max((gg[AXISYMMETRIC[i]] - g[i]).abs());
        for j in 0..7 {
            worst = worst.max((gh[AXISYMMETRIC[i]][AXISYMMETRIC[j]] - h[i][j]).abs());
        }
    }
    assert!(
        worst <= 1e-13 * s,
        "{what}: jet {jet:?}: error {worst:e} of {s:e}"
    );
    // the general density's own value on f64 equals its Hessian's value
    let plain = surface::density(&y, r0, moduli, spont).unwrap();
    assert!((plain - gw).abs() <= 1e-15 * s);
    worst / s
}

/// The full model: the general density on `u`-independent jets equals the
/// scene's axisymmetric density (`PellicleDensity::eval_hessian`, the
/// reverse-mode gradient and forward-over-reverse Hessian of
/// `physics::energy`), its gradient and Hessian, to 1e-13 of their largest
/// entry, at 40 random admissible jets per scene and point, with the scene's
/// spontaneous strains and with random nonzero ones. The reduced model's
/// scenes: the general density's gradient and Hessian chain-ruled through
/// the reduced kinematics (`Kinematics::pull_back_hessian`) equal the reduced
/// density's.
#[test]
fn the_general_density_of_u_independent_fields_is_the_axisymmetric_one() {
    let mut rng = Rng(37);
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for scene in shipped_scenes() {
        let model = Model::new(&scene);
        let r0 = scene.r0;
        match &model {
            Model::Full(m) => {
                let d = &m.density;
                for point in [0, m.basis.points() / 2, m.basis.points() - 1] {
                    let own = d.spontaneous[point];
                    for t in 0..40 {
                        let spont = if t % 2 == 0 {
                            own
                        } else {
                            std::array::from_fn(|i| own[i] + 0.5 * rng.next())
                        };
                        let mut density = d.clone();
                        density.spontaneous[point] = spont;
                        let jet = random_jet(&mut rng, r0);
                        let today = density.eval_hessian(point, jet).expect("admissible");
                        // eval_hessian agrees with the density's own formula
                        assert_eq!(today.0, density.eval::<f64>(point, jet).unwrap());
                        let what = format!("{} (full), point {point}", scene.name);
                        worst = worst.max(compare_at(jet, r0, &d.moduli, &spont, today, &what));
                        checked += 1;
                    }
                }
            }
            Model::Reduced(m) => {
                let d = &m.density;
                for point in [0, m.basis.points() / 2, m.basis.points() - 1] {
                    for t in 0..40 {
                        let own = d.spontaneous[point];
                        let spont: Spontaneous = if t % 2 == 0 {
                            own
                        } else {
                            std::array::from_fn(|i| own[i] + 0.5 * rng.next())
                        };
                        let mut density = d.clone();
                        density.spontaneous[point] = spont;
                        // γ with R0|γγ'| < 1
                        let gamma = 0.8 * rng.next();
                        let y = [gamma, 0.5 * rng.next() / r0, rng.next()];
                        let Some(jet) = Reduced.jet(r0, y) else {
                            continue;
                        };
                        let (w, gy, hy) = density.eval_hessian(point, y).expect("embeddable");
                        let general = surface::axisymmetric(&jet);
                        let (gw, gg, gh) =
                            surface::density_hessian(&general, r0, &d.moduli, &spont).unwrap();
                        let g7 = AXISYMMETRIC.map(|i| gg[i]);
                        let h7 = AXISYMMETRIC.map(|i| AXISYMMETRIC.map(|j| gh[i][j]));
                        let (cg, ch) = Reduced.pull_back_hessian(r0, y, g7, h7).unwrap();
                        let s = hy
                            .iter()
                            .flatten()
                            .chain(&gy)
                            .fold(w.abs(), |a, b| a.max(b.abs()));
                        let mut e = (gw - w).abs();
                        for i in 0..3 {
                            e = e.max((cg[i] - gy[i]).abs());
                            for j in 0..3 {
                                e = e.max((ch[i][j] - hy[i][j]).abs());
                            }
                        }
                        assert!(
                            e <= 1e-13 * s,
                            "{} (reduced), γ-jet {y:?}: {e:e} of {s:e}",
                            scene.name
                        );
                        worst = worst.max(e / s);
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(checked > 3000, "{checked}");
    println!("{checked} points, worst relative error {worst:e}");
}

/// The same for `energy::density_hessian` directly, at jets far from the
/// reference cylinder and with every modulus zero in turn (its term skipped
/// in both routes).
#[test]
fn the_general_density_agrees_term_by_term() {
    let full = Moduli {
        rho: 1.0,
        k_rod: 30.0,
        k_con: 70.0,
        b1: 1.5,
        b2: 2.5,
        t: 0.7,
        b_con: 1.3,
    };
    let mut rng = Rng(5);
    for zero in 0..7 {
        let mut m = full;
        if zero < 6 {
            *[
                &mut m.k_rod,
                &mut m.k_con,
                &mut m.b1,
                &mut m.b2,
                &mut m.t,
                &mut m.b_con,
            ][zero] = 0.0;
        }
        for _ in 0..200 {
            let r0 = 1.0 + 0.5 * rng.next();
            let jet = random_jet(&mut rng, r0);
            let spont = std::array::from_fn(|_| rng.next());
            let today = energy::density_hessian(Jet::from_array(jet), r0, &m, &spont).unwrap();
            compare_at(jet, r0, &m, &spont, today, &format!("modulus {zero} zero"));
        }
    }
}
