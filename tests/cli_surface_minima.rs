//! `pellicle minima` on scenes with `discretization.n_u` (issue 40): the
//! minima of the 2-D model from guesses, mirror images and deflation, each
//! resolved on the finer rule and turned, grouped by the mirror and (where
//! the actuation does not depend on `u`) by turns about the axis; the bands
//! between neighbours, and the states and bands set aside as unresolved.

mod common;

use pellicle::jobs::guess::Guess;
use pellicle::jobs::surface::{self, SurfaceGuess};
use pellicle::model::surface::SurfaceModel;
use pellicle::scene::Scene;

fn f64s(f: &hdf5::File, name: &str) -> Vec<f64> {
    f.dataset(name).unwrap().read_raw().unwrap()
}

/// The root attribute `name` of `f` as text.
fn text(f: &hdf5::File, name: &str) -> String {
    f.attr(name)
        .unwrap()
        .read_scalar::<hdf5::types::VarLenUnicode>()
        .unwrap()
        .to_string()
}

/// The saddle energy a path file stores (`saddle` attribute `energy`).
fn saddle_energy(path: &std::path::Path) -> f64 {
    let f = hdf5::File::open(path).unwrap();
    f.group("saddle")
        .unwrap()
        .attr("energy")
        .unwrap()
        .read_scalar()
        .unwrap()
}

/// Minimum `k`'s full coefficient arrays `[r, ψ, z]` in the network file.
fn coefficients(f: &hdf5::File, surface: &SurfaceModel, k: usize) -> [Vec<f64>; 3] {
    let per = surface.n_u() * surface.n_v();
    ["r", "psi", "z"].map(|name| {
        f64s(f, &format!("minima/coefficients/{name}"))[k * per..(k + 1) * per].to_vec()
    })
}

/// The energy the 2-D `relax` reaches from `guess` (a certified minimum).
fn relaxed(scene: &Scene, guess: SurfaceGuess) -> (f64, [Vec<f64>; 3]) {
    let r = surface::relax(scene, &guess).unwrap();
    assert!(r.is_minimum(), "{guess}");
    (r.relaxation.energy, r.surface.coefficients(&r.relaxation.x))
}

/// `minima` on `scene` with `args` (one deflation round): its network file
/// and stderr.
fn minima(scene: &std::path::Path, args: &[&str], out: &std::path::Path) -> (hdf5::File, String) {
    let mut all = vec![
        "minima",
        scene.to_str().unwrap(),
        "--rounds",
        "1",
        "--quiet",
        "1",
    ];
    all.extend(args);
    let run = common::run_to(&all, out);
    let stdout = common::success_stdout(&run);
    println!("{stdout}");
    (
        hdf5::File::open(out).unwrap(),
        String::from_utf8_lossy(&run.stderr).to_string(),
    )
}

/// The small bent scene (n = n_u = 8): the bent twisted cell and its mirror
/// twin, one class under the mirror (u → −u leaves `cos(u/R0)` alone), both
/// at the energy of the 2-D `relax` (1e-10) and resolved (finer rule and
/// turn within 1e-3); one is the other with its rings reflected
/// (coefficient `k` from `−k − p − 1` mod `n_u`, `ψ` negated; 1e-6). The
/// states deflation finds that the mesh around the cell does not resolve
/// are set aside by name, and so is the band between the twins (it passes
/// them): no edge is stored.
#[test]
fn the_bent_cell_and_its_mirror_twin_are_one_class_and_unresolved_states_are_set_aside() {
    let dir = common::tmpdir("cli-surface-minima-bent");
    let small = common::small_bent(&dir, "");
    let (f, stderr) = minima(&small, &["--neighbours", "1"], &dir.join("net.h5"));
    let scene = Scene::load(&small).unwrap();
    let surface = SurfaceModel::new(&scene).unwrap();
    let twist = SurfaceGuess::Axisymmetric("twist:2".parse::<Guess>().unwrap());
    let (energy, _) = relaxed(&scene, twist);
    let e = f64s(&f, "minima/energy");
    assert_eq!(e.len(), 2, "{e:?}");
    for x in &e {
        assert!((x - energy).abs() <= 1e-10 * energy, "{x} vs {energy}");
    }
    assert_eq!(f64s(&f, "minima/class"), [0.0, 0.0]);
    assert_eq!(text(&f, "symmetries"), "mirror");
    for name in [
        "finer_rule_relative_difference",
        "turned_relative_difference",
    ] {
        let d = f64s(&f, &format!("minima/{name}"));
        assert!(d.iter().all(|d| *d <= 1e-3), "{name}: {d:?}");
    }
    let (a, b) = (coefficients(&f, &surface, 0), coefficients(&f, &surface, 1));
    let (n_u, p) = (surface.n_u(), 3);
    let mut worst: f64 = 0.0;
    for fld in 0..3 {
        let sign = if fld == 1 { -1.0 } else { 1.0 };
        for (ra, rb) in a[fld].chunks(n_u).zip(b[fld].chunks(n_u)) {
            for k in 0..n_u {
                let reflected = sign * ra[(2 * n_u - k - p - 1) % n_u];
                worst = worst.max((reflected - rb[k]).abs() / (1.0 + rb[k].abs()));
            }
        }
    }
    assert!(
        worst < 1e-6,
        "the twins differ from each other's reflection by {worst:.1e}"
    );
    assert!(
        stderr.contains("is set aside: not resolved by the mesh around the cell"),
        "{stderr}"
    );
    assert!(
        stderr.contains("band 0 - 1 passes a state the rule or the mesh does not resolve"),
        "{stderr}"
    );
    assert!(!f.link_exists("edges"));
}

/// The compressed cylinder of family c past its mode-1 onset (δ = 0.05, n_u
/// = 8): every rotation about the axis is a symmetry, so the buckles grown
/// along mode 1 both ways (one the other turned by half the circumference,
/// as the library's relaxations show: a cyclic shift by n_u/2, 1e-6) are
/// one minimum with its turned copies counted, at the 2-D `relax`'s energy;
/// the saddles deflation finds between the mesh's pinned copies are copies
/// too, so no other critical point is listed.
#[test]
fn turned_copies_of_the_buckled_cylinder_are_one_minimum() {
    let dir = common::tmpdir("cli-surface-minima-orbit");
    let scene_file = dir.join("cylinder.toml");
    std::fs::write(
        &scene_file,
        "name = \"cylinder\"\n[geometry]\nR0 = 1.0\nL0 = 4.0\n[moduli]\nrho = 1.0\nK_rod = 100.0\nK_con = 100.0\nB1 = 1.0\nB2 = 2.0\nT = 1.0\nB_con = 1.0\n\
         [boundary]\npreset = \"c\"\ndelta = 0.05\n[discretization]\nn = 16\np = 3\nn_u = 8\n[output]\nsamples_v = 21\nsamples_u = 9\n[neb]\nmetric = \"l2\"\n",
    )
    .unwrap();
    let (f, _) = minima(
        &scene_file,
        &["--neighbours", "0", "--guesses", "mode:1:0.05,mode:1:-0.05"],
        &dir.join("net.h5"),
    );
    let scene = Scene::load(&scene_file).unwrap();
    let mode = |a: f64| SurfaceGuess::Mode {
        m: 1,
        amplitude: a,
        base: "compressed".parse().unwrap(),
    };
    let (energy, up) = relaxed(&scene, mode(0.05));
    let (other, down) = relaxed(&scene, mode(-0.05));
    assert!((energy - other).abs() <= 1e-10 * energy);
    let n_u = 8;
    let mut worst: f64 = 0.0;
    for (fu, fd) in up.iter().zip(&down) {
        for (ru, rd) in fu.chunks(n_u).zip(fd.chunks(n_u)) {
            for k in 0..n_u {
                worst = worst.max((ru[(k + n_u / 2) % n_u] - rd[k]).abs());
            }
        }
    }
    assert!(
        worst < 1e-6,
        "the two buckles are not turned copies: {worst:.1e}"
    );
    let e = f64s(&f, "minima/energy");
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(
        (e[0] - energy).abs() <= 1e-10 * energy,
        "{} vs {energy}",
        e[0]
    );
    assert!(f64s(&f, "minima/turned_copies")[0] >= 1.0);
    assert_eq!(text(&f, "symmetries"), "mirror,turn");
    assert!(!f.link_exists("saddles"));
}

/// The default scene on the surface model (n = n_u = 8, 5 images): the two
/// twisted minima (axisymmetric, so turned they keep their energy to
/// rounding) and the band between them, which stays axisymmetric: its
/// saddle and barriers are those of the axisymmetric band run without the
/// symmetry-breaking perturbation (1e-9 relative; both pass the straight
/// cylinder, not a first-order saddle, and say so). `neb --network` on the
/// network file runs its lowest path from the stored band: the same saddle
/// (1e-12) after no band iteration, exit 3 as for any band through a
/// higher-order saddle; the axisymmetric scene refuses the 2-D network
/// naming `n_u`, and the 2-D scene refuses a network of another scene.
#[test]
fn the_band_between_the_twisted_twins_in_2d_is_the_axisymmetric_band() {
    let dir = common::tmpdir("cli-surface-minima-default");
    let base = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/default.toml"),
    )
    .unwrap()
    .replace("n = 16", "n = 8")
    .replace("images = 15", "images = 5")
    .replace("samples_v = 201", "samples_v = 21")
    .replace("samples_u = 65", "samples_u = 9");
    let axial = dir.join("axial.toml");
    std::fs::write(
        &axial,
        base.replace("perturbation = 0.05", "perturbation = 0.0"),
    )
    .unwrap();
    let around = dir.join("around.toml");
    std::fs::write(&around, base.replace("n = 8", "n = 8\nn_u = 8")).unwrap();
    let (f, _) = minima(
        &around,
        &["--guesses", "twist:2,twist:-2"],
        &dir.join("net.h5"),
    );
    let path = dir.join("axial.h5");
    let run = common::run_to(&["neb", axial.to_str().unwrap(), "--no-estimate"], &path);
    common::assert_exit(&run, 3);
    let saddle = saddle_energy(&path);
    let turned = f64s(&f, "minima/turned_relative_difference");
    assert!(turned.iter().all(|d| *d < 1e-12), "{turned:?}");
    let top = f64s(&f, "edges/saddle_energy");
    assert_eq!(top.len(), 1, "{top:?}");
    assert!(
        (top[0] - saddle).abs() <= 1e-9 * saddle,
        "{} vs {saddle}",
        top[0]
    );
    assert_eq!(f64s(&f, "edges/first_order"), [0.0]);
    assert_eq!(f64s(&f, "tree/energy"), top);
    let net = dir.join("net.h5");
    let through = dir.join("through.h5");
    let n = net.to_str().unwrap();
    let run = common::run_to(&["neb", around.to_str().unwrap(), "--network", n], &through);
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    common::assert_exit(&run, 3);
    assert!(stdout.contains("converged after 0 iterations"), "{stdout}");
    let again = saddle_energy(&through);
    assert!(
        (again - top[0]).abs() <= 1e-12 * top[0],
        "{again} vs {}",
        top[0]
    );
    let refused = dir.join("refused.h5");
    let run = common::run_to(&["neb", axial.to_str().unwrap(), "--network", n], &refused);
    let e = common::assert_exit(&run, 1);
    assert!(e.contains("another scene") && e.contains("n_u"), "{e}");
    let bent = common::small_bent(&dir, "");
    let run = common::run_to(&["neb", bent.to_str().unwrap(), "--network", n], &refused);
    let e = common::assert_exit(&run, 1);
    assert!(e.contains("another scene"), "{e}");
    assert!(!refused.exists());
}

/// Bad 2-D guesses are refused naming the guess, and a band metric the 2-D
/// band does not take naming `neb.metric` (where bands are asked for),
/// before any work.
#[test]
fn a_bad_2d_guess_or_band_metric_is_refused_by_name() {
    let dir = common::tmpdir("cli-surface-minima-refuse");
    let small = common::small_bent(&dir, "");
    let out = dir.join("net.h5");
    let run = common::run_to(
        &[
            "minima",
            small.to_str().unwrap(),
            "--guesses",
            "twist:2,mode:0:0.1",
        ],
        &out,
    );
    let e = common::assert_exit(&run, 1);
    assert!(e.contains("mode:0:0.1") && e.contains("integer ≥ 1"), "{e}");
    let text = std::fs::read_to_string(&small)
        .unwrap()
        .replace("metric = \"l2\"", "metric = \"euclidean\"");
    let euclidean = dir.join("euclidean.toml");
    std::fs::write(&euclidean, text).unwrap();
    let run = common::run_to(&["minima", euclidean.to_str().unwrap()], &out);
    let e = common::assert_exit(&run, 1);
    assert!(e.contains("`neb.metric`"), "{e}");
    assert!(!out.exists());
}
