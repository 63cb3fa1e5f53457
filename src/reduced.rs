//! The reduced model (MODEL.md §4): inextensible rods and connectors, so the shape
//! follows from the shear `γ(v)` alone. The same strain and energy code as the full
//! model evaluates the energy on the jet that `γ, γ', γ''` determine; the two
//! stretching terms vanish identically and are not evaluated (their moduli are zero).

use crate::error::{Error, Result};
use crate::gauss;
use crate::landscape::Landscape;
use crate::model::{Kinematics, Pellicle, SurfacePoint};
use crate::strain::{Jet, Scalar};

/// Absolute accuracy (error estimate) of each integral `ψ(v_i) − ψ(v_{i−1})`,
/// `z(v_i) − z(v_{i−1})` between successive sample points, in units of `L0`.
pub const INTEGRATION_TOL: f64 = 1e-13;

/// The embeddability measure `R0 |γ γ'|`: a surface exists only where it is below 1.
pub fn embeddability(r0: f64, gamma: f64, dgamma: f64) -> f64 {
    r0 * (gamma * dgamma).abs()
}

/// The reduced model's kinematics: local variables `γ, γ', γ''`.
#[derive(Clone, Copy, Debug)]
pub struct Reduced;

impl Kinematics<3> for Reduced {
    const VARIABLES: [(usize, usize); 3] = [(0, 0), (0, 1), (0, 2)];

    /// `r = R0 √(1+γ²)`, `ψ' = γ/(R0(1+γ²))`, `z' = √((1 − (R0γγ')²)/(1+γ²))` and
    /// their derivatives by the chain rule; `None` where `R0|γγ'| ≥ 1`.
    fn jet<T: Scalar>(&self, r0: f64, y: [T; 3]) -> Option<Jet<T>> {
        let [g, dg, ddg] = y;
        let s = g * g + 1.0;
        let root = s.sqrt();
        let ggp = g * dg;
        let num = -(ggp * ggp) * (r0 * r0) + 1.0;
        if !(num.re() > 0.0) {
            return None;
        }
        let dz = (num / s).sqrt();
        let dnum = ggp * (dg * dg + g * ddg) * (-2.0 * r0 * r0);
        let ds = ggp * 2.0;
        Some(Jet {
            r: root * r0,
            dr: ggp * r0 / root,
            ddr: (dg * dg + g * ddg * s) * r0 / (s * root),
            dpsi: g / (s * r0),
            ddpsi: dg * (-(g * g) + 1.0) / (s * s * r0),
            dz,
            ddz: (dnum * s - num * ds) / (dz * s * s * 2.0),
        })
    }
}

/// The reduced-model landscape.
pub type ReducedModel = Pellicle<Reduced, 3>;

/// `Ok` if `R0|γγ'| < 1` at every quadrature point of the shape with free
/// coefficients `x`; otherwise an error naming the worst `v` and the value there.
pub fn check_embeddable(model: &ReducedModel, x: &[f64]) -> Result<()> {
    let r0 = model.density.r0;
    let (mut worst, mut at) = (0.0f64, 0.0);
    for (k, y) in model.local_values(x).into_iter().enumerate() {
        let e = embeddability(r0, y[0], y[1]);
        if !(e <= worst) {
            (worst, at) = (e, model.basis.v[k]);
        }
    }
    if !(worst < 1.0) {
        return Err(Error::Numerics(format!(
            "the shear has no embedding: R0|γγ'| = {worst:.6} ≥ 1 at v = {at:.6} (the worst point)"
        )));
    }
    if model.energy(x).is_none() {
        return Err(Error::Numerics(
            "the shape is singular at a quadrature point".into(),
        ));
    }
    Ok(())
}

/// The surface at increasing `vs` (from `v = vs[0] ≥ 0`) of the spline shape with
/// free coefficients `x`: see [`reconstruct`].
pub fn surface_points(model: &ReducedModel, x: &[f64], vs: &[f64]) -> Result<Vec<SurfacePoint>> {
    let knots = &model.basis.knots;
    let gamma = model.dofs.field(x, 0);
    reconstruct(
        model.density.r0,
        knots.length(),
        |v| knots.evaluate(&gamma, v),
        vs,
    )
}

/// The surface of shear `γ(v)` (given with `γ'` and `γ''` by `gamma`) at increasing
/// `vs`: `r` and all derivatives from the jet; `ψ(v) = ∫₀^v ψ'` and `z(v) = ∫₀^v z'`
/// by adaptive Gauss–Kronrod between successive points, each piece to an error
/// estimate of [`INTEGRATION_TOL`]` · l0`.
pub fn reconstruct(
    r0: f64,
    l0: f64,
    gamma: impl Fn(f64) -> [f64; 3],
    vs: &[f64],
) -> Result<Vec<SurfacePoint>> {
    let jet_at = |v: f64| {
        let [g, dg, ddg] = gamma(v);
        Reduced.jet(r0, [g, dg, ddg]).ok_or_else(|| {
            Error::Numerics(format!(
                "the shear has no embedding at v = {v:.6}: R0|γγ'| = {:.6} ≥ 1",
                embeddability(r0, g, dg)
            ))
        })
    };
    let tol = INTEGRATION_TOL * l0;
    let integral = |a: f64, b: f64, pick: fn(&Jet<f64>) -> f64| {
        gauss::adaptive(|v| jet_at(v).map(|j| pick(&j)).unwrap_or(f64::NAN), a, b, tol).ok_or_else(|| {
            Error::Numerics(format!("the integral of ψ' or z' on [{a:.6}, {b:.6}] did not converge (the shear is at its embeddability limit there)"))
        })
    };
    let (mut psi, mut z, mut prev) = (0.0, 0.0, 0.0);
    let mut out = Vec::with_capacity(vs.len());
    for &v in vs {
        psi += integral(prev, v, |j| j.dpsi)?;
        z += integral(prev, v, |j| j.dz)?;
        prev = v;
        let j = jet_at(v)?;
        out.push(SurfacePoint {
            r: [j.r, j.dr, j.ddr],
            psi: [psi, j.dpsi, j.ddpsi],
            z: [z, j.dz, j.ddz],
        });
    }
    Ok(out)
}

/// The reduced-model landscape of `scene` (its stretching moduli are zero).
pub fn reduced_model(scene: &crate::scene::Scene) -> ReducedModel {
    crate::model::build(
        scene,
        Reduced,
        1,
        crate::energy::Moduli {
            k_rod: 0.0,
            k_con: 0.0,
            ..scene.moduli
        },
    )
}
