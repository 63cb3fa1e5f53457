//! The `pellicle` command line.

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

use clap::{Parser, Subcommand};
use pellicle::cli::progress::{BandProgress, Spinner};
use pellicle::cli::report;
use pellicle::cli::testhook;
use pellicle::error::{Error, Result};
use pellicle::files::{pathfile, shapefile};
use pellicle::jobs::guess::Guess;
use pellicle::jobs::transition::{self, EndpointSource};
use pellicle::model::samples;
use pellicle::model::Model;
use pellicle::scene::{resources, ModelKind, Scene};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "pellicle",
    version,
    about = "Stable shapes of euglenid pellicles from the B-spline elastic energy"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Refuse a job whose typical run time is estimated above HOURS (the
    /// estimate counts the mesh, the images and the samples; see the README's
    /// "Hostile input and faults").
    #[arg(
        long,
        global = true,
        value_name = "HOURS",
        default_value_t = 24.0,
        allow_hyphen_values = true
    )]
    max_hours: f64,
}

#[derive(Subcommand)]
enum Command {
    /// Relax one shape of SCENE and write it to an HDF5 shape file.
    ///
    /// Exit status: 0 a minimum; 2 not converged (the file is written, marked so);
    /// 3 converged to a critical point that is not a minimum (written, marked so);
    /// 1 bad input or a failure (nothing written).
    Relax {
        /// Scene file (TOML), e.g. configs/default.toml.
        scene: PathBuf,
        /// Initial guess: cylinder, compressed, twist:AMPLITUDE, bulge:AMPLITUDE or FILE.h5.
        #[arg(long, default_value = "compressed", allow_hyphen_values = true)]
        guess: String,
        /// Output file (default: the scene's `output.path`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Refine the knots until the estimated relative energy error is at most
        /// TOL (each level against its bisection); the file stores the adapted
        /// knots in its scene. Exit status 2 if the cap --max-n stops it first.
        #[arg(long, value_name = "TOL", allow_hyphen_values = true)]
        adapt: Option<f64>,
        /// With --adapt: the most coefficients per field a level may have.
        #[arg(long, default_value_t = 4096, requires = "adapt")]
        max_n: usize,
        /// Skip the discretization error estimate (a second relaxation with every
        /// knot span bisected, from the minimum carried over).
        #[arg(long, conflicts_with = "adapt")]
        no_estimate: bool,
    },
    /// Follow the branch of critical points through a shape of SCENE as one
    /// numeric scene key varies, with its folds and branch points, and the
    /// branches that leave the branch points; write them to a branch file.
    ///
    /// Exit status: 0 the first branch reached --to; 2 it stopped before (the file
    /// is written); 4 stopped by SIGTERM or SIGINT with a checkpoint written
    /// (continue with --resume); 1 bad input or a failure (nothing written).
    Continue {
        /// Scene file (TOML), e.g. configs/default.toml.
        #[arg(required_unless_present = "resume")]
        scene: Option<PathBuf>,
        /// The dotted scene key that varies, e.g. boundary.delta, moduli.T,
        /// spontaneous.tau (a number of [geometry], [moduli], [spontaneous] or [boundary]).
        #[arg(long, required_unless_present = "resume")]
        param: Option<String>,
        /// Its last value.
        #[arg(long, allow_hyphen_values = true, required_unless_present = "resume")]
        to: Option<f64>,
        /// Its first value (default: the scene's).
        #[arg(long, allow_hyphen_values = true)]
        from: Option<f64>,
        /// The start shape at the first value, relaxed as by `relax --guess`:
        /// cylinder, compressed, twist:A, bulge:A or FILE.h5.
        #[arg(long, default_value = "compressed", allow_hyphen_values = true)]
        guess: String,
        /// Output branch file (default: the scene's output.path with `-branch` before `.h5`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// The first arclength step (the coefficients' L2 norm and fractions of
        /// the range |to - from| together; default 0.02).
        #[arg(long)]
        step: Option<f64>,
        /// The largest arclength step (default 0.1).
        #[arg(long)]
        max_step: Option<f64>,
        /// Points per branch at most (default 2000).
        #[arg(long)]
        max_points: Option<usize>,
        /// Do not follow the branches that leave the branch points.
        #[arg(long)]
        no_switch: bool,
        /// Follow the branches of every branch point, not only of those where a
        /// minimum loses stability.
        #[arg(long, conflicts_with = "no_switch")]
        switch_all: bool,
        /// Bands (NEB runs) per snap-through for its barrier against the
        /// parameter, at the stable points before the fold (0: none).
        #[arg(long, default_value_t = 8)]
        barriers: usize,
        /// Checkpoint file (default: OUTPUT's stem + `.checkpoint.h5` beside it),
        /// written on SIGTERM/SIGINT and as the scene's `[checkpoint]` asks;
        /// removed when the job has written its branch file.
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Continue the job stopped in this checkpoint file (its scene, arguments
        /// and output are the checkpoint's).
        #[arg(long, value_name = "CHECKPOINT", conflicts_with_all = ["scene", "param", "to", "from", "guess", "output", "step", "max_step", "max_points", "no_switch", "switch_all", "checkpoint"])]
        resume: Option<PathBuf>,
    },
    /// Find the distinct minima of SCENE (guess scans, the minima's mirror and
    /// flip images, minima carried from even moduli, deflation, and the minima
    /// beside the saddles of bands), group them up to the scene's symmetries,
    /// and run a band between each and its nearest neighbours; write the
    /// transition network and its disconnectivity tree to a network file.
    ///
    /// Exit status: 0 done; 1 bad input or a failure (nothing written).
    Minima {
        /// Scene file (TOML), e.g. configs/default.toml.
        scene: PathBuf,
        /// Output network file (default: the scene's output.path with `-minima` before `.h5`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Comma-separated start guesses (as for relax --guess); NAME:A..B/STEP is a family (twist:-8..8/0.1).
        #[arg(long, default_value = pellicle::jobs::minima::DEFAULT_GUESSES, allow_hyphen_values = true)]
        guesses: String,
        /// Bands from each minimum to this many nearest others (and to its symmetric twins; 0: no bands).
        #[arg(long, default_value_t = 2)]
        neighbours: usize,
        /// Rounds of deflated Newton at most.
        #[arg(long, default_value_t = 8)]
        rounds: usize,
        /// The deflation stops after this many rounds in a row found nothing new.
        #[arg(long, default_value_t = 2)]
        quiet: usize,
    },
    /// Run a parameter sweep: every point of SWEEP.toml (a base scene, axes over
    /// numeric scene keys, a job) as its own process, skipping the points already
    /// done, then write the sweep's summary.
    ///
    /// Inside a Slurm array job the share is the task's (SLURM_ARRAY_TASK_ID).
    /// On SIGTERM or SIGINT no further point starts, the running ones are
    /// killed (they stay missing) and the summary is written. Exit status: 0
    /// every point of the share is done; 2 some failed (recorded in the
    /// summary; the others ran); 4 stopped by a signal (resubmit to finish);
    /// 1 bad input.
    Sweep {
        /// Sweep file (TOML).
        sweep: PathBuf,
        /// Points run at once on this machine.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Run only the I-th of N shares (points with index % N == I; 0-based).
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Only list what is done, missing and failed.
        #[arg(long, conflicts_with_all = ["merge", "shard"])]
        status: bool,
        /// Only write the summary from the points done so far.
        #[arg(long, conflicts_with = "shard")]
        merge: bool,
    },
    /// Relax the two endpoints a scene names and the band between them (NEB).
    ///
    /// With --from/--to the endpoints are two saved shapes (of SCENE, or of the scene
    /// stored in the first file). Exit status: 0 converged to a first-order saddle;
    /// 2 not converged (the file is written, marked so); 3 converged but the highest
    /// image is not a first-order saddle (written); 4 stopped by SIGTERM or
    /// SIGINT with a checkpoint written (continue with --resume); 1 bad input
    /// or a failure.
    Neb {
        /// Scene file (TOML), e.g. configs/default.toml.
        scene: Option<PathBuf>,
        /// Start from this saved shape (with --to).
        #[arg(long, requires = "to")]
        from: Option<PathBuf>,
        /// End at this saved shape (with --from).
        #[arg(long, requires = "from")]
        to: Option<PathBuf>,
        /// Start from the band of this path file (its ends are relaxed again).
        #[arg(long, conflicts_with_all = ["from", "to"])]
        initial: Option<PathBuf>,
        /// Run the lowest path between the endpoints through this network file
        /// (written by `pellicle minima` of the same scene): the chain of its
        /// bands whose highest saddle is lowest.
        #[arg(long, value_name = "NETWORK", conflicts_with = "initial")]
        network: Option<PathBuf>,
        /// Output path file (default: the scene's `output.path`).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Adapt the knots of both endpoints (as `relax --adapt TOL`) and run the
        /// band on the union of their knots (stored in the path file's scene).
        #[arg(long, value_name = "TOL", allow_hyphen_values = true, conflicts_with_all = ["from", "to", "initial", "network"])]
        adapt: Option<f64>,
        /// With --adapt: the most coefficients per field a level may have.
        #[arg(long, default_value_t = 4096, requires = "adapt")]
        max_n: usize,
        /// Skip the barrier's discretization error estimate (the saddle and the
        /// start refined again with every knot span bisected).
        #[arg(long)]
        no_estimate: bool,
        /// Checkpoint file (default: OUTPUT's stem + `.checkpoint.h5` beside it),
        /// written on SIGTERM/SIGINT and as the scene's `neb.checkpoint_every` /
        /// `neb.checkpoint_seconds` ask; removed when the job has written its path
        /// file.
        #[arg(long, conflicts_with = "adapt")]
        checkpoint: Option<PathBuf>,
        /// Continue the job stopped in this checkpoint file (its scene, arguments
        /// and output are the checkpoint's).
        #[arg(long, value_name = "CHECKPOINT", conflicts_with_all = ["scene", "from", "to", "initial", "network", "output", "adapt", "no_estimate", "checkpoint"])]
        resume: Option<PathBuf>,
    },
    /// Print the barrier table and a text profile of a path file.
    Inspect {
        /// Path file written by `pellicle neb`.
        path: PathBuf,
    },
    /// Refine one knob at a time and report error against run time.
    ///
    /// Knobs: n (coefficients), p (degree), q (Gauss points), tol (the gradient or
    /// force tolerance), images (neb). Prints a markdown table and writes the same
    /// as CSV (and HDF5) beside OUTPUT.
    Converge {
        /// Scene file (TOML).
        scene: PathBuf,
        /// What to measure: the minimum energy (relax) or the barrier (neb).
        #[arg(long, value_enum, default_value_t = StudyJob::Relax)]
        job: StudyJob,
        /// Knobs to refine, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "n,p,q,tol")]
        knobs: Vec<String>,
        /// Output file stem: writes STEM.csv and STEM.h5 (default paths/<scene>-converge).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Compare the full model with stiff stretching against the reduced model.
    ///
    /// SCENE is a reduced scene with γ fixed at both ends; for each K the full
    /// family-d scene with R_base = R0√(1+γ₀²), R_top = R0√(1+γ_L²) and
    /// K_rod = K_con = K is relaxed from the reduced minimum. Prints a table.
    Compare {
        /// Reduced scene file (TOML), e.g. configs/reduced-d.toml.
        scene: PathBuf,
        /// Stiffnesses K, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "1e2,1e3,1e4,1e5,1e6")]
        k: Vec<f64>,
    },
}

/// What a `converge` study measures.
#[derive(Clone, Copy, clap::ValueEnum)]
enum StudyJob {
    /// The minimum energy from the scene's first endpoint guess.
    Relax,
    /// The barrier of the scene's band.
    Neb,
}

/// What `neb` was asked.
struct NebArgs {
    scene: Option<PathBuf>,
    from: Option<PathBuf>,
    to: Option<PathBuf>,
    initial: Option<PathBuf>,
    network: Option<PathBuf>,
    output: Option<PathBuf>,
    adapt: Option<(f64, usize)>,
    estimate: bool,
    checkpoint: Option<PathBuf>,
    resume: Option<PathBuf>,
}

/// `path` made absolute against the working directory (a resumed job may run
/// elsewhere).
fn absolute(path: &std::path::Path) -> Result<PathBuf> {
    std::path::absolute(path).map_err(|e| Error::file(path, e.to_string()))
}

fn neb(args: NebArgs) -> Result<ExitCode> {
    use pellicle::cli::checkpoints::{self, Checkpointed};
    use pellicle::files::checkpointfile::{self, Job, NebJob};
    // the job: as the checkpoint stored it, or from the arguments
    let (job, resumed, checkpoint) = match &args.resume {
        Some(ck) => {
            let c = checkpointfile::read(ck)?;
            let Job::Neb(job) = c.job.clone() else {
                return Err(checkpoints::other_job(ck, &c));
            };
            (job, Some(c), ck.clone())
        }
        None => {
            let scene = match (&args.scene, &args.from) {
                (Some(p), _) => Scene::load(p)?,
                (None, Some(a)) => shapefile::read_shape(a)?.scene,
                (None, None) => {
                    return Err(Error::Usage(
                        "neb: give a scene, or two saved shapes with --from A.h5 --to B.h5".into(),
                    ))
                }
            };
            pellicle::jobs::surface::refuse(&scene, "neb")?;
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
                estimate: args.estimate,
            };
            let checkpoint = args
                .checkpoint
                .clone()
                .unwrap_or_else(|| checkpoints::default_path(&out));
            if let (Some((tol, max_n)), None, None) = (args.adapt, &args.from, &args.initial) {
                resources::check(&scene, resources::Job::Band)?;
                let (a, b) = pellicle::jobs::guess::band_ends(&scene)?;
                return neb_adapted(&scene, &a, &b, tol, max_n, &out);
            }
            (job, None, checkpoint)
        }
    };
    let scene = Scene::from_toml(
        &job.scene,
        &job.scene_name,
        &format!("{} (scene of the job)", checkpoint.display()),
    )?;
    resources::check(&scene, resources::Job::Band)?;
    let model = Model::new(&scene);
    let out = job.output.clone();
    let source = match (&job.initial, &job.from, &job.to) {
        (Some(p), _, _) => EndpointSource::Band {
            images: pathfile::read_band(p, &scene, &model)?,
            label: p.display().to_string(),
        },
        (None, Some(a), Some(b)) => {
            shapefile::read_shape_for(a, &scene)?;
            shapefile::read_shape_for(b, &scene)?;
            EndpointSource::Guesses(Guess::File(a.clone()), Guess::File(b.clone()))
        }
        _ => {
            let (a, b) = pellicle::jobs::guess::band_ends(&scene)?;
            EndpointSource::Guesses(a, b)
        }
    };
    let network = job
        .network
        .as_ref()
        .map(|p| pellicle::files::networkfile::read_graph(p, &scene, &model))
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
            pellicle::jobs::adapt::start_calls_for_adapting(&scene, &model, &a.relaxation)
        {
            let tol = scene.accuracy.tolerance;
            let line = format!(
                "the start's estimated discretization error {err:.1e} is over {} × discretization.tolerance = {tol:.0e}",
                pellicle::scene::Accuracy::AUTO_FACTOR
            );
            if job.from.is_some() || job.initial.is_some() || job.network.is_some() {
                return Err(Error::Usage(format!(
                    "{line}: the band would not resolve its barrier; run neb --adapt {tol:e} from the scene's guesses, or set discretization.auto_adapt = false to run these knots anyway"
                )));
            }
            println!("{line}: the knots are adapted to the endpoints and the barrier (as neb --adapt {tol:e}; discretization.auto_adapt = false keeps the scene's knots)");
            let (ga, gb) = pellicle::jobs::guess::band_ends(&scene)?;
            return neb_adapted(
                &scene,
                &ga,
                &gb,
                tol,
                pellicle::jobs::relax::AUTO_MAX_N,
                &out,
            );
        }
    }
    let max_iter = scene.neb.settings.max_iter;
    let mut stage = |f: f64| -> Box<dyn pellicle::numerics::neb::BandObserver> {
        Checkpointed::boxed(
            Box::new(BandProgress::new(
                &format!("band {} at {f:.1e} × K", scene.name),
                max_iter,
            )),
            &recorder,
        )
    };
    let mut stages_done = |stages: &[pellicle::jobs::stiffen::Stage]| {
        for s in stages {
            eprintln!("{}", report::stage(&scene, s));
        }
    };
    let mut bar = || -> Box<dyn pellicle::numerics::neb::BandObserver> {
        Checkpointed::boxed(
            Box::new(BandProgress::new(&format!("band {}", scene.name), max_iter)),
            &recorder,
        )
    };
    let ran = pellicle::jobs::path::run_with(
        &scene,
        &model,
        &a,
        &b,
        (band, network.as_ref()),
        &mut stage,
        &mut stages_done,
        &mut bar,
    );
    let chain = match ran {
        Err(Error::Stopped) => return Ok(ExitCode::from(pellicle::error::STOPPED_EXIT)),
        other => other?,
    };
    // a test's pause after the last band (nothing unless asked)
    testhook::reached("bands-done");
    let code = finish_neb(&out, &scene, &model, &chain, || {
        job.estimate
            .then(|| pellicle::jobs::adapt::chain_barrier_estimate(&scene, &model, &chain))
            .flatten()
    })?;
    // the path file is written: the checkpoint has served
    checkpoints::served(&recorder)?;
    Ok(code)
}

/// `neb --adapt`: the band on knots adapted to its endpoints and its barrier
/// ([`pellicle::jobs::adapt::adapt_band`]).
fn neb_adapted(
    scene: &Scene,
    from: &Guess,
    to: &Guess,
    tol: f64,
    max_n: usize,
    out: &PathBuf,
) -> Result<ExitCode> {
    let mut show = |l: &pellicle::jobs::adapt::AdaptLevel| show_level("endpoint level ", l);
    let mut bar = BandProgress::new(&format!("band {}", scene.name), scene.neb.settings.max_iter);
    let a = pellicle::jobs::adapt::adapt_band(scene, from, to, tol, max_n, &mut bar, &mut show);
    bar.finish();
    let a = a?;
    for (n, barrier, estimate) in &a.levels {
        eprintln!("adapt: band on n = {n}: barrier {barrier:.10}, estimated relative error {estimate:.2e}");
    }
    let code = finish_neb(out, &a.scene, &a.model, &a.chain, || {
        a.estimate.clone().map(Ok)
    })?;
    if !a.converged {
        eprintln!(
            "warning: the refinement stopped short of its tolerance: {}",
            a.reason
        );
        if code == ExitCode::SUCCESS {
            return Ok(ExitCode::from(2));
        }
    }
    Ok(code)
}

/// Prints one finished refinement level on stderr (`what` names its kind).
fn show_level(what: &str, l: &pellicle::jobs::adapt::AdaptLevel) {
    eprintln!(
        "adapt: {what}n = {}, energy {:.10}, estimated relative error {:.2e} ({:.1} s)",
        l.n, l.energy, l.estimate, l.seconds
    )
}

/// Writes the path file of `chain` with the barrier estimate `estimate` makes
/// (while the file is written), prints its report and the estimate, and
/// returns the exit status.
fn finish_neb(
    out: &PathBuf,
    scene: &Scene,
    model: &Model,
    chain: &pellicle::jobs::chain::Chain,
    estimate: impl FnOnce() -> Option<Result<pellicle::jobs::adapt::BarrierEstimate>>,
) -> Result<ExitCode> {
    let checks = match pellicle::jobs::stability::check_path(scene, model, chain) {
        Some(Ok(c)) => c,
        Some(Err(err)) => {
            eprintln!("note: no check against non-axisymmetric modes: {err}");
            vec![]
        }
        None => vec![],
    };
    let states: Vec<(&str, &pellicle::jobs::stability::Stability, bool)> = checks
        .iter()
        .map(|(n, s, saddle)| (*n, s, *saddle))
        .collect();
    let estimate = pathfile::write_path(out, scene, model, (chain, &states), estimate)?;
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
            if e.relative > pellicle::jobs::adapt::WARN_ABOVE {
                eprintln!(
                    "warning: the barrier's estimated discretization error {:.1e} (relative, against every knot span bisected) is above {:.0e}: raise n, or use neb --adapt TOL",
                    e.relative,
                    pellicle::jobs::adapt::WARN_ABOVE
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
            ExitCode::from(3)
        }
        (true, true) => ExitCode::SUCCESS,
        (false, _) => {
            eprintln!(
                "warning: the band did not converge: {}",
                chain.whole.band.reason
            );
            ExitCode::from(2)
        }
        (true, false) => {
            eprintln!("warning: the band converged, but a saddle of the path is not first order (the highest has {} negative Hessian eigenvalues)", chain.whole.saddle.negative);
            ExitCode::from(3)
        }
    })
}

fn inspect(path: &PathBuf) -> Result<ExitCode> {
    let _ = write!(std::io::stdout(), "{}", report::inspect(path)?);
    Ok(ExitCode::SUCCESS)
}

fn converge(
    scene_path: &PathBuf,
    job: StudyJob,
    knobs: &[String],
    output: Option<PathBuf>,
) -> Result<ExitCode> {
    use pellicle::files::convergefile;
    use pellicle::jobs::converge::{self, Job};
    let scene = Scene::load(scene_path)?;
    pellicle::jobs::surface::refuse(&scene, "converge")?;
    resources::check(
        &scene,
        match job {
            StudyJob::Relax => resources::Job::Shape,
            StudyJob::Neb => resources::Job::Band,
        },
    )?;
    let job = match job {
        StudyJob::Relax => Job::Relax,
        StudyJob::Neb => Job::Neb,
    };
    let stem = output.unwrap_or_else(|| PathBuf::from(format!("paths/{}-converge", scene.name)));
    let knobs = knobs
        .iter()
        .map(|k| converge::knob(k))
        .collect::<Result<Vec<_>>>()?;
    let studies = converge::studies(&scene, job, &knobs, |knob| {
        Spinner::new(&format!("converge {} {knob}", scene.name))
    })?;
    let csv = stem.with_extension("csv");
    convergefile::write_csv(&csv, &studies)?;
    convergefile::write_h5(&stem.with_extension("h5"), &scene, &studies)?;
    let _ = write!(
        std::io::stdout(),
        "{}\nwrote {} and {}\n",
        converge::markdown(&studies),
        csv.display(),
        stem.with_extension("h5").display()
    );
    Ok(ExitCode::SUCCESS)
}

fn compare(scene_path: &PathBuf, ks: &[f64]) -> Result<ExitCode> {
    let scene = Scene::load(scene_path)?;
    resources::check(&scene, resources::Job::Shape)?;
    if scene.model != ModelKind::Reduced {
        return Err(Error::Scene {
            file: scene_path.display().to_string(),
            key: "model".into(),
            reason: "the comparison starts from a reduced scene (model = \"reduced\")".into(),
        });
    }
    if let Some(k) = ks.iter().find(|k| !(**k > 0.0) || !k.is_finite()) {
        return Err(Error::Usage(format!(
            "--k: every stiffness must be a finite number > 0 (got {k})"
        )));
    }
    let rows = pellicle::jobs::compare::full_versus_reduced(&scene, ks)?;
    let _ = write!(
        std::io::stdout(),
        "{}",
        pellicle::jobs::compare::table(&rows)
    );
    Ok(ExitCode::SUCCESS)
}

/// `relax`, or with `adapt = Some((tol, max_n))` `relax --adapt`; `estimate`:
/// estimate the discretization error of a plain `relax` against its bisection.
fn relax(
    scene_path: &PathBuf,
    guess: &str,
    output: Option<PathBuf>,
    adapt: Option<(f64, usize)>,
    estimate: bool,
) -> Result<ExitCode> {
    let scene = Scene::load(scene_path)?;
    resources::check(&scene, resources::Job::Shape)?;
    if scene.discretization.around.is_some() {
        return relax_surface(&scene, guess, output, adapt.is_some());
    }
    let guess: Guess = guess.parse()?;
    let out = output.unwrap_or_else(|| PathBuf::from(&scene.output.path));
    let spinner = || Some(Spinner::new(&format!("relax {}", scene.name)));
    let mut show = |l: &pellicle::jobs::adapt::AdaptLevel| show_level("", l);
    let r = pellicle::jobs::relax::run(scene.clone(), &guess, adapt, estimate, spinner, &mut show)?;
    if let pellicle::jobs::relax::Route::Finder {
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
        &rel,
        &breakdown,
    );
    let _ = write!(stdout, "{table}");
    if let Some(a) = adapted {
        let _ = write!(stdout, "{}", report::adaptation(a));
    }
    if let Some(c) = constrained {
        let _ = write!(stdout, "{}", report::constrained(c));
    }
    match estimate {
        Some(Ok(e)) => {
            let _ = write!(stdout, "{}", report::estimate(e));
            if e.relative > pellicle::jobs::adapt::WARN_ABOVE && !e.at_floor {
                eprintln!(
                    "warning: the estimated discretization error {:.1e} (relative, against every knot span bisected) is above {:.0e}: the energy is not resolved on these knots; raise n, grade the knots toward the ends (discretization.grading), or use relax --adapt TOL",
                    e.relative,
                    pellicle::jobs::adapt::WARN_ABOVE
                );
            }
        }
        Some(Err(err)) => eprintln!("note: no discretization error estimate: {err}"),
        None => {}
    }
    match bracket {
        Some(Ok(b)) => {
            let _ = write!(stdout, "{}", report::bracket(rel, b));
            if b.width > pellicle::jobs::adapt::WARN_ABOVE {
                eprintln!(
                    "warning: the projection does not see stretching energy {:.1e} (relative) of this shape: its end layers are thinner than the mesh resolves, and the minimum may lie that far below the limit; refine or grade the knots toward the ends (discretization.grading)",
                    b.width
                );
            }
        }
        Some(Err(err)) => eprintln!("note: no error bracket: {err}"),
        None => {}
    }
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
        return Ok(ExitCode::from(3));
    }
    if let Some(a) = adapted.filter(|a| !a.converged) {
        eprintln!(
            "warning: the refinement stopped short of its tolerance: {}",
            a.reason
        );
        return Ok(ExitCode::from(2));
    }
    Ok(match (&rel.status, rel.is_minimum()) {
        (_, true) => ExitCode::SUCCESS,
        (status, false) if status.accepted() => {
            eprintln!("warning: the result is a critical point but not a minimum (smallest Hessian eigenvalue {:.3e})", rel.spectrum.lowest);
            ExitCode::from(3)
        }
        (status, _) => {
            eprintln!("warning: the relaxation did not converge: {status}");
            ExitCode::from(2)
        }
    })
}

/// `relax` on a scene with `discretization.n_u` (a shape without axial
/// symmetry, [`pellicle::jobs::surface`]): the table, the Hessian's inertia,
/// the finer rule, the shape file; exit status as for `relax` (3 also where
/// the finer rule disagrees).
fn relax_surface(scene: &Scene, guess: &str, output: Option<PathBuf>, adapt: bool) -> Result<ExitCode> {
    use pellicle::jobs::surface::{self, SurfaceGuess};
    if adapt {
        return Err(Error::Scene {
            file: scene.name.clone(),
            key: "discretization.n_u".into(),
            reason: "relax --adapt does not adapt the knots of shapes without axial symmetry yet: run relax without --adapt".into(),
        });
    }
    let guess: SurfaceGuess = guess.parse()?;
    let out = output.unwrap_or_else(|| PathBuf::from(&scene.output.path));
    let spinner = Spinner::new(&format!("relax {} (surface)", scene.name));
    let r = surface::relax(scene, &guess);
    spinner.finish();
    let r = r?;
    let rel = &r.relaxation;
    let (nv, nu) = (scene.output.samples_v, scene.output.samples_u);
    let model = &r.surface.axisymmetric;
    let mean = samples::sample(scene, model, &r.surface.mean_over_u(&rel.x), nv, nu)?;
    let s = pellicle::model::surface_samples::sample(scene, &r.surface, &rel.x, nv, nu)?;
    let record = pellicle::files::surfaceshape::SurfaceRecord {
        scene,
        relaxed: &r,
        mean_samples: &mean,
        samples: &s,
        guess: guess.to_string(),
    };
    pellicle::files::surfaceshape::write(&out, &record)?;
    testhook::reached("written");
    let mut stdout = std::io::stdout();
    let a = scene.discretization.around.as_ref();
    let _ = write!(stdout, "{}", report::relaxation(scene, r.relaxation.x.len(), &guess.to_string(), rel, &r.breakdown));
    let _ = writeln!(
        stdout,
        "around the cell: n_u = {}, p_u = {}, q_u = {}; {} negative eigenvalues of the 2-D Hessian (inertia of its LDLᵀ); {:.2} s",
        a.map_or(0, |a| a.n),
        a.map_or(0, |a| a.p),
        a.map_or(0, |a| a.q),
        r.negative.map_or("unknown".to_string(), |k| k.to_string()),
        r.seconds
    );
    let _ = writeln!(
        stdout,
        "finer rule (twice the Gauss points per span in u and v): energy {:.12}, relative difference {:.2e} (tolerance {:.0e}), gradient there {:.2e}",
        r.rule.finer_energy, r.rule.relative_difference, r.rule_tolerance, r.rule.finer_gradient_norm
    );
    let _ = writeln!(stdout, "wrote {}", out.display());
    Ok(if r.is_minimum() {
        ExitCode::SUCCESS
    } else if !rel.status.accepted() {
        eprintln!("warning: the relaxation did not converge: {}", rel.status);
        ExitCode::from(2)
    } else if !r.resolved() {
        eprintln!("warning: the state is not resolved: on twice the Gauss points its energy differs by {:.1e} relative (more than {:.0e}); raise discretization.n_u or q_u", r.rule.relative_difference, r.rule_tolerance);
        ExitCode::from(3)
    } else {
        eprintln!("warning: the result is a critical point but not a minimum ({} negative eigenvalues, smallest {:.3e})", r.negative.map_or("?".to_string(), |k| k.to_string()), rel.spectrum.lowest);
        ExitCode::from(3)
    })
}

/// `sweep`: run the share's missing points (unless `status` or `merge`), then
/// write the summary (unless `status`) and list the points' states.
fn sweep_command(
    path: &PathBuf,
    jobs: usize,
    shard: Option<&str>,
    status: bool,
    merge: bool,
) -> Result<ExitCode> {
    use pellicle::sweep::{plan::Sweep, run, summary};
    let sweep = Sweep::load(path)?;
    let shard = match shard {
        Some(s) => run::Shard::parse(s)?,
        None => run::Shard::from_slurm(|v| std::env::var(v).ok())
            .transpose()?
            .unwrap_or(run::Shard::ALL),
    };
    let (mut failed_now, mut interrupted) = (0, false);
    if !status && !merge {
        let exe = std::env::current_exe()
            .map_err(|e| Error::Usage(format!("cannot find this program: {e}")))?;
        let share = sweep
            .points
            .iter()
            .filter(|p| shard.contains(p.index))
            .count();
        println!(
            "sweep: {} points ({} job), share {}/{} holds {share}, {jobs} at a time",
            sweep.points.len(),
            sweep.job.name(),
            shard.index,
            shard.count
        );
        let seen = |p: &pellicle::sweep::plan::Point, s: &run::Status| {
            println!(
                "point {} ({}): {} in {:.2} s",
                p.index,
                p.name(),
                if s.finished() {
                    format!("exit {}", s.exit_code.unwrap_or(-2))
                } else {
                    format!("FAILED: {}", s.reason)
                },
                s.seconds
            );
        };
        let skipped = sweep
            .points
            .iter()
            .filter(|p| {
                shard.contains(p.index) && matches!(run::state(&sweep, p), run::State::Done(_))
            })
            .count();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
            signal_hook::flag::register(signal, std::sync::Arc::clone(&stop))
                .map_err(|e| Error::Usage(format!("cannot handle signal {signal}: {e}")))?;
        }
        let ran = run::run(&sweep, (shard, jobs), &exe, &stop, &seen)?;
        failed_now = ran.iter().filter(|(_, s)| !s.finished()).count();
        println!(
            "ran {} points ({skipped} skipped as done), {failed_now} failed",
            ran.len()
        );
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            interrupted = true;
            println!("stopped by a signal: the running points were stopped and stay missing (neb points resume from their checkpoints)");
        }
    }
    let rows = summary::rows(&sweep);
    if !status {
        std::fs::create_dir_all(&sweep.output)
            .map_err(|e| Error::file(&sweep.output, e.to_string()))?;
        summary::write(&summary::path(&sweep), &sweep, &rows)?;
        println!("wrote {}", summary::path(&sweep).display());
    }
    let done = rows.iter().filter(|r| r.numbers.is_some()).count();
    let missing: Vec<usize> = rows
        .iter()
        .filter(|r| r.status == -1)
        .map(|r| r.index)
        .collect();
    let failed: Vec<&summary::Row> = rows
        .iter()
        .filter(|r| r.numbers.is_none() && r.status != -1)
        .collect();
    println!(
        "{done} of {} points done, {} missing, {} failed",
        rows.len(),
        missing.len(),
        failed.len()
    );
    if !missing.is_empty() {
        println!("missing: {missing:?}");
        let resumable: Vec<usize> = missing
            .iter()
            .filter(|&&i| run::resumable(&sweep, &sweep.points[i]))
            .copied()
            .collect();
        if !resumable.is_empty() {
            println!("resumable from their checkpoints: {resumable:?}");
        }
    }
    for r in &failed {
        println!("failed: point {}: {}", r.index, r.reason);
    }
    Ok(if interrupted {
        ExitCode::from(pellicle::error::STOPPED_EXIT)
    } else if failed_now > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

/// `minima`: the network's table and file.
fn minima(
    scene_path: &PathBuf,
    output: Option<PathBuf>,
    guesses: &str,
    neighbours: usize,
    (rounds, quiet): (usize, usize),
) -> Result<ExitCode> {
    let scene = Scene::load(scene_path)?;
    pellicle::jobs::surface::refuse(&scene, "minima")?;
    resources::check(&scene, resources::Job::Band)?;
    let guesses = pellicle::jobs::scan::parse_families(guesses)?;
    if quiet == 0 {
        return Err(Error::Usage(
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
    let request = pellicle::jobs::minima::Request {
        guesses,
        neighbours,
        rounds,
        quiet,
    };
    let net = pellicle::jobs::minima::run(&scene, &request)?;
    spinner.finish();
    pellicle::files::networkfile::write_network(&out, &net)?;
    let _ = write!(std::io::stdout(), "{}", report::network(&net));
    for note in &net.notes {
        eprintln!("note: {note}");
    }
    let _ = writeln!(std::io::stdout(), "wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// `continue`: the branches, a table of their bifurcations, the branch file.
/// What `continue` was asked.
struct ContinueArgs {
    scene: Option<PathBuf>,
    guess: String,
    output: Option<PathBuf>,
    request: Option<pellicle::jobs::branch::Request>,
    checkpoint: Option<PathBuf>,
    resume: Option<PathBuf>,
}

fn continue_branch(args: ContinueArgs) -> Result<ExitCode> {
    use pellicle::cli::checkpoints::{self, Checkpointed, Followed};
    use pellicle::files::checkpointfile::{self, ContinueJob, Job};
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
            pellicle::jobs::surface::refuse(&scene, "continue")?;
            let out = args.output.clone().unwrap_or_else(|| {
                let p = PathBuf::from(&scene.output.path);
                p.with_file_name(format!(
                    "{}-branch.h5",
                    p.file_stem().and_then(|s| s.to_str()).unwrap_or("out")
                ))
            });
            // a saved shape by its absolute path (a resumed job may run elsewhere)
            let guess = match args.guess.parse::<Guess>()? {
                Guess::File(p) => absolute(&p)?.display().to_string(),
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
            return Err(Error::Usage(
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
    let guess: Guess = job.guess.parse()?;
    let recorder = checkpoints::begin(
        checkpoint,
        Job::Continue(job.clone()),
        scene.checkpoint,
        resumed,
    )?;
    let mut spinner = Spinner::new(&format!("continue {} in {}", scene.name, job.request.key));
    let mut band = || -> Box<dyn pellicle::numerics::neb::BandObserver> {
        Checkpointed::boxed(Box::new(pellicle::numerics::Silent), &recorder)
    };
    let ran = pellicle::jobs::branch::run(
        &scene,
        &guess,
        &job.request,
        &mut Followed::new(&mut spinner, &recorder),
        &mut band,
    );
    spinner.finish();
    let c = match ran {
        Err(Error::Stopped) => return Ok(ExitCode::from(pellicle::error::STOPPED_EXIT)),
        other => other?,
    };
    let out = &job.output;
    pellicle::files::branchfile::write_branches(out, &c)?;
    checkpoints::served(&recorder)?;
    let mut stdout = std::io::stdout();
    let _ = write!(stdout, "{}", report::continuation(&c));
    for why in &c.failed_switches {
        eprintln!("warning: no side branch from {why}");
    }
    let _ = writeln!(stdout, "wrote {}", out.display());
    let first = &c.branches[0].branch;
    Ok(
        if first.stop == pellicle::numerics::continuation::Stop::Reached {
            ExitCode::SUCCESS
        } else {
            eprintln!("warning: the branch {}", first.stop.describe());
            ExitCode::from(2)
        },
    )
}

fn main() -> ExitCode {
    pellicle::cli::panic::install();
    let cli = Cli::parse();
    if !(cli.max_hours > 0.0 && cli.max_hours.is_finite()) {
        eprintln!(
            "error: --max-hours: must be a finite number of hours > 0 (got {})",
            cli.max_hours
        );
        return ExitCode::from(1);
    }
    resources::set_max_hours(cli.max_hours);
    // The command runs on a thread of the pool, so that its parallel parts
    // start there and a parallel call with one task (a band of one movable
    // image) runs inline instead of waking a worker and waiting for it.
    finish(rayon::scope(|_| run(cli.command)))
}

/// Runs `command`.
fn run(command: Command) -> Result<ExitCode> {
    match command {
        Command::Relax {
            scene,
            guess,
            output,
            adapt,
            max_n,
            no_estimate,
        } => relax(
            &scene,
            &guess,
            output,
            adapt.map(|tol| (tol, max_n)),
            !no_estimate,
        ),
        Command::Compare { scene, k } => compare(&scene, &k),
        Command::Converge {
            scene,
            job,
            knobs,
            output,
        } => converge(&scene, job, &knobs, output),
        Command::Neb {
            scene,
            from,
            to,
            initial,
            network,
            output,
            adapt,
            max_n,
            no_estimate,
            checkpoint,
            resume,
        } => neb(NebArgs {
            scene,
            from,
            to,
            initial,
            network,
            output,
            adapt: adapt.map(|t| (t, max_n)),
            estimate: !no_estimate,
            checkpoint,
            resume,
        }),
        Command::Inspect { path } => inspect(&path),
        Command::Sweep {
            sweep,
            jobs,
            shard,
            status,
            merge,
        } => sweep_command(&sweep, jobs, shard.as_deref(), status, merge),
        Command::Minima {
            scene,
            output,
            guesses,
            neighbours,
            rounds,
            quiet,
        } => minima(&scene, output, &guesses, neighbours, (rounds, quiet)),
        Command::Continue {
            scene,
            param,
            to,
            from,
            guess,
            output,
            step,
            max_step,
            max_points,
            no_switch,
            switch_all,
            barriers,
            checkpoint,
            resume,
        } => continue_branch(ContinueArgs {
            scene,
            guess,
            output,
            request: param
                .zip(to)
                .map(|(key, to)| pellicle::jobs::branch::Request {
                    key,
                    from,
                    to,
                    step,
                    max_step,
                    max_points,
                    switch: !no_switch,
                    switch_all,
                    barriers,
                }),
            checkpoint,
            resume,
        }),
    }
}

/// The exit status of a command's `result`, its error printed.
fn finish(result: Result<ExitCode>) -> ExitCode {
    result.unwrap_or_else(|e| {
        eprintln!("error: {e}");
        ExitCode::from(1)
    })
}
