//! Cost of one energy, gradient and Hessian evaluation of the default scene (per
//! Gauss point) and of the surface model beside the axisymmetric one, of one iteration of the Newton band, of one image's Newton-band
//! matrix `|H| + cM` (banded against the dense
//! eigendecomposition it replaced) as the mesh is refined, and of the whole NEB job
//! (endpoints, band, saddle refinement) of the default scene and of a stiff one
//! (`T = 1e4`), and of writing the default band's path file. `cargo bench`.

use criterion::{criterion_group, criterion_main, Criterion};
use pellicle::jobs::guess::Guess;
use pellicle::jobs::transition;
use pellicle::model::Model;
use pellicle::scene::Scene;
use std::time::Duration;

fn config(name: &str) -> Scene {
    Scene::load(format!("{}/configs/{name}.toml", env!("CARGO_MANIFEST_DIR")).as_ref()).unwrap()
}

use pellicle::numerics::Silent as Quiet;

/// The two endpoint guesses the scene's `[neb]` table names.
fn neb_guesses(scene: &Scene) -> (Guess, Guess) {
    let guess = |g: &Option<String>| g.as_ref().unwrap().parse::<Guess>().unwrap();
    (guess(&scene.neb.from), guess(&scene.neb.to))
}

/// The scene's two endpoints, relaxed from [`neb_guesses`] at the same time,
/// as `pellicle neb` relaxes them.
fn relaxed_endpoints(scene: &Scene, model: &Model) -> (transition::Endpoint, transition::Endpoint) {
    let (from, to) = neb_guesses(scene);
    let (a, z, _) = transition::endpoints(
        scene,
        model,
        transition::EndpointSource::Guesses(from, to),
        |_| None::<Quiet>,
    )
    .unwrap();
    (a, z)
}

/// One energy; energy and gradient; energy, gradient and Hessian, of the
/// default scene at n = 16 and 256 (criterion's throughput is per Gauss point),
/// in the standard and (n = 16) the projected stretching form.
fn evaluations(c: &mut Criterion) {
    use pellicle::numerics::banded::SymBanded;
    use pellicle::scene::Stretching;
    let mut g = c.benchmark_group("evaluation");
    for (n, stretching, label) in [
        (16, Stretching::Standard, "n = 16"),
        (256, Stretching::Standard, "n = 256"),
        (16, Stretching::Projected, "n = 16, projected"),
    ] {
        let (mut scene, _, _, x) = default_at(n);
        scene.discretization.stretching = stretching;
        let model = Model::new(&scene);
        let land = model.landscape();
        let points = match &model {
            Model::Full(m) => m.basis.points(),
            Model::Reduced(m) => m.basis.points(),
        };
        let kd = match &model {
            Model::Full(m) => m.bandwidth(),
            Model::Reduced(m) => m.bandwidth(),
        };
        g.throughput(criterion::Throughput::Elements(points as u64));
        let (mut grad, mut hess) = (vec![0.0; land.dim()], SymBanded::zeros(land.dim(), kd));
        g.bench_function(format!("energy, {label}"), |b| {
            b.iter(|| land.energy(std::hint::black_box(&x)))
        });
        g.bench_function(format!("energy and gradient, {label}"), |b| {
            b.iter(|| land.gradient_into(std::hint::black_box(&x), &mut grad))
        });
        g.bench_function(format!("energy, gradient and Hessian, {label}"), |b| {
            b.iter(|| land.hessian_into(std::hint::black_box(&x), &mut grad, &mut hess))
        });
    }
    g.finish();
}

/// One energy; energy and gradient; energy, gradient and banded Hessian of
/// the surface model (shapes without axial symmetry) at the bent twisted
/// minimum of configs/surface/bent.toml (n = 16, n_u = 16) and at n = 32,
/// beside the axisymmetric model of the same scene at its `u`-average
/// (criterion's throughput is per Gauss point: `n q · n_u q_u` of the
/// surface, `n q` of the axisymmetric model).
fn surface_evaluations(c: &mut Criterion) {
    use pellicle::jobs::surface::{self, SurfaceGuess};
    use pellicle::numerics::banded::SymBanded;
    use pellicle::numerics::landscape::Landscape;
    let mut g = c.benchmark_group("surface evaluation");
    for n in [16, 32] {
        let mut scene = config("surface/bent");
        scene.discretization.n = n;
        let r = surface::relax(&scene, &SurfaceGuess::Axisymmetric(Guess::Twist(2.0))).unwrap();
        let (model, x) = (&r.surface, &r.relaxation.x);
        g.throughput(criterion::Throughput::Elements(
            model.landscape.points() as u64
        ));
        let (mut grad, mut hess) = (
            vec![0.0; model.dim()],
            SymBanded::zeros(model.dim(), model.landscape.bandwidth()),
        );
        let label = format!("surface, n = {n}, n_u = 16");
        g.bench_function(format!("energy, {label}"), |b| {
            b.iter(|| model.energy(std::hint::black_box(x)))
        });
        g.bench_function(format!("energy and gradient, {label}"), |b| {
            b.iter(|| model.gradient_into(std::hint::black_box(x), &mut grad))
        });
        g.bench_function(format!("energy, gradient and Hessian, {label}"), |b| {
            b.iter(|| model.hessian_into(std::hint::black_box(x), &mut grad, &mut hess))
        });
        let axis = &model.axisymmetric;
        let mean = model.mean_over_u(x);
        let (points, kd) = match axis {
            Model::Full(m) => (m.basis.points(), m.bandwidth()),
            Model::Reduced(m) => (m.basis.points(), m.bandwidth()),
        };
        g.throughput(criterion::Throughput::Elements(points as u64));
        let land = axis.landscape();
        let (mut grad, mut hess) = (vec![0.0; land.dim()], SymBanded::zeros(land.dim(), kd));
        let label = format!("axisymmetric, n = {n}");
        g.bench_function(format!("energy, {label}"), |b| {
            b.iter(|| land.energy(std::hint::black_box(&mean)))
        });
        g.bench_function(format!("energy and gradient, {label}"), |b| {
            b.iter(|| land.gradient_into(std::hint::black_box(&mean), &mut grad))
        });
        g.bench_function(format!("energy, gradient and Hessian, {label}"), |b| {
            b.iter(|| land.hessian_into(std::hint::black_box(&mean), &mut grad, &mut hess))
        });
    }
    g.finish();
}

/// One iteration of the Newton band of 15 movable images between the default
/// scene's two relaxed minima (from the straight band, as `neb.grow = false`
/// starts), at n = 16 and 256: each image's Hessian and banded `|H| + cM`, the
/// model steps and the trust tests.
fn band_iteration(c: &mut Criterion) {
    use pellicle::numerics::neb;
    let mut g = c.benchmark_group("band iteration");
    g.sample_size(10);
    for n in [16, 256] {
        let (mut scene, model, _, _) = default_at(n);
        let (a, z) = relaxed_endpoints(&scene, &model);
        let metric = transition::metric(&scene, &model).unwrap();
        let start = neb::interpolate(&a.relaxation.x, &z.relaxation.x, scene.neb.images);
        scene.neb.settings.max_iter = 1;
        g.bench_function(format!("n = {n}"), |b| {
            b.iter(|| {
                neb::run(
                    model.landscape(),
                    metric.as_ref(),
                    neb::precondition::Preconditioning::None,
                    start.clone(),
                    &scene.neb.settings,
                    &mut pellicle::numerics::Silent,
                )
                .unwrap()
                .iterations
            })
        });
    }
    g.finish();
}

/// One image's matrix `P = |H| + cM` of the Newton band, at an untwisted
/// compressed shape of the default scene (an indefinite Hessian) for n = 16, 64,
/// 256: the banded [`SaddleFree`] (spectrum slicing, `O(dim kd²)` per
/// factorization) against the dense generalized eigendecomposition (`O(dim³)`)
/// that the band used before.
fn image_matrix(c: &mut Criterion) {
    use pellicle::numerics::metric::{BandedMetric, Metric};
    use pellicle::numerics::neb::saddle_free::SaddleFree;
    let mut g = c.benchmark_group("image matrix |H| + cM");
    g.sample_size(20);
    for n in [16, 64, 256] {
        let mut scene = config("default");
        scene.discretization.n = n;
        let model = Model::new(&scene);
        let x = pellicle::jobs::guess::start(&scene, &model, &Guess::Twist(0.5)).unwrap();
        let h = model.landscape().hessian(&x).unwrap().2;
        let m = BandedMetric::new(model.l2_metric(scene.r0))
            .unwrap()
            .banded(h.n());
        g.bench_function(format!("banded, n = {n}"), |b| {
            b.iter(|| SaddleFree::new(std::hint::black_box(&h), &m, 10.0).unwrap())
        });
        // the metric's factor once per band, as the dense band had it
        let md = m.to_dense();
        let linv = md.clone().cholesky().unwrap().l().try_inverse().unwrap();
        g.bench_function(format!("dense eigendecomposition, n = {n}"), |b| {
            b.iter(|| {
                let a = &linv * std::hint::black_box(&h).to_dense() * linv.transpose();
                let eig = ((&a + a.transpose()) * 0.5).symmetric_eigen();
                let v = linv.transpose() * eig.eigenvectors;
                (&md * &v, v, eig.eigenvalues)
            })
        });
    }
    g.finish();
}

/// The default scene at `n`, its model, the endpoint finder's norms and the
/// `twist:2` guess.
fn default_at(n: usize) -> (Scene, Model, pellicle::numerics::minimize::Norms, Vec<f64>) {
    let mut scene = config("default");
    scene.discretization.n = n;
    let model = Model::new(&scene);
    let x0 = pellicle::jobs::guess::start(&scene, &model, &Guess::Twist(2.0)).unwrap();
    let norms = pellicle::jobs::norms::solver_norms(&scene, &model).unwrap();
    (scene, model, norms, x0)
}

/// Relaxes `x0` with the scene's solver settings.
fn relaxed(
    scene: &Scene,
    model: &Model,
    norms: &pellicle::numerics::minimize::Norms,
    x0: Vec<f64>,
) -> Vec<f64> {
    pellicle::numerics::minimize::relax(model.landscape(), norms, x0, &scene.solver, None::<Quiet>)
        .unwrap()
        .x
}

/// The minimum certificate of `relax` alone (the smallest eigenvalues in the L²
/// and H² norms and the largest in H², from banded inertia counts and inverse
/// iteration) at the relaxed right-handed twist of the default scene.
fn certificate(c: &mut Criterion) {
    let mut g = c.benchmark_group("minimum certificate");
    g.sample_size(10);
    for n in [256, 1024, 4096] {
        let (scene, model, norms, x0) = default_at(n);
        let x = relaxed(&scene, &model, &norms, x0);
        let (_, _, h) = model.landscape().hessian(&x).unwrap();
        g.bench_function(format!("n = {n}"), |b| {
            b.iter(|| {
                pellicle::numerics::minimize::hessian_spectrum(std::hint::black_box(&h), &norms)
                    .unwrap()
            })
        });
    }
    g.finish();
}

/// The check against the non-axisymmetric modes 1 ..= 4 (`stability.modes`'s
/// default) at the relaxed right-handed twist of the default scene, n = 16
/// and 48: the mode blocks' assembly, inertia and lowest eigenpairs, on the
/// threads the machine has; and one mode's parts alone.
fn stability_check(c: &mut Criterion) {
    let mut g = c.benchmark_group("stability check");
    for n in [16, 48] {
        let (scene, model, norms, x0) = default_at(n);
        let x = relaxed(&scene, &model, &norms, x0);
        g.bench_function(format!("modes 1..=4, n = {n}"), |b| {
            b.iter(|| {
                pellicle::jobs::stability::check(&scene, &model, std::hint::black_box(&x)).unwrap()
            })
        });
        let blocks = pellicle::model::modes::ModeBlocks::new(&model, &x).unwrap();
        g.bench_function(format!("the general density's Hessians, n = {n}"), |b| {
            b.iter(|| {
                pellicle::model::modes::ModeBlocks::new(&model, std::hint::black_box(&x)).unwrap()
            })
        });
        g.bench_function(format!("mode 1's block, n = {n}"), |b| {
            b.iter(|| blocks.block(1))
        });
        let block = blocks.block(1);
        g.bench_function(format!("mode 1's inertia, n = {n}"), |b| {
            b.iter(|| block.negative().unwrap())
        });
        g.bench_function(format!("mode 1's lowest 4 eigenpairs, n = {n}"), |b| {
            b.iter(|| block.lowest(4).unwrap())
        });
        g.bench_function(format!("mode 1's lowest 2 eigenpairs, n = {n}"), |b| {
            b.iter(|| block.lowest(2).unwrap())
        });
    }
    g.finish();
}

/// `relax` of the default scene from `twist:2` (the endpoint finder and its
/// certificate), n = 256, 1024 and 4096.
fn relax(c: &mut Criterion) {
    let mut g = c.benchmark_group("relax");
    g.sample_size(10);
    for n in [256, 1024, 4096] {
        let (scene, model, norms, x0) = default_at(n);
        g.bench_function(format!("n = {n}"), |b| {
            b.iter(|| relaxed(&scene, &model, &norms, x0.clone()))
        });
    }
    g.finish();
}

/// `pellicle relax`'s finder on the default scene from `twist:2`: nested
/// iteration (relaxed on 16 spans, then carried to twice the spans and relaxed
/// again, up to n) with the certificate of every level, n = 256, 1024 and 4096.
fn relax_nested(c: &mut Criterion) {
    let mut g = c.benchmark_group("relax, nested");
    g.sample_size(10);
    for n in [256, 1024, 4096] {
        let (scene, model, _, x0) = default_at(n);
        g.bench_function(format!("n = {n}"), |b| {
            b.iter(|| {
                pellicle::jobs::nested::relax(&scene, &model, x0.clone(), None::<Quiet>)
                    .unwrap()
                    .relaxation
                    .energy
            })
        });
    }
    g.finish();
}

/// The discretization error estimate of `relax` alone (the minimum carried over
/// to the bisected knots and relaxed there, with its certificate), at the
/// relaxed right-handed twist of the default scene, n = 256 and 1024.
fn estimate(c: &mut Criterion) {
    let mut g = c.benchmark_group("error estimate");
    g.sample_size(10);
    for n in [256, 1024] {
        let (scene, model, norms, x0) = default_at(n);
        let rel = pellicle::numerics::minimize::relax(
            model.landscape(),
            &norms,
            x0,
            &scene.solver,
            None::<Quiet>,
        )
        .unwrap();
        g.bench_function(format!("n = {n}"), |b| {
            b.iter(|| {
                pellicle::jobs::adapt::estimate(&scene, &model, std::hint::black_box(&rel))
                    .unwrap()
                    .relative
            })
        });
    }
    g.finish();
}

/// The whole `neb` job of a scene (the default one also at n = 256): both
/// endpoints from the guesses it names, relaxed at the same time, the band and
/// the saddle refinement.
fn whole_neb(c: &mut Criterion) {
    let mut g = c.benchmark_group("NEB job");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let scenes = [
        ("default", config("default")),
        ("default, n = 256", default_at(256).0),
        ("stress/stiff-t1e4", config("stress/stiff-t1e4")),
    ];
    for (name, scene) in scenes {
        let (from, to) = neb_guesses(&scene);
        g.bench_function(name, |b| {
            b.iter(|| {
                let model = Model::new(&scene);
                // the two endpoints at the same time, as `pellicle neb` relaxes them
                let (a, z, _) = transition::endpoints(
                    &scene,
                    &model,
                    transition::EndpointSource::Guesses(from.clone(), to.clone()),
                    |_| None::<Quiet>,
                )
                .unwrap();
                let t = transition::run(
                    &scene,
                    &model,
                    &a,
                    &z,
                    None,
                    &mut pellicle::numerics::Silent,
                )
                .unwrap();
                assert!(t.band.converged);
                t.saddle.energy
            })
        });
    }
    g.finish();
}

/// Writing the path file of the default scene's band (n = 16 and 256; the
/// scene's 201 × 65 surface samples per image): the samples, every HDF5 object
/// with its attributes and dimension scales, the sync to disk and the rename,
/// into the system's temporary folder.
fn path_file(c: &mut Criterion) {
    let mut g = c.benchmark_group("path file");
    g.sample_size(20);
    let dir = std::env::temp_dir().join(format!("pellicle-bench-{}", std::process::id()));
    for n in [16, 256] {
        let (scene, model, _, _) = default_at(n);
        let (a, z) = relaxed_endpoints(&scene, &model);
        let chain = pellicle::jobs::chain::run(
            &scene,
            &model,
            &a,
            &z,
            None,
            &mut pellicle::numerics::Silent,
        )
        .unwrap();
        let out = dir.join(format!("n{n}.h5"));
        g.bench_function(format!("n = {n}"), |b| {
            b.iter(|| {
                pellicle::files::pathfile::write_path(
                    &out,
                    &scene,
                    &model,
                    &chain,
                    (Vec::new, || None),
                )
                .unwrap()
            })
        });
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(
    benches,
    path_file,
    evaluations,
    surface_evaluations,
    band_iteration,
    image_matrix,
    certificate,
    stability_check,
    relax,
    relax_nested,
    estimate,
    whole_neb
);
criterion_main!(benches);
