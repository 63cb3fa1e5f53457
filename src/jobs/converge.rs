//! Error against run time: refine one knob of a scene at a time (coefficients `n`,
//! degree `p`, Gauss points `q`, images `N`, force tolerance) and record what each
//! level costs and how far its quantity of interest is from a reference.

use crate::error::{Error, Result};
use crate::jobs::guess::{self, Guess, Named};
use crate::jobs::transition;
use crate::model::Model;
use crate::numerics::landscape::energy_noise;
use crate::numerics::Silent;
use crate::scene::Scene;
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
/// `neb` runs the band between the two.
#[derive(Clone, Debug)]
pub enum Starts {
    Relax(Guess),
    Neb(Guess, Guess),
}

impl Starts {
    /// What the study measures.
    pub fn job(&self) -> Job {
        match self {
            Starts::Relax(_) => Job::Relax,
            Starts::Neb(..) => Job::Neb,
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
    /// Observed order in `h ∝ 1/(n − p)` from the three finest levels whose two
    /// differences exceed [`FLOOR`] times their rounding noise (knob `n` only).
    pub observed_order: Option<f64>,
}

/// The levels of `knob` for `scene` (the scene's own value is among them).
pub fn levels(scene: &Scene, job: Job, knob: &str) -> Result<Vec<f64>> {
    let d = &scene.discretization;
    if d.interior.is_some() && (knob == "n" || knob == "p") {
        return Err(Error::Refused(format!(
            "converge: knob `{knob}` sets n on uniform or graded knots, but this scene gives explicit knots (discretization.knots): refine it with `relax --adapt`, or drop the knots"
        )));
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
                "converge: no knob `{k}` for this job (knobs: n, p, q, tol, and images for neb)"
            )))
        }
    })
}

/// `scene` with `knob` set to `value`.
fn with(scene: &Scene, job: Job, knob: &str, value: f64) -> Scene {
    let mut s = scene.clone();
    match knob {
        "n" => s.discretization.n = value as usize,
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

/// Runs one level: its quantity, time, iterations and evaluations.
fn run_level(scene: &Scene, starts: &Starts) -> Result<StudyLevel> {
    let model = Model::new(scene);
    let t0 = Instant::now();
    let (quantity, noise, iterations, evaluations) = match starts {
        Starts::Relax(start) => {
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
            (r.energy, noise, r.iterations, r.evaluations)
        }
        Starts::Neb(from, to) => {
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
            (
                t.saddle.energy - t.band.energies[0],
                noise,
                t.band.iterations as u64,
                t.band.iterations as u64 * images,
            )
        }
    };
    Ok(StudyLevel {
        value: 0.0,
        seconds: t0.elapsed().as_secs_f64(),
        iterations,
        evaluations,
        quantity,
        noise,
        error: 0.0,
    })
}

/// Refines `knob` of `scene` through its levels, each started from `starts`.
pub fn study(scene: &Scene, starts: &Starts, knob: &'static str) -> Result<Study> {
    let job = starts.job();
    let mut levels = vec![];
    for value in self::levels(scene, job, knob)? {
        let mut l = run_level(&with(scene, job, knob, value), starts)?;
        l.value = value;
        levels.push(l);
    }
    let q: Vec<f64> = levels.iter().map(|l| l.quantity).collect();
    // Levels beyond the last whose difference from its predecessor is resolved
    // are at the rounding floor: Richardson uses the finest three before them.
    let resolved =
        |k: usize| (q[k - 1] - q[k]).abs() > FLOOR * (levels[k - 1].noise + levels[k].noise);
    let mut m = q.len();
    if knob == "n" {
        while m >= 3 && !(resolved(m - 1) && resolved(m - 2)) {
            m -= 1;
        }
    }
    let (mut reference, mut reference_kind, mut observed_order) =
        (q[q.len() - 1], "finest level", None);
    if knob == "n" && m >= 3 {
        let p = scene.discretization.p as f64;
        let h = |n: f64| 1.0 / (n - p);
        let (h1, h2, h3) = (
            h(levels[m - 3].value),
            h(levels[m - 2].value),
            h(levels[m - 1].value),
        );
        let (d1, d2) = (q[m - 3] - q[m - 2], q[m - 2] - q[m - 1]);
        if d1 * d2 > 0.0 && (h1 / h2 - h2 / h3).abs() < 1e-9 {
            let order = (d1 / d2).ln() / (h1 / h2).ln();
            observed_order = Some(order);
            if order > 0.5 {
                reference = q[m - 1] - d2 / ((h2 / h3).powf(order) - 1.0);
                reference_kind = "richardson";
            }
        } else if d1 * d2 > 0.0 {
            observed_order = Some((d1 / d2).ln() / (h1 / h2).ln());
        }
    }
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
pub const KNOBS: [&str; 5] = ["n", "p", "q", "tol", "images"];

/// The knob named `name`, or an error listing the known ones.
pub fn knob(name: &str) -> Result<&'static str> {
    KNOBS.iter().copied().find(|k| *k == name).ok_or_else(|| {
        Error::Argument(format!(
            "--knobs: unknown knob `{name}` (known: {})",
            KNOBS.join(", ")
        ))
    })
}

/// One study per knob of `knobs`, in order; the `p` study's reference is the
/// continuum limit of an `n` study (the one in `knobs`, else one made for it).
/// `started(label)` is called as each study begins and its value dropped when it
/// ends (a progress display).
pub fn studies<G>(
    scene: &Scene,
    starts: &Starts,
    knobs: &[&'static str],
    mut started: impl FnMut(&str) -> G,
) -> Result<Vec<Study>> {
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

/// The studies as a markdown table.
pub fn markdown(studies: &[Study]) -> String {
    let mut s = String::from("| knob | value | time [s] | iterations | evaluations | quantity | error | rounding noise | reference |\n|---|---|---|---|---|---|---|---|---|\n");
    for st in studies {
        for l in &st.levels {
            let value = if st.knob == "tol" {
                format!("{:.0e}", l.value)
            } else {
                format!("{}", l.value)
            };
            let floor = if l.at_floor() { " (at the floor)" } else { "" };
            s += &format!(
                "| {} | {value} | {:.3} | {} | {} | {:.12} | {:.3e}{floor} | {:.1e} | {} |\n",
                st.knob,
                l.seconds,
                l.iterations,
                l.evaluations,
                l.quantity,
                l.error,
                l.noise,
                st.reference_kind
            );
        }
    }
    for st in studies {
        if let Some(o) = st.observed_order {
            s += &format!("\nknob `{}`: observed order {o:.2} from its three finest levels above the rounding floor; reference {:.12} ({})\n", st.knob, st.reference, st.reference_kind);
        }
    }
    s
}

/// The studies as CSV (one row per level).
pub fn csv(studies: &[Study]) -> String {
    let mut s = String::from(
        "knob,value,seconds,iterations,evaluations,quantity,error,noise,at_floor,reference,reference_kind\n",
    );
    for st in studies {
        for l in &st.levels {
            s += &format!(
                "{},{},{},{},{},{:.17e},{:.17e},{:.3e},{},{:.17e},{}\n",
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
        }
    }
    s
}
