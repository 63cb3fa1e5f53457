//! The two pellicle models behind one interface: a local kinematics maps the spline
//! fields' values at a point to the jet `(r, r', r'', ψ', ψ'', z', z'')`, and the one
//! strain and energy code does the rest.

use crate::assembly::{Density, SplineLandscape};
use crate::banded::SymBanded;
use crate::bspline::Basis;
use crate::dofs::Dofs;
use crate::energy::{self, Moduli, Spontaneous};
use crate::error::{Error, Result};
use crate::full::full_model;
use crate::landscape::Landscape;
use crate::metric::BandedMetric;
use crate::projection::StretchProjection;
use crate::reduced::{self, reduced_model};
use crate::scene::{ModelKind, Scene, Stretching};
use crate::strain::{Frame, Jet, Scalar, Strains};

/// How a model's `M` local variables (field values and derivatives at a point)
/// determine the jet of the surface.
pub trait Kinematics<const M: usize>: Sync + Clone {
    /// What local variable `j` is: `(field, derivative order)`.
    const VARIABLES: [(usize, usize); M];

    /// The jet at local values `y` on a pellicle of reference radius `r0`, or `None`
    /// where no surface exists.
    fn jet<T: Scalar>(&self, r0: f64, y: [T; M]) -> Option<Jet<T>>;
}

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
    /// ([`crate::inextensible`]); 0 (and not evaluated) otherwise.
    pub axial: f64,
}

impl<K: Kinematics<M>, const M: usize> Density<M> for PellicleDensity<K> {
    fn variables(&self) -> [(usize, usize); M] {
        K::VARIABLES
    }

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

/// A scene's model.
#[derive(Clone, Debug)]
pub enum Model {
    Full(crate::full::FullModel),
    Reduced(crate::reduced::ReducedModel),
}

impl Model {
    /// The model `scene` asks for.
    pub fn new(scene: &Scene) -> Self {
        match scene.model {
            ModelKind::Full => Model::Full(full_model(scene)),
            ModelKind::Reduced => Model::Reduced(reduced_model(scene)),
        }
    }

    /// The energy landscape of the free coefficients.
    pub fn landscape(&self) -> &dyn Landscape {
        match self {
            Model::Full(m) => m,
            Model::Reduced(m) => m,
        }
    }

    /// Which coefficients are free.
    pub fn dofs(&self) -> &Dofs {
        match self {
            Model::Full(m) => &m.dofs,
            Model::Reduced(m) => &m.dofs,
        }
    }

    /// The B-spline basis of every field.
    pub fn basis(&self) -> &Basis {
        match self {
            Model::Full(m) => &m.basis,
            Model::Reduced(m) => &m.basis,
        }
    }

    /// The energy of each quadrature point of [`Model::basis`] (energy units).
    pub fn point_energies(&self, x: &[f64]) -> Option<Vec<f64>> {
        match self {
            Model::Full(m) => m.point_energies(x),
            Model::Reduced(m) => m.point_energies(x),
        }
    }

    /// Each energy term integrated over the surface.
    pub fn breakdown(&self, x: &[f64]) -> Option<[f64; 6]> {
        match self {
            Model::Full(m) => m.breakdown(x),
            Model::Reduced(m) => m.breakdown(x),
        }
    }

    /// Refuses a shape that does not exist: for the reduced model, one with
    /// `R0|γγ'| ≥ 1` at a quadrature point (the error gives the worst `v` and value).
    pub fn check_admissible(&self, x: &[f64]) -> Result<()> {
        match self {
            Model::Full(m) => m.energy(x).map(|_| ()).ok_or_else(|| {
                Error::Numerics(
                    "the shape is singular (r ≤ 0 or r'² + z'² = 0 at a quadrature point)".into(),
                )
            }),
            Model::Reduced(m) => reduced::check_embeddable(m, x),
        }
    }

    /// The surface at the increasing parameters `vs` (for the reduced model `ψ` and
    /// `z` are integrated from `ψ(0) = z(0) = 0`, see [`reduced::surface_points`]).
    pub fn surface(&self, x: &[f64], vs: &[f64]) -> Result<Vec<SurfacePoint>> {
        match self {
            Model::Full(m) => {
                let c = m.dofs.fields_of(x);
                Ok(vs
                    .iter()
                    .map(|&v| {
                        let [r, psi, z] = std::array::from_fn(|f| m.basis.knots.evaluate(&c[f], v));
                        SurfacePoint { r, psi, z }
                    })
                    .collect())
            }
            Model::Reduced(m) => reduced::surface_points(m, x, vs),
        }
    }

    /// The strains at the increasing parameters `vs`.
    pub fn strains(&self, x: &[f64], vs: &[f64]) -> Result<Vec<Strains<f64>>> {
        let r0 = match self {
            Model::Full(m) => m.density.r0,
            Model::Reduced(m) => m.density.r0,
        };
        self.surface(x, vs)?
            .iter()
            .zip(vs)
            .map(|(p, v)| {
                Frame::new(p.jet(), r0)
                    .map(|f| f.strains())
                    .ok_or_else(|| Error::Numerics(format!("the shape is singular at v = {v}")))
            })
            .collect()
    }

    /// The L² metric ([`Model::l2_metric`]) ready to apply and invert: the norm of
    /// the endpoint finder's stopping test (in its dual, `‖∇Π‖_{M⁻¹}`), and of the
    /// band's distances when `neb.metric = "l2"`.
    pub fn metric(&self, r0: f64) -> Result<BandedMetric> {
        BandedMetric::new(self.l2_metric(r0)).ok_or_else(|| {
            Error::Numerics("the L² metric is not positive definite (no free coefficients?)".into())
        })
    }

    /// The H² norm in which the endpoint finder measures its steps (trust region,
    /// longest L-BFGS step): `‖δ‖² = ∫ (|δ|² + R0⁴ |δ''|²) dv` with `|·|²` the
    /// field weights of [`Model::l2_metric`] (length³ for the full model). Bending
    /// energies are quadratic in `δ''`, so a step of fixed H² size changes the
    /// strains by the same amount on every mesh, and the quadratic model stays as
    /// good as the mesh is refined.
    pub fn step_metric(&self, r0: f64) -> Result<BandedMetric> {
        let mut a = self.l2_metric(r0);
        a.add_scaled(r0.powi(4), &self.field_gram(r0, 2));
        BandedMetric::new(a).ok_or_else(|| {
            Error::Numerics("the H² metric is not positive definite (no free coefficients?)".into())
        })
    }

    /// The L² metric of the fields on the free coefficients, through the Gram matrix:
    /// `∫ (δr² + R0² δψ² + δz²) dv` (full) or `R0² ∫ δγ² dv` (reduced).
    pub fn l2_metric(&self, r0: f64) -> SymBanded {
        self.field_gram(r0, 0)
    }

    /// `∫ (δr⁽ᵈ⁾² + R0² δψ⁽ᵈ⁾² + δz⁽ᵈ⁾²) dv` (full) or `R0² ∫ δγ⁽ᵈ⁾² dv` (reduced) on
    /// the free coefficients: the Gram matrix of the `d`-th derivatives of the fields.
    fn field_gram(&self, r0: f64, d: usize) -> SymBanded {
        let (basis, dofs) = (self.basis(), self.dofs());
        let weights: &[f64] = match self {
            Model::Full(_) => &[1.0, r0 * r0, 1.0],
            Model::Reduced(_) => &[r0 * r0],
        };
        let gram = basis.derivative_gram(d);
        let p = basis.degree();
        let mut m = SymBanded::zeros(dofs.free(), dofs.fields() * (p + 1) - 1);
        for i in 0..basis.n() {
            for j in i..(i + p + 1).min(basis.n()) {
                for (f, w) in weights.iter().enumerate() {
                    if let (Some(a), Some(b)) = (dofs.index(i, f), dofs.index(j, f)) {
                        m.add(a, b, w * gram.get(i, j));
                    }
                }
            }
        }
        m
    }
}
