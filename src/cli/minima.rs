//! `pellicle minima`: every minimum of a scene found from guesses, the bands
//! between neighbours, its network file and table.

use crate::cli::progress::Spinner;
use crate::cli::report;
use crate::error::{Error, Exit, Result};
use crate::files::shapefile;
use crate::jobs::surface::{NamedSurface, SurfaceGuess};
use crate::jobs::surface_minima::{SurfaceRequest, SURFACE_GUESSES};
use crate::model::surface::SurfaceModel;
use crate::scene::{resources, Scene};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What `minima` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct Args {
    /// Scene file (TOML), e.g. configs/default.toml.
    pub scene: PathBuf,
    /// Output network file (default: the scene's output.path with `-minima` before `.h5`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Comma-separated start guesses (as for relax --guess); NAME:A..B/STEP is a family (twist:-8..8/0.1). Default: compressed,cylinder,twist:-8..8/0.1,bulge:-0.5..0.5/0.1; on a scene with discretization.n_u, compressed,cylinder,twist:-2,twist:2,mode:1:0.05,mode:2:0.05 (mode:M:A and 2-D shape files taken there too).
    #[arg(long, allow_hyphen_values = true)]
    pub guesses: Option<String>,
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
    resources::check(&scene, resources::Job::Band)?;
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
    if scene.discretization.around.is_some() {
        let guesses = guesses.as_deref().unwrap_or(SURFACE_GUESSES);
        let request = SurfaceRequest {
            guesses: surface_guesses(&scene, guesses)?,
            neighbours,
            rounds,
            quiet,
        };
        return run_surface(&scene, &request, &out);
    }
    let guesses = guesses
        .as_deref()
        .unwrap_or(crate::jobs::minima::DEFAULT_GUESSES);
    let guesses = crate::jobs::scan::parse_families_with(guesses, shapefile::resolve)?;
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

/// The 2-D guesses of the comma-separated `list`: a family `NAME:A..B/STEP`
/// of axisymmetric guesses (as on axisymmetric scenes) embedded, or one
/// guess as `relax --guess` takes it on a 2-D scene (its files read).
fn surface_guesses(scene: &Scene, list: &str) -> Result<Vec<SurfaceGuess>> {
    let surface = SurfaceModel::new(scene)?;
    let mut out = vec![];
    for entry in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        if entry.contains("..") {
            let family = crate::jobs::scan::parse_families(entry)?;
            out.extend(family.into_iter().map(SurfaceGuess::Axisymmetric));
        } else {
            let named: NamedSurface = entry.parse()?;
            out.push(crate::files::surfaceshape::resolve(named, scene, &surface)?);
        }
    }
    Ok(out)
}

/// `minima` on a 2-D scene: the network's table and file.
fn run_surface(scene: &Scene, request: &SurfaceRequest, out: &Path) -> Result<Exit> {
    let spinner = Spinner::new(&format!("minima of {} (2-D)", scene.name));
    let net = crate::jobs::surface_minima::run(scene, request);
    spinner.finish();
    let net = net?;
    crate::files::surfacenetwork::write(out, &net, &SurfaceModel::new(scene)?)?;
    let _ = write!(std::io::stdout(), "{}", report::surface_network(&net));
    for note in &net.notes {
        eprintln!("note: {note}");
    }
    let _ = writeln!(std::io::stdout(), "wrote {}", out.display());
    Ok(Exit::Done)
}
