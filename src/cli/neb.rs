//! `pellicle neb`: the band between two minima of a scene (or two saved
//! shapes, a stored band or network), resumable from its checkpoint; on
//! knots adapted to it with `--adapt`; its path file, report and exit status.

use crate::cli::progress::{show_level, BandProgress, Spinner};
use crate::cli::report;
use crate::control::checkpoints::absolute;
use crate::control::testhook;
use crate::error::{Error, Exit, Result};
use crate::files::checkpointfile::NebJob;
use crate::files::{pathfile, shapefile};
use crate::jobs::guess::Guess;
use crate::jobs::stability::EndChecks;
use crate::jobs::transition::{self, EndpointSource};
use crate::model::Model;
use crate::scene::{resources, Scene};
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// What `neb` is asked.
#[derive(clap::Args, serde::Serialize, Clone, Debug, PartialEq)]
pub struct Args {
    /// Scene file (TOML), e.g. configs/default.toml.
    pub scene: Option<PathBuf>,
    /// Start from this saved shape (with --to).
    #[arg(long, requires = "to")]
    pub from: Option<PathBuf>,
    /// End at this saved shape (with --from).
    #[arg(long, requires = "from")]
    pub to: Option<PathBuf>,
    /// Start from the band of this path file (its ends are relaxed again).
    #[arg(long, conflicts_with_all = ["from", "to"])]
    pub initial: Option<PathBuf>,
    /// Run the lowest path between the endpoints through this network file
    /// (written by `pellicle minima` of the same scene): the chain of its
    /// bands whose highest saddle is lowest.
    #[arg(long, value_name = "NETWORK", conflicts_with = "initial")]
    pub network: Option<PathBuf>,
    /// Output path file (default: the scene's `output.path`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Adapt the knots of both endpoints (as `relax --adapt TOL`) and run the
    /// band on the union of their knots (stored in the path file's scene).
    #[arg(long, value_name = "TOL", allow_hyphen_values = true, conflicts_with_all = ["from", "to", "initial", "network"])]
    pub adapt: Option<f64>,
    /// With --adapt: the most coefficients per field a level may have.
    #[arg(long, default_value_t = 4096, requires = "adapt")]
    pub max_n: usize,
    /// Skip the barrier's discretization error estimate (the saddle and the
    /// start refined again with every knot span bisected).
    #[arg(long)]
    pub no_estimate: bool,
    /// Checkpoint file (default: OUTPUT's stem + `.checkpoint.h5` beside it),
    /// written on SIGTERM/SIGINT and as the scene's `neb.checkpoint_every` /
    /// `neb.checkpoint_seconds` ask; removed when the job has written its path
    /// file.
    #[arg(long, conflicts_with = "adapt")]
    pub checkpoint: Option<PathBuf>,
    /// Continue the job stopped in this checkpoint file (its scene, arguments
    /// and output are the checkpoint's).
    #[arg(long, value_name = "CHECKPOINT", conflicts_with_all = ["scene", "from", "to", "initial", "network", "output", "adapt", "no_estimate", "checkpoint"])]
    pub resume: Option<PathBuf>,
}

/// `neb`: a new job from the arguments, or the one stopped in `--resume`'s
/// checkpoint; its band, path file and exit status.
pub fn run(args: Args) -> Result<Exit> {
    use crate::control::checkpoints;
    use crate::files::checkpointfile::{self, Job};
    // the job: as the checkpoint stored it, or from the arguments
    let (job, resumed, checkpoint) = match &args.resume {
        Some(ck) => {
            let c = checkpointfile::read(ck)?;
            let Job::Neb(job) = c.job.clone() else {
                return Err(checkpoints::other_job(ck, &c));
            };
            (job, Some(c), ck.clone())
        }
        None => match new_job(&args)? {
            ControlFlow::Continue((job, checkpoint)) => (job, None, checkpoint),
            ControlFlow::Break(exit) => return Ok(exit),
        },
    };
    let scene = Scene::from_toml(
        &job.scene,
        &job.scene_name,
        &format!("{} (scene of the job)", checkpoint.display()),
    )?;
    resources::check(&scene, resources::Job::Band)?;
    if scene.discretization.around.is_some() {
        let recorder =
            checkpoints::begin(checkpoint, Job::Neb(job.clone()), scene.checkpoint, resumed)?;
        let code = crate::cli::neb_surface::run(&job, &scene, &recorder)?;
        if code != Exit::Stopped {
            checkpoints::served(&recorder)?;
        }
        return Ok(code);
    }
    let model = Model::new(&scene);
    let out = job.output.clone();
    let source = source(&job, &scene, &model)?;
    let network = job
        .network
        .as_ref()
        .map(|p| crate::files::networkfile::read_graph(p, &scene, &model))
        .transpose()?;
    let fresh = resumed.is_none();
    let recorder =
        checkpoints::begin(checkpoint, Job::Neb(job.clone()), scene.checkpoint, resumed)?;
    // the two endpoints relax at the same time: one line each
    let lines = indicatif::MultiProgress::new();
    let spin = |what: &str| Some(Spinner::in_group(&lines, &format!("endpoint {what}")));
    let (a, b, band) = transition::endpoints(&scene, &model, source, spin)?;
    if fresh {
        if let Some(err) =
            crate::jobs::adapt::start_calls_for_adapting(&scene, &model, &a.relaxation)
        {
            return auto_adapted(&scene, &job, err, &out);
        }
    }
    let (ran, aside) = bands(
        &scene,
        &model,
        (&a, &b),
        (band, network.as_ref()),
        (&recorder, job.estimate),
    );
    let chain = match ran {
        Err(Error::Stopped) => return Ok(Exit::Stopped),
        other => other?,
    };
    // a test's pause after the last band (nothing unless asked)
    testhook::reached("bands-done");
    // a failed check of the ends is made again beside the saddle's, which
    // then reports it
    let ends = aside.ends.and_then(Result::ok);
    let code = finish_neb(&out, &scene, &model, (&chain, ends), || {
        job.estimate
            .then(|| {
                let ahead = aside.fine_start.as_ref();
                crate::jobs::adapt::chain_barrier_estimate(&scene, &model, &chain, ahead)
            })
            .flatten()
    })?;
    // the path file is written: the checkpoint has served
    checkpoints::served(&recorder)?;
    Ok(code)
}

/// What is made beside the bands: the ends' checks against non-axisymmetric
/// modes, and the start's relaxation on the bisected knots that the
/// barrier's error estimate needs.
struct Aside {
    ends: Option<Result<EndChecks>>,
    fine_start: Option<crate::jobs::adapt::FineStart>,
}

/// The bands between `a` and `b` (from the stored `band`, or through the
/// `network`), each followed by a progress bar and the checkpoint `recorder`;
/// beside them the ends' checks and, where the job makes the barrier's error
/// `estimate` and has more than one thread, the start's relaxation on the
/// bisected knots ([`Aside`]), on a thread of their own in a pool of one
/// thread, which first starts the HDF5 library for the path file's writer
/// (the band's first stage, one movable image, leaves a core free; in
/// the band's thread pool the checks' parallel modes would take both its
/// threads first and hold the band's start back until they were done). A job
/// of one thread checks the ends first, and relaxes the start for the
/// estimate only when the band has converged (the same bits either way).
fn bands(
    scene: &Scene,
    model: &Model,
    (a, b): (&transition::Endpoint, &transition::Endpoint),
    (band, network): (Option<Vec<Vec<f64>>>, Option<&crate::jobs::lowest::Graph>),
    (recorder, estimate): (&crate::control::checkpoints::Shared, bool),
) -> (Result<crate::jobs::chain::Chain>, Aside) {
    use crate::control::checkpoints::Checkpointed;
    use crate::numerics::neb::BandObserver;
    let max_iter = scene.neb.settings.max_iter;
    let mut stage = |f: f64| -> Box<dyn BandObserver> {
        let label = format!("band {} at {f:.1e} × K", scene.name);
        Checkpointed::boxed(Box::new(BandProgress::new(&label, max_iter)), recorder)
    };
    let mut stages_done = |stages: &[crate::jobs::stiffen_band::Stage]| {
        for s in stages {
            eprintln!("{}", report::stage(scene, s));
        }
    };
    let mut bar = || -> Box<dyn BandObserver> {
        let label = format!("band {}", scene.name);
        Checkpointed::boxed(Box::new(BandProgress::new(&label, max_iter)), recorder)
    };
    let (x, y) = (&a.relaxation.x, &b.relaxation.x);
    let mut unkept = crate::control::checkpoints::Unkept::new(recorder);
    let run = || {
        let followers = crate::jobs::path::Followers {
            stage: &mut stage,
            stages_done: &mut stages_done,
            bar: &mut bar,
            network: &mut unkept,
            told: &mut |what: String| eprintln!("band: {what}"),
        };
        crate::jobs::path::run_with(scene, model, a, b, (band, network), followers)
    };
    let ends = || crate::jobs::stability::check_ends(scene, model, x, y);
    if rayon::current_num_threads() == 1 {
        let ends = ends();
        let fine_start = None;
        return (run(), Aside { ends, fine_start });
    }
    let aside = || {
        // the path file's writer then finds the library started
        crate::files::h5::warm();
        Aside {
            ends: ends(),
            fine_start: estimate
                .then(|| crate::jobs::adapt::fine_start(scene, model, x))
                .flatten(),
        }
    };
    std::thread::scope(|t| {
        let aside = t.spawn(
            || match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
                Ok(pool) => pool.install(aside),
                Err(_) => aside(),
            },
        );
        let ran = run();
        let aside = aside
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (ran, aside)
    })
}

/// `neb --adapt`: the band on knots adapted to its endpoints and its barrier
/// ([`crate::jobs::adapt::adapt_band`]).
pub fn neb_adapted(
    scene: &Scene,
    from: &Guess,
    to: &Guess,
    tol: f64,
    max_n: usize,
    out: &Path,
) -> Result<Exit> {
    let mut show = |l: &crate::jobs::adapt::AdaptLevel| show_level("endpoint level ", l);
    let mut bar = BandProgress::new(&format!("band {}", scene.name), scene.neb.settings.max_iter);
    let a = crate::jobs::adapt::adapt_band(scene, from, to, tol, max_n, &mut bar, &mut show);
    bar.finish();
    let a = a?;
    for (n, barrier, estimate) in &a.levels {
        eprintln!("adapt: band on n = {n}: barrier {barrier:.10}, estimated relative error {estimate:.2e}");
    }
    let code = finish_neb(out, &a.scene, &a.model, (&a.chain, None), || {
        a.estimate.clone().map(Ok)
    })?;
    if !a.converged {
        eprintln!(
            "warning: the refinement stopped short of its tolerance: {}",
            a.reason
        );
        if code == Exit::Done {
            return Ok(Exit::NotConverged);
        }
    }
    Ok(code)
}

/// Writes the path file of `chain` with the barrier estimate `estimate` makes
/// (while the file is written) and the checks against non-axisymmetric modes
/// (of the ends: `ends` where made already), prints its report and the
/// estimate, and returns the exit status.
pub fn finish_neb(
    out: &Path,
    scene: &Scene,
    model: &Model,
    (chain, ends): (&crate::jobs::chain::Chain, Option<EndChecks>),
    estimate: impl FnOnce() -> Option<Result<crate::jobs::adapt::BarrierEstimate>> + Send,
) -> Result<Exit> {
    // the checks run while the file's images are written
    let checks = || match crate::jobs::stability::check_path(scene, model, chain, ends) {
        Some(Ok(c)) => c,
        Some(Err(err)) => {
            eprintln!("note: no check against non-axisymmetric modes: {err}");
            vec![]
        }
        None => vec![],
    };
    let (checks, estimate) = pathfile::write_path(out, scene, model, chain, (checks, estimate))?;
    let states: Vec<(&str, &crate::jobs::stability::Stability, bool)> = checks
        .iter()
        .map(|(n, s, saddle)| (*n, s, *saddle))
        .collect();
    // a test's pause with the file in place (nothing unless asked)
    testhook::reached("written");
    let mut stdout = std::io::stdout();
    let _ = write!(stdout, "{}", report::chain(scene, chain));
    for (name, st, saddle) in &states {
        let _ = write!(stdout, "{name}: {}", report::stability(st, *saddle));
    }
    let unstable: Vec<&str> = states
        .iter()
        .filter(|(_, st, _)| !st.verdict().is_stable())
        .map(|(n, _, _)| *n)
        .collect();
    match &estimate {
        Some(Ok(e)) => {
            let _ = writeln!(
                stdout,
                "barrier discretization error: estimated {:.2e} relative (with every span bisected the forward barrier is {:.12}; saddle refinement there {})",
                e.relative, e.fine_barrier, e.refinement
            );
            if e.relative > crate::jobs::adapt::WARN_ABOVE {
                eprintln!(
                    "warning: the barrier's estimated discretization error {:.1e} (relative, against every knot span bisected) is above {:.0e}: raise n, or use neb --adapt TOL",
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
    let _ = writeln!(stdout, "wrote {}", out.display());
    Ok(match (chain.converged(), chain.first_order()) {
        (true, true) if !unstable.is_empty() => {
            eprintln!(
                "warning: not a transition path in three dimensions: the {} {} unstable in non-axisymmetric modes (stability.modes = 0 skips the check)",
                unstable.join(" and the "),
                if unstable.len() == 1 { "is" } else { "are" }
            );
            Exit::NotAsked
        }
        (true, true) => Exit::Done,
        (false, _) => {
            eprintln!(
                "warning: the band did not converge: {}",
                chain.whole.band.reason
            );
            Exit::NotConverged
        }
        (true, false) => {
            eprintln!("warning: the band converged, but a saddle of the path is not first order (the highest has {} negative Hessian eigenvalues)", chain.whole.saddle.negative);
            Exit::NotAsked
        }
    })
}

/// The job of a `neb` that does not resume: from the arguments, with its
/// checkpoint's path; or, with `--adapt` from the scene's guesses, the exit
/// status of the band on adapted knots (run here).
fn new_job(args: &Args) -> Result<ControlFlow<Exit, (NebJob, PathBuf)>> {
    let scene = match (&args.scene, &args.from) {
        (Some(p), _) => Scene::load(p)?,
        (None, Some(a)) => shapefile::read_shape(a)?.scene,
        (None, None) => {
            return Err(Error::Argument(
                "neb: give a scene, or two saved shapes with --from A.h5 --to B.h5".into(),
            ))
        }
    };
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(&scene.output.path));
    let abs = |p: &Option<PathBuf>| p.as_deref().map(absolute).transpose();
    let job = NebJob {
        scene: scene.source.clone(),
        scene_name: scene.name.clone(),
        from: abs(&args.from)?,
        to: abs(&args.to)?,
        initial: abs(&args.initial)?,
        network: abs(&args.network)?,
        output: absolute(&out)?,
        estimate: !args.no_estimate,
    };
    let checkpoint = args
        .checkpoint
        .clone()
        .unwrap_or_else(|| crate::control::checkpoints::default_path(&out));
    if let (Some((tol, max_n)), None, None) = (
        args.adapt.map(|t| (t, args.max_n)),
        &args.from,
        &args.initial,
    ) {
        resources::check(&scene, resources::Job::Band)?;
        if scene.discretization.around.is_some() {
            let adapted =
                crate::cli::neb_surface::adapted(&scene, (tol, max_n), &out, !args.no_estimate);
            return adapted.map(ControlFlow::Break);
        }
        let (a, b) = crate::jobs::guess::band_ends(&scene)?;
        let (a, b) = (shapefile::resolve(a)?, shapefile::resolve(b)?);
        return neb_adapted(&scene, &a, &b, tol, max_n, &out).map(ControlFlow::Break);
    }
    Ok(ControlFlow::Continue((job, checkpoint)))
}

/// Where the band of `job` starts: a stored band, two saved shapes, or the
/// scene's guesses (a saved-shape guess read here).
fn source(job: &NebJob, scene: &Scene, model: &Model) -> Result<EndpointSource> {
    Ok(match (&job.initial, &job.from, &job.to) {
        (Some(p), _, _) => EndpointSource::Band {
            images: pathfile::read_band(p, scene, model)?,
            label: p.display().to_string(),
        },
        (None, Some(a), Some(b)) => {
            let a = Guess::Shape(Box::new(shapefile::read_shape_for(a, scene)?));
            let b = Guess::Shape(Box::new(shapefile::read_shape_for(b, scene)?));
            EndpointSource::Guesses(a, b)
        }
        _ => {
            let (a, b) = crate::jobs::guess::band_ends(scene)?;
            EndpointSource::Guesses(shapefile::resolve(a)?, shapefile::resolve(b)?)
        }
    })
}

/// A fresh band whose start's estimated discretization error `err` calls for
/// adapting the knots (`discretization.auto_adapt`): run on knots adapted to
/// the scene's guesses (as `neb --adapt`), refused where the job starts from
/// saved shapes, a stored band or a network.
fn auto_adapted(scene: &Scene, job: &NebJob, err: f64, out: &Path) -> Result<Exit> {
    let tol = scene.accuracy.tolerance;
    let line = format!(
        "the start's estimated discretization error {err:.1e} is over {} × discretization.tolerance = {tol:.0e}",
        crate::scene::Accuracy::AUTO_FACTOR
    );
    if job.from.is_some() || job.initial.is_some() || job.network.is_some() {
        return Err(Error::Refused(format!(
            "{line}: the band would not resolve its barrier; run neb --adapt {tol:e} from the scene's guesses, or set discretization.auto_adapt = false to run these knots anyway"
        )));
    }
    println!("{line}: the knots are adapted to the endpoints and the barrier (as neb --adapt {tol:e}; discretization.auto_adapt = false keeps the scene's knots)");
    let (ga, gb) = crate::jobs::guess::band_ends(scene)?;
    let (ga, gb) = (shapefile::resolve(ga)?, shapefile::resolve(gb)?);
    neb_adapted(scene, &ga, &gb, tol, crate::jobs::relax::AUTO_MAX_N, out)
}
