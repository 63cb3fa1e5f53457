//! Convergence files: the studies of `pellicle converge` as CSV (one row per
//! level) and as HDF5 (format `pellicle-convergence`), one group per knob. A
//! study of a 2-D scene (`discretization.n_u`) adds to each group the dataset
//! `finer_rule_relative_difference` (and to the CSV its column); a study of an
//! axisymmetric scene writes neither, as before.

use crate::error::{Error, Result};
use crate::files::h5::{attr_f64, attr_str, dataset, err, write_atomically};
use crate::jobs::converge::{self, Study, StudyLevel};
use crate::scene::Scene;

/// Writes the studies as CSV ([`converge::csv`]) to `path` atomically (a
/// temporary file renamed), making its folder if needed.
pub fn write_csv(path: &std::path::Path, studies: &[Study]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, e))?;
    }
    let tmp = path.with_extension("csv.tmp");
    std::fs::write(&tmp, converge::csv(studies))
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| Error::file(path, e))
}

/// The studies as HDF5: one group per knob with datasets per column and the
/// reference, its kind and the observed order as attributes; on a 2-D scene
/// also `finer_rule_relative_difference` ([`StudyLevel::finer_rule`]).
pub fn write_h5(path: &std::path::Path, scene: &Scene, studies: &[Study]) -> Result<()> {
    write_atomically(path, |file| {
        (|| -> hdf5::Result<()> {
            attr_str(file, "format", "pellicle-convergence")?;
            attr_str(file, "scene", &scene.source)?;
            attr_str(file, "scene_name", &scene.name)?;
            for st in studies {
                let g = file.create_group(st.knob)?;
                attr_f64(&g, "reference", st.reference)?;
                attr_str(&g, "reference_kind", st.reference_kind)?;
                if let Some(o) = st.observed_order {
                    attr_f64(&g, "observed_order", o)?;
                }
                let col =
                    |f: &dyn Fn(&StudyLevel) -> f64| st.levels.iter().map(f).collect::<Vec<f64>>();
                let n = st.levels.len();
                dataset(
                    &g,
                    "value",
                    &col(&|l| l.value),
                    &[("level", n)],
                    "1",
                    "the knob's value at each level",
                )?;
                dataset(
                    &g,
                    "seconds",
                    &col(&|l| l.seconds),
                    &[("level", n)],
                    "s",
                    "wall time of the level",
                )?;
                dataset(
                    &g,
                    "iterations",
                    &col(&|l| l.iterations as f64),
                    &[("level", n)],
                    "1",
                    "iterations of the solver",
                )?;
                dataset(
                    &g,
                    "evaluations",
                    &col(&|l| l.evaluations as f64),
                    &[("level", n)],
                    "1",
                    "energy evaluations (image gradients for neb)",
                )?;
                dataset(
                    &g,
                    "quantity",
                    &col(&|l| l.quantity),
                    &[("level", n)],
                    "energy",
                    "minimum energy (relax) or barrier (neb)",
                )?;
                dataset(
                    &g,
                    "error",
                    &col(&|l| l.error),
                    &[("level", n)],
                    "energy",
                    "|quantity - reference|",
                )?;
                dataset(
                    &g,
                    "noise",
                    &col(&|l| l.noise),
                    &[("level", n)],
                    "energy",
                    "rounding noise of the quantity (spread under 2-ulp moves of the shape)",
                )?;
                dataset(
                    &g,
                    "at_floor",
                    &col(&|l| f64::from(u8::from(l.at_floor()))),
                    &[("level", n)],
                    "1",
                    "1 where the error is at most 10 times the rounding noise",
                )?;
                write_checks(&g, st)?;
            }
            Ok(())
        })()
        .map_err(err(path))
    })
}

/// The 2-D checks of a study's levels in its group `g`, where its scene has
/// `discretization.n_u` (none otherwise): each level's finer-rule and
/// turned relative energy differences ([`StudyLevel::finer_rule`],
/// [`StudyLevel::turned`]) on `level`.
fn write_checks(g: &hdf5::Group, st: &Study) -> hdf5::Result<()> {
    let n = st.levels.len();
    type Check = fn(&StudyLevel) -> Option<f64>;
    let checks: [(&str, Check, &str); 2] = [
        ("finer_rule_relative_difference", |l| l.finer_rule, "|E_finer - E| / |E_finer| on twice the Gauss points per span in u and v (the minimum's for relax, the highest saddle's for neb)"),
        ("turned_relative_difference", |l| l.turned, "|E_turned - E| / |E| of the same state turned half a knot spacing about the axis"),
    ];
    for (name, check, what) in checks {
        let values: Option<Vec<f64>> = st.levels.iter().map(check).collect();
        if let Some(values) = values {
            dataset(g, name, &values, &[("level", n)], "1", what)?;
        }
    }
    Ok(())
}
