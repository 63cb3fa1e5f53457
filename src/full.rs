//! The full pellicle model (MODEL.md §1–3): three spline fields `r, ψ, z` and the
//! six-term energy, as a [`Landscape`](crate::landscape::Landscape).

use crate::assembly::{Density, SplineLandscape};
use crate::bspline::{Basis, Knots};
use crate::dofs::Dofs;
use crate::energy::{self, Moduli, Spontaneous};
use crate::scene::Scene;
use crate::strain::{Frame, Jet, Scalar, Strains};

/// Local variables of the full model at a point: `r, r', r'', ψ', ψ'', z', z''`.
pub const FULL_VARIABLES: [(usize, usize); 7] =
    [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 1), (2, 2)];

/// The full model's energy density per unit `v` at each quadrature point.
#[derive(Clone, Debug)]
pub struct FullDensity {
    pub r0: f64,
    pub moduli: Moduli,
    /// Spontaneous strains at each quadrature point.
    pub spontaneous: Vec<Spontaneous>,
}

/// The jet of the full model from its local variables.
pub fn jet<T: Copy>(y: [T; 7]) -> Jet<T> {
    Jet {
        r: y[0],
        dr: y[1],
        ddr: y[2],
        dpsi: y[3],
        ddpsi: y[4],
        dz: y[5],
        ddz: y[6],
    }
}

impl Density<7> for FullDensity {
    fn variables(&self) -> [(usize, usize); 7] {
        FULL_VARIABLES
    }

    fn eval<T: Scalar>(&self, point: usize, y: [T; 7]) -> Option<T> {
        let frame = Frame::new(jet(y), self.r0)?;
        Some(energy::density(
            &frame,
            &self.moduli,
            &self.spontaneous[point],
        ))
    }
}

/// The full-model landscape of a scene.
pub type FullModel = SplineLandscape<FullDensity, 7>;

/// Builds the full-model landscape of `scene`: its basis, the boundary conditions
/// as fixed end coefficients, and the prefactor `ρ · 2πR0`.
pub fn full_model(scene: &Scene) -> FullModel {
    let d = scene.discretization;
    let basis = Basis::new(Knots::clamped(d.n, d.p, scene.l0), d.q);
    let n = d.n;
    let bc = scene.boundary.clone();
    let dofs = Dofs::new(n, 3, |i, f| match i {
        0 => bc.base[f],
        _ if i == n - 1 => bc.top[f],
        _ => None,
    });
    let spontaneous = basis.v.iter().map(|v| scene.spontaneous_at(*v)).collect();
    SplineLandscape {
        basis,
        dofs,
        density: FullDensity {
            r0: scene.r0,
            moduli: scene.moduli,
            spontaneous,
        },
        prefactor: scene.moduli.rho * 2.0 * std::f64::consts::PI * scene.r0,
    }
}

impl FullModel {
    /// Each of the six energy terms integrated over the surface (same units as the
    /// energy), or `None` if the shape is singular at a quadrature point.
    pub fn breakdown(&self, x: &[f64]) -> Option<[f64; 6]> {
        let mut out = [0.0; 6];
        for (k, y) in self.local_values(x).into_iter().enumerate() {
            let frame = Frame::new(jet(y), self.density.r0)?;
            let t = energy::terms(&frame, &self.density.moduli, &self.density.spontaneous[k]);
            for (o, t) in out.iter_mut().zip(t) {
                *o += self.prefactor * self.basis.weight[k] * t;
            }
        }
        out.iter().all(|x| x.is_finite()).then_some(out)
    }

    /// Fields `[r, ψ, z]` with first and second derivatives at `v`: `[field][order]`.
    pub fn fields_at(&self, x: &[f64], v: f64) -> [[f64; 3]; 3] {
        let coeffs = self.dofs.fields_of(x);
        std::array::from_fn(|f| self.basis.knots.evaluate(&coeffs[f], v))
    }

    /// The strains at `v`, or `None` where the surface is singular.
    pub fn strains_at(&self, x: &[f64], v: f64) -> Option<Strains<f64>> {
        let [r, psi, z] = self.fields_at(x, v);
        let j = Jet {
            r: r[0],
            dr: r[1],
            ddr: r[2],
            dpsi: psi[1],
            ddpsi: psi[2],
            dz: z[1],
            ddz: z[2],
        };
        Frame::new(j, self.density.r0).map(|f| f.strains())
    }
}
