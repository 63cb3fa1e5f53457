//! The loops compiled twice, for AVX2 and for any x86-64 CPU
//! (`src/numerics/wide.rs`), compute the same bits: a job run with
//! `PELLICLE_PORTABLE` set (the portable copies) writes the same file as the
//! same job without it (the AVX2 copies, where the CPU has them), every
//! dataset and attribute to the bit but the wall times. On a CPU without
//! AVX2 both runs take the portable copies and this says nothing new; the
//! test prints which it compared.

mod common;
use common::contents::{contents, same_contents};
use common::{bin, success_stdout, tmpdir};
use std::path::Path;

/// Runs `pellicle neb scene -o out`, with `PELLICLE_PORTABLE` set where
/// `portable`.
fn neb(scene: &Path, out: &Path, portable: bool) {
    let mut c = bin();
    c.arg("neb").arg(scene).arg("-o").arg(out);
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    if portable {
        c.env("PELLICLE_PORTABLE", "1");
    } else {
        c.env_remove("PELLICLE_PORTABLE");
    }
    success_stdout(&c.output().unwrap());
}

/// The two runs of one scene write the same file.
fn same_both_ways(dir: &Path, name: &str, scene: &Path) {
    let (wide, portable) = (
        dir.join(format!("{name}-wide.h5")),
        dir.join(format!("{name}-portable.h5")),
    );
    neb(scene, &wide, false);
    neb(scene, &portable, true);
    same_contents(&contents(&wide), &portable, name);
}

/// The 2-D band between the turned twins (n = n_u = 8, with its barrier's
/// estimate on the bisected mesh) and the default axisymmetric band.
#[test]
fn the_wide_and_portable_copies_write_the_same_files() {
    let dir = tmpdir("wide");
    let scene = dir.join("turned.toml");
    std::fs::write(&scene, common::turned_scene(Some(0.02), 8, 8)).unwrap();
    let wide = pellicle::numerics::wide::avx2();
    println!("comparing the AVX2 copies with the portable ones: {wide}");
    same_both_ways(&dir, "turned", &scene);
    let default = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/default.toml");
    same_both_ways(&dir, "default", &default);
}
