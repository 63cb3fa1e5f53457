//! Checkpoint files (format `pellicle-checkpoint`) of the `neb` job: what the
//! job was asked (its scene as given and its arguments), every band run it has
//! finished, and the state of the band run in progress
//! ([`crate::numerics::neb::BandState`]). `pellicle neb --resume FILE` runs the
//! job again from them: finished band runs are taken as they are, the one in
//! progress continues from its state, and the result is the uninterrupted
//! job's, to the bit, with the same number of threads.
//!
//! Layout: root attributes `format`, `version`, `job` (`neb`), `scene` (the
//! TOML text as given), `scene_name`, `output`, `estimate` (0/1), `threads`,
//! and `from`, `to`, `initial` where given; `finished/NNN` per finished band
//! run (`images` [m, dim], `energies` [m], `gradients` [m, dim], `tangential`
//! [m], `perpendicular` [m], `history` [k, 4] with columns iteration,
//! max_force, max_energy, seconds; attributes `iterations`, `converged`,
//! `reason`, and `climbing` where an image climbed); `current` for the run in
//! progress (`images`, `history`, `memory/NAME` 1-D arrays; attributes
//! `iteration`, `climbing_on`).

use crate::error::{Error, Result};
use crate::files::h5::{self, attr_bool, attr_str, attr_u64, dataset, err, read_str};
use crate::numerics::neb::{Band, BandState, HistoryRow};
use std::path::{Path, PathBuf};

/// Value of the root attribute `format`.
pub const FORMAT: &str = "pellicle-checkpoint";

/// Layout version.
pub const VERSION: u64 = 1;

/// What a `neb` job was asked.
#[derive(Clone, Debug, PartialEq)]
pub struct NebJob {
    /// The scene's TOML text as given, and its name.
    pub scene: String,
    pub scene_name: String,
    /// Saved shapes as endpoints (`--from`, `--to`), or a stored band (`--initial`).
    pub from: Option<PathBuf>,
    pub to: Option<PathBuf>,
    pub initial: Option<PathBuf>,
    /// The path file the job writes.
    pub output: PathBuf,
    /// Whether it estimates the barrier's discretization error.
    pub estimate: bool,
}

/// A checkpoint: the job, its finished band runs in order, and the run in
/// progress.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    pub job: NebJob,
    pub finished: Vec<Band>,
    pub current: Option<BandState>,
    /// The number of threads of the run that wrote it (a resumed run with
    /// another number agrees only to rounding).
    pub threads: usize,
}

/// Writes `c` to `path` atomically (the previous checkpoint stays whole until
/// the new one is complete).
pub fn write(path: &Path, c: &Checkpoint) -> Result<()> {
    h5::write_atomically(path, |file| fill(file, c).map_err(err(path)))
}

fn fill(file: &hdf5::File, c: &Checkpoint) -> hdf5::Result<()> {
    attr_str(file, "format", FORMAT)?;
    attr_u64(file, "version", VERSION)?;
    attr_str(file, "job", "neb")?;
    let job = &c.job;
    attr_str(file, "scene", &job.scene)?;
    attr_str(file, "scene_name", &job.scene_name)?;
    attr_str(file, "output", &job.output.to_string_lossy())?;
    attr_bool(file, "estimate", job.estimate)?;
    attr_u64(file, "threads", c.threads as u64)?;
    for (name, p) in [
        ("from", &job.from),
        ("to", &job.to),
        ("initial", &job.initial),
    ] {
        if let Some(p) = p {
            attr_str(file, name, &p.to_string_lossy())?;
        }
    }
    let finished = file.create_group("finished")?;
    for (k, band) in c.finished.iter().enumerate() {
        let g = finished.create_group(&format!("{k:03}"))?;
        points(
            &g,
            "images",
            &band.images,
            "the band's images (free coefficients)",
        )?;
        points(
            &g,
            "gradients",
            &band.gradients,
            "the Euclidean gradient at each image",
        )?;
        for (name, v, what) in [
            ("energies", &band.energies, "each image's energy"),
            ("tangential", &band.tangential, "−∇E·τ at each image"),
            ("perpendicular", &band.perpendicular, "‖F⊥‖ at each image"),
        ] {
            dataset(&g, name, v, &[v.len()], "energy", what)?;
        }
        history(&g, &band.history)?;
        attr_u64(&g, "iterations", band.iterations as u64)?;
        attr_bool(&g, "converged", band.converged)?;
        attr_str(&g, "reason", &band.reason)?;
        if let Some(c) = band.climbing {
            attr_u64(&g, "climbing", c as u64)?;
        }
    }
    if let Some(s) = &c.current {
        let g = file.create_group("current")?;
        points(
            &g,
            "images",
            &s.images,
            "the band's images at the top of the iteration",
        )?;
        history(&g, &s.history)?;
        attr_u64(&g, "iteration", s.iteration as u64)?;
        attr_bool(&g, "climbing_on", s.climbing_on)?;
        let memory = g.create_group("memory")?;
        for (name, v) in &s.memory {
            dataset(
                &memory,
                name,
                v,
                &[v.len()],
                "1",
                "the band optimizer's memory",
            )?;
        }
    }
    Ok(())
}

/// Writes `rows` (equal lengths) as a 2-D dataset.
fn points(g: &hdf5::Group, name: &str, rows: &[Vec<f64>], what: &str) -> hdf5::Result<()> {
    let dim = rows.first().map_or(0, Vec::len);
    dataset(g, name, &rows.concat(), &[rows.len(), dim], "1", what)
}

fn history(g: &hdf5::Group, rows: &[HistoryRow]) -> hdf5::Result<()> {
    let flat: Vec<f64> = rows
        .iter()
        .flat_map(|r| [r.iteration as f64, r.max_force, r.max_energy, r.seconds])
        .collect();
    dataset(
        g,
        "history",
        &flat,
        &[rows.len(), 4],
        "1",
        "per iteration: iteration, largest force, highest energy, seconds",
    )
}

/// Reads the checkpoint at `path`; every refusal names the group or attribute.
pub fn read(path: &Path) -> Result<Checkpoint> {
    let file = h5::open(path, FORMAT, "checkpoint")?;
    let bad = |what: &str, why: &str| Error::file(path, format!("`{what}`: {why}"));
    let version = file
        .attr("version")
        .and_then(|a| a.read_scalar::<u64>())
        .map_err(|_| bad("version", "missing or not an integer"))?;
    if version != VERSION {
        return Err(bad(
            "version",
            &format!("layout {version}; this pellicle reads {VERSION}"),
        ));
    }
    let text = |name: &str| read_str(&file, name).map_err(|_| bad(name, "missing or not a string"));
    let optional = |name: &str| {
        file.attr(name)
            .is_ok()
            .then(|| text(name).map(PathBuf::from))
            .transpose()
    };
    let flag = |loc: &hdf5::Location, name: &str| -> Result<bool> {
        match loc.attr(name).and_then(|a| a.read_scalar::<u8>()) {
            Ok(0) => Ok(false),
            Ok(1) => Ok(true),
            _ => Err(bad(name, "missing or not 0/1")),
        }
    };
    let number = |loc: &hdf5::Location, name: &str| -> Result<u64> {
        loc.attr(name)
            .and_then(|a| a.read_scalar::<u64>())
            .map_err(|_| bad(name, "missing or not a non-negative integer"))
    };
    let job = NebJob {
        scene: text("scene")?,
        scene_name: text("scene_name")?,
        from: optional("from")?,
        to: optional("to")?,
        initial: optional("initial")?,
        output: PathBuf::from(text("output")?),
        estimate: flag(&file, "estimate")?,
    };
    let finished_group = file
        .group("finished")
        .map_err(|_| bad("finished", "missing group"))?;
    let mut names = finished_group.member_names().map_err(err(path))?;
    names.sort();
    let mut finished = vec![];
    for (k, name) in names.iter().enumerate() {
        let at = format!("finished/{name}");
        if *name != format!("{k:03}") {
            return Err(bad(
                &at,
                &format!("expected finished/{k:03}: the runs are numbered from 000 without gaps"),
            ));
        }
        let g = finished_group
            .group(name)
            .map_err(|_| bad(&at, "not a group"))?;
        let images = read_points(&g, &at, "images", path)?;
        let m = images.len();
        let gradients = read_points(&g, &at, "gradients", path)?;
        let vector = |n: &str| read_vector(&g, &format!("{at}/{n}"), n, m, path);
        let climbing = match g.attr("climbing") {
            Ok(_) => match number(&g, "climbing")? as usize {
                c if c > 0 && c + 1 < m => Some(c),
                c => {
                    return Err(bad(
                        &format!("{at}:climbing"),
                        &format!("image {c} is not a movable image of {m}"),
                    ))
                }
            },
            Err(_) => None,
        };
        if gradients.len() != m || gradients.first().map(Vec::len) != images.first().map(Vec::len) {
            return Err(bad(
                &format!("{at}/gradients"),
                "not the shape of its images",
            ));
        }
        finished.push(Band {
            energies: vector("energies")?,
            tangential: vector("tangential")?,
            perpendicular: vector("perpendicular")?,
            images,
            gradients,
            climbing,
            converged: flag(&g, "converged")?,
            iterations: number(&g, "iterations")? as usize,
            reason: read_str(&g, "reason")
                .map_err(|_| bad(&format!("{at}:reason"), "missing or not a string"))?,
            history: read_history(&g, &at, path)?,
        });
    }
    let current = match file.group("current") {
        Err(_) => None,
        Ok(g) => {
            let images = read_points(&g, "current", "images", path)?;
            let memory_group = g
                .group("memory")
                .map_err(|_| bad("current/memory", "missing group"))?;
            let mut memory = vec![];
            for name in memory_group.member_names().map_err(err(path))? {
                let v: Vec<f64> = memory_group
                    .dataset(&name)
                    .and_then(|d| d.read_raw())
                    .map_err(|_| {
                        bad(&format!("current/memory/{name}"), "not an array of numbers")
                    })?;
                if v.iter().any(|x| !x.is_finite()) {
                    return Err(bad(
                        &format!("current/memory/{name}"),
                        "holds a non-finite number",
                    ));
                }
                memory.push((name, v));
            }
            Some(BandState {
                images,
                iteration: number(&g, "iteration")? as usize,
                history: read_history(&g, "current", path)?,
                climbing_on: flag(&g, "climbing_on")?,
                memory,
            })
        }
    };
    Ok(Checkpoint {
        job,
        finished,
        current,
        threads: number(&file, "threads")? as usize,
    })
}

/// The 2-D dataset `name` of `g` (at `at`) as rows of finite numbers.
fn read_points(g: &hdf5::Group, at: &str, name: &str, path: &Path) -> Result<Vec<Vec<f64>>> {
    let where_ = format!("{at}/{name}");
    let bad = |why: &str| Error::file(path, format!("`{where_}`: {why}"));
    let ds = g.dataset(name).map_err(|_| bad("missing dataset"))?;
    let shape = ds.shape();
    let [m, dim] = shape[..] else {
        return Err(bad(&format!(
            "shape {shape:?}, expected [images, coefficients]"
        )));
    };
    if m < 3 || dim == 0 {
        return Err(bad(&format!(
            "shape {shape:?}: a band has at least 3 images of at least one coefficient"
        )));
    }
    let flat: Vec<f64> = ds.read_raw().map_err(|_| bad("not an array of numbers"))?;
    if flat.iter().any(|x| !x.is_finite()) {
        return Err(bad("holds a non-finite number"));
    }
    Ok(flat.chunks(dim).map(<[f64]>::to_vec).collect())
}

/// The 1-D dataset `name` of `g` of `len` finite numbers.
fn read_vector(
    g: &hdf5::Group,
    where_: &str,
    name: &str,
    len: usize,
    path: &Path,
) -> Result<Vec<f64>> {
    let bad = |why: &str| Error::file(path, format!("`{where_}`: {why}"));
    let v: Vec<f64> = g
        .dataset(name)
        .and_then(|d| d.read_raw())
        .map_err(|_| bad("missing or not an array of numbers"))?;
    if v.len() != len {
        return Err(bad(&format!(
            "{} entries, not one per image ({len})",
            v.len()
        )));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(bad("holds a non-finite number"));
    }
    Ok(v)
}

/// The `history` dataset of `g` (at `at`).
fn read_history(g: &hdf5::Group, at: &str, path: &Path) -> Result<Vec<HistoryRow>> {
    let bad = |why: &str| Error::file(path, format!("`{at}/history`: {why}"));
    let ds = g.dataset("history").map_err(|_| bad("missing dataset"))?;
    if !matches!(ds.shape()[..], [_, 4]) {
        return Err(bad(&format!(
            "shape {:?}, expected [iterations, 4]",
            ds.shape()
        )));
    }
    let flat: Vec<f64> = ds.read_raw().map_err(|_| bad("not an array of numbers"))?;
    flat.chunks(4)
        .map(|r| {
            if r.iter().any(|x| !x.is_finite()) || r[0] < 0.0 || r[0].fract() != 0.0 {
                return Err(bad("a row is not (iteration, force, energy, seconds)"));
            }
            Ok(HistoryRow {
                iteration: r[0] as usize,
                max_force: r[1],
                max_energy: r[2],
                seconds: r[3],
            })
        })
        .collect()
}
