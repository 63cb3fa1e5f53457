//! `pellicle minima --rounds N` through the binary: the deflated rounds it
//! runs, read from the network file.

mod common;
use common::{bin, success_stdout, tmpdir};

/// The energies of the minima and the `found` notes of the minima and the
/// other critical points of the network file at `path`.
fn network(path: &std::path::Path) -> (Vec<f64>, Vec<String>) {
    let f = hdf5::File::open(path).unwrap();
    let minima = f.group("minima").unwrap();
    let energies: Vec<f64> = minima.dataset("energy").unwrap().read_raw().unwrap();
    let mut found: Vec<String> = pellicle::files::h5::read_str(&minima, "found")
        .unwrap()
        .split("; ")
        .map(str::to_string)
        .collect();
    if let Ok(s) = f.group("saddles") {
        found.extend(
            pellicle::files::h5::read_str(&s, "found")
                .unwrap()
                .split("; ")
                .map(str::to_string),
        );
    }
    (energies, found)
}

/// The largest deflated round a note names (`…, round K`), 0 for none.
fn last_round(found: &[String]) -> usize {
    found
        .iter()
        .filter_map(|n| n.rsplit_once("round ").and_then(|(_, k)| k.parse().ok()))
        .max()
        .unwrap_or(0)
}

/// `--rounds 0` runs no deflation (every point found from a start or its
/// mirror, no saddle), `--rounds 1` one round (points found in round 1 and
/// none later, the minima of round 0 among its minima), `--rounds 2` two
/// (more critical points, the last found in round 2).
#[test]
fn minima_rounds_bound_the_deflated_rounds() {
    let dir = tmpdir("cli-minima");
    let run = |rounds: &str| {
        let out = dir.join(format!("net-{rounds}.h5"));
        let mut c = bin();
        c.arg("minima")
            .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .args(["--rounds", rounds, "-o"])
            .arg(&out);
        success_stdout(&c.output().unwrap());
        network(&out)
    };
    let (e0, found0) = run("0");
    let (e1, found1) = run("1");
    let (e2, found2) = run("2");
    println!("rounds 0: {found0:?}\nrounds 1: {found1:?}\nrounds 2: {found2:?}");
    assert!(
        found0
            .iter()
            .all(|n| !n.contains("deflated") && !n.contains("round")),
        "{found0:?}"
    );
    assert_eq!(last_round(&found1), 1);
    assert_eq!(last_round(&found2), 2, "{found2:?}");
    assert!(found0.len() < found1.len() && found1.len() < found2.len());
    for e in &e0 {
        assert!(
            e1.iter().any(|x| (x - e).abs() < 1e-9 * e),
            "{e} lost in round 1"
        );
        assert!(
            e2.iter().any(|x| (x - e).abs() < 1e-9 * e),
            "{e} lost in round 2"
        );
    }
}
