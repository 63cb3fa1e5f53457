//! The two pellicle models behind one interface: a local kinematics maps the spline
//! fields' values at a point to the jet `(r, r', r'', ψ', ψ'', z', z'')`, and the one
//! strain and energy code does the rest. The landscape is [`pellicle`]; its two
//! instances are [`full`] and [`reduced`]; [`Model`] is either. The full model's
//! second variation on non-axisymmetric perturbations is [`modes`]; shapes without
//! axial symmetry (fields of `u` and `v`) are [`surface`]'s own landscape.

pub mod full;
pub mod modes;
pub mod pellicle;
pub mod reduced;
pub mod samples;
pub mod surface;
pub mod surface_samples;

use crate::discretization::bspline::{Basis, Table};
use crate::discretization::dofs::Dofs;
use crate::error::{Error, Result};
use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::BandedMetric;
use crate::physics::strain::{Frame, Strains};
use crate::scene::{ModelKind, Scene};
use full::{full_model, FullModel};
use pellicle::SurfacePoint;
use reduced::{reduced_model, ReducedModel};

/// A scene's model.
#[derive(Clone, Debug)]
pub enum Model {
    Full(FullModel),
    Reduced(ReducedModel),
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
                Error::Shape(
                    "the shape is singular (r ≤ 0 or r'² + z'² = 0 at a quadrature point)".into(),
                )
            }),
            Model::Reduced(m) => reduced::check_embeddable(m, x),
        }
    }

    /// The surface at the increasing parameters `vs` (for the reduced model `ψ` and
    /// `z` are integrated from `ψ(0) = z(0) = 0`, see [`reduced::surface_points`]).
    pub fn surface(&self, x: &[f64], vs: &[f64]) -> Result<Vec<SurfacePoint>> {
        self.surface_on(x, &self.basis().knots.tabulate(vs))
    }

    /// [`Model::surface`] at the parameters of `table`, the basis tabulated
    /// there once for many shapes (the full model's fields are then dot
    /// products; the reduced model integrates `ψ` and `z` as there).
    pub fn surface_on(&self, x: &[f64], table: &Table) -> Result<Vec<SurfacePoint>> {
        match self {
            Model::Full(m) => {
                let c = m.dofs.fields_of(x);
                Ok((0..table.t.len())
                    .map(|i| {
                        let [r, psi, z] = table.fields([&c[0], &c[1], &c[2]], i);
                        SurfacePoint { r, psi, z }
                    })
                    .collect())
            }
            Model::Reduced(m) => reduced::surface_points(m, x, &table.t),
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
                    .ok_or_else(|| Error::Shape(format!("the shape is singular at v = {v}")))
            })
            .collect()
    }

    /// The L² metric ([`Model::l2_metric`]) ready to apply and invert: the norm of
    /// the endpoint finder's stopping test (in its dual, `‖∇Π‖_{M⁻¹}`), and of the
    /// band's distances when `neb.metric = "l2"`.
    pub fn metric(&self, r0: f64) -> Result<BandedMetric> {
        BandedMetric::new(self.l2_metric(r0)).ok_or_else(|| {
            Error::Solver("the L² metric is not positive definite (no free coefficients?)".into())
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
            Error::Solver(
                "the H² metric is not positive definite: the scene has no free coefficients, or its spans are so fine that the metric's condition number (growing as n⁴; about 1e18 at n = 32768 on the default scene) is beyond double precision: lower `discretization.n`"
                    .into(),
            )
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

/// A model is the landscape of its free coefficients (as [`Model::landscape`]),
/// so that a family of scenes is a family of landscapes.
impl Landscape for Model {
    fn dim(&self) -> usize {
        self.landscape().dim()
    }
    fn energy(&self, x: &[f64]) -> Option<f64> {
        self.landscape().energy(x)
    }
    fn gradient(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
        self.landscape().gradient(x)
    }
    fn hessian(&self, x: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
        self.landscape().hessian(x)
    }
    fn gradient_into(&self, x: &[f64], grad: &mut [f64]) -> Option<f64> {
        self.landscape().gradient_into(x, grad)
    }
    fn hessian_into(&self, x: &[f64], grad: &mut [f64], hess: &mut SymBanded) -> Option<f64> {
        self.landscape().hessian_into(x, grad, hess)
    }
}
