//! The thesis's abrupt landscapes (`T ≫ B1, B2`), where the straight band
//! between the twisted twins meets intermediate minima: `neb` reports the
//! lowest path through the network of the minima it met, every segment of it
//! converged to a first-order saddle, its barriers equal both ways (the ends
//! are mirror twins), and below the straight band's chain; the same path is
//! found from `B` to `A`; and `neb --network` runs the lowest path of a stored
//! network.

mod common;

use std::path::{Path, PathBuf};

fn scene(dir: &Path, name: &str, base: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/{base}.toml")),
    )
    .unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn f64s(f: &hdf5::File, name: &str) -> Vec<f64> {
    f.dataset(name).unwrap().read_raw().unwrap()
}

fn attr(f: &hdf5::File, name: &str) -> f64 {
    f.attr(name).unwrap().read_scalar::<f64>().unwrap()
}

/// `neb` on `scene` (extra arguments `args`): the path file, checked: every
/// segment converged and first order, forward and backward barriers equal to
/// 1e-8 (mirror-twin ends), the highest saddle that of the chain's.
fn lowest(scene: &Path, args: &[&str], out: &Path) -> hdf5::File {
    told(scene, args, out).0
}

/// [`lowest`] and what `neb` said on stderr.
fn told(scene: &Path, args: &[&str], out: &Path) -> (hdf5::File, String) {
    let run = common::bin()
        .arg("neb")
        .arg(scene)
        .args(args)
        .arg("--no-estimate")
        .arg("-o")
        .arg(out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout).to_string();
    // the check against non-axisymmetric modes may say the path is none in
    // three dimensions: the axisymmetric path is what is tested here
    common::assert_axisymmetric_success(&run);
    let f = hdf5::File::open(out).unwrap();
    let segments = f64s(&f, "chain/converged");
    assert!(!segments.is_empty());
    assert!(segments.iter().all(|&c| c == 1.0), "{stdout}");
    assert!(
        f64s(&f, "chain/first_order").iter().all(|&c| c == 1.0),
        "{stdout}"
    );
    let (fw, bw) = (attr(&f, "forward_barrier"), attr(&f, "backward_barrier"));
    assert!((fw - bw).abs() <= 1e-8 * fw.abs(), "{fw} {bw}");
    let top = f64s(&f, "chain/saddle_energies")
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max);
    assert!((attr(&f, "saddle_energy") - top).abs() <= 1e-10 * top.abs());
    (f, String::from_utf8_lossy(&run.stderr).to_string())
}

#[test]
fn t_1e3_the_lowest_path_between_the_twins_converges_below_the_straight_chain() {
    let dir = common::tmpdir("rugged-t1e3");
    let s = scene(&dir, "t1e3", "default", &[("T = 1.0", "T = 1000.0")]);
    let f = lowest(&s, &[], &dir.join("low.h5"));
    // the straight band's chain alone (neb.lowest_path = false) has a higher
    // highest point: the network's path is lower
    let straight = scene(
        &dir,
        "straight",
        "default",
        &[
            ("T = 1.0", "T = 1000.0"),
            ("[neb]", "[neb]\nlowest_path = false"),
        ],
    );
    let run = common::bin()
        .arg("neb")
        .arg(&straight)
        .arg("--no-estimate")
        .arg("-o")
        .arg(dir.join("straight.h5"))
        .output()
        .unwrap();
    assert!(matches!(run.status.code(), Some(0 | 2 | 3)));
    let g = hdf5::File::open(dir.join("straight.h5")).unwrap();
    assert!(
        f64s(&g, "chain/saddle_energies").len() > 2,
        "the straight band meets minima"
    );
    let low = attr(&f, "saddle_energy");
    let chain_top = f64s(&g, "chain/saddle_energies")
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(low < chain_top - 1.0, "{low} against {chain_top}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// At `T = 1e3` the straight band stalls for some `neb.shift` (10.1 here,
/// on this build: force 1e3 after 271 iterations) and converges for others
/// (10.0); the minima its dips relax to seed the network all the same, and
/// the lowest path, and its highest saddle, do not depend on the shift.
#[test]
fn t_1e3_the_lowest_path_does_not_depend_on_whether_the_straight_band_stalls() {
    let dir = common::tmpdir("rugged-t1e3-shift");
    // each run says what the straight band did and builds the network
    let barrier = |shift: &str, did: &str| {
        let edits = [("T = 1.0", "T = 1000.0"), ("shift = 10.0", shift)];
        let s = scene(&dir, "shifted", "default", &edits);
        let (f, stderr) = told(&s, &[], &dir.join("low.h5"));
        let said = format!("band: the band {did} ");
        assert!(stderr.contains(&said), "{shift}: {stderr}");
        assert!(stderr.contains("(neb.lowest_path)"), "{shift}: {stderr}");
        let e = attr(&f, "saddle_energy");
        (e, attr(&f, "forward_barrier"))
    };
    let (e0, b0) = barrier("shift = 10.0", "met");
    let (e1, b1) = barrier("shift = 10.1", "did not converge and its dips relax to");
    assert!(
        (e0 - e1).abs() <= 1e-8 * e0.abs(),
        "saddle {e0} at shift 10, {e1} at 10.1"
    );
    assert!(
        (b0 - b1).abs() <= 1e-8 * b0.abs(),
        "barrier {b0} at shift 10, {b1} at 10.1"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn t_1e4_the_lowest_path_converges_and_is_the_same_both_ways() {
    let dir = common::tmpdir("rugged-t1e4");
    let s = scene(&dir, "t1e4", "default", &[("T = 1.0", "T = 10000.0")]);
    let there = lowest(&s, &[], &dir.join("there.h5"));
    let back_scene = scene(
        &dir,
        "back",
        "default",
        &[
            ("T = 1.0", "T = 10000.0"),
            ("from = \"twist:2\"", "from = \"twist:-2\""),
            ("to = \"twist:-2\"", "to = \"twist:2\""),
        ],
    );
    let back = lowest(&back_scene, &[], &dir.join("back.h5"));
    let (a, b) = (attr(&there, "saddle_energy"), attr(&back, "saddle_energy"));
    assert!((a - b).abs() <= 1e-8 * a.abs(), "{a} there, {b} back");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn b1_1_b2_1_t_1e3_the_lowest_path_converges() {
    let dir = common::tmpdir("rugged-113");
    let s = scene(
        &dir,
        "c113",
        "chiral-1-1-100",
        &[("T = 100.0", "T = 1000.0")],
    );
    lowest(&s, &[], &dir.join("low.h5"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `minima` writes the network; `neb --network` runs its lowest path between
/// the scene's twins: converged, first order, and no higher than the
/// network's own minimax saddle (recomputed here from the file's edges by
/// brute force over its paths).
#[test]
fn neb_runs_the_lowest_path_of_a_stored_network() {
    let dir = common::tmpdir("rugged-network");
    let s = scene(&dir, "chiral", "chiral-1-1-100", &[]);
    let net = dir.join("net.h5");
    let run = common::bin()
        .arg("minima")
        .arg(&s)
        .args(["--neighbours", "2", "-o"])
        .arg(&net)
        .output()
        .unwrap();
    common::assert_exit(&run, 0);
    let f = lowest(
        &s,
        &["--network", net.to_str().unwrap()],
        &dir.join("path.h5"),
    );
    let n = hdf5::File::open(&net).unwrap();
    let (from, to, top) = (
        f64s(&n, "edges/from"),
        f64s(&n, "edges/to"),
        f64s(&n, "edges/saddle_energy"),
    );
    // the ends of the path among the network's minima, by their coefficients
    let k = f64s(&n, "minima/energy").len();
    let psi = f64s(&n, "minima/coefficients/psi");
    let path_psi = f64s(&f, "images/coefficients/psi");
    let width = psi.len() / k;
    let m = path_psi.len() / width;
    let find = |row: &[f64]| {
        (0..k)
            .find(|&i| {
                psi[i * width..(i + 1) * width]
                    .iter()
                    .zip(row)
                    .all(|(a, b)| (a - b).abs() < 1e-6)
            })
            .expect("an end of the path among the network's minima")
    };
    let (i, j) = (find(&path_psi[..width]), find(&path_psi[(m - 1) * width..]));
    // the network's minimax saddle between them, by brute force over its
    // simple paths
    let edges: Vec<(usize, usize, f64)> = (0..from.len())
        .map(|e| (from[e] as usize, to[e] as usize, top[e]))
        .collect();
    fn walk(
        edges: &[(usize, usize, f64)],
        at: usize,
        to: usize,
        seen: &mut Vec<bool>,
        high: f64,
        best: &mut f64,
    ) {
        if at == to {
            *best = best.min(high);
            return;
        }
        for &(a, b, t) in edges {
            let next = if a == at {
                b
            } else if b == at {
                a
            } else {
                continue;
            };
            if !seen[next] && high.max(t) < *best {
                seen[next] = true;
                walk(edges, next, to, seen, high.max(t), best);
                seen[next] = false;
            }
        }
    }
    let mut seen = vec![false; k];
    seen[i] = true;
    let mut best = f64::INFINITY;
    walk(&edges, i, j, &mut seen, f64::NEG_INFINITY, &mut best);
    let path_top = attr(&f, "saddle_energy");
    assert!(best.is_finite());
    assert!(
        (path_top - best).abs() <= 1e-6 * best.abs(),
        "{path_top} against the network's {best}"
    );
    // a network of another scene is refused by name
    let other = scene(&dir, "other", "default", &[]);
    let run = common::bin()
        .arg("neb")
        .arg(&other)
        .arg("--network")
        .arg(&net)
        .arg("-o")
        .arg(dir.join("x.h5"))
        .output()
        .unwrap();
    let stderr = common::assert_exit(&run, 1);
    assert!(
        stderr.contains("another scene") && stderr.contains("net.h5"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Random (seeded) variants of the default scene across the ranges where
/// half the barriers once came without an error (K from 1e1 to 1e5, B1, B2,
/// T from 0.1 to 100, δ from 0.1 to 1.2; n = 16): every band that converges
/// to a first-order saddle has its barrier's discretization error estimate
/// in the file (from the saddle refined on the bisected knots, or from the
/// band continued there), or where both fail says so in a warning and in the
/// file (`barrier_unresolved`, with why); at least three in four have the
/// estimate.
#[test]
fn every_converged_band_of_random_scenes_has_its_barrier_error_estimate() {
    let dir = common::tmpdir("rugged-random");
    let mut rng = common::Rng(0x5EED_BA5E);
    // uniform in [0, 1) (the generator's values lie in [−1, 1))
    let unit = |rng: &mut common::Rng| 0.5 * (rng.next() + 1.0);
    let log =
        |rng: &mut common::Rng, lo: f64, hi: f64| (lo.ln() + unit(rng) * (hi / lo).ln()).exp();
    let (mut converged, mut estimated) = (0, 0);
    for k in 0..10 {
        let kk = log(&mut rng, 1e1, 1e5);
        let (b1, b2, t) = (
            log(&mut rng, 0.1, 100.0),
            log(&mut rng, 0.1, 100.0),
            log(&mut rng, 0.1, 100.0),
        );
        let delta = 0.1 + 1.1 * unit(&mut rng);
        let s = scene(
            &dir,
            &format!("r{k}"),
            "default",
            &[
                ("K_rod = 100.0", &format!("K_rod = {kk:?}")),
                ("K_con = 100.0", &format!("K_con = {kk:?}")),
                ("B1 = 1.0", &format!("B1 = {b1:?}")),
                ("B2 = 2.0", &format!("B2 = {b2:?}")),
                ("T = 1.0", &format!("T = {t:?}")),
                ("delta = 0.5", &format!("delta = {delta:?}")),
            ],
        );
        let out = dir.join(format!("r{k}.h5"));
        let run = common::bin()
            .arg("neb")
            .arg(&s)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr).to_string();
        if !out.exists() {
            println!(
                "scene {k}: no path file (exit {:?}): {}",
                run.status.code(),
                stderr.lines().last().unwrap_or("")
            );
            continue;
        }
        let f = hdf5::File::open(&out).unwrap();
        let ok = f.attr("converged").unwrap().read_scalar::<u8>().unwrap() == 1
            && f64s(&f, "chain/first_order").iter().all(|&c| c == 1.0);
        if !ok {
            println!("scene {k}: the band did not converge to first-order saddles");
            continue;
        }
        converged += 1;
        let e = f
            .attr("barrier_error_estimate")
            .map(|a| a.read_scalar::<f64>().unwrap());
        let unresolved = pellicle::files::h5::read_str(&f, "barrier_unresolved");
        match (e, unresolved) {
            (Ok(e), Err(_)) => {
                assert!(e.is_finite() && e >= 0.0, "scene {k}: {e}");
                estimated += 1;
                println!(
                    "scene {k}: barrier {:.6}, estimate {e:.2e}",
                    attr(&f, "forward_barrier")
                );
            }
            // both routes failed: said in a warning and in the file, with why
            (Err(_), Ok(why)) => {
                assert!(
                    stderr.contains("warning: the barrier is unresolved"),
                    "{stderr}"
                );
                assert!(!why.is_empty());
                println!("scene {k} (K {kk:.3e}, B1 {b1:.3}, B2 {b2:.3}, T {t:.3}, δ {delta:.3}): unresolved: {why}");
            }
            (e, u) => panic!(
                "scene {k}: estimate {e:?} and unresolved {u:?} at once, or neither: {stderr}"
            ),
        }
    }
    println!("{converged} converged bands, {estimated} estimated");
    assert!(converged >= 5, "{converged}");
    // most converged bands get their estimate (once half came without one)
    assert!(4 * estimated >= 3 * converged, "{estimated} of {converged}");
    std::fs::remove_dir_all(&dir).unwrap();
}
