//! The reduced model under a height constraint (MODEL.md §4: the inextensible
//! limit of families b and c): minimize `Π(γ)` subject to
//! `h(γ) = ∫₀^L0 z' dv = H` (`H = L0 − δ`), with `z'` the reduced model's
//! `√((1 − (R0γγ')²)/(1 + γ²))`.
//!
//! By a Lagrange multiplier, the axial force `μ`: for fixed `μ` the endpoint
//! finder minimizes the Lagrangian `Π + μ h` (a local density, so the banded
//! Hessian and the finder stay as they are), and an outer iteration finds the
//! `μ` at which the minimizer's height is `H`. `h(μ)` falls as `μ` grows
//! (`dh/dμ = −∇hᵀ H_L⁻¹ ∇h < 0` at a minimum, `H_L` the Lagrangian's Hessian),
//! so the root is bracketed by doubling `μ` from 0 and found by Newton steps on
//! `h(μ) − H` kept inside the bracket (bisection where a step leaves it). At the
//! root `μ = −dΠ*/dH`: the compressive force that holds the height (energy per
//! length). The minimum found is a constrained minimum when it is a minimum of
//! its Lagrangian (certified, as every relaxation is); a constrained minimum at
//! which the Lagrangian is not a minimum is out of this method's reach, and a
//! height between two branches of minimizers (where `h(μ)` jumps) is reported
//! as such.

use crate::assembly::{Density, SplineLandscape};
use crate::error::{Error, Result};
use crate::landscape::Landscape;
use crate::minimize::{self, Relaxation};
use crate::model::{Kinematics, Model};
use crate::progress::Silent;
use crate::reduced::{Reduced, ReducedModel};
use crate::scene::Scene;
use crate::strain::Scalar;

/// The height residual `|h − H|` at which the outer iteration stops, relative
/// to `L0` (see also [`HEIGHT_FLOOR`]).
pub const HEIGHT_TOL: f64 = 1e-12;

/// Where the bracket on `μ` has closed to rounding, the height is accepted
/// within this (relative to `L0`): the accuracy the relaxations leave.
pub const HEIGHT_FLOOR: f64 = 1e-9;

/// Below this height residual (relative to `L0`) the outer iteration takes Newton
/// steps on the optimality system instead of on `μ` alone.
const NEAR: f64 = 1e-6;

/// Outer iterations (values of `μ`) at most.
const MAX_OUTER: usize = 80;

/// The constrained minimum.
#[derive(Clone, Debug)]
pub struct Constrained {
    /// The minimum of the Lagrangian at the final `μ`, with `energy` the elastic
    /// energy `Π` (without the multiplier term), `gradient_norm` that of the
    /// Lagrangian (the stationarity residual) and `iterations` the Newton
    /// iterations of all the relaxations.
    pub relaxation: Relaxation,
    /// The axial force `μ = −dΠ*/dH` (energy per length; > 0 compresses).
    pub force: f64,
    /// The height `∫ z' dv` reached.
    pub height: f64,
    /// The target height `H`.
    pub target: f64,
    /// Values of `μ` tried (each a relaxation).
    pub outer: usize,
    /// Newton iterations of all the relaxations.
    pub inner_iterations: u64,
}

/// `z'` of the reduced kinematics as a density: its integral is the height.
struct Height {
    r0: f64,
}

impl Density<3> for Height {
    fn variables(&self) -> [(usize, usize); 3] {
        Reduced::VARIABLES
    }

    fn eval<T: Scalar>(&self, _point: usize, y: [T; 3]) -> Option<T> {
        Some(Reduced.jet(self.r0, y)?.dz)
    }
}

/// Relaxes `model` of `scene` from `x0` with the scene's solver, quietly: under
/// the height constraint where the scene has one ([`relax`]; the relaxation's
/// energy is then `Π`), else by the endpoint finder alone.
pub fn relax_scene(scene: &Scene, model: &Model, x0: Vec<f64>) -> Result<Relaxation> {
    if scene.boundary.height.is_some() {
        return Ok(relax(scene, model, x0)?.relaxation);
    }
    minimize::relax(
        model.landscape(),
        &crate::transition::solver_norms(scene, model)?,
        x0,
        &scene.solver,
        None::<Silent>,
    )
}

/// Relaxes the reduced `model` of `scene` from `x0` under the height constraint
/// `scene.boundary.height`.
pub fn relax(scene: &Scene, model: &Model, x0: Vec<f64>) -> Result<Constrained> {
    let (Model::Reduced(reduced), Some(target)) = (model, scene.boundary.height) else {
        return Err(Error::Numerics(format!(
            "scene `{}` has no height constraint (the reduced model with preset b has one)",
            scene.name
        )));
    };
    let height = SplineLandscape {
        basis: reduced.basis.clone(),
        dofs: reduced.dofs.clone(),
        density: Height {
            r0: reduced.density.r0,
        },
        prefactor: 1.0,
        projection: None,
    };
    let prefactor = reduced.prefactor;
    let tol = HEIGHT_TOL * scene.l0;
    let mut x = x0.clone();
    let mut inner = 0;
    // bracket: h(lo) > H > h(hi), with the residual h − H at each end
    let mut lo: (f64, f64) = (0.0, f64::INFINITY);
    let mut hi: Option<(f64, f64)> = None;
    let mut mu = 0.0;
    // whether the last minimizer's height did not respond to μ at first order (the
    // untwisted state, γ ≡ 0 by symmetry): then the next μ starts from `x0`
    // again, not from a critical point it would not leave
    let mut symmetric = true;
    for outer in 1..=MAX_OUTER {
        let start = if symmetric { x0.clone() } else { x };
        let (rel, residual, slope) = match solve(scene, reduced, &height, mu, start, target) {
            Err(_) if !symmetric => solve(scene, reduced, &height, mu, x0.clone(), target)?,
            r => r?,
        };
        symmetric = !(slope < -f64::EPSILON * scene.l0 / force_scale(scene, prefactor));
        inner += rel.iterations;
        x = rel.x.clone();
        let closed = hi.is_some_and(|(m_hi, _)| {
            m_hi - lo.0 <= 1e-13 * m_hi.abs().max(1.0) && (lo.0..=m_hi).contains(&mu)
        });
        if residual.abs() <= tol || (closed && residual.abs() <= HEIGHT_FLOOR * scene.l0) {
            let h = residual + target;
            let mut relaxation = rel;
            relaxation.energy -= mu * h;
            relaxation.iterations = inner;
            return Ok(Constrained {
                relaxation,
                force: mu,
                height: h,
                target,
                outer,
                inner_iterations: inner,
            });
        }
        if residual > 0.0 {
            lo = (mu, residual);
        } else {
            hi = Some((mu, residual));
        }
        // close to the root, a Newton step on the whole optimality system moves
        // the shape and the force together: the relaxation alone stops at its
        // rounding floor (fine meshes) before the height follows small changes of μ
        if !symmetric && residual.abs() <= NEAR * scene.l0 {
            (x, mu) = kkt_step(scene, reduced, &height, mu, &x, target)?;
            continue;
        }
        mu = match hi {
            // no upper end yet: a Newton step, at most 4 × the force (or the
            // force scale of the bending moduli), else doubling
            None => {
                let newton = mu - residual / slope;
                let cap = (4.0 * mu).max(force_scale(scene, prefactor));
                if slope < 0.0 && newton.is_finite() {
                    newton.min(cap)
                } else {
                    cap
                }
            }
            Some((m_hi, _)) => {
                if m_hi - lo.0 <= 1e-13 * m_hi.abs().max(1.0) {
                    return Err(Error::Numerics(format!(
                        "the reduced model has no minimum of height {target} (L0 − δ): its minimizers jump from height {:.6} to {:.6} at the axial force {:.10e}; the heights between are reached only by saddles of the Lagrangian",
                        lo.1 + target,
                        hi.unwrap().1 + target,
                        m_hi
                    )));
                }
                let newton = mu - residual / slope;
                if newton.is_finite() && newton > lo.0 && newton < m_hi {
                    newton
                } else {
                    0.5 * (lo.0 + m_hi)
                }
            }
        };
    }
    Err(Error::Numerics(format!(
        "the height constraint was not met after {MAX_OUTER} values of the axial force (bracket {:.6e} … {:?})",
        lo.0,
        hi.map(|h| h.0)
    )))
}

/// A force scale (energy per length) to start the bracket: the largest bending
/// or twist modulus times `ρ 2πR0 / L0²`.
fn force_scale(scene: &Scene, prefactor: f64) -> f64 {
    let m = &scene.moduli;
    let b = m.b1.max(m.b2).max(m.t).max(m.b_con).max(f64::MIN_POSITIVE);
    prefactor * b / (scene.l0 * scene.l0)
}

/// The minimum of `Π + μ h` from `x0`: the relaxation, the residual `h − H` and
/// its slope `dh/dμ = −∇hᵀ H_L⁻¹ ∇h`.
fn solve(
    scene: &Scene,
    reduced: &ReducedModel,
    height: &SplineLandscape<Height, 3>,
    mu: f64,
    x0: Vec<f64>,
    target: f64,
) -> Result<(Relaxation, f64, f64)> {
    let mut lagrangian = reduced.clone();
    lagrangian.density.axial = mu / reduced.prefactor;
    let model = Model::Reduced(lagrangian);
    let rel = minimize::relax(
        model.landscape(),
        &crate::transition::solver_norms(scene, &model)?,
        x0,
        &scene.solver,
        None::<Silent>,
    )?;
    if !rel.status.accepted() || !rel.is_minimum() {
        return Err(Error::Numerics(format!(
            "at the axial force {mu:.6e} the Lagrangian Π + μh has no minimum from here ({}; smallest Hessian eigenvalue {:.3e}); a start with γ ≡ 0 stays on the untwisted state, which compression makes unstable: start from a twisted guess such as twist:1",
            rel.status, rel.spectrum.lowest
        )));
    }
    let (h, gh) = height
        .gradient(&rel.x)
        .ok_or_else(|| Error::Numerics("the height of the relaxed shape is undefined".into()))?;
    let (_, _, hess) = model
        .landscape()
        .hessian(&rel.x)
        .ok_or_else(|| Error::Numerics("the Lagrangian's Hessian is undefined".into()))?;
    let slope = match hess.cholesky() {
        Some(c) => -gh.iter().zip(c.solve(&gh)).map(|(a, b)| a * b).sum::<f64>(),
        None => f64::NAN,
    };
    Ok((rel, h - target, slope))
}

/// One Newton step on the optimality system `∇Π + μ∇h = 0`, `h = H` at `(x, μ)`:
/// with `H_L` the Lagrangian's Hessian, `a = H_L⁻¹ ∇L` and `b = H_L⁻¹ ∇h`, the
/// force changes by `δμ = ((h − H) − ∇h·a)/(∇h·b)` and the shape by
/// `δx = −(a + δμ b)`.
fn kkt_step(
    scene: &Scene,
    reduced: &ReducedModel,
    height: &SplineLandscape<Height, 3>,
    mu: f64,
    x: &[f64],
    target: f64,
) -> Result<(Vec<f64>, f64)> {
    let mut lagrangian = reduced.clone();
    lagrangian.density.axial = mu / reduced.prefactor;
    let undefined = || {
        Error::Numerics(format!(
            "scene `{}`: the constrained Newton step is undefined at the axial force {mu:.6e}",
            scene.name
        ))
    };
    let (_, gl, hess) = lagrangian.hessian(x).ok_or_else(undefined)?;
    let (h, gh) = height.gradient(x).ok_or_else(undefined)?;
    let chol = hess.cholesky().ok_or_else(undefined)?;
    let (a, b) = (chol.solve(&gl), chol.solve(&gh));
    let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(p, q)| p * q).sum::<f64>();
    let dmu = ((h - target) - dot(&gh, &a)) / dot(&gh, &b);
    let xn = x
        .iter()
        .zip(a.iter().zip(&b))
        .map(|(xi, (ai, bi))| xi - ai - dmu * bi)
        .collect();
    Ok((xn, mu + dmu))
}
