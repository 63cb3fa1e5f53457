//! The NEB on pellicle scenes: the reduced-model switch between mirror twins, the
//! path file, the command line's refusals and exit statuses.

mod common;
use common::Quiet;
use pellicle::jobs::guess::Guess;
use pellicle::jobs::transition;
use pellicle::model::Model;
use pellicle::numerics::Silent;
use pellicle::scene::Scene;
use std::path::{Path, PathBuf};

const SWITCH: &str = include_str!("../configs/reduced-switch.toml");

fn switch_scene() -> Scene {
    Scene::from_toml(SWITCH, "reduced-switch", "configs/reduced-switch.toml").unwrap()
}

use common::tmpdir;

use common::bin;

#[test]
fn reduced_switch_finds_a_first_order_saddle_either_way_round() {
    let sc = switch_scene();
    let forward = common::band(&sc, "twist:1.0", "twist:-1.0");
    assert!(forward.band.converged, "{}", forward.band.reason);
    assert_eq!(
        forward.saddle.negative,
        1,
        "eigenvalues {:?}",
        &forward.saddle.eigenvalues[..3]
    );
    assert!(
        forward.saddle_force <= sc.neb.settings.force_tol,
        "metric gradient norm {}",
        forward.saddle_force
    );
    let p = &forward.profile;
    assert!(
        p.forward_barrier > 0.0 && (p.forward_barrier - p.backward_barrier).abs() < 1e-9,
        "mirror twins: equal barriers {p:?}"
    );
    let backward = common::band(&sc, "twist:-1.0", "twist:1.0");
    assert!(backward.band.converged);
    let (e1, e2) = (forward.saddle.energy, backward.saddle.energy);
    println!(
        "saddle energies {e1:.12} and {e2:.12}; barrier {:.6e}",
        p.forward_barrier
    );
    assert!((e1 - e2).abs() <= 1e-6 * e1.abs(), "{e1} vs {e2}");
}

fn neb(args: &[&str]) -> std::process::Output {
    bin().arg("neb").args(args).output().unwrap()
}

fn write_scene(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn command_line_writes_a_path_file_and_inspect_reads_it() {
    let dir = tmpdir("cli");
    let scene = write_scene(&dir, "switch.toml", SWITCH);
    let out = dir.join("path.h5");
    let run = neb(&[scene.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    common::assert_exit(&run, 0);
    assert!(String::from_utf8_lossy(&run.stdout).contains("a first-order saddle"));
    let show = bin().arg("inspect").arg(&out).output().unwrap();
    assert_eq!(show.status.code(), Some(0));
    let text = String::from_utf8_lossy(&show.stdout);
    assert!(
        text.contains("forward barrier")
            && text.lines().filter(|l| l.starts_with('|')).count() == 16,
        "{text}"
    );
    // the image table: one row per image of the file, its energies those stored
    let file = hdf5::File::open(&out).unwrap();
    let energies = file
        .dataset("path/energy")
        .unwrap()
        .read_raw::<f64>()
        .unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip_while(|l| !l.trim_start().starts_with("image"))
        .skip(1)
        .take_while(|l| !l.starts_with("energy"))
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), energies.len(), "{text}");
    for (i, (row, e)) in rows.iter().zip(&energies).enumerate() {
        assert_eq!(row[0], i as f64);
        assert!(
            (row[2] - e).abs() <= 1e-11 * e.abs().max(1.0),
            "image {i}: {row:?} vs {e}"
        );
        assert!(
            (row[3] - (e - energies[0])).abs() <= 1e-6 * (e - energies[0]).abs().max(1e-12) + 1e-12
        );
    }
}

/// Two guesses that relax to the same minimum (both right-handed twists of the
/// default scene, or every guess of `configs/stress/narrow-base.toml`) have no
/// transition between them: refused, the output untouched.
#[test]
fn endpoints_at_the_same_minimum_are_refused() {
    let dir = tmpdir("same");
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap()
            .replace("to = \"twist:-2\"", "to = \"twist:1.5\"");
    let scene = write_scene(&dir, "same.toml", &text);
    let out = dir.join("same.h5");
    std::fs::write(&out, b"earlier").unwrap();
    let run = neb(&[scene.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(
        err.contains("`twist:2` and `twist:1.5` relax to the same minimum"),
        "{err}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"earlier");
}

#[test]
fn an_unconverged_band_exits_non_zero_and_is_written_marked_so() {
    let dir = tmpdir("capped");
    let scene = write_scene(
        &dir,
        "capped.toml",
        &SWITCH.replace("max_iter = 500\noptimizer", "max_iter = 5\noptimizer"),
    );
    let out = dir.join("capped.h5");
    let run = neb(&[scene.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("did not converge"));
    let f = hdf5::File::open(&out).unwrap();
    assert_eq!(f.attr("converged").unwrap().read_scalar::<u8>().unwrap(), 0);
    assert!(pellicle::files::h5::read_str(&f, "status")
        .unwrap()
        .contains("iteration cap 5 "));
}

#[test]
fn saved_endpoints_from_different_scenes_or_discretizations_are_refused() {
    let dir = tmpdir("mismatch");
    let scene = write_scene(&dir, "switch.toml", SWITCH);
    let finer = write_scene(&dir, "finer.toml", &SWITCH.replace("n = 12", "n = 14"));
    let relax = |s: &Path, g: &str, o: &Path| {
        let r = bin()
            .arg("relax")
            .arg(s)
            .args(["--guess", g, "-o"])
            .arg(o)
            .output()
            .unwrap();
        common::assert_exit(&r, 0);
    };
    let (a, b, c) = (dir.join("a.h5"), dir.join("b.h5"), dir.join("c.h5"));
    relax(&scene, "twist:1.0", &a);
    relax(&scene, "twist:-1.0", &b);
    relax(&finer, "twist:-1.0", &c);
    let out = dir.join("out.h5");
    std::fs::write(&out, b"an earlier result").unwrap();
    let run = neb(&[
        "--from",
        a.to_str().unwrap(),
        "--to",
        c.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("another scene") && stderr.contains("discretization"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"an earlier result");
    // the matching pair runs from the stored scene alone
    let run = neb(&[
        "--from",
        a.to_str().unwrap(),
        "--to",
        b.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    common::assert_exit(&run, 0);
    // a scene without endpoints says what is missing
    let bare = write_scene(
        &dir,
        "bare.toml",
        &SWITCH.replace("from = \"twist:1.0\"\n", ""),
    );
    let run = neb(&[bare.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("neb.from"));
}

fn default_with(n: usize) -> Scene {
    common::default_scene(n)
}

#[test]
fn default_chiral_switch_converges_to_a_first_order_saddle_either_way_round() {
    let sc = default_with(16);
    let t = common::band(&sc, "twist:2", "twist:-2");
    assert!(t.band.converged, "{}", t.band.reason);
    let ci = t.band.climbing.expect("the climbing image is on");
    assert_eq!(t.saddle.image, ci);
    assert_eq!(
        t.saddle.negative,
        1,
        "lowest eigenvalues {:?}",
        &t.saddle.eigenvalues[..4]
    );
    assert!(
        t.saddle_force <= sc.neb.settings.force_tol,
        "climbing image |grad| (metric) {}",
        t.saddle_force
    );
    // the band does not go through the untwisted compressed state (Π = 19.63…)
    let compressed = 2.0 * std::f64::consts::PI * sc.r0 * sc.l0 * 50.0 * (0.5f64 / sc.l0).powi(2);
    assert!(
        t.saddle.energy < compressed,
        "saddle {} vs compressed {compressed}",
        t.saddle.energy
    );
    let swapped = common::band(&sc, "twist:-2", "twist:2");
    assert!(swapped.band.converged && swapped.saddle.negative == 1);
    println!(
        "saddle energies {:.12} {:.12}",
        t.saddle.energy, swapped.saddle.energy
    );
    assert!((t.saddle.energy - swapped.saddle.energy).abs() <= 1e-6 * t.saddle.energy);
}

/// The default barrier under refinement on uniform cubic knots with 8, 16,
/// 32, 64 and 128 spans (`n = p + spans`: each space nested in the next, `h`
/// halved): the differences of successive levels shrink, and their last
/// observed order (4.11; 4.37 and 4.42 before it) is within 0.5 of
/// `2(p − 1) = 4`, the order of the energy at a
/// critical point of a nested spline space (the saddle's and the minimum's
/// alike; tests/convergence.rs for the minimum).
#[test]
fn the_default_barrier_converges_at_order_4_on_halved_nested_meshes() {
    let barriers: Vec<f64> = [11usize, 19, 35, 67, 131]
        .iter()
        .map(|&n| {
            let t = common::band(&default_with(n), "twist:2", "twist:-2");
            assert!(
                t.band.converged && t.saddle.is_first_order(),
                "n = {n}: {}",
                t.band.reason
            );
            let b = t.saddle.energy - t.band.energies[0];
            println!("n = {n}: barrier {b:.12}");
            b
        })
        .collect();
    let d: Vec<f64> = barriers.windows(2).map(|w| w[0] - w[1]).collect();
    let orders: Vec<f64> = d.windows(2).map(|w| (w[0] / w[1]).abs().log2()).collect();
    println!("successive differences {d:?}, observed orders {orders:.2?}");
    assert!(
        d.windows(2).all(|w| w[1].abs() < w[0].abs()),
        "differences must shrink: {d:?}"
    );
    let last = orders[orders.len() - 1];
    assert!((last - 4.0).abs() < 0.5, "observed orders {orders:?}");
}

#[test]
fn a_stored_path_restarts_the_band() {
    let dir = tmpdir("restart");
    let scene = write_scene(&dir, "switch.toml", SWITCH);
    let first = dir.join("first.h5");
    assert_eq!(
        neb(&[scene.to_str().unwrap(), "-o", first.to_str().unwrap()])
            .status
            .code(),
        Some(0)
    );
    let again = dir.join("again.h5");
    let restart = |scene: &Path| {
        neb(&[
            scene.to_str().unwrap(),
            "--initial",
            first.to_str().unwrap(),
            "-o",
            again.to_str().unwrap(),
        ])
    };
    let run = restart(&scene);
    common::assert_exit(&run, 0);
    let read = |p: &Path| {
        let f = hdf5::File::open(p).unwrap();
        (
            pellicle::files::h5::read_f64(&f, "saddle_energy").unwrap(),
            f.attr("iterations").unwrap().read_scalar::<u64>().unwrap(),
        )
    };
    let ((e1, it1), (e2, it2)) = (read(&first), read(&again));
    println!("first run {it1} iterations, restart {it2}");
    assert!(
        it2 * 10 < it1,
        "a converged band restarts converged: {it2} vs {it1} iterations"
    );
    assert!((e1 - e2).abs() <= 1e-9 * e1.abs());
    // a path of another discretization is refused
    let other = write_scene(&dir, "other.toml", &SWITCH.replace("n = 12", "n = 13"));
    let run = restart(&other);
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("another scene"));
    // a scene asking for another image count restarts with the stored band's,
    // and the report says so (it used to print the scene's count)
    let fewer = write_scene(
        &dir,
        "fewer.toml",
        &SWITCH.replace("images = 11", "images = 5"),
    );
    let run = restart(&fewer);
    assert_eq!(run.status.code(), Some(0));
    let stored = hdf5::File::open(&first)
        .unwrap()
        .dataset("images/image")
        .unwrap()
        .size();
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(
        text.contains(&format!("; {} images,", stored - 2)),
        "{stored} stored images: {text}"
    );
    // … but one of other moduli is a start (continuation in a modulus)
    let stiffer = write_scene(&dir, "stiffer.toml", &SWITCH.replace("T = 1.0", "T = 1.02"));
    let run = restart(&stiffer);
    common::assert_exit(&run, 0);
}

#[test]
fn a_pellicle_band_does_not_depend_on_the_thread_count() {
    let mut sc = switch_scene();
    sc.neb.settings.max_iter = 400;
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let model = Model::new(&sc);
                let a =
                    transition::endpoint(&sc, &model, &Guess::Twist(1.0), None::<Quiet>).unwrap();
                let b =
                    transition::endpoint(&sc, &model, &Guess::Twist(-1.0), None::<Quiet>).unwrap();
                transition::run(&sc, &model, &a, &b, None, &mut Silent)
                    .unwrap()
                    .band
            })
    };
    let bits = |b: &pellicle::numerics::neb::Band| {
        b.images
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect::<Vec<u64>>()
    };
    let one = bits(&run(1));
    // two and three threads take the images in turn in other ways
    assert_eq!(one, bits(&run(2)));
    assert_eq!(one, bits(&run(3)));
}

/// The default band's saddle is the minimum of family c. The map turning the cell
/// upside down and mirroring it, `(r, ψ, z)(v) ↦ (r(L0 − v), ψ(L0 − v) − ψ(L0),
/// L0 − δ − z(L0 − v))`, leaves the energy and preset b's ends unchanged on
/// knots symmetric about the middle; its fixed points have `ψ(L0) = 0`, and at one
/// that is a critical point of preset c the torque vanishes, so it is a critical
/// point of preset b as well (MODEL.md §6: c holds what b leaves free, `ψ(L0)`).
/// The band between the twins finds this S-shaped state as its saddle, so its
/// energy must equal the endpoint finder's family c minimum on the same knots:
/// the NEB checked against a minimization.
#[test]
fn the_default_saddle_is_the_minimum_of_family_c() {
    for n in [16usize, 24] {
        let sc = default_with(n);
        let t = common::band(&sc, "twist:2", "twist:-2");
        assert!(
            t.band.converged && t.saddle.is_first_order(),
            "{}",
            t.band.reason
        );
        let text = sc.source.replace("preset = \"b\"", "preset = \"c\"");
        let c_scene = Scene::from_toml(&text, "c", "test").unwrap();
        let c_model = Model::new(&c_scene);
        let c =
            transition::endpoint(&c_scene, &c_model, &Guess::Twist(1.0), None::<Quiet>).unwrap();
        assert!(c.relaxation.is_minimum());
        // the saddle's end rotation, the last ψ coefficient
        let model = Model::new(&sc);
        let psi = model.dofs().field(&t.band.images[t.saddle.image], 1);
        let end_rotation = *psi.last().unwrap();
        println!(
            "n = {n}: saddle {:.13}, family c minimum {:.13}, saddle ψ(L0) = {end_rotation:.2e}",
            t.saddle.energy, c.relaxation.energy
        );
        assert!(
            (t.saddle.energy - c.relaxation.energy).abs() <= 1e-12 * c.relaxation.energy,
            "n = {n}"
        );
        assert!(end_rotation.abs() < 1e-10, "ψ(L0) = {end_rotation}");
    }
}

/// The whole `neb` job (endpoints relaxed at the same time, the band, the
/// refinement, the barrier estimate with its parallel parts and, with two
/// threads, its start relaxed on the bisected knots beside the band, the
/// checks and the estimate side by side, the images sampled in parallel)
/// writes the same numbers to the bit with one thread as with two.
#[test]
fn the_whole_neb_job_does_not_depend_on_the_thread_count() {
    let dir = common::tmpdir("threads");
    let run = |threads: usize| {
        let out = dir.join(format!("t{threads}.h5"));
        let config = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml");
        let o = common::bin()
            .args(["neb", config, "-o"])
            .arg(&out)
            .env("RAYON_NUM_THREADS", threads.to_string())
            .output()
            .unwrap();
        common::assert_exit(&o, 0);
        out
    };
    let (one, two) = (run(1), run(2));
    let (f1, f2) = (
        hdf5::File::open(&one).unwrap(),
        hdf5::File::open(&two).unwrap(),
    );
    let data = |f: &hdf5::File, name: &str| -> Vec<u64> {
        let v: Vec<f64> = f.dataset(name).unwrap().read_raw().unwrap();
        v.iter().map(|x| x.to_bits()).collect()
    };
    let attr = |f: &hdf5::File, name: &str| -> u64 {
        f.attr(name)
            .unwrap()
            .read_scalar::<f64>()
            .unwrap()
            .to_bits()
    };
    for name in [
        "saddle_energy",
        "forward_barrier",
        "barrier_error_estimate",
        "bisected_forward_barrier",
    ] {
        assert_eq!(attr(&f1, name), attr(&f2, name), "{name}");
    }
    assert_eq!(f1.dataset("images/image").unwrap().size(), 17);
    for name in [
        "images/coefficients/r",
        "images/coefficients/psi",
        "images/kappa1",
        "images/energy",
    ] {
        assert_eq!(data(&f1, name), data(&f2, name), "{name}");
    }
    for name in ["path/energy", "path/profile_energy", "saddle/unstable_mode"] {
        assert_eq!(data(&f1, name), data(&f2, name), "{name}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
