//! The surface model's cost (issue 40, item 6), printed, not asserted
//! (`cargo test --release --test surface_scale -- --nocapture`): energy,
//! gradient and Hessian per Gauss point beside the axisymmetric model's, the
//! banded factorization of the Hessian, and a relax at `n_u = 16`, `n_v =
//! 32` (about 1 500 unknowns).

mod common;

use pellicle::jobs::guess::Guess;
use pellicle::model::surface::SurfaceModel;
use pellicle::model::Model;
use pellicle::numerics::landscape::Landscape;
use pellicle::numerics::minimize;
use pellicle::scene::Scene;
use std::time::Instant;

/// The median of `reps` timings of `f`, in seconds.
fn time(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

/// The default scene at `n = 32` with `n_u = 16`.
fn scene() -> Scene {
    let text = common::config("default")
        .source
        .replace("n = 16", "n = 32")
        .replace("[discretization]", "[discretization]\nn_u = 16");
    Scene::from_toml(&text, "default-16x32", "test").unwrap()
}

#[test]
fn cost_per_gauss_point_and_relax_time() {
    let scene = scene();
    let surface = SurfaceModel::new(&scene).unwrap();
    let axis = Model::new(&scene);
    let x = common::start(&scene, &axis, &Guess::Twist(2.0));
    let y = surface.embed(&x).unwrap();
    let (points2, points1) = (
        surface.landscape.points() as f64,
        (scene.discretization.n - 3) as f64 * 4.0,
    );
    println!(
        "surface: {} unknowns, half-bandwidth {}, {} Gauss points",
        surface.dim(),
        surface.landscape.bandwidth(),
        points2
    );
    let mut rows = vec![];
    for (name, land, points, reps) in [
        ("axisymmetric", axis.landscape(), points1, 200),
        ("surface", &surface as &dyn Landscape, points2, 5),
    ] {
        let z = if name == "surface" { &y } else { &x };
        let e = time(reps, || {
            land.energy(z).unwrap();
        });
        let g = time(reps, || {
            land.gradient(z).unwrap();
        });
        let h = time(reps, || {
            land.hessian(z).unwrap();
        });
        rows.push(format!(
            "{name:13} per Gauss point: energy {:.2} µs, gradient {:.2} µs, Hessian {:.2} µs",
            e / points * 1e6,
            g / points * 1e6,
            h / points * 1e6
        ));
    }
    for r in rows {
        println!("{r}");
    }
    // the general density's own Hessian by its jet at the same points: the
    // rest of the surface Hessian's cost is the chain rule and the assembly
    let jets = surface.landscape.jets(&y);
    let d = &surface.landscape.density;
    let jet_hessians = time(5, || {
        for (k, j) in jets.iter().enumerate() {
            std::hint::black_box(pellicle::physics::surface::density_hessian(
                j,
                d.r0,
                &d.moduli,
                &d.spontaneous[k],
            ));
        }
    });
    println!(
        "of which the jet Hessian (physics::surface::density_hessian): {:.2} µs per Gauss point",
        jet_hessians / points2 * 1e6
    );
    let (_, _, h) = surface.hessian(&y).unwrap();
    let mut shifted = h.clone();
    shifted.add_diagonal(1e3);
    let chol = time(5, || {
        shifted.cholesky().unwrap();
    });
    println!(
        "banded Cholesky of the surface Hessian (n = {}, kd = {}): {:.1} ms",
        h.n(),
        h.kd(),
        chol * 1e3
    );
    let norms = surface.norms().unwrap();
    let m = surface.l2_metric();
    let count = time(5, || {
        h.count_below(&m, 0.0).unwrap();
    });
    let lu = time(3, || {
        h.lu().unwrap();
    });
    println!(
        "an inertia count (LDLT of H − θM): {:.1} ms; a banded LU: {:.1} ms",
        count * 1e3,
        lu * 1e3
    );
    let spectrum = time(3, || {
        minimize::hessian_spectrum(&h, &norms).unwrap();
    });
    println!(
        "the certificate's spectrum (slicing): {:.0} ms",
        spectrum * 1e3
    );
    let start = Instant::now();
    let rel = minimize::relax(
        &surface,
        &norms,
        y.clone(),
        &scene.solver,
        None::<common::Quiet>,
    )
    .unwrap();
    println!(
        "relax from the embedded twist:2 guess: {:.2} s, {} iterations, {} evaluations, E = {:.10}, {}, minimum {}",
        start.elapsed().as_secs_f64(),
        rel.iterations,
        rel.evaluations,
        rel.energy,
        rel.status,
        rel.is_minimum()
    );
}

/// A harder relax at the same size: `thesis/fig4.1-b-1-1-100` at n = 32,
/// n_u = 16 from its compressed state plus 0.05 of its unstable mode 1 to
/// its buckled minimum (printed).
#[test]
fn relax_time_of_the_buckling() {
    let text = common::config("thesis/fig4.1-b-1-1-100")
        .source
        .replace("n = 16", "n = 32");
    let base = Scene::from_toml(&text, "buckled", "test").unwrap();
    let (_, axial) = common::relax(&base, Guess::Compressed);
    let scene = Scene::from_toml(
        &text.replace("[discretization]", "[discretization]\nn_u = 16"),
        "buckled",
        "test",
    )
    .unwrap();
    let surface = SurfaceModel::new(&scene).unwrap();
    let start = surface.mode_guess(&axial.x, 1, 0.05).unwrap();
    let norms = surface.norms().unwrap();
    let t = Instant::now();
    let rel = minimize::relax(
        &surface,
        &norms,
        start,
        &scene.solver,
        None::<common::Quiet>,
    )
    .unwrap();
    println!(
        "relax of the buckling ({} unknowns): {:.2} s, {} iterations, E = {:.10}, minimum {}",
        surface.dim(),
        t.elapsed().as_secs_f64(),
        rel.iterations,
        rel.energy,
        rel.is_minimum()
    );
}
