//! Non-axisymmetric minima of the surface model (issue 40): grown from the
//! unstable mode of an axisymmetric state and relaxed by the endpoint finder
//! in 2-D, certified by the gradient and the Hessian's inertia, and checked
//! on a finer rule; and what an under-integrated rule in `u` admits that the
//! model's own rule rejects.

mod common;

use pellicle::jobs::guess::Guess;
use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::landscape::Landscape;
use pellicle::numerics::metric::Metric;
use pellicle::numerics::minimize::Relaxation;
use pellicle::scene::Scene;

/// `scene` with `n_u` coefficients around the cell.
fn around(scene: &Scene, n_u: usize) -> Scene {
    let text = scene.source.replace(
        "[discretization]",
        &format!("[discretization]\nn_u = {n_u}\n"),
    );
    Scene::from_toml(&text, &scene.name, "test").unwrap()
}

/// The RMS distance of `y` from its own `u`-average (the u-averaged L²
/// norm of its non-axisymmetric part, length^{3/2}).
fn asymmetry(surface: &SurfaceModel, y: &[f64]) -> f64 {
    let mean = surface.embed(&surface.mean_over_u(y)).unwrap();
    let d: Vec<f64> = y.iter().zip(&mean).map(|(a, b)| a - b).collect();
    surface.l2_metric().bilinear(&d, &d).sqrt()
}

/// The buckled minimum of `thesis/fig4.1-b-1-1-100` at n_u = 16: its
/// compressed state (an axisymmetric minimum, unstable in mode 1 with λ ≈
/// −250) plus 0.05 of its mode-1 eigenvector, relaxed in 2-D.
fn buckled(scene: &Scene, surface: &SurfaceModel) -> (Relaxation, Relaxation) {
    let (_, axial) = common::relax(
        &common::config("thesis/fig4.1-b-1-1-100"),
        Guess::Compressed,
    );
    assert!(axial.is_minimum());
    let start = surface.mode_guess(&axial.x, 1, 0.05).unwrap();
    let t = std::time::Instant::now();
    let rel = common::relax_surface(surface, scene, start);
    println!(
        "relax: {:.2} s, {} iterations, E = {:.12} (axisymmetric {:.12}), {}, |g| = {:.2e}, lowest eigenvalue {:.4e}",
        t.elapsed().as_secs_f64(),
        rel.iterations,
        rel.energy,
        axial.energy,
        rel.status,
        rel.gradient_norm,
        rel.spectrum.lowest
    );
    (axial, rel)
}

/// The buckled minimum ([`buckled`]): converged, the Hessian positive
/// definite (the finder's certificate, and no negative pivot of the `LDLᵀ`
/// of `H`), far below the axisymmetric state's energy (the cell buckles
/// sideways: its rods, stiff in twist, cannot twist), strongly
/// non-axisymmetric, its wall within 0.25 R0 of the axis but not on it. On
/// twice the points per span in `u` and `v` its energy differs by 1e-4
/// relative (the wall's sharp turn near the axis), and relaxed there it is a
/// certified minimum again that moves by 3e-5 of its asymmetry (both within
/// 1e-3 asserted); its twin shifted by half a turn is a minimum of the same
/// energy. The rule resolves it; the mesh around the cell does not: turned
/// half a knot spacing about the axis its energy changes by more than 1e-3
/// (docs/surface.md; as for the buckled cell of fig4.1-c in
/// tests/surface_turn.rs).
#[test]
fn a_minimum_grown_from_an_unstable_mode_is_certified_and_resolved_by_the_rule() {
    let scene = around(&common::config("thesis/fig4.1-b-1-1-100"), 16);
    let surface = SurfaceModel::new(&scene).unwrap();
    let (axial, rel) = buckled(&scene, &surface);
    assert!(rel.is_minimum(), "{}", rel.status);
    assert!(rel.energy < 0.5 * axial.energy);
    let (_, _, h) = surface.hessian(&rel.x).unwrap();
    assert_eq!(h.count_below(&surface.l2_metric(), 0.0), Some(0));
    let a = asymmetry(&surface, &rel.x);
    let rmin = surface.min_radius(&rel.x).unwrap();
    println!("asymmetry {a:.4e}, min r / R0 = {:.4}", rmin / scene.r0);
    assert!(a > 0.5, "the minimum is axisymmetric: {a:e}");
    assert!(rmin > 0.0 && rmin < 0.3 * scene.r0);
    surface.check_admissible(&rel.x).unwrap();
    let check = surface.rule_check(&rel.x, &scene).unwrap();
    println!("finer rule: {check:?}");
    assert!(check.relative_difference <= 1e-3, "{check:?}");
    assert!(check.turn_difference > 1e-3, "{check:?}");
    let finer = SurfaceModel::with_rule(&scene, 8, 8).unwrap();
    let again = common::relax_surface(&finer, &scene, rel.x.clone());
    assert!(again.is_minimum());
    let d: Vec<f64> = again.x.iter().zip(&rel.x).map(|(p, q)| p - q).collect();
    let moved = surface.l2_metric().bilinear(&d, &d).sqrt();
    println!(
        "relaxed on the finer rule: E = {:.12}, moved {moved:.2e} (relative to the asymmetry {:.2e})",
        again.energy,
        moved / a
    );
    assert!(moved <= 1e-3 * a);
    let twin = surface.shifted(&rel.x, 8);
    let (e, g) = surface.gradient(&twin).unwrap();
    assert!((e - rel.energy).abs() <= 1e-12 * rel.energy.abs());
    assert!(surface.metric().unwrap().dual_norm(&g) <= 10.0 * scene.solver.gradient_tol);
}

/// One Gauss point per span in `u` (under-integrated: products of two cubic
/// splines need four) admits a state that the model's rule rejects. Relaxed
/// on that rule from the same start as [`buckled`], the finder certifies a
/// minimum (E = 4.654); on the model's rule its energy is 5.057, 8 % higher, and
/// its gradient 335 in the L² dual norm (the tolerance is 1e-9): it is no
/// critical point there, and the model's finder, started from it, leaves it
/// for the model's own minimum (the same as from the mode, 1e-10). The
/// model's minimum itself differs from its finer rule by 1e-4 (asserted
/// below 1e-3), the under-integrated state from the model's rule by more
/// than 1e-2.
#[test]
fn an_under_integrated_rule_admits_a_state_that_the_model_rejects() {
    let scene = around(&common::config("thesis/fig4.1-b-1-1-100"), 16);
    let surface = SurfaceModel::new(&scene).unwrap();
    let (axial, own) = buckled(&scene, &surface);
    let coarse = SurfaceModel::with_rule(&scene, 1, scene.discretization.q).unwrap();
    let start = surface.mode_guess(&axial.x, 1, 0.05).unwrap();
    let spurious = common::relax_surface(&coarse, &scene, start);
    assert!(spurious.is_minimum(), "{}", spurious.status);
    let (e, g) = surface.gradient(&spurious.x).unwrap();
    let g = surface.metric().unwrap().dual_norm(&g);
    let difference = (e - spurious.energy).abs() / e;
    println!(
        "under-integrated (q_u = 1): E = {:.10}, certified; on the model's rule E = {e:.10} ({difference:.2e} relative), |g| = {g:.3e}",
        spurious.energy
    );
    assert!(difference > 1e-2, "{difference:e}");
    assert!(g > 1e6 * scene.solver.gradient_tol, "{g:e}");
    let own_check = surface.rule_check(&own.x, &scene).unwrap();
    assert!(
        own_check.relative_difference < 1e-3 && own_check.relative_difference < 1e-1 * difference
    );
    let back = common::relax_surface(&surface, &scene, spurious.x.clone());
    assert!(back.is_minimum());
    println!(
        "the model's finder from it: E = {:.12} (its minimum {:.12})",
        back.energy, own.energy
    );
    assert!((back.energy - own.energy).abs() <= 1e-10 * own.energy);
}

/// The buckled minimum at n (in `v`) and n_u of 16, 24 and 32: its energy,
/// rule check, smallest radius and asymmetry, printed (about a minute on
/// the 2-core VM: a measurement, not a test of a bound). Measured: E =
/// 4.7346 (16 × 16), 4.4904 (n 16, n_u 32), 4.7123 (n 32, n_u 16), 4.5211
/// (24 × 24), 4.4644 (32 × 32): resolved in `v` at n = 16 to 5e-3, in `u`
/// only to about 5 % at n_u = 16 — the cylindrical fields turn sharply where
/// the wall passes within 0.2 R0 of the axis (`model::surface`'s doc).
#[test]
#[ignore]
fn convergence_in_n_u_and_n_v() {
    for (n, n_u) in [(16, 16), (16, 32), (32, 16), (24, 24), (32, 32)] {
        let text = common::config("thesis/fig4.1-b-1-1-100")
            .source
            .replace("n = 16", &format!("n = {n}"));
        let base = Scene::from_toml(&text, "buckled", "test").unwrap();
        let (_, axial) = common::relax(&base, Guess::Compressed);
        let scene = around(&base, n_u);
        let surface = SurfaceModel::new(&scene).unwrap();
        let start = surface.mode_guess(&axial.x, 1, 0.05).unwrap();
        let t = std::time::Instant::now();
        let rel = common::relax_surface(&surface, &scene, start);
        let check = surface.rule_check(&rel.x, &scene).unwrap();
        println!(
            "n = {n}, n_u = {n_u}: {:.2} s, {} iterations, E = {:.10}, minimum {}, min r {:.4}, asymmetry {:.4}, finer rule {:.2e} (gradient there {:.2e})",
            t.elapsed().as_secs_f64(),
            rel.iterations,
            rel.energy,
            rel.is_minimum(),
            surface.min_radius(&rel.x).unwrap(),
            asymmetry(&surface, &rel.x),
            check.relative_difference,
            check.finer_gradient_norm
        );
    }
}
