//! `--max-hours HOURS` on every command (README, Command line): a job
//! estimated to take longer is refused before it starts, naming the key that
//! drives the estimate and the flag, with nothing written; the flag goes
//! before or after the command; a limit that is not a positive number of
//! hours is refused by every command; `inspect`, which runs no job, takes it.

mod common;
use common::{assert_exit, bin, tmpdir};

#[test]
fn max_hours_refuses_a_long_job_on_every_command() {
    let dir = tmpdir("max-hours");
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap()
            .replace("n = 16", "n = 4096");
    let big = dir.join("big.toml");
    std::fs::write(&big, text).unwrap();
    let b = big.to_str().unwrap();
    let sweep = dir.join("sweep.toml");
    std::fs::write(&sweep, "scene = \"big.toml\"\njob = \"relax\"\noutput = \"points\"\n[axes]\n\"moduli.T\" = [1.0]\n").unwrap();
    let reduced = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/reduced-d.toml");
    let out = dir.join("out.h5");
    let o = out.to_str().unwrap();
    let commands: Vec<Vec<&str>> = vec![
        vec!["relax", b, "-o", o],
        vec!["neb", b, "-o", o],
        vec![
            "continue",
            b,
            "--param",
            "boundary.delta",
            "--to",
            "0.1",
            "-o",
            o,
        ],
        vec!["minima", b, "-o", o],
        vec!["converge", b, "-o", o],
        vec!["compare", reduced],
        vec!["sweep", sweep.to_str().unwrap()],
    ];
    for args in &commands {
        for before in [true, false] {
            let mut c = bin();
            if before {
                c.args(["--max-hours", "1e-7"]).args(args);
            } else {
                c.args(args).args(["--max-hours", "1e-7"]);
            }
            let run = c.current_dir(&dir).output().unwrap();
            let stderr = assert_exit(&run, 1);
            assert!(
                stderr.contains("`discretization.n`")
                    && stderr.contains("would take about")
                    && stderr.contains("limit of 0.0000001 hours")
                    && stderr.contains("--max-hours"),
                "{args:?}: {stderr}"
            );
            let written: Vec<_> = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
                .filter(|n| !n.ends_with(".toml"))
                .collect();
            assert!(written.is_empty(), "{args:?} wrote {written:?}");
        }
        let run = bin()
            .args(args)
            .args(["--max-hours", "0"])
            .current_dir(&dir)
            .output()
            .unwrap();
        let stderr = assert_exit(&run, 1);
        assert!(
            stderr.contains("--max-hours: must be"),
            "{args:?}: {stderr}"
        );
    }
    // a command that runs no job takes the flag
    let path = dir.join("path.h5");
    let run = bin()
        .args([
            "neb",
            concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"),
            "--no-estimate",
            "-o",
        ])
        .arg(&path)
        .output()
        .unwrap();
    assert_exit(&run, 0);
    let run = bin()
        .args(["--max-hours", "1e-7", "inspect"])
        .arg(&path)
        .output()
        .unwrap();
    assert_exit(&run, 0);
}
