//! Error against run time: refine one knob of a scene at a time (coefficients `n`,
//! on a 2-D scene also `n_u` around the cell, degree `p`, Gauss points `q`,
//! images `N`, force tolerance) and record what each level costs and how far its
//! quantity of interest is from a reference. On a scene with
//! `discretization.n_u` every level runs the 2-D job ([`crate::jobs::surface`],
//! [`crate::jobs::surface_band`]) and records its finer rule's check.

use crate::error::{Error, Result};
use crate::jobs::guess::{self, Guess, Named};
use crate::jobs::surface::{NamedSurface, SurfaceGuess};
use crate::jobs::{surface, surface_band, transition};
use crate::model::surface::SurfaceModel;
use crate::model::Model;
use crate::numerics::landscape::energy_noise;
use crate::numerics::Silent;
use crate::scene::Scene;
use crate::scene::{Around, Discretization};
use std::time::Instant;

/// What a study measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Job {
    /// The minimum energy from the scene's first endpoint guess.
    Relax,
    /// The barrier `E_saddle − E_start` of the scene's band.
    Neb,
}

/// What every level of a study starts from, its guesses made before the
/// study (a saved shape read by the caller): `relax` relaxes the one guess,
/// `neb` runs the band between the two; on a scene with `discretization.n_u`
/// the 2-D guesses of [`crate::jobs::surface_guess`] ([`surface_starts`]).
#[derive(Clone, Debug)]
pub enum Starts {
    Relax(Guess),
    Neb(Guess, Guess),
    /// The 2-D relaxation from this guess ([`surface::relax`]).
    SurfaceRelax(SurfaceGuess),
    /// The 2-D band between these guesses ([`surface_band`]).
    SurfaceNeb(SurfaceGuess, SurfaceGuess),
}

impl Starts {
    /// What the study measures.
    pub fn job(&self) -> Job {
        match self {
            Starts::Relax(_) | Starts::SurfaceRelax(_) => Job::Relax,
            Starts::Neb(..) | Starts::SurfaceNeb(..) => Job::Neb,
        }
    }

    /// The saved 2-D shape among the starts, if any: its coefficients fit
    /// its own `n` and `n_u` only.
    fn saved_surface(&self) -> Option<&SurfaceGuess> {
        let saved = |g: &&SurfaceGuess| matches!(g, SurfaceGuess::Saved { .. });
        match self {
            Starts::SurfaceRelax(g) => Some(g).filter(saved),
            Starts::SurfaceNeb(a, b) => Some(a).filter(saved).or(Some(b).filter(saved)),
            _ => None,
        }
    }
}

/// The starts `scene` names for `job`: `relax` from `neb.from` (or
/// `compressed`, [`guess::study_start`]), `neb` between `neb.from` and `neb.to`
/// ([`guess::band_ends`]), each named guess made a [`Guess`] by `resolve` (the
/// caller's, which reads a shape file).
pub fn starts(scene: &Scene, job: Job, resolve: impl Fn(Named) -> Result<Guess>) -> Result<Starts> {
    Ok(match job {
        Job::Relax => Starts::Relax(resolve(guess::study_start(scene)?)?),
        Job::Neb => {
            let (from, to) = guess::band_ends(scene)?;
            Starts::Neb(resolve(from)?, resolve(to)?)
        }
    })
}

/// The starts a 2-D `scene` (one with `discretization.n_u`) names for `job`,
/// as [`starts`] does (`relax` from `neb.from` or `compressed`, the guesses of
/// the 2-D `relax`; `neb` between `neb.from` and `neb.to`), each named guess
/// made a [`SurfaceGuess`] by `resolve` (the caller's, which reads a shape
/// file: `files::surfaceshape::resolve`).
pub fn surface_starts(
    scene: &Scene,
    job: Job,
    resolve: impl Fn(NamedSurface) -> Result<SurfaceGuess>,
) -> Result<Starts> {
    let end = |end: &str| -> Result<SurfaceGuess> {
        resolve(guess::band_end(scene, end)?.parse::<NamedSurface>()?)
    };
    Ok(match job {
        Job::Relax => {
            let start = scene.neb.from.as_deref().unwrap_or("compressed");
            Starts::SurfaceRelax(resolve(start.parse()?)?)
        }
        Job::Neb => Starts::SurfaceNeb(end("from")?, end("to")?),
    })
}

/// One level of one knob.
#[derive(Clone, Debug)]
pub struct StudyLevel {
    pub value: f64,
    pub seconds: f64,
    pub iterations: u64,
    pub evaluations: u64,
    pub quantity: f64,
    /// The quantity's rounding noise ([`crate::numerics::landscape::energy_noise`]: at the
    /// minimum for `relax`, at the saddle plus at the start for `neb`), plus under
    /// a height constraint the energy the height's residual moves, `|μ (H − h)|`:
    /// the level below which no error of this level can be resolved.
    pub noise: f64,
    /// `|quantity − reference|`.
    pub error: f64,
    /// On a 2-D scene the finer rule's relative energy difference
    /// ([`crate::model::surface::RuleCheck::relative_difference`]: the
    /// minimum's for `relax`, the highest saddle's for `neb`); `None` on an
    /// axisymmetric scene, which has no such check.
    pub finer_rule: Option<f64>,
    /// On a 2-D scene the relative energy difference of the same state
    /// turned half a knot spacing about the axis
    /// ([`crate::model::surface::RuleCheck::turn_difference`]); `None` on an
    /// axisymmetric scene.
    pub turned: Option<f64>,
}

impl StudyLevel {
    /// Whether this level's error is at its rounding floor (`≤ FLOOR · noise`):
    /// rounding, not the discretization, sets it.
    pub fn at_floor(&self) -> bool {
        self.error <= FLOOR * self.noise
    }
}

/// How many times its rounding noise an error or a difference of levels must be
/// to count as resolved.
pub const FLOOR: f64 = 10.0;

/// The refinement of one knob.
#[derive(Clone, Debug)]
pub struct Study {
    pub knob: &'static str,
    pub levels: Vec<StudyLevel>,
    pub reference: f64,
    /// `"richardson"`, `"richardson in n"` (the `p` study, see [`refer_p_to_n`]) or
    /// `"finest level"`.
    pub reference_kind: &'static str,
    /// Observed order in `h ∝ 1/(n − p)` (knob `n`) or `h_u = 2πR0/n_u` (knob
    /// `n_u`, periodic knots) from the three finest levels whose two
    /// differences exceed [`FLOOR`] times their rounding noise (knobs `n` and
    /// `n_u` only).
    pub observed_order: Option<f64>,
}

/// The levels of `knob` for `scene` (the scene's own value is among them); on a
/// scene with `discretization.n_u` those of [`surface_levels`] for `n`, `n_u`
/// and `p`.
pub fn levels(scene: &Scene, job: Job, knob: &str) -> Result<Vec<f64>> {
    let d = &scene.discretization;
    if d.interior.is_some() && (knob == "n" || knob == "p") {
        return Err(Error::Refused(format!(
            "converge: knob `{knob}` sets n on uniform or graded knots, but this scene gives explicit knots (discretization.knots): refine it with `relax --adapt`, or drop the knots"
        )));
    }
    match (d.around, knob) {
        (Some(around), "n" | "n_u" | "p") => return surface_levels(d, around, job, knob),
        (None, "n_u") => {
            return Err(Error::Scene {
                file: scene.name.clone(),
                key: "discretization.n_u".into(),
                reason: "converge: knob `n_u` refines the coefficients around the cell of a shape without axial symmetry, but this scene is axisymmetric (no discretization.n_u): refine n, or give discretization.n_u".into(),
            })
        }
        _ => {}
    }
    Ok(match (knob, job) {
        // Spans (n − p) doubling, so that h = L0/(n − p) halves.
        ("n", Job::Relax) => [8, 16, 32, 64, 128, 256, 512, 1024]
            .iter()
            .map(|s| (s + d.p) as f64)
            .collect(),
        ("n", Job::Neb) => [6, 12, 24, 48].iter().map(|s| (s + d.p) as f64).collect(),
        ("p", _) => vec![3.0, 4.0, 5.0],
        ("q", _) => (d.p + 1..=d.p + 4).map(|q| q as f64).collect(),
        ("images", Job::Neb) => vec![5.0, 7.0, 11.0, 15.0, 21.0],
        ("tol", Job::Relax) => vec![1e-3, 1e-5, 1e-7, 1e-9, 1e-11],
        ("tol", Job::Neb) => vec![1e-2, 1e-3, 1e-4, 1e-5, 1e-6],
        (k, _) => {
            return Err(Error::Argument(format!(
                "converge: no knob `{k}` for this job (knobs: n, p, q, tol, images for neb, and n_u on a scene with discretization.n_u)"
            )))
        }
    })
}

/// The levels of the knobs `n`, `n_u` and `p` on a 2-D scene (discretization
/// `d`, `around` its `n_u`, `p_u`, `q_u`): fewer than the axisymmetric ones,
/// as a 2-D level costs what `n_u` axisymmetric ones do and more (the banded
/// Hessian's bandwidth grows with `n_u`; the bent scene of
/// `configs/surface/bent.toml`, relaxed on the shared 2-core AMD EPYC VM:
/// 0.1, 0.24, 1.1, 7.4 s at `n_u` = 8, 16, 32, 64 and `n` = 8, 26 s at
/// `n_u = 64` and `n = 16`, and 0.5 to 5 s at `n − p` = 8 … 64 spans and
/// `n_u = 16`; a band takes tens of relaxations' time per level).
///
/// - `n`: spans `n − p` doubling from 8 to 64 for `relax` (as the
///   axisymmetric study's first four), 6 to 24 for `neb`, at the scene's `n_u`.
/// - `n_u`: coefficients around the cell (periodic knots: as many spans,
///   `h_u = 2πR0/n_u`) doubling from 8 (or from the power of two above
///   `p_u + 1`, the fewest a periodic spline of degree `p_u` has) to eight
///   times that for `relax`, four times for `neb`, at the scene's `n`: the
///   coarsest levels are not yet in the asymptotic range (at `n = 8` the
///   order of `n_u` = 8, 16, 32 reads 5.6, of 16, 32, 64 reads 4.5 against the
///   4 of cubic splines), so that `relax` goes to 64.
/// - `p`: refused: its reference is the continuum limit of an `n` study
///   ([`refer_p_to_n`]), which on a 2-D scene would be the limit at the
///   scene's own `n_u` only.
pub fn surface_levels(
    d: &Discretization,
    around: Around,
    job: Job,
    knob: &str,
) -> Result<Vec<f64>> {
    let doubling = |from: usize, count: u32| (0..count).map(|k| (from << k) as f64).collect();
    Ok(match (knob, job) {
        ("n", Job::Relax) => [8, 16, 32, 64].iter().map(|s| (s + d.p) as f64).collect(),
        ("n", Job::Neb) => [6, 12, 24].iter().map(|s| (s + d.p) as f64).collect(),
        ("n_u", job) => {
            let from = 8.max((around.p + 1).next_power_of_two());
            doubling(from, if job == Job::Relax { 4 } else { 3 })
        }
        _ => {
            return Err(Error::Refused(format!(
                "converge: knob `{knob}` is not studied on shapes without axial symmetry (discretization.n_u): its reference is the Richardson limit in n, which on a 2-D scene is the limit at the scene's own n_u only; refine n and n_u instead"
            )))
        }
    })
}

/// `scene` with `knob` set to `value`.
fn with(scene: &Scene, job: Job, knob: &str, value: f64) -> Scene {
    let mut s = scene.clone();
    match knob {
        "n" => s.discretization.n = value as usize,
        "n_u" => {
            if let Some(a) = s.discretization.around.as_mut() {
                a.n = value as usize;
            }
        }
        "p" => {
            s.discretization.p = value as usize;
            s.discretization.q = value as usize + 1;
            s.discretization.n = s.discretization.n.max(value as usize + 1);
        }
        "q" => s.discretization.q = value as usize,
        "images" => s.neb.images = value as usize,
        _ => match job {
            Job::Relax => s.solver.gradient_tol = value,
            Job::Neb => s.neb.settings.force_tol = value,
        },
    }
    s
}

/// Runs one level (`label` names it in an error, e.g. `n_u = 32`): its
/// quantity, time, iterations and evaluations.
fn run_level(scene: &Scene, starts: &Starts, label: &str) -> Result<StudyLevel> {
    let t0 = Instant::now();
    let mut level = match starts {
        Starts::Relax(start) => relax_level(scene, start)?,
        Starts::Neb(from, to) => band_level(scene, from, to)?,
        Starts::SurfaceRelax(start) => surface_relax_level(scene, start, label)?,
        Starts::SurfaceNeb(from, to) => surface_band_level(scene, from, to, label)?,
    };
    level.seconds = t0.elapsed().as_secs_f64();
    Ok(level)
}

/// A level's measurements (its value, time and error set by the caller).
fn measured(quantity: f64, noise: f64, iterations: u64, evaluations: u64) -> StudyLevel {
    StudyLevel {
        value: 0.0,
        seconds: 0.0,
        iterations,
        evaluations,
        quantity,
        noise,
        error: 0.0,
        finer_rule: None,
        turned: None,
    }
}

/// The minimum energy of the axisymmetric `scene` from `start`.
fn relax_level(scene: &Scene, start: &Guess) -> Result<StudyLevel> {
    let model = Model::new(scene);
    let x0 = guess::start(scene, &model, start)?;
    // under a height constraint the minimum is reached at a height `h`
    // within the solver's tolerance of the target `H`, which moves the
    // energy by `μ (H − h)` to first order (`μ = −dΠ*/dH`, about
    // `μ · 1e-12 L0`): the level cannot resolve errors below that either
    let (r, height_noise) = if scene.boundary.height.is_some() {
        let c = crate::jobs::inextensible::relax(scene, &model, x0)?;
        (c.relaxation, (c.force * (c.target - c.height)).abs())
    } else {
        (
            crate::jobs::inextensible::relax_scene(scene, &model, x0)?,
            0.0,
        )
    };
    r.require_minimum(|why| {
        format!(
            "n = {}: the relaxation did not end at a minimum ({why})",
            scene.discretization.n
        )
    })?;
    let noise = energy_noise(model.landscape(), &r.x) + height_noise;
    Ok(measured(r.energy, noise, r.iterations, r.evaluations))
}

/// The barrier of the axisymmetric `scene`'s band from `from` to `to`.
fn band_level(scene: &Scene, from: &Guess, to: &Guess) -> Result<StudyLevel> {
    let model = Model::new(scene);
    let a = transition::endpoint(scene, &model, from, None::<Silent>)?;
    let b = transition::endpoint(scene, &model, to, None::<Silent>)?;
    let t = transition::run(scene, &model, &a, &b, None, &mut Silent)?;
    if !t.band.converged || !t.saddle.is_first_order() {
        return Err(Error::Solver(format!(
            "the band did not find a first-order saddle: {}",
            t.band.reason
        )));
    }
    let images = (t.band.images.len() - 2) as u64;
    let noise = energy_noise(model.landscape(), &t.band.images[t.saddle.image])
        + energy_noise(model.landscape(), &t.band.images[0]);
    Ok(measured(
        t.saddle.energy - t.band.energies[0],
        noise,
        t.band.iterations as u64,
        t.band.iterations as u64 * images,
    ))
}

/// The minimum energy of the 2-D `scene` from `start` ([`surface::relax`]),
/// refused, naming the level `label`, unless it is a certified 2-D minimum
/// ([`surface::SurfaceRelaxed::is_minimum`]: converged, no negative
/// eigenvalue by inertia, resolved on the finer rule).
fn surface_relax_level(scene: &Scene, start: &SurfaceGuess, label: &str) -> Result<StudyLevel> {
    let r = surface::relax(scene, start)?;
    if let Some(why) = r.not_minimum() {
        return Err(Error::Solver(format!(
            "{label}: the 2-D relaxation from `{start}` is not a certified minimum ({why})"
        )));
    }
    let rel = &r.relaxation;
    let noise = energy_noise(&r.surface, &rel.x);
    let mut level = measured(rel.energy, noise, rel.iterations, rel.evaluations);
    level.finer_rule = Some(r.rule.relative_difference);
    level.turned = Some(r.rule.turn_difference);
    Ok(level)
}

/// The barrier of the 2-D `scene`'s band from `from` to `to` (both ends
/// certified by [`surface_band::endpoints`], the chain of
/// [`surface_band::run`]), refused, naming the level `label`, unless every
/// band of the chain converged and its saddles are first order; evaluations
/// count the image gradients of all its bands' iterations.
fn surface_band_level(
    scene: &Scene,
    from: &SurfaceGuess,
    to: &SurfaceGuess,
    label: &str,
) -> Result<StudyLevel> {
    let surface = SurfaceModel::new(scene)?;
    let (a, b) = surface_band::endpoints(scene, from, to)?;
    let path = surface_band::run(
        scene,
        &surface,
        (&a, &b),
        surface_band::Start::Straight,
        &mut Silent,
    )?;
    let chain = &path.chain;
    if !chain.converged() || !chain.first_order() {
        return Err(Error::Solver(format!(
            "{label}: the 2-D band did not find first-order saddles (highest: {} negative eigenvalues of the 2-D Hessian): {}",
            chain.whole.saddle.negative, chain.whole.band.reason
        )));
    }
    let whole = &chain.whole;
    let noise = energy_noise(&surface, &whole.band.images[whole.saddle.image])
        + energy_noise(&surface, &whole.band.images[0]);
    let iterations = chain.iterations_in_all() as u64;
    let mut level = measured(
        whole.saddle.energy - whole.band.energies[0],
        noise,
        iterations,
        iterations * scene.neb.images as u64,
    );
    level.finer_rule = Some(path.saddle_rule().relative_difference);
    level.turned = Some(path.saddle_rule().turn_difference);
    Ok(level)
}

/// The mesh size of `knob`'s levels up to a constant, for the knobs whose
/// study has an observed order: `h ∝ 1/(n − p)` for `n` (clamped knots: `n − p`
/// spans), `h_u = 2πR0/n_u ∝ 1/n_u` for `n_u` (periodic knots: `n_u` spans).
fn spacing(scene: &Scene, knob: &str) -> Option<impl Fn(f64) -> f64> {
    let offset = match knob {
        "n" => scene.discretization.p as f64,
        "n_u" => 0.0,
        _ => return None,
    };
    Some(move |n: f64| 1.0 / (n - offset))
}

/// Refines `knob` of `scene` through its levels, each started from `starts`
/// (on a 2-D scene the 2-D job at each level: a saved 2-D start is refused
/// for the knobs `n` and `n_u`, whose levels it does not fit).
pub fn study(scene: &Scene, starts: &Starts, knob: &'static str) -> Result<Study> {
    let job = starts.job();
    let values = self::levels(scene, job, knob)?;
    if let (Some(saved), "n" | "n_u") = (starts.saved_surface(), knob) {
        return Err(Error::Refused(format!(
            "converge: knob `{knob}` changes the coefficients of the 2-D shape, and the saved shape `{saved}` fits its own discretization only: start from a built-in guess or mode:M:A (neb.from, neb.to)"
        )));
    }
    let mut levels = vec![];
    for value in values {
        let label = format!("{knob} = {value}");
        let mut l = run_level(&with(scene, job, knob, value), starts, &label)?;
        l.value = value;
        levels.push(l);
    }
    let (reference, reference_kind, observed_order) = match spacing(scene, knob) {
        Some(h) => richardson(&levels, h),
        None => (levels[levels.len() - 1].quantity, "finest level", None),
    };
    for l in &mut levels {
        l.error = (l.quantity - reference).abs();
    }
    Ok(Study {
        knob,
        levels,
        reference,
        reference_kind,
        observed_order,
    })
}

/// The reference, its kind and the observed order of `levels` with mesh sizes
/// `h(value)`: Richardson's extrapolation from the three finest levels whose
/// two differences are resolved (levels beyond the last whose difference from
/// its predecessor is resolved are at the rounding floor), where their sizes
/// are in a constant ratio and the order is above 0.5; else the finest level.
fn richardson(levels: &[StudyLevel], h: impl Fn(f64) -> f64) -> (f64, &'static str, Option<f64>) {
    let q: Vec<f64> = levels.iter().map(|l| l.quantity).collect();
    let resolved =
        |k: usize| (q[k - 1] - q[k]).abs() > FLOOR * (levels[k - 1].noise + levels[k].noise);
    let mut m = q.len();
    while m >= 3 && !(resolved(m - 1) && resolved(m - 2)) {
        m -= 1;
    }
    let finest = (q[q.len() - 1], "finest level", None);
    if m < 3 {
        return finest;
    }
    let (h1, h2, h3) = (
        h(levels[m - 3].value),
        h(levels[m - 2].value),
        h(levels[m - 1].value),
    );
    let (d1, d2) = (q[m - 3] - q[m - 2], q[m - 2] - q[m - 1]);
    if d1 * d2 <= 0.0 {
        return finest;
    }
    let order = (d1 / d2).ln() / (h1 / h2).ln();
    if (h1 / h2 - h2 / h3).abs() < 1e-9 && order > 0.5 {
        let reference = q[m - 1] - d2 / ((h2 / h3).powf(order) - 1.0);
        return (reference, "richardson", Some(order));
    }
    (finest.0, finest.1, Some(order))
}

/// Measures the `p` study against the continuum limit: the Richardson reference
/// of `n_study` (an `n` study of the same scene), where it has one. Its own finest
/// level is no reference for `p`: the error of `p = 5` would read 0 although its
/// discretization error is not.
pub fn refer_p_to_n(p_study: &mut Study, n_study: &Study) {
    if n_study.reference_kind != "richardson" {
        return;
    }
    p_study.reference = n_study.reference;
    p_study.reference_kind = "richardson in n";
    for l in &mut p_study.levels {
        l.error = (l.quantity - p_study.reference).abs();
    }
}

/// The knobs a study can refine.
pub const KNOBS: [&str; 6] = ["n", "n_u", "p", "q", "tol", "images"];

/// The knob named `name`, or an error listing the known ones.
pub fn knob(name: &str) -> Result<&'static str> {
    KNOBS.iter().copied().find(|k| *k == name).ok_or_else(|| {
        Error::Argument(format!(
            "--knobs: unknown knob `{name}` (known: {})",
            KNOBS.join(", ")
        ))
    })
}

/// One study per knob of `knobs`, in order (every knob's levels checked
/// first: a knob the scene does not take is refused before any study runs);
/// the `p` study's reference is the continuum limit of an `n` study (the one
/// in `knobs`, else one made for it).
/// `started(label)` is called as each study begins and its value dropped when it
/// ends (a progress display).
pub fn studies<G>(
    scene: &Scene,
    starts: &Starts,
    knobs: &[&'static str],
    mut started: impl FnMut(&str) -> G,
) -> Result<Vec<Study>> {
    for &knob in knobs {
        levels(scene, starts.job(), knob)?;
    }
    let mut studies = vec![];
    for &knob in knobs {
        let guard = started(knob);
        let st = study(scene, starts, knob);
        drop(guard);
        studies.push(st?);
    }
    if let Some(at) = studies.iter().position(|s| s.knob == "p") {
        let n_study = match studies.iter().find(|s| s.knob == "n") {
            Some(n) => n.clone(),
            None => {
                let _guard = started("n (reference for p)");
                study(scene, starts, "n")?
            }
        };
        refer_p_to_n(&mut studies[at], &n_study);
    }
    Ok(studies)
}

/// Whether the studies are of a 2-D scene: their levels carry the finer
/// rule's check (then every level does; no level does on an axisymmetric
/// scene, whose table and CSV have no such column).
pub fn has_finer_rule(studies: &[Study]) -> bool {
    studies
        .iter()
        .any(|st| st.levels.iter().any(|l| l.finer_rule.is_some()))
}

/// The studies as a markdown table; on a 2-D scene with the columns `finer
/// rule` and `turned`, each level's [`StudyLevel::finer_rule`] and
/// [`StudyLevel::turned`] (blank cells where a level has none).
pub fn markdown(studies: &[Study]) -> String {
    let rule = has_finer_rule(studies);
    let mut s = String::from("| knob | value | time [s] | iterations | evaluations | quantity | error | rounding noise | reference |");
    s += if rule {
        " finer rule | turned |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
    } else {
        "\n|---|---|---|---|---|---|---|---|---|\n"
    };
    for st in studies {
        for l in &st.levels {
            let value = if st.knob == "tol" {
                format!("{:.0e}", l.value)
            } else {
                format!("{}", l.value)
            };
            let floor = if l.at_floor() { " (at the floor)" } else { "" };
            s += &format!(
                "| {} | {value} | {:.3} | {} | {} | {:.12} | {:.3e}{floor} | {:.1e} | {} |",
                st.knob,
                l.seconds,
                l.iterations,
                l.evaluations,
                l.quantity,
                l.error,
                l.noise,
                st.reference_kind
            );
            if rule {
                for check in [l.finer_rule, l.turned] {
                    s += &check.map_or(String::new(), |d| format!(" {d:.1e}"));
                    s += " |";
                }
            }
            s += "\n";
        }
    }
    for st in studies {
        if let Some(o) = st.observed_order {
            s += &format!("\nknob `{}`: observed order {o:.2} from its three finest levels above the rounding floor; reference {:.12} ({})\n", st.knob, st.reference, st.reference_kind);
        }
    }
    s
}

/// The studies as CSV (one row per level); on a 2-D scene with the last
/// columns `finer_rule_relative_difference` and `turned_relative_difference`
/// ([`StudyLevel::finer_rule`], [`StudyLevel::turned`]; empty fields where a
/// level has none), which an axisymmetric scene's CSV does not have.
pub fn csv(studies: &[Study]) -> String {
    let rule = has_finer_rule(studies);
    let mut s = String::from(
        "knob,value,seconds,iterations,evaluations,quantity,error,noise,at_floor,reference,reference_kind",
    );
    s += if rule {
        ",finer_rule_relative_difference,turned_relative_difference\n"
    } else {
        "\n"
    };
    for st in studies {
        for l in &st.levels {
            s += &format!(
                "{},{},{},{},{},{:.17e},{:.17e},{:.3e},{},{:.17e},{}",
                st.knob,
                l.value,
                l.seconds,
                l.iterations,
                l.evaluations,
                l.quantity,
                l.error,
                l.noise,
                u8::from(l.at_floor()),
                st.reference,
                st.reference_kind
            );
            if rule {
                for check in [l.finer_rule, l.turned] {
                    s += &check.map_or(",".into(), |d| format!(",{d:.17e}"));
                }
            }
            s += "\n";
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(file: &str) -> Scene {
        Scene::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file)).unwrap()
    }

    /// A level of quantity `q` and rounding noise `noise` at `value`.
    fn level(value: f64, q: f64, noise: f64) -> StudyLevel {
        StudyLevel {
            value,
            ..measured(q, noise, 0, 0)
        }
    }

    #[test]
    fn a_2d_scene_has_fewer_levels_of_n_and_levels_of_n_u() {
        let bent = scene("configs/surface/bent.toml");
        let levels = |job, knob| levels(&bent, job, knob).unwrap();
        assert_eq!(levels(Job::Relax, "n_u"), [8.0, 16.0, 32.0, 64.0]);
        assert_eq!(levels(Job::Neb, "n_u"), [8.0, 16.0, 32.0]);
        assert_eq!(levels(Job::Relax, "n"), [11.0, 19.0, 35.0, 67.0]);
        assert_eq!(levels(Job::Neb, "n"), [9.0, 15.0, 27.0]);
        assert_eq!(levels(Job::Relax, "q"), [4.0, 5.0, 6.0, 7.0]);
        assert_eq!(levels(Job::Neb, "images").len(), 5);
        let e = super::levels(&bent, Job::Relax, "p")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("knob `p`") && e.contains("discretization.n_u"),
            "{e}"
        );
        // a degree p_u = 8 has 9 functions on a span: n_u from 16
        let mut d = bent.discretization.clone();
        let around = Around { n: 16, p: 8, q: 9 };
        d.around = Some(around);
        assert_eq!(
            surface_levels(&d, around, Job::Neb, "n_u").unwrap(),
            [16.0, 32.0, 64.0]
        );
        let s = with(&bent, Job::Relax, "n_u", 32.0);
        assert_eq!(s.discretization.around.unwrap().n, 32);
        assert_eq!(s.discretization.n, bent.discretization.n);
    }

    #[test]
    fn knob_n_u_is_refused_on_an_axisymmetric_scene_by_name() {
        let e = levels(&scene("configs/default.toml"), Job::Relax, "n_u")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("knob `n_u`") && e.contains("`discretization.n_u`"),
            "{e}"
        );
        assert_eq!(knob("n_u").unwrap(), "n_u");
    }

    /// Levels `E(h) = E0 + c h^4` with `h = 1/n_u` (and `1/(n − p)`): order 4
    /// and the limit `E0` back; a finest level at the rounding floor is left
    /// out of the extrapolation.
    #[test]
    fn richardson_in_h_u_recovers_order_and_limit() {
        let bent = scene("configs/surface/bent.toml");
        let e = |h: f64| 4.8 + 3.0 * h.powi(4);
        let levels: Vec<_> = [8.0, 16.0, 32.0]
            .map(|n_u: f64| level(n_u, e(1.0 / n_u), 1e-15))
            .to_vec();
        let (reference, kind, order) = richardson(&levels, spacing(&bent, "n_u").unwrap());
        assert_eq!(kind, "richardson");
        assert!((order.unwrap() - 4.0).abs() < 1e-6, "{order:?}");
        assert!((reference - 4.8).abs() < 1e-12, "{reference}");
        let mut floored = levels.clone();
        floored.push(level(64.0, levels[2].quantity + 1e-16, 1e-15));
        assert_eq!(
            richardson(&floored, spacing(&bent, "n_u").unwrap()),
            (reference, kind, order)
        );
        let p = bent.discretization.p as f64;
        let levels: Vec<_> = [11.0, 19.0, 35.0]
            .map(|n: f64| level(n, e(1.0 / (n - p)), 1e-15))
            .to_vec();
        let (_, kind, order) = richardson(&levels, spacing(&bent, "n").unwrap());
        assert_eq!(kind, "richardson");
        assert!((order.unwrap() - 4.0).abs() < 1e-6, "{order:?}");
        assert!(spacing(&bent, "q").is_none());
    }
}
