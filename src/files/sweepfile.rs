//! A sweep's summary file (format `pellicle-sweep`): one row per point with its
//! axis values, state, the job's main numbers read from its result file, and
//! the file's name. The rows are built by the sweep from its points' files
//! ([`crate::sweep::run::rows`]), so any share or rerun can write it.

use crate::error::Result;
use crate::files::h5::{self, attr_str, attr_u64, dataset, err, mask, read_f64, write_atomically};
use serde::Deserialize;
use std::path::Path;

/// The job every point of a sweep runs (the sweep file's `job`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Job {
    Relax,
    Neb,
    Continue,
}

impl Job {
    /// The command's name.
    pub fn name(&self) -> &'static str {
        match self {
            Job::Relax => "relax",
            Job::Neb => "neb",
            Job::Continue => "continue",
        }
    }
}

/// What the summary says of its sweep besides the rows.
pub struct Head<'a> {
    /// The sweep file's text.
    pub source: &'a str,
    pub job: Job,
    /// The axes' keys, sorted.
    pub keys: &'a [String],
}

/// Value of the root attribute `format` of a summary file.
pub const FORMAT: &str = "pellicle-sweep";

/// Value of the root attribute `format_version`: 2 names the datasets'
/// dimension (`point`, an integer coordinate, in the root and in `axes`) with
/// HDF5 dimension scales and gives each a `long_name`; its arrays are those of
/// version 1.
pub const FORMAT_VERSION: u64 = 2;

/// One row of the summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub index: usize,
    pub values: Vec<f64>,
    /// The job's exit code: 0, 2 or 3 (done), 1 or another (failed), −1
    /// (missing), −2 (killed by a signal).
    pub status: i32,
    /// Why it failed, if it did.
    pub reason: String,
    pub seconds: f64,
    /// The result file's name (in the sweep's folder), empty unless done.
    pub file: String,
    /// The job's numbers, where done: relax `[energy, iterations]`; neb
    /// `[forward barrier, backward barrier, iterations]`; continue
    /// `[branches, bifurcations of the first branch, snap-throughs, the first
    /// branch's last energy]`.
    pub numbers: Option<Vec<f64>>,
}

/// The job's numbers in the result file `path`.
pub fn numbers(job: Job, path: &Path) -> Option<Vec<f64>> {
    let f = hdf5::File::open(path).ok()?;
    match job {
        Job::Relax => {
            let solver = f.group("solver").ok()?;
            let iterations = solver.attr("iterations").ok()?.read_scalar::<u64>().ok()?;
            Some(vec![read_f64(&f, "energy").ok()?, iterations as f64])
        }
        Job::Neb => {
            let iterations = f.attr("iterations").ok()?.read_scalar::<u64>().ok()?;
            Some(vec![
                read_f64(&f, "forward_barrier").ok()?,
                read_f64(&f, "backward_barrier").ok()?,
                iterations as f64,
            ])
        }
        Job::Continue => {
            let branches = f.attr("branches").ok()?.read_scalar::<u64>().ok()?;
            // the branch file's points are stacked branch by branch: the
            // first branch's are the first `points[0]`
            let g = f.group("branches").ok()?;
            let read = |name: &str| crate::files::h5::read_f64s(&g.dataset(name).ok()?).ok();
            let first_points = *read("points")?.first()? as usize;
            let energy = read("energy")?;
            let bifurcations = g
                .dataset("bifurcations/branch_index")
                .ok()
                .and_then(|d| crate::files::h5::read_f64s(&d).ok())
                .map_or(0, |b| b.iter().filter(|&&k| k == 0.0).count());
            let jumps = f.dataset("jumps/fold").map_or(0, |d| d.size());
            Some(vec![
                branches as f64,
                bifurcations as f64,
                jumps as f64,
                *energy.get(first_points.checked_sub(1)?)?,
            ])
        }
    }
}

/// Writes the summary of `rows` to `path` atomically.
pub fn write(path: &Path, sweep: &Head, rows: &[Row]) -> Result<()> {
    write_atomically(path, |file| {
        (|| -> hdf5::Result<()> {
            let n = rows.len();
            attr_str(file, "format", FORMAT)?;
            attr_u64(file, "format_version", FORMAT_VERSION)?;
            attr_str(file, "pellicle_version", env!("CARGO_PKG_VERSION"))?;
            attr_str(file, "sweep", sweep.source)?;
            attr_str(file, "job", sweep.job.name())?;
            attr_u64(file, "points", n as u64)?;
            let col = |f: &dyn Fn(&Row) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
            h5::index(file, "point", n, "the point's index in the sweep")?;
            dataset(file, "index", &col(&|r| r.index as f64), &[("point", n)], "1", "the point's index in the sweep")?;
            let axes = file.create_group("axes")?;
            for (k, key) in sweep.keys.iter().enumerate() {
                dataset(&axes, key, &col(&|r| r.values[k]), &[("point", n)], "scene units", &format!("the value of `{key}` at each point"))?;
            }
            dataset(file, "status", &col(&|r| f64::from(r.status)), &[("point", n)], "1", "the job's exit code: 0 a minimum / a first-order saddle, 2 not converged, 3 converged to another critical point (all three done); 1 failed; -1 missing; -2 killed by a signal")?;
            dataset(file, "seconds", &col(&|r| r.seconds), &[("point", n)], "s", "wall time of the point's job (0 where missing)")?;
            let done: Vec<u8> = rows.iter().map(|r| u8::from(r.numbers.is_some())).collect();
            mask(file, "done", &done, "point", "1 where the point has a result (the job's numbers below are its; 0 elsewhere, where they are 0)")?;
            let number = |k: usize| col(&|r| r.numbers.as_ref().map_or(0.0, |v| v[k]));
            match sweep.job {
                Job::Relax => {
                    dataset(file, "energy", &number(0), &[("point", n)], "energy", "the relaxed energy")?;
                    dataset(file, "iterations", &number(1), &[("point", n)], "1", "iterations of the endpoint finder")?;
                }
                Job::Continue => {
                    dataset(file, "branches", &number(0), &[("point", n)], "1", "branches followed (the first and its side branches)")?;
                    dataset(file, "bifurcations", &number(1), &[("point", n)], "1", "bifurcations located on the first branch")?;
                    dataset(file, "jumps", &number(2), &[("point", n)], "1", "snap-throughs past folds where a minimum disappears")?;
                    dataset(file, "end_energy", &number(3), &[("point", n)], "energy", "the first branch's energy at its last point")?;
                }
                Job::Neb => {
                    dataset(file, "forward_barrier", &number(0), &[("point", n)], "energy", "the saddle's energy minus the first endpoint's")?;
                    dataset(file, "backward_barrier", &number(1), &[("point", n)], "energy", "the saddle's energy minus the last endpoint's")?;
                    dataset(file, "iterations", &number(2), &[("point", n)], "1", "band iterations")?;
                }
            }
            let strings = |name: &str, f: &dyn Fn(&Row) -> &str, description: &str| {
                h5::strings(file, name, &rows.iter().map(f).collect::<Vec<_>>(), "point", description)
            };
            strings("file", &|r| r.file.as_str(), "the result file's name in the sweep's folder (empty unless done)")?;
            strings("reason", &|r| r.reason.as_str(), "why the point failed (empty unless failed)")?;
            Ok(())
        })()
        .map_err(err(path))
    })
}
