//! `pellicle neb` on a scene with `discretization.n_u` (shapes without axial
//! symmetry, [`crate::jobs::surface_band`]): both ends relaxed and certified,
//! the band and its chain, the 2-D path file, the report and the exit status.

use crate::cli::progress::{BandProgress, Spinner};
use crate::cli::report;
use crate::control::testhook;
use crate::error::{Error, Exit, Result};
use crate::files::{surfacepath, surfaceshape};
use crate::jobs::surface::{NamedSurface, SurfaceGuess};
use crate::jobs::surface_band::{self, SurfacePath};
use crate::model::surface::SurfaceModel;
use crate::scene::{resources, Scene};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What `neb` is asked on a 2-D scene: the shape files `--from`/`--to`,
/// the output, and the first option given that a 2-D scene does not take
/// yet.
pub struct Asked<'a> {
    pub from: Option<&'a Path>,
    pub to: Option<&'a Path>,
    pub output: Option<&'a Path>,
    pub unsupported: Option<&'a str>,
}

/// `neb` on the 2-D `scene`: from `--from`/`--to` (2-D shapes of the scene,
/// or axisymmetric ones, embedded) or the scene's `neb.from` and `neb.to`
/// (guesses as for the 2-D `relax`); an option it does not take yet refused
/// naming `discretization.n_u`.
pub fn run(asked: &Asked, scene: &Scene) -> Result<Exit> {
    if let Some(flag) = asked.unsupported {
        return Err(Error::Scene {
            file: scene.name.clone(),
            key: "discretization.n_u".into(),
            reason: format!(
                "neb {flag} does not take shapes without axial symmetry yet: run neb from two guesses or with --from/--to"
            ),
        });
    }
    resources::check(scene, resources::Job::Band)?;
    let surface = SurfaceModel::new(scene)?;
    let (from, to) = ends(asked, scene, &surface)?;
    let out = asked
        .output
        .map_or_else(|| PathBuf::from(&scene.output.path), Path::to_path_buf);
    let spinner = Spinner::new(&format!("endpoints {} (surface)", scene.name));
    let ends = surface_band::endpoints(scene, &from, &to);
    spinner.finish();
    let (a, b) = ends?;
    let mut bar = BandProgress::new(
        &format!("band {} (surface)", scene.name),
        scene.neb.settings.max_iter,
    );
    let path = surface_band::run(scene, &surface, (&a, &b), &mut bar);
    bar.finish();
    let path = path?;
    surfacepath::write(&out, scene, &surface, &path)?;
    testhook::reached("written");
    let mut stdout = std::io::stdout();
    let _ = write!(stdout, "{}", report::chain(scene, &path.chain));
    let _ = writeln!(stdout, "{}", report::surface_path(scene, &path));
    let _ = writeln!(stdout, "wrote {}", out.display());
    Ok(exit(&path))
}

/// The two ends: `--from`/`--to` where given, else the scene's `neb.from`
/// and `neb.to`, their shape files read.
fn ends(
    asked: &Asked,
    scene: &Scene,
    surface: &SurfaceModel,
) -> Result<(SurfaceGuess, SurfaceGuess)> {
    let named = |key: &str, file: Option<&Path>, value: &Option<String>| -> Result<NamedSurface> {
        if let Some(p) = file {
            return Ok(NamedSurface::File(p.to_path_buf()));
        }
        value
            .as_deref()
            .ok_or_else(|| Error::Scene {
                file: scene.name.clone(),
                key: format!("neb.{key}"),
                reason: "missing: name both endpoints (guesses as for relax), or give --from/--to"
                    .into(),
            })?
            .parse()
    };
    let from = named("from", asked.from, &scene.neb.from)?;
    let to = named("to", asked.to, &scene.neb.to)?;
    Ok((
        surfaceshape::resolve(from, scene, surface)?,
        surfaceshape::resolve(to, scene, surface)?,
    ))
}

/// The exit status of a 2-D path, its warning on stderr: done where every
/// band converged to first-order saddles and every image agrees with the
/// finer rule.
fn exit(p: &SurfacePath) -> Exit {
    let chain = &p.chain;
    if !chain.converged() {
        eprintln!(
            "warning: the band did not converge: {}",
            chain.whole.band.reason
        );
        Exit::NotConverged
    } else if !chain.first_order() {
        eprintln!("warning: the band converged, but a saddle of the path is not first order (the highest has {} negative eigenvalues of the 2-D Hessian)", chain.whole.saddle.negative);
        Exit::NotAsked
    } else if !p.resolved() {
        eprintln!("warning: an image of the path is not resolved: on twice the Gauss points its energy differs by more than {:.0e} relative; raise discretization.n_u or q_u", crate::jobs::surface::RULE_TOLERANCE);
        Exit::NotAsked
    } else {
        Exit::Done
    }
}
