//! `pellicle inspect` through the binary on files it cannot read: exit 1
//! and one line naming the file and why, nothing on stdout.

mod common;
use common::{assert_exit, bin, tmpdir};

#[test]
fn inspect_exits_1_naming_a_file_that_is_no_path_file() {
    let dir = tmpdir("cli-inspect");
    let shape = dir.join("shape.h5");
    let run = bin()
        .args([
            "relax",
            concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"),
        ])
        .args(["--guess", "twist:2", "--no-estimate", "-o"])
        .arg(&shape)
        .output()
        .unwrap();
    assert_exit(&run, 0);
    let path = dir.join("path.h5");
    let run = bin()
        .args([
            "neb",
            concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"),
        ])
        .args(["--no-estimate", "-o"])
        .arg(&path)
        .output()
        .unwrap();
    assert_exit(&run, 0);
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.h5");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let text = dir.join("text.h5");
    std::fs::write(&text, "not HDF5\n").unwrap();
    for (file, why) in [
        (&shape, "not a pellicle path file (format `pellicle-shape`"),
        (&text, "cannot open as HDF5"),
        (&cut, "cut.h5"),
        (&dir.join("none.h5"), "No such file"),
    ] {
        let run = bin().arg("inspect").arg(file).output().unwrap();
        let stderr = assert_exit(&run, 1);
        let name = file.file_name().unwrap().to_string_lossy().to_string();
        assert!(
            stderr.starts_with("error: ") && stderr.contains(&name) && stderr.contains(why),
            "{stderr}"
        );
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(run.stdout.is_empty(), "{name}");
    }
    // the whole file reads
    let run = bin().arg("inspect").arg(&path).output().unwrap();
    assert_exit(&run, 0);
}
