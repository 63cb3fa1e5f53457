//! Initial guesses for the endpoint finder, as full coefficient arrays `[r, ψ, z]`.
//!
//! A guess is named by text ([`Named`]: `twist:1.5`, or a shape file); a job
//! takes a [`Guess`], in which a shape file has already been read (by the
//! caller, through `files::shapefile::resolve`): jobs read no file.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::scene::{ModelKind, Scene};
use std::path::PathBuf;

/// An initial shape.
#[derive(Clone, Debug, PartialEq)]
pub enum Guess {
    /// The reference cylinder `r = R0, ψ = 0, z = v` (with the boundary values at the ends).
    Cylinder,
    /// Each field linear between its boundary values: uniform compression or widening.
    Compressed,
    /// [`Guess::Compressed`] plus a twist of `ψ` of signed amplitude (radians): the end
    /// rotation `ψ(L0) − ψ(0)` where the top is free to rotate, the rotation at mid
    /// height where both ends are held. Positive is right-handed.
    Twist(f64),
    /// [`Guess::Compressed`] plus `amplitude · sin(πv/L0)` on `r`: positive bulges, negative necks.
    Bulge(f64),
    /// A shape saved by an earlier run of the same scene, read from its file.
    Shape(Box<SavedShape>),
}

/// A shape read back from a shape file: the file, the scene it was made
/// with, its full coefficient arrays `[r, ψ, z]` (or `[γ]`) and its energy.
#[derive(Clone, Debug, PartialEq)]
pub struct SavedShape {
    pub path: PathBuf,
    pub scene: Scene,
    pub coefficients: Vec<Vec<f64>>,
    pub energy: f64,
}

impl SavedShape {
    /// Refuses the shape for `scene` where its scene differs in geometry,
    /// moduli, spontaneous strains, boundary conditions or discretization, or
    /// its arrays do not have the scene's `n` entries (naming the file).
    pub fn check_for(&self, scene: &Scene) -> Result<()> {
        let diff = scene.differences(&self.scene);
        if !diff.is_empty() {
            return Err(Error::Mismatch {
                path: self.path.clone(),
                reason: format!(
                    "this shape belongs to another scene (`{}`): its {} differ from scene `{}`; relax it with its own scene, or start from a built-in guess",
                    self.scene.name,
                    diff.join(", "),
                    scene.name
                ),
            });
        }
        let n = scene.discretization.n;
        if self.coefficients.iter().any(|c| c.len() != n) {
            return Err(Error::Mismatch {
                path: self.path.clone(),
                reason: format!("the stored coefficient arrays do not have n = {n} entries"),
            });
        }
        Ok(())
    }
}

/// A guess as text names it: a built-in [`Guess`], or a shape file (`FILE.h5`)
/// that is read before a job sees it.
#[derive(Clone, Debug, PartialEq)]
pub enum Named {
    Guess(Guess),
    File(PathBuf),
}

impl std::str::FromStr for Named {
    type Err = Error;

    /// `cylinder`, `compressed`, `twist:A`, `bulge:A`, or a path to an `.h5` file.
    fn from_str(s: &str) -> Result<Self> {
        let bad = |reason: &str| Error::Guess {
            guess: s.to_string(),
            reason: reason.to_string(),
        };
        let amplitude = |a: &str| -> Result<f64> {
            a.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    bad("the amplitude must be a finite number, e.g. twist:1.5 or bulge:-0.2")
                })
        };
        let guess = match s.split_once(':') {
            _ if s == "cylinder" => Guess::Cylinder,
            _ if s == "compressed" => Guess::Compressed,
            Some(("twist", a)) => Guess::Twist(amplitude(a)?),
            Some(("bulge", a)) => Guess::Bulge(amplitude(a)?),
            _ if s.ends_with(".h5") => return Ok(Named::File(PathBuf::from(s))),
            _ => return Err(bad("expected cylinder, compressed, twist:AMPLITUDE, bulge:AMPLITUDE or a shape file FILE.h5")),
        };
        Ok(Named::Guess(guess))
    }
}

impl std::fmt::Display for Named {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            Named::Guess(g) => g.fmt(f),
            Named::File(p) => write!(f, "{}", p.display()),
        }
    }
}

impl Named {
    /// The built-in guess this names; a shape file is refused (it is read
    /// first, by `files::shapefile::resolve`).
    pub fn builtin(self) -> Result<Guess> {
        match self {
            Named::Guess(g) => Ok(g),
            Named::File(p) => Err(Error::Guess {
                guess: p.display().to_string(),
                reason:
                    "a shape file is read before a job starts from it: give a built-in guess here"
                        .into(),
            }),
        }
    }
}

impl std::str::FromStr for Guess {
    type Err = Error;

    /// A built-in guess (as for [`Named`]); a shape file is refused
    /// ([`Named::builtin`]).
    fn from_str(s: &str) -> Result<Self> {
        s.parse::<Named>()?.builtin()
    }
}

impl std::fmt::Display for Guess {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            Guess::Cylinder => f.write_str("cylinder"),
            Guess::Compressed => f.write_str("compressed"),
            Guess::Twist(a) => write!(f, "twist:{a}"),
            Guess::Bulge(a) => write!(f, "bulge:{a}"),
            Guess::Shape(saved) => write!(f, "{}", saved.path.display()),
        }
    }
}

/// The band's endpoints the scene names, `neb.from` and `neb.to`; a missing one
/// is refused by its key.
pub fn band_ends(scene: &Scene) -> Result<(Named, Named)> {
    Ok((
        band_end(scene, "from")?.parse()?,
        band_end(scene, "to")?.parse()?,
    ))
}

/// The text of the scene's `neb.from` (`end` = "from") or `neb.to`, refused
/// by its key where the scene does not name it.
pub fn band_end<'a>(scene: &'a Scene, end: &str) -> Result<&'a str> {
    let value = if end == "from" {
        &scene.neb.from
    } else {
        &scene.neb.to
    };
    value.as_deref().ok_or_else(|| Error::Scene {
        file: scene.name.clone(),
        key: format!("neb.{end}"),
        reason: "missing: name both endpoints (guesses as for relax), or give --from/--to".into(),
    })
}

/// The guess a study of one shape starts from: `neb.from`, or `compressed` where
/// the scene names none.
pub fn study_start(scene: &Scene) -> Result<Named> {
    scene.neb.from.as_deref().unwrap_or("compressed").parse()
}

/// The end values `(base, top)` of field `f` of the linear "compressed" shape: the
/// boundary values where fixed; where one end is free, `r` takes `R0`, `ψ` and `γ`
/// the other end's value (or 0), and `z` the other end's value `± L0`.
fn linear_ends(scene: &Scene, f: usize) -> (f64, f64) {
    let (b, t) = (scene.boundary.base[f], scene.boundary.top[f]);
    let other = |x: Option<f64>, shift: f64| x.map(|v| v + shift);
    match (scene.model, f) {
        (ModelKind::Full, 0) => (b.unwrap_or(scene.r0), t.unwrap_or(scene.r0)),
        (ModelKind::Full, 2) => (
            b.or(other(t, -scene.l0)).unwrap_or(0.0),
            t.or(other(b, scene.l0)).unwrap_or(scene.l0),
        ),
        _ => (b.or(t).unwrap_or(0.0), t.or(b).unwrap_or(0.0)),
    }
}

/// A mode that vanishes where field `f` is fixed: `t = v/L0` where only the base is
/// fixed, `1 − t` where only the top is, `4t(1 − t)` where both are, 1 where neither;
/// for the reduced model's held end rotation (preset c) `sin(2πt)`, antisymmetric
/// about the middle (an S-shaped shear, `ψ(L0) = 0`).
fn free_mode(scene: &Scene, f: usize, t: f64) -> f64 {
    if scene.boundary.rotation_held {
        return (2.0 * std::f64::consts::PI * t).sin();
    }
    match (
        scene.boundary.base[f].is_some(),
        scene.boundary.top[f].is_some(),
    ) {
        (true, false) => t,
        (false, true) => 1.0 - t,
        (true, true) => 4.0 * t * (1.0 - t),
        (false, false) => 1.0,
    }
}

/// The full coefficient arrays (`[r, ψ, z]` or `[γ]`) of `guess` for `model`.
///
/// For the reduced model: `cylinder` is `γ = 0`; `compressed` interpolates (at the
/// Greville abscissae) the `γ` whose `γ²` is linear between the end values (the
/// cone of thesis Fig. 4.3) where both ends
/// have the same sign, `γ` linearly otherwise; `twist:A` adds `A` times a mode that
/// vanishes at fixed ends to `γ` (a uniform shear where the ends are free, an S
/// where the end rotation is held);
/// `bulge:A` adds `A sin(πv/L0)` to `γ`.
pub fn coefficients(scene: &Scene, model: &Model, guess: &Guess) -> Result<Vec<Vec<f64>>> {
    let grev = model.basis().knots.greville();
    let l0 = scene.l0;
    let fields = scene.field_names().len();
    let line = |f: usize| {
        let (a, b) = linear_ends(scene, f);
        grev.iter()
            .map(|v| a + (b - a) * v / l0)
            .collect::<Vec<f64>>()
    };
    let mut c: Vec<Vec<f64>> = (0..fields).map(line).collect();
    // The field a twist acts on, and the field a bulge acts on.
    let (twisted, bulged) = match scene.model {
        ModelKind::Full => (1, 0),
        ModelKind::Reduced => (0, 0),
    };
    match guess {
        Guess::Cylinder if scene.model == ModelKind::Full => {
            c[0] = vec![scene.r0; grev.len()];
            c[1] = vec![0.0; grev.len()];
            c[2] = grev.clone();
        }
        Guess::Cylinder => c[0] = vec![0.0; grev.len()],
        Guess::Compressed => {
            let (a, b) = linear_ends(scene, 0);
            if scene.model == ModelKind::Reduced && a * b >= 0.0 {
                let sign = if a + b < 0.0 { -1.0 } else { 1.0 };
                c[0] = model
                    .basis()
                    .knots
                    .interpolate(|v| sign * (a * a + (b * b - a * a) * v / l0).sqrt());
            }
        }
        Guess::Twist(a) => {
            for (ci, v) in c[twisted].iter_mut().zip(&grev) {
                *ci += a * free_mode(scene, twisted, v / l0);
            }
        }
        Guess::Bulge(a) => {
            for (ci, v) in c[bulged].iter_mut().zip(&grev) {
                *ci += a * (std::f64::consts::PI * v / l0).sin();
                if scene.model == ModelKind::Full && *ci <= 0.0 {
                    return Err(Error::Guess {
                        guess: guess.to_string(),
                        reason: format!(
                            "the radius would be {ci:.3} ≤ 0 at v = {v:.3}: use a smaller neck"
                        ),
                    });
                }
            }
        }
        Guess::Shape(saved) => {
            saved.check_for(scene)?;
            c = saved.coefficients.clone();
        }
    }
    Ok(c)
}

/// The free coefficients of `guess`, refused (naming the reason) if the shape does
/// not exist: singular strains, or for the reduced model `R0|γγ'| ≥ 1`.
pub fn start(scene: &Scene, model: &Model, guess: &Guess) -> Result<Vec<f64>> {
    let x = model.dofs().free_of(&coefficients(scene, model, guess)?);
    model.check_admissible(&x).map_err(|e| Error::Guess {
        guess: guess.to_string(),
        reason: e.to_string(),
    })?;
    Ok(x)
}
