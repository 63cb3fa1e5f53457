//! `pellicle converge` on a scene with `discretization.n_u` (shapes without
//! axial symmetry): the knob `n_u` on the small bent scene of
//! `tests/common` (`small_bent`: n = n_u = 8) against separate `pellicle
//! relax` runs of its levels, its observed order against the cubic splines'
//! 4, each level's finer rule as `relax` stores it; and the refusals by name
//! (knob `n_u` on an axisymmetric scene, `p` on a 2-D one).

mod common;

use std::path::Path;

fn f64s(g: &hdf5::Group, name: &str) -> Vec<f64> {
    g.dataset(name).unwrap().read_raw().unwrap()
}

/// `relax` of the small bent scene at `n_u` from the study's start (the
/// scene's `neb.from`, `twist:2`): a certified minimum (exit 0); its energy,
/// its stored finer rule's relative difference and its turned one.
fn relaxed(dir: &Path, small: &str, n_u: usize) -> (f64, f64, f64) {
    let scene = dir.join(format!("small-{n_u}.toml"));
    std::fs::write(
        &scene,
        small.replace("\nn_u = 8\n", &format!("\nn_u = {n_u}\n")),
    )
    .unwrap();
    let out = dir.join(format!("relax-{n_u}.h5"));
    common::success_stdout(&common::run_to(
        &["relax", scene.to_str().unwrap(), "--guess", "twist:2"],
        &out,
    ));
    let f = hdf5::File::open(&out).unwrap();
    let energy = f.attr("energy").unwrap().read_scalar::<f64>().unwrap();
    let around = f.group("around").unwrap();
    let attr = |name: &str| around.attr(name).unwrap().read_scalar::<f64>().unwrap();
    (
        energy,
        attr("finer_rule_relative_difference"),
        attr("turned_relative_difference"),
    )
}

/// `converge --job relax --knobs n_u` on the small bent scene (n = 8): exit
/// 0; levels n_u = 8, 16, 32, 64, each the energy of a separate `relax` of
/// that scene from `twist:2` (1e-12 relative) and each its stored finer
/// rule's relative difference (to 1e-12: both are differences of the same
/// energies, about 5e-8 here); the observed order from n_u = 16, 32, 64 within
/// 0.75 of 4 (the energy of cubic splines errs by O(h_u⁴); measured 4.45,
/// the coarser triple 8, 16, 32 reads 5.6: the levels approach the asymptotic
/// range from above), the Richardson reference below the finest level by less
/// than the finest difference, each error the distance to it; the table and
/// the CSV carry the finer rule and the turned difference (the CSV's last
/// two columns), each level's turned difference as `relax` stores it (1e-12;
/// below 1e-3: the bent minimum is resolved around the cell at every level).
#[test]
fn converge_n_u_on_a_2d_scene_matches_separate_relax_runs() {
    let dir = common::tmpdir("cli-surface-converge");
    let scene = common::small_bent(&dir, "");
    let small = std::fs::read_to_string(&scene).unwrap();
    let stem = dir.join("study");
    let stdout = common::success_stdout(&common::run_to(
        &[
            "converge",
            scene.to_str().unwrap(),
            "--job",
            "relax",
            "--knobs",
            "n_u",
        ],
        &stem,
    ));
    println!("{stdout}");
    assert!(stdout.contains("| finer rule | turned |"), "{stdout}");
    assert_eq!(
        stdout.lines().filter(|l| l.starts_with("| n_u |")).count(),
        4
    );
    let f = hdf5::File::open(stem.with_extension("h5")).unwrap();
    assert_eq!(f.member_names().unwrap(), ["n_u"]);
    let g = f.group("n_u").unwrap();
    assert_eq!(f64s(&g, "value"), [8.0, 16.0, 32.0, 64.0]);
    let (energies, rules, turned) = (
        f64s(&g, "quantity"),
        f64s(&g, "finer_rule_relative_difference"),
        f64s(&g, "turned_relative_difference"),
    );
    for (k, n_u) in [8, 16, 32, 64].into_iter().enumerate() {
        let (e, rule, turn) = relaxed(&dir, &small, n_u);
        assert!(
            (turned[k] - turn).abs() <= 1e-12 && turn < 1e-3,
            "n_u = {n_u}: turned {} vs {turn}",
            turned[k]
        );
        println!(
            "n_u = {n_u}: relax {e} {rule:e}, converge {} {:e}",
            energies[k], rules[k]
        );
        assert!(
            (energies[k] - e).abs() <= 1e-12 * e,
            "n_u = {n_u}: {} vs {e}",
            energies[k]
        );
        assert!(
            (rules[k] - rule).abs() <= 1e-12,
            "n_u = {n_u}: {} vs {rule}",
            rules[k]
        );
        assert!(rules[k] > 0.0 && rules[k] < 1e-3);
    }
    let order: f64 = g.attr("observed_order").unwrap().read_scalar().unwrap();
    assert!((order - 4.0).abs() <= 0.75, "observed order {order}");
    assert_eq!(
        pellicle::files::h5::read_str(&g, "reference_kind").unwrap(),
        "richardson"
    );
    let reference: f64 = g.attr("reference").unwrap().read_scalar().unwrap();
    let finest = energies[3];
    assert!(reference < finest && finest - reference < energies[2] - finest);
    for (q, e) in energies.iter().zip(f64s(&g, "error")) {
        assert!((e - (q - reference).abs()).abs() <= 1e-15 * q, "{q}: {e}");
    }
    let csv = std::fs::read_to_string(stem.with_extension("csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .ends_with(",reference_kind,finer_rule_relative_difference,turned_relative_difference"));
    for ((line, rule), turn) in lines.zip(&rules).zip(&turned) {
        let mut fields = line.rsplit(',');
        let last: f64 = fields.next().unwrap().parse().unwrap();
        let before: f64 = fields.next().unwrap().parse().unwrap();
        assert_eq!((before, last), (*rule, *turn), "{line}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The knobs a scene does not take are refused by name before any level
/// runs, exit 1, no file written: `n_u` on the axisymmetric default scene
/// (naming the knob and `discretization.n_u`), `p` on a 2-D scene; an
/// axisymmetric study's CSV has no finer-rule column.
#[test]
fn knobs_a_scene_does_not_take_are_refused_by_name() {
    let dir = common::tmpdir("cli-surface-converge-refused");
    let stem = dir.join("study");
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml");
    let run = common::run_to(&["converge", default, "--knobs", "q,n_u"], &stem);
    let e = common::assert_exit(&run, 1);
    assert!(
        e.contains("knob `n_u`") && e.contains("discretization.n_u"),
        "{e}"
    );
    assert!(!stem.with_extension("h5").exists());
    let scene = common::small_bent(&dir, "");
    let run = common::run_to(
        &["converge", scene.to_str().unwrap(), "--knobs", "q,p"],
        &stem,
    );
    let e = common::assert_exit(&run, 1);
    assert!(
        e.contains("knob `p`") && e.contains("discretization.n_u"),
        "{e}"
    );
    assert!(!stem.with_extension("csv").exists());
    common::success_stdout(&common::run_to(
        &["converge", default, "--knobs", "q"],
        &stem,
    ));
    let csv = std::fs::read_to_string(stem.with_extension("csv")).unwrap();
    assert!(!csv.contains("finer_rule"), "{csv}");
    let f = hdf5::File::open(stem.with_extension("h5")).unwrap();
    assert!(!f
        .group("q")
        .unwrap()
        .link_exists("finer_rule_relative_difference"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--job neb` runs the 2-D band at every level and fails the study, naming
/// the level, where a level's band does not end at first-order saddles: on
/// the small bent scene the loosest force tolerance of knob `tol`, 1e-2,
/// leaves the band near a saddle of the 2-D Hessian with two negative
/// eigenvalues (exit 1, no file written). (A passing 2-D band study is not
/// tested here: on this scene the `images` study's bands take about 15 to 35 s
/// each, and its 11-image band stalls; `q = 5` also ends at a second-order
/// saddle.)
#[test]
fn a_2d_band_level_without_a_first_order_saddle_fails_the_study_by_name() {
    let dir = common::tmpdir("cli-surface-converge-neb");
    let scene = common::small_bent(&dir, "");
    let stem = dir.join("study");
    let run = common::run_to(
        &[
            "converge",
            scene.to_str().unwrap(),
            "--job",
            "neb",
            "--knobs",
            "tol",
        ],
        &stem,
    );
    let e = common::assert_exit(&run, 1);
    assert!(
        e.contains("tol = 0.01: the 2-D band did not find first-order saddles"),
        "{e}"
    );
    assert!(!stem.with_extension("h5").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
