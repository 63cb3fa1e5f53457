//! `pellicle continue` on a scene with `discretization.n_u` (shapes without
//! axial symmetry, [`crate::jobs::surface_branch`]): the 2-D branches, their
//! table, the 2-D branch file and the exit status.

use crate::cli::progress::Spinner;
use crate::cli::report;
use crate::error::{Error, Exit, Result};
use crate::files::surfaceshape;
use crate::jobs::branch::Request;
use crate::jobs::surface::NamedSurface;
use crate::model::surface::SurfaceModel;
use crate::scene::{resources, Scene};
use std::io::Write;
use std::path::Path;

/// `continue` on the 2-D `scene` as `request` asks, from `guess` (a guess
/// as for the 2-D `relax`), written to `out`; a checkpoint asked for
/// (`checkpoint`) refused by name.
pub fn run(
    scene: &Scene,
    (guess, checkpoint): (&str, bool),
    request: &Request,
    out: &Path,
) -> Result<Exit> {
    if checkpoint {
        return Err(Error::Scene {
            file: scene.name.clone(),
            key: "discretization.n_u".into(),
            reason: "continue --checkpoint does not take shapes without axial symmetry yet: run continue without it".into(),
        });
    }
    resources::check(scene, resources::Job::Shape)?;
    let named: NamedSurface = guess.parse()?;
    let start = scene.with_value(
        &request.key,
        request.from.unwrap_or(scene.value(&request.key)?),
    )?;
    let guess = surfaceshape::resolve(named, &start, &SurfaceModel::new(&start)?)?;
    if request.barriers > 0 {
        eprintln!("note: continue on a scene with discretization.n_u runs no bands across the snap-throughs (--barriers): run neb between the minima");
    }
    let mut spinner = Spinner::new(&format!(
        "continue {} in {} (surface)",
        scene.name, request.key
    ));
    let ran = crate::jobs::surface_branch::run(scene, &guess, request, &mut spinner);
    spinner.finish();
    let sc = ran?;
    crate::files::surfacebranch::write(out, &sc)?;
    let c = &sc.continuation;
    let mut stdout = std::io::stdout();
    let _ = write!(stdout, "{}", report::continuation(c));
    let _ = writeln!(stdout, "{}", report::surface_branch(scene, &sc));
    for why in &c.failed_switches {
        eprintln!("warning: no side branch from {why}");
    }
    let _ = writeln!(stdout, "wrote {}", out.display());
    let first = &c.branches[0].branch;
    Ok(
        if first.stop == crate::numerics::continuation::Stop::Reached {
            Exit::Done
        } else {
            eprintln!("warning: the branch {}", first.stop.describe());
            Exit::NotConverged
        },
    )
}
