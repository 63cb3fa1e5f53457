//! The studies and the reader: `pellicle inspect` (what a file holds),
//! `converge` (a scene's results under refined knobs) and `compare` (the full
//! model against the reduced one).

use crate::cli::progress::Spinner;
use crate::cli::report;
use crate::error::{Error, Exit, Result};
use crate::files::shapefile;
use crate::scene::{resources, ModelKind, Scene};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What a `converge` study measures.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum StudyJob {
    /// The minimum energy from the scene's first endpoint guess.
    Relax,
    /// The barrier of the scene's band.
    Neb,
}

pub fn inspect(path: &Path) -> Result<Exit> {
    let _ = write!(std::io::stdout(), "{}", report::inspect(path)?);
    Ok(Exit::Done)
}

pub fn converge(
    scene_path: &Path,
    job: StudyJob,
    knobs: &[String],
    output: Option<PathBuf>,
) -> Result<Exit> {
    use crate::files::convergefile;
    use crate::jobs::converge::{self, Job};
    let scene = Scene::load(scene_path)?;
    crate::jobs::surface::refuse(&scene, "converge")?;
    resources::check(
        &scene,
        match job {
            StudyJob::Relax => resources::Job::Shape,
            StudyJob::Neb => resources::Job::Band,
        },
    )?;
    let job = match job {
        StudyJob::Relax => Job::Relax,
        StudyJob::Neb => Job::Neb,
    };
    let stem = output.unwrap_or_else(|| PathBuf::from(format!("paths/{}-converge", scene.name)));
    let knobs = knobs
        .iter()
        .map(|k| converge::knob(k))
        .collect::<Result<Vec<_>>>()?;
    let starts = converge::starts(&scene, job, shapefile::resolve)?;
    let studies = converge::studies(&scene, &starts, &knobs, |knob| {
        Spinner::new(&format!("converge {} {knob}", scene.name))
    })?;
    let csv = stem.with_extension("csv");
    convergefile::write_csv(&csv, &studies)?;
    convergefile::write_h5(&stem.with_extension("h5"), &scene, &studies)?;
    let _ = write!(
        std::io::stdout(),
        "{}\nwrote {} and {}\n",
        converge::markdown(&studies),
        csv.display(),
        stem.with_extension("h5").display()
    );
    Ok(Exit::Done)
}

pub fn compare(scene_path: &Path, ks: &[f64]) -> Result<Exit> {
    let scene = Scene::load(scene_path)?;
    resources::check(&scene, resources::Job::Shape)?;
    if scene.model != ModelKind::Reduced {
        return Err(Error::Scene {
            file: scene_path.display().to_string(),
            key: "model".into(),
            reason: "the comparison starts from a reduced scene (model = \"reduced\")".into(),
        });
    }
    if let Some(k) = ks.iter().find(|k| **k <= 0.0 || !k.is_finite()) {
        return Err(Error::Argument(format!(
            "--k: every stiffness must be a finite number > 0 (got {k})"
        )));
    }
    let rows = crate::jobs::compare::full_versus_reduced(&scene, ks)?;
    let _ = write!(std::io::stdout(), "{}", crate::jobs::compare::table(&rows));
    Ok(Exit::Done)
}
