//! `pellicle relax` on a scene with `discretization.n_u` (issue 40, item 4):
//! the shipped one-sided actuation `configs/surface/bent.toml` relaxes to a
//! bent minimum certified by the 2-D Hessian's inertia and the finer rule;
//! its shape file holds the 2-D coefficients and samples (their energy
//! density integrated independently gives the energy), and reads back as a
//! guess; the guesses `mode:M:A[:BASE]`, axisymmetric shapes and bad ones
//! (`relax --adapt`: tests/surface_adapt.rs; what `neb` refuses on a 2-D
//! scene: tests/cli_surface_neb.rs).

mod common;

use pellicle::files::{shapefile, surfaceshape};
use pellicle::model::surface::SurfaceModel;
use pellicle::scene::Scene;
use std::path::Path;

const BENT: &str = "configs/surface/bent.toml";

fn attr<T: hdf5::H5Type>(g: &hdf5::Group, name: &str) -> T {
    g.attr(name).unwrap().read_scalar().unwrap()
}

fn data(f: &hdf5::File, name: &str) -> Vec<f64> {
    f.dataset(name).unwrap().read_raw().unwrap()
}

/// The energy `ρ ∫∫ w du dv` from the file's samples of `w` on `(v, u)`:
/// the trapezoid rule in `u` (periodic: spectrally accurate; the last column
/// repeats the first) and Simpson's in `v`.
fn integrated(f: &hdf5::File, rho: f64) -> f64 {
    let (v, u) = (data(f, "around/samples/v"), data(f, "around/samples/u"));
    let w = data(f, "around/samples/energy_density");
    let (nv, nu) = (v.len(), u.len());
    assert!(nv % 2 == 1);
    let du = u[1] - u[0];
    let ring: Vec<f64> = (0..nv)
        .map(|i| (0..nu - 1).map(|j| w[i * nu + j]).sum::<f64>() * du)
        .collect();
    let hv = v[1] - v[0];
    let simpson: f64 = (0..nv)
        .map(|i| {
            let c = if i == 0 || i == nv - 1 {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            c * ring[i]
        })
        .sum::<f64>()
        * hv
        / 3.0;
    rho * simpson
}

/// The shipped bent scene from `twist:2`: exit 0 in a few seconds; the
/// report names no negative eigenvalue of the 2-D Hessian; the file says
/// it is a minimum, resolved on the finer rule to 1e-8 relative (the
/// issue's bound for the bent shapes of actuation scenes); the energy is
/// the sum of its terms, and the sampled density integrated by an
/// independent rule gives it to 2e-4 (measured 5e-5: the density has kinks at
/// the knots, its third derivatives jumping, so that the composite rules on
/// the 0.04 × 0.1 sample grid are of second order; a density without the
/// actuation would be off by 6 %); the root's coefficients are the
/// rings' means of the 2-D ones; the cell is bent (a ring's `r` varies by
/// more than 1e-3); its mirror twin (from `twist:-2`; `u → −u` leaves
/// `cos(u/R0)` alone) has the same energy to 1e-12. Read back as a guess,
/// it is a minimum at once (no iteration); the 2-D shape read by the
/// library is the file's.
#[test]
fn the_bent_scene_relaxes_to_a_certified_bent_minimum_and_round_trips() {
    let dir = common::tmpdir("cli-surface");
    let out = dir.join("bent.h5");
    let t = std::time::Instant::now();
    let run = common::run_to(&["relax", BENT, "--guess", "twist:2"], &out);
    let seconds = t.elapsed().as_secs_f64();
    let stdout = common::success_stdout(&run);
    println!("{stdout}relax: {seconds:.2} s");
    assert!(
        stdout.contains("0 negative eigenvalues of the 2-D Hessian"),
        "{stdout}"
    );
    let scene = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(BENT)).unwrap();
    let f = hdf5::File::open(&out).unwrap();
    let g = f.group("around").unwrap();
    assert_eq!(attr::<u8>(&g, "is_minimum"), 1);
    assert_eq!(attr::<u64>(&g, "negative_eigenvalues"), 0);
    assert_eq!(attr::<u64>(&g, "n_u"), 16);
    let rule: f64 = attr(&g, "finer_rule_relative_difference");
    assert!(rule <= 1e-8, "{rule:e}");
    let energy: f64 = attr(&f, "energy");
    let terms = f.group("energy").unwrap();
    let sum: f64 = pellicle::physics::energy::TERM_NAMES
        .iter()
        .map(|n| attr::<f64>(&terms, n))
        .sum();
    assert!(
        (sum - energy).abs() <= 1e-12 * energy,
        "{sum} against {energy}"
    );
    let by_samples = integrated(&f, scene.moduli.rho);
    println!("E = {energy:.12}, from the sampled density {by_samples:.12}, finer rule {rule:.2e}");
    assert!((by_samples - energy).abs() <= 2e-4 * energy);
    // the root holds the u-average; the 2-D coefficients vary around the cell
    let n_u = 16;
    for name in ["r", "psi", "z"] {
        let c2 = data(&f, &format!("around/coefficients/{name}"));
        let mean = data(&f, &format!("coefficients/{name}"));
        for (jv, m) in mean.iter().enumerate() {
            let ring = &c2[jv * n_u..(jv + 1) * n_u];
            assert!((ring.iter().sum::<f64>() / n_u as f64 - m).abs() <= 1e-13 * (1.0 + m.abs()));
        }
    }
    let r = data(&f, "around/coefficients/r");
    let spread = r
        .chunks(n_u)
        .map(|ring| {
            ring.iter().cloned().fold(f64::MIN, f64::max)
                - ring.iter().cloned().fold(f64::MAX, f64::min)
        })
        .fold(0.0, f64::max);
    println!("largest spread of r around a ring of coefficients: {spread:.4e}");
    assert!(spread > 1e-3);
    // the mirror twin
    let twin = dir.join("twin.h5");
    common::success_stdout(&common::run_to(
        &["relax", BENT, "--guess", "twist:-2"],
        &twin,
    ));
    let e_twin: f64 = attr(&hdf5::File::open(&twin).unwrap(), "energy");
    assert!(
        (e_twin - energy).abs() <= 1e-12 * energy,
        "{e_twin} against {energy}"
    );
    // read back: by the library, and as the guess of a relaxation
    let surface = SurfaceModel::new(&scene).unwrap();
    let c = surfaceshape::read_for(&out, &scene, &surface).unwrap();
    assert_eq!(c[0], r);
    assert!(surfaceshape::is_surface(&out).unwrap());
    let again = dir.join("again.h5");
    let stdout = common::success_stdout(&common::run_to(
        &["relax", BENT, "--guess", out.to_str().unwrap()],
        &again,
    ));
    assert!(stdout.contains("converged after 0 iterations"), "{stdout}");
    let e_again: f64 = attr(&hdf5::File::open(&again).unwrap(), "energy");
    assert_eq!(e_again, energy);
    // a mode of the axisymmetric twisted minimum reaches the same minimum
    let moded = dir.join("mode.h5");
    let stdout = common::success_stdout(&common::run_to(
        &["relax", BENT, "--guess", "mode:1:0.05:twist:2"],
        &moded,
    ));
    let e_mode: f64 = attr(&hdf5::File::open(&moded).unwrap(), "energy");
    println!("{stdout}");
    assert!((e_mode - energy).abs() <= 1e-10 * energy);
}

/// A saved axisymmetric shape of the same scene without `n_u` (and without
/// the actuation around the cell) is an axisymmetric guess, embedded, and
/// the base of a mode; one of another scene is refused naming what
/// differs; a 2-D shape of another 2-D scene (`n_u = 12`) is refused naming
/// the discretization; an axisymmetric scene refuses a 2-D shape.
#[test]
fn saved_shapes_as_guesses_and_shapes_of_other_scenes() {
    let dir = common::tmpdir("cli-surface-saved");
    let axis = dir.join("axis.h5");
    common::success_stdout(&common::run_to(
        &["relax", "configs/default.toml", "--guess", "twist:2"],
        &axis,
    ));
    for guess in [
        axis.display().to_string(),
        format!("mode:1:0.02:{}", axis.display()),
    ] {
        let out = dir.join("from-axis.h5");
        let stdout =
            common::success_stdout(&common::run_to(&["relax", BENT, "--guess", &guess], &out));
        assert!(
            stdout.contains("0 negative eigenvalues"),
            "{guess}: {stdout}"
        );
    }
    let other = dir.join("other.h5");
    common::success_stdout(&common::run_to(
        &["relax", "configs/chiral-1-1-100.toml", "--guess", "twist:2"],
        &other,
    ));
    let run = common::run_to(
        &["relax", BENT, "--guess", other.to_str().unwrap()],
        &dir.join("x.h5"),
    );
    let e = common::assert_exit(&run, 1);
    assert!(e.contains("another scene") && e.contains("moduli"), "{e}");
    // a 2-D scene with n_u = 12
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(BENT))
        .unwrap()
        .replace("n_u = 16", "n_u = 12");
    let scene12 = dir.join("bent12.toml");
    std::fs::write(&scene12, text).unwrap();
    let shape12 = dir.join("bent12.h5");
    common::success_stdout(&common::run_to(
        &["relax", scene12.to_str().unwrap(), "--guess", "twist:2"],
        &shape12,
    ));
    let run = common::run_to(
        &["relax", BENT, "--guess", shape12.to_str().unwrap()],
        &dir.join("x.h5"),
    );
    let e = common::assert_exit(&run, 1);
    assert!(
        e.contains("another scene") && e.contains("discretization"),
        "{e}"
    );
    let run = common::run_to(
        &[
            "relax",
            "configs/default.toml",
            "--guess",
            shape12.to_str().unwrap(),
        ],
        &dir.join("x.h5"),
    );
    let e = common::assert_exit(&run, 1);
    assert!(e.contains("another scene"), "{e}");
    // a 2-D shape is no base of a mode
    let run = common::run_to(
        &[
            "relax",
            BENT,
            "--guess",
            &format!("mode:1:0.1:{}", shape12.display()),
        ],
        &dir.join("x.h5"),
    );
    let e = common::assert_exit(&run, 1);
    assert!(e.contains("without axial symmetry"), "{e}");
    assert!(!dir.join("x.h5").exists());
    let _ = shapefile::read_shape(&shape12).unwrap();
}

/// Bad guesses on a 2-D scene are refused by name, exit 1, nothing written:
/// `mode:0:A`, a bad amplitude, a mode beyond `n_u/2`, an unknown guess, an
/// unknown base.
#[test]
fn bad_guesses_are_refused_by_name() {
    let dir = common::tmpdir("cli-surface-bad");
    let out = dir.join("x.h5");
    for (guess, says) in [
        ("mode:0:0.1", "the mode M"),
        ("mode:1:x", "the amplitude A"),
        ("mode:1:inf", "the amplitude A"),
        ("mode:9:0.1", "m ≤ n_u/2 = 8"),
        ("mode:1", "the amplitude A"),
        ("banana", "expected cylinder"),
        ("mode:1:0.1:banana", "its axisymmetric state"),
        ("bulge:-2", "radius"),
    ] {
        let run = common::run_to(&["relax", BENT, "--guess", guess], &out);
        let e = common::assert_exit(&run, 1);
        assert!(
            e.contains(&format!(
                "guess `{}",
                guess.split(':').take(3).collect::<Vec<_>>().join(":")
            )) && e.contains(says),
            "{guess}: {e}"
        );
        assert!(!out.exists());
    }
}

/// A sweep over the one-sided actuation's amplitude (`spontaneous.around.0.cos`,
/// an entry of an array of tables) on a small 2-D scene (n = n_u = 8), with
/// `relax` and with `continue` at each point: every point runs on the
/// surface model (exit 0; `continue` to a = 0.2, before the fold, with a
/// checkpoint kept as for any point), and the summary's energies are those of
/// the library's 2-D relaxation at each amplitude (1e-12 relative).
#[test]
fn sweeps_run_2d_points() {
    use pellicle::jobs::guess::Guess;
    use pellicle::jobs::surface::{self, SurfaceGuess};
    let dir = common::tmpdir("cli-surface-sweep");
    let small = common::small_bent(&dir, "");
    let sweep = |job: &str, extra: &str| {
        let file = dir.join(format!("{job}.toml"));
        std::fs::write(
            &file,
            format!("scene = \"small.toml\"\njob = \"{job}\"\noutput = \"{job}\"\nguess = \"twist:2\"\n{extra}[axes]\n\"spontaneous.around.0.cos\" = [0.1, 0.15]\n"),
        )
        .unwrap();
        let run = common::bin()
            .args(["sweep", file.to_str().unwrap(), "--jobs", "2"])
            .output()
            .unwrap();
        common::assert_exit(&run, 0);
        hdf5::File::open(dir.join(job).join("summary.h5")).unwrap()
    };
    let scene = Scene::load(&small).unwrap();
    let relaxed = sweep("relax", "");
    let energies: Vec<f64> = relaxed.dataset("energy").unwrap().read_raw().unwrap();
    for (a, e) in [0.1, 0.15].iter().zip(&energies) {
        let at = scene.with_value("spontaneous.around.0.cos", *a).unwrap();
        let r = surface::relax(&at, &SurfaceGuess::Axisymmetric(Guess::Twist(2.0))).unwrap();
        assert!(r.is_minimum());
        let own = r.relaxation.energy;
        println!("a = {a}: sweep {e:.12}, library {own:.12}");
        assert!((own - e).abs() <= 1e-12 * own, "{own} vs {e}");
    }
    let continued = sweep(
        "continue",
        "continue = { param = \"moduli.T\", from = 1.0, to = 1.2 }\n",
    );
    let status: Vec<f64> = continued.dataset("status").unwrap().read_raw().unwrap();
    assert_eq!(status, vec![0.0, 0.0]);
}
