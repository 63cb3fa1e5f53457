//! A shape sampled for output: fields, strains and energy density on a uniform `v`
//! grid, and the 3D surface on a `(v, u)` grid.

use crate::energy;
use crate::error::{Error, Result};
use crate::full::FullModel;
use crate::scene::Scene;
use crate::strain::{Frame, Jet, Strains};

/// Sampled values of one shape.
#[derive(Clone, Debug)]
pub struct Samples {
    /// `v_i = L0 · i/(n_v − 1)`.
    pub v: Vec<f64>,
    /// `fields[f][order][i]`: field `f` (`r, ψ, z`), derivative `order` (0, 1, 2) at `v_i`.
    pub fields: [[Vec<f64>; 3]; 3],
    /// `strains[s][i]`, in the order of [`crate::strain::STRAIN_NAMES`].
    pub strains: [Vec<f64>; 6],
    /// Energy density `w(v_i)` (energy per unit reference area, without `ρ`).
    pub density: Vec<f64>,
    /// `u_j = 2πR0 · j/(n_u − 1)`: the first and last columns coincide, closing the surface.
    pub u: Vec<f64>,
    /// `surface[(i·n_u + j)·3 + c]`: coordinate `c` of `x(u_j, v_i)`.
    pub surface: Vec<f64>,
}

/// Samples the shape with free coefficients `x` on `nv × nu` points. Fails, naming
/// the place, if the surface is singular at a sample (`r ≤ 0` or `h = 0`).
pub fn sample(
    scene: &Scene,
    model: &FullModel,
    x: &[f64],
    nv: usize,
    nu: usize,
) -> Result<Samples> {
    let v: Vec<f64> = (0..nv)
        .map(|i| scene.l0 * i as f64 / (nv - 1) as f64)
        .collect();
    let u: Vec<f64> = (0..nu)
        .map(|j| std::f64::consts::TAU * scene.r0 * j as f64 / (nu - 1) as f64)
        .collect();
    let mut fields: [[Vec<f64>; 3]; 3] = Default::default();
    let mut strains: [Vec<f64>; 6] = Default::default();
    let mut density = Vec::with_capacity(nv);
    let mut surface = Vec::with_capacity(nv * nu * 3);
    for &vi in &v {
        let fv = model.fields_at(x, vi);
        for f in 0..3 {
            for d in 0..3 {
                fields[f][d].push(fv[f][d]);
            }
        }
        let [r, psi, z] = fv;
        let jet = Jet {
            r: r[0],
            dr: r[1],
            ddr: r[2],
            dpsi: psi[1],
            ddpsi: psi[2],
            dz: z[1],
            ddz: z[2],
        };
        let frame = Frame::new(jet, scene.r0).ok_or_else(|| {
            Error::Numerics(format!("the shape is singular at v = {vi:.6} (r = {:.3e}, |(r', z')| = {:.3e}): it has no regular embedding there", r[0], r[1].hypot(z[1])))
        })?;
        let s: Strains<f64> = frame.strains();
        for (k, value) in s.to_array().into_iter().enumerate() {
            strains[k].push(value);
        }
        density.push(energy::density(
            &frame,
            &scene.moduli,
            &scene.spontaneous_at(vi),
        ));
        for &uj in &u {
            let theta = uj / scene.r0 + psi[0];
            surface.extend_from_slice(&[r[0] * theta.cos(), r[0] * theta.sin(), z[0]]);
        }
    }
    let all_finite = strains
        .iter()
        .flatten()
        .chain(&density)
        .chain(&surface)
        .all(|x| x.is_finite());
    if !all_finite {
        return Err(Error::Numerics(
            "a sampled strain is not finite: the shape is singular".into(),
        ));
    }
    Ok(Samples {
        v,
        fields,
        strains,
        density,
        u,
        surface,
    })
}
