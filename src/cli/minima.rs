//! `pellicle minima`: every minimum of a scene found from guesses, the bands
//! between neighbours, its network file and table.

use crate::cli::progress::Spinner;
use crate::cli::report;
use crate::error::{Error, Exit, Result};
use crate::files::shapefile;
use crate::scene::{resources, Scene};
use std::io::Write;
use std::path::PathBuf;

/// What `minima` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct Args {
    /// Scene file (TOML), e.g. configs/default.toml.
    pub scene: PathBuf,
    /// Output network file (default: the scene's output.path with `-minima` before `.h5`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Comma-separated start guesses (as for relax --guess); NAME:A..B/STEP is a family (twist:-8..8/0.1).
    #[arg(long, default_value = crate::jobs::minima::DEFAULT_GUESSES, allow_hyphen_values = true)]
    pub guesses: String,
    /// Bands from each minimum to this many nearest others (and to its symmetric twins; 0: no bands).
    #[arg(long, default_value_t = 2)]
    pub neighbours: usize,
    /// Rounds of deflated Newton at most.
    #[arg(long, default_value_t = 8)]
    pub rounds: usize,
    /// The deflation stops after this many rounds in a row found nothing new.
    #[arg(long, default_value_t = 2)]
    pub quiet: usize,
}

/// `minima`: the network's table and file.
pub fn run(args: Args) -> Result<Exit> {
    let Args {
        scene: scene_path,
        output,
        guesses,
        neighbours,
        rounds,
        quiet,
    } = args;
    let scene = Scene::load(&scene_path)?;
    crate::jobs::surface::refuse(&scene, "minima")?;
    resources::check(&scene, resources::Job::Band)?;
    let guesses = crate::jobs::scan::parse_families_with(&guesses, shapefile::resolve)?;
    if quiet == 0 {
        return Err(Error::Argument(
            "minima --quiet: must be at least 1 round".into(),
        ));
    }
    let out = output.unwrap_or_else(|| {
        let p = PathBuf::from(&scene.output.path);
        p.with_file_name(format!(
            "{}-minima.h5",
            p.file_stem().and_then(|s| s.to_str()).unwrap_or("out")
        ))
    });
    let spinner = Spinner::new(&format!("minima of {}", scene.name));
    let request = crate::jobs::minima::Request {
        guesses,
        neighbours,
        rounds,
        quiet,
    };
    let net = crate::jobs::minima::run(&scene, &request)?;
    spinner.finish();
    crate::files::networkfile::write_network(&out, &net)?;
    let _ = write!(std::io::stdout(), "{}", report::network(&net));
    for note in &net.notes {
        eprintln!("note: {note}");
    }
    let _ = writeln!(std::io::stdout(), "wrote {}", out.display());
    Ok(Exit::Done)
}
