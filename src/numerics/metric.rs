//! Inner products on the space of free coordinates. The band's distances, tangents
//! and springs use one, and the potential force is the metric gradient `M⁻¹∇E`.

use crate::numerics::banded::{BandCholesky, SymBanded};

/// A constant symmetric positive definite metric `⟨a, b⟩ = aᵀ M b`.
pub trait Metric: Sync {
    /// `aᵀ M b`.
    fn dot(&self, a: &[f64], b: &[f64]) -> f64;

    /// The metric gradient `M⁻¹ g` of a (Euclidean) gradient `g`, into `out`.
    fn raise_into(&self, g: &[f64], out: &mut [f64]);

    /// The covector `M a` of a vector `a`, into `out`.
    fn lower_into(&self, a: &[f64], out: &mut [f64]);

    /// The metric gradient `M⁻¹ g` of a (Euclidean) gradient `g`.
    fn raise(&self, g: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; g.len()];
        self.raise_into(g, &mut out);
        out
    }

    /// The covector `M a` of a vector `a`.
    fn lower(&self, a: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; a.len()];
        self.lower_into(a, &mut out);
        out
    }

    /// The matrix `M` in banded storage (for the local models and the saddle check).
    fn banded(&self, dim: usize) -> SymBanded;

    /// `‖a‖ = √⟨a, a⟩`.
    fn norm(&self, a: &[f64]) -> f64 {
        self.dot(a, a).max(0.0).sqrt()
    }

    /// The dual norm `‖g‖_{M⁻¹} = √(gᵀM⁻¹g)` of a covector `g` (a Euclidean
    /// gradient): the metric size of the steepest-descent direction, for the
    /// pellicle's L² metric the L² size of the residual, independent of the mesh.
    fn dual_norm(&self, g: &[f64]) -> f64 {
        self.dual_norm_with(g, &mut vec![0.0; g.len()])
    }

    /// [`Metric::dual_norm`] with `scratch` (of `g`'s length) for `M⁻¹g`.
    fn dual_norm_with(&self, g: &[f64], scratch: &mut [f64]) -> f64 {
        self.raise_into(g, scratch);
        scratch
            .iter()
            .zip(g)
            .map(|(x, y)| x * y)
            .sum::<f64>()
            .max(0.0)
            .sqrt()
    }
}

/// Relative metric distance below which two points are the same: the endpoint
/// finder places a minimum to about its gradient tolerance over the smallest
/// Hessian eigenvalue.
pub const SAME_POINT: f64 = 1e-6;

/// Whether `a` and `b` are the same point: their distance in `metric` is at
/// most [`SAME_POINT`] of the larger of their norms (or of 1).
pub fn same_point(metric: &dyn Metric, a: &[f64], b: &[f64]) -> bool {
    let size = metric.norm(a).max(metric.norm(b)).max(1.0);
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    metric.norm(&d) <= SAME_POINT * size
}

/// The plain Euclidean metric on coordinates.
#[derive(Clone, Copy, Debug, Default)]
pub struct Euclidean;

impl Metric for Euclidean {
    fn dot(&self, a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    }

    fn raise_into(&self, g: &[f64], out: &mut [f64]) {
        out.copy_from_slice(g);
    }

    fn lower_into(&self, a: &[f64], out: &mut [f64]) {
        out.copy_from_slice(a);
    }

    fn banded(&self, dim: usize) -> SymBanded {
        let mut m = SymBanded::zeros(dim, 0);
        m.add_diagonal(1.0);
        m
    }
}

/// A banded SPD metric (for the pellicle: the weighted Gram matrix of the fields on
/// the free coefficients), applied and inverted in `O(dim · kd²)`.
#[derive(Clone, Debug)]
pub struct BandedMetric {
    m: SymBanded,
    chol: BandCholesky,
}

impl BandedMetric {
    /// The metric of `m`, or `None` if `m` is not positive definite.
    pub fn new(m: SymBanded) -> Option<Self> {
        let chol = m.cholesky()?;
        Some(BandedMetric { m, chol })
    }

    /// The Euclidean metric on `dim` coordinates in banded form (`M = I`).
    #[allow(clippy::expect_used, reason = "the identity is positive definite")]
    pub fn identity(dim: usize) -> Self {
        let mut m = SymBanded::zeros(dim, 0);
        m.add_diagonal(1.0);
        BandedMetric::new(m).expect("the identity is positive definite")
    }

    /// The matrix `M`.
    pub fn matrix(&self) -> &SymBanded {
        &self.m
    }
}

impl Metric for BandedMetric {
    fn dot(&self, a: &[f64], b: &[f64]) -> f64 {
        self.m.bilinear(a, b)
    }

    fn raise_into(&self, g: &[f64], out: &mut [f64]) {
        out.copy_from_slice(g);
        self.chol.solve_in_place(out);
    }

    fn lower_into(&self, a: &[f64], out: &mut [f64]) {
        self.m.mul_vec_into(a, out);
    }

    fn banded(&self, _dim: usize) -> SymBanded {
        self.m.clone()
    }
}
