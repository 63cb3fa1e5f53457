//! `pellicle minima`: every minimum of a scene from guesses, their images,
//! deflation and bands, classes up to the scene's symmetries, the bands
//! between neighbours and the disconnectivity tree.

mod common;

use pellicle::jobs::guess::Guess;
use pellicle::jobs::minima::{self, Request};

fn request(guesses: &str) -> Request {
    Request {
        guesses: guesses
            .split(',')
            .map(|g| g.parse::<Guess>().unwrap())
            .collect(),
        neighbours: 1,
        rounds: 8,
        quiet: 2,
    }
}

#[test]
fn the_default_scene_has_its_twisted_twins_and_the_compressed_saddle() {
    let scene = common::config("default");
    let net = minima::run(&scene, &request("compressed,twist:2")).unwrap();
    assert!(net.mirror());
    // the lowest minima: the right- and left-handed twins of the endpoint
    // finder from twist:±2
    let twisted = common::relax(&scene, Guess::Twist(2.0)).1.energy;
    let (a, b) = (&net.minima[0], &net.minima[1]);
    for m in [a, b] {
        assert!(
            (m.critical.energy - twisted).abs() < 1e-10 * twisted,
            "{} against {twisted}",
            m.critical.energy
        );
    }
    assert!((a.end_rotation + b.end_rotation).abs() < 1e-9 && a.end_rotation.abs() > 1.5);
    assert_eq!(a.class, b.class);
    // every other minimum is of another class and energy
    for m in &net.minima[2..] {
        assert!(m.class != a.class && m.critical.energy > a.critical.energy + 1e-6);
    }
    // the untwisted compressed state is found as a saddle, at its closed-form energy
    let compressed = std::f64::consts::PI * scene.r0 * scene.moduli.k_rod * 0.25 / scene.l0;
    assert!(
        net.saddles
            .iter()
            .any(|s| s.unstable >= 1 && (s.energy - compressed).abs() < 1e-9 * compressed),
        "{:?}",
        net.saddles.iter().map(|s| s.energy).collect::<Vec<_>>()
    );
    // no two minima are the same point
    for (i, m) in net.minima.iter().enumerate() {
        for n in &net.minima[..i] {
            let d = m
                .critical
                .x
                .iter()
                .zip(&n.critical.x)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            assert!(d > 1e-6, "duplicate minima");
        }
    }
    // the band between the twins is the chiral switch of a band run directly
    let direct = common::band(&scene, "twist:2", "twist:-2")
        .profile
        .forward_barrier;
    let switch = net
        .edges
        .iter()
        .find(|e| (e.from, e.to) == (0, 1))
        .expect("the twins' band");
    assert!(
        (switch.forward - direct).abs() < 1e-9 * direct,
        "{switch:?} against {direct}"
    );
    // every band kept converged to a first-order saddle, its barriers the saddle
    // minus each end
    assert!(!net.edges.is_empty(), "{:?}", net.notes);
    for e in &net.edges {
        assert!(e.first_order);
        let (ef, et) = (
            net.minima[e.from].critical.energy,
            net.minima[e.to].critical.energy,
        );
        assert!((e.saddle_energy - ef - e.forward).abs() < 1e-9 * e.saddle_energy);
        assert!((e.saddle_energy - et - e.backward).abs() < 1e-9 * e.saddle_energy);
    }
}

#[test]
fn the_thesis_t_100_set_has_more_than_one_twisted_minimum_per_handedness() {
    let scene = common::config("chiral-1-1-100");
    let net = minima::run(&scene, &request("compressed,twist:1,twist:8")).unwrap();
    let right: Vec<_> = net.minima.iter().filter(|m| m.end_rotation > 0.1).collect();
    let left: Vec<_> = net
        .minima
        .iter()
        .filter(|m| m.end_rotation < -0.1)
        .collect();
    assert!(
        right.len() >= 2 && right.len() == left.len(),
        "{} right, {} left",
        right.len(),
        left.len()
    );
    for (r, l) in right.iter().zip(&left) {
        assert_eq!(r.class, l.class);
        assert!((r.critical.energy - l.critical.energy).abs() < 1e-9 * r.critical.energy);
    }
    // the lowest is the endpoint finder's from twist:1, and the one from twist:8
    // is among them (configs/chiral-1-1-100-chain.toml: E = 10.70 and 14.21)
    let from = |a: f64| common::relax(&scene, Guess::Twist(a)).1.energy;
    let (low, high) = (from(1.0), from(8.0));
    assert!(high > low + 1.0, "{low} and {high}: two distinct minima");
    let close = |e: f64, f: f64| (e - f).abs() < 1e-9 * f;
    assert!(
        close(right[0].critical.energy, low),
        "{} against {low}",
        right[0].critical.energy
    );
    assert!(
        right.iter().any(|m| close(m.critical.energy, high)),
        "none at {high}"
    );
}

#[test]
fn the_cli_writes_a_network_file() {
    let dir = common::tmpdir("minima");
    let out = dir.join("m.h5");
    let run = common::run_to(
        &[
            "minima",
            "configs/default.toml",
            "--guesses",
            "twist:2,compressed",
            "--neighbours",
            "1",
        ],
        &out,
    );
    let stdout = common::success_stdout(&run);
    let twisted = common::relax(&common::config("default"), Guess::Twist(2.0))
        .1
        .energy;
    assert!(
        stdout.contains(&format!("{twisted:.12}")),
        "{twisted:.12} in {stdout}"
    );
    let file = hdf5::File::open(&out).unwrap();
    let e: Vec<f64> = file.dataset("minima/energy").unwrap().read_raw().unwrap();
    assert!(e.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(
        file.dataset("minima/coefficients/psi").unwrap().shape(),
        vec![e.len(), 16]
    );
    let bad = common::run_to(
        &[
            "minima",
            "configs/default.toml",
            "--guesses",
            "twist:2,spiral",
        ],
        &dir.join("x.h5"),
    );
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("spiral"));
    assert!(!dir.join("x.h5").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
