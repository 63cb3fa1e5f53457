//! The studies and the reader: `pellicle inspect` (what a file holds),
//! `converge` (a scene's results under refined knobs) and `compare` (the full
//! model against the reduced one).

use crate::cli::progress::Spinner;
use crate::cli::report;
use crate::error::{Error, Exit, Result};
use crate::files::shapefile;
use crate::scene::{resources, ModelKind, Scene};
use std::io::Write;
use std::path::PathBuf;

/// What a `converge` study measures.
#[derive(Clone, Copy, Debug, PartialEq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StudyJob {
    /// The minimum energy from the scene's first endpoint guess.
    Relax,
    /// The barrier of the scene's band.
    Neb,
}

/// What `inspect` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct InspectArgs {
    /// Path file written by `pellicle neb`.
    pub path: PathBuf,
}

/// `inspect`: the barrier table and a text profile of a path file.
pub fn inspect(args: InspectArgs) -> Result<Exit> {
    let _ = write!(std::io::stdout(), "{}", report::inspect(&args.path)?);
    Ok(Exit::Done)
}

/// What `converge` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct ConvergeArgs {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// What to measure: the minimum energy (relax) or the barrier (neb).
    #[arg(long, value_enum, default_value_t = StudyJob::Relax)]
    pub job: StudyJob,
    /// Knobs to refine, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "n,p,q,tol")]
    pub knobs: Vec<String>,
    /// Output file stem: writes STEM.csv and STEM.h5 (default paths/<scene>-converge).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// `converge`: the study's table, its CSV and HDF5 files.
pub fn converge(args: ConvergeArgs) -> Result<Exit> {
    let ConvergeArgs {
        scene: scene_path,
        job,
        knobs,
        output,
    } = args;
    use crate::files::convergefile;
    use crate::jobs::converge::{self, Job};
    let scene = Scene::load(&scene_path)?;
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

/// What `compare` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct CompareArgs {
    /// Reduced scene file (TOML), e.g. configs/reduced-d.toml.
    pub scene: PathBuf,
    /// Stiffnesses K, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1e2,1e3,1e4,1e5,1e6")]
    pub k: Vec<f64>,
}

/// `compare`: the table of the full model against the reduced one.
pub fn compare(args: CompareArgs) -> Result<Exit> {
    let (scene_path, ks) = (args.scene.as_path(), args.k.as_slice());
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
