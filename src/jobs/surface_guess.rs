//! The guesses of a 2-D relaxation (a scene with `discretization.n_u`,
//! [`crate::jobs::surface`]): axisymmetric guesses and saved shapes embedded,
//! `mode:M:A[:BASE]`, and saved 2-D shapes. As for [`crate::jobs::guess`],
//! a guess names its shape files ([`NamedSurface`]) and the caller reads
//! them (`files::surfaceshape::resolve`) before the job starts
//! ([`SurfaceGuess`]): jobs read no file.

use crate::error::{Error, Result};
use crate::jobs::guess::{Guess, Named};
use crate::model::surface::SurfaceModel;
use crate::numerics::Silent;
use crate::scene::Scene;
use std::path::PathBuf;

/// The start of a 2-D relaxation, its shape files read.
#[derive(Clone, Debug, PartialEq)]
pub enum SurfaceGuess {
    /// An axisymmetric guess (built in, or a saved axisymmetric shape of the
    /// same scene without `n_u`), embedded `u`-constant.
    Axisymmetric(Guess),
    /// `mode:M:A[:BASE]`: the axisymmetric state `BASE` (default
    /// `compressed`; any axisymmetric guess or saved shape) relaxed in the
    /// axisymmetric model, embedded, plus `A` times its lowest mode-`M`
    /// eigenvector of the stability check (M-orthonormal in the u-averaged
    /// L² metric: `A` is the perturbation's RMS size, length^{3/2}).
    Mode {
        m: usize,
        amplitude: f64,
        base: Guess,
    },
    /// A 2-D shape saved by `relax` on the same scene: its file and its full
    /// 2-D coefficient arrays `[r, ψ, z]` (each `n_v n_u`, index `jv n_u + iu`).
    Saved {
        path: PathBuf,
        coefficients: [Vec<f64>; 3],
    },
}

/// A 2-D guess as text names it: its shape files not yet read.
#[derive(Clone, Debug, PartialEq)]
pub enum NamedSurface {
    /// A built-in axisymmetric guess.
    Axisymmetric(Guess),
    /// `mode:M:A[:BASE]`, `BASE` built in or a saved axisymmetric shape.
    Mode {
        m: usize,
        amplitude: f64,
        base: Named,
    },
    /// A shape file (2-D or axisymmetric: decided when it is read).
    File(PathBuf),
}

impl std::str::FromStr for NamedSurface {
    type Err = Error;

    /// `mode:M:A`, `mode:M:A:BASE`, a file `FILE.h5`, or an axisymmetric guess.
    fn from_str(s: &str) -> Result<Self> {
        let bad = |reason: String| Error::Guess {
            guess: s.to_string(),
            reason,
        };
        if let Some(rest) = s.strip_prefix("mode:") {
            let mut parts = rest.splitn(3, ':');
            let m = parts.next().unwrap_or("");
            let a = parts.next().unwrap_or("");
            let base = parts.next().unwrap_or("compressed");
            let m: usize = m.parse().ok().filter(|m| *m >= 1).ok_or_else(|| {
                bad(format!(
                    "the mode M of mode:M:A must be an integer ≥ 1 (got `{m}`), e.g. mode:1:0.05"
                ))
            })?;
            let amplitude: f64 = a
                .parse()
                .ok()
                .filter(|a: &f64| a.is_finite())
                .ok_or_else(|| bad(format!("the amplitude A of mode:M:A must be a finite number (got `{a}`), e.g. mode:1:0.05")))?;
            let base: Named = base
                .parse()
                .map_err(|e| bad(format!("its axisymmetric state: {e}")))?;
            return Ok(NamedSurface::Mode { m, amplitude, base });
        }
        match s.parse::<Named>() {
            Ok(Named::File(p)) => Ok(NamedSurface::File(p)),
            Ok(Named::Guess(g)) => Ok(NamedSurface::Axisymmetric(g)),
            Err(_) => Err(bad(
                "expected cylinder, compressed, twist:A, bulge:A, mode:M:A (or mode:M:A:BASE with an axisymmetric BASE) or a shape file FILE.h5".into(),
            )),
        }
    }
}

impl std::fmt::Display for NamedSurface {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            NamedSurface::Axisymmetric(g) => write!(f, "{g}"),
            NamedSurface::Mode { m, amplitude, base } => write!(f, "mode:{m}:{amplitude}:{base}"),
            NamedSurface::File(p) => write!(f, "{}", p.display()),
        }
    }
}

impl std::fmt::Display for SurfaceGuess {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            SurfaceGuess::Axisymmetric(g) => write!(f, "{g}"),
            SurfaceGuess::Mode { m, amplitude, base } => write!(f, "mode:{m}:{amplitude}:{base}"),
            SurfaceGuess::Saved { path, .. } => write!(f, "{}", path.display()),
        }
    }
}

/// The axisymmetric scene of a 2-D scene: without `n_u` and without the
/// actuation around the cell (whose mean over `u` is zero, so that its
/// model is the surface model's [`SurfaceModel::axisymmetric`]).
pub fn axisymmetric_scene(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.discretization.around = None;
    s.actuation.clear();
    s.stability.modes = 0;
    s.accuracy.auto_adapt = false;
    s
}

/// The free coefficients of the axisymmetric state `guess` of `scene`'s
/// axisymmetric model: a built-in guess as it is, a saved axisymmetric
/// shape of the same scene (without `n_u`); `relaxed`: relaxed as by
/// `relax` on the axisymmetric scene (the base of a mode).
fn axisymmetric_state(scene: &Scene, guess: &Guess, relaxed: bool) -> Result<Vec<f64>> {
    let axis = axisymmetric_scene(scene);
    if let Guess::Shape(saved) = guess {
        saved.check_for(&axis).map_err(|e| Error::Guess {
            guess: guess.to_string(),
            reason: format!("{e} (an axisymmetric shape must come from this scene without discretization.n_u and [[spontaneous.around]])"),
        })?;
    }
    if !relaxed {
        let model = crate::model::Model::new(&axis);
        return crate::jobs::guess::start(&axis, &model, guess);
    }
    let r = crate::jobs::relax::run(axis, guess, None, false, || None::<Silent>, &mut |_| {})?;
    r.relaxation.require_minimum(|why| {
        format!("guess mode:…:{guess}: its axisymmetric state is no minimum ({why})")
    })?;
    Ok(r.relaxation.x)
}

/// The free coefficients of `guess` for `surface` (the model of `scene`),
/// refused by name where the shape does not exist or belongs elsewhere.
pub fn start(scene: &Scene, surface: &SurfaceModel, guess: &SurfaceGuess) -> Result<Vec<f64>> {
    let named = |e: Error| match e {
        Error::Guess { .. } => e,
        other => Error::Guess {
            guess: guess.to_string(),
            reason: other.to_string(),
        },
    };
    let y = match guess {
        SurfaceGuess::Axisymmetric(g) => surface
            .embed(&axisymmetric_state(scene, g, false)?)
            .map_err(named)?,
        SurfaceGuess::Mode { m, amplitude, base } => {
            let n_u = surface.n_u();
            if 2 * m > n_u {
                return Err(Error::Guess {
                    guess: guess.to_string(),
                    reason: format!("mode {m} is beyond what n_u = {n_u} coefficients around the cell hold (m ≤ n_u/2 = {})", n_u / 2),
                });
            }
            let x = axisymmetric_state(scene, base, true)?;
            surface.mode_guess(&x, *m, *amplitude).map_err(named)?
        }
        SurfaceGuess::Saved { coefficients, .. } => surface.free_of(coefficients),
    };
    surface.check_admissible(&y).map_err(named)?;
    Ok(y)
}
