//! Saddle refinement on the exact Hessian: from a point near a first-order saddle
//! (a converged band's climbing image), eigenvector-following Newton steps — up to
//! the maximum along the lowest mode of `H v = λ M v`, Newton's step on the rest —
//! until the gradient's dual metric norm `‖g‖_{M⁻¹} = √(gᵀM⁻¹g)` is at most the
//! tolerance or at the rounding floor of double precision. Every step is banded:
//! the lowest mode by inverse iteration with the positive definite modification,
//! the rest by preconditioned conjugate gradients ([`LocalModel`]), `O(n p²)` per
//! iteration. Knows nothing of pellicles.

use super::local::LocalModel;
use super::saddle::negative_off;
use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use crate::numerics::vector::dot;
use std::fmt;

/// The margin of the positive definite modification used for inverse iteration,
/// relative to the Hessian's largest diagonal ratio `max Hᵢᵢ/Mᵢᵢ`: small, so that
/// the lowest mode separates in a few steps, and large enough that the factor keeps
/// about 8 digits.
pub const RELATIVE_MARGIN: f64 = 1e-8;

/// Steps that do not lower `‖g‖_{M⁻¹}` in a row before the refinement stops at the
/// rounding floor.
const FAILED_STEPS: usize = 3;

/// Why a refinement stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum RefineStop {
    /// `‖g‖_{M⁻¹} ≤ tol`.
    Converged { tol: f64 },
    /// No Newton step lowers `‖g‖_{M⁻¹}` any more: it is at the rounding floor,
    /// whose estimate `ε ‖|H||x|‖_{M⁻¹}` is given.
    RoundingFloor { estimate: f64 },
    /// The lowest eigenvalue is not negative: the point is not near a saddle.
    NoNegativeMode { lowest: f64 },
    /// A second direction of negative curvature: the point is near a higher-order
    /// saddle, not a first-order one.
    SecondNegativeMode,
    /// The iteration cap was reached.
    IterationCap { cap: usize },
    /// No Newton step lowers `‖g‖_{M⁻¹}`, which is still far (more than 10⁴ ×)
    /// above the rounding floor's estimate.
    NoProgress { estimate: f64 },
    /// Every trial step left the landscape's domain.
    Domain,
}

impl RefineStop {
    /// Whether the refined point is a first-order saddle to the tolerance or to
    /// the rounding floor.
    pub fn succeeded(&self) -> bool {
        matches!(
            self,
            RefineStop::Converged { .. } | RefineStop::RoundingFloor { .. }
        )
    }
}

impl fmt::Display for RefineStop {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            RefineStop::Converged { tol } => write!(f, "converged (|g|_M^-1 <= {tol:.1e})"),
            RefineStop::RoundingFloor { estimate } => write!(
                f,
                "at the rounding floor (no Newton step lowers |g|_M^-1; floor estimate eps·|H||x| = {estimate:.1e})"
            ),
            RefineStop::NoNegativeMode { lowest } => write!(
                f,
                "stopped: the lowest Hessian eigenvalue is {lowest:.3e} >= 0, not near a saddle"
            ),
            RefineStop::SecondNegativeMode => write!(
                f,
                "stopped: a second direction of negative curvature (near a higher-order saddle)"
            ),
            RefineStop::IterationCap { cap } => write!(f, "stopped at the iteration cap {cap}"),
            RefineStop::NoProgress { estimate } => write!(
                f,
                "stopped: no Newton step lowers |g|_M^-1, far above the rounding floor estimate {estimate:.1e}"
            ),
            RefineStop::Domain => write!(f, "stopped: every step left the landscape's domain"),
        }
    }
}

/// A refined saddle.
#[derive(Clone, Debug)]
pub struct Refinement {
    pub x: Vec<f64>,
    pub energy: f64,
    /// Euclidean gradient at `x`.
    pub gradient: Vec<f64>,
    /// `‖g‖_{M⁻¹}` at the start and at each accepted iterate.
    pub gradient_norms: Vec<f64>,
    /// Newton steps tried.
    pub iterations: usize,
    pub stop: RefineStop,
}

/// The margin for Hessian `h` in metric `m`.
pub fn margin(h: &SymBanded, m: &SymBanded) -> f64 {
    let scale = (0..h.n())
        .map(|i| h.get(i, i).abs() / m.get(i, i))
        .fold(0.0, f64::max);
    (RELATIVE_MARGIN * scale).max(f64::MIN_POSITIVE.sqrt())
}

/// Refines the saddle near `x0` (`None` if `x0` is outside the landscape), with
/// `direction` a guess of the unstable mode (e.g. the band's tangent), steps of at
/// most `radius` (metric norm; halved on every refused step), to `‖g‖_{M⁻¹} ≤ tol`
/// or the rounding floor, at most `max_iter` Newton steps.
pub fn refine<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    x0: &[f64],
    direction: &[f64],
    tol: f64,
    radius: f64,
    max_iter: usize,
) -> Option<Refinement> {
    refine_off(
        landscape,
        metric,
        x0,
        (direction, None),
        tol,
        radius,
        max_iter,
    )
}

/// [`refine`] where the continuum has a flat direction `symmetry` at `x0`
/// (where given; the generator of a rotation, whose zero eigenvalue the
/// discretization pins to either sign): the index the inertia must show is
/// counted on the states orthogonal to it ([`negative_off`]), so that a
/// negative eigenvalue along it is not a second direction of negative
/// curvature.
pub fn refine_off<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    x0: &[f64],
    (direction, symmetry): (&[f64], Option<&[f64]>),
    tol: f64,
    radius: f64,
    max_iter: usize,
) -> Option<Refinement> {
    let mb = metric.banded(x0.len());
    let dual = |g: &[f64]| dot(g, &metric.raise(g)).max(0.0).sqrt();
    let (mut energy, mut gradient, mut h) = landscape.hessian(x0)?;
    let mut x = x0.to_vec();
    let mut gnorm = dual(&gradient);
    let mut norms = vec![gnorm];
    let mut mode = direction.to_vec();
    let mut radius = radius;
    let (mut iterations, mut failed) = (0, 0);
    let stop = loop {
        if gnorm <= tol {
            break RefineStop::Converged { tol };
        }
        if iterations >= max_iter {
            break RefineStop::IterationCap { cap: max_iter };
        }
        if failed >= FAILED_STEPS {
            let estimate = f64::EPSILON * dual(&h.abs_mul_vec(&x));
            break if gnorm <= 1e4 * estimate {
                RefineStop::RoundingFloor { estimate }
            } else {
                RefineStop::NoProgress { estimate }
            };
        }
        let Some(model) = LocalModel::new(h.clone(), &mb, margin(&h, &mb)) else {
            break RefineStop::Domain;
        };
        let (v, lambda) = model.lowest_mode(&mode, 6);
        if lambda >= 0.0 {
            break RefineStop::NoNegativeMode { lowest: lambda };
        }
        mode = v;
        let a = -dot(&gradient, &mode) / lambda;
        let (mut d, solve) = model.constrained_newton(&gradient, &mode, a, 0.0, 1e-12);
        if solve.negative_curvature {
            // The inertia decides: with one negative eigenvalue, the curvature the
            // projected CG met lies in the part of the unstable mode that its
            // estimate missed (stiff Hessians, K = 1e8), and Newton's step on the
            // whole space (banded LU) goes to the index-1 saddle.
            let index = h.count_below(&mb, 0.0).and_then(|all| match symmetry {
                Some(t) => negative_off(&h, &mb, t, all),
                None => Some(all),
            });
            if index != Some(1) {
                break RefineStop::SecondNegativeMode;
            }
            let Some(lu) = h.lu() else {
                break RefineStop::SecondNegativeMode;
            };
            d = lu.solve(&gradient).iter().map(|v| -v).collect();
        }
        let length = metric.norm(&d);
        if length > radius {
            d.iter_mut().for_each(|x| *x *= radius / length);
        }
        iterations += 1;
        let trial: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + b).collect();
        match landscape.hessian(&trial) {
            Some((e, g, hn)) if dual(&g) < gnorm => {
                (x, energy, gradient, h) = (trial, e, g, hn);
                gnorm = dual(&gradient);
                norms.push(gnorm);
                radius = radius.max(2.0 * length.min(radius));
                failed = 0;
            }
            _ => {
                radius = 0.5 * length.min(radius);
                failed += 1;
            }
        }
    };
    Some(Refinement {
        x,
        energy,
        gradient,
        gradient_norms: norms,
        iterations,
        stop,
    })
}
