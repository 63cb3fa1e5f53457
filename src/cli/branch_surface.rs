//! `pellicle continue` on a scene with `discretization.n_u` (shapes without
//! axial symmetry, [`crate::jobs::surface_branch`]): the 2-D branches
//! (checkpointed as the axisymmetric job's), their table, the 2-D branch file
//! and the exit status.

use crate::cli::progress::Spinner;
use crate::cli::report;
use crate::control::checkpoints::{Followed, Shared};
use crate::error::{Error, Exit, Result};
use crate::files::checkpointfile::ContinueJob;
use crate::files::surfaceshape;
use crate::jobs::surface::NamedSurface;
use crate::model::surface::SurfaceModel;
use crate::scene::Scene;
use std::io::Write;

/// The `continue` job `job` on its 2-D `scene`, from its guess (a guess as
/// for the 2-D `relax`), each branch followed by a spinner and the
/// checkpoint `recorder` (a resumed job's finished branches taken as they
/// were). Stopped by a signal: [`Exit::Stopped`], the checkpoint written.
pub fn run(job: &ContinueJob, scene: &Scene, recorder: &Shared) -> Result<Exit> {
    let request = &job.request;
    let named: NamedSurface = job.guess.parse()?;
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
    let ran = crate::jobs::surface_branch::run(
        scene,
        &guess,
        request,
        &mut Followed::new(&mut spinner, recorder),
    );
    spinner.finish();
    let sc = match ran {
        Err(Error::Stopped) => return Ok(Exit::Stopped),
        other => other?,
    };
    let out = &job.output;
    crate::files::surfacebranch::write(out, &sc)?;
    let c = &sc.continuation;
    let mut stdout = std::io::stdout();
    let _ = write!(stdout, "{}", report::continuation(c));
    let _ = writeln!(stdout, "{}", report::surface_branch(scene, &sc));
    let _ = writeln!(stdout, "wrote {}", out.display());
    let tol = crate::jobs::surface::RULE_TOLERANCE;
    if let Some(why) = sc.rules.iter().find_map(|r| r.turn_warning(tol)) {
        eprintln!("warning: a point of the branches is {why}");
    }
    for (k, (_, rule)) in sc.landed.iter().enumerate() {
        if let Some(why) = rule.turn_warning(tol) {
            eprintln!("warning: the snapped minimum of jump {k} is {why}");
        }
    }
    Ok(exit(c))
}

/// The exit status of a `continue` (2-D or axisymmetric), its failed
/// switches and a first branch that ends short of `--to` warned of on
/// stderr: done where the first branch reaches the range's end.
pub fn exit(c: &crate::jobs::branch::Continuation) -> Exit {
    for why in &c.failed_switches {
        eprintln!("warning: no side branch from {why}");
    }
    let first = &c.branches[0].branch;
    if first.stop == crate::numerics::continuation::Stop::Reached {
        Exit::Done
    } else {
        eprintln!("warning: the branch {}", first.stop.describe());
        Exit::NotConverged
    }
}
