//! Locking-free stretching (B-bar): the stretching strains `ε_rod = λ_rod − 1`
//! and `ε_con = λ_con − 1` enter the energy only through their moments against
//! the B-splines of one degree lower on the same knots,
//! `b_i = ∫ N_i^{p−1} ε dv`, as `½ K bᵀ A b` with `A ≈ G⁻¹` (`G` the Gram matrix
//! of the `N_i^{p−1}`), instead of `½ K ∫ ε² dv` at every Gauss point.
//!
//! Why: with the standard form a stiff `K` asks both strains to vanish at every
//! Gauss point, `2q` constraints per span against the three coefficients a span
//! adds (one per field), and the discrete minimum locks (its energy at `K = 1e8`,
//! `n = 16` is twice the limit's). In the limit `K → ∞` this form asks only
//! `b = 0`: `Π ε = 0` for the L² projection `Π` onto the splines of degree `p −
//! 1`, two constraints per span for three fields, as in the continuum (the
//! mixed, Hellinger–Reissner form with the stress in that space, statically
//! condensed).
//!
//! `A = D⁻¹ (2I − G D⁻¹)` with `D = diag(∫ N_i)` is one Newton–Schulz step
//! toward `G⁻¹` (Nguyen et al. 2024 project with approximate dual splines for
//! the same reason): banded (half-bandwidth `p − 1`) where `G⁻¹` is dense, and
//! positive definite because `D⁻¹G` has its eigenvalues in `(0, 1]` (its rows
//! are non-negative and sum to 1). Then `G⁻¹ − A = G⁻¹(I − G D⁻¹)²`; `I − G
//! D⁻¹` is an `O(h²)` smoothing residual on smooth strains inside, but only
//! `O(h)` at the clamped ends, so `bᵀAb` approaches `bᵀG⁻¹b = ∫(Πε)²` at third
//! order (tested), one below the order `2(p − 1)` of the cubic energy: at
//! moderate `K` this form is less accurate than the standard one, which is
//! therefore the default. The Hessian couples coefficients `3p − 2` apart (`p`
//! in the standard form).

use crate::discretization::bspline::{Basis, Knots};
use crate::numerics::banded::SymBanded;

/// The approximate projection of the stretching strains (see the module docs).
#[derive(Clone, Debug)]
pub struct StretchProjection {
    /// `[K_rod, K_con]`; the term of a zero modulus is not evaluated.
    pub moduli: [f64; 2],
    /// Number of splines of degree `p − 1`.
    pub splines: usize,
    /// Index of the first of the `p` splines of degree `p − 1` that are non-zero at
    /// each quadrature point.
    pub first: Vec<usize>,
    /// `values[k p + a]`: spline `first[k] + a` of degree `p − 1` at point `k`.
    pub values: Vec<f64>,
    /// `A = D⁻¹ (2I − G D⁻¹)`, half-bandwidth `p − 1`.
    pub a: SymBanded,
    /// `reach[i]`: the first and last coefficient (of degree `p`) whose basis
    /// function overlaps spline `i`.
    pub reach: Vec<(usize, usize)>,
    /// The largest distance of two coefficients (of degree `p`) that the energy
    /// couples: through `A_ij ≠ 0`, `|i − j| ≤ p − 1`.
    pub coupling: usize,
}

impl StretchProjection {
    /// The projection on the knots of `basis` (degree `p ≥ 3`, so that the
    /// splines of degree `p − 1 ≥ 2` are continuous), for the moduli `[K_rod,
    /// K_con]`. The quadrature is exact for `G` when `q ≥ p`.
    pub fn new(basis: &Basis, moduli: [f64; 2]) -> Self {
        let p = basis.degree();
        let low = Knots::from_interior(p - 1, basis.knots.length(), basis.knots.interior());
        let splines = low.n();
        let mut first = Vec::with_capacity(basis.points());
        let mut values = Vec::with_capacity(basis.points() * p);
        for &v in &basis.v {
            let s = low.span(v);
            first.push(s - (p - 1));
            values.extend_from_slice(&low.basis_derivatives(s, v)[0]);
        }
        let mut reach = vec![(usize::MAX, 0); splines];
        for k in 0..basis.points() {
            for a in 0..p {
                let r = &mut reach[first[k] + a];
                r.0 = r.0.min(basis.first[k]);
                r.1 = r.1.max(basis.first[k] + p);
            }
        }
        let mut g = SymBanded::zeros(splines, p - 1);
        let mut d = vec![0.0; splines];
        for k in 0..basis.points() {
            let nk = &values[k * p..(k + 1) * p];
            for a in 0..p {
                d[first[k] + a] += basis.weight[k] * nk[a];
                for b in a..p {
                    g.add(first[k] + a, first[k] + b, basis.weight[k] * nk[a] * nk[b]);
                }
            }
        }
        let mut a = SymBanded::zeros(splines, p - 1);
        for i in 0..splines {
            a.add(i, i, 2.0 / d[i]);
            for j in i..(i + p).min(splines) {
                a.add(i, j, -g.get(i, j) / (d[i] * d[j]));
            }
        }
        let coupling = (0..splines)
            .flat_map(|i| (i..(i + p).min(splines)).map(move |j| (i, j)))
            .map(|(i, j)| {
                let ((lo_i, hi_i), (lo_j, hi_j)) = (reach[i], reach[j]);
                hi_i.max(hi_j) - lo_i.min(lo_j)
            })
            .max()
            .unwrap_or(0);
        StretchProjection {
            moduli,
            splines,
            first,
            values,
            a,
            reach,
            coupling,
        }
    }

    /// The splines of degree `p − 1` that are non-zero at point `k`.
    pub fn at(&self, k: usize) -> &[f64] {
        let p = self.values.len() / self.first.len();
        &self.values[k * p..(k + 1) * p]
    }

    /// The moments `b_i = Σ_k w_k N_i(v_k) ε_k` of the strain `eps` at every point.
    pub fn moments(&self, weight: &[f64], eps: &[f64]) -> Vec<f64> {
        let mut b = vec![0.0; self.splines];
        for (k, e) in eps.iter().enumerate() {
            for (a, n) in self.at(k).iter().enumerate() {
                b[self.first[k] + a] += weight[k] * n * e;
            }
        }
        b
    }

    /// `ε̂_k = Σ_i N_i(v_k) (A b)_i` at every point, for the moments `b`: the
    /// strain the energy's first variation sees (`δ(½ bᵀAb) = Σ_k w_k ε̂_k δε_k`).
    pub fn smoothed(&self, b: &[f64]) -> Vec<f64> {
        let ab = self.a.mul_vec(b);
        (0..self.first.len())
            .map(|k| {
                self.at(k)
                    .iter()
                    .enumerate()
                    .map(|(a, n)| n * ab[self.first[k] + a])
                    .sum()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `A` is positive definite and close to `G⁻¹`: on smooth moments the
    /// energy `bᵀAb` converges to `bᵀG⁻¹b = ∫(Πε)²` at third order (the ends'
    /// one-sided averaging; fourth inside), on uniform and on graded knots.
    #[test]
    fn the_approximate_inverse_gram_converges_at_third_order() {
        for grading in [1.0, 4.0] {
            let mut errors = vec![];
            for n in [16, 32, 64, 128] {
                let basis = Basis::new(Knots::graded(n, 3, 4.0, grading), 4);
                let pr = StretchProjection::new(&basis, [1.0, 1.0]);
                assert!(
                    pr.a.clone().cholesky().is_some(),
                    "A is not positive definite"
                );
                let eps: Vec<f64> = basis.v.iter().map(|v| (0.7 * v).sin() + 0.2 * v).collect();
                let b = pr.moments(&basis.weight, &eps);
                let approx: f64 = b.iter().zip(pr.a.mul_vec(&b)).map(|(x, y)| x * y).sum();
                // the exact projection's energy, bᵀG⁻¹b, by a dense solve
                let p = 3;
                let mut g = nalgebra::DMatrix::zeros(pr.splines, pr.splines);
                for k in 0..basis.points() {
                    for a in 0..p {
                        for c in 0..p {
                            g[(pr.first[k] + a, pr.first[k] + c)] +=
                                basis.weight[k] * pr.at(k)[a] * pr.at(k)[c];
                        }
                    }
                }
                let bv = nalgebra::DVector::from_vec(b.clone());
                let exact = bv.dot(&g.lu().solve(&bv).unwrap());
                errors.push((approx - exact).abs());
            }
            let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
            println!("grading {grading}: errors {errors:?}, orders {orders:?}");
            assert!(
                orders.iter().all(|o| *o > 2.9),
                "grading {grading}: errors {errors:?}, orders {orders:?}"
            );
        }
    }
}
