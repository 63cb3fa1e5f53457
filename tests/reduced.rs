//! The reduced model (MODEL.md §4): reconstruction of the surface from the shear,
//! its closed forms, exact derivatives, embeddability, and the approach of the full
//! model with stiff stretching.

mod common;
use common::{relax, scene, Rng};
use pellicle::jobs::compare;
use pellicle::jobs::guess::{self, Guess};
use pellicle::model::reduced::reconstruct;
use pellicle::model::Model;
use pellicle::physics::kinematics::{Kinematics, Reduced};
use pellicle::physics::strain::Frame;

fn reduced_scene(r0: f64, l0: f64, ends: &str, n: usize) -> pellicle::scene::Scene {
    scene(&format!(
        "model = \"reduced\"\n[geometry]\nR0 = {r0}\nL0 = {l0}\n[moduli]\nrho = 1.0\nB1 = 1.0\nB2 = 2.0\nT = 1.0\nB_con = 1.0\n{ends}\n[discretization]\nn = {n}\n[solver]\ngradient_tol = 1e-9\n"
    ))
}

#[test]
fn constant_shear_gives_a_cylinder() {
    for (r0, l0, g) in [(1.0, 4.0, 0.5), (0.7, 3.0, -1.3), (2.0, 5.0, 3.4)] {
        let sc = reduced_scene(
            r0,
            l0,
            &format!("[boundary.base]\ngamma = {g}\n[boundary.top]\ngamma = {g}"),
            12,
        );
        let model = Model::new(&sc);
        let x = common::start(&sc, &model, &Guess::Compressed);
        let vs: Vec<f64> = (0..=20).map(|i| l0 * i as f64 / 20.0).collect();
        let pts = model.surface(&x, &vs).unwrap();
        let s: f64 = 1.0 + g * g;
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        for p in &pts {
            assert!(rel(p.r[0], r0 * s.sqrt()) < 1e-10, "r = {}", p.r[0]);
        }
        let top = pts.last().unwrap();
        assert!(
            rel(top.z[0], l0 / s.sqrt()) < 1e-10,
            "height {} vs {}",
            top.z[0],
            l0 / s.sqrt()
        );
        assert!(
            rel(top.psi[0], g * l0 / (r0 * s)) < 1e-10,
            "end rotation {} vs {}",
            top.psi[0],
            g * l0 / (r0 * s)
        );
    }
}

/// The exact square-root shear `γ = √(A(1 − v/L0) + B v/L0)` with its derivatives.
fn cone_shear(a: f64, b: f64, l0: f64) -> impl Fn(f64) -> [f64; 3] {
    move |v| {
        let g = (a + (b - a) * v / l0).sqrt();
        let c = (b - a) / (2.0 * l0);
        [g, c / g, -c * c / (g * g * g)]
    }
}

#[test]
fn square_root_shear_gives_a_flat_truncated_cone() {
    for (r0, l0, a, b) in [
        (1.0, 4.0, 0.25, 2.25),
        (0.8, 3.0, 1.5, 0.3),
        (1.2, 2.0, 0.1, 3.0),
    ] {
        let c = (b - a) / (2.0 * l0);
        let vs: Vec<f64> = (0..=40).map(|i| l0 * i as f64 / 40.0).collect();
        let pts = reconstruct(r0, l0, cone_shear(a, b, l0), &vs).unwrap();
        let slope = (1.0 - r0 * r0 * c * c).sqrt() / (r0 * c);
        for p in &pts[1..] {
            let s = (p.z[0] - pts[0].z[0]) / (p.r[0] - pts[0].r[0]);
            assert!(
                (s - slope).abs() < 1e-9 * slope.abs(),
                "meridian slope {s} vs {slope}"
            );
            let k = Frame::new(p.jet(), r0).unwrap().gaussian_curvature();
            assert!(k.abs() < 1e-8, "Gaussian curvature {k}");
        }
    }
}

#[test]
fn gaussian_curvature_of_a_curved_shear_is_minus_the_derivative_of_gamma_gamma_prime() {
    let (r0, l0) = (1.0, 4.0);
    // γ = 0.6 + 0.3 sin(v): γγ' is not constant, and R0|γγ'| ≤ 0.27 < 1.
    let gamma = |v: f64| [0.6 + 0.3 * v.sin(), 0.3 * v.cos(), -0.3 * v.sin()];
    let vs: Vec<f64> = (0..=50).map(|i| l0 * i as f64 / 50.0).collect();
    let pts = reconstruct(r0, l0, gamma, &vs).unwrap();
    let mut worst = 0.0f64;
    for (p, &v) in pts.iter().zip(&vs) {
        let [g, dg, ddg] = gamma(v);
        let expect = -(dg * dg + g * ddg);
        let k = Frame::new(p.jet(), r0).unwrap().gaussian_curvature();
        worst = worst.max((k - expect).abs());
    }
    assert!(worst < 1e-6, "worst |K − (−(γγ')')| = {worst:e}");
    // The curvature is really non-zero somewhere.
    assert!(vs.iter().any(|&v| {
        let [g, dg, ddg] = gamma(v);
        (dg * dg + g * ddg).abs() > 0.05
    }));
    // The jet's derivatives agree with finite differences of the reconstructed fields.
    let h = 1e-4;
    for &v in &[0.5, 1.7, 3.1] {
        let p = reconstruct(r0, l0, gamma, &[v - h, v, v + h]).unwrap();
        let fd2 = |f: &dyn Fn(usize) -> f64| (f(2) - 2.0 * f(1) + f(0)) / (h * h);
        let fd1 = |f: &dyn Fn(usize) -> f64| (f(2) - f(0)) / (2.0 * h);
        assert!((fd1(&|i| p[i].z[0]) - p[1].z[1]).abs() < 1e-7);
        assert!((fd1(&|i| p[i].psi[0]) - p[1].psi[1]).abs() < 1e-7);
        assert!((fd2(&|i| p[i].r[0]) - p[1].r[2]).abs() < 1e-5);
        assert!((fd2(&|i| p[i].z[0]) - p[1].z[2]).abs() < 1e-5);
        assert!((fd2(&|i| p[i].psi[0]) - p[1].psi[2]).abs() < 1e-5);
    }
}

#[test]
fn full_model_metric_on_a_reduced_shape_is_that_of_simple_shear() {
    let mut rng = Rng(5);
    for _ in 0..200 {
        let y = [1.5 * rng.next(), 0.4 * rng.next(), 2.0 * rng.next()];
        let r0 = 1.0 + 0.5 * rng.next();
        let Some(jet) = Reduced.jet(r0, y) else {
            continue;
        };
        let f = Frame::new(jet, r0).unwrap();
        let g = y[0];
        assert!((f.e_metric() - (1.0 + g * g)).abs() < 1e-14 * (1.0 + g * g));
        assert!((f.f_metric - g).abs() < 1e-14 * (1.0 + g.abs()));
        assert!((f.g_metric - 1.0).abs() < 1e-14);
        let s = f.strains();
        assert!((s.lambda_rod - 1.0).abs() < 1e-14 && (s.lambda_con - 1.0).abs() < 1e-14);
    }
}

#[test]
fn reduced_gradient_and_hessian_match_central_differences() {
    let sc = reduced_scene(
        1.1,
        3.5,
        "[spontaneous]\ntau = 0.2\nkappa2 = -0.1\n[boundary.base]\ngamma = 0.3",
        10,
    );
    let model = Model::new(&sc);
    let land = model.landscape();
    let mut x = common::start(&sc, &model, &Guess::Twist(0.5));
    let mut rng = Rng(17);
    x.iter_mut().for_each(|v| *v += 0.1 * rng.next());
    let (_, g, h) = land.hessian(&x).unwrap();
    let hd = h.to_dense();
    let (gmax, hmax) = (
        g.iter().fold(0.0f64, |m, v| m.max(v.abs())),
        hd.iter().fold(0.0f64, |m, v| m.max(v.abs())),
    );
    let step = 1e-6;
    for j in 0..x.len() {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[j] += step;
        xm[j] -= step;
        let fd = (land.energy(&xp).unwrap() - land.energy(&xm).unwrap()) / (2.0 * step);
        assert!(
            (fd - g[j]).abs() < 1e-6 * g[j].abs().max(1e-3 * gmax),
            "gradient {j}: {} vs {fd}",
            g[j]
        );
        let (gp, gm) = (land.gradient(&xp).unwrap().1, land.gradient(&xm).unwrap().1);
        for i in 0..x.len() {
            let fd = (gp[i] - gm[i]) / (2.0 * step);
            assert!(
                (fd - hd[(i, j)]).abs() < 1e-6 * hd[(i, j)].abs().max(1e-3 * hmax),
                "Hessian ({i},{j}): {} vs {fd}",
                hd[(i, j)]
            );
        }
    }
}

#[test]
fn embeddability_violations_are_refused_with_the_worst_point() {
    // the cone preset, up front
    let text = "model = \"reduced\"\n[geometry]\nR0 = 1.0\nL0 = 1.0\n[moduli]\nrho = 1.0\nB1 = 1.0\nB2 = 1.0\nT = 1.0\nB_con = 1.0\n[boundary]\npreset = \"cone\"\nA = 0.1\nB = 2.5\n[discretization]\nn = 8\n";
    let err = pellicle::scene::Scene::from_toml(text, "c", "c.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("boundary.B") && err.contains("not embeddable") && err.contains("2 L0/R0 = 2"),
        "{err}"
    );
    // a guess: a steep shear
    let sc = reduced_scene(1.0, 2.0, "[boundary.base]\ngamma = 0.0", 10);
    let model = Model::new(&sc);
    let err = guess::start(&sc, &model, &Guess::Bulge(1.5))
        .unwrap_err()
        .to_string();
    assert!(err.contains("R0|γγ'| =") && err.contains("at v ="), "{err}");
    // the landscape reports such a point as outside its domain, never as NaN
    let x = model
        .dofs()
        .free_of(&guess::coefficients(&sc, &model, &Guess::Bulge(1.5)).unwrap());
    assert!(model.landscape().energy(&x).is_none());
    assert!(model.landscape().gradient(&x).is_none());
    assert!(model.landscape().hessian(&x).is_none());
    // a relaxation started near the limit stays inside it and ends finite
    let (model, rel) = relax(
        &reduced_scene(1.0, 2.0, "[boundary.base]\ngamma = 0.0", 10),
        Guess::Bulge(0.6),
    );
    assert!(
        rel.energy.is_finite() && rel.gradient_norm.is_finite() && rel.spectrum.lowest.is_finite()
    );
    model.check_admissible(&rel.x).unwrap();
}

/// The reduced-d minimum is curved (`K ≠ 0`: neither a cylinder nor a cone):
/// the cone through its boundary values (`compressed`, `γ²` linear, `K ≡ 0`)
/// is not a critical point (its gradient far above the tolerance) and lies
/// above the minimum by far more than the rounding; the minimum's Gaussian
/// curvature from the fundamental forms of its reconstructed surface equals
/// `−(γγ')'` from its spline (to 1e-6), and is non-zero beyond that agreement.
#[test]
fn the_reduced_d_minimum_has_curvature() {
    let sc = common::config("reduced-d");
    let (model, rel) = relax(&sc, Guess::Compressed);
    assert!(rel.is_minimum(), "{}", rel.status);
    let cone = common::start(&sc, &model, &Guess::Compressed);
    let (e_cone, g) = model.landscape().gradient(&cone).unwrap();
    let norms = pellicle::jobs::norms::solver_norms(&sc, &model).unwrap();
    use pellicle::numerics::metric::Metric;
    let g_cone = norms.residual.dual_norm(&g);
    let noise = pellicle::numerics::landscape::energy_noise(model.landscape(), &rel.x);
    println!(
        "cone: E = {e_cone:.10}, |g| {g_cone:.2e}; minimum: E = {:.10} (noise {noise:.1e})",
        rel.energy
    );
    assert!(
        g_cone > 1e3 * sc.solver.gradient_tol,
        "the cone is critical: |g| {g_cone}"
    );
    assert!(
        e_cone - rel.energy > 1e6 * noise,
        "{e_cone} against {}",
        rel.energy
    );
    let vs: Vec<f64> = (0..=40).map(|i| sc.l0 * i as f64 / 40.0).collect();
    let pts = model.surface(&rel.x, &vs).unwrap();
    let gamma = model.dofs().field(&rel.x, 0);
    let (mut worst, mut largest) = (0.0f64, 0.0f64);
    for (p, &v) in pts.iter().zip(&vs) {
        let [g, dg, ddg] = model.basis().knots.evaluate(&gamma, v);
        let k = Frame::new(p.jet(), sc.r0).unwrap().gaussian_curvature();
        worst = worst.max((k + (dg * dg + g * ddg)).abs());
        largest = largest.max(k.abs());
    }
    println!("max |K| = {largest:.4}, |K + (γγ')'| at most {worst:.1e}");
    assert!(worst < 1e-6, "{worst:e}");
    assert!(largest > 1e4 * worst.max(1e-12), "max |K| {largest}");
}

#[test]
fn full_model_approaches_the_reduced_one_like_one_over_k() {
    let sc = common::config("reduced-d");
    let ks: Vec<f64> = (2..=6).map(|e| 10f64.powi(e)).collect();
    let rows = compare::full_versus_reduced(&sc, &ks).unwrap();
    print!("{}", compare::table(&rows));
    let gaps: Vec<f64> = rows.iter().map(|r| r.gap.abs()).collect();
    assert!(
        gaps.windows(2).all(|w| w[1] < w[0]),
        "the gap must fall as K grows: {gaps:?}"
    );
    // least-squares slope of log10|gap| against log10 K
    let (xs, ys): (Vec<f64>, Vec<f64>) = rows
        .iter()
        .map(|r| (r.k.log10(), r.gap.abs().log10()))
        .unzip();
    let (mx, my) = (xs.iter().sum::<f64>() / 5.0, ys.iter().sum::<f64>() / 5.0);
    let slope = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    println!("fitted log-log slope {slope:.3}");
    assert!((-1.3..=-0.7).contains(&slope), "slope {slope}");
}

/// `compare` accepts a full minimum reached at the rounding floor of its gradient
/// (it once required the status "converged" and refused it): with a gradient
/// tolerance far below the floor, the full relaxation stops at the floor, the
/// row is written, and its energy is that of the ordinary tolerance's minimum.
#[test]
fn compare_accepts_a_full_minimum_at_the_rounding_floor() {
    let sc = common::config("reduced-d");
    let ordinary = compare::full_versus_reduced(&sc, &[1e4]).unwrap();
    let mut strict = sc.clone();
    strict.solver.gradient_tol = 1e-30;
    let rows = compare::full_versus_reduced(&strict, &[1e4]).unwrap();
    println!(
        "at the floor: {} (E = {:.15}); ordinary: E = {:.15}",
        rows[0].full_at_floor, rows[0].full_energy, ordinary[0].full_energy
    );
    assert!(rows[0].full_at_floor);
    assert!(
        (rows[0].full_energy - ordinary[0].full_energy).abs() <= 1e-10 * ordinary[0].full_energy
    );
}
