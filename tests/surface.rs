//! The surface model of shapes without axial symmetry (`model::surface`,
//! issue 40) against independent routes: on `u`-constant coefficients the
//! axisymmetric model's energy, gradient and Hessian (restricted to the
//! `u`-constant directions); its symmetries (a cyclic shift in `u`, `ψ + c`,
//! `z + c`); finite differences of its gradient and Hessian on random
//! surfaces; the embedding of axisymmetric states and of their modes.

mod common;

use common::Rng;
use nalgebra::DMatrix;
use pellicle::discretization::dofs::Dofs;
use pellicle::jobs::guess::Guess;
use pellicle::model::surface::SurfaceModel;
use pellicle::model::Model;
use pellicle::numerics::landscape::Landscape;
use pellicle::scene::Scene;

/// `scene` with `n_u` coefficients around the cell (and `extra` lines) in
/// its `[discretization]` table.
fn around(scene: &Scene, n_u: usize, extra: &str) -> Scene {
    let text = scene.source.replace(
        "[discretization]",
        &format!("[discretization]\nn_u = {n_u}\n{extra}"),
    );
    Scene::from_toml(&text, &scene.name, "test").unwrap()
}

/// A state of the axisymmetric model that is not a critical point: the
/// `twist:1.5` guess moved by a smooth perturbation of every free coefficient.
fn axisymmetric_state(scene: &Scene, model: &Model, seed: u64) -> Vec<f64> {
    let mut x = common::start(scene, model, &Guess::Twist(1.5));
    let mut rng = Rng(seed);
    for v in &mut x {
        *v += 0.02 * rng.next();
    }
    assert!(model.landscape().energy(&x).is_some());
    x
}

/// The embedding as a matrix: column `j` (an axisymmetric free coefficient)
/// is the surface's free coefficients of its ring, each 1.
fn embedding(surface: &SurfaceModel) -> DMatrix<f64> {
    let (n, d) = (surface.axisymmetric.dofs().free(), surface.dim());
    let mut p = DMatrix::zeros(d, n);
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        // the embedding is affine (the fixed coefficients): its linear part
        let zero = surface.embed(&vec![0.0; n]).unwrap();
        let col = surface.embed(&e).unwrap();
        for i in 0..d {
            p[(i, j)] = col[i] - zero[i];
        }
    }
    p
}

/// On `u`-constant coefficients the energy equals the axisymmetric model's
/// to 1e-13 relative, the gradient restricted to the `u`-constant directions
/// (`Pᵀ g`) the axisymmetric gradient and the restricted Hessian `Pᵀ H P`
/// the axisymmetric Hessian to 1e-13 of their largest entries, for several
/// `n_u` (odd and even, the least the degree allows and more), on the
/// default scene, two thesis scenes (families b and a) and the default
/// scene with nonzero spontaneous strains.
#[test]
fn u_constant_coefficients_give_the_axisymmetric_energy_gradient_and_hessian() {
    let spontaneous = {
        let s = common::config("default");
        let text = format!(
            "{}\n[spontaneous]\nkappa1 = 0.05\nkappa2 = -0.1\ntau = 0.08\nkappa_con = -0.9\n",
            s.source
        );
        Scene::from_toml(&text, "spontaneous", "test").unwrap()
    };
    let scenes = [
        common::config("default"),
        common::config("thesis/fig4.1-b-1-1-100"),
        common::config("thesis/fig4.1-a-100-1-1"),
        spontaneous,
    ];
    for (s, base) in scenes.iter().enumerate() {
        let axis = Model::new(base);
        let x = axisymmetric_state(base, &axis, s as u64);
        let (e1, g1, h1) = axis.landscape().hessian(&x).unwrap();
        for n_u in [4, 5, 8, 13] {
            let scene = around(base, n_u, "");
            let surface = SurfaceModel::new(&scene).unwrap();
            let y = surface.embed(&x).unwrap();
            let (e2, g2, h2) = surface.hessian(&y).unwrap();
            assert!(
                (e2 - e1).abs() <= 1e-13 * e1.abs(),
                "{} n_u = {n_u}: {e2} vs {e1}",
                base.name
            );
            let p = embedding(&surface);
            let g = p.transpose() * nalgebra::DVector::from_vec(g2);
            let gscale = g1.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
            for (a, b) in g.iter().zip(&g1) {
                assert!(
                    (a - b).abs() <= 1e-13 * gscale,
                    "{} n_u = {n_u}: g {a} vs {b}",
                    base.name
                );
            }
            let h = p.transpose() * h2.to_dense() * &p;
            let h1 = h1.to_dense();
            let err = (&h - &h1).amax();
            assert!(
                err <= 1e-13 * h1.amax(),
                "{} n_u = {n_u}: Hessian {err:e} of {:e}",
                base.name,
                h1.amax()
            );
            // the metrics restrict likewise
            let m = p.transpose() * surface.l2_metric().to_dense() * &p;
            let m1 = axis.l2_metric(base.r0).to_dense();
            assert!(
                (&m - &m1).amax() <= 1e-13 * m1.amax(),
                "{} n_u = {n_u}: L²",
                base.name
            );
            let a = p.transpose() * surface.step_matrix().to_dense() * &p;
            let a1 = axis.step_metric(base.r0).unwrap().matrix().to_dense();
            assert!(
                (&a - &a1).amax() <= 1e-13 * a1.amax(),
                "{} n_u = {n_u}: H²",
                base.name
            );
            // and back
            let back = surface.mean_over_u(&y);
            for (a, b) in back.iter().zip(&x) {
                assert!((a - b).abs() <= 1e-15 * (1.0 + b.abs()));
            }
        }
    }
}

/// A state with every coefficient perturbed at random (of size `size`) from
/// the embedded `twist:1.5` guess: a surface without symmetry.
fn random_surface(surface: &SurfaceModel, scene: &Scene, seed: u64, size: f64) -> Vec<f64> {
    let axis = &surface.axisymmetric;
    let x = common::start(scene, axis, &Guess::Twist(1.5));
    let mut y = surface.embed(&x).unwrap();
    let mut rng = Rng(seed);
    for v in &mut y {
        *v += size * rng.next();
    }
    assert!(surface.energy(&y).is_some());
    y
}

/// A cyclic shift of every ring of coefficients by one (and by three) knot
/// spacings leaves the energy unchanged to rounding, and moves the gradient
/// with it; with every coefficient free (no ends), `ψ → ψ + c` and `z → z +
/// c` do too, and the gradient is orthogonal to both.
#[test]
fn shifts_in_u_and_rotations_leave_the_energy_unchanged() {
    let base = common::config("default");
    for n_u in [5, 8] {
        let scene = around(&base, n_u, "");
        let surface = SurfaceModel::new(&scene).unwrap();
        for seed in 0..3 {
            let y = random_surface(&surface, &scene, seed, 0.03);
            let (e, g) = surface.gradient(&y).unwrap();
            for steps in [1, 3] {
                let shifted = surface.shifted(&y, steps);
                let (es, gs) = surface.gradient(&shifted).unwrap();
                assert!((es - e).abs() <= 1e-13 * e, "n_u = {n_u}: {es} vs {e}");
                let gshift = surface.shifted(&g, steps);
                let scale = g.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
                for (a, b) in gs.iter().zip(&gshift) {
                    assert!((a - b).abs() <= 1e-12 * scale);
                }
            }
        }
        // every coefficient free
        let mut free = surface.clone();
        let n = free.n_u() * free.n_v();
        free.landscape.dofs = Dofs::new(n, 3, |_, _| None);
        let mut y = free
            .dofs()
            .free_of(&surface.coefficients(&random_surface(&surface, &scene, 7, 0.03)));
        let e = free.energy(&y).unwrap();
        let (_, g) = free.gradient(&y).unwrap();
        let gscale = g.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        for f in [1, 2] {
            let along: f64 = (0..n).map(|i| g[free.dofs().index(i, f).unwrap()]).sum();
            assert!(
                along.abs() <= 1e-12 * gscale * n as f64,
                "field {f}: {along:e}"
            );
        }
        for i in 0..n {
            y[free.dofs().index(i, 1).unwrap()] += 0.7;
            y[free.dofs().index(i, 2).unwrap()] -= 2.0;
        }
        let e2 = free.energy(&y).unwrap();
        assert!((e2 - e).abs() <= 1e-13 * e, "{e2} vs {e}");
    }
}

/// The gradient against central differences of the energy and the Hessian
/// against central differences of the gradient, on random surfaces of the
/// default scene and a thesis scene (n_u = 5 and 6, n = 8): relative to the
/// largest entry, within 1e-6 (the differences' own error).
#[test]
fn gradient_and_hessian_match_finite_differences_on_random_surfaces() {
    for (name, n_u) in [("default", 6), ("thesis/fig4.1-b-1-1-100", 5)] {
        let base = common::config(name);
        let text = base.source.replace("n = 16", "n = 8");
        let scene = around(&Scene::from_toml(&text, name, "test").unwrap(), n_u, "");
        let surface = SurfaceModel::new(&scene).unwrap();
        for seed in 0..2 {
            let y = random_surface(&surface, &scene, 10 + seed, 0.05);
            let (_, g, h) = surface.hessian(&y).unwrap();
            let h = h.to_dense();
            let eps = 1e-5;
            let gscale = g.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
            let hscale = h.amax();
            for i in 0..y.len() {
                let (mut a, mut b) = (y.clone(), y.clone());
                a[i] += eps;
                b[i] -= eps;
                let fd = (surface.energy(&a).unwrap() - surface.energy(&b).unwrap()) / (2.0 * eps);
                assert!(
                    (fd - g[i]).abs() <= 1e-6 * gscale,
                    "{name} g[{i}]: {fd} vs {}",
                    g[i]
                );
                let (ga, gb) = (
                    surface.gradient(&a).unwrap().1,
                    surface.gradient(&b).unwrap().1,
                );
                for j in 0..y.len() {
                    let fd = (ga[j] - gb[j]) / (2.0 * eps);
                    assert!(
                        (fd - h[(i, j)]).abs() <= 1e-6 * hscale,
                        "{name} H[{i}, {j}]: {fd} vs {}",
                        h[(i, j)]
                    );
                }
            }
        }
    }
}

/// The refusal of `text` as a scene, as a string.
fn refusal(text: &str) -> String {
    Scene::from_toml(text, "bad", "bad.toml")
        .unwrap_err()
        .to_string()
}

/// Bad input is refused naming its key: `n_u` too small for `p_u`, a
/// degree or a rule around the cell too low, `p_u` or `q_u` without `n_u`,
/// `n_u` with the reduced model or with projected stretching; the surface
/// model of a scene without `n_u` names the missing key; without `n_u`
/// nothing around the cell is read.
#[test]
fn bad_discretizations_around_the_cell_are_refused_by_name() {
    let default = common::config("default").source;
    let with =
        |extra: &str| default.replace("[discretization]", &format!("[discretization]\n{extra}"));
    for (extra, key, says) in [
        ("n_u = 3", "discretization.n_u", "n_u ≥ p_u + 1 = 4"),
        (
            "n_u = 5\np_u = 5",
            "discretization.n_u",
            "n_u ≥ p_u + 1 = 6",
        ),
        ("n_u = 8\np_u = 2", "discretization.p_u", "≥ 3"),
        (
            "n_u = 8\nq_u = 3",
            "discretization.q_u",
            "q_u ≥ p_u + 1 = 4",
        ),
        ("p_u = 4", "discretization.p_u", "discretization.n_u"),
        ("q_u = 6", "discretization.q_u", "discretization.n_u"),
        (
            "n_u = 8\nstretching = \"projected\"",
            "discretization.stretching",
            "not implemented",
        ),
    ] {
        let e = refusal(&with(extra));
        assert!(
            e.contains(&format!("`{key}`")) && e.contains(says),
            "{extra}: {e}"
        );
    }
    let reduced = common::config("reduced-b").source;
    let e = refusal(&reduced.replace("[discretization]", "[discretization]\nn_u = 8"));
    assert!(
        e.contains("`discretization.n_u`") && e.contains("full model only"),
        "{e}"
    );
    let scene = common::config("default");
    assert_eq!(scene.discretization.around, None);
    let e = SurfaceModel::new(&scene).unwrap_err().to_string();
    assert!(e.contains("`discretization.n_u`"), "{e}");
    let s = around(&scene, 8, "p_u = 4\nq_u = 7");
    let a = s.discretization.around.unwrap();
    assert_eq!((a.n, a.p, a.q), (8, 4, 7));
    assert_eq!(around(&scene, 8, "").discretization.around.unwrap().q, 4);
}

/// A state whose wall reaches the axis is refused by name, saying that the
/// cylindrical fields cannot hold it; a milder bend is not; a mode-2 perturbation added
/// by `add_mode` is, at the Greville abscissae in `u`, exactly `A (a cos +
/// b sin)` of the mode's splines in `v`.
#[test]
fn a_wall_on_the_axis_is_refused_and_modes_embed_as_given() {
    let base = common::config("default");
    let scene = around(&base, 8, "");
    let surface = SurfaceModel::new(&scene).unwrap();
    let axis = &surface.axisymmetric;
    let x = common::start(&scene, axis, &Guess::Compressed);
    let y = surface.embed(&x).unwrap();
    surface.check_admissible(&y).unwrap();
    // r → r − 1.2 R0 cos(u/R0) on the interior rings: r < 0 on one side
    let shape = pellicle::model::modes::ModeShape {
        a: [
            (0..surface.n_v())
                .map(|j| {
                    if j == 0 || j + 1 == surface.n_v() {
                        0.0
                    } else {
                        -1.2
                    }
                })
                .collect(),
            vec![0.0; surface.n_v()],
            vec![0.0; surface.n_v()],
        ],
        b: [
            vec![0.0; surface.n_v()],
            vec![0.0; surface.n_v()],
            vec![0.0; surface.n_v()],
        ],
    };
    let bad = surface.add_mode(&y, 1, &shape, 1.0).unwrap();
    let e = surface.check_admissible(&bad).unwrap_err().to_string();
    assert!(
        e.contains("reaches the axis") && e.contains("cylindrical"),
        "{e}"
    );
    let mild = surface.add_mode(&y, 1, &shape, 0.3).unwrap();
    surface.check_admissible(&mild).unwrap();
    // the perturbation at the Greville abscissae
    let mut rng = Rng(5);
    let random = |rng: &mut Rng| -> Vec<f64> {
        (0..surface.n_v())
            .map(|j| {
                if j == 0 || j + 1 == surface.n_v() {
                    0.0
                } else {
                    0.05 * rng.next()
                }
            })
            .collect()
    };
    let shape = pellicle::model::modes::ModeShape {
        a: [random(&mut rng), random(&mut rng), random(&mut rng)],
        b: [random(&mut rng), random(&mut rng), random(&mut rng)],
    };
    let m = 2;
    let moved = surface.add_mode(&y, m, &shape, 0.7).unwrap();
    let knots_v = &axis.basis().knots;
    let k = m as f64 / scene.r0;
    for u in surface.landscape.u.knots.greville() {
        for v in [0.3, 1.7, 3.9] {
            let (j0, j1) = (surface.jet_at(&y, u, v), surface.jet_at(&moved, u, v));
            for f in 0..3 {
                let a = knots_v.evaluate(&shape.a[f], v)[0];
                let b = knots_v.evaluate(&shape.b[f], v)[0];
                let expect = 0.7 * (a * (k * u).cos() + b * (k * u).sin());
                let got = j1[f * 6] - j0[f * 6];
                assert!(
                    (got - expect).abs() < 1e-13,
                    "f {f} u {u} v {v}: {got} vs {expect}"
                );
            }
        }
    }
}
