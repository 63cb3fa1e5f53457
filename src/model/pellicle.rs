//! The pellicle energy as a spline landscape: the density `w` of MODEL.md §3 on
//! the jet that a kinematics gives, assembled over the Gauss points of a basis,
//! with the boundary conditions' fixed coefficients and the prefactor `ρ 2πR0`.

use crate::discretization::assembly::{Density, SplineLandscape};
use crate::discretization::bspline::Basis;
use crate::discretization::dofs::Dofs;
use crate::discretization::projection::StretchProjection;
use crate::numerics::scalar::Scalar;
use crate::physics::energy::{self, Moduli, Spontaneous};
use crate::physics::kinematics::Kinematics;
use crate::physics::strain::{Frame, Jet};
use crate::scene::{Scene, Stretching};

/// The pellicle energy density of a kinematics: `w` of MODEL.md §3 on its jet.
#[derive(Clone, Debug)]
pub struct PellicleDensity<K> {
    pub kinematics: K,
    pub r0: f64,
    pub moduli: Moduli,
    /// Spontaneous strains at each quadrature point.
    pub spontaneous: Vec<Spontaneous>,
    /// A multiplier `m` of `z'` added to the density (`w + m z'`): with the
    /// prefactor, the axial force `μ = ρ 2πR0 m` of a height constraint
    /// ([`crate::jobs::inextensible`]); 0 (and not evaluated) otherwise.
    pub axial: f64,
}

impl<K: Kinematics<M>, const M: usize> Density<M> for PellicleDensity<K> {
    const VARIABLES: [(usize, usize); M] = K::VARIABLES;

    fn eval<T: Scalar>(&self, point: usize, y: [T; M]) -> Option<T> {
        let jet = self.kinematics.jet(self.r0, y)?;
        let frame = Frame::new(jet, self.r0)?;
        let w = energy::density(&frame, &self.moduli, &self.spontaneous[point]);
        Some(if self.axial != 0.0 {
            w + jet.dz * self.axial
        } else {
            w
        })
    }

    /// Reverse mode through the strains ([`energy::density_gradient`]), then the
    /// kinematics' chain rule.
    fn eval_gradient(&self, point: usize, y: [f64; M]) -> Option<(f64, [f64; M])> {
        let jet = self.kinematics.jet(self.r0, y)?;
        let frame = Frame::new(jet, self.r0)?;
        let (mut w, mut g) =
            energy::density_gradient(&frame, &self.moduli, &self.spontaneous[point]);
        if self.axial != 0.0 {
            w += jet.dz * self.axial;
            g[5] += self.axial;
        }
        Some((w, self.kinematics.pull_back_gradient(self.r0, y, g)?))
    }

    /// [`energy::density_hessian`] on the jet, then the kinematics' chain rule.
    fn eval_hessian(&self, point: usize, y: [f64; M]) -> Option<(f64, [f64; M], [[f64; M]; M])> {
        let jet = self.kinematics.jet(self.r0, y)?;
        let (mut w, mut gj, hj) =
            energy::density_hessian(jet, self.r0, &self.moduli, &self.spontaneous[point])?;
        if self.axial != 0.0 {
            w += jet.dz * self.axial;
            gj[5] += self.axial;
        }
        let (gy, hy) = self.kinematics.pull_back_hessian(self.r0, y, gj, hj)?;
        Some((w, gy, hy))
    }

    fn stretches<T: Scalar>(&self, _point: usize, y: [T; M]) -> Option<[T; 2]> {
        let frame = Frame::new(self.kinematics.jet(self.r0, y)?, self.r0)?;
        Some([frame.lambda_rod() - 1.0, frame.lambda_con() - 1.0])
    }
}

/// The landscape of a pellicle model.
pub type Pellicle<K, const M: usize> = SplineLandscape<PellicleDensity<K>, M>;

/// Builds the landscape of `scene` for `kinematics` with `fields` spline fields,
/// with `moduli` (the reduced model zeroes the stretching ones): the basis, the end
/// coefficients the boundary conditions fix, the prefactor `ρ · 2πR0`, and, where
/// `discretization.stretching` asks for it and a stretching modulus is not zero,
/// the projected stretching energy in place of the density's stretching terms.
pub fn build<K: Kinematics<M>, const M: usize>(
    scene: &Scene,
    kinematics: K,
    fields: usize,
    moduli: Moduli,
) -> Pellicle<K, M> {
    let d = &scene.discretization;
    let basis = Basis::new(d.knots(scene.l0), d.q);
    let n = d.n;
    let bc = scene.boundary.clone();
    let dofs = Dofs::new(n, fields, |i, f| match i {
        0 => bc.base[f],
        _ if i == n - 1 => bc.top[f],
        _ => None,
    });
    let spontaneous = basis.v.iter().map(|v| scene.spontaneous_at(*v)).collect();
    let stretching = [moduli.k_rod, moduli.k_con];
    let (moduli, projection) = match d.stretching {
        Stretching::Projected if stretching != [0.0; 2] => (
            Moduli {
                k_rod: 0.0,
                k_con: 0.0,
                ..moduli
            },
            Some(StretchProjection::new(&basis, stretching)),
        ),
        _ => (moduli, None),
    };
    SplineLandscape {
        basis,
        dofs,
        density: PellicleDensity {
            kinematics,
            r0: scene.r0,
            moduli,
            spontaneous,
            axial: 0.0,
        },
        prefactor: scene.moduli.rho * 2.0 * std::f64::consts::PI * scene.r0,
        projection,
    }
}

impl<K: Kinematics<M>, const M: usize> Pellicle<K, M> {
    /// Each of the six energy terms integrated over the surface (energy units), or
    /// `None` if the shape is inadmissible at a quadrature point.
    pub fn breakdown(&self, x: &[f64]) -> Option<[f64; 6]> {
        let d = &self.density;
        let mut out = [0.0; 6];
        let projected = self.projected_point_energies(x)?;
        for (k, y) in self.local_values(x).into_iter().enumerate() {
            let frame = Frame::new(d.kinematics.jet(d.r0, y)?, d.r0)?;
            let t = energy::terms(&frame, &d.moduli, &d.spontaneous[k]);
            for (o, t) in out.iter_mut().zip(t) {
                *o += self.prefactor * self.basis.weight[k] * t;
            }
            out[0] += projected[k][0];
            out[1] += projected[k][1];
        }
        out.iter().all(|x| x.is_finite()).then_some(out)
    }
}

/// The surface at one `v`: `[value, first, second derivative]` of `r`, `ψ` and `z`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    pub r: [f64; 3],
    pub psi: [f64; 3],
    pub z: [f64; 3],
}

impl SurfacePoint {
    /// The jet the strains need.
    pub fn jet(&self) -> Jet<f64> {
        Jet {
            r: self.r[0],
            dr: self.r[1],
            ddr: self.r[2],
            dpsi: self.psi[1],
            ddpsi: self.psi[2],
            dz: self.z[1],
            ddz: self.z[2],
        }
    }
}
