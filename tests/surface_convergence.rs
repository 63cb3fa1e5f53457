//! The surface model's energy converges at the B-splines' order in both
//! directions (issue 40): the bent twisted minimum of
//! `configs/surface/bent.toml` (`pellicle relax --guess twist:2`, cubic in
//! `v` and `u`) refined in `n` (16, 32, 64) at `n_u = 16`, and in `n_u` (12,
//! 24, 48) at `n = 16`. The energy of a degree-`p` discretization errs by
//! `O(h^{2(p − 1)})` (the squared error of the fields' second derivatives),
//! so at `p = p_u = 3` each halving of the spans divides the differences of
//! successive levels by about `2⁴`: the observed order of three levels lies
//! within one of 4 (and so above the order 2 of a degree less).

mod common;

use std::path::Path;

/// The minimum energy `pellicle relax` reaches from `twist:2` on the bent
/// scene with `n` coefficients along the cell and `n_u` around it (few
/// samples: only the energy is read); a certified minimum (exit 0).
fn energy(dir: &Path, n: usize, n_u: usize) -> f64 {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/surface/bent.toml"
    ))
    .unwrap()
    .replace("\nn = 16\n", &format!("\nn = {n}\n"))
    .replace("\nn_u = 16\n", &format!("\nn_u = {n_u}\n"))
    .replace("samples_v = 101", "samples_v = 11")
    .replace("samples_u = 65", "samples_u = 9");
    let scene = dir.join(format!("bent-{n}-{n_u}.toml"));
    std::fs::write(&scene, text).unwrap();
    let out = dir.join(format!("bent-{n}-{n_u}.h5"));
    let run = common::bin()
        .arg("relax")
        .arg(&scene)
        .args(["--guess", "twist:2", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    common::assert_exit(&run, 0);
    let f = hdf5::File::open(&out).unwrap();
    f.attr("energy").unwrap().read_scalar::<f64>().unwrap()
}

/// The order `log2(d₁/d₂)` of three levels, each with half the spans of the
/// one before, from the differences of successive energies.
fn order(e: [f64; 3]) -> f64 {
    let (d1, d2) = (e[0] - e[1], e[1] - e[2]);
    assert!(d1 > 0.0 && d2 > 0.0, "not monotone: {e:?}");
    (d1 / d2).log2()
}

#[test]
fn the_energy_converges_at_order_four_along_the_cell() {
    let dir = common::tmpdir("surface-convergence-v");
    let e = [16, 32, 64].map(|n| energy(&dir, n, 16));
    let p = order(e);
    println!("n = 16, 32, 64 at n_u = 16: E = {e:?}, order {p:.3}");
    assert!((p - 4.0).abs() < 1.0, "order {p}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_energy_converges_at_order_four_around_the_cell() {
    let dir = common::tmpdir("surface-convergence-u");
    let e = [12, 24, 48].map(|n_u| energy(&dir, 16, n_u));
    let p = order(e);
    println!("n_u = 12, 24, 48 at n = 16: E = {e:?}, order {p:.3}");
    assert!((p - 4.0).abs() < 1.0, "order {p}");
    std::fs::remove_dir_all(&dir).unwrap();
}
