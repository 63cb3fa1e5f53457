//! `pellicle converge --job neb` with the `images` and `p` knobs from the
//! command line: the studies it writes, against bands run here.

mod common;
use common::{bin, success_stdout, tmpdir};

/// `converge --job neb --knobs images,p` on the default scene: exit 0, a
/// table row and a CSV row per level, the HDF5 file with one group per knob
/// asked for; the `images` study's levels 5 … 21 agree on the barrier to
/// 1e-12 (the refined saddle does not depend on the band that led to it) and
/// its `images = 15` level is the `neb` job's barrier (run here); the `p`
/// study's levels are p = 3, 4, 5, measured against the Richardson limit in
/// `n` (its reference within 1e-5 of the barrier of a band on 128 uniform
/// spans, run here), each error the distance to it.
#[test]
fn converge_job_neb_studies_images_and_p() {
    let dir = tmpdir("cli-converge");
    let stem = dir.join("study");
    let stdout = success_stdout(
        &bin()
            .args([
                "converge",
                concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"),
            ])
            .args(["--job", "neb", "--knobs", "images,p", "-o"])
            .arg(&stem)
            .output()
            .unwrap(),
    );
    let rows: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("| images |") || l.starts_with("| p |"))
        .collect();
    assert_eq!(rows.len(), 5 + 3, "{stdout}");
    let csv = std::fs::read_to_string(stem.with_extension("csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 5 + 3, "{csv}");
    let f = hdf5::File::open(stem.with_extension("h5")).unwrap();
    let mut groups = f.member_names().unwrap();
    groups.sort();
    assert_eq!(groups, ["images", "p"]);
    let col = |g: &str, d: &str| -> Vec<f64> {
        f.group(g).unwrap().dataset(d).unwrap().read_raw().unwrap()
    };
    assert_eq!(col("images", "value"), [5.0, 7.0, 11.0, 15.0, 21.0]);
    let barriers = col("images", "quantity");
    let direct = common::band(&common::config("default"), "twist:2", "twist:-2");
    let barrier = direct.profile.forward_barrier;
    println!("images: {barriers:?}; neb: {barrier}");
    for b in &barriers {
        assert!((b - barriers[3]).abs() < 1e-12 * b, "{barriers:?}");
    }
    assert!(
        (barriers[3] - barrier).abs() < 1e-12 * barrier,
        "{} against {barrier}",
        barriers[3]
    );
    assert_eq!(col("p", "value"), [3.0, 4.0, 5.0]);
    let p = f.group("p").unwrap();
    let reference = p.attr("reference").unwrap().read_scalar::<f64>().unwrap();
    assert_eq!(
        pellicle::files::h5::read_str(&p, "reference_kind").unwrap(),
        "richardson in n"
    );
    let fine = common::band(&common::default_scene(131), "twist:2", "twist:-2");
    let fine = fine.saddle.energy - fine.band.energies[0];
    println!(
        "p: {:?}, reference {reference} (n = 131: {fine})",
        col("p", "quantity")
    );
    assert!(
        (reference - fine).abs() < 1e-5 * fine,
        "{reference} against {fine}"
    );
    for (q, e) in col("p", "quantity").iter().zip(col("p", "error")) {
        assert!(
            (e - (q - reference).abs()).abs() <= 1e-12 * reference,
            "{q}: {e}"
        );
    }
    assert_eq!(
        col("p", "quantity")[0],
        barriers[3],
        "p = 3 is the scene's own band"
    );
}
