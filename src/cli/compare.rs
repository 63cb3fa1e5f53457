//! `pellicle compare`: the full model with stiff stretching against the
//! reduced model, as a table.

use crate::error::{Error, Exit, Result};
use crate::scene::{resources, ModelKind, Scene};
use std::io::Write;
use std::path::PathBuf;

/// What `compare` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct Args {
    /// Reduced scene file (TOML), e.g. configs/reduced-d.toml.
    pub scene: PathBuf,
    /// Stiffnesses K, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1e2,1e3,1e4,1e5,1e6")]
    pub k: Vec<f64>,
}

/// `compare`: the table of the full model against the reduced one.
pub fn run(args: Args) -> Result<Exit> {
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
