//! Checkpoint files (format `pellicle-checkpoint`) of the `neb` and `continue`
//! jobs: what the job was asked (its scene as given and its arguments), every
//! band run and every branch it has finished, and the state of the band run or
//! branch in progress ([`crate::numerics::neb::BandState`],
//! [`crate::numerics::continuation::FollowState`]). `pellicle neb --resume FILE`
//! (`continue --resume FILE`) runs the job again from them: finished runs are
//! taken as they are, the one in progress continues from its state, and the
//! result is the uninterrupted job's, to the bit, with the same number of
//! threads.
//!
//! Layout: root attributes `format`, `version`, `job` (`neb` or `continue`),
//! `scene` (the TOML text as given), `scene_name`, `output`, `threads`; for
//! `neb` `estimate` (0/1) and `from`, `to`, `initial`, `network` where given; for
//! `continue` `guess`, `param`, `to`, `switch`, `switch_all`, `barriers` and
//! `from`, `step`, `max_step`, `max_points` where given. `finished/NNN` per
//! finished band run (`images` [m, dim], `energies` [m], `gradients` [m, dim],
//! `tangential` [m], `perpendicular` [m], `history` [k, 4] with columns
//! iteration, max_force, max_energy, seconds; attributes `iterations`,
//! `converged`, `reason`, and `climbing` where an image climbed); `current`
//! for the band run in progress (`images`, `history`, `memory/NAME` 1-D
//! arrays; attributes `iteration`, `climbing_on`). `branches/NNN` per finished
//! branch (`points` and `bifurcations` groups, see [`write_points`] and
//! [`write_bifurcations`]; attribute `stop`); `current_branch` for the branch
//! in progress (`points`, `current` (one point), `bifurcations`, `tangent`
//! [dim]; attributes `hat`, `tangent_lambda`, `step`).

use crate::error::{Error, Result};
use crate::files::h5::{self, array, attr_bool, attr_f64, attr_str, attr_u64, err, read_str};
use crate::jobs::branch::Request;
use crate::numerics::continuation::{Bifurcation, Branch, FollowState, Kind, Point, Stop};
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
    /// A network file whose lowest path the job runs (`--network`).
    pub network: Option<PathBuf>,
    /// The path file the job writes.
    pub output: PathBuf,
    /// Whether it estimates the barrier's discretization error.
    pub estimate: bool,
}

/// What a `continue` job was asked.
#[derive(Clone, Debug, PartialEq)]
pub struct ContinueJob {
    /// The scene's TOML text as given, and its name.
    pub scene: String,
    pub scene_name: String,
    /// The start (`--guess`; a saved shape by its absolute path).
    pub guess: String,
    pub request: Request,
    /// The branch file the job writes.
    pub output: PathBuf,
}

/// The job a checkpoint belongs to.
#[derive(Clone, Debug, PartialEq)]
pub enum Job {
    Neb(NebJob),
    Continue(ContinueJob),
}

impl Job {
    /// The scene's TOML text as given.
    pub fn scene(&self) -> &str {
        match self {
            Job::Neb(j) => &j.scene,
            Job::Continue(j) => &j.scene,
        }
    }

    /// The command's name.
    pub fn name(&self) -> &'static str {
        match self {
            Job::Neb(_) => "neb",
            Job::Continue(_) => "continue",
        }
    }
}

/// A checkpoint: the job, its finished band runs and branches in order, and
/// the band run or branch in progress.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    pub job: Job,
    pub finished: Vec<Band>,
    pub current: Option<BandState>,
    pub branches: Vec<Branch>,
    pub current_branch: Option<FollowState>,
    /// The number of threads of the run that wrote it.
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
    attr_str(file, "job", c.job.name())?;
    attr_u64(file, "threads", c.threads as u64)?;
    match &c.job {
        Job::Neb(job) => {
            attr_str(file, "scene", &job.scene)?;
            attr_str(file, "scene_name", &job.scene_name)?;
            attr_str(file, "output", &job.output.to_string_lossy())?;
            attr_bool(file, "estimate", job.estimate)?;
            for (name, p) in [
                ("from", &job.from),
                ("to", &job.to),
                ("initial", &job.initial),
                ("network", &job.network),
            ] {
                if let Some(p) = p {
                    attr_str(file, name, &p.to_string_lossy())?;
                }
            }
        }
        Job::Continue(job) => {
            let r = &job.request;
            attr_str(file, "scene", &job.scene)?;
            attr_str(file, "scene_name", &job.scene_name)?;
            attr_str(file, "output", &job.output.to_string_lossy())?;
            attr_str(file, "guess", &job.guess)?;
            attr_str(file, "param", &r.key)?;
            attr_f64(file, "to", r.to)?;
            attr_bool(file, "switch", r.switch)?;
            attr_bool(file, "switch_all", r.switch_all)?;
            attr_u64(file, "barriers", r.barriers as u64)?;
            for (name, x) in [("from", r.from), ("step", r.step), ("max_step", r.max_step)] {
                if let Some(x) = x {
                    attr_f64(file, name, x)?;
                }
            }
            if let Some(n) = r.max_points {
                attr_u64(file, "max_points", n as u64)?;
            }
        }
    }
    let finished = file.create_group("finished")?;
    for (k, band) in c.finished.iter().enumerate() {
        let g = finished.create_group(&format!("{k:03}"))?;
        rows(
            &g,
            "images",
            &band.images,
            "the band's images (free coefficients)",
        )?;
        rows(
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
            array(&g, name, v, &[v.len()], what)?;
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
        rows(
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
            array(&memory, name, v, &[v.len()], "the band optimizer's memory")?;
        }
    }
    let branches = file.create_group("branches")?;
    for (k, b) in c.branches.iter().enumerate() {
        let g = branches.create_group(&format!("{k:03}"))?;
        write_points(&g.create_group("points")?, &b.points)?;
        write_bifurcations(&g.create_group("bifurcations")?, &b.bifurcations)?;
        attr_str(&g, "stop", stop_name(&b.stop))?;
    }
    if let Some(s) = &c.current_branch {
        let g = file.create_group("current_branch")?;
        write_points(&g.create_group("points")?, &s.points)?;
        write_points(
            &g.create_group("current")?,
            std::slice::from_ref(&s.current),
        )?;
        write_bifurcations(&g.create_group("bifurcations")?, &s.bifurcations)?;
        let t = &s.tangent.0;
        array(
            &g,
            "tangent",
            t,
            &[t.len()],
            "the unit tangent's coefficient part",
        )?;
        attr_f64(&g, "tangent_lambda", s.tangent.1)?;
        attr_f64(&g, "hat", s.hat)?;
        attr_f64(&g, "step", s.step)?;
    }
    Ok(())
}

/// Writes `rows` (equal lengths) as a 2-D dataset.
fn rows(g: &hdf5::Group, name: &str, rows: &[Vec<f64>], what: &str) -> hdf5::Result<()> {
    let dim = rows.first().map_or(0, Vec::len);
    array(g, name, &rows.concat(), &[rows.len(), dim], what)
}

fn history(g: &hdf5::Group, rows: &[HistoryRow]) -> hdf5::Result<()> {
    let flat: Vec<f64> = rows
        .iter()
        .flat_map(|r| [r.iteration as f64, r.max_force, r.max_energy, r.seconds])
        .collect();
    array(
        g,
        "history",
        &flat,
        &[rows.len(), 4],
        "per iteration: iteration, largest force, highest energy, seconds",
    )
}

/// The name of a branch's stop.
fn stop_name(stop: &Stop) -> &'static str {
    match stop {
        Stop::Reached => "reached",
        Stop::Returned => "returned",
        Stop::MaxPoints => "max_points",
        Stop::StepTooSmall => "step_too_small",
    }
}

/// Per-point numbers of a branch, as [`write_points`] stores them.
const POINT_COLUMNS: [&str; 8] = [
    "lambda",
    "energy",
    "gradient_norm",
    "unstable",
    "iterations",
    "step",
    "slope",
    "lowest_count",
];

/// Writes the branch points `points` into `g`: `lambda`, `energy`,
/// `gradient_norm`, `unstable`, `iterations`, `step`, `slope`, `lowest_count`
/// (`[N]`), `x` (`[N, dim]`) and `lowest` (every point's lowest eigenvalues,
/// `lowest_count` of them, one point after the other).
pub fn write_points(g: &hdf5::Group, points: &[Point]) -> hdf5::Result<()> {
    let n = points.len();
    let value = |p: &Point, k: usize| match k {
        0 => p.lambda,
        1 => p.energy,
        2 => p.gradient_norm,
        3 => p.unstable as f64,
        4 => p.iterations as f64,
        5 => p.step,
        6 => p.slope,
        _ => p.lowest.len() as f64,
    };
    for (k, name) in POINT_COLUMNS.iter().enumerate() {
        let v: Vec<f64> = points.iter().map(|p| value(p, k)).collect();
        array(g, name, &v, &[n], "per branch point")?;
    }
    let dim = points.first().map_or(0, |p| p.x.len());
    let x: Vec<f64> = points.iter().flat_map(|p| p.x.iter().copied()).collect();
    array(g, "x", &x, &[n, dim], "free coefficients")?;
    let lowest: Vec<f64> = points
        .iter()
        .flat_map(|p| p.lowest.iter().copied())
        .collect();
    array(
        g,
        "lowest",
        &lowest,
        &[lowest.len()],
        "lowest eigenvalues, point after point",
    )
}

/// Writes `bifurcations` into `g`: `kind` (0 fold, 1 branch point), `index`,
/// `crossing`, `iterations`, `bracket` (`[B]`) and `mode` (`[B, dim]`).
pub fn write_bifurcations(g: &hdf5::Group, bifurcations: &[Bifurcation]) -> hdf5::Result<()> {
    let n = bifurcations.len();
    let col =
        |f: &dyn Fn(&Bifurcation) -> f64| -> Vec<f64> { bifurcations.iter().map(f).collect() };
    for (name, v) in [
        (
            "kind",
            col(&|b| f64::from(u8::from(b.kind == Kind::BranchPoint))),
        ),
        ("index", col(&|b| b.index as f64)),
        ("crossing", col(&|b| b.crossing as f64)),
        ("iterations", col(&|b| b.iterations as f64)),
        ("bracket", col(&|b| b.bracket)),
    ] {
        array(g, name, &v, &[n], "per bifurcation")?;
    }
    let dim = bifurcations.first().map_or(0, |b| b.mode.len());
    let modes: Vec<f64> = bifurcations
        .iter()
        .flat_map(|b| b.mode.iter().copied())
        .collect();
    array(g, "mode", &modes, &[n, dim], "critical modes")
}

/// Reads what a checkpoint file holds, each refusal naming the group,
/// dataset or attribute and the reason.
struct Reader<'a> {
    file: hdf5::File,
    path: &'a Path,
}

impl Reader<'_> {
    fn bad(&self, what: &str, why: &str) -> Error {
        Error::file(self.path, format!("`{what}`: {why}"))
    }

    fn text(&self, loc: &hdf5::Location, at: &str, name: &str) -> Result<String> {
        read_str(loc, name).map_err(|_| self.bad(&format!("{at}{name}"), "missing or not a string"))
    }

    fn flag(&self, loc: &hdf5::Location, at: &str, name: &str) -> Result<bool> {
        match loc.attr(name).and_then(|a| a.read_scalar::<u8>()) {
            Ok(0) => Ok(false),
            Ok(1) => Ok(true),
            _ => Err(self.bad(&format!("{at}{name}"), "missing or not 0/1")),
        }
    }

    fn count(&self, loc: &hdf5::Location, at: &str, name: &str) -> Result<usize> {
        loc.attr(name)
            .and_then(|a| a.read_scalar::<u64>())
            .map(|n| n as usize)
            .map_err(|_| {
                self.bad(
                    &format!("{at}{name}"),
                    "missing or not a non-negative integer",
                )
            })
    }

    fn number(&self, loc: &hdf5::Location, at: &str, name: &str) -> Result<f64> {
        loc.attr(name)
            .and_then(|a| a.read_scalar::<f64>())
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.bad(&format!("{at}{name}"), "missing or not a finite number"))
    }

    /// The `f64` dataset `name` of `g` (at `at`) with its shape, every entry
    /// finite.
    fn array(&self, g: &hdf5::Group, at: &str, name: &str) -> Result<(Vec<f64>, Vec<usize>)> {
        let where_ = format!("{at}/{name}");
        let ds = g
            .dataset(name)
            .map_err(|_| self.bad(&where_, "missing dataset"))?;
        let v: Vec<f64> =
            h5::read_f64s(&ds).map_err(|_| self.bad(&where_, "not an array of numbers"))?;
        if v.iter().any(|x| !x.is_finite()) {
            return Err(self.bad(&where_, "holds a non-finite number"));
        }
        Ok((v, ds.shape()))
    }

    /// The 1-D dataset `name` of `len` entries (any length: `None`).
    fn vector(
        &self,
        g: &hdf5::Group,
        at: &str,
        name: &str,
        len: Option<usize>,
    ) -> Result<Vec<f64>> {
        let (v, shape) = self.array(g, at, name)?;
        match len {
            Some(l) if shape != [l] => Err(self.bad(
                &format!("{at}/{name}"),
                &format!("shape {shape:?}, expected [{l}]"),
            )),
            None if shape.len() != 1 => Err(self.bad(
                &format!("{at}/{name}"),
                &format!("shape {shape:?}, expected 1-D"),
            )),
            _ => Ok(v),
        }
    }

    /// The 2-D dataset `name` as rows (`rows` of them where given).
    fn rows(
        &self,
        g: &hdf5::Group,
        at: &str,
        name: &str,
        rows: Option<usize>,
    ) -> Result<Vec<Vec<f64>>> {
        let (v, shape) = self.array(g, at, name)?;
        match shape[..] {
            [m, dim] if rows.is_none_or(|r| r == m) && (dim > 0 || m == 0) => {
                Ok(v.chunks(dim.max(1)).map(<[f64]>::to_vec).collect())
            }
            _ => Err(self.bad(
                &format!("{at}/{name}"),
                &format!(
                    "shape {shape:?}, expected [{}, coefficients]",
                    rows.map_or("rows".into(), |r| r.to_string())
                ),
            )),
        }
    }

    /// A count stored as a floating-point number.
    fn whole(&self, x: f64, at: &str) -> Result<usize> {
        if x >= 0.0 && x.fract() == 0.0 && x < 2f64.powi(53) {
            Ok(x as usize)
        } else {
            Err(self.bad(at, &format!("{x} is not a count")))
        }
    }

    fn group(&self, loc: &hdf5::Group, name: &str, at: &str) -> Result<hdf5::Group> {
        loc.group(name)
            .map_err(|_| self.bad(&format!("{at}{name}"), "missing group"))
    }

    /// The groups `000`, `001` … of `g` in order.
    fn numbered(&self, g: &hdf5::Group, at: &str) -> Result<Vec<(String, hdf5::Group)>> {
        let mut names = g.member_names().map_err(err(self.path))?;
        names.sort();
        names
            .into_iter()
            .enumerate()
            .map(|(k, name)| {
                let here = format!("{at}/{name}");
                if name != format!("{k:03}") {
                    return Err(self.bad(
                        &here,
                        &format!("expected {at}/{k:03}: numbered from 000 without gaps"),
                    ));
                }
                let sub = g.group(&name).map_err(|_| self.bad(&here, "not a group"))?;
                Ok((here, sub))
            })
            .collect()
    }

    fn history(&self, g: &hdf5::Group, at: &str) -> Result<Vec<HistoryRow>> {
        let (flat, shape) = self.array(g, at, "history")?;
        if !matches!(shape[..], [_, 4]) {
            return Err(self.bad(
                &format!("{at}/history"),
                &format!("shape {shape:?}, expected [iterations, 4]"),
            ));
        }
        flat.chunks(4)
            .map(|r| {
                Ok(HistoryRow {
                    iteration: self.whole(r[0], &format!("{at}/history"))?,
                    max_force: r[1],
                    max_energy: r[2],
                    seconds: r[3],
                })
            })
            .collect()
    }

    fn band(&self, at: &str, g: &hdf5::Group) -> Result<Band> {
        let images = self.rows(g, at, "images", None)?;
        let m = images.len();
        if m < 3 || images[0].is_empty() {
            return Err(self.bad(
                &format!("{at}/images"),
                "a band has at least 3 images of at least one coefficient",
            ));
        }
        let gradients = self.rows(g, at, "gradients", Some(m))?;
        if gradients[0].len() != images[0].len() {
            return Err(self.bad(&format!("{at}/gradients"), "not the shape of the images"));
        }
        let climbing = match g.attr("climbing") {
            Err(_) => None,
            Ok(_) => match self.count(g, &format!("{at}:"), "climbing")? {
                c if c > 0 && c + 1 < m => Some(c),
                c => {
                    return Err(self.bad(
                        &format!("{at}:climbing"),
                        &format!("image {c} is not a movable image of {m}"),
                    ))
                }
            },
        };
        Ok(Band {
            energies: self.vector(g, at, "energies", Some(m))?,
            tangential: self.vector(g, at, "tangential", Some(m))?,
            perpendicular: self.vector(g, at, "perpendicular", Some(m))?,
            images,
            gradients,
            climbing,
            converged: self.flag(g, &format!("{at}:"), "converged")?,
            iterations: self.count(g, &format!("{at}:"), "iterations")?,
            reason: self.text(g, &format!("{at}:"), "reason")?,
            history: self.history(g, at)?,
        })
    }

    fn band_state(&self, g: &hdf5::Group) -> Result<BandState> {
        let at = "current";
        let images = self.rows(g, at, "images", None)?;
        if images.len() < 3 || images[0].is_empty() {
            return Err(self.bad(
                "current/images",
                "a band has at least 3 images of at least one coefficient",
            ));
        }
        let memory_group = self.group(g, "memory", "current/")?;
        let mut memory = vec![];
        for name in memory_group.member_names().map_err(err(self.path))? {
            let v = self.vector(&memory_group, "current/memory", &name, None)?;
            memory.push((name, v));
        }
        Ok(BandState {
            images,
            iteration: self.count(g, "current:", "iteration")?,
            history: self.history(g, at)?,
            climbing_on: self.flag(g, "current:", "climbing_on")?,
            memory,
        })
    }

    fn points(&self, g: &hdf5::Group, at: &str) -> Result<Vec<Point>> {
        let cols: Vec<Vec<f64>> = POINT_COLUMNS
            .iter()
            .map(|name| self.vector(g, at, name, None))
            .collect::<Result<_>>()?;
        let n = cols[0].len();
        if cols.iter().any(|c| c.len() != n) {
            return Err(self.bad(at, "its per-point datasets differ in length"));
        }
        let x = self.rows(g, at, "x", Some(n))?;
        let lowest = self.vector(g, at, "lowest", None)?;
        let counts: Vec<usize> = cols[7]
            .iter()
            .map(|&c| self.whole(c, &format!("{at}/lowest_count")))
            .collect::<Result<_>>()?;
        // a checked sum: hostile counts (each < 2⁵³) could wrap it around
        let total = counts.iter().try_fold(0usize, |a, &c| a.checked_add(c));
        if total != Some(lowest.len()) {
            return Err(self.bad(
                &format!("{at}/lowest"),
                "not as many eigenvalues as lowest_count says",
            ));
        }
        let mut offset = 0;
        (0..n)
            .map(|i| {
                let lowest_i = lowest[offset..offset + counts[i]].to_vec();
                offset += counts[i];
                Ok(Point {
                    lambda: cols[0][i],
                    energy: cols[1][i],
                    gradient_norm: cols[2][i],
                    unstable: self.whole(cols[3][i], &format!("{at}/unstable"))?,
                    iterations: self.whole(cols[4][i], &format!("{at}/iterations"))?,
                    step: cols[5][i],
                    slope: cols[6][i],
                    lowest: lowest_i,
                    x: x[i].clone(),
                })
            })
            .collect()
    }

    fn bifurcations(&self, g: &hdf5::Group, at: &str) -> Result<Vec<Bifurcation>> {
        let col = |name: &str| self.vector(g, at, name, None);
        let (kind, index, crossing, iterations, bracket) = (
            col("kind")?,
            col("index")?,
            col("crossing")?,
            col("iterations")?,
            col("bracket")?,
        );
        let n = kind.len();
        if [&index, &crossing, &iterations, &bracket]
            .iter()
            .any(|c| c.len() != n)
        {
            return Err(self.bad(at, "its per-bifurcation datasets differ in length"));
        }
        let modes = self.rows(g, at, "mode", Some(n))?;
        (0..n)
            .map(|i| {
                Ok(Bifurcation {
                    kind: match kind[i] {
                        0.0 => Kind::Fold,
                        1.0 => Kind::BranchPoint,
                        k => {
                            return Err(self.bad(
                                &format!("{at}/kind"),
                                &format!("{k} is not 0 (fold) or 1 (branch point)"),
                            ))
                        }
                    },
                    index: self.whole(index[i], &format!("{at}/index"))?,
                    crossing: self.whole(crossing[i], &format!("{at}/crossing"))?,
                    iterations: self.whole(iterations[i], &format!("{at}/iterations"))?,
                    bracket: bracket[i],
                    mode: modes[i].clone(),
                })
            })
            .collect()
    }

    fn branch(&self, at: &str, g: &hdf5::Group) -> Result<Branch> {
        let stop = match self.text(g, &format!("{at}:"), "stop")?.as_str() {
            "reached" => Stop::Reached,
            "returned" => Stop::Returned,
            "max_points" => Stop::MaxPoints,
            "step_too_small" => Stop::StepTooSmall,
            other => {
                return Err(self.bad(
                    &format!("{at}:stop"),
                    &format!("`{other}` is not a branch's stop"),
                ))
            }
        };
        Ok(Branch {
            points: self.points(
                &self.group(g, "points", &format!("{at}/"))?,
                &format!("{at}/points"),
            )?,
            bifurcations: self.bifurcations(
                &self.group(g, "bifurcations", &format!("{at}/"))?,
                &format!("{at}/bifurcations"),
            )?,
            stop,
        })
    }

    fn follow_state(&self, g: &hdf5::Group) -> Result<FollowState> {
        let at = "current_branch";
        let current = self.points(
            &self.group(g, "current", "current_branch/")?,
            "current_branch/current",
        )?;
        let [current] = <[Point; 1]>::try_from(current)
            .map_err(|_| self.bad("current_branch/current", "not one point"))?;
        Ok(FollowState {
            points: self.points(
                &self.group(g, "points", "current_branch/")?,
                "current_branch/points",
            )?,
            tangent: (
                self.vector(g, at, "tangent", Some(current.x.len()))?,
                self.number(g, "current_branch:", "tangent_lambda")?,
            ),
            current,
            hat: self.number(g, "current_branch:", "hat")?,
            step: self.number(g, "current_branch:", "step")?,
            bifurcations: self.bifurcations(
                &self.group(g, "bifurcations", "current_branch/")?,
                "current_branch/bifurcations",
            )?,
        })
    }

    fn job(&self) -> Result<Job> {
        let f = &self.file;
        let path = |name: &str| -> Result<Option<PathBuf>> {
            f.attr(name)
                .is_ok()
                .then(|| self.text(f, "", name).map(PathBuf::from))
                .transpose()
        };
        let optional = |name: &str| -> Result<Option<f64>> {
            f.attr(name)
                .is_ok()
                .then(|| self.number(f, "", name))
                .transpose()
        };
        Ok(match self.text(f, "", "job")?.as_str() {
            "neb" => Job::Neb(NebJob {
                scene: self.text(f, "", "scene")?,
                scene_name: self.text(f, "", "scene_name")?,
                from: path("from")?,
                to: path("to")?,
                initial: path("initial")?,
                network: path("network")?,
                output: PathBuf::from(self.text(f, "", "output")?),
                estimate: self.flag(f, "", "estimate")?,
            }),
            "continue" => Job::Continue(ContinueJob {
                scene: self.text(f, "", "scene")?,
                scene_name: self.text(f, "", "scene_name")?,
                guess: self.text(f, "", "guess")?,
                output: PathBuf::from(self.text(f, "", "output")?),
                request: Request {
                    key: self.text(f, "", "param")?,
                    from: optional("from")?,
                    to: self.number(f, "", "to")?,
                    step: optional("step")?,
                    max_step: optional("max_step")?,
                    max_points: f
                        .attr("max_points")
                        .is_ok()
                        .then(|| self.count(f, "", "max_points"))
                        .transpose()?,
                    switch: self.flag(f, "", "switch")?,
                    switch_all: self.flag(f, "", "switch_all")?,
                    barriers: self.count(f, "", "barriers")?,
                },
            }),
            other => return Err(self.bad("job", &format!("`{other}` is not neb or continue"))),
        })
    }
}

/// Reads the checkpoint at `path`; every refusal names the group, dataset or
/// attribute and the reason.
pub fn read(path: &Path) -> Result<Checkpoint> {
    let r = Reader {
        file: h5::open(path, FORMAT, "checkpoint")?,
        path,
    };
    let version = r.count(&r.file, "", "version")?;
    if version as u64 != VERSION {
        return Err(r.bad(
            "version",
            &format!("layout {version}; this pellicle reads {VERSION}"),
        ));
    }
    let root: &hdf5::Group = &r.file;
    let finished = r
        .numbered(&r.group(root, "finished", "")?, "finished")?
        .iter()
        .map(|(at, g)| r.band(at, g))
        .collect::<Result<_>>()?;
    let branches = r
        .numbered(&r.group(root, "branches", "")?, "branches")?
        .iter()
        .map(|(at, g)| r.branch(at, g))
        .collect::<Result<_>>()?;
    let current = root
        .group("current")
        .ok()
        .map(|g| r.band_state(&g))
        .transpose()?;
    let current_branch = root
        .group("current_branch")
        .ok()
        .map(|g| r.follow_state(&g))
        .transpose()?;
    Ok(Checkpoint {
        job: r.job()?,
        finished,
        current,
        branches,
        current_branch,
        threads: r.count(&r.file, "", "threads")?,
    })
}
