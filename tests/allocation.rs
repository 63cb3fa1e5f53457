//! An energy, gradient or Hessian evaluation of a pellicle landscape allocates
//! nothing on the heap once its thread has evaluated once, and neither does an
//! iteration of a band after its first, Newton or force-following (issue 13):
//! counted by a global allocator that counts the allocations of the threads
//! under test.

mod common;

use pellicle::jobs::guess::Guess;
use pellicle::model::full::FullModel;
use pellicle::model::Model;
use pellicle::numerics::banded::SymBanded;
use pellicle::numerics::landscape::Landscape;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The system allocator, counting the allocations made while the allocating
/// thread has [`COUNTING`] set.
struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

/// The allocations of the threads of [`band_pool`], whenever they allocate.
static POOL_ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    /// Set on the threads of [`band_pool`].
    static IN_BAND_POOL: Cell<bool> = const { Cell::new(false) };
}

/// Counts one allocation where this thread is counted.
fn count() {
    if COUNTING.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
    if IN_BAND_POOL.with(Cell::get) {
        POOL_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The number of allocations `f` makes on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

/// Evaluates `land` at `x` three ways, twice; returns the second round's
/// allocations.
fn second_round(land: &dyn Landscape, bandwidth: usize, x: &[f64]) -> usize {
    let mut grad = vec![0.0; land.dim()];
    let mut hess = SymBanded::zeros(land.dim(), bandwidth);
    let mut round = || {
        let e = land.energy(x).expect("an admissible shape");
        let eg = land
            .gradient_into(x, &mut grad)
            .expect("an admissible shape");
        let eh = land
            .hessian_into(x, &mut grad, &mut hess)
            .expect("an admissible shape");
        assert_eq!(e, eg);
        assert_eq!(e, eh);
    };
    round();
    allocations(round)
}

#[test]
fn evaluations_allocate_nothing_after_the_first() {
    // the full model at the degrees the assembly is instantiated for and at one
    // it is not (p + 1 = 4, 6, 10), and the reduced model
    for (name, p) in [
        ("default", 3),
        ("default", 5),
        ("default", 9),
        ("reduced-switch", 3),
    ] {
        let text = common::config(name)
            .source
            .replace("p = 3", &format!("p = {p}"))
            .replace("q = 4", &format!("q = {}", p + 1));
        let scene = pellicle::scene::Scene::from_toml(&text, name, "x.toml").unwrap();
        assert_eq!(scene.discretization.p, p, "{name}");
        let model = Model::new(&scene);
        let x = pellicle::jobs::guess::start(&scene, &model, &Guess::Twist(0.5)).unwrap();
        let count = match &model {
            Model::Full(m) => second_round(m, m.bandwidth(), &x),
            Model::Reduced(m) => second_round(m, m.bandwidth(), &x),
        };
        assert_eq!(count, 0, "{name}, p = {p}: {count} allocations");
    }
}

/// The allocating forms agree with the `_into` forms to the bit.
#[test]
fn the_allocating_forms_are_the_into_forms() {
    let scene = common::config("default");
    let model = Model::new(&scene);
    let x = pellicle::jobs::guess::start(&scene, &model, &Guess::Twist(2.0)).unwrap();
    let land = model.landscape();
    let (e, g, h) = land.hessian(&x).unwrap();
    let (eg, gg) = land.gradient(&x).unwrap();
    assert_eq!((e, &g), (eg, &gg));
    let mut g2 = vec![1.0; g.len()];
    let mut h2 = SymBanded::zeros(h.n(), h.kd());
    h2.add(0, 0, 5.0);
    assert_eq!(land.hessian_into(&x, &mut g2, &mut h2), Some(e));
    assert_eq!(g, g2);
    assert_eq!(h.to_dense(), h2.to_dense());
}

/// A landscape, a point and the gradient and Hessian arrays for it.
type Mesh = (FullModel, Vec<f64>, (Vec<f64>, SymBanded));

/// A thread that goes back and forth between two landscapes of different sizes
/// (as the barrier's estimate does between a mesh and its bisection) allocates
/// nothing once it has evaluated each.
#[test]
fn alternating_between_meshes_allocates_nothing_after_the_first_of_each() {
    let mut lands: Vec<Mesh> = [16, 32]
        .into_iter()
        .map(|n| {
            let text = common::config("default")
                .source
                .replace("n = 16", &format!("n = {n}"));
            let scene = pellicle::scene::Scene::from_toml(&text, "default", "x.toml").unwrap();
            assert_eq!(scene.discretization.n, n);
            let model = Model::new(&scene);
            let x = pellicle::jobs::guess::start(&scene, &model, &Guess::Twist(0.5)).unwrap();
            let Model::Full(m) = model else {
                panic!("the default scene is the full model")
            };
            let arrays = (vec![0.0; m.dim()], SymBanded::zeros(m.dim(), m.bandwidth()));
            (m, x, arrays)
        })
        .collect();
    let round = |lands: &mut Vec<Mesh>| {
        for (m, x, (grad, hess)) in lands.iter_mut() {
            m.gradient_into(x, grad).expect("an admissible shape");
            m.hessian_into(x, grad, hess).expect("an admissible shape");
        }
    };
    round(&mut lands);
    let count = allocations(|| {
        round(&mut lands);
        round(&mut lands);
    });
    assert_eq!(count, 0, "{count} allocations");
}

/// Held by the test that has a [`band_pool`]: the pools' threads share one
/// count, so their tests take turns.
static BAND_POOL_IN_USE: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A pool of two threads whose allocations [`POOL_ALLOCATIONS`] counts (the
/// other tests of this file run on other threads), and the turn of its test
/// (held while the guard lives).
fn band_pool() -> (rayon::ThreadPool, std::sync::MutexGuard<'static, ()>) {
    let turn = BAND_POOL_IN_USE
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .start_handler(|_| IN_BAND_POOL.with(|c| c.set(true)))
        .build()
        .unwrap();
    (pool, turn)
}

/// A band observer that notes the pool's allocations between consecutive
/// iterations: `counts[k]` for `k ≥ 1` are those of iteration `k − 1`'s move
/// and iteration `k`'s forces and tests (its own list has room for 1000
/// iterations, so that it does not allocate itself).
struct PerIteration {
    counts: Vec<usize>,
    last: usize,
}

impl Default for PerIteration {
    fn default() -> Self {
        PerIteration {
            counts: Vec::with_capacity(1000),
            last: POOL_ALLOCATIONS.load(Ordering::SeqCst),
        }
    }
}

impl pellicle::numerics::neb::BandObserver for PerIteration {
    fn iteration(&mut self, _: &pellicle::numerics::neb::HistoryRow, _: Option<usize>) {
        let now = POOL_ALLOCATIONS.load(Ordering::SeqCst);
        self.counts.push(now - self.last);
        self.last = now;
    }
}

/// The default scene, its model, its two relaxed minima and its band metric.
fn default_ends() -> (
    pellicle::scene::Scene,
    Model,
    [pellicle::jobs::transition::Endpoint; 2],
    Box<dyn pellicle::numerics::metric::Metric>,
) {
    use pellicle::jobs::transition;
    let scene = common::config("default");
    let model = Model::new(&scene);
    let guess = |g: &Option<String>| g.as_ref().unwrap().parse::<Guess>().unwrap();
    let (a, z, _) = transition::endpoints(
        &scene,
        &model,
        transition::EndpointSource::Guesses(guess(&scene.neb.from), guess(&scene.neb.to)),
        |_| None::<common::Quiet>,
    )
    .unwrap();
    let metric = transition::metric(&scene, &model).unwrap();
    (scene, model, [a, z], metric)
}

/// The default scene's band relaxed by the Newton band on `pool` from the
/// straight band between the minima `ends`, each movable image then moved off
/// it by a smooth perturbation of 2 % of the neighbour distance.
fn perturbed_band(
    pool: &rayon::ThreadPool,
    (scene, model, metric): (
        &pellicle::scene::Scene,
        &Model,
        &dyn pellicle::numerics::metric::Metric,
    ),
    [a, z]: &[pellicle::jobs::transition::Endpoint; 2],
) -> Vec<Vec<f64>> {
    use pellicle::numerics::neb;
    let start = neb::interpolate(&a.relaxation.x, &z.relaxation.x, scene.neb.images);
    let relaxed = pool
        .install(|| {
            neb::run(
                model.landscape(),
                metric,
                neb::precondition::Preconditioning::None,
                start,
                &scene.neb.settings,
                &mut PerIteration::default(),
            )
        })
        .unwrap();
    assert!(relaxed.converged, "{}", relaxed.reason);
    let spacing = neb::distances(metric, &relaxed.images)[0];
    let mut band = relaxed.images;
    let m = band.len();
    for (i, x) in band.iter_mut().enumerate().take(m - 1).skip(1) {
        let bump: Vec<f64> = (0..x.len())
            .map(|j| (0.37 * (i * x.len() + j) as f64).sin())
            .collect();
        let size = metric.norm(&bump);
        x.iter_mut()
            .zip(&bump)
            .for_each(|(a, b)| *a += 0.02 * spacing * b / size);
    }
    band
}

/// A Newton band iteration after the first allocates nothing, with the images
/// moved in parallel on two threads: the default scene's band, relaxed once
/// and then moved off its path by a smooth perturbation (of 2 % of the
/// neighbour distance), relaxes again. Its images keep their numbers of
/// negative modes, the one exception the band's documentation names (a mode
/// more than an image ever had needs a vector).
#[test]
fn newton_band_iterations_allocate_nothing_after_the_first() {
    use pellicle::numerics::neb;
    let (scene, model, ends, metric) = default_ends();
    let settings = &scene.neb.settings;
    assert_eq!(settings.optimizer, neb::optimizer::OptimizerKind::Newton);
    let (pool, _turn) = band_pool();
    let start = perturbed_band(&pool, (&scene, &model, metric.as_ref()), &ends);
    let mut observer = PerIteration::default();
    let again = pool
        .install(|| {
            neb::run(
                model.landscape(),
                metric.as_ref(),
                neb::precondition::Preconditioning::None,
                start,
                settings,
                &mut observer,
            )
        })
        .unwrap();
    assert!(again.converged, "{}", again.reason);
    let counts = &observer.counts;
    assert!(counts.len() >= 4, "too few iterations to tell: {counts:?}");
    assert!(
        counts[2..].iter().all(|&c| c == 0),
        "allocations per iteration: {counts:?}"
    );
}

/// A band iteration of the force-following optimizers (FIRE and L-BFGS, on
/// the forces themselves and with each image's local model, whose Hessians
/// are remade every 10 iterations) allocates nothing after the first, on two
/// threads: the default scene's relaxed band moved off its path as for the
/// Newton band, 60 iterations each (the optimizers reset their memories when
/// a step is shortened or the climber changes). Its images keep at most one
/// negative mode (the straight band's have more than the 4 a thread's
/// slicing reserves room for, the exception the band's documentation names,
/// and which thread meets them first varies from run to run).
#[test]
fn force_following_band_iterations_allocate_nothing_after_the_first() {
    use pellicle::numerics::neb::{self, optimizer::OptimizerKind, precondition::Preconditioning};
    let (scene, model, ends, metric) = default_ends();
    let (pool, _turn) = band_pool();
    let start = perturbed_band(&pool, (&scene, &model, metric.as_ref()), &ends);
    let local = Preconditioning::Local {
        shift: 30.0,
        refresh: 10,
    };
    for (optimizer, preconditioning, name) in [
        (OptimizerKind::Fire, Preconditioning::None, "FIRE"),
        (OptimizerKind::Fire, local, "FIRE, local"),
        (OptimizerKind::Lbfgs, Preconditioning::None, "L-BFGS"),
        (OptimizerKind::Lbfgs, local, "L-BFGS, local"),
    ] {
        let settings = neb::NebSettings {
            optimizer,
            spring: 3.0,
            max_iter: 60,
            ..scene.neb.settings
        };
        let mut observer = PerIteration::default();
        let band = pool
            .install(|| {
                neb::run(
                    model.landscape(),
                    metric.as_ref(),
                    preconditioning,
                    start.clone(),
                    &settings,
                    &mut observer,
                )
            })
            .unwrap();
        let counts = &observer.counts;
        assert!(
            counts.len() >= 40,
            "{name}: {} iterations ({})",
            counts.len(),
            band.reason
        );
        assert!(
            counts[2..].iter().all(|&c| c == 0),
            "{name}: allocations per iteration: {counts:?}"
        );
    }
}
