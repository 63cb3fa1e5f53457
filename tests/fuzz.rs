//! Fuzzing of every reader (issue 16), on the stable toolchain: structure-aware
//! generators start from valid files and mutate them, and every input must end
//! in a value or a refusal — no panic, no input taking over 200 times the CPU time of the
//! unmutated input read the same way (measured in the same test).
//!
//! - **scenes** (`Scene::from_toml`, then the memory estimate; one in 200
//!   accepted small scenes is also built into a model and evaluated at its
//!   built-in guess): keys renamed, dropped, duplicated and moved between
//!   tables; values replaced by numbers at the edges of their ranges, huge and
//!   tiny values, NaN and infinities in every spelling TOML allows, strings,
//!   booleans, arrays, tables and dates; table headers dropped or doubled;
//!   random bytes flipped, inserted and deleted.
//! - **sweep files** (`Sweep::load`): the same on a sweep file's text.
//! - **shape, path, network and checkpoint files** (`relax --guess FILE`'s
//!   reading, `inspect`, `neb --initial`'s reading, `neb --network`'s
//!   reading of axisymmetric and 2-D networks, `--resume`'s reading): groups,
//!   datasets and attributes removed; datasets replaced by other lengths,
//!   ranks, integer and string types, empty and scalar ones, non-finite
//!   entries, and extents of 2³³ entries with nothing stored; attributes
//!   replaced by numbers, strings, byte strings, text that is not UTF-8;
//!   the stored scene mutated as above (a scene that disagrees with the
//!   arrays); `format` and `version` changed.
//!
//! `PELLICLE_FUZZ_SCALE` multiplies the budgets (1 in `make test`: about 6000
//! inputs; `make fuzz` sets it for over 10⁶).

mod common;
use common::Rng;
use pellicle::scene::Scene;
use std::path::{Path, PathBuf};

/// The budget multiplier.
fn scale() -> usize {
    std::env::var("PELLICLE_FUZZ_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
}

/// A random index below `n` (> 0).
fn pick(rng: &mut Rng, n: usize) -> usize {
    (((rng.next() + 1.0) * 0.5 * n as f64) as usize).min(n - 1)
}

/// Values at the edges of what scene keys take, in every spelling TOML allows.
const EDGE_VALUES: &[&str] = &[
    "0",
    "-0",
    "0.0",
    "-0.0",
    "1",
    "-1",
    "2",
    "3",
    "4",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e-308",
    "5e-324",
    "-5e-324",
    "1e-320",
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "1e19",
    "4294967296",
    "0x7fffffff",
    "0o777",
    "0b1",
    "1_000",
    "1e400",
    "\"x\"",
    "\"\"",
    "true",
    "false",
    "[]",
    "[1.0, 2.0]",
    "[[1.0]]",
    "{}",
    "{ a = 1 }",
    "1979-05-27",
    "1979-05-27T07:32:00Z",
    "'nan'",
    "\"nan\"",
    "0.5",
    "100.0",
    "1e6",
    "1e10",
    "1e-12",
    "-1e-12",
    "65",
    "201",
    "100000",
    "1e7",
];

/// Words the mutator puts where keys, table names and presets go.
const WORDS: &[&str] = &[
    "n",
    "p",
    "q",
    "R0",
    "L0",
    "rho",
    "K_rod",
    "K_con",
    "B1",
    "B2",
    "T",
    "B_con",
    "delta",
    "preset",
    "images",
    "from",
    "to",
    "samples_u",
    "samples_v",
    "grading",
    "knots",
    "stretching",
    "method",
    "optimizer",
    "metric",
    "every",
    "seconds",
    "kappa1",
    "tau",
    "R_base",
    "R_top",
    "top",
    "base",
    "z",
    "psi",
    "r",
    "gamma",
    "height",
    "geometry",
    "moduli",
    "boundary",
    "discretization",
    "solver",
    "neb",
    "output",
    "checkpoint",
    "stability",
    "modes",
    "spontaneous",
    "model",
    "name",
    "reduced",
    "full",
    "a",
    "b",
    "c",
    "d",
    "cone",
    "twist:2",
    "compressed",
    "K_rood",
    "",
];

/// One structure-aware mutation of the TOML text `text`.
fn mutate_toml(rng: &mut Rng, text: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let rounds = 1 + pick(rng, 3);
    for _ in 0..rounds {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let i = pick(rng, lines.len());
        let value_at = |l: &str| l.find('=').map(|e| e + 1);
        match pick(rng, 12) {
            // a value replaced by an edge value
            0..=3 => {
                if let Some(at) = value_at(&lines[i]) {
                    let end = lines[i][at..].find('#').map_or(lines[i].len(), |c| at + c);
                    let v = EDGE_VALUES[pick(rng, EDGE_VALUES.len())];
                    lines[i].replace_range(at..end, &format!(" {v} "));
                }
            }
            // a key renamed
            4 => {
                if let Some(eq) = lines[i].find('=') {
                    let w = WORDS[pick(rng, WORDS.len())];
                    lines[i].replace_range(..eq, &format!("{w} "));
                }
            }
            // a line dropped or doubled
            5 => {
                lines.remove(i);
            }
            6 => {
                let l = lines[i].clone();
                lines.insert(pick(rng, lines.len() + 1), l);
            }
            // a table header dropped, doubled or renamed
            7 => {
                let w = WORDS[pick(rng, WORDS.len())];
                lines.insert(i, format!("[{w}]"));
            }
            // an unknown or known key added anywhere
            8 => {
                let (k, v) = (
                    WORDS[pick(rng, WORDS.len())],
                    EDGE_VALUES[pick(rng, EDGE_VALUES.len())],
                );
                lines.insert(i, format!("{k} = {v}"));
            }
            // lines swapped (a key moved into another table)
            9 => {
                let j = pick(rng, lines.len());
                lines.swap(i, j);
            }
            // bytes: a character deleted, inserted, or replaced
            _ => {
                let l = &mut lines[i];
                if !l.is_empty() {
                    let chars: Vec<char> = l.chars().collect();
                    let at = pick(rng, chars.len());
                    let c = [
                        '=', '[', ']', '"', '\'', '.', '-', 'e', '0', '#', '{', ',', '\\', 'é',
                        '\u{0}',
                    ][pick(rng, 15)];
                    let mut out: String = chars[..at].iter().collect();
                    match pick(rng, 3) {
                        0 => {}
                        1 => out.push(c),
                        _ => {
                            out.push(c);
                            out.push(chars[at]);
                        }
                    }
                    out.extend(&chars[at + 1..]);
                    *l = out;
                }
            }
        }
    }
    lines.join("\n") + "\n"
}

/// The CPU time this thread has used (`CLOCK_THREAD_CPUTIME_ID`): what an
/// input costs, whatever else the machine runs meanwhile.
fn cpu() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime(2) writes only `t`.
    let r = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    assert_eq!(r, 0);
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// How many times the reference's CPU time an input may take: far above any
/// input seen (the slowest take a few times the reference), far below what a
/// reader that follows a huge extent or loops on a bad value takes.
const SLOWER: f64 = 200.0;

/// The CPU time of the slowest of `runs` (each once, then all again, the
/// largest kept): the reference an input is measured against.
fn reference(runs: &mut [&mut dyn FnMut()]) -> f64 {
    let mut most: f64 = 0.0;
    for _ in 0..3 {
        for r in runs.iter_mut() {
            let t0 = cpu();
            r();
            most = most.max(cpu() - t0);
        }
    }
    most
}

/// What a fuzzed reader's inputs ended in.
#[derive(Default, Debug)]
struct Outcomes {
    inputs: usize,
    accepted: usize,
    refused: usize,
    panics: Vec<String>,
    /// The CPU time of the reference input (the unmutated base, read the same
    /// way) and the inputs that took more than [`SLOWER`] times it.
    reference: f64,
    slow: Vec<(f64, String)>,
    slowest: f64,
}

impl Outcomes {
    /// Outcomes measured against the CPU time `reference` of an unmutated input.
    fn against(reference: f64) -> Self {
        Outcomes {
            reference,
            ..Default::default()
        }
    }

    /// Runs `f` on one input (`label` names it in a report): a panic or a run
    /// over [`SLOWER`] times the reference's CPU time is recorded.
    fn run(&mut self, label: impl Fn() -> String, f: impl FnOnce() -> bool) {
        self.inputs += 1;
        let t0 = cpu();
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
            Ok(true) => self.accepted += 1,
            Ok(false) => self.refused += 1,
            Err(e) => {
                let msg = e
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                self.panics
                    .push(format!("{msg}\n--- input ---\n{}", label()));
            }
        }
        let s = cpu() - t0;
        self.slowest = self.slowest.max(s);
        if s > SLOWER * self.reference {
            self.slow.push((s, label()));
        }
    }

    fn check(&self, what: &str) {
        println!(
            "{what}: {} inputs, {} accepted, {} refused, {} panics, {} over {SLOWER} times the unmutated input's {:.2e} s (slowest {:.2e} s CPU, {:.1} times)",
            self.inputs,
            self.accepted,
            self.refused,
            self.panics.len(),
            self.slow.len(),
            self.reference,
            self.slowest,
            self.slowest / self.reference
        );
        assert!(self.reference > 0.0, "{what}: no reference time");
        assert!(
            self.panics.is_empty(),
            "{what}: panics:\n{}",
            self.panics[..self.panics.len().min(3)].join("\n\n")
        );
        assert!(
            self.slow.is_empty(),
            "{what}: slow inputs: {:?}",
            &self.slow[..self.slow.len().min(3)]
        );
    }
}

/// Silences the default panic message while `f` runs (panics are recorded).
fn quietly<T>(f: impl FnOnce() -> T) -> T {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let out = f();
    std::panic::set_hook(hook);
    out
}

/// The scenes the generators start from.
fn base_scenes() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    [
        "default.toml",
        "reduced-b.toml",
        "reduced-d.toml",
        "cone.toml",
        "thesis/radius-1-2-1.toml",
        "thesis/fig4.1-c-1-2-1.toml",
    ]
    .iter()
    .map(|f| std::fs::read_to_string(root.join(f)).unwrap())
    .collect()
}

/// A refusal must say what and why: a scene's names its key (or line) and
/// the reason, every other one says something.
fn refusal_is_named(e: &pellicle::error::Error) -> bool {
    let text = e.to_string();
    !text.trim().is_empty()
        && match e {
            pellicle::error::Error::Scene { key, reason, .. } => {
                !key.trim().is_empty() && !reason.trim().is_empty()
            }
            _ => true,
        }
}

/// One scene input: parse and validate, estimate its memory, and for some
/// small accepted ones build the model and evaluate it at the guess.
fn scene_input(text: &str, deep: bool) -> bool {
    use pellicle::scene::resources;
    match Scene::from_toml(text, "fuzz", "fuzz.toml") {
        Err(e) => {
            assert!(refusal_is_named(&e), "an empty refusal: {e:?}");
            false
        }
        Ok(scene) => {
            let fits = resources::check_within(&scene, resources::Job::Band, 4e9, 24.0).is_ok();
            if deep && fits && scene.discretization.n <= 64 {
                let model = pellicle::model::Model::new(&scene);
                if let Ok(x) = pellicle::jobs::guess::start(
                    &scene,
                    &model,
                    &pellicle::jobs::guess::Guess::Compressed,
                ) {
                    let _ = model.landscape().hessian(&x);
                }
            }
            true
        }
    }
}

#[test]
fn mutated_scenes_end_in_a_scene_or_a_named_refusal() {
    let bases = base_scenes();
    let mut rng = Rng(0x5EED);
    // the reference: every base scene, read deep (built and evaluated)
    let mut runs: Vec<Box<dyn FnMut()>> = bases
        .iter()
        .map(|b| Box::new(move || assert!(scene_input(b, true))) as Box<dyn FnMut()>)
        .collect();
    let mut out = Outcomes::against(reference(
        &mut runs
            .iter_mut()
            .map(|r| r as &mut dyn FnMut())
            .collect::<Vec<_>>(),
    ));
    quietly(|| {
        for k in 0..4000 * scale() {
            let base = &bases[k % bases.len()];
            let text = mutate_toml(&mut rng, base);
            let deep = k % 200 == 0;
            out.run(|| text.clone(), || scene_input(&text, deep));
        }
    });
    out.check("scenes");
    assert!(out.accepted > 0 && out.refused > out.inputs / 4, "{out:?}");
}

#[test]
fn mutated_sweep_files_end_in_a_sweep_or_a_named_refusal() {
    let dir = common::tmpdir("fuzz-sweep");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/default.toml");
    let base = format!(
        "scene = {scene:?}\njob = \"continue\"\noutput = \"out\"\ngrid = \"product\"\nguess = \"compressed\"\n[continue]\nparam = \"boundary.delta\"\nto = 0.1\n[axes]\n\"moduli.T\" = [1.0, 2.0]\n\"moduli.B1\" = {{ from = 0.5, to = 1.5, steps = 3 }}\n"
    );
    let mut rng = Rng(0x5EEE);
    let file = dir.join("sweep.toml");
    // the unmutated sweep is accepted, with its 2 × 3 points: the reference
    std::fs::write(&file, &base).unwrap();
    let s = pellicle::sweep::plan::Sweep::load(&file).unwrap();
    assert_eq!(s.points.len(), 6);
    let mut out = Outcomes::against(reference(&mut [&mut || {
        pellicle::sweep::plan::Sweep::load(&file).unwrap();
    }]));
    quietly(|| {
        for _ in 0..300 * scale() {
            let text = mutate_toml(&mut rng, &base);
            std::fs::write(&file, &text).unwrap();
            out.run(
                || text.clone(),
                || {
                    pellicle::sweep::plan::Sweep::load(&file)
                        .map_err(|e| assert!(refusal_is_named(&e)))
                        .is_ok()
                },
            );
        }
    });
    out.check("sweep files");
    // the mutations reach both sides: sweeps that still load and refusals
    // (each naming its key, checked above)
    assert!(
        out.accepted >= out.inputs / 20 && out.refused >= out.inputs / 4,
        "{out:?}"
    );
}

/// Every object of an HDF5 file: `(path, is_group)`, and every attribute as
/// `(object path, name)`.
fn objects(file: &hdf5::File) -> (Vec<(String, bool)>, Vec<(String, String)>) {
    fn walk(
        g: &hdf5::Group,
        at: &str,
        objs: &mut Vec<(String, bool)>,
        attrs: &mut Vec<(String, String)>,
    ) {
        for a in g.attr_names().unwrap_or_default() {
            attrs.push((at.to_string(), a));
        }
        for name in g.member_names().unwrap_or_default() {
            let full = if at == "/" {
                format!("/{name}")
            } else {
                format!("{at}/{name}")
            };
            if let Ok(sub) = g.group(&name) {
                objs.push((full.clone(), true));
                walk(&sub, &full, objs, attrs);
            } else if let Ok(ds) = g.dataset(&name) {
                objs.push((full.clone(), false));
                for a in ds.attr_names().unwrap_or_default() {
                    attrs.push((full.clone(), a));
                }
            }
        }
    }
    let (mut objs, mut attrs) = (vec![], vec![]);
    walk(file, "/", &mut objs, &mut attrs);
    (objs, attrs)
}

/// The parent group path and the last name of `path`.
fn split(path: &str) -> (&str, &str) {
    let i = path.rfind('/').unwrap_or(0);
    (if i == 0 { "/" } else { &path[..i] }, &path[i + 1..])
}

/// One structure-aware mutation of the open HDF5 file `f`; what it did.
fn mutate_h5(rng: &mut Rng, f: &hdf5::File) -> hdf5::Result<String> {
    use hdf5::types::VarLenUnicode;
    let (mut objs, mut attrs) = objects(f);
    // mostly what the readers read: the band's and chain's arrays, the
    // coefficients, the checkpoint's groups, the root's attributes
    const READ: [&str; 7] = [
        "/path",
        "/chain",
        "coefficients",
        "/finished",
        "/current",
        "/branches",
        "/energy",
    ];
    if pick(rng, 10) < 7 {
        let read = |p: &str| READ.iter().any(|r| p.contains(r));
        objs.retain(|(p, _)| read(p));
        attrs.retain(|(p, _)| p == "/" || read(p));
    }
    let numbers = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e308,
        -1e308,
        0.0,
        -1.0,
        5e-324,
        1e20,
    ];
    match pick(rng, 10) {
        // an object removed
        0 if !objs.is_empty() => {
            let (path, _) = &objs[pick(rng, objs.len())];
            let (parent, name) = split(path);
            f.group(parent)?.unlink(name)?;
            Ok(format!("removed {path}"))
        }
        // an attribute removed
        1 if !attrs.is_empty() => {
            let (at, name) = &attrs[pick(rng, attrs.len())];
            f.group(at)
                .map(|g| g.delete_attr(name))
                .or_else(|_| f.dataset(at).map(|d| d.delete_attr(name)))??;
            Ok(format!("removed attribute {at}:{name}"))
        }
        // a dataset's entries made non-finite, or replaced by another
        // length, rank, type, or a huge extent with nothing stored
        2..=5 => {
            let datasets: Vec<&String> = objs.iter().filter(|o| !o.1).map(|o| &o.0).collect();
            if datasets.is_empty() {
                return Ok("no dataset".into());
            }
            let path = datasets[pick(rng, datasets.len())].clone();
            let (parent, name) = split(&path);
            let g = f.group(parent)?;
            let ds = g.dataset(name)?;
            let old: Vec<f64> = if ds.size() <= 1 << 20 {
                ds.read_raw().unwrap_or_default()
            } else {
                vec![]
            };
            g.unlink(name)?;
            let kind = pick(rng, 8);
            match kind {
                0 => {
                    let mut v = old.clone();
                    if v.is_empty() {
                        v.push(0.0);
                    }
                    let at = pick(rng, v.len());
                    v[at] = numbers[pick(rng, numbers.len())];
                    g.new_dataset::<f64>()
                        .shape([v.len()])
                        .create(name)?
                        .write_raw(&v)?;
                }
                1 => {
                    let len = pick(rng, old.len() + 3);
                    let v: Vec<f64> = (0..len)
                        .map(|i| old.get(i).copied().unwrap_or(1.0))
                        .collect();
                    g.new_dataset::<f64>()
                        .shape([len])
                        .create(name)?
                        .write_raw(&v)?;
                }
                2 => {
                    let v = if old.is_empty() {
                        vec![1.0, 2.0]
                    } else {
                        old.clone()
                    };
                    g.new_dataset::<f64>()
                        .shape([1, v.len()])
                        .create(name)?
                        .write_raw(&v)?;
                }
                3 => {
                    let v: Vec<i64> = old.iter().map(|x| *x as i64).collect();
                    g.new_dataset::<i64>()
                        .shape([v.len()])
                        .create(name)?
                        .write_raw(&v)?;
                }
                4 => {
                    let s: VarLenUnicode = "not numbers".parse().unwrap();
                    g.new_dataset::<VarLenUnicode>()
                        .shape([2])
                        .create(name)?
                        .write_raw(&[s.clone(), s])?;
                }
                5 => {
                    g.new_dataset::<f64>().shape([0]).create(name)?;
                }
                6 => {
                    g.new_dataset::<f64>()
                        .shape(())
                        .create(name)?
                        .write_scalar(&numbers[pick(rng, numbers.len())])?;
                }
                _ => {
                    g.new_dataset::<f64>()
                        .chunk([1024])
                        .shape([1usize << 33])
                        .create(name)?;
                }
            }
            Ok(format!("dataset {path} replaced ({kind})"))
        }
        // an attribute replaced by another type or value
        6..=8 if !attrs.is_empty() => {
            let (at, name) = &attrs[pick(rng, attrs.len())];
            let loc: hdf5::Location = match f.group(at) {
                Ok(g) => (*g).clone(),
                Err(_) => (**f.dataset(at)?).clone(),
            };
            let old = pellicle::files::h5::read_str(&loc, name).ok();
            loc.delete_attr(name)?;
            let kind = pick(rng, 6);
            match (kind, &old) {
                (0, _) => loc
                    .new_attr::<f64>()
                    .create(name.as_str())?
                    .write_scalar(&numbers[pick(rng, numbers.len())])?,
                (1, _) => loc
                    .new_attr::<u64>()
                    .create(name.as_str())?
                    .write_scalar(&u64::MAX)?,
                (2, Some(text)) if name == "scene" => {
                    let t: VarLenUnicode =
                        mutate_toml(rng, text).replace('\0', "").parse().unwrap();
                    loc.new_attr::<VarLenUnicode>()
                        .create(name.as_str())?
                        .write_scalar(&t)?
                }
                (3, _) => {
                    let t = hdf5::types::FixedAscii::<8>::from_ascii(b"pellicle").unwrap();
                    loc.new_attr::<hdf5::types::FixedAscii<8>>()
                        .create(name.as_str())?
                        .write_scalar(&t)?
                }
                (4, _) => loc
                    .new_attr::<i8>()
                    .shape([3])
                    .create(name.as_str())?
                    .write_raw(&[-1i8, 0, 1])?,
                _ => {
                    let t: VarLenUnicode = "pellicle-shape".parse().unwrap();
                    loc.new_attr::<VarLenUnicode>()
                        .create(name.as_str())?
                        .write_scalar(&t)?
                }
            }
            Ok(format!("attribute {at}:{name} replaced ({kind})"))
        }
        // the format's version changed
        _ => {
            let name = if f.attr("format_version").is_ok() {
                "format_version"
            } else {
                "version"
            };
            let _ = f.delete_attr(name);
            f.new_attr::<u64>()
                .create(name)?
                .write_scalar(&(pick(rng, 6) as u64))?;
            Ok(format!("{name} changed"))
        }
    }
}

/// Files written by the binary, small (few samples) so that each mutation is cheap.
fn base_files(dir: &Path) -> (PathBuf, PathBuf, PathBuf, Scene) {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap()
            .replace("samples_v = 201", "samples_v = 9")
            .replace("samples_u = 65", "samples_u = 5")
            .replace("images = 15", "images = 5");
    let scene_path = dir.join("small.toml");
    std::fs::write(&scene_path, &text).unwrap();
    let (shape, path) = (dir.join("shape.h5"), dir.join("path.h5"));
    let run = |args: &[&str], out: &Path| {
        let o = common::bin()
            .args(args)
            .arg(&scene_path)
            .arg("-o")
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&["relax", "--guess", "twist:2", "--no-estimate"], &shape);
    run(&["neb", "--no-estimate"], &path);
    // a checkpoint: a band stopped by SIGTERM at the top of its second
    // iteration (a pause there, `src/control/testhook.rs`)
    let ck = dir.join("path-ck.checkpoint.h5");
    let pause = common::Pause::new(dir, "pause");
    let mut child = pause
        .at(&mut common::bin(), "top:2")
        .arg("neb")
        .arg(&scene_path)
        .arg("-o")
        .arg(dir.join("path-ck.h5"))
        .arg("--no-estimate")
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    pause.wait(&mut child);
    pause.signal(&mut child, libc::SIGTERM, 1);
    pause.go();
    assert_eq!(common::finished(child).status.code(), Some(4));
    assert!(ck.exists());
    (
        shape,
        path,
        ck,
        Scene::from_toml(&text, "small", "small.toml").unwrap(),
    )
}

/// Network files written by `minima` (one deflation round, two guesses),
/// for `neb --network`'s readers: of the small default scene, and of the
/// same scene on the surface model (n = n_u = 8); each with its scene.
fn network_files(dir: &Path) -> [(PathBuf, Scene); 2] {
    let base =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
            .unwrap()
            .replace("samples_v = 201", "samples_v = 9")
            .replace("samples_u = 65", "samples_u = 5")
            .replace("images = 15", "images = 5")
            .replace("n = 16", "n = 8");
    let around = base.replace("n = 8", "n = 8\nn_u = 8");
    [("net", base), ("net2d", around)].map(|(name, text)| {
        let scene_path = dir.join(format!("{name}.toml"));
        std::fs::write(&scene_path, &text).unwrap();
        let out = dir.join(format!("{name}.h5"));
        let o = common::bin()
            .args([
                "minima",
                scene_path.to_str().unwrap(),
                "--rounds",
                "1",
                "--quiet",
                "1",
            ])
            .args(["--guesses", "twist:2,twist:-2", "--neighbours", "1", "-o"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (
            out,
            Scene::from_toml(&text, name, &format!("{name}.toml")).unwrap(),
        )
    })
}

#[test]
fn mutated_shape_path_and_checkpoint_files_end_in_a_value_or_a_named_refusal() {
    use pellicle::files::{checkpointfile, pathfile, shapefile};
    let dir = common::tmpdir("fuzz-h5");
    let (shape, path, ck, scene) = base_files(&dir);
    let model = pellicle::model::Model::new(&scene);
    let [(net, net_scene), (net2d, net2d_scene)] = network_files(&dir);
    let net_model = pellicle::model::Model::new(&net_scene);
    let surface = pellicle::model::surface::SurfaceModel::new(&net2d_scene).unwrap();
    let work = dir.join("case.h5");
    let mut rng = Rng(0x5EEF);
    type Reader<'a> = Box<dyn Fn(&Path) -> Result<(), String> + 'a>;
    let readers: Vec<(&str, &Path, Reader)> = vec![
        (
            "shape files (relax --guess FILE)",
            &shape,
            Box::new(|p: &Path| {
                let saved = shapefile::read_shape_for(p, &scene).map_err(|e| e.to_string())?;
                pellicle::jobs::guess::start(
                    &scene,
                    &model,
                    &pellicle::jobs::guess::Guess::Shape(Box::new(saved)),
                )
                .map(|_| ())
                .map_err(|e| e.to_string())
            }),
        ),
        (
            "path files (inspect, neb --initial)",
            &path,
            Box::new(|p: &Path| {
                let a = pellicle::cli::report::inspect(p).map(|_| ());
                let b = pathfile::read_band(p, &scene, &model).map(|_| ());
                a.or(b).map_err(|e| e.to_string())
            }),
        ),
        (
            "network files (neb --network)",
            &net,
            Box::new(|p: &Path| {
                pellicle::files::networkfile::read_graph(p, &net_scene, &net_model)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            }),
        ),
        (
            "2-D network files (neb --network on a scene with n_u)",
            &net2d,
            Box::new(|p: &Path| {
                pellicle::files::surfacenetwork::read_graph(p, &net2d_scene, &surface)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            }),
        ),
        (
            "checkpoint files (--resume)",
            &ck,
            Box::new(|p: &Path| {
                let c = checkpointfile::read(p).map_err(|e| e.to_string())?;
                // as `--resume` reads it
                Scene::from_toml(
                    c.job.scene(),
                    "fuzz",
                    &format!("{} (scene of the job)", p.display()),
                )
                .map(|_| ())
                .map_err(|e| e.to_string())
            }),
        ),
    ];
    for (what, base, read) in &readers {
        let bytes = std::fs::read(base).unwrap();
        let names = {
            let f = hdf5::File::open(base).unwrap();
            let (objs, attrs) = objects(&f);
            let mut names: Vec<String> = objs
                .iter()
                .map(|(p, _)| split(p).1.to_string())
                .chain(attrs.into_iter().map(|(_, a)| a))
                .collect();
            names.sort();
            names.dedup();
            names
        };
        let mut unnamed = vec![];
        // the reference: the unmutated file, read the same way
        std::fs::write(&work, &bytes).unwrap();
        let mut out = Outcomes::against(reference(&mut [&mut || read(&work).unwrap()]));
        quietly(|| {
            for _ in 0..600 * scale() {
                std::fs::write(&work, &bytes).unwrap();
                let label = {
                    let f = hdf5::File::open_rw(&work).unwrap();
                    let mut done = vec![];
                    for _ in 0..1 + pick(&mut rng, 2) {
                        done.push(
                            mutate_h5(&mut rng, &f)
                                .unwrap_or_else(|e| format!("mutation failed: {e}")),
                        );
                    }
                    done.join("; ")
                };
                let mut refusal = None;
                out.run(
                    || label.clone(),
                    || read(&work).map_err(|e| refusal = Some(e)).is_ok(),
                );
                if let Some(e) = refusal {
                    if !(e.contains("case.h5") && names.iter().any(|n| e.contains(n.as_str()))) {
                        unnamed.push(format!("{e}\n--- input ---\n{label}"));
                    }
                }
            }
        });
        out.check(what);
        assert!(
            unnamed.is_empty(),
            "{what}: {} refusals name no file, dataset or attribute:\n{}",
            unnamed.len(),
            unnamed[..unnamed.len().min(3)].join("\n\n")
        );
        assert!(out.refused > 0, "{what}: {out:?}");
    }
}
