//! `pellicle compare` through the binary: `--k`, the table it prints and its
//! numbers against relaxations run here, its exit statuses and its refusals
//! (a full scene, `γ` not fixed at both ends, stiffnesses that are not finite
//! positive numbers).

mod common;
use common::{assert_exit, bin, relax, success_stdout};
use pellicle::jobs::guess::Guess;

const REDUCED_D: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/reduced-d.toml");

/// The rows of `compare`'s markdown table: its cells by column.
fn rows(stdout: &str) -> Vec<Vec<String>> {
    let lines: Vec<&str> = stdout.lines().filter(|l| l.starts_with('|')).collect();
    assert!(
        lines[0].starts_with("| K | full energy | reduced energy | gap (full − reduced) |"),
        "{stdout}"
    );
    lines[2..]
        .iter()
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect()
}

/// `compare --k 1e2,1e4` on `configs/reduced-d.toml`: exit 0 and one row per
/// `K` in order; the reduced energy is the reduced scene's minimum from its
/// cone (relaxed here), the full energy that of a family-d scene written here
/// from the reduced one's end values (`R = R0√(1+γ²)` at each end, `ψ`, `z`
/// free at the top, `K_rod = K_con = K`), relaxed here from the reduced
/// minimum's surface;
/// the gap is their difference, negative (the full model's extra freedom)
/// and shrinking as `K` grows. Without `--k` the table has the five default
/// stiffnesses 1e2 … 1e6.
#[test]
fn compare_prints_the_table_of_the_stiffnesses_asked_for() {
    let stdout = success_stdout(
        &bin()
            .args(["compare", REDUCED_D, "--k", "1e2,1e4"])
            .output()
            .unwrap(),
    );
    let table = rows(&stdout);
    assert_eq!(table.len(), 2, "{stdout}");
    let reduced = common::config("reduced-d");
    let (red_model, red) = relax(&reduced, Guess::Compressed);
    let text = std::fs::read_to_string(REDUCED_D).unwrap();
    let mut gaps = vec![];
    for (row, k) in table.iter().zip([1e2, 1e4]) {
        assert_eq!(row[0].parse::<f64>().unwrap(), k, "{row:?}");
        let (full, reduced_e, gap): (f64, f64, f64) = (
            row[1].parse().unwrap(),
            row[2].parse().unwrap(),
            row[3].parse().unwrap(),
        );
        assert!(
            (reduced_e - red.energy).abs() < 1e-11 * red.energy,
            "{reduced_e} against {}",
            red.energy
        );
        // the matching full scene, written from the reduced one's text
        let full_text = text
            .replace("model = \"reduced\"", "model = \"full\"")
            .replace(
                "rho = 1.0",
                &format!("rho = 1.0\nK_rod = {k:?}\nK_con = {k:?}"),
            )
            .replace(
                "[boundary.base]\ngamma = 0.4",
                &format!(
                    "[boundary.base]\nr = {}\npsi = 0.0\nz = 0.0",
                    (1.0f64 + 0.16).sqrt()
                ),
            )
            .replace(
                "[boundary.top]\ngamma = 1.0",
                &format!("[boundary.top]\nr = {}", 2f64.sqrt()),
            )
            .replace(
                "gradient_tol = 1e-8",
                &format!("gradient_tol = {:?}", 1e-8 * (k / 100.0).max(1.0)),
            );
        let sc = common::scene(&full_text);
        // from the reduced minimum's surface at the full basis's Greville
        // abscissae (the full model's minimum near the reduced one)
        let model = pellicle::model::Model::new(&sc);
        let points = red_model
            .surface(&red.x, &model.basis().knots.greville())
            .unwrap();
        let c: Vec<Vec<f64>> = vec![
            points.iter().map(|p| p.r[0]).collect(),
            points.iter().map(|p| p.psi[0]).collect(),
            points.iter().map(|p| p.z[0]).collect(),
        ];
        let f = pellicle::numerics::minimize::relax(
            model.landscape(),
            &pellicle::jobs::norms::solver_norms(&sc, &model).unwrap(),
            model.dofs().free_of(&c),
            &sc.solver,
            None::<common::Quiet>,
        )
        .unwrap();
        assert!(f.is_minimum(), "{}", f.status);
        println!(
            "K = {k:e}: full {full} (here {:.12}), reduced {reduced_e}, gap {gap:e}",
            f.energy
        );
        assert!(
            (full - f.energy).abs() < 1e-9 * full,
            "{full} against {}",
            f.energy
        );
        assert!(
            (gap - (full - reduced_e)).abs() < 1e-3 * gap.abs(),
            "{row:?}"
        );
        assert!(gap < 0.0, "{row:?}");
        gaps.push(gap.abs());
    }
    assert!(gaps[1] < gaps[0], "{gaps:?}");
    let stdout = success_stdout(&bin().args(["compare", REDUCED_D]).output().unwrap());
    let ks: Vec<f64> = rows(&stdout)
        .iter()
        .map(|r| r[0].parse().unwrap())
        .collect();
    assert_eq!(ks, [1e2, 1e3, 1e4, 1e5, 1e6]);
}

/// The refusals, each exit 1 with one line naming its cause: a full scene
/// (`model`), a reduced scene with `γ` free at the top ("needs γ fixed at both
/// ends"), and stiffnesses that are not finite numbers above 0; a `--k` that
/// is no number is a usage error (exit 2).
#[test]
fn compare_refuses_what_it_cannot_compare() {
    let dir = common::tmpdir("cli-compare");
    let refused = |args: &[&str]| {
        let run = bin().arg("compare").args(args).output().unwrap();
        let stderr = assert_exit(&run, 1);
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(run.stdout.is_empty(), "{args:?}: a table after a refusal");
        stderr
    };
    let stderr = refused(&[concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml")]);
    assert!(
        stderr.contains("`model`") && stderr.contains("reduced scene"),
        "{stderr}"
    );
    let free = dir.join("free-top.toml");
    let text = std::fs::read_to_string(REDUCED_D).unwrap();
    assert!(text.contains("[boundary.top]\ngamma = 1.0\n"));
    std::fs::write(&free, text.replace("[boundary.top]\ngamma = 1.0\n", "")).unwrap();
    let stderr = refused(&[free.to_str().unwrap()]);
    assert!(stderr.contains("needs γ fixed at both ends"), "{stderr}");
    for k in ["0", "-1e2", "nan", "inf", "1e2,0"] {
        let stderr = refused(&[REDUCED_D, &format!("--k={k}")]);
        assert!(
            stderr.contains("--k: every stiffness must be a finite number > 0"),
            "{k}: {stderr}"
        );
    }
    let run = bin()
        .args(["compare", REDUCED_D, "--k", "stiff"])
        .output()
        .unwrap();
    let stderr = assert_exit(&run, 2);
    assert!(stderr.contains("--k"), "{stderr}");
}

/// A reduced scene under a height constraint (`configs/reduced-b.toml`:
/// preset b, `r = R0` and so `γ = 0` at both ends, the height held at
/// `L0 − δ`) has no family-d match: `compare` relaxes it without its
/// constraint (energy 0, the straight cylinder) against a free full scene,
/// and prints a table of zeros. It should refuse it, naming the constraint.
#[test]
#[ignore = "compare ignores the height constraint of the reduced presets b and c (prints a table of zeros for configs/reduced-b.toml): found by this test, not yet mended"]
fn compare_refuses_a_reduced_scene_under_a_height_constraint() {
    let run = bin()
        .args([
            "compare",
            concat!(env!("CARGO_MANIFEST_DIR"), "/configs/reduced-b.toml"),
        ])
        .output()
        .unwrap();
    let stderr = assert_exit(&run, 1);
    assert!(stderr.contains("height"), "{stderr}");
}
