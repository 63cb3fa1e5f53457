//! Sweep files: a base scene, axes over numeric scene keys (lists or ranges;
//! their product or zipped), and a job; the points they make, each a whole
//! scene named by a stable hash of its text.
//!
//! ```toml
//! scene = "../configs/default.toml"   # relative to the sweep file
//! job = "relax"                       # or "neb", "continue"
//! output = "delta-T"                  # the folder of the points' files (relative to the sweep file)
//! grid = "product"                    # or "zip" (the axes' i-th values together)
//! guess = "twist:2"                   # relax and continue (default: compressed)
//! # continue = { param = "boundary.delta", to = 0.1, from = 0.01 }   # job = "continue" only
//! [axes]
//! "boundary.delta" = [0.3, 0.5]
//! "moduli.T" = { from = 1.0, to = 2.0, steps = 3 }   # steps values, ends included
//! ```

use crate::error::{Error, Result};
pub use crate::files::sweepfile::Job;
use crate::scene::Scene;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How the axes combine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Grid {
    /// Every combination (the axes in the alphabetical order of their keys,
    /// the first varying slowest).
    #[default]
    Product,
    /// The axes' `i`-th values together (all of one length).
    Zip,
}

/// An axis as written: a list of values or a range.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
enum AxisFile {
    List(Vec<f64>),
    Range(RangeFile),
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct RangeFile {
    from: f64,
    to: f64,
    steps: usize,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    scene: PathBuf,
    job: Job,
    output: PathBuf,
    #[serde(default)]
    grid: Grid,
    guess: Option<String>,
    #[serde(rename = "continue")]
    continuation: Option<ContinueFile>,
    axes: BTreeMap<String, AxisFile>,
}

/// The `[continue]` table of a `continue` sweep: as `pellicle continue`'s
/// `--param`, `--to` and `--from`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContinueFile {
    pub param: String,
    pub to: f64,
    pub from: Option<f64>,
}

/// One point of a sweep.
#[derive(Clone, Debug)]
pub struct Point {
    /// Its index in the sweep (the order of the grid).
    pub index: usize,
    /// The axes' values at it, in the order of [`Sweep::keys`].
    pub values: Vec<f64>,
    /// Its whole scene.
    pub scene: Scene,
    /// [`hash`] of the scene's text.
    pub hash: String,
}

impl Point {
    /// The stem of its files: `pNNNN-HASH`.
    pub fn name(&self) -> String {
        format!("p{:04}-{}", self.index, self.hash)
    }
}

/// A parsed, validated sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The sweep file's text (stored in the summary).
    pub source: String,
    pub job: Job,
    /// The folder of the points' files.
    pub output: PathBuf,
    pub guess: Option<String>,
    /// A `continue` sweep's parameter and range.
    pub continuation: Option<ContinueFile>,
    /// The axes' keys, sorted.
    pub keys: Vec<String>,
    pub points: Vec<Point>,
}

/// A stable hash of `text`: 64-bit FNV-1a, 16 hex digits (the same on every
/// machine and run).
pub fn hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Points of a sweep at most (a guard against a typo's billion points).
pub const MAX_POINTS: usize = 100_000;

impl Sweep {
    /// Reads and validates the sweep file `path`: every point's scene is built
    /// and validated, so a refused value names its key and point before
    /// anything runs.
    pub fn load(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::file(path, format!("cannot read the sweep: {e}")))?;
        let raw: SweepFile = toml::from_str(&text).map_err(|e| {
            refusal(
                path,
                &crate::scene::source::error_key(&text, &e),
                e.message().to_string(),
            )
        })?;
        let dir = path.parent().unwrap_or(Path::new(""));
        let base = Scene::load(&dir.join(&raw.scene))?;
        check_job(&raw, &base, path)?;
        if raw.axes.is_empty() {
            return Err(refusal(path, "axes", "give at least one axis".into()));
        }
        let mut columns = vec![];
        for (key, axis) in &raw.axes {
            let values = axis_values(key, axis, path)?;
            base.value(key)?;
            columns.push(values);
        }
        let keys: Vec<String> = raw.axes.keys().cloned().collect();
        let combos = match raw.grid {
            Grid::Zip => zipped(&keys, &columns, path)?,
            Grid::Product => product(&columns, path)?,
        };
        let points = combos
            .into_iter()
            .enumerate()
            .map(|(index, values)| point(&base, &keys, values, index, raw.job, path))
            .collect::<Result<Vec<_>>>()?;
        Ok(Sweep {
            source: text,
            job: raw.job,
            output: dir.join(raw.output),
            guess: raw.guess,
            continuation: raw.continuation,
            keys,
            points,
        })
    }
}

/// The refusal of the value of `key` in the sweep file `path`, for `reason`.
fn refusal(path: &Path, key: &str, reason: String) -> Error {
    Error::Scene {
        file: path.display().to_string(),
        key: key.to_string(),
        reason,
    }
}

/// Refuses a sweep file (`path`) whose `guess` or `[continue]` table does
/// not fit its job: a guess for `neb`, a `continue` job without the table or
/// with a parameter that is also an axis or a `to` that `base` refuses, a
/// table for another job.
fn check_job(raw: &SweepFile, base: &Scene, path: &Path) -> Result<()> {
    if raw.guess.is_some() && raw.job == Job::Neb {
        return Err(refusal(
            path,
            "guess",
            "not used by job = \"neb\" (a band's ends are the scene's neb.from and neb.to)".into(),
        ));
    }
    match (&raw.continuation, raw.job) {
        (None, Job::Continue) => Err(refusal(
            path,
            "continue",
            "missing: job = \"continue\" needs a [continue] table with param and to".into(),
        )),
        (Some(c), Job::Continue) => {
            base.with_value(&c.param, c.to)
                .map_err(|e| refusal(path, "continue.to", e.to_string()))?;
            if raw.axes.contains_key(&c.param) {
                return Err(refusal(
                    path,
                    "continue.param",
                    format!("`{}` is also an axis", c.param),
                ));
            }
            Ok(())
        }
        (Some(_), _) => Err(refusal(
            path,
            "continue",
            "only used by job = \"continue\"".into(),
        )),
        (None, _) => Ok(()),
    }
}

/// The values of the axis `key` of the sweep file `path`: its list, or its
/// range's `steps` values from `from` to `to`, ends included; refused if
/// empty, not finite, or a range of too few steps.
fn axis_values(key: &str, axis: &AxisFile, path: &Path) -> Result<Vec<f64>> {
    let values = match axis {
        AxisFile::List(v) => v.clone(),
        AxisFile::Range(r) => {
            if r.steps == 0 || (r.steps == 1 && r.from != r.to) {
                return Err(refusal(
                    path,
                    &format!("axes.{key}.steps"),
                    "needs ≥ 2 steps for a range (1 where from = to)".into(),
                ));
            }
            (0..r.steps)
                .map(|i| {
                    if r.steps == 1 {
                        r.from
                    } else {
                        r.from + (r.to - r.from) * i as f64 / (r.steps - 1) as f64
                    }
                })
                .collect()
        }
    };
    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
        return Err(refusal(
            path,
            &format!("axes.{key}"),
            "needs at least one value, all finite".into(),
        ));
    }
    Ok(values)
}

/// The zipped grid of the axes `keys` with the values `columns` (the `i`-th
/// values together); refused (in the sweep file `path`) where their lengths
/// differ.
fn zipped(keys: &[String], columns: &[Vec<f64>], path: &Path) -> Result<Vec<Vec<f64>>> {
    let n = columns[0].len();
    if let Some((k, c)) = keys.iter().zip(columns).find(|(_, c)| c.len() != n) {
        return Err(refusal(
            path,
            &format!("axes.{k}"),
            format!(
                "has {} values, the first axis {n}: zipped axes need one length",
                c.len()
            ),
        ));
    }
    Ok((0..n)
        .map(|i| columns.iter().map(|c| c[i]).collect())
        .collect())
}

/// The product grid of the axes' values `columns` (the first varying
/// slowest); refused (in the sweep file `path`) over [`MAX_POINTS`] points.
fn product(columns: &[Vec<f64>], path: &Path) -> Result<Vec<Vec<f64>>> {
    let total = columns
        .iter()
        .try_fold(1usize, |a, c| a.checked_mul(c.len()))
        .unwrap_or(usize::MAX);
    if total > MAX_POINTS {
        return Err(refusal(
            path,
            "axes",
            format!("the product has {total} points, more than {MAX_POINTS}"),
        ));
    }
    let mut combos: Vec<Vec<f64>> = vec![vec![]];
    for c in columns {
        combos = combos
            .into_iter()
            .flat_map(|p| c.iter().map(move |v| [p.clone(), vec![*v]].concat()))
            .collect();
    }
    Ok(combos)
}

/// The point `index` of the sweep file `path`: `base` with the axes `keys` at
/// `values`, its scene validated and checked for the resources of `job`.
fn point(
    base: &Scene,
    keys: &[String],
    values: Vec<f64>,
    index: usize,
    job: Job,
    path: &Path,
) -> Result<Point> {
    let mut scene = base.clone();
    for (key, v) in keys.iter().zip(&values) {
        scene = scene
            .with_value(key, *v)
            .map_err(|e| refusal(path, key, format!("point {index}: {e}")))?;
    }
    let need = match job {
        Job::Relax => crate::scene::resources::Job::Shape,
        Job::Neb | Job::Continue => crate::scene::resources::Job::Band,
    };
    crate::scene::resources::check(&scene, need)
        .map_err(|e| refusal(path, "axes", format!("point {index}: {e}")))?;
    let hash = hash(&scene.source);
    Ok(Point {
        index,
        values,
        scene,
        hash,
    })
}
