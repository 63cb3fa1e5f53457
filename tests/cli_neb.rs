//! `pellicle neb` through the binary: exit 3 for a converged band whose
//! highest image is not a first-order saddle, the refusal of an endpoint that
//! is not a minimum, `--adapt TOL --max-n N` from the command line, and what
//! `--checkpoint FILE` writes.

mod common;
use common::contents::{contents, differences};
use common::{assert_exit, bin, tmpdir, Pause};
use pellicle::files::checkpointfile::{self, Job};
use std::path::Path;
use std::process::Stdio;

const DEFAULT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml");

/// The default scene with `(from, to)` replacements of its text, written to
/// `dir/name`.
fn scene(dir: &Path, name: &str, edits: &[(&str, &str)]) -> std::path::PathBuf {
    let mut text = std::fs::read_to_string(DEFAULT).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The negative eigenvalues of the dense Hessian of the image `k` of the
/// path file `path` (from its stored scene and coefficients), and its energy.
fn image(path: &Path, k: usize) -> (usize, f64) {
    let f = hdf5::File::open(path).unwrap();
    let sc = pellicle::files::h5::stored_scene(&f, path, "stored").unwrap();
    let model = pellicle::model::Model::new(&sc);
    let images = pellicle::files::pathfile::read_band(path, &sc, &model).unwrap();
    let (e, _, h) = model.landscape().hessian(&images[k]).unwrap();
    let eig = nalgebra::SymmetricEigen::new(h.to_dense()).eigenvalues;
    (eig.iter().filter(|l| **l < 0.0).count(), e)
}

/// Without the band's perturbation the band between the mirror twins stays in
/// their mirror-symmetric subspace (README, Transition paths), where it can
/// only find the untwisted compressed state: it converges there, and `neb`
/// exits 3 with its warning and writes the file. The highest image is that
/// state (its energy the closed form `ρ 2πR0 L0 K_rod/2 (δ/L0)²`) with
/// several negative Hessian eigenvalues, counted here from its coefficients.
#[test]
fn neb_exits_3_when_the_band_converges_to_a_saddle_that_is_not_first_order() {
    let dir = tmpdir("cli-neb-3");
    let sc = scene(
        &dir,
        "symmetric.toml",
        &[
            ("perturbation = 0.05", "perturbation = 0.0"),
            ("images = 15", "images = 3"),
        ],
    );
    let out = dir.join("path.h5");
    let run = bin()
        .arg("neb")
        .arg(&sc)
        .args(["--no-estimate", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = assert_exit(&run, 3);
    assert!(
        stderr.contains("a saddle of the path is not first order"),
        "{stderr}"
    );
    let f = hdf5::File::open(&out).unwrap();
    assert_eq!(f.attr("converged").unwrap().read_scalar::<u8>().unwrap(), 1);
    let k = f
        .attr("image_max_index")
        .unwrap()
        .read_scalar::<u64>()
        .unwrap() as usize;
    let (negative, e) = image(&out, k);
    let compressed = 2.0 * std::f64::consts::PI * 1.0 * 4.0 * 50.0 * (0.5f64 / 4.0).powi(2);
    println!("highest image {k}: E = {e:.10} (compressed {compressed:.10}), {negative} negative eigenvalues");
    assert!(negative >= 2, "{negative}");
    assert!(
        (e - compressed).abs() < 1e-8 * compressed,
        "{e} against {compressed}"
    );
}

/// An endpoint that relaxes to a critical point that is not a minimum (the
/// compressed state) is refused: exit 1, one line naming it and its smallest
/// Hessian eigenvalue, no path file written and the old one untouched.
#[test]
fn neb_refuses_an_endpoint_that_is_not_a_minimum() {
    let dir = tmpdir("cli-neb-endpoint");
    let sc = scene(
        &dir,
        "compressed.toml",
        &[("from = \"twist:2\"", "from = \"compressed\"")],
    );
    let out = dir.join("path.h5");
    std::fs::write(&out, "old").unwrap();
    let run = bin()
        .arg("neb")
        .arg(&sc)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = assert_exit(&run, 1);
    assert!(
        stderr.contains("endpoint `compressed` is not a minimum")
            && stderr.contains("smallest Hessian eigenvalue -"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
    assert!(!dir.join("path.checkpoint.h5").exists());
}

/// `neb --adapt TOL --max-n N`: with a cap the endpoints' refinement cannot
/// meet (1e-6 by 24 coefficients) the job stops before the band (exit 1, the
/// cap named, nothing written); where the endpoints meet it but the barrier
/// does not (1e-5 by 24) the last level's band is written with exit 2 and a
/// warning naming the cap; under a cap of 64 it adapts (more than 16
/// and at most 64 coefficients, the knots stored in the path file's scene),
/// the barrier's estimated error is at most the tolerance and the barrier
/// within twice that of the band on 128 uniform spans.
#[test]
fn neb_adapt_and_max_n_from_the_command_line() {
    let dir = tmpdir("cli-neb-adapt");
    let out = dir.join("path.h5");
    let adapt = |tol: &str, cap: &str| {
        bin()
            .args(["neb", DEFAULT, "--adapt", tol, "--max-n", cap, "-o"])
            .arg(&out)
            .output()
            .unwrap()
    };
    let stderr = assert_exit(&adapt("1e-6", "24"), 1);
    assert!(
        stderr.contains("--adapt: endpoint") && stderr.contains("more than the cap 24"),
        "{stderr}"
    );
    assert!(!out.exists());
    // the endpoints meet 1e-5 under the cap, the barrier does not: the band
    // on the last level is written, exit 2
    let stderr = assert_exit(&adapt("1e-5", "24"), 2);
    assert!(
        stderr.contains("the refinement stopped short of its tolerance")
            && stderr.contains("more than the cap 24"),
        "{stderr}"
    );
    let f = hdf5::File::open(&out).unwrap();
    let n = f
        .group("spline")
        .unwrap()
        .attr("n")
        .unwrap()
        .read_scalar::<u64>()
        .unwrap();
    assert!(n > 16 && n <= 24, "n = {n}");
    drop(f);
    assert_exit(&adapt("1e-5", "64"), 0);
    let f = hdf5::File::open(&out).unwrap();
    let n = f
        .group("spline")
        .unwrap()
        .attr("n")
        .unwrap()
        .read_scalar::<u64>()
        .unwrap();
    let sc = pellicle::files::h5::stored_scene(&f, &out, "stored").unwrap();
    let read = |a: &str| f.attr(a).unwrap().read_scalar::<f64>().unwrap();
    let (barrier, estimate) = (read("forward_barrier"), read("barrier_error_estimate"));
    let knots: Vec<f64> = f.dataset("spline/knots").unwrap().read_raw().unwrap();
    let model = pellicle::model::Model::new(&sc);
    assert_eq!(model.basis().knots.knots, knots, "the stored scene's knots");
    let fine = common::band(&common::default_scene(131), "twist:2", "twist:-2");
    let reference = fine.saddle.energy - fine.band.energies[0];
    println!(
        "n = {n}: barrier {barrier:.10}, estimated error {estimate:.1e}; n = 131: {reference:.10}"
    );
    assert!(n > 16 && n <= 64, "n = {n}");
    assert!(estimate <= 1e-5, "{estimate}");
    assert!(
        (barrier - reference).abs() <= 2e-5 * reference,
        "{barrier} against {reference}"
    );
}

/// `neb --checkpoint FILE` stopped by SIGTERM at a band iteration writes its
/// checkpoint there (not at the output's default beside it): the job as
/// given — the scene's text, the output and the saved shapes by absolute
/// path, whether it estimates — and the band's state at that iteration;
/// `--resume FILE` removes it and ends at the uninterrupted job's path file.
#[test]
fn neb_checkpoint_writes_the_job_at_the_path_named() {
    let dir = tmpdir("cli-neb-checkpoint");
    // two saved shapes as the endpoints, named relative to the job's folder
    for (g, name) in [("twist:2", "a.h5"), ("twist:-2", "b.h5")] {
        let run = bin()
            .args(["relax", DEFAULT, "--guess", g, "--no-estimate", "-o", name])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert_exit(&run, 0);
    }
    let reference = dir.join("reference.h5");
    let job = |out: &str, checkpoint: Option<&str>| {
        let mut c = bin();
        c.args(["neb", DEFAULT, "--from", "a.h5", "--to", "b.h5", "-o", out])
            .current_dir(&dir);
        if let Some(ck) = checkpoint {
            c.args(["--checkpoint", ck]);
        }
        c
    };
    assert_exit(&job(reference.to_str().unwrap(), None).output().unwrap(), 0);
    let pause = Pause::new(&dir, "pause");
    let mut child = pause
        .at(&mut job("out/path.h5", Some("saved/ck.h5")), "top:5")
        .env("RAYON_NUM_THREADS", "2")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    pause.wait(&mut child);
    pause.signal(&mut child, libc::SIGTERM, 1);
    pause.go();
    let stderr = assert_exit(&common::finished(child), 4);
    let ck = dir.join("saved/ck.h5");
    assert!(
        stderr.contains(&format!("pellicle neb --resume {}", "saved/ck.h5")),
        "{stderr}"
    );
    assert!(!dir.join("out/path.checkpoint.h5").exists() && !dir.join("out/path.h5").exists());
    let c = checkpointfile::read(&ck).unwrap();
    let Job::Neb(j) = &c.job else {
        panic!("a neb job")
    };
    assert_eq!(j.scene, std::fs::read_to_string(DEFAULT).unwrap());
    assert_eq!(j.output, dir.join("out/path.h5"));
    assert_eq!(j.from.as_deref(), Some(dir.join("a.h5").as_path()));
    assert_eq!(j.to.as_deref(), Some(dir.join("b.h5").as_path()));
    assert!(j.initial.is_none() && j.estimate);
    assert_eq!(
        c.current.as_ref().map(|s| s.iteration),
        Some(4),
        "the state at the fifth top"
    );
    assert_eq!(c.threads, 2);
    // resumed from elsewhere: the absolute paths hold
    let run = bin().arg("neb").arg("--resume").arg(&ck).output().unwrap();
    assert_exit(&run, 0);
    assert!(!ck.exists(), "the resumed job removes its checkpoint");
    let diff = differences(
        &contents(&reference),
        &contents(&dir.join("out/path.h5")),
        |k| k.ends_with("/seconds") || k.contains("/seconds@"),
    );
    assert!(diff.is_empty(), "{:?}", &diff[..diff.len().min(3)]);
}
