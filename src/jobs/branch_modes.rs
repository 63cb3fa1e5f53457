//! The non-axisymmetric modes along a branch of `continue`: every point's
//! check against the modes `1 ..= stability.modes` ([`crate::jobs::stability`]),
//! and the points where a mode changes its number of unstable directions —
//! bifurcations to non-axisymmetric shapes — located between the two points
//! that bracket the change by the Illinois regula falsi on the crossing
//! eigenvalue of that mode, each trial state the branch's critical point at
//! the trial parameter (Newton's method from the state interpolated between
//! the bracket's ends), until the bracket in the parameter is below
//! [`LOCATE_TOL`] of the range.

use crate::error::{Error, Result};
use crate::jobs::stability::{self, ModeCheck};
use crate::model::modes::{ModeBlocks, ModeVector};
use crate::model::Model;
use crate::numerics::continuation::Point;
use crate::numerics::deflation;
use crate::scene::Scene;
use rayon::prelude::*;

/// The scene and model of the family at a parameter value.
pub type SceneAt<'a> = dyn Fn(f64) -> Result<(Scene, Model)> + Sync + 'a;

/// The bracket, relative to the range `|to − from|`, at which a located mode
/// bifurcation stops.
pub const LOCATE_TOL: f64 = 1e-8;

/// Regula falsi steps at most.
const MAX_STEPS: usize = 100;

/// The modes at one point: per mode `1 ..= M` (index `m − 1`) its unstable
/// directions and its lowest eigenvalue.
#[derive(Clone, Debug, PartialEq)]
pub struct PointModes {
    pub negative: Vec<usize>,
    pub lowest: Vec<f64>,
}

/// A located change of a mode's unstable directions along a branch.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeBifurcation {
    /// The branch (index into the continuation's branches) and the point
    /// before the change.
    pub branch: usize,
    pub after: usize,
    /// The mode, and its unstable directions before and after.
    pub m: usize,
    pub before: usize,
    pub past: usize,
    /// The located parameter, the final bracket's width, the regula falsi
    /// steps; the energy and full coefficient arrays `[field][i]` of the
    /// critical point there.
    pub lambda: f64,
    pub bracket: f64,
    pub steps: usize,
    pub energy: f64,
    pub coefficients: Vec<Vec<f64>>,
    /// The mode's eigenpair whose eigenvalue crosses zero, there: the
    /// direction of the non-axisymmetric branch.
    pub vector: ModeVector,
}

/// The modes of every branch: per branch, per point.
#[derive(Clone, Debug, PartialEq)]
pub struct BranchModes {
    pub max_mode: usize,
    pub points: Vec<Vec<PointModes>>,
    pub bifurcations: Vec<ModeBifurcation>,
}

/// The modes `1 ..= max_mode` of every point of `branches` (each branch's
/// points, in order; `scene_at` gives the scene and model of the continued
/// key's value, `range` is `|to − from|`), and the mode bifurcations between
/// them.
pub fn check(
    branches: &[&[Point]],
    scene_at: &SceneAt,
    max_mode: usize,
    range: f64,
) -> Result<BranchModes> {
    let mut points = vec![];
    let mut bifurcations = vec![];
    for (k, b) in branches.iter().enumerate() {
        let checks: Vec<Vec<ModeCheck>> = b
            .par_iter()
            .map(|p| {
                let (scene, model) = scene_at(p.lambda)?;
                Ok(stability::check_modes(&scene, &model, &p.x, max_mode)?.modes)
            })
            .collect::<Result<_>>()?;
        for i in 0..checks.len().saturating_sub(1) {
            for (c, d) in checks[i].iter().zip(&checks[i + 1]) {
                if c.negative != d.negative {
                    bifurcations.push(locate(scene_at, (k, &b[i], &b[i + 1], i), (c, d), range)?);
                }
            }
        }
        points.push(
            checks
                .iter()
                .map(|modes| point_modes(modes))
                .collect::<Result<_>>()?,
        );
    }
    Ok(BranchModes {
        max_mode,
        points,
        bifurcations,
    })
}

/// A point's row: each mode's unstable directions and lowest eigenvalue.
fn point_modes(modes: &[ModeCheck]) -> Result<PointModes> {
    let lowest = modes
        .iter()
        .map(|c| {
            c.lowest
                .first()
                .copied()
                .ok_or_else(|| Error::Solver(format!("mode {} has no eigenvalue", c.m)))
        })
        .collect::<Result<_>>()?;
    Ok(PointModes {
        negative: modes.iter().map(|c| c.negative).collect(),
        lowest,
    })
}

/// The change of mode `before.m` between the points `p` (index `i`) and `q`
/// of branch `k`, located by regula falsi on the eigenvalue that crosses zero
/// (index `min(before.negative, after.negative)` of the mode's, with
/// multiplicity).
fn locate(
    scene_at: &SceneAt,
    (k, p, q, i): (usize, &Point, &Point, usize),
    (before, after): (&ModeCheck, &ModeCheck),
    range: f64,
) -> Result<ModeBifurcation> {
    let m = before.m;
    let crossing = before.negative.min(after.negative);
    let at = |lambda: f64| critical_at(scene_at, (p, q, i), (m, crossing), lambda);
    let (mut lo, mut hi) = (p.lambda, q.lambda);
    // the crossing eigenvalue at the bracket's ends (from the point's check
    // where it holds that many, else evaluated again)
    let end = |check: &ModeCheck, point: &Point| -> Result<f64> {
        match check.lowest.get(crossing) {
            Some(&value) => Ok(value),
            None => Ok(at(point.lambda)?.vector.lambda),
        }
    };
    let (mut f_lo, mut f_hi) = (end(before, p)?, end(after, q)?);
    let (mut side, mut steps) = (0i8, 0);
    let mut best = None;
    while (hi - lo).abs() > LOCATE_TOL * range && steps < MAX_STEPS {
        let mid = if f_hi != f_lo {
            lo - f_lo * (hi - lo) / (f_hi - f_lo)
        } else {
            0.5 * (lo + hi)
        };
        // keep inside the bracket, away from its ends
        let mid = mid.clamp(lo.min(hi), lo.max(hi));
        let state = at(mid)?;
        let f = state.vector.lambda;
        steps += 1;
        best = Some(state);
        if f == 0.0 {
            lo = mid;
            hi = mid;
            break;
        }
        if (f < 0.0) == (f_lo < 0.0) {
            (lo, f_lo) = (mid, f);
            if side == -1 {
                f_hi *= 0.5;
            }
            side = -1;
        } else {
            (hi, f_hi) = (mid, f);
            if side == 1 {
                f_lo *= 0.5;
            }
            side = 1;
        }
    }
    // a bracket already below the tolerance: the point before the change
    let last = match best {
        Some(state) => state,
        None => at(p.lambda)?,
    };
    Ok(ModeBifurcation {
        branch: k,
        after: i,
        m,
        before: before.negative,
        past: after.negative,
        lambda: last.lambda,
        bracket: (hi - lo).abs(),
        steps,
        energy: last.energy,
        coefficients: last.coefficients,
        vector: last.vector,
    })
}

/// The branch's critical point at one trial parameter of a location.
struct Trial {
    lambda: f64,
    energy: f64,
    coefficients: Vec<Vec<f64>>,
    /// Eigenpair number `crossing` of the mode's block there.
    vector: ModeVector,
}

/// The critical point at `lambda` (between the points `p` and `q`, index `i`
/// and `i + 1` of the branch): Newton's method from the state interpolated
/// between them, to the scene's gradient tolerance; and eigenpair number
/// `crossing` of mode `m`'s block there.
fn critical_at(
    scene_at: &SceneAt,
    (p, q, i): (&Point, &Point, usize),
    (m, crossing): (usize, usize),
    lambda: f64,
) -> Result<Trial> {
    let t = (lambda - p.lambda) / (q.lambda - p.lambda);
    let x0: Vec<f64> = p.x.iter().zip(&q.x).map(|(a, c)| a + t * (c - a)).collect();
    let (scene, model) = scene_at(lambda)?;
    let metric = model.metric(scene.r0)?;
    let settings = deflation::Settings {
        tol: scene.solver.gradient_tol,
        ..deflation::Settings::default()
    };
    let x = deflation::deflated_newton(model.landscape(), &metric, &x0, &[], &settings)
        .ok_or_else(|| {
            Error::Solver(format!(
                "the branch's critical point at {lambda} (between points {i} and {}) did not converge: mode {m}'s bifurcation cannot be located",
                i + 1
            ))
        })?;
    let block = ModeBlocks::new(&model, &x)?.block(m);
    let modes = block.lowest(crossing + 1).ok_or_else(|| {
        Error::Solver(format!(
            "the block of mode {m} has non-finite entries at {lambda}"
        ))
    })?;
    let mode = modes.get(crossing).ok_or_else(|| {
        Error::Solver(format!(
            "mode {m} has fewer than {} eigenvalues",
            crossing + 1
        ))
    })?;
    let energy = model.landscape().energy(&x).ok_or_else(|| {
        Error::Shape(format!(
            "the branch's critical point at {lambda} is singular"
        ))
    })?;
    Ok(Trial {
        lambda,
        energy,
        coefficients: model.dofs().fields_of(&x),
        vector: block.vector(mode),
    })
}
