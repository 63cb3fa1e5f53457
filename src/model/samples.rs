//! A shape sampled for output: fields, strains and energy density on a uniform `v`
//! grid, and the 3D surface on a `(v, u)` grid.

use crate::discretization::bspline::Table;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::physics::energy::{self, Spontaneous};
use crate::physics::strain::Frame;
use crate::scene::{ModelKind, Scene};

/// One sampled field: name, units, and `[value, first, second derivative][i]`.
#[derive(Clone, Debug)]
pub struct SampledField {
    pub name: &'static str,
    pub units: &'static str,
    pub description: &'static str,
    pub values: [Vec<f64>; 3],
}

/// Sampled values of one shape.
#[derive(Clone, Debug)]
pub struct Samples {
    /// `v_i = L0 · i/(n_v − 1)`.
    pub v: Vec<f64>,
    /// `r, ψ, z`, and for the reduced model also `γ`.
    pub fields: Vec<SampledField>,
    /// `strains[s][i]`, in the order of [`crate::physics::strain::Strains::to_array`].
    pub strains: [Vec<f64>; 6],
    /// Energy density `w(v_i)` (energy per unit reference area, without `ρ`).
    pub density: Vec<f64>,
    /// `u_j = 2πR0 · j/(n_u − 1)`: the first and last columns coincide, closing the surface.
    pub u: Vec<f64>,
}

impl Samples {
    /// The 3D surface on the `(v, u)` grid into `out` (cleared first; length
    /// units): `out[(i·n_u + j)·3 + c]` is coordinate `c` of
    /// `x(u_j, v_i) = (r cos θ, r sin θ, z)`, `θ = u_j/R0 + ψ`, from the sampled
    /// `r`, `ψ`, `z`. Into a buffer the caller keeps: a path file writes one
    /// surface per image, and fresh pages for each cost more than computing it.
    pub fn surface_into(&self, out: &mut Vec<f64>) {
        let nu = self.u.len();
        // u_j/R0 = 2π j/(n_u − 1); cos and sin of θ by the angle sum: one sine
        // and cosine per row and per column instead of per point
        let around: Vec<(f64, f64)> = (0..nu)
            .map(|j| (std::f64::consts::TAU * j as f64 / (nu - 1) as f64).sin_cos())
            .collect();
        let [r, psi, z] = [0, 1, 2].map(|f| &self.fields[f].values[0]);
        out.clear();
        out.reserve(self.v.len() * nu * 3);
        for i in 0..self.v.len() {
            let (sin_psi, cos_psi) = psi[i].sin_cos();
            for &(sin_u, cos_u) in &around {
                let (c, s) = (
                    cos_u * cos_psi - sin_u * sin_psi,
                    sin_u * cos_psi + cos_u * sin_psi,
                );
                out.extend_from_slice(&[r[i] * c, r[i] * s, z[i]]);
            }
        }
    }
}

/// Samples the shape with free coefficients `x` on `nv × nu` points. Fails, naming
/// the place, if the surface is singular or does not exist at a sample.
pub fn sample(scene: &Scene, model: &Model, x: &[f64], nv: usize, nu: usize) -> Result<Samples> {
    Sampler::new(scene, model, nv, nu).sample(scene, model, x)
}

/// The grids of a scene's samples with what every shape sampled on them shares:
/// the basis tabulated at the `v` samples and the spontaneous strains there
/// (a path file samples all its images on one grid).
pub struct Sampler {
    v: Vec<f64>,
    u: Vec<f64>,
    table: Table,
    spontaneous: Vec<Spontaneous>,
}

impl Sampler {
    /// The grids of `nv` evenly spaced `v` in `[0, L0]` and `nu` `u` in
    /// `[0, 2πR0]` (both ends) of `scene` on `model`'s knots.
    pub fn new(scene: &Scene, model: &Model, nv: usize, nu: usize) -> Self {
        let v: Vec<f64> = (0..nv)
            .map(|i| scene.l0 * i as f64 / (nv - 1) as f64)
            .collect();
        let u: Vec<f64> = (0..nu)
            .map(|j| std::f64::consts::TAU * scene.r0 * j as f64 / (nu - 1) as f64)
            .collect();
        Sampler {
            table: model.basis().knots.tabulate(&v),
            spontaneous: v.iter().map(|&vi| scene.spontaneous_at(vi)).collect(),
            v,
            u,
        }
    }

    /// The samples of the shape with free coefficients `x`, as [`sample`].
    pub fn sample(&self, scene: &Scene, model: &Model, x: &[f64]) -> Result<Samples> {
        let (v, u) = (self.v.clone(), self.u.clone());
        let nv = v.len();
        let points = model.surface_on(x, &self.table)?;
        let mut strains: [Vec<f64>; 6] = Default::default();
        let mut density = Vec::with_capacity(nv);
        let mut rpz: [[Vec<f64>; 3]; 3] = Default::default();
        for ((p, &vi), spontaneous) in points.iter().zip(&v).zip(&self.spontaneous) {
            for (f, vals) in [p.r, p.psi, p.z].iter().enumerate() {
                for d in 0..3 {
                    rpz[f][d].push(vals[d]);
                }
            }
            let frame = Frame::new(p.jet(), scene.r0).ok_or_else(|| {
                Error::Shape(format!("the shape is singular at v = {vi:.6} (r = {:.3e}, |(r', z')| = {:.3e}): it has no regular embedding there", p.r[0], p.r[1].hypot(p.z[1])))
            })?;
            for (k, value) in frame.strains().to_array().into_iter().enumerate() {
                strains[k].push(value);
            }
            density.push(energy::density(&frame, &scene.moduli, spontaneous));
        }
        let [r, psi, z] = rpz;
        let mut fields = vec![
            SampledField {
                name: "r",
                units: "length",
                description: "radius r(v)",
                values: r,
            },
            SampledField {
                name: "psi",
                units: "rad",
                description: "rotation psi(v) about the axis",
                values: psi,
            },
            SampledField {
                name: "z",
                units: "length",
                description: "height z(v) along the axis",
                values: z,
            },
        ];
        if scene.model == ModelKind::Reduced {
            let gamma = model.dofs().field(x, 0);
            let mut g: [Vec<f64>; 3] = Default::default();
            for i in 0..nv {
                let [e] = self.table.fields([&gamma], i);
                (0..3).for_each(|d| g[d].push(e[d]));
            }
            fields.push(SampledField {
                name: "gamma",
                units: "1",
                description: "shear gamma(v) along the rods",
                values: g,
            });
        }
        let all_finite = fields
            .iter()
            .flat_map(|f| f.values.iter().flatten())
            .chain(strains.iter().flatten())
            .chain(&density)
            .all(|x| x.is_finite());
        if !all_finite {
            return Err(Error::Shape(
                "a sampled value is not finite: the shape is singular".into(),
            ));
        }
        Ok(Samples {
            v,
            fields,
            strains,
            density,
            u,
        })
    }
}
