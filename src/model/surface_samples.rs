//! A state of the surface model ([`crate::model::surface`]) sampled for
//! output: the fields `r, ψ, z`, the six strains and the energy density on a
//! uniform `(v, u)` grid (both ends of `u` included, as the axisymmetric
//! samples' surface grid), the 3-D surface there, and the energy's six
//! terms integrated on the model's own rule.

use crate::error::{Error, Result};
use crate::model::surface::SurfaceModel;
use crate::physics::energy;
use crate::physics::surface::{self, JET};
use crate::scene::Scene;

/// A surface state sampled on `n_v × n_u` points: every array row-major on
/// `(v, u)`, `[i n_u + j]` at `(u_j, v_i)`.
#[derive(Clone, Debug)]
pub struct SurfaceSamples {
    /// `v_i = L0 · i/(n_v − 1)`.
    pub v: Vec<f64>,
    /// `u_j = 2πR0 · j/(n_u − 1)`: the first and last columns coincide.
    pub u: Vec<f64>,
    /// `r, ψ, z` (length, rad, length).
    pub fields: [Vec<f64>; 3],
    /// The strains of MODEL.md §2 in [`crate::physics::strain::Strains::to_array`]
    /// order (`λ_rod, λ_con, κ1, κ2, τ, κ_con`).
    pub strains: [Vec<f64>; 6],
    /// The energy density `w` (energy per unit reference area, without `ρ`).
    pub density: Vec<f64>,
    /// The surface points `x(u_j, v_i) = (r cos θ, r sin θ, z)`, `θ = u/R0 +
    /// ψ`: `[(i n_u + j) · 3 + c]`.
    pub points: Vec<f64>,
}

/// Samples the state `x` of `surface` on `nv × nu` points (each at least 2).
/// Refused, naming the place, where the surface is singular at a sample.
pub fn sample(
    scene: &Scene,
    surface: &SurfaceModel,
    x: &[f64],
    nv: usize,
    nu: usize,
) -> Result<SurfaceSamples> {
    if nv < 2 || nu < 2 {
        return Err(Error::Refused(
            "a surface is sampled on at least 2 × 2 points".into(),
        ));
    }
    let v: Vec<f64> = (0..nv)
        .map(|i| scene.l0 * i as f64 / (nv - 1) as f64)
        .collect();
    let u: Vec<f64> = (0..nu)
        .map(|j| 2.0 * std::f64::consts::PI * scene.r0 * j as f64 / (nu - 1) as f64)
        .collect();
    let n = nv * nu;
    let mut fields: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
    let mut strains: [Vec<f64>; 6] = std::array::from_fn(|_| Vec::with_capacity(n));
    let mut density = Vec::with_capacity(n);
    let mut points = Vec::with_capacity(3 * n);
    for &vi in &v {
        for &uj in &u {
            let y: [f64; JET] = surface.jet_at(x, uj, vi);
            let forms = surface::forms(&y, scene.r0).ok_or_else(|| {
                Error::Shape(format!(
                    "the surface is singular at u = {uj:.4}, v = {vi:.4}"
                ))
            })?;
            let (r, psi, z) = (
                y[surface::index(0, surface::VALUE)],
                y[surface::index(1, surface::VALUE)],
                y[surface::index(2, surface::VALUE)],
            );
            for (f, value) in fields.iter_mut().zip([r, psi, z]) {
                f.push(value);
            }
            for (k, s) in strains.iter_mut().enumerate() {
                s.push(forms.strain(k));
            }
            density.push(energy::density(
                &forms,
                &scene.moduli,
                &scene.spontaneous_around(uj, vi),
            ));
            let theta = uj / scene.r0 + psi;
            points.extend_from_slice(&[r * theta.cos(), r * theta.sin(), z]);
        }
    }
    Ok(SurfaceSamples {
        v,
        u,
        fields,
        strains,
        density,
        points,
    })
}

/// The energy's six terms (energy units; they sum to the energy) of the
/// state `x` on the model's own rule, `ρ Σ_k w_k terms(y_k)`, or `None` where
/// the surface is singular at a quadrature point.
pub fn breakdown(surface: &SurfaceModel, x: &[f64]) -> Option<[f64; 6]> {
    let l = &surface.landscape;
    let d = &l.density;
    let mut out = [0.0; 6];
    for (k, y) in l.jets(x).iter().enumerate() {
        let forms = surface::forms(y, d.r0)?;
        let terms = energy::terms(&forms, &d.moduli, &d.spontaneous[k]);
        let w = l.prefactor * l.weight(k);
        for (o, t) in out.iter_mut().zip(terms) {
            *o += w * t;
        }
    }
    Some(out)
}
