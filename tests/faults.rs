//! Faults (issue 16): a panic prints one line and exits 70; scenes beyond the
//! machine's memory or the time limit are refused up front with the estimate; SIGKILL at random
//! moments of `relax` and `neb` leaves the output path with the old file byte
//! for byte or a complete new one; two writers of one path end with one
//! complete file; an output path that is a directory, a read-only folder and
//! a full disk give clean errors and leave existing files untouched.

mod common;
use common::{assert_exit, bin, tmpdir, Rng};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const DEFAULT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml");

/// Set in the child that panics on purpose.
const PANIC_CHILD: &str = "PELLICLE_TEST_PANIC_CHILD";

#[test]
fn a_panic_prints_one_line_asking_for_a_report_and_exits_70() {
    if std::env::var_os(PANIC_CHILD).is_some() {
        pellicle::cli::panic::install();
        // a panic in a worker thread, as rayon's would be
        let _ =
            std::thread::spawn(|| panic!("index out of bounds: the len is 3 but the index is 7"))
                .join();
        unreachable!("the hook exits");
    }
    let out = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "a_panic_prints_one_line_asking_for_a_report_and_exits_70",
            "--nocapture",
        ])
        .env(PANIC_CHILD, "1")
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(pellicle::cli::panic::STATUS));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = stderr.lines().filter(|l| l.contains("pellicle")).collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(
        lines[0].contains("internal error (index out of bounds")
            && lines[0].contains("please report it")
            && lines[0].contains("tests/faults.rs:"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("stack backtrace") && !stderr.contains("RUST_BACKTRACE"),
        "{stderr}"
    );
}

/// Waits for `child` at most `limit`, killing it after.
fn wait_at_most(mut child: std::process::Child, limit: Duration) -> std::process::Output {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("the job ran longer than {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.wait_with_output().unwrap()
}

/// Runs the binary with `args`, `scene` and `-o out`, which must exit 1
/// within 20 s; its stderr.
fn refused(args: &[&str], scene: &Path, out: &Path) -> String {
    let child = bin()
        .args(args)
        .arg(scene)
        .arg("-o")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    assert_exit(&wait_at_most(child, Duration::from_secs(20)), 1)
}

/// The three scenes of issue 16 that once aborted or ran until killed are
/// refused before any work, naming the key and the estimate.
#[test]
fn scenes_beyond_the_memory_are_refused_up_front_with_the_estimate() {
    let dir = tmpdir("faults-memory");
    let base = std::fs::read_to_string(DEFAULT).unwrap();
    for (job, from, to, key) in [
        (
            "relax",
            "samples_u = 65",
            "samples_u = 10000000",
            "output.samples_u",
        ),
        ("neb", "n = 16", "n = 100000000", "discretization.n"),
        ("neb", "images = 15", "images = 1000000", "neb.images"),
    ] {
        assert!(base.contains(from));
        let scene = dir.join("big.toml");
        std::fs::write(&scene, base.replace(from, to)).unwrap();
        let out = dir.join("big.h5");
        let stderr = refused(&[job], &scene, &out);
        assert!(
            stderr.contains(key) && stderr.contains("GB of memory") && stderr.contains("lower it"),
            "{to}: {stderr}"
        );
        assert!(!out.exists(), "nothing is written");
    }
}

/// A scene that fits in memory but whose estimated run time is above
/// `--max-hours` is refused before any work, naming the key, the estimate and
/// the flag; the same scene runs under the default limit, and a limit that is
/// not a positive number of hours is refused by name.
#[test]
fn scenes_beyond_the_time_limit_are_refused_up_front_with_the_estimate() {
    let dir = tmpdir("faults-time");
    let base = std::fs::read_to_string(DEFAULT).unwrap();
    let scene = dir.join("fine.toml");
    std::fs::write(&scene, base.replace("n = 16", "n = 4096")).unwrap();
    let out = dir.join("fine.h5");
    for job in ["neb", "relax"] {
        let stderr = refused(&["--max-hours", "0.0001", job], &scene, &out);
        assert!(
            stderr.contains("discretization.n")
                && stderr.contains("would take about")
                && stderr.contains("limit of 0.0001 hours")
                && stderr.contains("--max-hours"),
            "{job}: {stderr}"
        );
        assert!(!out.exists(), "nothing is written");
    }
    for bad in ["0", "-1", "nan", "inf"] {
        let run = bin()
            .args(["relax", DEFAULT, "--max-hours", bad, "-o"])
            .arg(&out)
            .output()
            .unwrap();
        let stderr = assert_exit(&run, 1);
        assert!(stderr.contains("--max-hours: must be"), "{bad}: {stderr}");
        assert!(!out.exists(), "nothing is written");
    }
    let run = bin()
        .args([
            "relax",
            DEFAULT,
            "--guess",
            "twist:1",
            "--max-hours",
            "0.5",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_exit(&run, 0);
}

/// Names in `dir` of temporary files (of atomic writes).
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

/// Whether `path` is a complete file of `format` that reads back.
fn complete(path: &Path, format: &str) -> bool {
    let Ok(f) = hdf5::File::open(path) else {
        return false;
    };
    let read = pellicle::files::h5::read_str(&f, "format").is_ok_and(|s| s == format);
    read && match format {
        "pellicle-shape" => pellicle::files::shapefile::read_shape(path).is_ok(),
        _ => {
            use pellicle::files::{h5, pathfile};
            let scene = h5::stored_scene(&f, path, "stored");
            pathfile::read_summary(path).is_ok()
                && scene.is_ok_and(|s| {
                    let model = pellicle::model::Model::new(&s);
                    pathfile::read_band(path, &s, &model).is_ok()
                })
        }
    }
}

/// SIGKILL at 50 random moments of `relax` and of `neb` (uniform over the
/// job's wall time, its writing included): the output path holds the old
/// file byte for byte or a complete new one every time, and a clean run
/// leaves no temporary file.
#[test]
fn sigkill_during_a_write_leaves_the_old_file_or_a_complete_new_one() {
    let dir = tmpdir("faults-kill");
    let mut rng = Rng(16);
    for (job, format) in [("relax", "pellicle-shape"), ("neb", "pellicle-path")] {
        let out = dir.join(format!("{job}.h5"));
        let job_with = |guess: &str, out: &Path| {
            let mut c = bin();
            c.arg(job)
                .arg(DEFAULT)
                .arg("-o")
                .arg(out)
                .arg("--no-estimate");
            if job == "relax" {
                c.args(["--guess", guess]);
            }
            c
        };
        let run = |out: &Path| job_with("twist:2", out);
        // the old file: the other twin's shape (a path file: one with other
        // wall times)
        assert_exit(&job_with("twist:-2", &out).output().unwrap(), 0);
        let old = std::fs::read(&out).unwrap();
        let t0 = Instant::now();
        assert_exit(&run(&dir.join("new.h5")).output().unwrap(), 0);
        let seconds = t0.elapsed().as_secs_f64();
        assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
        let (mut kept, mut replaced) = (0, 0);
        for _ in 0..50 {
            std::fs::write(&out, &old).unwrap();
            let child = run(&out)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            std::thread::sleep(Duration::from_secs_f64(seconds * 0.6 * (rng.next() + 1.0)));
            let _ = Command::new("kill")
                .arg("-KILL")
                .arg(child.id().to_string())
                .status();
            let _ = wait_at_most(child, Duration::from_secs(60));
            let now = std::fs::read(&out).unwrap();
            if now == old {
                kept += 1;
            } else {
                assert!(
                    complete(&out, format),
                    "{job}: a broken file at the output path"
                );
                replaced += 1;
            }
            for t in temporaries(&dir) {
                std::fs::remove_file(dir.join(t)).unwrap();
            }
        }
        println!("{job}: 50 SIGKILLs, the old file kept {kept} times, a complete new one {replaced} times");
    }
}

#[test]
fn two_writers_of_one_path_end_with_one_complete_file() {
    let dir = tmpdir("faults-two");
    let out = dir.join("both.h5");
    for _ in 0..5 {
        let spawn = || {
            bin()
                .args(["neb", DEFAULT, "--no-estimate", "-o"])
                .arg(&out)
                .arg("--checkpoint")
                .arg(dir.join(format!("{}.checkpoint.h5", rand_name())))
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap()
        };
        let (a, b) = (spawn(), spawn());
        assert_exit(&wait_at_most(a, Duration::from_secs(60)), 0);
        assert_exit(&wait_at_most(b, Duration::from_secs(60)), 0);
        assert!(complete(&out, "pellicle-path"));
        assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
    }
}

/// A name unique to this process and call.
fn rand_name() -> String {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static N: AtomicUsize = AtomicUsize::new(0);
    format!(
        "{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// `relax` of the default scene writing to `out`, through `bash -c` with the
/// shell's `prefix` (limits) before it.
/// `relax` (after the shell's `prefix`) onto the old file `dir/name` fails
/// with one error naming it, and leaves it and no temporary file.
fn failed_write_keeps_the_old_file(prefix: &str, dir: &Path, name: &str) {
    let out = dir.join(name);
    std::fs::write(&out, "old file").unwrap();
    let stderr = assert_exit(&relax_with(prefix, &out), 1);
    assert!(stderr.contains(name), "{stderr}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old file");
    assert!(temporaries(dir).is_empty(), "{:?}", temporaries(dir));
}

fn relax_with(prefix: &str, out: &Path) -> std::process::Output {
    Command::new("bash")
        .arg("-c")
        .arg(format!(
            "{prefix} exec \"$0\" relax \"$1\" --guess twist:2 --no-estimate -o \"$2\""
        ))
        .arg(env!("CARGO_BIN_EXE_pellicle"))
        .arg(DEFAULT)
        .arg(out)
        .output()
        .unwrap()
}

/// A tmpfs of `size` mounted at `dir` with `options`, if this machine allows
/// it (root in a container that may mount); unmounted on drop.
struct Mount(PathBuf);

impl Mount {
    fn tmpfs(dir: &Path, options: &str) -> Option<Mount> {
        std::fs::create_dir_all(dir).unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", options, "tmpfs"])
            .arg(dir)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| Mount(dir.to_path_buf()))
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// An output path that is a directory, a read-only folder, a full disk (a
/// small tmpfs, where the machine can mount one) and a file size limit (the
/// same fault by `ulimit -f`, anywhere): each a clean one-line error, exit 1,
/// the existing files untouched and no temporary file left.
#[test]
fn unwritable_outputs_are_clean_errors_that_leave_existing_files_untouched() {
    let dir = tmpdir("faults-unwritable");
    // the output path is a directory (with a file inside)
    let folder = dir.join("out.h5");
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("keep"), "old").unwrap();
    let run = relax_with("", &folder);
    let stderr = assert_exit(&run, 1);
    assert!(
        stderr.contains("out.h5") && stderr.lines().count() <= 2,
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(folder.join("keep")).unwrap(), "old");
    assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
    // a file size limit below the shape file's size (SIGXFSZ ignored, so that
    // the write fails with EFBIG as on a full disk)
    failed_write_keeps_the_old_file("trap '' XFSZ; ulimit -f 64;", &dir, "limited.h5");
    // a full disk and a read-only folder, on tmpfs
    let full = dir.join("full");
    match Mount::tmpfs(&full, "size=256k") {
        Some(_mounted) => {
            failed_write_keeps_the_old_file("", &full, "shape.h5");
        }
        None => {
            println!("no tmpfs mount here: the full disk is tested by the file size limit only")
        }
    }
    let ro = dir.join("ro");
    match Mount::tmpfs(&ro, "ro,size=256k") {
        Some(_mounted) => {
            let run = relax_with("", &ro.join("shape.h5"));
            let stderr = assert_exit(&run, 1);
            assert!(
                stderr.contains("shape.h5") && stderr.contains("Read-only"),
                "{stderr}"
            );
        }
        None => println!("no tmpfs mount here: the read-only folder is not tested"),
    }
}
