//! `pellicle converge`: a scene's minimum energy or barrier under refined
//! knobs, its table and its CSV and HDF5 files.

use crate::cli::progress::Spinner;
use crate::error::{Exit, Result};
use crate::files::shapefile;
use crate::scene::{resources, Scene};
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

/// What `converge` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct Args {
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
pub fn run(args: Args) -> Result<Exit> {
    let Args {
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
