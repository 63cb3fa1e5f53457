//! `pellicle neb` on a scene with `discretization.n_u` (shapes without axial
//! symmetry, [`crate::jobs::surface_band`]): both ends relaxed and certified,
//! the band and its chain (checkpointed as the axisymmetric job's), the 2-D
//! path file, the report and the exit status; with `--adapt`, the band on
//! the mesh refined for its ends.

use crate::cli::progress::{BandProgress, Spinner};
use crate::cli::report;
use crate::control::checkpoints::{Checkpointed, Shared};
use crate::control::testhook;
use crate::error::{Error, Exit, Result};
use crate::files::checkpointfile::NebJob;
use crate::files::{surfacepath, surfaceshape};
use crate::jobs::surface::{NamedSurface, SurfaceGuess};
use crate::jobs::surface_band::{self, Start, SurfacePath};
use crate::jobs::surface_band_adapt;
use crate::jobs::surface_estimate::{self, SurfaceEstimate};
use crate::jobs::surface_lowest;
use crate::model::surface::SurfaceModel;
use crate::scene::Scene;
use std::io::Write;
use std::path::Path;

/// The `neb` job `job` on its 2-D `scene`: from the band of a 2-D path file
/// (`--initial`, its ends relaxed again), `--from`/`--to` (2-D shapes of the
/// scene, or axisymmetric ones, embedded) or the scene's `neb.from` and
/// `neb.to` (guesses as for the 2-D `relax`); with `--network`, the lowest
/// path through a 2-D network file of the scene (and where the straight band
/// meets intermediate minima or stalls, through the network around the
/// minima it met, [`surface_lowest`]); each band followed by a
/// progress bar and the checkpoint `recorder` (a resumed job's finished
/// bands taken as they were). Stopped by a signal: [`Exit::Stopped`], the
/// checkpoint written.
pub fn run(job: &NebJob, scene: &Scene, recorder: &Shared) -> Result<Exit> {
    let surface = SurfaceModel::new(scene)?;
    let network = job
        .network
        .as_deref()
        .map(|p| crate::files::surfacenetwork::read_graph(p, scene, &surface))
        .transpose()?;
    let initial = match job.initial.as_deref() {
        Some(p) => Some((p, surfacepath::read_band(p, scene, &surface)?)),
        None => None,
    };
    let (from, to) = match &initial {
        Some((p, band)) => band_ends(p, &surface, band)?,
        None => ends(job, scene, &surface)?,
    };
    let start = match (initial, &network) {
        (Some((_, band)), _) => Start::Band(band),
        (None, Some(graph)) => Start::Network(graph),
        (None, None) => Start::Straight,
    };
    let out = &job.output;
    let spinner = Spinner::new(&format!("endpoints {} (surface)", scene.name));
    let ends = surface_band::endpoints(scene, &from, &to);
    spinner.finish();
    let (a, b) = ends?;
    let bar = BandProgress::new(
        &format!("band {} (surface)", scene.name),
        scene.neb.settings.max_iter,
    );
    let mut observer = Checkpointed::boxed(Box::new(bar), recorder);
    let mut told = |what: String| eprintln!("band: {what}");
    let mut unkept = crate::control::checkpoints::Unkept::new(recorder);
    let path = surface_lowest::run(
        scene,
        &surface,
        (&a, &b),
        start,
        (observer.as_mut(), &mut unkept),
        &mut told,
    );
    drop(observer);
    let path = match path {
        Err(Error::Stopped) => return Ok(Exit::Stopped),
        other => other?,
    };
    let estimate = estimated(scene, &surface, &path, job.estimate);
    finish(scene, &surface, &path, out, (estimate, None))
}

/// `neb --adapt tol` on the 2-D `scene` from its `neb.from` and `neb.to`:
/// each end refined as `relax --adapt` refines it (a line per level on
/// stderr, [`crate::jobs::surface_adapt::band_ends`]), then bands on meshes
/// refined until the barrier's estimate is at most `tol`
/// ([`crate::jobs::surface_band_adapt`]; a line per band), the last one's
/// path file `out` (whose scene has its mesh). With `estimate` false
/// (`--no-estimate`) one band runs on the ends' mesh, without the estimate.
/// Exit status as for a 2-D band, 2 where a refinement stopped short of
/// `tol`.
pub fn adapted(
    scene: &Scene,
    (tol, max_n): (f64, usize),
    out: &Path,
    estimate: bool,
) -> Result<Exit> {
    use crate::jobs::surface_adapt;
    let surface = SurfaceModel::new(scene)?;
    let named = |end: &str| -> Result<SurfaceGuess> {
        let n: NamedSurface = crate::jobs::guess::band_end(scene, end)?.parse()?;
        surfaceshape::resolve(n, scene, &surface)
    };
    let (from, to) = (named("from")?, named("to")?);
    let show = |end: &str, l: &surface_adapt::SurfaceLevel| {
        eprintln!("endpoint {end}: {}", report::surface_level(l));
    };
    let ends = surface_adapt::band_ends(scene, (&from, &to), (tol, max_n), &show)?;
    let mut short: Vec<String> = ends
        .adapted
        .iter()
        .zip(["from", "to"])
        .filter(|(a, _)| !a.converged)
        .map(|(a, end)| format!("endpoint {end}: {}", a.reason))
        .collect();
    eprintln!(
        "adapt: bands from n = {}, n_u = {} (a mesh holding both ends' adapted meshes)",
        ends.scene.discretization.n,
        ends.surface.n_u()
    );
    let mut bar = BandProgress::new(
        &format!("band {} (surface)", scene.name),
        scene.neb.settings.max_iter,
    );
    let code = if estimate {
        let mut level = |l: &surface_band_adapt::BandLevel| eprintln!("{}", report::band_level(l));
        let a = surface_band_adapt::adapt(ends, (tol, max_n), &mut bar, &mut level);
        bar.finish();
        let a = a?;
        if !a.converged {
            short.push(format!("the band: {}", a.reason));
        }
        finish(
            &a.scene,
            &a.surface,
            &a.path,
            out,
            (a.estimate.clone(), Some(&a)),
        )?
    } else {
        let (s, fine) = (&ends.scene, &ends.surface);
        let path = surface_band::run(s, fine, (&ends.from, &ends.to), Start::Straight, &mut bar);
        bar.finish();
        finish(s, fine, &path?, out, (None, None))?
    };
    if short.is_empty() {
        return Ok(code);
    }
    eprintln!(
        "warning: the refinement stopped short of its tolerance: {}",
        short.join("; ")
    );
    Ok(if code == Exit::Done {
        Exit::NotConverged
    } else {
        code
    })
}

/// The barrier's estimate of the 2-D `path` on `surface` (the model of
/// `scene`) where `wanted` and the path is resolved: a path the rule or
/// the mesh does not resolve has the mesh's barrier already (exit 3), no
/// estimate on twice the mesh.
fn estimated(
    scene: &Scene,
    surface: &SurfaceModel,
    path: &SurfacePath,
    wanted: bool,
) -> Option<std::result::Result<SurfaceEstimate, String>> {
    let resolved = path.resolved() && path.turn_warning().is_none();
    (wanted && resolved)
        .then(|| {
            let spinner = Spinner::new(&format!("barrier estimate {} (surface)", scene.name));
            let e = surface_estimate::estimate(scene, surface, &path.chain);
            spinner.finish();
            e
        })
        .flatten()
        .map(|e| e.map_err(|err| err.to_string()))
}

/// The 2-D `path` on `surface` (the model of `scene`) with its barrier's
/// `estimate` and, from `neb --adapt`, its refinement `adapted`: its path
/// file `out`, report and exit status.
fn finish(
    scene: &Scene,
    surface: &SurfaceModel,
    path: &SurfacePath,
    out: &Path,
    (estimate, adapted): (
        Option<std::result::Result<SurfaceEstimate, String>>,
        Option<&surface_band_adapt::AdaptedPath>,
    ),
) -> Result<Exit> {
    surfacepath::write(out, scene, surface, (path, estimate.as_ref(), adapted))?;
    testhook::reached("written");
    let mut stdout = std::io::stdout();
    let _ = write!(stdout, "{}", report::chain(scene, &path.chain));
    let _ = writeln!(stdout, "{}", report::surface_path(scene, path));
    print_estimate(&mut stdout, estimate.as_ref());
    let _ = writeln!(stdout, "wrote {}", out.display());
    Ok(exit(path))
}

/// The barrier's estimate on stdout, a warning on stderr where it is above
/// [`crate::jobs::adapt::WARN_ABOVE`] or could not be made.
fn print_estimate(
    stdout: &mut std::io::Stdout,
    estimate: Option<&std::result::Result<SurfaceEstimate, String>>,
) {
    match estimate {
        Some(Ok(e)) => {
            let _ = writeln!(
                stdout,
                "barrier discretization error: estimated {:.2e} relative (with every span bisected, n = {}, n_u = {}, the forward barrier is {:.12}; saddle refinement there {})",
                e.relative, e.n, e.n_u, e.fine_barrier, e.refinement
            );
            if e.relative > crate::jobs::adapt::WARN_ABOVE {
                eprintln!(
                    "warning: the barrier's estimated discretization error {:.1e} (relative, against every span bisected along and around the cell) is above {:.0e}: raise n and n_u",
                    e.relative,
                    crate::jobs::adapt::WARN_ABOVE
                );
            }
        }
        Some(Err(err)) => eprintln!(
            "warning: the barrier is unresolved: no discretization error estimate could be made ({err}); the file says so (barrier_unresolved)"
        ),
        None => {}
    }
}

/// The two ends of the stored band `band` (of the path file `path`): its
/// first and last images, relaxed again as saved shapes are.
fn band_ends(
    path: &Path,
    surface: &SurfaceModel,
    band: &[Vec<f64>],
) -> Result<(SurfaceGuess, SurfaceGuess)> {
    let (Some(first), Some(last)) = (band.first(), band.last()) else {
        return Err(Error::file(path, "the stored band has no images"));
    };
    let saved = |x: &Vec<f64>| SurfaceGuess::Saved {
        path: path.to_path_buf(),
        coefficients: surface.coefficients(x),
    };
    Ok((saved(first), saved(last)))
}

/// The two ends: `--from`/`--to` where given, else the scene's `neb.from`
/// and `neb.to`, their shape files read.
fn ends(
    job: &NebJob,
    scene: &Scene,
    surface: &SurfaceModel,
) -> Result<(SurfaceGuess, SurfaceGuess)> {
    let named = |end: &str, file: Option<&Path>| -> Result<NamedSurface> {
        match file {
            Some(p) => Ok(NamedSurface::File(p.to_path_buf())),
            None => crate::jobs::guess::band_end(scene, end)?.parse(),
        }
    };
    let from = named("from", job.from.as_deref())?;
    let to = named("to", job.to.as_deref())?;
    Ok((
        surfaceshape::resolve(from, scene, surface)?,
        surfaceshape::resolve(to, scene, surface)?,
    ))
}

/// The exit status of a 2-D path, its warnings on stderr (the turned
/// images' whatever the status): done where every band converged to
/// first-order saddles, every image agrees with the finer rule and the mesh
/// around the cell resolves every image (turned half a knot spacing).
fn exit(p: &SurfacePath) -> Exit {
    let turn = p.turn_warning();
    if let Some(why) = &turn {
        eprintln!("warning: {why}");
    }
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
    } else if turn.is_some() {
        Exit::NotAsked
    } else {
        Exit::Done
    }
}
