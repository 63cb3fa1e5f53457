//! Actuation around the cell (issue 40, item 2): spontaneous strains that
//! depend on `u` (`[[spontaneous.around]]`, a Fourier series in `u` with
//! constant or `v`-table coefficients) on the surface model. A one-sided
//! actuation of small amplitude bends the twisted minimum linearly, with the
//! slope of the mode-1 block's linear response (built here from the general
//! density, not from the surface model); shifting the actuation shifts the
//! minimum; actuation that does not depend on `u` keeps the axisymmetric
//! minimum; bent cells of one-sided actuation are certified and agree
//! between rules; the keys are refused by name where they cannot be used.

mod common;

use pellicle::jobs::guess::Guess;
use pellicle::model::modes::ModeBlocks;
use pellicle::model::surface::SurfaceModel;
use pellicle::model::Model;
use pellicle::numerics::landscape::Landscape;
use pellicle::numerics::metric::Metric;
use pellicle::physics::strain::Jet;
use pellicle::physics::surface::{self, DU, DUU, DUV, DV, DVV, VALUE};
use pellicle::scene::Scene;
use std::f64::consts::PI;

/// The default scene with `n_u` around the cell and the actuation terms
/// `terms` (TOML of `[[spontaneous.around]]` tables).
fn actuated(n_u: usize, terms: &str) -> Scene {
    let text = common::config("default").source.replace(
        "[discretization]",
        &format!("[discretization]\nn_u = {n_u}\n"),
    );
    Scene::from_toml(&format!("{text}\n{terms}"), "actuated", "test").unwrap()
}

/// `κ2* = a cos(u/R0)` on all of `v`.
fn one_sided(a: f64) -> String {
    format!("[[spontaneous.around]]\nstrain = \"kappa2\"\nm = 1\ncos = {a:e}\n")
}

/// The default scene's right-handed twisted minimum, relaxed by today's model.
fn twisted() -> (Model, Vec<f64>) {
    let (model, rel) = common::relax(&common::config("default"), Guess::Twist(2.0));
    assert!(rel.is_minimum());
    (model, rel.x)
}

/// The u-averaged L² distance of two states.
fn distance(surface: &SurfaceModel, a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(p, q)| p - q).collect();
    surface.l2_metric().bilinear(&d, &d).sqrt()
}

/// A one-sided actuation `κ2* = a cos(u/R0)` of small amplitude (a = 1e-4,
/// 2e-4) bends the twisted minimum (n_u = 16) by `a` times the linear
/// response of the mode-1 block: `δ = −H₁⁻¹ F`, with `F` the actuation's
/// force on the block's unknowns, `ρ πR0 Σ_k w_k Σ_e (∂g_e/∂κ2*)(v_k)
/// P_e(v_k)` (`g = ∂w/∂J` the general density's gradient by its jet, `P` the
/// cosine part of the perturbation's jet, as in `model::modes`' doc): the
/// relaxed surface minus the axisymmetric one agrees with `a` times the
/// response (embedded by `add_mode`) to 1e-3 relative (the `u` profile's
/// interpolation and the `O(a)` of the nonlinearity), and is linear in `a`.
#[test]
fn a_small_one_sided_actuation_bends_the_cell_with_the_mode_one_slope() {
    let (axis, x0) = twisted();
    let Model::Full(full) = &axis else { panic!() };
    let blocks = ModeBlocks::new(&axis, &x0).unwrap();
    let block = blocks.block(1);
    // the force of κ2* = cos(u/R0) on the block's unknowns
    let d = &full.density;
    let rho = full.prefactor / (2.0 * PI * d.r0);
    let k = 1.0 / d.r0;
    let mut force = vec![0.0; block.dofs.free()];
    let p1 = full.basis.degree() + 1;
    for (kv, y) in full.local_values(&x0).into_iter().enumerate() {
        let jet = surface::axisymmetric(&Jet::from_array(y));
        let mut sp = d.spontaneous[kv];
        let (_, g0) = surface::density_gradient(&jet, d.r0, &d.moduli, &sp).unwrap();
        sp[1] += 1.0;
        let (_, g1) = surface::density_gradient(&jet, d.r0, &d.moduli, &sp).unwrap();
        let dg: Vec<f64> = g1.iter().zip(&g0).map(|(a, b)| a - b).collect();
        let basis = &full.basis;
        for a in 0..p1 {
            let i = basis.first[kv] + a;
            let n = [basis.at(0, kv)[a], basis.at(1, kv)[a], basis.at(2, kv)[a]];
            for f in 0..3 {
                let e = |entry: usize| dg[surface::index(f, entry)];
                // P: value a, ∂u k b, ∂v a', ∂uu −k² a, ∂uv k b', ∂vv a''
                let on_a = e(VALUE) * n[0] + e(DV) * n[1] - k * k * e(DUU) * n[0] + e(DVV) * n[2];
                let on_b = k * e(DU) * n[0] + k * e(DUV) * n[1];
                for (phi, value) in [(f, on_a), (3 + f, on_b)] {
                    if let Some(j) = block.dofs.index(i, phi) {
                        force[j] += rho * PI * d.r0 * basis.weight[kv] * value;
                    }
                }
            }
        }
    }
    let response: Vec<f64> = block
        .hessian
        .cholesky()
        .unwrap()
        .solve(&force)
        .iter()
        .map(|x| -x)
        .collect();
    let shape = block.shape(&response);
    let mut bends = vec![];
    for a in [1e-4, 2e-4] {
        let scene = actuated(16, &one_sided(a));
        let surface = SurfaceModel::new(&scene).unwrap();
        let y0 = surface.embed(&x0).unwrap();
        let rel = common::relax_surface(&surface, &scene, y0.clone());
        assert!(rel.is_minimum(), "{}", rel.status);
        let predicted = surface.add_mode(&y0, 1, &shape, a).unwrap();
        let bend = distance(&surface, &rel.x, &y0);
        let off = distance(&surface, &rel.x, &predicted);
        println!(
            "a = {a:e}: bend {bend:.6e}, against the mode-1 response {:.3e} relative",
            off / bend
        );
        assert!(off <= 1e-3 * bend, "a = {a}: {off:e} of {bend:e}");
        bends.push((rel.x.clone(), y0, surface));
    }
    let (x1, y0, surface) = &bends[0];
    let x2 = &bends[1].0;
    let twice: Vec<f64> = x1.iter().zip(y0).map(|(p, q)| q + 2.0 * (p - q)).collect();
    let nonlinear = distance(surface, x2, &twice) / distance(surface, x2, y0);
    println!("linearity: the bend at 2a against twice the bend at a: {nonlinear:.2e} relative");
    assert!(nonlinear < 1e-3);
}

/// Shifting a one-sided actuation on part of the cell (`κ2* = 0.3 cos(u/R0)`
/// for `1.5 < v < 2.5`) by one knot spacing `h` in `u` (its `cos` term
/// becomes `cos(h/R0) cos + sin(h/R0) sin`) shifts its minimum by `h`: the
/// minimum's coefficients shifted by one ring position are critical in the
/// shifted scene (gradient within 10× the tolerance) with the same energy
/// (1e-12).
#[test]
fn shifting_the_actuation_shifts_the_minimum() {
    let (_, x0) = twisted();
    let table = |c: f64| {
        format!(
            "{{ v = [0.0, 1.5, 1.6, 2.4, 2.5, 4.0], value = [0.0, 0.0, {c:e}, {c:e}, 0.0, 0.0] }}"
        )
    };
    let scene = actuated(
        12,
        &format!(
            "[[spontaneous.around]]\nstrain = \"kappa2\"\nm = 1\ncos = {}\n",
            table(0.3)
        ),
    );
    let surface = SurfaceModel::new(&scene).unwrap();
    let rel = common::relax_surface(&surface, &scene, surface.embed(&x0).unwrap());
    assert!(rel.is_minimum(), "{}", rel.status);
    let h = 2.0 * PI * scene.r0 / 12.0;
    let shifted_scene = actuated(
        12,
        &format!(
            "[[spontaneous.around]]\nstrain = \"kappa2\"\nm = 1\ncos = {}\nsin = {}\n",
            table(0.3 * (h / scene.r0).cos()),
            table(0.3 * (h / scene.r0).sin())
        ),
    );
    let shifted_surface = SurfaceModel::new(&shifted_scene).unwrap();
    let moved = surface.shifted(&rel.x, 1);
    let (e, g) = shifted_surface.gradient(&moved).unwrap();
    let g = shifted_surface.metric().unwrap().dual_norm(&g);
    println!(
        "E = {:.12}, shifted {e:.12}, gradient there {g:.2e}; not shifted it is {:.2e}",
        rel.energy,
        shifted_surface
            .metric()
            .unwrap()
            .dual_norm(&shifted_surface.gradient(&rel.x).unwrap().1)
    );
    assert!((e - rel.energy).abs() <= 1e-12 * rel.energy);
    assert!(g <= 10.0 * scene.solver.gradient_tol);
    // the unshifted minimum is no critical point of the shifted scene
    assert!(
        shifted_surface
            .metric()
            .unwrap()
            .dual_norm(&shifted_surface.gradient(&rel.x).unwrap().1)
            > 1e3 * g.max(1e-12)
    );
}

/// An actuation term that does not depend on `u` (zero coefficients) is
/// the axisymmetric scene: the twisted minimum, stable in every mode, is
/// where the 2-D finder returns from a mode-1 and a mode-2 perturbation of
/// it (within 1e-7 of it in the L² metric), at the axisymmetric energy.
#[test]
fn an_actuation_that_does_not_depend_on_u_keeps_the_axisymmetric_minimum() {
    let (axis, x0) = twisted();
    let e0 = axis.landscape().energy(&x0).unwrap();
    let scene = actuated(8, &one_sided(0.0));
    let surface = SurfaceModel::new(&scene).unwrap();
    let y0 = surface.embed(&x0).unwrap();
    for m in [1, 2] {
        let start = surface.mode_guess(&x0, m, 0.05).unwrap();
        let rel = common::relax_surface(&surface, &scene, start);
        assert!(rel.is_minimum());
        let d = distance(&surface, &rel.x, &y0);
        println!(
            "from mode {m}: back within {d:.2e}, E = {:.12} (axisymmetric {e0:.12})",
            rel.energy
        );
        assert!(d < 1e-7 && (rel.energy - e0).abs() <= 1e-10 * e0);
    }
}

/// Cells bent by rods actuated on one side (`κ2* = a cos(u/R0)` on all of
/// `v`; n_u = 16), followed in `a` from the twisted minimum (each minimum
/// the start of the next): every one a certified minimum. While the bend
/// grows smoothly (a ≤ 0.2 measured: linear at first, the wall far from the
/// axis), the energy on twice the points per span in `u` and `v` agrees to
/// 1e-8 relative. Then the cell snaps: between a = 0.2 and 0.25 the finder
/// leaves the bent twisted branch for a strongly bent minimum of lower
/// energy (bend ×10, the wall within 0.3 R0 of the axis), whose rule check
/// is 1e-4 (asserted below 1e-3) for the reason the buckled minimum's is
/// (`model::surface`'s doc). Printed with the lateral offset of the top
/// ring's centre.
#[test]
fn one_sided_actuation_bends_the_cell_then_snaps() {
    let (_, x0) = twisted();
    let mut start: Option<Vec<f64>> = None;
    let mut bends: Vec<(f64, f64)> = vec![];
    for a in [0.05, 0.1, 0.15, 0.2, 0.25, 0.3] {
        let scene = actuated(16, &one_sided(a));
        let surface = SurfaceModel::new(&scene).unwrap();
        let y0 = surface.embed(&x0).unwrap();
        let rel =
            common::relax_surface(&surface, &scene, start.take().unwrap_or_else(|| y0.clone()));
        assert!(rel.is_minimum(), "a = {a}: {}", rel.status);
        let check = surface.rule_check(&rel.x, &scene).unwrap();
        // the top ring's centre: the mean of (x, y) over u
        let (mut cx, mut cy) = (0.0, 0.0);
        let samples = 64;
        for i in 0..samples {
            let u = 2.0 * PI * scene.r0 * i as f64 / samples as f64;
            let j = surface.jet_at(&rel.x, u, scene.l0);
            let theta = u / scene.r0 + j[6];
            cx += j[0] * theta.cos() / samples as f64;
            cy += j[0] * theta.sin() / samples as f64;
        }
        let bend = distance(&surface, &rel.x, &y0);
        let rmin = surface.min_radius(&rel.x).unwrap();
        println!(
            "a = {a}: E = {:.10}, bend {bend:.4e}, top centre offset {:.4e}, min r {rmin:.4}, finer rule {:.2e}",
            rel.energy,
            cx.hypot(cy),
            check.relative_difference
        );
        let snapped = bends.last().is_some_and(|(_, b)| bend > 5.0 * b)
            || bends.iter().any(|(s, _)| *s > 0.5);
        if snapped {
            assert!(
                a > 0.2 && rmin < 0.5 && check.relative_difference <= 1e-3,
                "a = {a}: {check:?}"
            );
        } else {
            assert!(a <= 0.2 && rmin > 0.9, "a = {a}: bend {bend}");
            assert!(check.relative_difference <= 1e-8, "a = {a}: {check:?}");
        }
        bends.push((if snapped { 1.0 } else { 0.0 }, bend));
        start = Some(rel.x);
    }
    assert!(bends.last().unwrap().0 > 0.5, "no snap up to a = 0.3");
}

/// The actuation keys are refused by name: without `n_u`, a strain that
/// does not exist, `m = 0`, a term with neither coefficient, a table that
/// does not cover `[0, L0]`.
#[test]
fn bad_actuation_is_refused_by_name() {
    let default = common::config("default").source;
    let refuse = |text: String| {
        Scene::from_toml(&text, "bad", "bad.toml")
            .unwrap_err()
            .to_string()
    };
    let e = refuse(format!("{default}\n{}", one_sided(0.3)));
    assert!(
        e.contains("`spontaneous.around`") && e.contains("discretization.n_u"),
        "{e}"
    );
    let with_u = default.replace("[discretization]", "[discretization]\nn_u = 8\n");
    for (term, key) in [
        (
            "strain = \"kappa3\"\nm = 1\ncos = 0.1",
            "spontaneous.around[0].strain",
        ),
        (
            "strain = \"tau\"\nm = 0\ncos = 0.1",
            "spontaneous.around[0].m",
        ),
        ("strain = \"tau\"\nm = 2", "spontaneous.around[0].cos"),
        (
            "strain = \"tau\"\nm = 2\nsin = { v = [0.0, 3.0], value = [1.0, 2.0] }",
            "spontaneous.around[0].sin.v",
        ),
    ] {
        let e = refuse(format!("{with_u}\n[[spontaneous.around]]\n{term}\n"));
        assert!(e.contains(&format!("`{key}`")), "{term}: {e}");
    }
}

/// [`one_sided_actuation_bends_the_cell_then_snaps`] at n_u = 32 for a =
/// 0.2 and 0.25: whether the snap is resolved in `u` (printed; about a
/// minute: a measurement). Measured: at a = 0.2 the smooth bend, E =
/// 4.9164963 (4.9165072 at n_u = 16: resolved to 2e-6); at a = 0.25 the
/// snapped minimum again, E = 3.8064 (3.9412 at n_u = 16: the strongly bent
/// shape resolved in `u` only to a few per cent, its wall within 0.23 R0 of
/// the axis).
#[test]
#[ignore]
fn the_snap_at_twice_the_coefficients_around_the_cell() {
    let (_, x0) = twisted();
    let mut start: Option<Vec<f64>> = None;
    for a in [0.2, 0.25] {
        let scene = actuated(32, &one_sided(a));
        let surface = SurfaceModel::new(&scene).unwrap();
        let y0 = surface.embed(&x0).unwrap();
        let rel =
            common::relax_surface(&surface, &scene, start.take().unwrap_or_else(|| y0.clone()));
        let check = surface.rule_check(&rel.x, &scene).unwrap();
        println!(
            "n_u = 32, a = {a}: E = {:.10}, minimum {}, bend {:.4e}, min r {:.4}, finer rule {:.2e}",
            rel.energy,
            rel.is_minimum(),
            distance(&surface, &rel.x, &y0),
            surface.min_radius(&rel.x).unwrap(),
            check.relative_difference
        );
        start = Some(rel.x);
    }
}
