//! `pellicle converge`: a scene's minimum energy or barrier under refined
//! knobs, its table and its CSV and HDF5 files; on a scene with
//! `discretization.n_u` each level the 2-D job's (its guesses read as the 2-D
//! `relax` and `neb` read them).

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
    /// Knobs to refine, comma-separated (n, n_u, p, q, tol, images): default
    /// n,p,q,tol, on a scene with discretization.n_u n,n_u,q,tol.
    #[arg(long, value_delimiter = ',')]
    pub knobs: Option<Vec<String>>,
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
    let surface = scene.discretization.around.is_some();
    let knobs = knobs.unwrap_or_else(|| {
        let default = if surface { "n,n_u,q,tol" } else { "n,p,q,tol" };
        default.split(',').map(String::from).collect()
    });
    let knobs = knobs
        .iter()
        .map(|k| converge::knob(k))
        .collect::<Result<Vec<_>>>()?;
    let starts = if surface {
        let model = crate::model::surface::SurfaceModel::new(&scene)?;
        let resolve = |named| crate::files::surfaceshape::resolve(named, &scene, &model);
        converge::surface_starts(&scene, job, resolve)?
    } else {
        converge::starts(&scene, job, shapefile::resolve)?
    };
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
