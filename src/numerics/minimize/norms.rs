//! What the endpoint finder measures with: its two norms ([`Norms`]) and the
//! rounding floor of a gradient ([`gradient_floor`]), below which no
//! gradient can be resolved.

use crate::numerics::banded::SymBanded;
use crate::numerics::metric::{BandedMetric, Metric};

/// The two norms of the endpoint finder, both of a function space so that they
/// mean the same on every mesh: `step` measures steps (the trust region, the
/// longest L-BFGS step; for the pellicle the H² norm), `residual` the gradient in
/// its dual norm `‖g‖_{M⁻¹}` (for the pellicle `M` is the L² metric, so this is
/// the L² size of the residual).
#[derive(Clone, Debug)]
pub struct Norms {
    pub step: BandedMetric,
    pub residual: BandedMetric,
}

impl Norms {
    /// Euclidean norms on `dim` coordinates (for textbook landscapes).
    pub fn euclidean(dim: usize) -> Self {
        Norms {
            step: BandedMetric::identity(dim),
            residual: BandedMetric::identity(dim),
        }
    }
}

/// How far above the rounding floor's estimate a stalled gradient may be and still
/// count as at the floor: the estimate `ε ‖|H||x|‖_{M⁻¹}` bounds one rounding of
/// each term, and a gradient sums tens of them per coefficient.
pub const FLOOR_FACTOR: f64 = 100.0;

/// The rounding floor's estimate `ε ‖|H||x|‖_{M⁻¹}` of the gradient at `x`, for
/// Hessian `h` (`|H|` entrywise) and metric `M`: the size of one rounding of each
/// term the gradient sums.
pub fn gradient_floor(h: &SymBanded, metric: &dyn Metric, x: &[f64]) -> f64 {
    gradient_floor_with(h, metric, x, [&mut vec![], &mut vec![]])
}

/// [`gradient_floor`] with two work vectors (made `x`'s length).
pub fn gradient_floor_with(
    h: &SymBanded,
    metric: &dyn Metric,
    x: &[f64],
    [abs_x, product]: [&mut Vec<f64>; 2],
) -> f64 {
    abs_x.clear();
    abs_x.extend(x.iter().map(|v| v.abs()));
    product.resize(x.len(), 0.0);
    h.abs_mul_vec_into(abs_x, product);
    f64::EPSILON * metric.dual_norm_with(product, abs_x)
}
