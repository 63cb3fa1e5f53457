//! A saved shape as a guess (`--guess FILE.h5`) is refused by a scene with
//! other geometry, spontaneous strains, boundary conditions or moduli,
//! naming what differs (README, Command line), through the binary: exit 1,
//! the output left as it was.

mod common;
use common::{assert_exit, bin, tmpdir};

#[test]
fn a_saved_shape_is_refused_by_a_scene_that_differs_naming_what() {
    let dir = tmpdir("saved-shapes");
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml");
    let shape = dir.join("shape.h5");
    let run = bin()
        .args([
            "relax",
            default,
            "--guess",
            "twist:2",
            "--no-estimate",
            "-o",
        ])
        .arg(&shape)
        .output()
        .unwrap();
    assert_exit(&run, 0);
    let text = std::fs::read_to_string(default).unwrap();
    for (name, edited, differ) in [
        // R0 moves the reference radius at the ends and κ_con* = −1/R0 too
        (
            "geometry",
            text.replace("R0 = 1.0", "R0 = 1.1"),
            "its geometry, spontaneous strains, boundary conditions differ",
        ),
        (
            "strains",
            text.clone() + "\n[spontaneous]\ntau = 0.1\n",
            "its spontaneous strains differ",
        ),
        (
            "boundary",
            text.replace("delta = 0.5", "delta = 0.4"),
            "its boundary conditions differ",
        ),
        (
            "moduli",
            text.replace("T = 1.0", "T = 2.0"),
            "its moduli differ",
        ),
    ] {
        assert_ne!(edited, text, "{name}");
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(&scene, edited).unwrap();
        let out = dir.join("out.h5");
        std::fs::write(&out, "old").unwrap();
        let run = bin()
            .arg("relax")
            .arg(&scene)
            .arg("--guess")
            .arg(&shape)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        let stderr = assert_exit(&run, 1);
        assert!(
            stderr.contains("shape.h5: this shape belongs to another scene")
                && stderr.contains(differ),
            "{name}: {stderr}"
        );
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
    }
    // the same scene takes it
    let run = bin()
        .args(["relax", default, "--guess"])
        .arg(&shape)
        .arg("-o")
        .arg(dir.join("again.h5"))
        .output()
        .unwrap();
    assert_exit(&run, 0);
}
