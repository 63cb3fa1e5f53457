//! The Fourier mode blocks of the second variation (`model::modes`, MODEL.md
//! §7) against independent routes: mode 0 against the landscape's own
//! Hessian; every mode against the second difference of the general energy
//! integrated on a 2-D rule through the perturbed fields (no block code);
//! the spectrum of the uniformly compressed cylinder against its closed form;
//! the pairs of `m ≥ 1` and the slicing against a dense eigensolver.

mod common;

use common::{cylinder, Rng};
use nalgebra::DMatrix;
use pellicle::jobs::guess::Guess;
use pellicle::model::modes::{ModeBlock, ModeBlocks, ModeShape};
use pellicle::model::Model;
use pellicle::numerics::banded::SymBanded;
use pellicle::physics::surface::{self, DU, DUU, DUV, DV, DVV, JET, VALUE};
use pellicle::scene::Scene;
use std::f64::consts::PI;

/// `scene` with its default spontaneous strains replaced by nonzero ones.
fn with_spontaneous(scene: &Scene) -> Scene {
    let text = format!(
        "{}\n[spontaneous]\nkappa1 = 0.05\nkappa2 = -0.1\ntau = 0.08\nkappa_con = -0.9\n",
        scene.source
    );
    Scene::from_toml(&text, &scene.name, "test").unwrap()
}

/// A state of `scene` that is not a critical point: its `twist:1.5` guess
/// moved by a smooth perturbation of every free coefficient.
fn state(scene: &Scene, model: &Model, seed: u64) -> Vec<f64> {
    let mut x = common::start(scene, model, &Guess::Twist(1.5));
    let mut rng = Rng(seed);
    for v in &mut x {
        *v += 0.02 * rng.next();
    }
    assert!(model.landscape().energy(&x).is_some());
    x
}

/// The largest absolute entry of a banded matrix.
fn amax(a: &SymBanded) -> f64 {
    a.to_dense().amax()
}

/// Mode 0's block equals the landscape's Hessian (`Model::landscape().hessian`)
/// to 1e-13 of its largest entry, and its metric equals `Model::l2_metric`, on
/// the default scene, two thesis sets of families a and c, and the default
/// scene with nonzero spontaneous strains, at states that are not critical.
#[test]
fn mode_zero_is_the_axisymmetric_hessian() {
    let scenes = [
        common::config("default"),
        common::config("thesis/fig4.1-a-1-1-100"),
        common::config("thesis/fig4.1-c-100-1-1"),
        common::config("thesis/fig4.1-d-1-100-1"),
        with_spontaneous(&common::config("default")),
    ];
    for (s, scene) in scenes.iter().enumerate() {
        let model = Model::new(scene);
        let x = state(scene, &model, s as u64);
        let (_, _, h) = model.landscape().hessian(&x).unwrap();
        let block = ModeBlocks::new(&model, &x).unwrap().block(0);
        assert_eq!(block.hessian.n(), h.n());
        assert_eq!(block.hessian.kd(), h.kd());
        let scale = amax(&h);
        let err = (block.hessian.to_dense() - h.to_dense()).amax();
        assert!(err <= 1e-13 * scale, "{}: {err:e} of {scale:e}", scene.name);
        assert_eq!(block.metric, model.l2_metric(scene.r0), "{}", scene.name);
    }
}

/// The eigenvalues of `H v = λ M v` by a dense symmetric eigensolver
/// (Cholesky of `M`, then `L⁻¹ H L⁻ᵀ`), ascending.
fn dense_eigenvalues(block: &ModeBlock) -> Vec<f64> {
    let (h, m) = (block.hessian.to_dense(), block.metric.to_dense());
    let l = m.cholesky().unwrap().l();
    let li = l.clone().try_inverse().unwrap();
    let c: DMatrix<f64> = &li * h * li.transpose();
    let c = 0.5 * (&c + c.transpose());
    let mut e: Vec<f64> = c.symmetric_eigen().eigenvalues.iter().copied().collect();
    e.sort_by(f64::total_cmp);
    e
}

/// For `m ≥ 1` the spectrum comes in equal pairs (a shift by a quarter
/// wavelength turns `cos` into `sin`) to 1e-10 of the largest eigenvalue's
/// size, at a twisted state of the default scene and of a thesis set; the
/// slicing's inertia and lowest eigenvalues equal the dense eigensolver's.
#[test]
fn modes_above_zero_have_their_eigenvalues_in_equal_pairs() {
    for scene in [
        common::config("default"),
        common::config("thesis/fig4.1-b-1-100-1"),
    ] {
        let model = Model::new(&scene);
        let x = state(&scene, &model, 3);
        let blocks = ModeBlocks::new(&model, &x).unwrap();
        for m in [1, 2, 3, 7] {
            let block = blocks.block(m);
            let e = dense_eigenvalues(&block);
            assert_eq!(e.len() % 2, 0);
            let size = e.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
            for pair in e.chunks(2) {
                assert!(
                    (pair[0] - pair[1]).abs() <= 1e-10 * size,
                    "{} m = {m}: {pair:?} of {size:e}",
                    scene.name
                );
            }
            let negative = e.iter().filter(|l| **l < 0.0).count();
            assert_eq!(block.negative(), Some(negative), "{} m = {m}", scene.name);
            let lowest = block.lowest(6).unwrap();
            for (mode, exact) in lowest.iter().zip(&e) {
                assert!(
                    (mode.lambda - exact).abs() <= 1e-9 * (exact.abs() + 1e-6 * size),
                    "{} m = {m}: {} vs {exact}",
                    scene.name,
                    mode.lambda
                );
            }
        }
    }
}

/// The general energy `Π = ρ ∫∫ w du dv` of the state `x` moved by `ε` times
/// the mode-`m` perturbation `shape`, by the model's Gauss rule in `v` and the
/// trapezoid rule on `nu` points in `u`, through the general density at the
/// perturbed fields' 18-jets: no block code. The perturbation's
/// `u`-derivatives are exact (`∂u cos(ku) = −k sin(ku)`).
fn general_energy(
    model: &Model,
    x: &[f64],
    m: usize,
    shape: &ModeShape,
    eps: f64,
    nu: usize,
) -> f64 {
    let Model::Full(full) = model else {
        panic!("the full model")
    };
    let basis = &full.basis;
    let d = &full.density;
    let r0 = d.r0;
    let k = m as f64 / r0;
    let c = full.dofs.fields_of(x);
    let p1 = basis.degree() + 1;
    // field f's (value, ∂v, ∂vv) at point j from coefficients `coef`
    let at = |coef: &[f64], j: usize| -> [f64; 3] {
        std::array::from_fn(|o| {
            let first = basis.first[j];
            (0..p1).map(|a| basis.at(o, j)[a] * coef[first + a]).sum()
        })
    };
    let rho = full.prefactor / (2.0 * PI * r0);
    let mut total = 0.0;
    for j in 0..basis.points() {
        let base: [[f64; 3]; 3] = std::array::from_fn(|f| at(&c[f], j));
        let a: [[f64; 3]; 3] = std::array::from_fn(|f| at(&shape.a[f], j));
        let b: [[f64; 3]; 3] = std::array::from_fn(|f| at(&shape.b[f], j));
        let mut ring = 0.0;
        for i in 0..nu {
            let u = 2.0 * PI * r0 * i as f64 / nu as f64;
            let (cs, sn) = ((k * u).cos(), (k * u).sin());
            let mut y = [0.0; JET];
            for f in 0..3 {
                let e = |o: usize| a[f][o] * cs + b[f][o] * sn;
                let eu = |o: usize| k * (-a[f][o] * sn + b[f][o] * cs);
                y[surface::index(f, VALUE)] = base[f][0] + eps * e(0);
                y[surface::index(f, DV)] = base[f][1] + eps * e(1);
                y[surface::index(f, DVV)] = base[f][2] + eps * e(2);
                y[surface::index(f, DU)] = eps * eu(0);
                y[surface::index(f, DUV)] = eps * eu(1);
                y[surface::index(f, DUU)] = -eps * k * k * e(0);
            }
            ring += surface::density(&y, r0, &d.moduli, &d.spontaneous[j]).unwrap();
        }
        total += basis.weight[j] * ring * 2.0 * PI * r0 / nu as f64;
    }
    rho * total
}

/// A random mode-`m` perturbation on the free unknowns of `block`, smooth in
/// `v` (its coefficients a slowly varying function plus a little noise).
fn random_shape(block: &ModeBlock, seed: u64) -> (Vec<f64>, ModeShape) {
    let mut rng = Rng(seed);
    let phases: Vec<f64> = (0..6).map(|_| 3.0 * rng.next()).collect();
    let n = block.dofs.n();
    let full = |phi: usize| -> Vec<f64> {
        (0..n)
            .map(|i| 0.3 * (0.4 * i as f64 + phases[phi]).sin() + 0.02 * rng_at(seed, phi, i))
            .collect()
    };
    let shape = ModeShape {
        a: [full(0), full(1), full(2)],
        b: [full(3), full(4), full(5)],
    };
    let v = block.free_of(&shape);
    // the shape as the block sees it: zeros at fixed coefficients (and b for m = 0)
    (v.clone(), block.shape(&v))
}

fn rng_at(seed: u64, phi: usize, i: usize) -> f64 {
    Rng(seed * 1000 + phi as u64 * 100 + i as u64).next()
}

/// The block's quadratic form `δᵀ H_m δ` equals the second derivative of the
/// general energy along `ε δ` ([`general_energy`]: the perturbed fields on
/// `N_u = 4m + 6` points in `u`, through the general density), by central
/// differences with a Richardson step, for m = 0, 1, 2, 3, 6 at non-critical
/// states of three scenes (one with nonzero spontaneous strains).
///
/// Tolerance 1e-7 relative: the Richardson combination `(4 D(ε/2) − D(ε))/3`
/// of the central second differences at `ε = 2e-3` and `1e-3` leaves a
/// truncation error of `ε⁴/4` times the sixth derivative along the line
/// (about `1e6` here: the 1e-2 step left 1e-6 relative, so about 2e-9
/// relative at these steps), and rounding of about `4/3 · 2u Π/(ε/2)²` with
/// `u = 1.1e-16` and `Π ≈ 10–100` (a few times that for the sums over the
/// rule's points): about 1e-7 absolute against forms of order 1–1000. The rule in `u` is exact for the second derivative
/// at `ε = 0` (a trigonometric polynomial of degree `2m`); at finite `ε` its
/// error enters through the truncation term.
#[test]
fn the_block_is_the_second_derivative_of_the_general_energy() {
    let scenes = [
        common::config("default"),
        common::config("thesis/fig4.1-a-100-1-1"),
        with_spontaneous(&common::config("thesis/fig4.1-c-1-1-100")),
    ];
    for (s, scene) in scenes.iter().enumerate() {
        let model = Model::new(scene);
        let x = state(scene, &model, 10 + s as u64);
        let blocks = ModeBlocks::new(&model, &x).unwrap();
        let n = model.dofs().n();
        let none = ModeShape {
            a: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            b: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        };
        // the general energy of the u-independent state on one point in u
        let pi0 = general_energy(&model, &x, 0, &none, 0.0, 1);
        let today = model.landscape().energy(&x).unwrap();
        assert!(
            (pi0 - today).abs() <= 1e-12 * today.abs(),
            "{}: the general energy of the state {pi0} vs {today}",
            scene.name
        );
        for m in [0, 1, 2, 3, 6] {
            let block = blocks.block(m);
            let (v, shape) = random_shape(&block, 100 + m as u64);
            let form = block.hessian.bilinear(&v, &v);
            let nu = 4 * m + 6;
            let e0 = general_energy(&model, &x, m, &shape, 0.0, nu);
            let second = |eps: f64| {
                (general_energy(&model, &x, m, &shape, eps, nu) - 2.0 * e0
                    + general_energy(&model, &x, m, &shape, -eps, nu))
                    / (eps * eps)
            };
            let (d1, d2) = (second(2e-3), second(1e-3));
            let fd = (4.0 * d2 - d1) / 3.0;
            let err = (fd - form).abs() / form.abs();
            println!(
                "{} m = {m}: form {form:.10e}, relative error {err:.1e}",
                scene.name
            );
            assert!(
                err <= 1e-7,
                "{} m = {m}: block {form} vs differences {fd} ({d1}, {d2}): {err:e}",
                scene.name
            );
        }
    }
}

/// The uniformly compressed cylinder of family c (every field held at both
/// ends) is a critical point represented exactly by the splines (its fields
/// are constant and linear), and the six lowest eigenvalues of its mode
/// blocks m = 0, 1, 2, 3, 5 approach the closed form
/// ([`cylinder::spectrum`]) as the knots are refined: from above
/// (Rayleigh–Ritz on a conforming space, to rounding), within 2e-4 relative at
/// n = 64, and at least 8 times closer at n = 64 than at n = 24 (cubic
/// splines on a fourth-order problem: O(h⁴)). The negative ones (the
/// twisting instability of the compressed state, mode 0) are counted as in
/// the closed form.
#[test]
fn the_compressed_cylinder_has_the_closed_form_spectrum() {
    let delta = 0.5;
    let text = |n: usize| {
        format!(
            "[geometry]\nR0 = 1.0\nL0 = 4.0\n[moduli]\nrho = 1.0\nK_rod = 100.0\nK_con = 100.0\nB1 = 1.0\nB2 = 2.0\nT = 1.0\nB_con = 1.0\n\
             [boundary]\npreset = \"c\"\ndelta = {delta}\n[discretization]\nn = {n}\np = 3\n"
        )
    };
    let mut errors = vec![];
    for n in [24, 64] {
        let scene = common::scene(&text(n));
        let model = Model::new(&scene);
        let x = common::start(&scene, &model, &Guess::Compressed);
        // the state is the compressed cylinder, and critical
        let psi = model.dofs().field(&x, 1);
        assert!(psi.iter().all(|p| *p == 0.0));
        let (_, g) = model.landscape().gradient(&x).unwrap();
        let gmax = g.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        // (rounding of terms of order K_rod 2πR0 ≈ 600)
        assert!(gmax < 1e-9, "gradient {gmax:e}");
        let blocks = ModeBlocks::new(&model, &x).unwrap();
        let mut worst: f64 = 0.0;
        for m in [0, 1, 2, 3, 5] {
            let exact = cylinder::spectrum(&scene, delta, m, 30);
            let block = blocks.block(m);
            let found = block.lowest(6).unwrap();
            println!(
                "n = {n} m = {m}: {:?} vs {:?}",
                found.iter().map(|f| f.lambda).collect::<Vec<_>>(),
                &exact[..6]
            );
            for (mode, e) in found.iter().zip(&exact) {
                let rel = (mode.lambda - e) / e.abs();
                assert!(
                    rel >= -1e-9,
                    "n = {n} m = {m}: {} below the continuum's {e}",
                    mode.lambda
                );
                worst = worst.max(rel);
            }
            let negative = exact.iter().filter(|e| **e < 0.0).count();
            assert_eq!(block.negative(), Some(negative), "n = {n} m = {m}");
        }
        errors.push(worst);
    }
    println!("relative errors at n = 24, 64: {errors:?}");
    assert!(errors[1] <= 2e-4, "{errors:?}");
    assert!(errors[1] * 8.0 <= errors[0], "{errors:?}");
}
