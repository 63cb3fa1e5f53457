//! The reduced model (MODEL.md §4): inextensible rods and connectors, so the shape
//! follows from the shear `γ(v)` alone ([`Reduced`]). The same strain and energy
//! code as the full model evaluates the energy on the jet that `γ, γ', γ''`
//! determine; the two stretching terms vanish identically and are not evaluated
//! (their moduli are zero). Here: the landscape, the embeddability check and the
//! surface reconstructed by integrating `ψ'` and `z'`.

use crate::error::{Error, Result};
use crate::model::pellicle::{build, Pellicle, SurfacePoint};
use crate::numerics::gauss;
use crate::numerics::landscape::Landscape;
use crate::physics::kinematics::{embeddability, Kinematics, Reduced};
use crate::physics::strain::Jet;

/// Absolute accuracy (error estimate) of each integral `ψ(v_i) − ψ(v_{i−1})`,
/// `z(v_i) − z(v_{i−1})` between successive sample points, in units of `L0`.
pub const INTEGRATION_TOL: f64 = 1e-13;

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
        return Err(Error::Shape(format!(
            "the shear has no embedding: R0|γγ'| = {worst:.6} ≥ 1 at v = {at:.6} (the worst point)"
        )));
    }
    if model.energy(x).is_none() {
        return Err(Error::Shape(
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
            Error::Shape(format!(
                "the shear has no embedding at v = {v:.6}: R0|γγ'| = {:.6} ≥ 1",
                embeddability(r0, g, dg)
            ))
        })
    };
    let tol = INTEGRATION_TOL * l0;
    let integral = |a: f64, b: f64, pick: fn(&Jet<f64>) -> f64| {
        gauss::adaptive(|v| jet_at(v).map(|j| pick(&j)).unwrap_or(f64::NAN), a, b, tol).ok_or_else(|| {
            Error::Shape(format!("the integral of ψ' or z' on [{a:.6}, {b:.6}] did not converge (the shear is at its embeddability limit there)"))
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
    build(
        scene,
        Reduced,
        1,
        crate::physics::energy::Moduli {
            k_rod: 0.0,
            k_con: 0.0,
            ..scene.moduli
        },
    )
}
