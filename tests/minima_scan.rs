//! `minima` misses no minimum that `relax` reaches from a scan of guesses: on
//! every shipped scene (but those whose height an axial force holds, which
//! `minima` refuses by name), every distinct minimum the `relax` job reaches
//! from `twist:-8 … 8` (step 0.1), `bulge:±0.5`, `compressed` and `cylinder`
//! is in the list `minima` returns (bands left out: they only add minima).

mod common;

use pellicle::jobs::guess::Guess;
use pellicle::jobs::{minima, relax};
use pellicle::model::Model;
use pellicle::numerics::metric::same_point;
use pellicle::numerics::Silent;
use pellicle::scene::Scene;
use std::path::Path;

/// The scan's guesses, written out one by one (not through the families'
/// parser that `minima` uses).
fn scan() -> Vec<Guess> {
    let mut g = vec![
        Guess::Compressed,
        Guess::Cylinder,
        Guess::Bulge(0.5),
        Guess::Bulge(-0.5),
    ];
    g.extend((-80..=80).map(|k| Guess::Twist(k as f64 / 10.0)));
    g
}

/// Checks the scenes of `folder` (under configs/): the scan's minima, each
/// found by `minima`; returns how many scenes and minima it checked.
fn check(folder: &str) -> (usize, usize) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("configs")
        .join(folder);
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    let (mut scenes, mut checked) = (0, 0);
    for path in paths {
        let scene = Scene::load(&path).unwrap();
        if scene.boundary.height.is_some() {
            continue;
        }
        let model = Model::new(&scene);
        let metric = model.metric(scene.r0).unwrap();
        let mut reached: Vec<(Vec<f64>, String)> = vec![];
        for g in scan() {
            let Ok(r) = relax::run(
                scene.clone(),
                &g,
                None,
                false,
                || None::<Silent>,
                &mut |_| {},
            ) else {
                continue;
            };
            let rel = r.relaxation;
            if rel.status.accepted()
                && rel.is_minimum()
                && !reached.iter().any(|(y, _)| same_point(&metric, y, &rel.x))
            {
                reached.push((rel.x, g.to_string()));
            }
        }
        assert!(
            !reached.is_empty(),
            "{}: the scan reaches no minimum",
            path.display()
        );
        let request = minima::Request {
            guesses: pellicle::jobs::scan::parse_families(minima::DEFAULT_GUESSES).unwrap(),
            neighbours: 0,
            rounds: 8,
            quiet: 2,
        };
        let net = minima::run(&scene, &request).unwrap();
        for (x, g) in &reached {
            assert!(
                net.minima
                    .iter()
                    .any(|m| same_point(&metric, &m.critical.x, x)),
                "{}: the minimum relax reaches from {g} is not in minima's list of {}",
                path.display(),
                net.minima.len()
            );
        }
        // every minimum listed is one: gradient at tolerance, no negative eigenvalue
        for m in &net.minima {
            assert_eq!(m.critical.unstable, 0, "{}", path.display());
        }
        assert!(net.report.settled, "{}: {:?}", path.display(), net.report);
        scenes += 1;
        checked += reached.len();
    }
    (scenes, checked)
}

#[test]
fn minima_has_every_minimum_of_the_scan_on_the_shipped_scenes() {
    let (scenes, minima) = check("");
    println!("{scenes} scenes, {minima} scanned minima");
    assert!(scenes >= 8);
}

#[test]
fn minima_has_every_minimum_of_the_scan_on_the_thesis_scenes() {
    let (scenes, minima) = check("thesis");
    println!("{scenes} scenes, {minima} scanned minima");
    assert!(scenes >= 20);
}

#[test]
fn minima_has_every_minimum_of_the_scan_on_the_stress_scenes() {
    let (scenes, minima) = check("stress");
    println!("{scenes} scenes, {minima} scanned minima");
    assert!(scenes >= 7);
}
