//! `pellicle minima`: every minimum of a scene found from guesses, the bands
//! between neighbours, its network file and table.

use crate::cli::progress::Spinner;
use crate::cli::report;
use crate::error::{Error, Exit, Result};
use crate::files::shapefile;
use crate::scene::{resources, Scene};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `minima`: the network's table and file.
pub fn run(
    scene_path: &Path,
    output: Option<PathBuf>,
    guesses: &str,
    neighbours: usize,
    (rounds, quiet): (usize, usize),
) -> Result<Exit> {
    let scene = Scene::load(scene_path)?;
    crate::jobs::surface::refuse(&scene, "minima")?;
    resources::check(&scene, resources::Job::Band)?;
    let guesses = crate::jobs::scan::parse_families_with(guesses, shapefile::resolve)?;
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
