//! How the spline fields' values at a point determine the surface's jet
//! `(r, r', r'', ψ', ψ'', z', z'')` (MODEL.md §1, §4): the full model's three
//! fields are the jet; the reduced model's shear `γ` gives it through pure shear.

use crate::numerics::scalar::Scalar;
use crate::physics::strain::Jet;

/// How a model's `M` local variables (field values and derivatives at a point)
/// determine the jet of the surface.
pub trait Kinematics<const M: usize>: Sync + Clone {
    /// What local variable `j` is: `(field, derivative order)`.
    const VARIABLES: [(usize, usize); M];

    /// The jet at local values `y` on a pellicle of reference radius `r0`, or `None`
    /// where no surface exists.
    fn jet<T: Scalar>(&self, r0: f64, y: [T; M]) -> Option<Jet<T>>;
}

/// The full model's kinematics: the local variables are the jet itself,
/// `r, r', r'', ψ', ψ'', z', z''`.
#[derive(Clone, Copy, Debug)]
pub struct Full;

impl Kinematics<7> for Full {
    const VARIABLES: [(usize, usize); 7] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 1), (2, 2)];

    fn jet<T: Scalar>(&self, _r0: f64, y: [T; 7]) -> Option<Jet<T>> {
        Some(Jet {
            r: y[0],
            dr: y[1],
            ddr: y[2],
            dpsi: y[3],
            ddpsi: y[4],
            dz: y[5],
            ddz: y[6],
        })
    }
}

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
