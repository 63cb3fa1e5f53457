//! The elastic energy density of MODEL.md §3 and its moduli.

use crate::numerics::scalar::Scalar;
use crate::physics::strain::Frame;

/// Elastic moduli of a scene (all `≥ 0`): surface density `ρ` multiplies everything.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moduli {
    pub rho: f64,
    pub k_rod: f64,
    pub k_con: f64,
    pub b1: f64,
    pub b2: f64,
    pub t: f64,
    pub b_con: f64,
}

impl Moduli {
    /// The moduli of the six terms in [`TERM_NAMES`] order.
    pub fn of_terms(&self) -> [f64; 6] {
        [self.k_rod, self.k_con, self.b1, self.b2, self.t, self.b_con]
    }
}

/// Names of the six energy terms, in the order of [`terms`]: rod stretch (`K_rod`),
/// connector stretch (`K_con`), geodesic bending of the rods (`B1`), normal bending
/// of the rods (`B2`), twist (`T`), bending of the connectors (`B_con`).
pub const TERM_NAMES: [&str; 6] = [
    "rod_stretch",
    "connector_stretch",
    "geodesic_bending",
    "normal_bending",
    "twist",
    "connector_bending",
];

/// Spontaneous strains at one point: `[κ1*, κ2*, τ*, κ_con*]`.
pub type Spontaneous = [f64; 4];

/// The six terms of the energy density `w` at one point (energy per unit reference
/// area). A term whose modulus is zero is not evaluated and is returned as zero.
pub fn terms<T: Scalar>(frame: &Frame<T>, moduli: &Moduli, spont: &Spontaneous) -> [T; 6] {
    let zero = T::from(0.0);
    let quad = |k: f64, x: T, x0: f64| -> T {
        let d = x - x0;
        d * d * (0.5 * k)
    };
    let mut out = [zero; 6];
    if moduli.k_rod != 0.0 {
        out[0] = quad(moduli.k_rod, frame.lambda_rod(), 1.0);
    }
    if moduli.k_con != 0.0 {
        out[1] = quad(moduli.k_con, frame.lambda_con(), 1.0);
    }
    if moduli.b1 != 0.0 {
        out[2] = quad(moduli.b1, frame.kappa1(), spont[0]);
    }
    if moduli.b2 != 0.0 {
        out[3] = quad(moduli.b2, frame.kappa2(), spont[1]);
    }
    if moduli.t != 0.0 {
        out[4] = quad(moduli.t, frame.tau(), spont[2]);
    }
    if moduli.b_con != 0.0 {
        out[5] = quad(moduli.b_con, frame.kappa_con(), spont[3]);
    }
    out
}

/// The energy density `w` at one point: the sum of [`terms`].
pub fn density<T: Scalar>(frame: &Frame<T>, moduli: &Moduli, spont: &Spontaneous) -> T {
    let t = terms(frame, moduli, spont);
    t[0] + t[1] + t[2] + t[3] + t[4] + t[5]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::scalar::{Grad, Hess};
    use crate::physics::kinematics::{Full, Kinematics};
    use nalgebra::{Const, U1};
    use num_dual::{Dual2SVec64, DualSVec64};

    fn density_at<T: Scalar>(y: [T; 7]) -> T {
        let jet = Full
            .jet(1.2, y)
            .expect("the full model's jet is its variables");
        let moduli = Moduli {
            rho: 1.0,
            k_rod: 30.0,
            k_con: 70.0,
            b1: 1.5,
            b2: 2.5,
            t: 0.7,
            b_con: 1.3,
        };
        let frame = Frame::new(jet, 1.2).expect("a regular jet");
        density(&frame, &moduli, &[0.1, -0.2, 0.3, -0.8])
    }

    /// The crate's dual numbers give the density's gradient and Hessian by the
    /// jet as `num-dual` does, to rounding.
    #[test]
    fn the_density_derivatives_agree_with_num_dual() {
        let jets = [
            [1.1, 0.2, -0.3, 0.4, 0.1, 0.9, -0.2],
            [0.7, -0.5, 0.8, -1.2, 0.6, 1.3, 0.4],
            [1.6, 0.05, 0.0, 0.0, 0.0, 0.95, 0.0],
        ];
        for y in jets {
            let g = density_at(std::array::from_fn(|j| Grad::<7>::variable(y[j], j)));
            let h = density_at(std::array::from_fn(|j| Hess::<7>::variable(y[j], j)));
            let gd = density_at::<DualSVec64<7>>(std::array::from_fn(|j| {
                DualSVec64::from_re(y[j]).derivative(j)
            }));
            let hd = density_at::<Dual2SVec64<7>>(std::array::from_fn(|j| {
                Dual2SVec64::from_re(y[j]).derivative(j)
            }));
            let scale = hd.v2.unwrap_generic(Const::<7>, Const::<7>).abs().max();
            let gv = gd.eps.unwrap_generic(Const::<7>, U1);
            let hv = hd.v2.unwrap_generic(Const::<7>, Const::<7>);
            assert_eq!(g.re, density_at(y));
            assert_eq!(h.re, density_at(y));
            for i in 0..7 {
                assert!((g.d[i] - gv[i]).abs() <= 1e-13 * scale, "{i}");
                assert!((h.d[i] - gv[i]).abs() <= 1e-13 * scale, "{i}");
                for j in 0..7 {
                    let e = (h.second(i, j) - hv[(i, j)]).abs();
                    assert!(e <= 1e-13 * scale, "({i}, {j}): {e:e}");
                }
            }
        }
    }
}
