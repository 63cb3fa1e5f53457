//! The seam between physics and numerics: a smooth function of `dim()` free
//! coefficients with exact energy, gradient and Hessian. Minimizers and (later)
//! the NEB engine only see this trait.

use crate::banded::SymBanded;

/// An energy landscape on `ℝ^dim`, possibly defined only on an open subset: points
/// outside it (shapes that cannot exist) are reported as `None`, never as NaN.
pub trait Landscape: Sync {
    /// Number of free coordinates.
    fn dim(&self) -> usize;

    /// Energy at `x`, or `None` if `x` is outside the landscape's domain.
    fn energy(&self, x: &[f64]) -> Option<f64>;

    /// Energy and gradient at `x`, or `None` outside the domain.
    fn gradient(&self, x: &[f64]) -> Option<(f64, Vec<f64>)>;

    /// Energy, gradient and (banded, symmetric) Hessian at `x`, or `None` outside the domain.
    fn hessian(&self, x: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)>;
}

/// Euclidean dot product of two vectors.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Euclidean norm of a vector.
pub fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}
