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
