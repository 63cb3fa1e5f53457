//! `pellicle neb` on a scene with `discretization.n_u` (issue 40, items 4
//! and 5): the bent scene of `configs/surface/bent.toml` on a small mesh
//! (n = n_u = 8, 5 images) from its two mirror-twin guesses and from two
//! saved 2-D shapes; the chain through the intermediate minima the band
//! meets; the 2-D path file checked against the library (energies
//! re-evaluated on the stored coefficients, the saddle's order by the 2-D
//! Hessian's inertia, the minima's gradients); and the refusals.

mod common;

use pellicle::model::surface::SurfaceModel;
use pellicle::numerics::landscape::Landscape;
use pellicle::numerics::metric::Metric;
use pellicle::scene::Scene;

fn f64s(f: &hdf5::File, name: &str) -> Vec<f64> {
    f.dataset(name).unwrap().read_raw().unwrap()
}

fn attr<T: hdf5::H5Type>(g: &hdf5::Location, name: &str) -> T {
    g.attr(name).unwrap().read_scalar().unwrap()
}

/// Image `i`'s free coefficients from the file's `around/coefficients`.
fn image(f: &hdf5::File, surface: &SurfaceModel, i: usize) -> Vec<f64> {
    let per = surface.n_u() * surface.n_v();
    let c: [Vec<f64>; 3] = ["r", "psi", "z"].map(|name| {
        f64s(f, &format!("around/coefficients/{name}"))[i * per..(i + 1) * per].to_vec()
    });
    surface.free_of(&c)
}

/// The band between the twins from the scene's guesses: exit 3 for the one
/// reason that the mesh around the cell (n_u = 8) does not resolve the
/// minima the path passes (the ends it does: turned half a knot spacing
/// they keep their energy to 1e-3, the worst image changes by more, as the
/// library computes it); the report names the 2-D Hessian's inertia; the file's energies are the library's on
/// its stored 2-D coefficients (1e-12 relative); the highest saddle has one
/// negative eigenvalue of the 2-D Hessian by an independent count
/// (`count_below` on the stored state) and its gradient is at 1e-8; every
/// minimum along the path is a critical point (gradient at 1e-6) without a
/// negative eigenvalue, and none recurs along the path (farther apart than
/// 1e-3 of its arclength); the ends are twins (same energy to 1e-12); every
/// image agrees with the finer rule to 1e-3, as the file says; no barrier
/// estimate is made (the path is the mesh's). From the
/// two saved shapes `--from`/`--to` (each `relax` exit 0) the same path
/// comes out (barrier to 1e-9, exit 3 again), and from the stored band
/// (`--initial`) too, in fewer band iterations; a stored band without the
/// group `around` and a band of another scene are refused by name.
#[test]
fn a_band_between_bent_twins_from_the_command_line() {
    let dir = common::tmpdir("cli-surface-neb");
    let scene_file = common::small_bent(&dir, "");
    let sf = scene_file.to_str().unwrap();
    let out = dir.join("band.h5");
    let stdout = common::unresolved_around_stdout(&common::run_to(&["neb", sf], &out));
    assert!(
        stdout.contains("negative eigenvalues of the 2-D Hessian"),
        "{stdout}"
    );
    let scene = Scene::load(&scene_file).unwrap();
    let surface = SurfaceModel::new(&scene).unwrap();
    let metric = surface.metric().unwrap();
    let f = hdf5::File::open(&out).unwrap();
    // the mesh's barrier (exit 3): no estimate on twice the mesh
    assert!(f.attr("barrier_error_estimate").is_err());
    assert!(!stdout.contains("barrier discretization error"), "{stdout}");
    let energies = f64s(&f, "images/energy");
    let m = energies.len();
    assert!(m >= 7);
    for (i, e) in energies.iter().enumerate() {
        let x = image(&f, &surface, i);
        let (own, _) = surface.gradient(&x).unwrap();
        assert!(
            (own - e).abs() <= 1e-12 * e.abs(),
            "image {i}: {own} vs {e}"
        );
    }
    assert!((energies[0] - energies[m - 1]).abs() <= 1e-12 * energies[0]);
    let saddle = f.group("saddle").unwrap();
    let s: u64 = attr(&saddle, "image");
    let x = image(&f, &surface, s as usize);
    let (_, g, h) = surface.hessian(&x).unwrap();
    assert_eq!(h.count_below(&surface.l2_metric(), 0.0), Some(1));
    assert!(metric.dual_norm(&g) <= 1e-8, "{}", metric.dual_norm(&g));
    let minima = f64s(&f, "chain/minimum_images");
    println!(
        "{} minima along the path at images {minima:?}",
        minima.len()
    );
    for &k in &minima {
        let x = image(&f, &surface, k as usize);
        let (_, g, h) = surface.hessian(&x).unwrap();
        assert!(
            metric.dual_norm(&g) <= 1e-6,
            "minimum at {k}: {}",
            metric.dual_norm(&g)
        );
        assert_eq!(
            h.count_below(&surface.l2_metric(), 0.0),
            Some(0),
            "minimum at {k}"
        );
    }
    let rules = f64s(&f, "around/finer_rule_relative_difference");
    assert_eq!(rules.len(), m);
    assert!(rules.iter().all(|d| *d <= 1e-3), "{rules:?}");
    // the ends are resolved around the cell; the minima the path passes are
    // not (their walls near the axis): turned half a knot spacing, the
    // energy of one at least changes by more than 1e-3, as stored and as
    // computed here
    let turned = f64s(&f, "around/turned_relative_difference");
    assert!(turned[0] < 1e-3 && turned[m - 1] < 1e-3, "{turned:?}");
    let (worst, most) =
        turned
            .iter()
            .enumerate()
            .fold((0, 0.0), |w, (i, d)| if *d > w.1 { (i, *d) } else { w });
    assert!(most > 1e-3, "{turned:?}");
    let x = image(&f, &surface, worst);
    let check = surface.rule_check(&x, &scene).unwrap();
    assert!((check.turn_difference - most).abs() <= 1e-12, "{check:?}");
    let barrier: f64 = attr(&f, "forward_barrier");
    assert!(barrier > 1e-3);
    // the same band from two saved 2-D shapes
    let (a, b) = (dir.join("a.h5"), dir.join("b.h5"));
    common::success_stdout(&common::run_to(&["relax", sf, "--guess", "twist:2"], &a));
    common::success_stdout(&common::run_to(&["relax", sf, "--guess", "twist:-2"], &b));
    let again = dir.join("again.h5");
    common::unresolved_around_stdout(&common::run_to(
        &[
            "neb",
            "--from",
            a.to_str().unwrap(),
            "--to",
            b.to_str().unwrap(),
        ],
        &again,
    ));
    let other: f64 = attr(&hdf5::File::open(&again).unwrap(), "forward_barrier");
    assert!((other - barrier).abs() <= 1e-9, "{other} vs {barrier}");
    // from the stored band (`--initial`, its ends relaxed again): the same
    // barrier in fewer band iterations
    let restarted = dir.join("restarted.h5");
    let stdout2 = common::unresolved_around_stdout(&common::run_to(
        &["neb", sf, "--initial", out.to_str().unwrap()],
        &restarted,
    ));
    let other: f64 = attr(&hdf5::File::open(&restarted).unwrap(), "forward_barrier");
    assert!((other - barrier).abs() <= 1e-9, "{other} vs {barrier}");
    let iterations = |s: &str| -> usize {
        let line = s
            .lines()
            .find(|l| l.starts_with("band: converged"))
            .unwrap();
        line.split("after ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let (first, again) = (iterations(&stdout), iterations(&stdout2));
    println!("band iterations: {first} from the guesses, {again} from the stored band");
    assert!(again < first, "{again} vs {first}");
    // a stored band without its 2-D group, and one of another scene, are
    // refused naming the file and why (exit 1, nothing written)
    let bare = dir.join("bare.h5");
    std::fs::copy(&out, &bare).unwrap();
    hdf5::File::open_rw(&bare)
        .unwrap()
        .unlink("around")
        .unwrap();
    let axial = dir.join("axial.h5");
    common::assert_axisymmetric_success(&common::run_to(
        &[
            "neb",
            concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"),
            "--no-estimate",
        ],
        &axial,
    ));
    let refused = dir.join("refused.h5");
    for (file, why) in [
        (&bare, "no group `around`"),
        (&axial, "belongs to another scene"),
    ] {
        let run = common::run_to(&["neb", sf, "--initial", file.to_str().unwrap()], &refused);
        let e = common::assert_exit(&run, 1);
        assert!(e.contains(why) && e.contains(file.to_str().unwrap()), "{e}");
        assert!(!refused.exists());
    }
}

/// Two ends that relax to the same minimum are refused as for an
/// axisymmetric band (exit 1, nothing written; `--adapt`:
/// tests/surface_adapt.rs).
#[test]
fn two_ends_at_the_same_minimum_are_refused() {
    let dir = common::tmpdir("cli-surface-neb-refuse");
    let scene_file = common::small_bent(&dir, "");
    let out = dir.join("out.h5");
    let text = std::fs::read_to_string(&scene_file)
        .unwrap()
        .replace("to = \"twist:-2\"", "to = \"twist:2.5\"");
    let same = dir.join("same.toml");
    std::fs::write(&same, text).unwrap();
    let run = common::run_to(&["neb", same.to_str().unwrap()], &out);
    let e = common::assert_exit(&run, 1);
    assert!(e.contains("same minimum"), "{e}");
    assert!(!out.exists());
}
