//! How the spline fields' values at a point determine the surface's jet
//! `(r, r', r'', ψ', ψ'', z', z'')` (MODEL.md §1, §4): the full model's three
//! fields are the jet; the reduced model's shear `γ` gives it through pure shear.

use crate::numerics::scalar::{Grad, Hess, Scalar};
use crate::physics::strain::Jet;

/// How a model's `M` local variables (field values and derivatives at a point)
/// determine the jet of the surface.
pub trait Kinematics<const M: usize>: Sync + Clone {
    /// What local variable `j` is: `(field, derivative order)`.
    const VARIABLES: [(usize, usize); M];

    /// The jet at local values `y` on a pellicle of reference radius `r0`, or `None`
    /// where no surface exists.
    fn jet<T: Scalar>(&self, r0: f64, y: [T; M]) -> Option<Jet<T>>;

    /// The gradient by the local variables `y` of a function of the jet, from its
    /// gradient `g` by the jet `[r, r', r'', ψ', ψ'', z', z'']` at `jet(y)`: `Jᵀg`
    /// with `J` the jet's Jacobian (here by dual numbers), or `None` where no
    /// surface exists.
    fn pull_back_gradient(&self, r0: f64, y: [f64; M], g: [f64; 7]) -> Option<[f64; M]> {
        let jet = self
            .jet(r0, std::array::from_fn(|j| Grad::<M>::variable(y[j], j)))?
            .to_array();
        Some(std::array::from_fn(|i| {
            (0..7).map(|k| g[k] * jet[k].d[i]).sum()
        }))
    }

    /// The gradient and Hessian by `y` of a function of the jet, from its gradient
    /// `g` and Hessian `h` by the jet at `jet(y)`: `Jᵀg` and `JᵀhJ + Σ_k g_k ∇²jet_k`
    /// (the jet's derivatives here by dual numbers).
    #[allow(clippy::type_complexity)]
    fn pull_back_hessian(
        &self,
        r0: f64,
        y: [f64; M],
        g: [f64; 7],
        h: [[f64; 7]; 7],
    ) -> Option<([f64; M], [[f64; M]; M])> {
        let jet = self
            .jet(r0, std::array::from_fn(|j| Hess::<M>::variable(y[j], j)))?
            .to_array();
        let gy = std::array::from_fn(|i| (0..7).map(|k| g[k] * jet[k].d[i]).sum());
        // `hj[k][i] = Σ_l h_kl J_li`
        let hj: [[f64; M]; 7] = std::array::from_fn(|k| {
            std::array::from_fn(|i| (0..7).map(|l| h[k][l] * jet[l].d[i]).sum())
        });
        let hy = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                (0..7)
                    .map(|k| jet[k].d[i] * hj[k][j] + g[k] * jet[k].second(i, j))
                    .sum()
            })
        });
        Some((gy, hy))
    }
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

    /// The jet is the variables: `g` itself.
    fn pull_back_gradient(&self, _r0: f64, _y: [f64; 7], g: [f64; 7]) -> Option<[f64; 7]> {
        Some(g)
    }

    /// The jet is the variables: `g` and `h` themselves.
    fn pull_back_hessian(
        &self,
        _r0: f64,
        _y: [f64; 7],
        g: [f64; 7],
        h: [[f64; 7]; 7],
    ) -> Option<([f64; 7], [[f64; 7]; 7])> {
        Some((g, h))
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
