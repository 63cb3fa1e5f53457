//! The saddle check: the Hessian at the climbing image must have exactly one
//! negative eigenvalue; its eigenvector (in the band's metric) is the unstable mode.

use super::metric::Metric;
use crate::landscape::Landscape;
use nalgebra::DMatrix;

/// What the Hessian says about a band's highest image.
#[derive(Clone, Debug)]
pub struct Saddle {
    pub image: usize,
    pub energy: f64,
    /// Euclidean norm of the energy gradient there.
    pub gradient_norm: f64,
    /// Eigenvalues of `H v = λ M v`, ascending (their signs are those of `H`'s).
    pub eigenvalues: Vec<f64>,
    /// How many are negative.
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

/// The generalized eigenproblem `H v = λ M v` at `x` (dense: done once per band).
pub fn analyse<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    x: &[f64],
    image: usize,
) -> Option<Saddle> {
    let (energy, g, h) = landscape.hessian(x)?;
    let n = x.len();
    let l = metric.matrix(n).cholesky()?.l();
    let linv = l.clone().try_inverse()?;
    let a = &linv * h.to_dense() * linv.transpose();
    let a = (&a + a.transpose()) * 0.5;
    let eig = a.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let eigenvalues: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let w = eig.eigenvectors.column(order[0]).into_owned();
    let v: DMatrix<f64> = linv.transpose() * DMatrix::from_column_slice(n, 1, w.as_slice());
    let mut mode: Vec<f64> = v.iter().cloned().collect();
    let mn = metric.norm(&mode);
    // A sign convention: the largest component positive.
    let big = mode
        .iter()
        .cloned()
        .fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
    mode.iter_mut().for_each(|x| *x *= big.signum() / mn);
    Some(Saddle {
        image,
        energy,
        gradient_norm: g.iter().map(|x| x * x).sum::<f64>().sqrt(),
        negative: eigenvalues.iter().filter(|e| **e < 0.0).count(),
        eigenvalues,
        unstable_mode: mode,
    })
}
