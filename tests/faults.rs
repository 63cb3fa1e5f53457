//! Faults (issue 16): a panic prints one line and exits 70; scenes beyond the
//! machine's memory or the time limit are refused up front with the estimate; SIGKILL at random
//! moments of `relax` and `neb` leaves the output path with the old file byte
//! for byte or a complete new one; two writers of one path end with one
//! complete file; an output path that is a directory, a read-only folder and
//! a full disk give clean errors and leave existing files untouched.

mod common;
use common::{assert_exit, bin, tmpdir};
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

/// SIGKILL during the write of `relax`'s shape file and of `neb`'s path file
/// (with many samples, so that a write takes a while), landing at chosen
/// points of the write: once the temporary file beside the output has
/// reached 0, 20, 40, 60, 80 and 95 % of the finished file's size, the job is
/// stopped (SIGSTOP), the temporary file seen still there, and killed: the
/// output path then holds the old file byte for byte every time. A job killed
/// once its file is in place (a pause there, `src/control/testhook.rs`) leaves a
/// complete new one. A clean run leaves no temporary file.
#[test]
fn sigkill_during_a_write_leaves_the_old_file_or_a_complete_new_one() {
    let dir = tmpdir("faults-kill");
    let scene = dir.join("big.toml");
    let text = std::fs::read_to_string(DEFAULT).unwrap();
    assert!(text.contains("samples_v = 201") && text.contains("samples_u = 65"));
    std::fs::write(
        &scene,
        text.replace("samples_v = 201", "samples_v = 801")
            .replace("samples_u = 65", "samples_u = 129"),
    )
    .unwrap();
    const AT: [f64; 6] = [0.0, 0.2, 0.4, 0.6, 0.8, 0.95];
    for (job, format) in [("relax", "pellicle-shape"), ("neb", "pellicle-path")] {
        let out = dir.join(format!("{job}.h5"));
        let job_with = |guess: &str, out: &Path| {
            let mut c = bin();
            c.arg(job)
                .arg(&scene)
                .arg("-o")
                .arg(out)
                .arg("--no-estimate");
            if job == "relax" {
                c.args(["--guess", guess]);
            }
            c.stdout(Stdio::null()).stderr(Stdio::null());
            c
        };
        let run = |out: &Path| job_with("twist:2", out);
        // the old file: the other twin's shape (a path file: one with other
        // wall times)
        assert_exit(&job_with("twist:-2", &out).output().unwrap(), 0);
        let old = std::fs::read(&out).unwrap();
        assert_exit(&run(&dir.join("new.h5")).output().unwrap(), 0);
        let size = std::fs::metadata(dir.join("new.h5")).unwrap().len() as f64;
        assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
        let mut late = vec![];
        for at in AT {
            // the job stopped with its temporary file at `at` of the size
            let mut tries = 0;
            loop {
                tries += 1;
                assert!(tries <= 100, "{job}: no write caught at {at} in 100 runs");
                std::fs::write(&out, &old).unwrap();
                let mut child = run(&out).spawn().unwrap();
                let pid = child.id();
                let tmp = dir.join(format!(".{job}.h5.tmp-{pid}"));
                let grown = || std::fs::metadata(&tmp).is_ok_and(|m| m.len() as f64 >= at * size);
                // a job that ended before its file grew so far is reaped by
                // try_wait: no signal may go to its pid then
                let mut ended = false;
                while !grown() && !ended {
                    ended = child.try_wait().unwrap().is_some();
                }
                let stopped = !ended && common::stop(pid);
                let caught = stopped && tmp.exists();
                if stopped {
                    common::send(pid, libc::SIGKILL);
                    let _ = child.wait();
                }
                let now = std::fs::read(&out).unwrap();
                if caught {
                    assert!(
                        now == old,
                        "{job}: killed at {at} of the write, the old file changed"
                    );
                    assert!(tmp.exists(), "{job}: the interrupted write's file");
                } else {
                    // the write had ended: its file is whole
                    assert!(now == old || complete(&out, format), "{job}: a broken file");
                }
                for t in temporaries(&dir) {
                    std::fs::remove_file(dir.join(t)).unwrap();
                }
                if caught {
                    break;
                }
            }
            late.push(tries - 1);
        }
        // killed with the new file in place: a complete new one
        std::fs::write(&out, &old).unwrap();
        let pause = common::Pause::new(&dir, &format!("pause-{job}"));
        let mut child = pause.at(&mut run(&out), "written").spawn().unwrap();
        pause.wait(&mut child);
        common::send(child.id(), libc::SIGKILL);
        assert_eq!(child.wait().unwrap().code(), None);
        let now = std::fs::read(&out).unwrap();
        assert!(
            now != old && complete(&out, format),
            "{job}: the new file, complete"
        );
        assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
        println!(
            "{job}: SIGKILL at {AT:?} of the write kept the old file (runs whose write ended first: {late:?}); after the write, a complete new one"
        );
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

/// An output path that is a directory and a file size limit (the fault of
/// a full disk by `ulimit -f`, anywhere): each a clean one-line error, exit
/// 1, the existing files untouched and no temporary file left. (A real full
/// disk and a read-only folder need a mount: the two ignored tests below.)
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
}

/// A tmpfs mounted at `dir` with `options`, which the test needs: it fails
/// (never passes silently) where the machine does not let it mount.
fn mounted(dir: &Path, options: &str) -> Mount {
    Mount::tmpfs(dir, options).unwrap_or_else(|| {
        panic!("cannot mount a tmpfs at {} (needs root): run this test only where `mount` works, as `make test` does", dir.display())
    })
}

/// A full disk (a tmpfs of 256 kB, smaller than the shape file): a clean
/// one-line error naming the file, exit 1, the old file untouched and no
/// temporary file left. Ignored by `cargo test` (it needs root to mount);
/// `make test` runs it with `--ignored` where `mount` works, and says so
/// where it does not.
#[test]
#[ignore = "needs a tmpfs mount (root): `make test` runs it where mount works"]
fn a_full_disk_is_a_clean_error_that_leaves_the_old_file() {
    let full = tmpdir("faults-full").join("full");
    let _mounted = mounted(&full, "size=256k");
    failed_write_keeps_the_old_file("", &full, "shape.h5");
}

/// A read-only folder (a read-only tmpfs): a clean error naming the file and
/// the cause, exit 1. Ignored as the one above.
#[test]
#[ignore = "needs a tmpfs mount (root): `make test` runs it where mount works"]
fn a_read_only_folder_is_a_clean_error() {
    let ro = tmpdir("faults-ro").join("ro");
    let _mounted = mounted(&ro, "ro,size=256k");
    let run = relax_with("", &ro.join("shape.h5"));
    let stderr = assert_exit(&run, 1);
    assert!(
        stderr.contains("shape.h5") && stderr.contains("Read-only"),
        "{stderr}"
    );
    assert!(!ro.join("shape.h5").exists());
}
