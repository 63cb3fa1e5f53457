//! Convergence studies: the observed order of the minimum energy in `n` against
//! theory, Richardson references, and the study's files.

mod common;
use pellicle::jobs::converge::{self, Job, Starts};

/// What a relax study of `scene` starts from: the guess the scene names.
fn relax_start(scene: &pellicle::scene::Scene) -> Starts {
    converge::starts(scene, Job::Relax, pellicle::files::shapefile::resolve).unwrap()
}

fn default_with_degree(p: usize) -> pellicle::scene::Scene {
    let mut s = common::default_scene(16);
    s.discretization.p = p;
    s.discretization.q = p + 1;
    s
}

#[test]
fn observed_order_in_n_matches_2_p_minus_1_for_cubics_and_quartics() {
    for p in [3usize, 4] {
        let st = {
            let sc = default_with_degree(p);
            converge::study(&sc, &relax_start(&sc), "n")
        }
        .unwrap();
        let order = st.observed_order.expect("an order from three levels");
        let theory = 2.0 * (p as f64 - 1.0);
        println!(
            "p = {p}: observed order {order:.3} (theory {theory}), reference {:.12} ({})",
            st.reference, st.reference_kind
        );
        assert!(
            (order - theory).abs() <= 0.5,
            "p = {p}: order {order} vs {theory}"
        );
        assert_eq!(st.reference_kind, "richardson");
        // errors against the reference fall monotonically with refinement until
        // they reach the rounding floor, and stay there
        let resolved: Vec<_> = st.levels.iter().take_while(|l| !l.at_floor()).collect();
        assert!(
            resolved.windows(2).all(|w| w[1].error < w[0].error),
            "{:?}",
            st.levels
        );
        assert!(st.levels[resolved.len()..].iter().all(|l| l.at_floor()));
        // the study goes to n = 1024 spans and ends at the floor: for quartics
        // from 256 spans on (errors ~1e-13 against noise ~1e-13), for cubics at
        // 1024 (1e-11 against 4e-12)
        assert_eq!(st.levels.last().unwrap().value as usize, 1024 + p);
        assert!(st.levels.last().unwrap().at_floor());
        if p == 4 {
            assert!(st.levels.len() - resolved.len() >= 2, "{:?}", st.levels);
        }
    }
}

#[test]
fn richardson_references_of_two_degrees_agree() {
    let (a, b) = (
        {
            let sc = default_with_degree(3);
            converge::study(&sc, &relax_start(&sc), "n")
        }
        .unwrap(),
        {
            let sc = default_with_degree(4);
            converge::study(&sc, &relax_start(&sc), "n")
        }
        .unwrap(),
    );
    assert!(
        (a.reference - b.reference).abs() < 1e-8 * a.reference,
        "{} vs {}",
        a.reference,
        b.reference
    );
}

#[test]
fn the_study_is_written_as_csv_and_hdf5() {
    let dir = std::env::temp_dir().join(format!("pellicle-converge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stem = dir.join("study");
    let run = common::bin()
        .args([
            "converge",
            concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"),
            "--knobs",
            "q,tol",
            "-o",
        ])
        .arg(&stem)
        .output()
        .unwrap();
    common::assert_exit(&run, 0);
    let csv = std::fs::read_to_string(stem.with_extension("csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4 + 5, "{csv}");
    let f = hdf5::File::open(stem.with_extension("h5")).unwrap();
    let q = f.group("q").unwrap();
    let err = q.dataset("error").unwrap().read_raw::<f64>().unwrap();
    assert_eq!(err.len(), 4);
    assert!(
        err[0] < 1e-8 * 4.6,
        "q = p + 1 is within 1e-8 of q = p + 4: {err:?}"
    );
    let bad = common::bin()
        .args([
            "converge",
            concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"),
            "--knobs",
            "spin",
        ])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown knob `spin`"));
}

/// The p study is measured against the n study's Richardson reference (the
/// continuum limit), not its own finest level: every degree's error is positive,
/// and falls as p rises.
#[test]
fn the_p_study_is_measured_against_the_richardson_limit_in_n() {
    let scene = default_with_degree(3);
    let n = converge::study(&scene, &relax_start(&scene), "n").unwrap();
    assert_eq!(n.reference_kind, "richardson");
    let mut p = converge::study(&scene, &relax_start(&scene), "p").unwrap();
    assert_eq!(p.reference_kind, "finest level");
    assert_eq!(p.levels[p.levels.len() - 1].error, 0.0);
    converge::refer_p_to_n(&mut p, &n);
    assert_eq!(
        (p.reference, p.reference_kind),
        (n.reference, "richardson in n")
    );
    let errors: Vec<f64> = p.levels.iter().map(|l| l.error).collect();
    assert!(errors.iter().all(|e| *e > 0.0), "{errors:?}");
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "{errors:?}");
}
