//! The reduced model under a height constraint (MODEL.md §4: the inextensible
//! limit of families b and c): minimize `Π(γ)` subject to
//! `h(γ) = ∫₀^L0 z' dv = H` (`H = L0 − δ`), with `z'` the reduced model's
//! `√((1 − (R0γγ')²)/(1 + γ²))`; in preset c also subject to the end rotation
//! `φ(γ) = ∫₀^L0 ψ' dv = 0`.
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
//!
//! Preset c holds the end rotation by symmetry, not by a second multiplier. The
//! map `S: γ(v) ↦ −γ(L0 − v)` (turning the cell upside down, then its mirror
//! image) leaves `Π` and `h` unchanged and reverses `φ`; on a knot vector
//! symmetric about `L0/2` it maps splines to splines. Its fixed points, the
//! shears antisymmetric about the middle, all have `φ = 0`, and at one of them
//! `∇Π` and `∇h` are fixed by `S` while `∇φ` is reversed: a critical point of
//! `Π + μh` within them is a critical point of the problem with both
//! constraints, with torque 0. So the outer iteration runs on those shears
//! ([`crate::numerics::fold`]), where the Lagrangian's minimum is isolated (the uniform
//! twist that `φ = 0` excludes is not among them), and the result is checked in
//! the whole space with no symmetry assumed: the number of directions on the
//! surface of both constraints along which the Lagrangian falls (the inertia of
//! its bordered Hessian, by Haynsworth's formula) must be 0.

use crate::discretization::assembly::{Density, SplineLandscape};
use crate::error::{Error, Result};
use crate::model::reduced::ReducedModel;
use crate::model::Model;
use crate::numerics::banded::SymBanded;
use crate::numerics::fold::{Fold, Folded};
use crate::numerics::landscape::Landscape;
use crate::numerics::minimize::{self, Norms, Relaxation};
use crate::numerics::scalar::Scalar;
use crate::numerics::vector::dot;
use crate::numerics::Silent;
use crate::physics::kinematics::{Kinematics, Reduced};
use crate::scene::Scene;

pub use crate::jobs::outcome::{Constrained, HeldRotation};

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

/// The energy's symmetry under `γ(v) ↦ −γ(L0 − v)` is accepted to this relative
/// difference: above the rounding of the sums over the quadrature points (1e-11
/// on 8192 coefficients), far below a physical asymmetry (a spontaneous twist
/// `τ* = 0.3` changes the test energy by order 1).
const SYMMETRY_TOL: f64 = 1e-9;

/// An integral of the reduced kinematics as a density: the height `∫ z' dv` or
/// the end rotation `∫ ψ' dv`.
struct Integral {
    r0: f64,
    rotation: bool,
}

impl Density<3> for Integral {
    const VARIABLES: [(usize, usize); 3] = Reduced::VARIABLES;

    fn eval<T: Scalar>(&self, _point: usize, y: [T; 3]) -> Option<T> {
        let jet = Reduced.jet(self.r0, y)?;
        Some(if self.rotation { jet.dpsi } else { jet.dz })
    }
}

/// Relaxes `model` of `scene` from `x0` with the scene's solver, quietly: under
/// the height constraint where the scene has one ([`relax`]; the relaxation's
/// energy is then `Π`), else by the endpoint finder alone.
pub fn relax_scene(scene: &Scene, model: &Model, x0: Vec<f64>) -> Result<Relaxation> {
    if scene.boundary.height.is_some() {
        return Ok(relax(scene, model, x0)?.relaxation);
    }
    Ok(minimize::relax(
        model.landscape(),
        &crate::jobs::norms::solver_norms(scene, model)?,
        x0,
        &scene.solver,
        None::<Silent>,
    )?)
}

/// The constrained problem: the model, its integrals and the subspace of the
/// shears the outer iteration runs on (all of them, or in preset c the
/// antisymmetric ones), with the solver's norms restricted to it.
struct Problem<'a> {
    scene: &'a Scene,
    reduced: &'a ReducedModel,
    height: SplineLandscape<Integral, 3>,
    fold: Fold,
    norms: Norms,
    target: f64,
}

impl Problem<'_> {
    /// The Lagrangian `Π + μ h` as a reduced model.
    fn lagrangian(&self, mu: f64) -> ReducedModel {
        let mut lagrangian = self.reduced.clone();
        lagrangian.density.axial = mu / self.reduced.prefactor;
        lagrangian
    }

    /// The integral `∫ ψ' dv` (`rotation`) or `∫ z' dv` of `reduced` as a landscape.
    fn integral(reduced: &ReducedModel, rotation: bool) -> SplineLandscape<Integral, 3> {
        SplineLandscape {
            basis: reduced.basis.clone(),
            dofs: reduced.dofs.clone(),
            density: Integral {
                r0: reduced.density.r0,
                rotation,
            },
            prefactor: 1.0,
            projection: None,
        }
    }
}

/// Relaxes the reduced `model` of `scene` from `x0` under the height constraint
/// `scene.boundary.height` (and in preset c the end rotation).
pub fn relax(scene: &Scene, model: &Model, x0: Vec<f64>) -> Result<Constrained> {
    let (Model::Reduced(reduced), Some(target)) = (model, scene.boundary.height) else {
        return Err(Error::Refused(format!(
            "scene `{}` has no height constraint (the reduced model with preset b or c has one)",
            scene.name
        )));
    };
    let full_norms = crate::jobs::norms::solver_norms(scene, model)?;
    let fold = if scene.boundary.rotation_held {
        antisymmetric_shears(scene, reduced)?
    } else {
        Fold::identity(reduced.dim())
    };
    let restricted = |m: &crate::numerics::metric::BandedMetric| {
        fold.metric(m).ok_or_else(|| {
            Error::Solver("the metric of the antisymmetric shears is not positive definite".into())
        })
    };
    let norms = Norms {
        step: restricted(&full_norms.step)?,
        residual: restricted(&full_norms.residual)?,
    };
    let y0 = fold.project(&x0);
    if !fold.is_identity() && y0.iter().all(|y| y.abs() <= 1e-12) {
        return Err(Error::Refused(format!(
            "scene `{}` holds the end rotation (preset c), and the guess has no shear antisymmetric about the middle, which is the only kind that keeps ψ(L0) = 0: start from twist:1 (an S-shaped shear)",
            scene.name
        )));
    }
    let problem = Problem {
        scene,
        reduced,
        height: Problem::integral(reduced, false),
        fold,
        norms,
        target,
    };
    let mut c = problem.outer(y0)?;
    if scene.boundary.rotation_held {
        c.rotation = Some(problem.held_rotation(c.force, &c.relaxation.x)?);
        if let Some(r) = c.rotation.filter(|r| r.unstable > 0) {
            return Err(Error::Solver(format!(
                "scene `{}`: the minimum among shears antisymmetric about the middle (E = {:.10}) is not a constrained minimum of the whole problem: the Lagrangian falls along {} direction(s) that break that symmetry on the surface of both constraints, and the reduced model's preset c finds only symmetric minima",
                scene.name, c.relaxation.energy, r.unstable
            )));
        }
    }
    Ok(c)
}

/// The antisymmetric shears of `reduced` (preset c), after checking that the map
/// `γ(v) ↦ −γ(L0 − v)` is a symmetry: knots symmetric about `L0/2`, both ends
/// fixed alike, and the energy unchanged on a test shear (it is not where
/// spontaneous strains break it).
fn antisymmetric_shears(scene: &Scene, reduced: &ReducedModel) -> Result<Fold> {
    let knots = &reduced.basis.knots;
    let interior = knots.interior();
    let l0 = knots.length();
    let symmetric = interior
        .iter()
        .zip(interior.iter().rev())
        .all(|(a, b)| (a + b - l0).abs() <= 1e-12 * l0);
    if !symmetric {
        return Err(Error::Refused(format!(
            "scene `{}` holds the end rotation (preset c), which the reduced model keeps by the symmetry about the middle: its knots must be symmetric about L0/2 (uniform, graded, or explicit knots in mirror pairs)",
            scene.name
        )));
    }
    let fold = Fold::antisymmetric(reduced.dim());
    // a smooth test shear that vanishes at the ends and has no symmetry: E(Sx) = E(x)
    let m = reduced.dim();
    let x: Vec<f64> = (0..m)
        .map(|i| {
            let t = (i as f64 + 1.0) / (m as f64 + 1.0);
            (0.3 + 0.1 * t) * (std::f64::consts::PI * t).sin()
        })
        .collect();
    let sx: Vec<f64> = (0..m).map(|i| -x[m - 1 - i]).collect();
    let (e, es) = (reduced.energy(&x), reduced.energy(&sx));
    let differs = match (e, es) {
        (Some(a), Some(b)) => ((a - b).abs() > SYMMETRY_TOL * a.abs().max(b.abs()))
            .then(|| format!("{a:.12e} against {b:.12e}")),
        _ => Some("undefined".to_string()),
    };
    if let Some(energies) = differs {
        return Err(Error::Refused(format!(
            "scene `{}` holds the end rotation (preset c), which the reduced model keeps by the symmetry γ(v) → −γ(L0 − v) of the energy; this scene's energy is not symmetric ({energies} on a test shear and its image): its spontaneous strains break it (τ* ≠ 0, or a profile that is not symmetric about the middle)",
            scene.name
        )));
    }
    Ok(fold)
}

impl Problem<'_> {
    /// The outer iteration on `μ` from `y0` (coordinates of the subspace).
    fn outer(&self, y0: Vec<f64>) -> Result<Constrained> {
        let (scene, target) = (self.scene, self.target);
        let prefactor = self.reduced.prefactor;
        let tol = HEIGHT_TOL * scene.l0;
        let mut y = y0.clone();
        let mut inner = 0;
        // bracket: h(lo) > H > h(hi), with the residual h − H at each end
        let mut lo: (f64, f64) = (0.0, f64::INFINITY);
        let mut hi: Option<(f64, f64)> = None;
        let mut mu = 0.0;
        // whether the last minimizer's height did not respond to μ at first order (the
        // untwisted state, γ ≡ 0 by symmetry): then the next μ starts from `y0`
        // again, not from a critical point it would not leave
        let mut symmetric = true;
        for outer in 1..=MAX_OUTER {
            let start = if symmetric { y0.clone() } else { y };
            let (rel, residual, slope) = match self.solve(mu, start) {
                Err(_) if !symmetric => self.solve(mu, y0.clone())?,
                r => r?,
            };
            symmetric = !(slope < -f64::EPSILON * scene.l0 / force_scale(scene, prefactor));
            inner += rel.iterations;
            y = rel.x.clone();
            let closed = hi.is_some_and(|(m_hi, _)| {
                m_hi - lo.0 <= 1e-13 * m_hi.abs().max(1.0) && (lo.0..=m_hi).contains(&mu)
            });
            if residual.abs() <= tol || (closed && residual.abs() <= HEIGHT_FLOOR * scene.l0) {
                let h = residual + target;
                let mut relaxation = rel;
                relaxation.energy -= mu * h;
                relaxation.iterations = inner;
                relaxation.x = self.fold.expand(&relaxation.x);
                return Ok(Constrained {
                    relaxation,
                    force: mu,
                    height: h,
                    target,
                    outer,
                    inner_iterations: inner,
                    rotation: None,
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
                (y, mu) = self.kkt_step(mu, &y)?;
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
                Some((m_hi, r_hi)) => {
                    if m_hi - lo.0 <= 1e-13 * m_hi.abs().max(1.0) {
                        return Err(Error::Solver(format!(
                            "the reduced model has no minimum of height {target} (L0 − δ): its minimizers jump from height {:.6} to {:.6} at the axial force {:.10e}; the heights between are reached only by saddles of the Lagrangian",
                            lo.1 + target,
                            r_hi + target,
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
        Err(Error::Solver(format!(
            "the height constraint was not met after {MAX_OUTER} values of the axial force (bracket {:.6e} … {:?})",
            lo.0,
            hi.map(|h| h.0)
        )))
    }

    /// The minimum of `Π + μ h` from `y0` in the subspace: the relaxation (its `x`
    /// in the subspace's coordinates), the residual `h − H` and its slope
    /// `dh/dμ = −∇hᵀ H_L⁻¹ ∇h`.
    fn solve(&self, mu: f64, y0: Vec<f64>) -> Result<(Relaxation, f64, f64)> {
        let lagrangian = self.lagrangian(mu);
        let folded = Folded {
            landscape: &lagrangian,
            fold: &self.fold,
        };
        let rel = minimize::relax(&folded, &self.norms, y0, &self.scene.solver, None::<Silent>)?;
        rel.require_minimum(|why| {
            format!("at the axial force {mu:.6e} the Lagrangian Π + μh has no minimum from here ({why}); a start with γ ≡ 0 stays on the untwisted state, which compression makes unstable: start from a twisted guess such as twist:1")
        })?;
        let height = Folded {
            landscape: &self.height,
            fold: &self.fold,
        };
        let (h, gh) = height
            .gradient(&rel.x)
            .ok_or_else(|| Error::Shape("the height of the relaxed shape is undefined".into()))?;
        let (_, _, hess) = folded
            .hessian(&rel.x)
            .ok_or_else(|| Error::Shape("the Lagrangian's Hessian is undefined".into()))?;
        let slope = match hess.cholesky() {
            Some(c) => -dot(&gh, &c.solve(&gh)),
            None => f64::NAN,
        };
        Ok((rel, h - self.target, slope))
    }

    /// One Newton step in the subspace on the optimality system `∇Π + μ∇h = 0`,
    /// `h = H` at `(y, μ)`: with `H_L` the Lagrangian's Hessian, `a = H_L⁻¹ ∇L` and
    /// `b = H_L⁻¹ ∇h`, the force changes by `δμ = ((h − H) − ∇h·a)/(∇h·b)` and the
    /// shape by `δy = −(a + δμ b)`.
    fn kkt_step(&self, mu: f64, y: &[f64]) -> Result<(Vec<f64>, f64)> {
        let lagrangian = self.lagrangian(mu);
        let undefined = || {
            Error::Solver(format!(
                "scene `{}`: the constrained Newton step is undefined at the axial force {mu:.6e}",
                self.scene.name
            ))
        };
        let fold = &self.fold;
        let (_, gl, hess) = Folded {
            landscape: &lagrangian,
            fold,
        }
        .hessian(y)
        .ok_or_else(undefined)?;
        let (h, gh) = Folded {
            landscape: &self.height,
            fold,
        }
        .gradient(y)
        .ok_or_else(undefined)?;
        let chol = hess.cholesky().ok_or_else(undefined)?;
        let (a, b) = (chol.solve(&gl), chol.solve(&gh));
        let dmu = ((h - self.target) - dot(&gh, &a)) / dot(&gh, &b);
        let yn = y
            .iter()
            .zip(a.iter().zip(&b))
            .map(|(yi, (ai, bi))| yi - ai - dmu * bi)
            .collect();
        Ok((yn, mu + dmu))
    }

    /// The end rotation of the free coefficients `x` and the directions along
    /// which the Lagrangian at force `mu` falls on the surface `h = H, φ = 0`, in
    /// the whole space. With `C = [∇h ∇φ]` and the Lagrangian's Hessian `H_L`
    /// (nonsingular), the bordered matrix `[H_L C; Cᵀ 0]` has the inertia of `H_L`
    /// plus that of `−Cᵀ H_L⁻¹ C` (Haynsworth), and the inertia of `H_L` on the
    /// constraints' tangent space plus two positive and two negative eigenvalues:
    /// so the falling directions number `neg(H_L) + pos(Cᵀ H_L⁻¹ C) − 2`. The
    /// torque is 0 by the symmetry, so the multiplier of `φ` does not enter `H_L`.
    fn held_rotation(&self, mu: f64, x: &[f64]) -> Result<HeldRotation> {
        let undefined = |what: &str| {
            Error::Solver(format!(
                "scene `{}`: the check of the constrained minimum in the whole space failed: {what}",
                self.scene.name
            ))
        };
        let lagrangian = self.lagrangian(mu);
        let (_, _, hess) = lagrangian
            .hessian(x)
            .ok_or_else(|| undefined("the Hessian is undefined"))?;
        let (_, gh) = self
            .height
            .gradient(x)
            .ok_or_else(|| undefined("the height's gradient is undefined"))?;
        let (value, gphi) = Problem::integral(self.reduced, true)
            .gradient(x)
            .ok_or_else(|| undefined("the end rotation's gradient is undefined"))?;
        let unstable = falling_directions(&hess, &gh, &gphi)
            .ok_or_else(|| undefined("the Lagrangian's Hessian is singular"))?;
        Ok(HeldRotation { value, unstable })
    }
}

/// The number of negative eigenvalues of the symmetric `hess` restricted to the
/// vectors orthogonal to `c1` and `c2` (independent): `neg(H) + pos(S) − 2` with
/// `S = Cᵀ H⁻¹ C`, `C = [c1 c2]` (Haynsworth's inertia formula for the bordered
/// matrix `[H C; Cᵀ 0]`). `None` if `H` is singular to working precision.
fn falling_directions(hess: &SymBanded, c1: &[f64], c2: &[f64]) -> Option<usize> {
    let mut identity = SymBanded::zeros(hess.n(), 0);
    identity.add_diagonal(1.0);
    let negative = hess.count_below(&identity, 0.0)?;
    let lu = hess.lu()?;
    let (a, b) = (lu.solve(c1), lu.solve(c2));
    if !a.iter().chain(&b).all(|x| x.is_finite()) {
        return None;
    }
    // S, symmetrized against rounding, and its positive eigenvalues
    let (s11, s12, s22) = (dot(c1, &a), 0.5 * (dot(c1, &b) + dot(c2, &a)), dot(c2, &b));
    let (half, det) = (0.5 * (s11 + s22), s11 * s22 - s12 * s12);
    let root = (half * half - det).max(0.0).sqrt();
    let positive = [half + root, half - root]
        .iter()
        .filter(|l| **l > 0.0)
        .count();
    Some((negative + positive).saturating_sub(2))
}

/// A force scale (energy per length) to start the bracket: the largest bending
/// or twist modulus times `ρ 2πR0 / L0²`.
fn force_scale(scene: &Scene, prefactor: f64) -> f64 {
    let m = &scene.moduli;
    let b = m.b1.max(m.b2).max(m.t).max(m.b_con).max(f64::MIN_POSITIVE);
    prefactor * b / (scene.l0 * scene.l0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, SymmetricEigen};

    /// The count against the eigenvalues of `Zᵀ H Z`, `Z` an orthonormal basis of
    /// the complement of `c1, c2`, for banded `H` with 0 to 3 negative eigenvalues.
    #[test]
    fn falling_directions_are_the_inertia_on_the_constraints_tangent_space() {
        let n = 9;
        let mut seen = [false; 3];
        for (trial, shift) in [0.0, 1.2, 1.9, 2.6, 3.1, 0.4, 2.2].iter().enumerate() {
            let mut h = SymBanded::zeros(n, 2);
            for i in 0..n {
                h.add(
                    i,
                    i,
                    4.0 + (i as f64 * 0.7 + trial as f64).sin()
                        - 2.0 * shift * (i % 3 == 0) as u8 as f64,
                );
                if i + 1 < n {
                    h.add(i, i + 1, -1.0 + 0.3 * (i as f64 + trial as f64).cos());
                }
                if i + 2 < n {
                    h.add(i, i + 2, 0.2 * (i as f64 * 1.3).sin());
                }
            }
            let c1: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * i as f64).collect();
            let c2: Vec<f64> = (0..n).map(|i| ((i + trial) as f64 * 0.9).sin()).collect();
            // Z: the last n − 2 columns of Q from the QR factorization of [c1 c2 I]
            let mut a = DMatrix::<f64>::identity(n, n);
            a.set_column(0, &nalgebra::DVector::from_vec(c1.clone()));
            a.set_column(1, &nalgebra::DVector::from_vec(c2.clone()));
            let q = a.qr().q();
            let z = q.columns(2, n - 2).into_owned();
            let reduced = z.transpose() * h.to_dense() * &z;
            let expected = SymmetricEigen::new(reduced)
                .eigenvalues
                .iter()
                .filter(|l| **l < 0.0)
                .count();
            let got = falling_directions(&h, &c1, &c2).unwrap();
            assert_eq!(got, expected, "trial {trial}");
            if expected < 3 {
                seen[expected] = true;
            }
        }
        assert!(
            seen.iter().all(|s| *s),
            "the trials cover 0, 1 and 2 falling directions: {seen:?}"
        );
    }
}
