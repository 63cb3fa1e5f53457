//! An energy, gradient or Hessian evaluation of a pellicle landscape allocates
//! nothing on the heap once its thread has evaluated once (issue 13): counted by
//! a global allocator that counts the allocations of the thread under test.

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

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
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
