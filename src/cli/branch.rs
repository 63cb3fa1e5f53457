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

/// What `continue` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct Args {
    /// Scene file (TOML), e.g. configs/default.toml.
    #[arg(required_unless_present = "resume")]
    pub scene: Option<PathBuf>,
    /// The dotted scene key that varies, e.g. boundary.delta, moduli.T,
    /// spontaneous.tau (a number of [geometry], [moduli], [spontaneous] or [boundary]).
    #[arg(long, required_unless_present = "resume")]
    pub param: Option<String>,
    /// Its last value.
    #[arg(long, allow_hyphen_values = true, required_unless_present = "resume")]
    pub to: Option<f64>,
    /// Its first value (default: the scene's).
    #[arg(long, allow_hyphen_values = true)]
    pub from: Option<f64>,
    /// The start shape at the first value, relaxed as by `relax --guess`:
    /// cylinder, compressed, twist:A, bulge:A or FILE.h5.
    #[arg(long, default_value = "compressed", allow_hyphen_values = true)]
    pub guess: String,
    /// Output branch file (default: the scene's output.path with `-branch` before `.h5`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// The first arclength step (the coefficients' L2 norm and fractions of
    /// the range |to - from| together; default 0.02).
    #[arg(long)]
    pub step: Option<f64>,
    /// The largest arclength step (default 0.1).
    #[arg(long)]
    pub max_step: Option<f64>,
    /// Points per branch at most (default 2000).
    #[arg(long)]
    pub max_points: Option<usize>,
    /// Do not follow the branches that leave the branch points.
    #[arg(long)]
    pub no_switch: bool,
    /// Follow the branches of every branch point, not only of those where a
    /// minimum loses stability.
    #[arg(long, conflicts_with = "no_switch")]
    pub switch_all: bool,
    /// Bands (NEB runs) per snap-through for its barrier against the
    /// parameter, at the stable points before the fold (0: none).
    #[arg(long, default_value_t = 8)]
    pub barriers: usize,
    /// Checkpoint file (default: OUTPUT's stem + `.checkpoint.h5` beside it),
    /// written on SIGTERM/SIGINT and as the scene's `[checkpoint]` asks;
    /// removed when the job has written its branch file.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Continue the job stopped in this checkpoint file (its scene, arguments
    /// and output are the checkpoint's).
    #[arg(long, value_name = "CHECKPOINT", conflicts_with_all = ["scene", "param", "to", "from", "guess", "output", "step", "max_step", "max_points", "no_switch", "switch_all", "checkpoint"])]
    pub resume: Option<PathBuf>,
}

impl Args {
    /// The continuation asked for, if `--param` and `--to` are given.
    fn request(&self) -> Option<crate::jobs::branch::Request> {
        let (key, to) = (self.param.clone()?, self.to?);
        Some(crate::jobs::branch::Request {
            key,
            from: self.from,
            to,
            step: self.step,
            max_step: self.max_step,
            max_points: self.max_points,
            switch: !self.no_switch,
            switch_all: self.switch_all,
            barriers: self.barriers,
        })
    }
}

/// `continue`: the branches, a table of their bifurcations, the branch file.
pub fn run(args: Args) -> Result<Exit> {
    use crate::control::checkpoints::{self, Checkpointed, Followed};
    use crate::files::checkpointfile::{self, Job};
    let (job, resumed, checkpoint) = match (&args.resume, &args.scene, args.request()) {
        (Some(ck), _, _) => {
            let c = checkpointfile::read(ck)?;
            let Job::Continue(job) = c.job.clone() else {
                return Err(checkpoints::other_job(ck, &c));
            };
            (job, Some(c), ck.clone())
        }
        (None, Some(scene_path), Some(request)) => {
            let (job, checkpoint) = new_job(&args, scene_path, request)?;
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
    let two_d = scene.discretization.around.is_some();
    resources::check(
        &scene,
        if job.request.barriers > 0 && !two_d {
            resources::Job::Band
        } else {
            resources::Job::Shape
        },
    )?;
    // an axisymmetric guess read before the checkpoint begins (the 2-D job
    // reads its own)
    let guess = if two_d {
        None
    } else {
        Some(shapefile::guess(&job.guess)?)
    };
    let recorder = checkpoints::begin(
        checkpoint,
        Job::Continue(job.clone()),
        scene.checkpoint,
        resumed,
    )?;
    let Some(guess) = guess else {
        let code = crate::cli::branch_surface::run(&job, &scene, &recorder)?;
        if code != Exit::Stopped {
            checkpoints::served(&recorder)?;
        }
        return Ok(code);
    };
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
    let _ = writeln!(stdout, "wrote {}", out.display());
    Ok(crate::cli::branch_surface::exit(&c))
}

/// The job of a `continue` that does not resume: from the arguments and the
/// scene at `scene_path`, with its checkpoint's path.
fn new_job(
    args: &Args,
    scene_path: &std::path::Path,
    request: crate::jobs::branch::Request,
) -> Result<(crate::files::checkpointfile::ContinueJob, PathBuf)> {
    let scene = Scene::load(scene_path)?;
    let out = args.output.clone().unwrap_or_else(|| {
        let p = PathBuf::from(&scene.output.path);
        p.with_file_name(format!(
            "{}-branch.h5",
            p.file_stem().and_then(|s| s.to_str()).unwrap_or("out")
        ))
    });
    // a saved shape by its absolute path (a resumed job may run elsewhere)
    let file = if scene.discretization.around.is_some() {
        match args.guess.parse::<crate::jobs::surface::NamedSurface>()? {
            crate::jobs::surface::NamedSurface::File(p) => Some(p),
            _ => None,
        }
    } else {
        match args.guess.parse::<Named>()? {
            Named::File(p) => Some(p),
            _ => None,
        }
    };
    let guess = match file {
        Some(p) => absolute(&p)?.display().to_string(),
        None => args.guess.clone(),
    };
    let checkpoint = args
        .checkpoint
        .clone()
        .unwrap_or_else(|| crate::control::checkpoints::default_path(&out));
    let job = crate::files::checkpointfile::ContinueJob {
        scene: scene.source.clone(),
        scene_name: scene.name.clone(),
        guess,
        request,
        output: absolute(&out)?,
    };
    Ok((job, checkpoint))
}
