//! Knots graded toward both ends (`discretization.grading`, issue 11): the same
//! continuum limit as uniform knots at the same order, the stiff end layer
//! resolved with fewer coefficients, and graded knots through the shape files.

mod common;
use common::{relax, Quiet};
use pellicle::jobs::converge::{self, Job};
use pellicle::jobs::guess::Guess;
use pellicle::scene::Scene;

/// The default scene with `n` coefficients, knots graded by `grading`, and
/// `K_rod = K_con = k`, made from its TOML text (which the files store).
fn scene(n: usize, grading: f64, k: f64) -> Scene {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap()
            .replace("n = 16", &format!("n = {n}"))
            .replace("q = 4", &format!("q = 4\ngrading = {grading:?}"))
            .replace("K_rod = 100.0", &format!("K_rod = {k:?}"))
            .replace("K_con = 100.0", &format!("K_con = {k:?}"));
    let s = Scene::from_toml(&text, "default", "configs/default.toml").unwrap();
    assert_eq!((s.discretization.grading, s.moduli.k_rod), (grading, k));
    s
}

#[test]
fn graded_knots_converge_at_order_2_p_minus_1_to_the_uniform_limit() {
    for p in [3usize, 4] {
        let degree = |mut s: Scene| {
            s.discretization.p = p;
            s.discretization.q = p + 1;
            s
        };
        let graded = converge::study(&degree(scene(16, 4.0, 100.0)), Job::Relax, "n").unwrap();
        let uniform = converge::study(&degree(scene(16, 1.0, 100.0)), Job::Relax, "n").unwrap();
        let order = graded.observed_order.expect("an order");
        let theory = 2.0 * (p as f64 - 1.0);
        println!(
            "p = {p}: graded order {order:.3} (theory {theory}), limit {:.12}; uniform limit {:.12}",
            graded.reference, uniform.reference
        );
        assert_eq!(graded.reference_kind, "richardson");
        assert!((order - theory).abs() <= 0.5, "p = {p}: order {order}");
        assert!(
            (graded.reference - uniform.reference).abs() < 1e-9 * uniform.reference,
            "p = {p}: {} vs {}",
            graded.reference,
            uniform.reference
        );
    }
}

/// A band on graded knots is written to a path file, restarts from it (`neb
/// --initial`) to the same saddle, and a uniform scene refuses that file.
#[test]
fn graded_knots_go_through_path_files() {
    let dir = std::env::temp_dir().join(format!("pellicle-graded-path-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap();
    let graded = dir.join("graded.toml");
    std::fs::write(&graded, base.replace("q = 4", "q = 4\ngrading = 2.0")).unwrap();
    let uniform = dir.join("uniform.toml");
    std::fs::write(&uniform, &base).unwrap();
    let neb =
        |scene: &std::path::Path, out: &std::path::Path, initial: Option<&std::path::Path>| {
            let mut c = common::bin();
            c.arg("neb").arg(scene).arg("-o").arg(out);
            if let Some(i) = initial {
                c.arg("--initial").arg(i);
            }
            c.output().unwrap()
        };
    let (first, second) = (dir.join("first.h5"), dir.join("second.h5"));
    let run = neb(&graded, &first, None);
    common::assert_exit(&run, 0);
    let run = neb(&graded, &second, Some(&first));
    common::assert_exit(&run, 0);
    let barrier = |p: &std::path::Path| -> f64 {
        hdf5::File::open(p)
            .unwrap()
            .attr("forward_barrier")
            .unwrap()
            .read_scalar()
            .unwrap()
    };
    let (a, b) = (barrier(&first), barrier(&second));
    assert!((a - b).abs() < 1e-8 * a, "{a} vs {b}");
    let knots: Vec<f64> = hdf5::File::open(&first)
        .unwrap()
        .dataset("spline/knots")
        .unwrap()
        .read_raw()
        .unwrap();
    assert_eq!(
        knots,
        pellicle::discretization::bspline::Knots::graded(16, 3, 4.0, 2.0).knots
    );
    let run = neb(&uniform, &dir.join("third.h5"), Some(&first));
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("discretization"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn graded_knots_resolve_the_end_layer_of_stiff_stretching() {
    // K = 1e4: most of the stretching energy lies near the ends (MODEL.md §4).
    let energy = |n, g| relax(&scene(n, g, 1e4), Guess::Twist(2.0)).1.energy;
    let reference = energy(128, 16.0);
    let uniform_reference = energy(128, 1.0);
    let (uniform, graded) = (energy(16, 1.0), energy(16, 16.0));
    println!(
        "n = 16: uniform {uniform:.9} (error {:.2e}), graded {graded:.9} (error {:.2e}); n = 128: {reference:.9} graded, {uniform_reference:.9} uniform",
        uniform - reference,
        graded - reference
    );
    // the two fine levels agree to their own (uniform) discretization error
    assert!((uniform_reference - reference).abs() < 1e-4);
    // grading by 16 makes the coarse error at least 10 times smaller
    assert!((graded - reference).abs() < 0.1 * (uniform - reference).abs());
}

#[test]
fn graded_knots_are_stored_and_read_back_with_the_shape() {
    let sc = scene(16, 4.0, 100.0);
    let (model, rel) = relax(&sc, Guess::Twist(2.0));
    assert!(rel.is_minimum());
    let dir = std::env::temp_dir().join(format!("pellicle-graded-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("graded.h5");
    let samples = pellicle::model::samples::sample(&sc, &model, &rel.x, 21, 5).unwrap();
    let record = pellicle::files::shapefile::ShapeRecord {
        adapted: None,
        estimate: None,
        constrained: None,
        bracket: None,
        scene: &sc,
        model: &model,
        relaxation: &rel,
        breakdown: model.breakdown(&rel.x).unwrap(),
        samples: &samples,
        guess: "twist:2".into(),
    };
    pellicle::files::shapefile::write_shape(&path, &record).unwrap();
    let file = hdf5::File::open(&path).unwrap();
    let knots: Vec<f64> = file.dataset("spline/knots").unwrap().read_raw().unwrap();
    assert_eq!(knots, model.basis().knots.knots);
    assert_eq!(
        knots,
        pellicle::discretization::bspline::Knots::graded(16, 3, sc.l0, 4.0).knots
    );
    // the saved shape is a guess for the same scene: the minimum at once
    let saved = pellicle::files::shapefile::read_shape_for(&path, &sc).unwrap();
    let x0 = pellicle::jobs::guess::start(&sc, &model, &Guess::File(path.clone())).unwrap();
    let again = pellicle::numerics::minimize::relax(
        model.landscape(),
        &pellicle::jobs::transition::solver_norms(&sc, &model).unwrap(),
        x0,
        &sc.solver,
        None::<Quiet>,
    )
    .unwrap();
    assert_eq!(again.iterations, 0);
    assert!((again.energy - saved.energy).abs() <= 1e-14 * saved.energy);
    // and refused by the uniform scene, naming the discretization
    let err =
        pellicle::files::shapefile::read_shape_for(&path, &scene(16, 1.0, 100.0)).unwrap_err();
    assert!(err.to_string().contains("discretization"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
