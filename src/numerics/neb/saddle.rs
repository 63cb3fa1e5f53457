//! The saddle check: the Hessian at the climbing image must have exactly one
//! negative eigenvalue; its eigenvector (in the band's metric) is the unstable mode.

use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;

/// What the Hessian says about a band's highest image.
#[derive(Clone, Debug)]
pub struct Saddle {
    pub image: usize,
    pub energy: f64,
    /// Euclidean norm of the energy gradient there.
    pub gradient_norm: f64,
    /// The [`LOWEST`] lowest eigenvalues of `H v = λ M v` (all, if the dimension is
    /// smaller), ascending (their signs are those of `H`'s).
    pub eigenvalues: Vec<f64>,
    /// How many eigenvalues are negative (of all, by inertia).
    pub negative: usize,
    /// The eigenvector of the lowest eigenvalue, unit in the metric.
    pub unstable_mode: Vec<f64>,
}

impl Saddle {
    /// Whether the image is a first-order saddle: exactly one negative eigenvalue.
    pub fn is_first_order(&self) -> bool {
        self.negative == 1
    }
}

/// How many of the lowest eigenvalues a [`Saddle`] keeps.
pub const LOWEST: usize = 8;

/// The generalized eigenproblem `H v = λ M v` at `x`, from banded factorizations
/// alone: the number of negative eigenvalues from the inertia of `LDLᵀ` of `H`
/// (Sylvester), the [`LOWEST`] lowest eigenpairs by spectrum slicing
/// ([`crate::numerics::slicing::lowest_modes`]), `O(dim · kd²)` per factorization.
pub fn analyse<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    x: &[f64],
    image: usize,
) -> Option<Saddle> {
    let (energy, g, h) = landscape.hessian(x)?;
    if !h.is_finite() {
        return None;
    }
    let n = x.len();
    let m = metric.banded(n);
    let negative = h.count_below(&m, 0.0)?;
    let resolution = crate::numerics::slicing::resolution(&h, &m);
    let modes = crate::numerics::slicing::lowest_modes(&h, &m, LOWEST, resolution)?;
    let eigenvalues: Vec<f64> = modes.iter().map(|mode| mode.lambda).collect();
    let mut mode = modes.first()?.v.clone();
    // A sign convention: the largest component positive.
    let big = mode
        .iter()
        .cloned()
        .fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
    mode.iter_mut().for_each(|x| *x *= big.signum());
    Some(Saddle {
        image,
        energy,
        gradient_norm: g.iter().map(|x| x * x).sum::<f64>().sqrt(),
        negative,
        eigenvalues,
        unstable_mode: mode,
    })
}
