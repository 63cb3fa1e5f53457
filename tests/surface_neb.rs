//! A band between two minima without axial symmetry (issue 40, items 2 and
//! 4): the bent right-handed twisted minimum of `configs/surface/bent.toml`
//! (one-sided `κ2* = 0.15 cos(u/R0)`) and its mirror twin (from `twist:-2`;
//! `u → −u`, `ψ → −ψ` leaves `cos(u/R0)` and the energy alone), relaxed by
//! the 2-D `relax` job and joined by the band engine on the surface model in
//! its u-averaged L² metric. The climbing image, refined, is a critical point
//! with exactly one negative eigenvalue of the 2-D Hessian (by its inertia),
//! resolved on the finer rule, bent, and its mirror image a saddle of the same
//! energy. The band does not climb straight over: it passes through a
//! strongly bent minimum far below both ends (the snapped shape of
//! tests/surface_actuation.rs exists already at a = 0.15: the bent twisted
//! cells are metastable), and its highest saddle lies between that minimum
//! and the left-handed twin.

mod common;

use pellicle::jobs::surface::{self, SurfaceGuess};
use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::landscape::Landscape;
use pellicle::numerics::metric::Metric;
use pellicle::numerics::neb::{self, precondition::Preconditioning, refine, saddle};
use pellicle::scene::Scene;
use std::path::Path;

/// The mirror image `u → −u`, `ψ → −ψ` of the state `x`: function `i` of the
/// periodic basis, on `[i h, (i + p + 1) h]`, becomes the one on `[−(i + p +
/// 1) h, −i h]`, index `−(i + p + 1) mod n_u`.
fn mirrored(surface: &SurfaceModel, x: &[f64]) -> Vec<f64> {
    let (n_u, p) = (surface.n_u(), surface.landscape.u.knots.degree());
    let c = surface.coefficients(x);
    let m: [Vec<f64>; 3] = std::array::from_fn(|f| {
        let sign = if f == 1 { -1.0 } else { 1.0 };
        let mut out = vec![0.0; c[f].len()];
        for (jv, ring) in c[f].chunks(n_u).enumerate() {
            for (i, value) in ring.iter().enumerate() {
                let j = (2 * n_u - i - p - 1) % n_u;
                out[jv * n_u + j] = sign * value;
            }
        }
        out
    });
    surface.free_of(&m)
}

fn distance(metric: &dyn Metric, a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(p, q)| p - q).collect();
    metric.norm(&d)
}

/// The two bent twisted minima are mirror twins (distinct, the same energy
/// to 1e-12, each the other's mirror to 1e-8 of their distance); the band
/// of 9 movable images between them converges (Newton band, climbing image;
/// 67 iterations, about a minute on the shared 2-core VM) and its highest
/// image, refined, is a first-order saddle of the 2-D Hessian (measured: λ =
/// −3.77, then 1.79) with the gradient at 1e-8, bent (not axisymmetric),
/// agreeing with the finer rule to 1e-6 (measured 1.8e-8), 0.129 above the
/// minima; its mirror image is a critical point of the same energy (1e-12).
/// The band's lowest image relaxes to a certified minimum (no negative
/// eigenvalue) 0.56 below the ends (E = 4.2274), its wall within 0.5 R0 of
/// the axis (measured 0.30), resolved to 1e-3 (measured 2.7e-5).
#[test]
fn a_band_between_bent_mirror_twins_converges_to_a_first_order_saddle() {
    let scene =
        Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/surface/bent.toml"))
            .unwrap();
    let t = std::time::Instant::now();
    let right = surface::relax(
        &scene,
        &SurfaceGuess::Axisymmetric(pellicle::jobs::guess::Guess::Twist(2.0)),
    )
    .unwrap();
    let left = surface::relax(
        &scene,
        &SurfaceGuess::Axisymmetric(pellicle::jobs::guess::Guess::Twist(-2.0)),
    )
    .unwrap();
    assert!(right.is_minimum() && left.is_minimum());
    let model = &right.surface;
    let metric = model.metric().unwrap();
    let (a, b) = (&right.relaxation.x, &left.relaxation.x);
    let apart = distance(&metric, a, b);
    let (ea, eb) = (right.relaxation.energy, left.relaxation.energy);
    println!(
        "minima: E = {ea:.12}, {eb:.12}, apart {apart:.4e} ({:.2} s)",
        t.elapsed().as_secs_f64()
    );
    assert!(apart > 0.1);
    assert!((ea - eb).abs() <= 1e-12 * ea);
    assert!(distance(&metric, &mirrored(model, a), b) <= 1e-8 * apart);
    let t = std::time::Instant::now();
    let start = neb::interpolate(a, b, 9);
    let settings = scene.neb.settings;
    let band = neb::run(
        model,
        &metric,
        Preconditioning::None,
        start,
        &settings,
        &mut pellicle::numerics::Silent,
    )
    .unwrap();
    println!(
        "band: {} in {} iterations, {:.2} s; energies {:?}",
        band.reason,
        band.iterations,
        t.elapsed().as_secs_f64(),
        band.energies
            .iter()
            .map(|e| format!("{e:.6}"))
            .collect::<Vec<_>>()
    );
    assert!(band.converged, "{}", band.reason);
    let c = band.climbing.unwrap_or_else(|| {
        (1..band.images.len() - 1)
            .max_by(|&i, &j| band.energies[i].total_cmp(&band.energies[j]))
            .unwrap()
    });
    let tangent: Vec<f64> = band.images[c + 1]
        .iter()
        .zip(&band.images[c - 1])
        .map(|(p, q)| p - q)
        .collect();
    let r = refine::refine(
        model,
        &metric,
        &band.images[c],
        &tangent,
        1e-8,
        settings.max_step,
        50,
    )
    .unwrap();
    assert!(r.stop.succeeded(), "{:?}", r.stop);
    let s = saddle::analyse(model, &metric, &r.x, c).unwrap();
    let (e, g) = model.gradient(&r.x).unwrap();
    let gnorm = metric.dual_norm(&g);
    let asymmetric = distance(&metric, &mirrored(model, &r.x), &r.x);
    let bent = distance(
        &metric,
        &r.x,
        &model.embed(&model.mean_over_u(&r.x)).unwrap(),
    );
    let check = model.rule_check(&r.x, &scene).unwrap();
    println!(
        "saddle: image {c}, E = {e:.12} (barrier {:.6e}), |g| = {gnorm:.2e}, {} negative eigenvalues, lowest {:?}; mirror distance {asymmetric:.2e}, bend {bent:.4e}, finer rule {:.2e}",
        e - ea,
        s.negative,
        &s.eigenvalues[..3],
        check.relative_difference
    );
    assert_eq!(s.negative, 1, "not first order: {:?}", s.eigenvalues);
    assert!(s.is_first_order());
    assert!(gnorm <= 1e-8);
    assert!(e > ea + 1e-3);
    assert!(bent > 1e-3);
    assert!(check.relative_difference <= 1e-6, "{check:?}");
    // the mirror image of the saddle is a saddle of the same energy
    let twin = mirrored(model, &r.x);
    let (et, gt) = model.gradient(&twin).unwrap();
    println!(
        "mirrored saddle: E = {et:.12}, |g| = {:.2e}, {asymmetric:.3e} from the saddle",
        metric.dual_norm(&gt)
    );
    assert!((et - e).abs() <= 1e-12 * e && metric.dual_norm(&gt) <= 1e-8);
    // the lowest image relaxes to a minimum below both ends
    let low = (1..band.images.len() - 1)
        .min_by(|&i, &j| band.energies[i].total_cmp(&band.energies[j]))
        .unwrap();
    let rel = pellicle::numerics::minimize::relax(
        model,
        &model.norms().unwrap(),
        band.images[low].clone(),
        &scene.solver,
        None::<pellicle::numerics::Silent>,
    )
    .unwrap();
    let (_, _, h) = model.hessian(&rel.x).unwrap();
    let negative = h.count_below(&model.l2_metric(), 0.0);
    let check = model.rule_check(&rel.x, &scene).unwrap();
    println!(
        "lowest image {low} relaxed: E = {:.12}, minimum {}, {negative:?} negative, min r {:.4}, bend {:.4e}, finer rule {:.2e}",
        rel.energy,
        rel.is_minimum(),
        model.min_radius(&rel.x).unwrap(),
        distance(&metric, &rel.x, &model.embed(&model.mean_over_u(&rel.x)).unwrap()),
        check.relative_difference
    );
    assert!(rel.is_minimum() && negative == Some(0));
    assert!(rel.energy < ea - 0.1);
    assert!(model.min_radius(&rel.x).unwrap() < 0.5 * scene.r0);
    assert!(check.relative_difference <= 1e-3, "{check:?}");
}
