//! The check of an axisymmetric state against non-axisymmetric shapes
//! (MODEL.md §7, issue 37): the inertia and lowest eigenvalues of each Fourier
//! mode block `m = 1 ..= M` ([`crate::model::modes`]), the modes in parallel,
//! the eigenvectors of the unstable ones, and the verdict that `relax`, `neb`,
//! `continue` and `minima` report. The axisymmetric verdict (mode 0) is the
//! callers' own: it is the landscape's Hessian.

use crate::error::{Error, Result};
use crate::jobs::symmetry::Map;
use crate::model::modes::{ModeBlocks, ModeVector};
use crate::model::Model;
use crate::scene::Scene;
use rayon::prelude::*;

/// The lowest eigenvalues each mode reports, counted with multiplicity (for
/// `m ≥ 1` they come in equal pairs: two pairs).
pub const LOWEST: usize = 4;

/// The check of one mode `m`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeCheck {
    pub m: usize,
    /// Negative eigenvalues of the block on the free coefficients (each
    /// pair of `m ≥ 1` counted twice: the number of unstable directions).
    pub negative: usize,
    /// The lowest eigenvalues of `H v = λ M v` in the u-averaged L² metric
    /// (energy per length³), ascending, with multiplicity ([`LOWEST`] of them,
    /// fewer where the block is smaller; at least every negative one).
    pub lowest: Vec<f64>,
    /// The eigenpairs of the negative eigenvalues (none where the mode is
    /// stable), ascending, M-orthonormal: `δf = a_f cos(mu/R0) + b_f sin(mu/R0)`.
    pub unstable: Vec<ModeVector>,
}

/// The check of a state: one [`ModeCheck`] per mode, ascending in `m`.
#[derive(Clone, Debug, PartialEq)]
pub struct Stability {
    /// The highest mode checked, `M`.
    pub max_mode: usize,
    pub modes: Vec<ModeCheck>,
}

/// What the check says about the non-axisymmetric modes `1 ..= M`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    /// No mode `1 ..= modes` has a negative eigenvalue: with a stable
    /// (first-order saddle) mode 0, a minimum (first-order saddle) among all
    /// shapes up to mode `modes`.
    Stable { modes: usize },
    /// Mode `m` has the lowest negative eigenvalue `lambda`; `directions` is
    /// the number of non-axisymmetric unstable directions over every mode
    /// checked (a pair counted twice).
    Unstable {
        m: usize,
        lambda: f64,
        directions: usize,
    },
}

impl Stability {
    /// The verdict on the modes checked.
    pub fn verdict(&self) -> Verdict {
        let directions = self.modes.iter().map(|c| c.negative).sum();
        let lowest = self
            .modes
            .iter()
            .filter(|c| c.negative > 0)
            .filter_map(|c| c.lowest.first().map(|l| (c.m, *l)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match lowest {
            Some((m, lambda)) => Verdict::Unstable {
                m,
                lambda,
                directions,
            },
            None => Verdict::Stable {
                modes: self.max_mode,
            },
        }
    }

    /// The check of mode `m`, if it was checked.
    pub fn mode(&self, m: usize) -> Option<&ModeCheck> {
        self.modes.iter().find(|c| c.m == m)
    }
}

impl Verdict {
    /// Whether no mode checked is unstable.
    pub fn is_stable(&self) -> bool {
        matches!(self, Verdict::Stable { .. })
    }

    /// The verdict on a state that is a minimum among axisymmetric shapes.
    pub fn as_minimum(&self) -> String {
        match *self {
            Verdict::Stable { modes } => {
                format!("a minimum among all shapes up to mode {modes}")
            }
            Verdict::Unstable { m, lambda, .. } => format!(
                "unstable in mode {m} (lowest eigenvalue {lambda:.6e}): not a minimum in three dimensions"
            ),
        }
    }

    /// The verdict on a state that is a first-order saddle among
    /// axisymmetric shapes.
    pub fn as_saddle(&self) -> String {
        match *self {
            Verdict::Stable { modes } => {
                format!("a first-order saddle among all shapes up to mode {modes}")
            }
            Verdict::Unstable { m, lambda, directions } => format!(
                "{directions} non-axisymmetric unstable direction{} (the lowest in mode {m}, eigenvalue {lambda:.6e}): not a transition state in three dimensions",
                if directions == 1 { "" } else { "s" }
            ),
        }
    }
}

/// The check of the axisymmetric state `x` (free coefficients of `model`,
/// the model of `scene`) in the modes `1 ..= scene.stability.modes`
/// ([`check_modes`]).
pub fn check(scene: &Scene, model: &Model, x: &[f64]) -> Result<Stability> {
    check_modes(scene, model, x, scene.stability.modes)
}

/// The check of the axisymmetric state `x` in the modes `1 ..= max_mode`, in
/// parallel: each mode's block, its inertia, its [`LOWEST`] lowest
/// eigenvalues and the eigenvectors of its negative ones. Refused by name
/// for the reduced model and projected stretching, and where `x` does not
/// belong to the scene's model or is singular.
pub fn check_modes(scene: &Scene, model: &Model, x: &[f64], max_mode: usize) -> Result<Stability> {
    let name = |e: Error| match e {
        Error::Scene { key, reason, .. } => Error::Scene {
            file: scene.name.clone(),
            key,
            reason,
        },
        other => other,
    };
    let blocks = ModeBlocks::new(model, x).map_err(name)?;
    let modes = (1..=max_mode)
        .into_par_iter()
        .map(|m| check_mode(&blocks, m))
        .collect::<Result<Vec<_>>>()?;
    Ok(Stability { max_mode, modes })
}

/// The check of mode `m` of `blocks`.
pub fn check_mode(blocks: &ModeBlocks, m: usize) -> Result<ModeCheck> {
    let fail = || {
        Error::Solver(format!(
            "the block of mode {m} has non-finite entries: its spectrum cannot be sliced"
        ))
    };
    let block = blocks.block(m);
    let negative = block.negative().ok_or_else(fail)?;
    let modes = block.lowest(LOWEST.max(negative)).ok_or_else(fail)?;
    let lowest = modes.iter().map(|mode| mode.lambda).collect();
    let unstable = modes
        .iter()
        .take(negative)
        .map(|mode| block.vector(mode))
        .collect();
    Ok(ModeCheck {
        m,
        negative,
        lowest,
        unstable,
    })
}

/// The checks of a path's states: `(state, check, is the saddle)`.
pub type StateChecks = Vec<(&'static str, Stability, bool)>;

/// The checks of a band's two ends as minima, each with the state it
/// checked: made while the band runs ([`check_ends`]) and taken by
/// [`check_path`] where the path's ends are those states.
#[derive(Clone, Debug)]
pub struct EndChecks {
    pub start: (Vec<f64>, Stability),
    pub end: (Vec<f64>, Stability),
}

/// The checks of the states `start` and `end` where the scene asks for them
/// (`stability.modes > 0`). Where `end` is the mirror image of `start`
/// ([`is_mirror_image`]) and the start is stable, the end's check is the
/// start's: the mirror (`ψ → −ψ`, `u → −u`) maps each mode block of one to
/// that of the other by an orthogonal change of unknowns, so their spectra
/// are the same (they have no unstable vectors to map).
pub fn check_ends(
    scene: &Scene,
    model: &Model,
    start: &[f64],
    end: &[f64],
) -> Option<Result<EndChecks>> {
    (scene.stability.modes > 0).then(|| ends_checked(scene, model, start, end))
}

/// [`check_ends`] on a scene that asks for the check.
fn ends_checked(scene: &Scene, model: &Model, start: &[f64], end: &[f64]) -> Result<EndChecks> {
    let twins = is_mirror_image(model, start, end);
    let (first, last) = rayon::join(
        || check(scene, model, start),
        || (!twins).then(|| check(scene, model, end)),
    );
    let first = first?;
    let last = match last {
        Some(last) => last?,
        None if first.verdict().is_stable() => first.clone(),
        None => check(scene, model, end)?,
    };
    Ok(EndChecks {
        start: (start.to_vec(), first),
        end: (end.to_vec(), last),
    })
}

/// The checks of a path's two ends (as minima, [`check_ends`]) and of its
/// highest saddle (as a first-order saddle) where the scene asks for them
/// (`stability.modes > 0`): `(state, check, is the saddle)` in the order
/// start, end, saddle. The ends' checks are `ends` where those are of the
/// path's end states, else made here beside the saddle's.
pub fn check_path(
    scene: &Scene,
    model: &Model,
    chain: &crate::jobs::chain::Chain,
    ends: Option<EndChecks>,
) -> Option<Result<StateChecks>> {
    if scene.stability.modes == 0 {
        return None;
    }
    let band = &chain.whole.band;
    let (start, end) = (&band.images[0], &band.images[band.images.len() - 1]);
    let saddle = &band.images[chain.whole.saddle.image];
    let ends = ends.filter(|e| e.start.0 == *start && e.end.0 == *end);
    let (ends, top) = match ends {
        Some(e) => (Ok(e), check(scene, model, saddle)),
        None => rayon::join(
            || ends_checked(scene, model, start, end),
            || check(scene, model, saddle),
        ),
    };
    Some(ends.and_then(|e| {
        Ok(vec![
            ("start", e.start.1, false),
            ("end", e.end.1, false),
            ("saddle", top?, true),
        ])
    }))
}

/// Whether the state `b` is the mirror image of `a` (`ψ → −ψ`) to `1e-12`
/// of each coefficient's size, the mirror a symmetry of `model` there
/// ([`Map::is_symmetry`]).
pub fn is_mirror_image(model: &Model, a: &[f64], b: &[f64]) -> bool {
    let image = Map::Mirror.apply(model, a);
    image
        .iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= 1e-12 * (1.0 + x.abs()))
        && Map::Mirror.is_symmetry(model, &[a.to_vec()])
}
