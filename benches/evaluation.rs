//! Cost of one energy-and-gradient evaluation of the default scene, and of one
//! whole default NEB run (endpoints and band). `cargo bench`.

use criterion::{criterion_group, criterion_main, Criterion};
use pellicle::guess::Guess;
use pellicle::model::Model;
use pellicle::scene::Scene;
use pellicle::transition;
use std::time::Duration;

fn default_scene() -> Scene {
    Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml").as_ref()).unwrap()
}

use pellicle::progress::Silent as Quiet;

fn evaluations(c: &mut Criterion) {
    let scene = default_scene();
    let model = Model::new(&scene);
    let x = pellicle::guess::start(&scene, &model, &Guess::Twist(2.0)).unwrap();
    let land = model.landscape();
    c.bench_function("default scene: energy", |b| {
        b.iter(|| land.energy(std::hint::black_box(&x)))
    });
    c.bench_function("default scene: energy and gradient", |b| {
        b.iter(|| land.gradient(std::hint::black_box(&x)))
    });
    c.bench_function("default scene: energy, gradient and Hessian", |b| {
        b.iter(|| land.hessian(std::hint::black_box(&x)))
    });
}

fn whole_neb(c: &mut Criterion) {
    let scene = default_scene();
    let mut g = c.benchmark_group("default NEB");
    g.sample_size(10).measurement_time(Duration::from_secs(40));
    g.bench_function("endpoints and band", |b| {
        b.iter(|| {
            let model = Model::new(&scene);
            let a =
                transition::endpoint(&scene, &model, &Guess::Twist(2.0), None::<Quiet>).unwrap();
            let z =
                transition::endpoint(&scene, &model, &Guess::Twist(-2.0), None::<Quiet>).unwrap();
            let t = transition::run(&scene, &model, &a, &z, None, &mut pellicle::neb::NoObserver)
                .unwrap();
            assert!(t.band.converged);
            t.saddle.energy
        })
    });
    g.finish();
}

criterion_group!(benches, evaluations, whole_neb);
criterion_main!(benches);
