//! A linear subspace of the free coordinates spanned by single coordinates and
//! antisymmetric pairs, `x = P y`, and a landscape restricted to it: `E(P y)`, its
//! gradient `Pᵀ∇E` and Hessian `Pᵀ H P`, still banded.
//!
//! Used for the reduced model's preset c: on a knot vector symmetric about `L0/2`
//! the shears antisymmetric about the middle, `γ(L0 − v) = −γ(v)`, have
//! `ψ' = γ/(R0(1+γ²))` odd about the middle and so the end rotation `ψ(L0) = 0`
//! without a constraint (the fixed points of a symmetry of the energy; see
//! [`crate::jobs::inextensible`]).

use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::BandedMetric;

/// `x = P y`: coordinate `k` of `y` sets `x[i] = y[k]` and, if it has a partner
/// `j`, `x[j] = −y[k]`; coordinates of `x` in no column are 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Fold {
    dim: usize,
    columns: Vec<(usize, Option<usize>)>,
}

impl Fold {
    /// The whole space of `dim` coordinates (`P = I`).
    pub fn identity(dim: usize) -> Self {
        Fold {
            dim,
            columns: (0..dim).map(|i| (i, None)).collect(),
        }
    }

    /// The vectors of `dim` coordinates with `x[dim − 1 − i] = −x[i]`: pairs
    /// `(i, dim − 1 − i)` for `i < dim/2` (a middle coordinate of odd `dim` is 0).
    pub fn antisymmetric(dim: usize) -> Self {
        Fold {
            dim,
            columns: (0..dim / 2).map(|i| (i, Some(dim - 1 - i))).collect(),
        }
    }

    /// Whether this is the whole space.
    pub fn is_identity(&self) -> bool {
        self.columns.len() == self.dim && self.columns.iter().all(|c| c.1.is_none())
    }

    /// Coordinates of the subspace.
    pub fn sub_dim(&self) -> usize {
        self.columns.len()
    }

    /// `P y`.
    pub fn expand(&self, y: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; self.dim];
        for (&(i, j), &yk) in self.columns.iter().zip(y) {
            x[i] = yk;
            if let Some(j) = j {
                x[j] = -yk;
            }
        }
        x
    }

    /// `Pᵀ g`: the subspace's gradient of a gradient `g` of the whole space.
    pub fn restrict(&self, g: &[f64]) -> Vec<f64> {
        self.columns
            .iter()
            .map(|&(i, j)| g[i] - j.map_or(0.0, |j| g[j]))
            .collect()
    }

    /// The Euclidean projection `(PᵀP)⁻¹Pᵀ x` of `x` onto the subspace, in its coordinates.
    pub fn project(&self, x: &[f64]) -> Vec<f64> {
        self.columns
            .iter()
            .map(|&(i, j)| j.map_or(x[i], |j| 0.5 * (x[i] - x[j])))
            .collect()
    }

    /// `Pᵀ H P`, banded with `H`'s half-bandwidth (a pair `(i, dim − 1 − i)` with
    /// `i < dim/2` couples two columns only where `H` couples their first coordinates
    /// or both lie within the band of the middle, which is then within the band too).
    pub fn matrix(&self, h: &SymBanded) -> SymBanded {
        let kd = h.kd();
        let mut out = SymBanded::zeros(self.sub_dim(), kd);
        let entries = |&(i, j): &(usize, Option<usize>)| {
            std::iter::once((i, 1.0)).chain(j.map(|j| (j, -1.0)))
        };
        for (k, ck) in self.columns.iter().enumerate() {
            for l in k..self.columns.len().min(k + kd + 1) {
                let s: f64 = entries(ck)
                    .flat_map(|(a, sa)| {
                        entries(&self.columns[l]).map(move |(b, sb)| sa * sb * h.get(a, b))
                    })
                    .sum();
                if s != 0.0 {
                    out.add(k, l, s);
                }
            }
        }
        out
    }

    /// The metric `Pᵀ M P` of the subspace, or `None` if it is not positive definite.
    pub fn metric(&self, m: &BandedMetric) -> Option<BandedMetric> {
        BandedMetric::new(self.matrix(m.matrix()))
    }
}

/// `landscape` restricted to the subspace of `fold`: `y ↦ E(P y)`.
pub struct Folded<'a, L: ?Sized> {
    pub landscape: &'a L,
    pub fold: &'a Fold,
}

impl<L: Landscape + ?Sized> Landscape for Folded<'_, L> {
    fn dim(&self) -> usize {
        self.fold.sub_dim()
    }

    fn energy(&self, y: &[f64]) -> Option<f64> {
        self.landscape.energy(&self.fold.expand(y))
    }

    fn gradient(&self, y: &[f64]) -> Option<(f64, Vec<f64>)> {
        let (e, g) = self.landscape.gradient(&self.fold.expand(y))?;
        Some((e, self.fold.restrict(&g)))
    }

    fn hessian(&self, y: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
        let (e, g, h) = self.landscape.hessian(&self.fold.expand(y))?;
        Some((e, self.fold.restrict(&g), self.fold.matrix(&h)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A banded `H` with distinct entries, its fold against the dense `PᵀHP`.
    #[test]
    fn the_folded_matrix_is_pt_h_p() {
        for dim in [7usize, 8, 12, 13] {
            let kd = 3;
            let mut h = SymBanded::zeros(dim, kd);
            for i in 0..dim {
                for j in i..dim.min(i + kd + 1) {
                    h.add(i, j, 1.0 + (3 * i + 7 * j) as f64 * 0.1);
                }
            }
            for fold in [Fold::antisymmetric(dim), Fold::identity(dim)] {
                let m = fold.sub_dim();
                let mut p = nalgebra::DMatrix::<f64>::zeros(dim, m);
                for k in 0..m {
                    let mut e = vec![0.0; m];
                    e[k] = 1.0;
                    for (i, x) in fold.expand(&e).into_iter().enumerate() {
                        p[(i, k)] = x;
                    }
                }
                let dense = p.transpose() * h.to_dense() * &p;
                let folded = fold.matrix(&h).to_dense();
                assert!((dense - folded).abs().max() < 1e-12, "dim {dim}");
                // restrict is Pᵀ, project is a left inverse of P
                let g: Vec<f64> = (0..dim).map(|i| (i as f64).sin()).collect();
                let pg = p.transpose() * nalgebra::DVector::from_vec(g.clone());
                assert!(fold
                    .restrict(&g)
                    .iter()
                    .zip(pg.iter())
                    .all(|(a, b)| (a - b).abs() < 1e-14));
                let y: Vec<f64> = (0..m).map(|k| k as f64 - 1.5).collect();
                assert_eq!(fold.project(&fold.expand(&y)), y);
            }
        }
    }
}
