//! `pellicle relax`: one shape from a guess (or on adapted knots with
//! `--adapt`), its shape file, report, warnings and exit status.

use crate::cli::progress::{show_level, Spinner};
use crate::cli::report;
use crate::control::testhook;
use crate::error::{Exit, Result};
use crate::files::shapefile;
use crate::jobs::relax::RelaxedShape;
use crate::model::samples;
use crate::scene::{resources, Scene};
use std::io::Write;
use std::path::{Path, PathBuf};

/// What `relax` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct Args {
    /// Scene file (TOML), e.g. configs/default.toml.
    pub scene: PathBuf,
    /// Initial guess: cylinder, compressed, twist:AMPLITUDE, bulge:AMPLITUDE or FILE.h5.
    #[arg(long, default_value = "compressed", allow_hyphen_values = true)]
    pub guess: String,
    /// Output file (default: the scene's `output.path`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Refine the knots until the estimated relative energy error is at most
    /// TOL (each level against its bisection); the file stores the adapted
    /// knots in its scene. Exit status 2 if the cap --max-n stops it first.
    #[arg(long, value_name = "TOL", allow_hyphen_values = true)]
    pub adapt: Option<f64>,
    /// With --adapt: the most coefficients per field a level may have.
    #[arg(long, default_value_t = 4096, requires = "adapt")]
    pub max_n: usize,
    /// Skip the discretization error estimate (a second relaxation with every
    /// knot span bisected, from the minimum carried over).
    #[arg(long, conflicts_with = "adapt")]
    pub no_estimate: bool,
}

/// `relax`, or with `--adapt` `relax --adapt`.
pub fn run(args: Args) -> Result<Exit> {
    let Args {
        scene: scene_path,
        guess,
        output,
        adapt,
        max_n,
        no_estimate,
    } = args;
    let (guess, adapt, estimate) = (guess.as_str(), adapt.map(|tol| (tol, max_n)), !no_estimate);
    let scene = Scene::load(&scene_path)?;
    resources::check(&scene, resources::Job::Shape)?;
    if scene.discretization.around.is_some() {
        return run_surface(&scene, guess, output, (adapt, estimate));
    }
    let guess = shapefile::guess(guess)?;
    let out = output.unwrap_or_else(|| PathBuf::from(&scene.output.path));
    let spinner = || Some(Spinner::new(&format!("relax {}", scene.name)));
    let mut show = |l: &crate::jobs::adapt::AdaptLevel| show_level("", l);
    let r = crate::jobs::relax::run(scene.clone(), &guess, adapt, estimate, spinner, &mut show)?;
    show_route(&r);
    let (scene, model, rel) = (&r.scene, &r.model, &r.relaxation);
    let (adapted, constrained) = (r.adapted(), r.constrained());
    let (estimate, bracket, breakdown) = (&r.estimate, &r.bracket, r.breakdown);
    let s = samples::sample(
        scene,
        model,
        &rel.x,
        scene.output.samples_v,
        scene.output.samples_u,
    )?;
    let record = shapefile::ShapeRecord {
        scene,
        model,
        relaxation: rel,
        breakdown,
        samples: &s,
        guess: guess.to_string(),
        adapted,
        estimate: estimate.as_ref().and_then(|e| e.as_ref().ok()),
        constrained,
        bracket: bracket.as_ref().and_then(|b| b.as_ref().ok()),
        stability: r.stability.as_ref().and_then(|s| s.as_ref().ok()),
    };
    shapefile::write_shape(&out, &record)?;
    // a test's pause with the file in place (nothing unless asked)
    testhook::reached("written");
    // The file is in place; a closed stdout (e.g. `| head`) must not lose it.
    let mut stdout = std::io::stdout();
    let table = report::relaxation(
        scene,
        model.landscape().dim(),
        &guess.to_string(),
        rel,
        &breakdown,
    );
    let _ = write!(stdout, "{table}");
    if let Some(a) = adapted {
        let _ = write!(stdout, "{}", report::adaptation(a));
    }
    if let Some(c) = constrained {
        let _ = write!(stdout, "{}", report::constrained(c));
    }
    show_estimates(&mut stdout, &r);
    let unstable = match &r.stability {
        Some(Ok(st)) => {
            let _ = write!(stdout, "{}", report::stability(st, false));
            !st.verdict().is_stable()
        }
        Some(Err(err)) => {
            eprintln!("note: no check against non-axisymmetric modes: {err}");
            false
        }
        None => false,
    };
    let _ = writeln!(stdout, "wrote {}", out.display());
    if unstable {
        eprintln!("warning: the shape is a minimum among axisymmetric shapes only: it is unstable in a non-axisymmetric mode (stability.modes = 0 skips the check)");
        return Ok(Exit::NotAsked);
    }
    Ok(status(&r))
}

/// Prints on stdout how the shape was reached: the stiffening stages, the
/// nested levels, and why the knots were adapted without `--adapt`.
fn show_route(r: &RelaxedShape) {
    if let crate::jobs::relax::Route::Finder {
        stages,
        given_up,
        nested,
    } = &r.route
    {
        for st in stages {
            println!("{}", report::relax_stage(&r.scene, st));
        }
        if let Some(why) = given_up {
            println!("stiffening: given up, relaxed from the guess: {why}");
        }
        for l in &nested.levels {
            println!(
                "nested: n = {} relaxed in {} iterations, E = {:.12}",
                l.n, l.iterations, l.energy
            );
        }
        if let Some(why) = &nested.fallback {
            println!(
                "nested: given up, relaxed directly on n = {}: {why}",
                r.scene.discretization.n
            );
        }
    }
    if let Some(why) = &r.auto {
        println!("{why}");
    }
}

/// Prints the discretization error estimate `estimate`, warning where it is
/// above [`crate::jobs::adapt::WARN_ABOVE`] with `remedy`.
fn show_estimate(
    stdout: &mut std::io::Stdout,
    estimate: Option<&crate::error::Result<crate::jobs::outcome::Estimate>>,
    remedy: &str,
) {
    match estimate {
        Some(Ok(e)) => {
            let _ = write!(stdout, "{}", report::estimate(e));
            if e.relative > crate::jobs::adapt::WARN_ABOVE && !e.at_floor {
                eprintln!(
                    "warning: the estimated discretization error {:.1e} (relative, against every knot span bisected) is above {:.0e}: the energy is not resolved on these knots; {remedy}",
                    e.relative,
                    crate::jobs::adapt::WARN_ABOVE
                );
            }
        }
        Some(Err(err)) => eprintln!("note: no discretization error estimate: {err}"),
        None => {}
    }
}

/// Prints the discretization error estimate or the projection's bracket, and
/// warns where either is above [`crate::jobs::adapt::WARN_ABOVE`].
fn show_estimates(stdout: &mut std::io::Stdout, r: &RelaxedShape) {
    let rel = &r.relaxation;
    show_estimate(
        stdout,
        r.estimate.as_ref(),
        "raise n, grade the knots toward the ends (discretization.grading), or use relax --adapt TOL",
    );
    match &r.bracket {
        Some(Ok(b)) => {
            let _ = write!(stdout, "{}", report::bracket(rel, b));
            if b.width > crate::jobs::adapt::WARN_ABOVE {
                eprintln!(
                    "warning: the projection does not see stretching energy {:.1e} (relative) of this shape: its end layers are thinner than the mesh resolves, and the minimum may lie that far below the limit; refine or grade the knots toward the ends (discretization.grading)",
                    b.width
                );
            }
        }
        Some(Err(err)) => eprintln!("note: no error bracket: {err}"),
        None => {}
    }
}

/// The exit status of a stable shape `r` (the instability in three dimensions
/// is told before): not converged where the refinement or the relaxation
/// stopped short, not what was asked where it is not a minimum.
fn status(r: &RelaxedShape) -> Exit {
    let rel = &r.relaxation;
    if let Some(a) = r.adapted().filter(|a| !a.converged) {
        eprintln!(
            "warning: the refinement stopped short of its tolerance: {}",
            a.reason
        );
        return Exit::NotConverged;
    }
    match (&rel.status, rel.is_minimum()) {
        (_, true) => Exit::Done,
        (status, false) if status.accepted() => {
            eprintln!("warning: the result is a critical point but not a minimum (smallest Hessian eigenvalue {:.3e})", rel.spectrum.lowest);
            Exit::NotAsked
        }
        (status, _) => {
            eprintln!("warning: the relaxation did not converge: {status}");
            Exit::NotConverged
        }
    }
}

/// `relax` on a scene with `discretization.n_u` (a shape without axial
/// symmetry, [`crate::jobs::surface`]): the table, the Hessian's inertia,
/// the finer rule, the discretization error estimate (where `estimate`
/// asks and the state is a certified minimum the mesh resolves), the shape
/// file; exit status as for `relax` (3 also where the finer rule
/// disagrees).
fn run_surface(
    scene: &Scene,
    guess: &str,
    output: Option<PathBuf>,
    (adapt, estimate): (Option<(f64, usize)>, bool),
) -> Result<Exit> {
    use crate::files::surfaceshape;
    use crate::jobs::surface::{self, NamedSurface};
    let named: NamedSurface = guess.parse()?;
    let guess = surfaceshape::resolve(
        named,
        scene,
        &crate::model::surface::SurfaceModel::new(scene)?,
    )?;
    let out = output.unwrap_or_else(|| PathBuf::from(&scene.output.path));
    if let Some((tol, max_n)) = adapt {
        return run_surface_adapted(scene, &guess, &out, (tol, max_n));
    }
    let spinner = Spinner::new(&format!("relax {} (surface)", scene.name));
    let r = surface::relax(scene, &guess);
    spinner.finish();
    let r = r?;
    let resolved = r.not_minimum().is_none() && r.rule.turn_warning(r.rule_tolerance).is_none();
    let estimate = (estimate && resolved).then(|| {
        let spinner = Spinner::new(&format!("estimate {} (surface)", scene.name));
        let e = crate::jobs::surface_estimate::minimum(scene, &r.surface, &r.relaxation);
        spinner.finish();
        e
    });
    let e = estimate.as_ref().and_then(|e| e.as_ref().ok());
    write_surface(scene, &r, (&guess, e, None), &out)?;
    show_estimate(&mut std::io::stdout(), estimate.as_ref(), "raise n and n_u");
    let _ = writeln!(std::io::stdout(), "wrote {}", out.display());
    Ok(surface_exit(&r))
}

/// `relax --adapt tol` on a 2-D scene ([`crate::jobs::surface_adapt`]): a
/// line per level, the last level's shape file with the levels, the report;
/// exit status as for a 2-D `relax`, 2 where `max_n` or the resource limits
/// stopped the refinement short of `tol`.
fn run_surface_adapted(
    scene: &Scene,
    guess: &crate::jobs::surface::SurfaceGuess,
    out: &Path,
    (tol, max_n): (f64, usize),
) -> Result<Exit> {
    let mut show = |l: &crate::jobs::surface_adapt::SurfaceLevel| {
        eprintln!("{}", report::surface_level(l));
    };
    let a = crate::jobs::surface_adapt::adapt(scene, guess, (tol, max_n), &mut show)?;
    write_surface(
        &a.scene,
        &a.relaxed,
        (guess, Some(&a.estimate), Some(&a)),
        out,
    )?;
    let mut stdout = std::io::stdout();
    let _ = writeln!(
        stdout,
        "adapt: {} levels, the last n = {}, n_u = {}: estimated relative error {:.2e} ({})",
        a.levels.len(),
        a.scene.discretization.n,
        a.relaxed.surface.n_u(),
        a.estimate.relative,
        a.reason
    );
    let _ = writeln!(stdout, "wrote {}", out.display());
    match surface_exit(&a.relaxed) {
        Exit::Done if !a.converged => {
            eprintln!(
                "warning: the refinement stopped short of its tolerance: {}",
                a.reason
            );
            Ok(Exit::NotConverged)
        }
        code => Ok(code),
    }
}

/// Samples the 2-D state `r` of `scene`, writes its shape file `out` (with
/// the `guess` it came from, its `estimate` and the `adapted` levels where
/// made) and prints its report.
fn write_surface(
    scene: &Scene,
    r: &crate::jobs::surface::SurfaceRelaxed,
    (guess, estimate, adapted): (
        &crate::jobs::surface::SurfaceGuess,
        Option<&crate::jobs::outcome::Estimate>,
        Option<&crate::jobs::surface_adapt::SurfaceAdapted>,
    ),
    out: &Path,
) -> Result<()> {
    use crate::files::surfaceshape;
    let rel = &r.relaxation;
    let (nv, nu) = (scene.output.samples_v, scene.output.samples_u);
    let mean = samples::sample(
        scene,
        &r.surface.axisymmetric,
        &r.surface.mean_over_u(&rel.x),
        nv,
        nu,
    )?;
    let s = crate::model::surface_samples::sample(scene, &r.surface, &rel.x, nv, nu)?;
    let record = surfaceshape::SurfaceRecord {
        scene,
        relaxed: r,
        mean_samples: &mean,
        samples: &s,
        guess: guess.to_string(),
        estimate,
        adapted,
    };
    surfaceshape::write(out, &record)?;
    testhook::reached("written");
    let mut stdout = std::io::stdout();
    let _ = write!(
        stdout,
        "{}",
        report::relaxation(scene, rel.x.len(), &guess.to_string(), rel, &r.breakdown)
    );
    let _ = writeln!(stdout, "{}", report::surface(scene, r));
    Ok(())
}

/// The exit status of a 2-D relaxation, its warnings on stderr (the turned
/// state's whatever the status): done where the state is a certified
/// minimum that the mesh around the cell resolves (turned half a knot
/// spacing, [`crate::model::surface::RuleCheck::turn_warning`]).
fn surface_exit(r: &crate::jobs::surface::SurfaceRelaxed) -> Exit {
    let turn = r.rule.turn_warning(r.rule_tolerance);
    if let Some(why) = &turn {
        eprintln!("warning: the state is {why}");
    }
    match r.not_minimum() {
        None if turn.is_some() => Exit::NotAsked,
        None => Exit::Done,
        Some(why) if !r.relaxation.status.accepted() => {
            eprintln!("warning: {why}");
            Exit::NotConverged
        }
        Some(why) if !r.resolved() => {
            eprintln!("warning: the state is {why}; raise discretization.n_u or q_u");
            Exit::NotAsked
        }
        Some(why) => {
            eprintln!("warning: the result is {why}");
            Exit::NotAsked
        }
    }
}
