//! A landscape built from a local energy density on B-spline fields: the energy
//! `prefactor · ∫₀^L w(y(v)) dv` by Gauss quadrature, where `y` is a short vector of
//! field values and derivatives at a point. Gradient and Hessian are exact: the
//! density is differentiated by forward-mode dual numbers at each Gauss point and
//! assembled through the basis functions.

use crate::banded::SymBanded;
use crate::bspline::Basis;
use crate::dofs::Dofs;
use crate::landscape::Landscape;
use crate::strain::Scalar;
use nalgebra::{Const, U1};
use num_dual::{Dual2SVec64, DualSVec64};

/// An energy density `w(y)` per unit `v`, of `M` local variables.
pub trait Density<const M: usize>: Sync {
    /// What local variable `j` is: `(field, derivative order)`, with order 0, 1 or 2.
    fn variables(&self) -> [(usize, usize); M];

    /// The density at quadrature point `point` for local values `y`, or `None` where
    /// the shape is not admissible there.
    fn eval<T: Scalar>(&self, point: usize, y: [T; M]) -> Option<T>;
}

/// The landscape of the free spline coefficients under a [`Density`].
#[derive(Clone, Debug)]
pub struct SplineLandscape<D, const M: usize> {
    pub basis: Basis,
    pub dofs: Dofs,
    pub density: D,
    /// Constant factor in front of the integral (`ρ · 2πR0` for the pellicle).
    pub prefactor: f64,
}

impl<D: Density<M>, const M: usize> SplineLandscape<D, M> {
    /// Half-bandwidth of the Hessian in the free ordering.
    pub fn bandwidth(&self) -> usize {
        self.dofs.fields() * (self.basis.degree() + 1) - 1
    }

    /// The local variables at every quadrature point for free coefficients `x`.
    pub fn local_values(&self, x: &[f64]) -> Vec<[f64; M]> {
        let coeffs = self.dofs.fields_of(x);
        let vars = self.density.variables();
        (0..self.basis.points())
            .map(|k| {
                let first = self.basis.first[k];
                vars.map(|(f, d)| {
                    self.basis
                        .at(d, k)
                        .iter()
                        .enumerate()
                        .map(|(a, b)| b * coeffs[f][first + a])
                        .sum()
                })
            })
            .collect()
    }

    /// The energy of each quadrature point, `prefactor · weight · w` (energy units;
    /// their sum is the energy), or `None` where the shape is inadmissible.
    pub fn point_energies(&self, x: &[f64]) -> Option<Vec<f64>> {
        self.local_values(x)
            .into_iter()
            .enumerate()
            .map(|(k, y)| {
                Some(self.prefactor * self.basis.weight[k] * self.density.eval::<f64>(k, y)?)
            })
            .collect()
    }

    /// Free index of the local coefficient `a` of field `f` at point `k`.
    fn free_index(&self, k: usize, f: usize, a: usize) -> Option<usize> {
        self.dofs.index(self.basis.first[k] + a, f)
    }
}

impl<D: Density<M>, const M: usize> Landscape for SplineLandscape<D, M> {
    fn dim(&self) -> usize {
        self.dofs.free()
    }

    fn energy(&self, x: &[f64]) -> Option<f64> {
        let mut total = 0.0;
        for (k, y) in self.local_values(x).into_iter().enumerate() {
            total += self.basis.weight[k] * self.density.eval::<f64>(k, y)?;
        }
        let e = self.prefactor * total;
        e.is_finite().then_some(e)
    }

    fn gradient(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
        let vars = self.density.variables();
        let m = self.basis.degree() + 1;
        let mut grad = vec![0.0; self.dim()];
        let mut total = 0.0;
        for (k, y) in self.local_values(x).into_iter().enumerate() {
            let yd: [DualSVec64<M>; M] =
                std::array::from_fn(|j| DualSVec64::from_re(y[j]).derivative(j));
            let w = self.density.eval(k, yd)?;
            let wk = self.basis.weight[k] * self.prefactor;
            total += self.basis.weight[k] * w.re;
            let g = w.eps.unwrap_generic(Const::<M>, U1);
            for (j, &(f, d)) in vars.iter().enumerate() {
                let bj = self.basis.at(d, k);
                for a in 0..m {
                    if let Some(i) = self.free_index(k, f, a) {
                        grad[i] += wk * bj[a] * g[j];
                    }
                }
            }
        }
        let e = self.prefactor * total;
        (e.is_finite() && grad.iter().all(|g| g.is_finite())).then_some((e, grad))
    }

    fn hessian(&self, x: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
        let vars = self.density.variables();
        let fields = self.dofs.fields();
        let m = self.basis.degree() + 1;
        let nloc = fields * m;
        let mut grad = vec![0.0; self.dim()];
        let mut hess = SymBanded::zeros(self.dim(), self.bandwidth());
        let mut total = 0.0;
        // b[j][(f, a)]: d y_j / d c_(f, a) at the current point.
        let mut b = vec![0.0; M * nloc];
        let mut hloc = vec![0.0; nloc * nloc];
        let mut hb = vec![0.0; M * nloc];
        for (k, y) in self.local_values(x).into_iter().enumerate() {
            let yd: [Dual2SVec64<M>; M] =
                std::array::from_fn(|j| Dual2SVec64::from_re(y[j]).derivative(j));
            let w = self.density.eval(k, yd)?;
            let wk = self.basis.weight[k] * self.prefactor;
            total += self.basis.weight[k] * w.re;
            let g = w.v1.unwrap_generic(U1, Const::<M>);
            let h = w.v2.unwrap_generic(Const::<M>, Const::<M>);
            b.iter_mut().for_each(|v| *v = 0.0);
            for (j, &(f, d)) in vars.iter().enumerate() {
                let bj = self.basis.at(d, k);
                for a in 0..m {
                    b[j * nloc + f * m + a] = bj[a];
                }
            }
            // gradient: Bᵀ g
            for (j, gj) in g.iter().enumerate() {
                for (al, bja) in b[j * nloc..(j + 1) * nloc].iter().enumerate() {
                    if *bja != 0.0 {
                        if let Some(i) = self.free_index(k, al / m, al % m) {
                            grad[i] += wk * bja * gj;
                        }
                    }
                }
            }
            // Hessian: Bᵀ H B
            for j in 0..M {
                for al in 0..nloc {
                    hb[j * nloc + al] = (0..M).map(|l| h[(j, l)] * b[l * nloc + al]).sum();
                }
            }
            for al in 0..nloc {
                for be in 0..nloc {
                    hloc[al * nloc + be] =
                        (0..M).map(|j| b[j * nloc + al] * hb[j * nloc + be]).sum();
                }
            }
            for al in 0..nloc {
                let Some(i) = self.free_index(k, al / m, al % m) else {
                    continue;
                };
                for be in 0..nloc {
                    let Some(i2) = self.free_index(k, be / m, be % m) else {
                        continue;
                    };
                    if i <= i2 && hloc[al * nloc + be] != 0.0 {
                        hess.add(i, i2, wk * hloc[al * nloc + be]);
                    }
                }
            }
        }
        let e = self.prefactor * total;
        (e.is_finite() && grad.iter().all(|g| g.is_finite()) && hess.is_finite())
            .then_some((e, grad, hess))
    }
}
