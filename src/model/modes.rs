//! Fourier mode blocks of the full model's second variation at an axisymmetric
//! state (MODEL.md §7): the exact Hessian of `Π` on the perturbation
//! `δf(u, v) = a_f(v) cos(m u/R0) + b_f(v) sin(m u/R0)` (`f = r, ψ, z`), with
//! `a_f, b_f` splines on the fields' knots, on the coefficients the ends leave
//! free; its metric (the surface's L² metric averaged over `u`), inertia and
//! lowest eigenpairs.
//!
//! The general density's jet is linear in the perturbation, so the second
//! variation is `ρ ∫∫ δJᵀ H_w δJ du dv` with `H_w` the general density's
//! Hessian by its 18-jet at the state ([`crate::physics::surface`]), which does
//! not depend on `u`. With `k = m/R0`, `c = cos(ku)`, `s = sin(ku)`, the
//! perturbation's jet is `δJ = c P + s Q` with, per field,
//!
//! | entry | `P` | `Q` |
//! |---|---|---|
//! | value | `a` | `b` |
//! | `∂u` | `k b` | `−k a` |
//! | `∂v` | `a'` | `b'` |
//! | `∂uu` | `−k² a` | `−k² b` |
//! | `∂uv` | `k b'` | `−k a'` |
//! | `∂vv` | `a''` | `b''` |
//!
//! and `∫ c² du = ∫ s² du = πR0`, `∫ cs du = 0` over a period (`m ≥ 1`), so
//! the `u` integral is exact: `ρ πR0 ∫ (PᵀH_wP + QᵀH_wQ) dv`, by the Gauss
//! rule of the model in `v`. For `m = 0` the perturbation is `a` alone and the
//! factor is `ρ 2πR0`: today's axisymmetric Hessian. The form is unchanged by
//! `(a, b) → (b, −a)` (a shift by a quarter wavelength), so for `m ≥ 1` every
//! eigenvalue comes twice. Unknowns are ordered per B-spline index
//! (`a_r, a_ψ, a_z, b_r, b_ψ, b_z` for `m ≥ 1`; `a_r, a_ψ, a_z` for `m = 0`,
//! the landscape's own order), so the half-bandwidth is `6(p + 1) − 1`, about
//! twice the axisymmetric Hessian's.

use crate::discretization::bspline::Basis;
use crate::discretization::dofs::Dofs;
use crate::error::{Error, Result};
use crate::model::full::FullModel;
use crate::model::Model;
use crate::numerics::banded::SymBanded;
use crate::numerics::lanczos;
use crate::numerics::landscape::Landscape;
use crate::numerics::slicing::{self, Mode};
use crate::physics::strain::Jet;
use crate::physics::surface::{self, DU, DUU, DUV, DV, DVV, JET, VALUE};

/// How the slicing of a block of `m ≥ 1` groups its pairs: a bracket of
/// relative width 1e-3, 6 steps of block inverse iteration
/// ([`slicing::lowest_modes_grouped`]).
const GROUPS: (f64, usize) = (1e-2, 8);

/// The general density's Hessian at every quadrature point of an axisymmetric
/// state of the full model, from which the block of any mode is assembled.
#[derive(Clone, Debug)]
pub struct ModeBlocks {
    basis: Basis,
    /// The model's free coefficients (which `(i, f)` the ends fix).
    dofs: Dofs,
    r0: f64,
    /// `ρ`: the energy is `ρ ∫∫ w du dv`.
    rho: f64,
    /// `H_w` by the 18-jet at each quadrature point.
    hessians: Vec<[[f64; JET]; JET]>,
}

/// The block of one mode: its Hessian and metric on the free unknowns, and
/// which those are.
#[derive(Clone, Debug)]
pub struct ModeBlock {
    /// The mode number `m ≥ 0`.
    pub m: usize,
    /// The unknowns `(i, φ)`: B-spline index `i`, `φ = f` for `a_f` and (for
    /// `m ≥ 1`) `φ = 3 + f` for `b_f`; those at a fixed coefficient of field
    /// `f` are fixed (at zero).
    pub dofs: Dofs,
    /// The second variation (energy units per squared coefficient): `δᵀ H δ`
    /// is `d²Π/dε²` along `ε δ`.
    pub hessian: SymBanded,
    /// The L² metric of the surface averaged over `u`,
    /// `(1/2πR0) ∫∫ (δr² + R0² δψ² + δz²) du dv` (length³ per squared
    /// coefficient): [`Model::l2_metric`] for `m = 0`, half of it on `a` and
    /// on `b` for `m ≥ 1`.
    pub metric: SymBanded,
}

/// A perturbation of mode `m` as full coefficient arrays of each field `r, ψ,
/// z` (zero at the coefficients the ends fix): `δf = a_f cos(mu/R0) + b_f
/// sin(mu/R0)`; `b` is zero for `m = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeShape {
    pub a: [Vec<f64>; 3],
    pub b: [Vec<f64>; 3],
}

/// An eigenpair of a mode block: `H v = λ M v`, `vᵀ M v = 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeVector {
    /// The eigenvalue (energy per length³: the block's over its metric's units).
    pub lambda: f64,
    pub shape: ModeShape,
}

impl ModeBlocks {
    /// The general density's Hessian at the quadrature points of the
    /// axisymmetric state `x` (free coefficients of `model`; a height
    /// constraint's multiplier term `μ z'`, which only the reduced model's
    /// jobs add, is linear and would add nothing). Refused by name
    /// for the reduced model (the kinematics of a shear `γ(u, v)` is not
    /// derived) and for projected stretching (its moments along `v` at each
    /// `u` are not implemented), and where `x` does not fit or is singular.
    pub fn new(model: &Model, x: &[f64]) -> Result<Self> {
        let full = full_of(model)?;
        if x.len() != full.dim() {
            return Err(Error::Refused(format!(
                "the state has {} coefficients, the scene's model {}: it belongs to another scene",
                x.len(),
                full.dim()
            )));
        }
        let d = &full.density;
        let mut hessians = Vec::with_capacity(full.basis.points());
        for (k, y) in full.local_values(x).into_iter().enumerate() {
            let jet = surface::axisymmetric(&Jet::from_array(y));
            let (_, _, h) = surface::density_hessian(&jet, d.r0, &d.moduli, &d.spontaneous[k])
                .ok_or_else(|| {
                    Error::Shape(format!(
                        "the state is singular at v = {} (r ≤ 0 or r'² + z'² = 0)",
                        full.basis.v[k]
                    ))
                })?;
            hessians.push(h);
        }
        Ok(ModeBlocks {
            basis: full.basis.clone(),
            dofs: full.dofs.clone(),
            r0: d.r0,
            rho: full.prefactor / (2.0 * std::f64::consts::PI * d.r0),
            hessians,
        })
    }

    /// Unknowns per B-spline index of mode `m`: `a` (3) for `m = 0`, `a` and `b` (6) otherwise.
    pub fn unknowns(m: usize) -> usize {
        if m == 0 {
            3
        } else {
            6
        }
    }

    /// The block of mode `m`.
    pub fn block(&self, m: usize) -> ModeBlock {
        let u = Self::unknowns(m);
        let (n, p) = (self.basis.n(), self.basis.degree());
        let dofs = Dofs::new(n, u, |i, phi| self.dofs.is_fixed(i, phi % 3).then_some(0.0));
        let kd = u * (p + 1) - 1;
        let mut full = SymBanded::zeros(n * u, kd);
        let nloc = u * (p + 1);
        let mut local = vec![0.0; nloc * nloc];
        // g[(φ, d), (b, χ)] = Σ_e hy[(φ, d), (χ, e)] N_b^(e)
        let mut g = vec![0.0; 3 * u * nloc];
        for k in 0..self.basis.points() {
            let hy = self.local_hessian(m, k);
            g.iter_mut().for_each(|x| *x = 0.0);
            for row in 0..3 * u {
                let out = &mut g[row * nloc..(row + 1) * nloc];
                for chi in 0..u {
                    for e in 0..3 {
                        let h = hy[row * 18 + chi * 3 + e];
                        if h != 0.0 {
                            for (b, y) in self.basis.at(e, k).iter().enumerate() {
                                out[b * u + chi] += h * y;
                            }
                        }
                    }
                }
            }
            // local[(a, φ), (b, χ)] = Σ_d N_a^(d) g[(φ, d), (b, χ)]
            local.iter_mut().for_each(|x| *x = 0.0);
            for phi in 0..u {
                for d in 0..3 {
                    let from = &g[(phi * 3 + d) * nloc..(phi * 3 + d + 1) * nloc];
                    for (a, x) in self.basis.at(d, k).iter().enumerate() {
                        let row = &mut local[(a * u + phi) * nloc..(a * u + phi + 1) * nloc];
                        row.iter_mut().zip(from).for_each(|(r, f)| *r += x * f);
                    }
                }
            }
            let first = self.basis.first[k] * u;
            for s in 0..nloc {
                let row = full.upper_row_mut(first + s);
                for t in s..nloc {
                    row[t - s] += local[s * nloc + t];
                }
            }
        }
        let mut hessian = SymBanded::zeros(dofs.free(), kd);
        dofs.free_band(&full, &mut hessian);
        let metric = self.metric(m, &dofs, kd);
        ModeBlock {
            m,
            dofs,
            hessian,
            metric,
        }
    }

    /// The Hessian of mode `m` by the local variables `(φ, d)` at point `k`
    /// (`18 × 18`, row-major, index `φ · 3 + d`: unknown `φ`, derivative
    /// order `d` in `v`), times the point's weight and the `u` integral's
    /// factor: `ρ πR0 w_k (L_Pᵀ H_w L_P + L_Qᵀ H_w L_Q)`, or `ρ 2πR0 w_k L_Pᵀ
    /// H_w L_P` for `m = 0` (where `L_P` then reads `a` alone).
    fn local_hessian(&self, m: usize, k: usize) -> [f64; 18 * 18] {
        let kk = m as f64 / self.r0;
        let pi = std::f64::consts::PI;
        let factor =
            self.rho * self.basis.weight[k] * if m == 0 { 2.0 } else { 1.0 } * pi * self.r0;
        let h = &self.hessians[k];
        let mut out = [0.0; 18 * 18];
        let parts: &[[(usize, f64); JET]] = &[cos_part(kk), sin_part(kk)];
        let parts = if m == 0 { &parts[..1] } else { parts };
        for part in parts {
            for (i, &(p, ci)) in part.iter().enumerate() {
                if ci == 0.0 {
                    continue;
                }
                for (j, &(q, cj)) in part.iter().enumerate() {
                    if cj != 0.0 {
                        out[p * 18 + q] += factor * ci * cj * h[i][j];
                    }
                }
            }
        }
        out
    }

    /// The u-averaged L² metric of mode `m` on the free unknowns `dofs`, with
    /// half-bandwidth `kd`.
    fn metric(&self, m: usize, dofs: &Dofs, kd: usize) -> SymBanded {
        let gram = self.basis.gram();
        let p = self.basis.degree();
        let average = if m == 0 { 1.0 } else { 0.5 };
        let weights = [1.0, self.r0 * self.r0, 1.0];
        let mut out = SymBanded::zeros(dofs.free(), kd);
        for i in 0..self.basis.n() {
            for j in i..(i + p + 1).min(self.basis.n()) {
                for phi in 0..dofs.fields() {
                    if let (Some(a), Some(b)) = (dofs.index(i, phi), dofs.index(j, phi)) {
                        out.add(a, b, average * weights[phi % 3] * gram.get(i, j));
                    }
                }
            }
        }
        out
    }
}

/// Where each entry of the 18-jet of `c P + s Q` comes from in `P` (the
/// cosine part): `(local variable φ · 3 + d, coefficient)`, with `k = m/R0`.
fn cos_part(k: f64) -> [(usize, f64); JET] {
    let mut out = [(0, 0.0); JET];
    for f in 0..3 {
        let (a, b) = (f * 3, (3 + f) * 3);
        out[surface::index(f, VALUE)] = (a, 1.0);
        out[surface::index(f, DU)] = (b, k);
        out[surface::index(f, DV)] = (a + 1, 1.0);
        out[surface::index(f, DUU)] = (a, -k * k);
        out[surface::index(f, DUV)] = (b + 1, k);
        out[surface::index(f, DVV)] = (a + 2, 1.0);
    }
    out
}

/// As [`cos_part`] for `Q` (the sine part).
fn sin_part(k: f64) -> [(usize, f64); JET] {
    let mut out = [(0, 0.0); JET];
    for f in 0..3 {
        let (a, b) = (f * 3, (3 + f) * 3);
        out[surface::index(f, VALUE)] = (b, 1.0);
        out[surface::index(f, DU)] = (a, -k);
        out[surface::index(f, DV)] = (b + 1, 1.0);
        out[surface::index(f, DUU)] = (b, -k * k);
        out[surface::index(f, DUV)] = (a + 1, -k);
        out[surface::index(f, DVV)] = (b + 2, 1.0);
    }
    out
}

/// The full model of `model`, or the refusal of the reduced model and of
/// projected stretching by name.
pub fn full_of(model: &Model) -> Result<&FullModel> {
    match model {
        Model::Reduced(_) => Err(Error::Scene {
            file: "the scene".into(),
            key: "model".into(),
            reason: "mode blocks (stability against non-axisymmetric shapes) exist for the full model only: the reduced model's kinematics of a shear γ(u, v) is not derived".into(),
        }),
        Model::Full(m) if m.projection.is_some() => Err(Error::Scene {
            file: "the scene".into(),
            key: "discretization.stretching".into(),
            reason: "mode blocks (stability against non-axisymmetric shapes) are not implemented for \"projected\" stretching (its strains' moments along v at every u): use \"standard\" for the check".into(),
        }),
        Model::Full(m) => Ok(m),
    }
}

impl ModeBlock {
    /// The number of negative eigenvalues of the block (Sylvester's inertia
    /// of its `LDLᵀ` factorization; each pair counted twice for `m ≥ 1`), or
    /// `None` where a pivot is not finite.
    pub fn negative(&self) -> Option<usize> {
        self.hessian.count_below(&self.metric, 0.0)
    }

    /// The `k` lowest eigenpairs of `H v = λ M v` (fewer where there are
    /// fewer unknowns), ascending, M-orthonormal, or `None` where that fails
    /// (non-finite entries). Where the block is positive definite, by block
    /// Lanczos on its shift-inverted pencil ([`lanczos::lowest_modes`]: one
    /// factorization, certified by an inertia count); else, or where that
    /// does not answer, by spectrum slicing. For `m ≥ 1`, whose
    /// eigenvalues come in pairs, a bracket narrower than 1e-3 (relative) is
    /// refined as one group by 6 steps of block inverse iteration
    /// ([`slicing::lowest_modes_grouped`]) instead of being bisected to the
    /// rounding of a pair.
    pub fn lowest(&self, k: usize) -> Option<Vec<Mode>> {
        if self.hessian.n() == 0 {
            return Some(vec![]);
        }
        let resolution = slicing::resolution(&self.hessian, &self.metric);
        // a stable block: one factorization and a Krylov basis, certified by
        // an inertia count (where that does not answer, spectrum slicing)
        if let Some(modes) = lanczos::lowest_modes(&self.hessian, &self.metric, k, resolution) {
            return Some(modes);
        }
        if self.m == 0 {
            slicing::lowest_modes(&self.hessian, &self.metric, k, resolution)
        } else {
            slicing::lowest_modes_grouped(&self.hessian, &self.metric, k, resolution, GROUPS)
        }
    }

    /// The perturbation of the free unknowns `v` as full coefficient arrays.
    pub fn shape(&self, v: &[f64]) -> ModeShape {
        let n = self.dofs.n();
        let field = |phi: usize| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    if phi >= self.dofs.fields() {
                        return 0.0;
                    }
                    self.dofs.index(i, phi).map_or(0.0, |j| v[j])
                })
                .collect()
        };
        ModeShape {
            a: [field(0), field(1), field(2)],
            b: [field(3), field(4), field(5)],
        }
    }

    /// The free unknowns of the perturbation `shape` (its entries at fixed
    /// coefficients are ignored; `b` is ignored for `m = 0`).
    pub fn free_of(&self, shape: &ModeShape) -> Vec<f64> {
        let mut coeffs = shape.a.to_vec();
        if self.dofs.fields() == 6 {
            coeffs.extend(shape.b.iter().cloned());
        }
        self.dofs.free_of(&coeffs)
    }

    /// The eigenpair `mode` as a [`ModeVector`].
    pub fn vector(&self, mode: &Mode) -> ModeVector {
        ModeVector {
            lambda: mode.lambda,
            shape: self.shape(&mode.v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `P` and `Q` are exchanged by `(a, b) → (b, −a)`: `Q(a, b) = P(b, −a)`.
    #[test]
    fn the_sine_part_is_the_cosine_part_of_the_shifted_mode() {
        let k = 1.7;
        let y: [f64; 18] = std::array::from_fn(|i| (i as f64 * 0.37).sin());
        // (a, b) → (b, −a): local variable φ·3 + d of a ↔ (3 + φ)·3 + d of b
        let swap: [f64; 18] = std::array::from_fn(|i| if i < 9 { y[i + 9] } else { -y[i - 9] });
        let apply = |part: [(usize, f64); 18], y: &[f64; 18]| -> [f64; 18] {
            part.map(|(src, c)| c * y[src])
        };
        assert_eq!(apply(sin_part(k), &y), apply(cos_part(k), &swap));
    }
}
