//! Knots graded toward both ends (`discretization.grading`, issue 11): the same
//! continuum limit as uniform knots at the same order, the stiff end layer
//! resolved with fewer coefficients, and graded knots through the shape files.

mod common;
use common::{relax, Quiet};
use pellicle::jobs::converge::{self, Job};
use pellicle::jobs::guess::{Guess, Named};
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
        let study = |s: Scene| {
            let starts = converge::starts(&s, Job::Relax, Named::builtin).unwrap();
            converge::study(&s, &starts, "n").unwrap()
        };
        let graded = study(degree(scene(16, 4.0, 100.0)));
        let uniform = study(degree(scene(16, 1.0, 100.0)));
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

/// The value at `v` of the clamped spline of degree `p` on `knots` with the
/// coefficients `c`, by the Cox–de Boor recursion (the tests' own evaluation,
/// independent of the crate's basis).
fn de_boor(knots: &[f64], p: usize, c: &[f64], v: f64) -> f64 {
    let n = c.len();
    // the span: knots[k] <= v < knots[k + 1], the last one closed
    let k = (p..n)
        .rev()
        .find(|&k| knots[k] <= v)
        .unwrap_or(p)
        .min(n - 1);
    let mut d: Vec<f64> = (0..=p).map(|j| c[j + k - p]).collect();
    for r in 1..=p {
        for j in (r..=p).rev() {
            let i = j + k - p;
            let denom = knots[i + p + 1 - r] - knots[i];
            let a = if denom > 0.0 {
                (v - knots[i]) / denom
            } else {
                0.0
            };
            d[j] = (1.0 - a) * d[j - 1] + a * d[j];
        }
    }
    d[p]
}

/// A shape of a scene with knots graded 4:1, written by `relax` (the binary):
/// the stored knot vector is what the definition of grading says, checked on
/// its own numbers (clamped, the span widths symmetric, growing by one ratio
/// from each end to the middle span, which is 4 end spans); the stored
/// coefficients on the stored knots, evaluated by the test's own de Boor
/// recursion, give the stored samples of `r`, `ψ` and `z`; the file is the
/// scene's guess (0 iterations to the same energy) and refused by the
/// uniform scene, naming the discretization.
#[test]
fn graded_knots_are_stored_and_read_back_with_the_shape() {
    let dir = common::tmpdir("graded-shape");
    let sc = scene(16, 4.0, 100.0);
    let scene_path = dir.join("graded.toml");
    std::fs::write(&scene_path, &sc.source).unwrap();
    let path = dir.join("graded.h5");
    let run = common::bin()
        .arg("relax")
        .arg(&scene_path)
        .args(["--guess", "twist:2", "--no-estimate", "-o"])
        .arg(&path)
        .output()
        .unwrap();
    common::assert_exit(&run, 0);
    let file = hdf5::File::open(&path).unwrap();
    let read = |name: &str| -> Vec<f64> { file.dataset(name).unwrap().read_raw().unwrap() };
    let knots = read("spline/knots");
    let (n, p, l0) = (16, 3, sc.l0);
    assert_eq!(knots.len(), n + p + 1);
    assert!(knots[..=p].iter().all(|&t| t == 0.0) && knots[n..].iter().all(|&t| t == l0));
    let widths: Vec<f64> = knots[p..=n].windows(2).map(|w| w[1] - w[0]).collect();
    let spans = n - p;
    assert_eq!(widths.len(), spans);
    let middle = (spans - 1) / 2;
    for k in 0..spans {
        assert!(
            (widths[k] - widths[spans - 1 - k]).abs() < 1e-12,
            "{widths:?}"
        );
    }
    let ratio = widths[1] / widths[0];
    for k in 0..middle {
        assert!(
            (widths[k + 1] / widths[k] - ratio).abs() < 1e-12,
            "{widths:?}"
        );
    }
    assert!(
        (widths[middle] / widths[0] - 4.0).abs() < 1e-12,
        "{widths:?}"
    );
    assert!(ratio > 1.0);
    let v = read("samples/v");
    for field in ["r", "psi", "z"] {
        let c = read(&format!("coefficients/{field}"));
        let samples = read(&format!("samples/{field}"));
        let worst = v
            .iter()
            .zip(&samples)
            .map(|(&v, s)| (de_boor(&knots, p, &c, v) - s).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-12,
            "{field}: the stored spline is {worst:e} off its samples"
        );
    }
    // the saved shape is a guess for the same scene: the minimum at once
    let model = pellicle::model::Model::new(&sc);
    let saved = pellicle::files::shapefile::read_shape_for(&path, &sc).unwrap();
    let x0 =
        pellicle::jobs::guess::start(&sc, &model, &Guess::Shape(Box::new(saved.clone()))).unwrap();
    let again = pellicle::numerics::minimize::relax(
        model.landscape(),
        &pellicle::jobs::norms::solver_norms(&sc, &model).unwrap(),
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
}
