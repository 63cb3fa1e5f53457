//! The barrier's discretization error estimate of a 2-D band (issue 40,
//! [`pellicle::jobs::surface_estimate`]): states carried over exactly to the
//! mesh with every span bisected along and around the cell, and the
//! estimates' bisected barrier and energy equal to an independent band's
//! and relaxation's on that mesh.

mod common;

use pellicle::jobs::surface::{self, SurfaceGuess};
use pellicle::jobs::surface_estimate::{bisected_scene, carry};
use pellicle::model::surface::SurfaceModel;

/// The root attribute `name` of the path file `path`.
fn attr(path: &std::path::Path, name: &str) -> f64 {
    hdf5::File::open(path)
        .unwrap()
        .attr(name)
        .unwrap()
        .read_scalar()
        .unwrap()
}

/// Asserts that the bisected value of `what` (beside its coarse value)
/// equals the `independent` run's on the bisected mesh to `tol` relative,
/// and that the `stored` estimate is `16/15 |coarse − bisected| / bisected`
/// (cubic in both directions; 1e-12).
fn assert_estimate(
    what: &str,
    (coarse, bisected): (f64, f64),
    independent: f64,
    stored: f64,
    tol: f64,
) {
    println!("bisected {what} {bisected:.12e}, the run there {independent:.12e}");
    assert!(
        (bisected - independent).abs() <= tol * independent.abs(),
        "{what}: {bisected} vs {independent}"
    );
    let expected = 16.0 / 15.0 * (coarse - bisected).abs() / bisected.abs();
    assert!(
        (stored - expected).abs() <= 1e-12 * expected,
        "{what}: {stored} vs {expected}"
    );
}

/// A 2-D state carried to the bisected mesh (uniform knots: the coarse
/// splines are fine ones) has the same fields and derivatives at every
/// point (1e-11 of their size), though neither point is a knot of both.
#[test]
fn a_state_carried_to_the_bisected_mesh_keeps_its_fields() {
    let scene = common::scene(&common::turned_scene(Some(0.02), 8, 8));
    let coarse = SurfaceModel::new(&scene).unwrap();
    let fine = SurfaceModel::new(&bisected_scene(&scene).unwrap()).unwrap();
    assert_eq!((fine.n_u(), fine.n_v()), (16, 13));
    let mode = SurfaceGuess::Mode {
        m: 1,
        amplitude: 0.05,
        base: "compressed".parse().unwrap(),
    };
    let x = surface::relax(&scene, &mode).unwrap().relaxation.x;
    let y = carry(&coarse, &fine, &x).unwrap();
    let mut worst: f64 = 0.0;
    for (u, v) in [
        (0.1, 0.3),
        (1.7, 2.2),
        (3.3, 0.05),
        (5.9, 3.95),
        (4.4, 1.234),
    ] {
        let (a, b) = (coarse.jet_at(&x, u, v), fine.jet_at(&y, u, v));
        for (p, q) in a.iter().zip(&b) {
            worst = worst.max((p - q).abs() / (1.0 + p.abs()));
        }
    }
    assert!(worst < 1e-11, "the carried state differs by {worst:.1e}");
}

/// `neb` on the turned twins at n = n_u = 8 estimates its barrier on the
/// mesh with every span bisected (n = 13, n_u = 16): the bisected barrier
/// it stores equals that of a band run on that mesh from its own guesses
/// (1e-8), and the estimate is `16/15 |B − B_fine| / B_fine` (cubic in both
/// directions, 1e-12). Its 1.3e-1 is above 1e-3, which is warned of; the
/// exit stays 0 (a converged first-order saddle, every image resolved).
#[test]
fn the_2d_barrier_estimate_is_the_band_on_the_bisected_mesh() {
    let dir = common::tmpdir("surface-estimate");
    let coarse = dir.join("coarse.toml");
    let fine = dir.join("fine.toml");
    std::fs::write(&coarse, common::turned_scene(Some(0.02), 8, 8)).unwrap();
    std::fs::write(&fine, common::turned_scene(Some(0.02), 13, 16)).unwrap();
    let (a, b) = (dir.join("coarse.h5"), dir.join("fine.h5"));
    let run = common::run_to(&["neb", coarse.to_str().unwrap()], &a);
    let stderr = common::assert_exit(&run, 0);
    assert!(
        stderr.contains("the barrier's estimated discretization error"),
        "{stderr}"
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("n = 13, n_u = 16"), "{stdout}");
    let run = common::run_to(&["neb", fine.to_str().unwrap(), "--no-estimate"], &b);
    common::assert_exit(&run, 0);
    assert_estimate(
        "barrier",
        (
            attr(&a, "forward_barrier"),
            attr(&a, "bisected_forward_barrier"),
        ),
        attr(&b, "forward_barrier"),
        attr(&a, "barrier_error_estimate"),
        1e-8,
    );
    let f = hdf5::File::open(&b).unwrap();
    assert!(f.attr("barrier_error_estimate").is_err());
}

/// The solver attribute `name` of the shape file `path`.
fn solver(path: &std::path::Path, name: &str) -> f64 {
    hdf5::File::open(path)
        .unwrap()
        .group("solver")
        .unwrap()
        .attr(name)
        .unwrap()
        .read_scalar()
        .unwrap()
}

/// `relax` on the turned twins' scene at n = n_u = 8 estimates the
/// buckle's energy error on the bisected mesh: the bisected energy it
/// stores equals that of a `relax` on that mesh from the guess (1e-10),
/// and the estimate is `16/15 |E − E_fine| / E_fine` (1e-12); with
/// `--no-estimate` none is stored.
#[test]
fn the_2d_energy_estimate_is_the_relaxation_on_the_bisected_mesh() {
    let dir = common::tmpdir("surface-estimate-relax");
    let coarse = dir.join("coarse.toml");
    let fine = dir.join("fine.toml");
    std::fs::write(&coarse, common::turned_scene(Some(0.02), 8, 8)).unwrap();
    std::fs::write(&fine, common::turned_scene(Some(0.02), 13, 16)).unwrap();
    let (a, b) = (dir.join("coarse.h5"), dir.join("fine.h5"));
    let guess = ["--guess", "mode:1:0.05"];
    let run = common::run_to(
        &[&["relax", coarse.to_str().unwrap()][..], &guess].concat(),
        &a,
    );
    let stdout = common::success_stdout(&run);
    assert!(
        stdout.contains("discretization error: estimated"),
        "{stdout}"
    );
    let run = common::run_to(
        &[
            &["relax", fine.to_str().unwrap(), "--no-estimate"][..],
            &guess,
        ]
        .concat(),
        &b,
    );
    common::success_stdout(&run);
    assert_estimate(
        "energy",
        (attr(&a, "energy"), solver(&a, "bisected_energy")),
        attr(&b, "energy"),
        solver(&a, "error_estimate"),
        1e-10,
    );
    let f = hdf5::File::open(&b).unwrap();
    assert!(f.group("solver").unwrap().attr("error_estimate").is_err());
}

/// A 2-D scene whose knots along the cell are listed
/// (`discretization.knots`, here the uniform ones of `n = 8` written out)
/// is bisected along the cell as its `n = 8` twin is: the same knots (to
/// rounding), `n_u` doubled, and the same estimate of the minimum's energy
/// (its bisected energy to 1e-10). Bisecting by `n` alone would leave the
/// listed knots as they were.
#[test]
fn listed_knots_are_bisected_along_the_cell() {
    let text = common::turned_scene(Some(0.02), 8, 8);
    let scene = common::scene(&text);
    let interior = scene.discretization.knots(scene.l0).interior().to_vec();
    let listed = common::scene(&text.replace("\nn = 8\n", &format!("\nknots = {interior:?}\n")));
    assert!(listed.discretization.interior.is_some());
    let (a, b) = (
        bisected_scene(&scene).unwrap(),
        bisected_scene(&listed).unwrap(),
    );
    let (ka, kb) = (
        a.discretization.knots(a.l0).knots,
        b.discretization.knots(b.l0).knots,
    );
    assert_eq!((ka.len(), kb.len()), (17, 17), "{kb:?}");
    for (p, q) in ka.iter().zip(&kb) {
        assert!((p - q).abs() <= 1e-14 * scene.l0, "{ka:?} vs {kb:?}");
    }
    let mode = SurfaceGuess::Mode {
        m: 1,
        amplitude: 0.05,
        base: "compressed".parse().unwrap(),
    };
    let estimate = |s: &pellicle::scene::Scene| {
        let r = surface::relax(s, &mode).unwrap();
        pellicle::jobs::surface_estimate::minimum(s, &r.surface, &r.relaxation).unwrap()
    };
    let (ea, eb) = (estimate(&scene), estimate(&listed));
    println!(
        "bisected energies {:.12e} {:.12e}",
        ea.fine_energy, eb.fine_energy
    );
    assert!(
        (ea.fine_energy - eb.fine_energy).abs() <= 1e-10 * ea.fine_energy.abs(),
        "{} vs {}",
        ea.fine_energy,
        eb.fine_energy
    );
}

/// The band continued on the bisected mesh
/// ([`pellicle::jobs::surface_estimate::band_on_bisected`], the estimate
/// where the saddle carried over alone does not refine there) and the
/// saddle refined there alone (the direct estimate) are two algorithms for
/// one bisected barrier: on the turned twins at n = n_u = 8 they agree to
/// 1e-8, so do their estimates, and the continued band's saddle is first
/// order on the bisected mesh (n = 13, n_u = 16) and differs from the
/// refined saddle by at most 1e-8 of its size.
#[test]
fn the_band_continued_on_the_bisected_mesh_finds_the_refined_saddle() {
    use pellicle::jobs::surface_band::{self, Start};
    use pellicle::jobs::surface_estimate::{band_on_bisected, estimate_on_bisected};
    use pellicle::numerics::metric::Metric;
    let scene = common::scene(&common::turned_scene(Some(0.02), 8, 8));
    let mode = |a: f64| SurfaceGuess::Mode {
        m: 1,
        amplitude: a,
        base: "compressed".parse().unwrap(),
    };
    let (a, b) = surface_band::endpoints(&scene, &mode(0.05), &mode(-0.05)).unwrap();
    let surface = SurfaceModel::new(&scene).unwrap();
    let path = surface_band::run(
        &scene,
        &surface,
        (&a, &b),
        Start::Straight,
        &mut pellicle::numerics::Silent,
    )
    .unwrap();
    assert!(path.chain.converged() && path.chain.first_order());
    let (direct, refined) = estimate_on_bisected(&scene, &surface, &path.chain)
        .unwrap()
        .unwrap();
    assert!(
        !direct.refinement.contains("continued"),
        "{}",
        direct.refinement
    );
    let (banded, continued) = band_on_bisected(&scene, &surface, &path.chain).unwrap();
    println!(
        "bisected barriers: refined {:.12e}, continued band {:.12e} ({}); estimates {:.6e} {:.6e}",
        direct.fine_barrier,
        banded.fine_barrier,
        banded.refinement,
        direct.relative,
        banded.relative
    );
    assert!(
        banded.refinement.contains("continued"),
        "{}",
        banded.refinement
    );
    assert_eq!((banded.n, banded.n_u), (13, 16));
    let close = |p: f64, q: f64, tol: f64| (p - q).abs() <= tol * q.abs();
    assert!(close(banded.fine_barrier, direct.fine_barrier, 1e-8));
    assert!(close(banded.relative, direct.relative, 1e-6));
    let fine = &continued.surface;
    let metric = fine.metric().unwrap();
    let d: Vec<f64> = continued
        .saddle
        .iter()
        .zip(&refined.saddle)
        .map(|(p, q)| p - q)
        .collect();
    let (gap, size) = (metric.norm(&d), metric.norm(&refined.saddle));
    println!("the continued band's saddle is {gap:.2e} from the refined one (size {size:.3e})");
    assert!(gap <= 1e-8 * size, "{gap:e} of {size:e}");
}
