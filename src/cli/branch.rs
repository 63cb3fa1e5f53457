//! `pellicle continue`: branches of critical points under a varied scene key,
//! resumable from its checkpoint; its branch file, table and exit status.

use crate::cli::progress::Spinner;
use crate::cli::report;
use crate::control::checkpoints::absolute;
use crate::error::{Error, Exit, Result};
use crate::files::shapefile;
use crate::jobs::guess::Named;
use crate::scene::{resources, Scene};
use std::io::Write;
use std::path::PathBuf;

/// `continue`: the branches, a table of their bifurcations, the branch file.
/// What `continue` was asked.
pub struct ContinueArgs {
    pub scene: Option<PathBuf>,
    pub guess: String,
    pub output: Option<PathBuf>,
    pub request: Option<crate::jobs::branch::Request>,
    pub checkpoint: Option<PathBuf>,
    pub resume: Option<PathBuf>,
}

pub fn run(args: ContinueArgs) -> Result<Exit> {
    use crate::control::checkpoints::{self, Checkpointed, Followed};
    use crate::files::checkpointfile::{self, ContinueJob, Job};
    let (job, resumed, checkpoint) = match (&args.resume, &args.scene, &args.request) {
        (Some(ck), _, _) => {
            let c = checkpointfile::read(ck)?;
            let Job::Continue(job) = c.job.clone() else {
                return Err(checkpoints::other_job(ck, &c));
            };
            (job, Some(c), ck.clone())
        }
        (None, Some(scene_path), Some(request)) => {
            let scene = Scene::load(scene_path)?;
            crate::jobs::surface::refuse(&scene, "continue")?;
            let out = args.output.clone().unwrap_or_else(|| {
                let p = PathBuf::from(&scene.output.path);
                p.with_file_name(format!(
                    "{}-branch.h5",
                    p.file_stem().and_then(|s| s.to_str()).unwrap_or("out")
                ))
            });
            // a saved shape by its absolute path (a resumed job may run elsewhere)
            let guess = match args.guess.parse::<Named>()? {
                Named::File(p) => absolute(&p)?.display().to_string(),
                _ => args.guess.clone(),
            };
            let checkpoint = args
                .checkpoint
                .clone()
                .unwrap_or_else(|| checkpoints::default_path(&out));
            let job = ContinueJob {
                scene: scene.source.clone(),
                scene_name: scene.name.clone(),
                guess,
                request: request.clone(),
                output: absolute(&out)?,
            };
            (job, None, checkpoint)
        }
        _ => {
            return Err(Error::Argument(
                "continue: give a scene, --param and --to (or --resume CHECKPOINT.h5)".into(),
            ))
        }
    };
    let scene = Scene::from_toml(
        &job.scene,
        &job.scene_name,
        &format!("{} (scene of the job)", checkpoint.display()),
    )?;
    resources::check(
        &scene,
        if job.request.barriers > 0 {
            resources::Job::Band
        } else {
            resources::Job::Shape
        },
    )?;
    let guess = shapefile::guess(&job.guess)?;
    let recorder = checkpoints::begin(
        checkpoint,
        Job::Continue(job.clone()),
        scene.checkpoint,
        resumed,
    )?;
    let mut spinner = Spinner::new(&format!("continue {} in {}", scene.name, job.request.key));
    let mut band = || -> Box<dyn crate::numerics::neb::BandObserver> {
        Checkpointed::boxed(Box::new(crate::numerics::Silent), &recorder)
    };
    let ran = crate::jobs::branch::run(
        &scene,
        &guess,
        &job.request,
        &mut Followed::new(&mut spinner, &recorder),
        &mut band,
    );
    spinner.finish();
    let c = match ran {
        Err(Error::Stopped) => return Ok(Exit::Stopped),
        other => other?,
    };
    let out = &job.output;
    crate::files::branchfile::write_branches(out, &c)?;
    checkpoints::served(&recorder)?;
    let mut stdout = std::io::stdout();
    let _ = write!(stdout, "{}", report::continuation(&c));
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
