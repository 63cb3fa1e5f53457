//! The surface model of shapes without axial symmetry (MODEL.md §7, issue
//! 40): the fields `r, ψ, z` as functions of `(u, v)`, tensor-product
//! B-splines periodic in `u` (`discretization.n_u`, `p_u`: uniform knots on
//! the circumference `2πR0`) and clamped in `v` on the scene's knots, the
//! general density of [`crate::physics::surface`] integrated by Gauss–Legendre
//! in both directions ([`crate::discretization::tensor`]), with exact
//! gradient and banded Hessian. The energy is `ρ ∫∫ w du dv`; on fields that
//! do not depend on `u` it is the axisymmetric model's (the `u` integral a
//! factor `2πR0`).
//!
//! # Why cylindrical fields
//!
//! MODEL.md §7 offers cylindrical `r, ψ, z` (break down at `r → 0`) or
//! Cartesian components of `x(u, v)` (no such limit). This model uses the
//! cylindrical fields; what was measured (tests/surface_representation.rs,
//! tests/surface_relax.rs):
//!
//! - **Axisymmetric states are in the space exactly.** A `u`-constant ring
//!   of coefficients is the axisymmetric shape, so every axisymmetric
//!   minimum, guess and saved shape embeds without error
//!   ([`SurfaceModel::embed`]); energy, gradient and Hessian agree with the
//!   axisymmetric model's to 1e-13, and the mode blocks of the stability
//!   check are exactly the Hessian's blocks (tests/surface_modes.rs). A
//!   polynomial spline cannot hold a circle: Cartesian periodic cubics
//!   interpolating the stress-free reference cylinder give it an energy of
//!   2.6e-3, 1.1e-4, 6.6e-6, 4.1e-7 per unit length (`K_con = 100`, `B_con
//!   = 1`) at `n_u` = 8, 16, 32, 64 — at `n_u = 16` about 1e-4 of a
//!   typical minimum's energy, a floor under every comparison with the
//!   axisymmetric model.
//! - **The ends stay coefficients.** A value an end fixes (MODEL.md §6, §7
//!   "Ends") is fixed for every `u` by fixing that end's ring of
//!   coefficients; a free one is free per `u`. In Cartesian fields `r = R0`
//!   is the nonlinear `x² + y² = R0²` (and `ψ = 0` a ring a spline cannot
//!   hold), which the endpoint finder and the band, on unconstrained
//!   landscapes, would need multipliers or an edge parametrization for.
//! - **The price: cells bent towards the axis.** The buckled minimum of
//!   `thesis/fig4.1-b-1-1-100` (grown from its compressed state's unstable
//!   mode 1) brings its wall within 0.19–0.24 R0 of the axis. There `θ = u/R0
//!   + ψ` turns fast (`∂u θ ≈ 5/R0`), the fields have sharp features, and
//!   the energy converges slowly in `n_u`: 4.735 at `n_u = 16`, 4.490 at 32
//!   (n = 16). The same cross-section interpolated at `n_u = 16` is off by
//!   2.5e-2 in position in these fields, by 4.6e-3 in Cartesian ones. Such
//!   shapes need `n_u ≥ 32` here (a Cartesian or displaced-axis variant
//!   would need fewer); a shape whose wall reaches the axis is refused by
//!   name ([`SurfaceModel::check_admissible`]), never returned.
//!
//! # The rule in `u`
//!
//! `q_u` Gauss–Legendre points on each of the `n_u` periodic spans (default
//! `p_u + 1`; the scene refuses fewer). It is exact for every piecewise
//! polynomial of degree `2 q_u − 1 ≥ 2 p_u + 1` on the spans, hence for every
//! product of two spline derivatives: the metric, and the second variation
//! at any `u`-independent state (whose jet Hessian does not depend on `u`).
//! Every mode the discretization holds — the discrete Fourier modes `m = 0 …
//! ⌊n_u/2⌋` of the coefficients — is integrated exactly, so the Hessian's
//! spectrum at an axisymmetric state is exactly the union of those modes'
//! blocks (tests/surface_modes.rs). No finite rule integrates the nonlinear
//! energy of a non-axisymmetric state exactly; [`SurfaceModel::rule_check`]
//! re-evaluates a state on twice the points per span in `u` and `v` and
//! reports the difference: 9.5e-5 relative at the buckled minimum above
//! (`n_u = 16`), against 8e-2 for the "minimum" that one point per span
//! certifies there (the Fourier-collocation artifacts of issue 40;
//! tests/surface_relax.rs).

use crate::discretization::bspline::Basis;
use crate::discretization::dofs::Dofs;
use crate::discretization::periodic::{PeriodicBasis, PeriodicKnots};
use crate::discretization::tensor::{JetHessian, SurfaceDensity, TensorLandscape, FIELDS};
use crate::error::{Error, Result};
use crate::model::modes::{ModeBlocks, ModeShape};
use crate::model::Model;
use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::{BandedMetric, Metric};
use crate::numerics::minimize::Norms;
use crate::physics::energy::{Moduli, Spontaneous};
use crate::physics::surface::{self, JET};
use crate::scene::{Around, ModelKind, Scene, Stretching};
use std::f64::consts::PI;

/// The pellicle's general density `w` (MODEL.md §3 on §7's kinematics) at
/// each quadrature point of a surface landscape.
#[derive(Clone, Debug)]
pub struct PellicleSurface {
    pub r0: f64,
    pub moduli: Moduli,
    /// Spontaneous strains at each quadrature point (point order of
    /// [`TensorLandscape::points`]).
    pub spontaneous: Vec<Spontaneous>,
}

impl SurfaceDensity for PellicleSurface {
    fn eval(&self, point: usize, y: &[f64; JET]) -> Option<f64> {
        surface::density(y, self.r0, &self.moduli, &self.spontaneous[point])
    }

    fn eval_gradient(&self, point: usize, y: &[f64; JET]) -> Option<(f64, [f64; JET])> {
        surface::density_gradient(y, self.r0, &self.moduli, &self.spontaneous[point])
    }

    /// (Inlined into the 2-D Hessian, whose AVX2 copy then builds the
    /// density with its instructions.)
    #[inline(always)]
    fn eval_hessian(&self, point: usize, y: &[f64; JET]) -> Option<(f64, [f64; JET], JetHessian)> {
        surface::density_hessian(y, self.r0, &self.moduli, &self.spontaneous[point])
    }
}

/// The surface model of a scene with `discretization.n_u`: its landscape of
/// the free coefficients, ordered `v`-major (`(jv, iu, f)`, see
/// [`crate::discretization::tensor`]).
#[derive(Clone, Debug)]
pub struct SurfaceModel {
    pub landscape: TensorLandscape<PellicleSurface>,
    /// The scene's reference radius `R0` (the circumference is `2πR0`).
    pub r0: f64,
    /// The axisymmetric full model of the same scene (the space
    /// [`SurfaceModel::embed`] maps from; where the actuation depends on
    /// `u`, with the spontaneous strains' means over `u`).
    pub axisymmetric: Model,
}

/// A state re-evaluated on a finer rule and turned about the axis
/// ([`SurfaceModel::rule_check`]): the two checks that a 2-D state is one of
/// the continuum's, not of the rule's or of the mesh's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RuleCheck {
    /// The energy on the model's own rule (energy units).
    pub energy: f64,
    /// The energy on `q_u`, `q_v` twice the model's.
    pub finer_energy: f64,
    /// `|finer − energy| / |finer|`.
    pub relative_difference: f64,
    /// `‖∇Π‖_{M⁻¹}` on the finer rule, `M` the u-averaged L² metric: whether
    /// the state is still a critical point there (energy per length^{3/2}).
    pub finer_gradient_norm: f64,
    /// The energy of the state turned half a knot spacing about the axis
    /// ([`SurfaceModel::turned`]; the actuation turned with it): in the
    /// continuum the turn is a symmetry, so a state the mesh around the
    /// cell resolves keeps its energy (energy units).
    pub turned_energy: f64,
    /// `|turned − energy| / |energy|`: large where the mesh pins a shape
    /// that the continuum would turn freely, or holds one it cannot resolve.
    pub turn_difference: f64,
}

impl RuleCheck {
    /// The state (its index in `rules`) whose check `difference` is the
    /// largest, and that difference (`(0, 0)` for no states).
    pub fn worst(rules: &[RuleCheck], difference: impl Fn(&RuleCheck) -> f64) -> (usize, f64) {
        rules
            .iter()
            .enumerate()
            .map(|(i, r)| (i, difference(r)))
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap_or((0, 0.0))
    }

    /// Whether the finer rule agrees: energy within `energy_tol` relative,
    /// gradient within `gradient_tol`.
    pub fn agrees(&self, energy_tol: f64, gradient_tol: f64) -> bool {
        self.relative_difference <= energy_tol && self.finer_gradient_norm <= gradient_tol
    }

    /// Whether the state is resolved by the rule: its energy within `tol`
    /// relative on the finer rule (the certificate's test).
    pub fn resolved(&self, tol: f64) -> bool {
        self.relative_difference <= tol
    }

    /// Why the rule does not resolve the state to `tol` (`None` where it does).
    pub fn unresolved(&self, tol: f64) -> Option<String> {
        (!self.resolved(tol)).then(|| {
            format!(
                "not resolved: on twice the Gauss points its energy differs by {:.1e} relative (more than {tol:.0e})",
                self.relative_difference
            )
        })
    }

    /// The warning where the turned state's energy differs by more than
    /// `tol` relative: part of a command's verdict (`relax` and `neb` exit
    /// 3), not of the certificate `is_minimum` (docs/surface.md, "Turned
    /// half a knot spacing").
    pub fn turn_warning(&self, tol: f64) -> Option<String> {
        (self.turn_difference > tol).then(|| {
            format!(
                "not resolved by the mesh around the cell: turned half a knot spacing about the axis its energy differs by {:.1e} relative (more than {tol:.0e}; the continuum's energy does not change); raise discretization.n_u",
                self.turn_difference
            )
        })
    }
}

/// The discretization around the cell that `scene` asks for, or the
/// refusal naming `discretization.n_u`.
pub fn around_of(scene: &Scene) -> Result<Around> {
    scene.discretization.around.ok_or_else(|| Error::Scene {
        file: scene.name.clone(),
        key: "discretization.n_u".into(),
        reason:
            "missing: shapes without axial symmetry need the number of coefficients around the cell"
                .into(),
    })
}

impl SurfaceModel {
    /// The surface model of `scene` (which must set `discretization.n_u`;
    /// the scene's validation has refused the reduced model and projected
    /// stretching with it): the spontaneous strains at every Gauss point
    /// of `(u, v)`, with the actuation around the cell where the scene has
    /// one ([`Scene::spontaneous_around`]).
    pub fn new(scene: &Scene) -> Result<Self> {
        let a = around_of(scene)?;
        Self::with_rule(scene, a.q, scene.discretization.q)
    }

    /// The surface model of `scene` with `q_u` Gauss points per span in `u`
    /// and `q_v` per span in `v` (any `≥ 1`: under-integrated rules are for
    /// studies of what they admit).
    pub fn with_rule(scene: &Scene, q_u: usize, q_v: usize) -> Result<Self> {
        Self::turned_model(scene, q_u, q_v, 0.0)
    }

    /// [`SurfaceModel::with_rule`] with the actuation around the cell
    /// turned: the spontaneous strains at `u` those of the scene at `u +
    /// turn` (length), the model in which [`SurfaceModel::turned`] states
    /// have their unturned energies.
    pub fn turned_model(scene: &Scene, q_u: usize, q_v: usize, turn: f64) -> Result<Self> {
        let a = around_of(scene)?;
        if scene.model != ModelKind::Full || scene.discretization.stretching != Stretching::Standard
        {
            return Err(Error::Scene {
                file: scene.name.clone(),
                key: "discretization.n_u".into(),
                reason: "the surface model is the full model with standard stretching".into(),
            });
        }
        if q_u == 0 || q_v == 0 {
            return Err(Error::Refused(
                "a rule needs at least one Gauss point per span".into(),
            ));
        }
        let d = &scene.discretization;
        let v = Basis::new(d.knots(scene.l0), q_v);
        let u = PeriodicBasis::new(PeriodicKnots::new(a.n, a.p, 2.0 * PI * scene.r0), q_u);
        let (n_u, n_v) = (a.n, v.n());
        let bc = scene.boundary.clone();
        let dofs = Dofs::new(n_v * n_u, FIELDS, |i, f| match i / n_u {
            0 => bc.base[f],
            jv if jv == n_v - 1 => bc.top[f],
            _ => None,
        });
        let mut spontaneous = Vec::with_capacity(u.points() * v.points());
        for &vk in &v.v {
            if scene.actuation_depends_on_u() {
                spontaneous.extend(
                    u.u.iter()
                        .map(|&uk| scene.spontaneous_around(uk + turn, vk)),
                );
            } else {
                spontaneous.extend(std::iter::repeat_n(scene.spontaneous_at(vk), u.points()));
            }
        }
        let mut axis_scene = scene.clone();
        axis_scene.discretization.q = q_v;
        Ok(SurfaceModel {
            landscape: TensorLandscape {
                u,
                v,
                dofs,
                density: PellicleSurface {
                    r0: scene.r0,
                    moduli: scene.moduli,
                    spontaneous,
                },
                prefactor: scene.moduli.rho,
            },
            r0: scene.r0,
            axisymmetric: Model::new(&axis_scene),
        })
    }

    /// Coefficients per field around the cell.
    pub fn n_u(&self) -> usize {
        self.landscape.n_u()
    }

    /// Coefficients per field along the cell.
    pub fn n_v(&self) -> usize {
        self.landscape.n_v()
    }

    /// Which coefficients are free (spline index `jv n_u + iu`).
    pub fn dofs(&self) -> &Dofs {
        &self.landscape.dofs
    }

    /// The full coefficient arrays of `r, ψ, z` for free coefficients `x`,
    /// each of `n_v n_u` entries at `jv n_u + iu` (`v` index `jv`, `u` index
    /// `iu`).
    pub fn coefficients(&self, x: &[f64]) -> [Vec<f64>; 3] {
        std::array::from_fn(|f| self.dofs().field(x, f))
    }

    /// The free coefficients of the full arrays `c` (as
    /// [`SurfaceModel::coefficients`]; fixed entries ignored).
    pub fn free_of(&self, c: &[Vec<f64>; 3]) -> Vec<f64> {
        self.dofs().free_of(c)
    }

    /// The axisymmetric state `x` (free coefficients of the scene's
    /// axisymmetric model, [`SurfaceModel::axisymmetric`]) as a surface:
    /// every ring of coefficients `u`-constant (a periodic spline with equal
    /// coefficients is that constant). Refused where `x` has the wrong size.
    pub fn embed(&self, x: &[f64]) -> Result<Vec<f64>> {
        let axis = self.axisymmetric.dofs();
        if x.len() != axis.free() {
            return Err(Error::Refused(format!(
                "the axisymmetric state has {} coefficients, the scene's axisymmetric model {}: it belongs to another scene",
                x.len(),
                axis.free()
            )));
        }
        let fields = axis.fields_of(x);
        let n_u = self.n_u();
        let c: [Vec<f64>; 3] = std::array::from_fn(|f| {
            fields[f]
                .iter()
                .flat_map(|&cf| std::iter::repeat_n(cf, n_u))
                .collect()
        });
        Ok(self.free_of(&c))
    }

    /// The `u`-average of the state `x` as free coefficients of the
    /// axisymmetric model: each ring's mean coefficient (the mean of a
    /// uniform periodic spline's coefficients is its mean value over `u`).
    pub fn mean_over_u(&self, x: &[f64]) -> Vec<f64> {
        let n_u = self.n_u();
        let c = self.coefficients(x);
        let means: Vec<Vec<f64>> = c
            .iter()
            .map(|f| {
                f.chunks(n_u)
                    .map(|ring| ring.iter().sum::<f64>() / n_u as f64)
                    .collect()
            })
            .collect();
        self.axisymmetric.dofs().free_of(&means)
    }

    /// The coefficients in `u` of the periodic splines that interpolate
    /// `cos(m u/R0)` and `sin(m u/R0)` at the Greville abscissae.
    pub fn fourier_coefficients(&self, m: usize) -> Result<[Vec<f64>; 2]> {
        let knots = &self.landscape.u.knots;
        let k = m as f64 / self.r0;
        let fail = || Error::Solver("the periodic interpolation is singular (rounding)".into());
        Ok([
            knots.interpolate(|u| (k * u).cos()).ok_or_else(fail)?,
            knots.interpolate(|u| (k * u).sin()).ok_or_else(fail)?,
        ])
    }

    /// `x` plus `amplitude` times the mode-`m` perturbation `shape`
    /// (`δf = a_f(v) cos(mu/R0) + b_f(v) sin(mu/R0)` on the axisymmetric
    /// model's coefficients in `v`, as [`crate::model::modes`] gives it), its
    /// `u` dependence interpolated by the periodic splines
    /// ([`SurfaceModel::fourier_coefficients`]; exact in `v`, `O(h^{p_u+1})`
    /// in `u`). Entries at fixed coefficients are left out (a mode's are
    /// zero there).
    pub fn add_mode(
        &self,
        x: &[f64],
        m: usize,
        shape: &ModeShape,
        amplitude: f64,
    ) -> Result<Vec<f64>> {
        let n_v = self.n_v();
        if shape.a.iter().chain(&shape.b).any(|f| f.len() != n_v) {
            return Err(Error::Refused(format!(
                "the mode has coefficients for another mesh (not {n_v} per field)"
            )));
        }
        let [cos, sin] = self.fourier_coefficients(m)?;
        let n_u = self.n_u();
        let mut c = self.coefficients(x);
        for (f, cf) in c.iter_mut().enumerate() {
            for jv in 0..n_v {
                let (a, b) = (shape.a[f][jv], shape.b[f][jv]);
                for iu in 0..n_u {
                    cf[jv * n_u + iu] += amplitude * (a * cos[iu] + b * sin[iu]);
                }
            }
        }
        Ok(self.free_of(&c))
    }

    /// The `mode:M:A` start: the axisymmetric state `x` (free coefficients
    /// of [`SurfaceModel::axisymmetric`]) embedded, plus `amplitude` times
    /// its lowest mode-`m` eigenvector of the stability check (M-orthonormal
    /// in the u-averaged L² metric, so `amplitude` is the perturbation's RMS
    /// size over the surface, a length^{3/2}; its sign is the eigensolver's).
    pub fn mode_guess(&self, x: &[f64], m: usize, amplitude: f64) -> Result<Vec<f64>> {
        let blocks = ModeBlocks::new(&self.axisymmetric, x)?;
        let block = blocks.block(m);
        let lowest = block
            .lowest(1)
            .and_then(|l| l.into_iter().next())
            .ok_or_else(|| {
                Error::Solver(format!(
                    "mode {m} has no eigenvector (no free coefficients, or a non-finite block)"
                ))
            })?;
        let shape = block.vector(&lowest).shape;
        self.add_mode(&self.embed(x)?, m, &shape, amplitude)
    }

    /// The state `x` shifted by `steps` knot spacings `2πR0/n_u` in `u`
    /// (the fields at `u` become those at `u − steps h`): a cyclic shift of
    /// every ring of coefficients, a symmetry of the energy where the
    /// actuation does not depend on `u`.
    pub fn shifted(&self, x: &[f64], steps: usize) -> Vec<f64> {
        let n_u = self.n_u();
        let mut c = self.coefficients(x);
        for f in c.iter_mut() {
            for ring in f.chunks_mut(n_u) {
                ring.rotate_right(steps % n_u);
            }
        }
        self.free_of(&c)
    }

    /// The mirror image of the state `x` (a left-handed cell for a
    /// right-handed one): reflected through the plane through the axis at
    /// `u = 0`, so that `r̃(u, v) = r(−u, v)`, `ψ̃(u, v) = −ψ(−u, v)`, `z̃(u,
    /// v) = z(−u, v)`. Exact on the splines: the periodic function `N_j`
    /// (support `[j h, (j + p + 1) h]`) reflected is `N_k`, `k = −j − p − 1`
    /// mod `n_u`. The mirror flips `κ1` and `τ` (MODEL.md §3): it is a
    /// symmetry of the energy where `κ1*`, `τ*` are odd in `u` (zero where
    /// they do not depend on it), `κ2*`, `κ_con*` even, and the ends' fixed
    /// values are kept ([`SurfaceModel::mirror_is_symmetry`]).
    pub fn mirrored(&self, x: &[f64]) -> Vec<f64> {
        self.free_of(&self.mirrored_fields(x))
    }

    /// The full coefficient arrays of [`SurfaceModel::mirrored`] (the fixed
    /// ones mirrored too).
    fn mirrored_fields(&self, x: &[f64]) -> [Vec<f64>; 3] {
        let (n_u, p) = (self.n_u(), self.landscape.u.knots.degree());
        let mut c = self.coefficients(x);
        for (f, field) in c.iter_mut().enumerate() {
            let sign = if f == 1 { -1.0 } else { 1.0 };
            for ring in field.chunks_mut(n_u) {
                let old = ring.to_vec();
                for (k, value) in ring.iter_mut().enumerate() {
                    *value = sign * old[(3 * n_u - k - p - 1) % n_u];
                }
            }
        }
        c
    }

    /// Whether the mirror is a symmetry of the model at the states
    /// `points`: it keeps the fixed coefficients (to `1e-12` of their size)
    /// and the energy of every point (to `1e-10` relative).
    pub fn mirror_is_symmetry(&self, points: &[Vec<f64>]) -> bool {
        points.iter().all(|x| {
            let image = self.mirrored_fields(x);
            let y = self.free_of(&image);
            let kept = self.coefficients(&y);
            let fixed_kept = image.iter().zip(&kept).all(|(a, b)| {
                a.iter()
                    .zip(b)
                    .all(|(a, b)| (a - b).abs() <= 1e-12 * (1.0 + a.abs()))
            });
            fixed_kept
                && match (self.landscape.energy(x), self.landscape.energy(&y)) {
                    (Some(a), Some(b)) => (a - b).abs() <= 1e-10 * a.abs().max(1e-300),
                    _ => false,
                }
        })
    }

    /// The state `x` turned about the axis by `turn` (length along `u`):
    /// every field at `u` taken from `u + turn`, interpolated on the
    /// periodic splines at their Greville abscissae (exact where `turn` is
    /// a multiple of the knot spacing, [`SurfaceModel::shifted`];
    /// `O(h^{p_u + 1})` otherwise). With `ψ` relabelled too the cell turns as a rigid
    /// body by `−turn/R0` besides its material lines, so the ends' fixed
    /// values stay. A symmetry of the continuum's energy where the
    /// actuation turns with it.
    pub fn turned(&self, x: &[f64], turn: f64) -> Result<Vec<f64>> {
        let t = self.landscape.u.knots.shift_operator(turn).ok_or_else(|| {
            Error::Solver("the periodic interpolation is singular (rounding)".into())
        })?;
        let n_u = self.n_u();
        let mut c = self.coefficients(x);
        for f in c.iter_mut() {
            for ring in f.chunks_mut(n_u) {
                let to = &t * nalgebra::DVector::from_column_slice(ring);
                ring.copy_from_slice(to.as_slice());
            }
        }
        Ok(self.free_of(&c))
    }

    /// The jet (`r, ψ, z` and their `∂u, ∂v, ∂uu, ∂uv, ∂vv`, in
    /// [`crate::physics::surface`]'s order) of the state `x` at `(u, v)`.
    pub fn jet_at(&self, x: &[f64], u: f64, v: f64) -> [f64; JET] {
        let c = self.coefficients(x);
        let knots_v = &self.landscape.v.knots;
        let knots_u = &self.landscape.u.knots;
        let sv = knots_v.span(v);
        let dv = knots_v.basis_derivatives(sv, v);
        let (su, du) = knots_u.basis_derivatives(u);
        let (n_u, p_v) = (self.n_u(), knots_v.degree);
        let mut y = [0.0; JET];
        for (e, &(alpha, beta)) in crate::discretization::tensor::ORDERS.iter().enumerate() {
            for (a, nu) in du[alpha].iter().enumerate() {
                let iu = knots_u.index(su, a);
                for (b, nv) in dv[beta].iter().enumerate() {
                    let i = (sv - p_v + b) * n_u + iu;
                    for f in 0..FIELDS {
                        y[surface::index(f, e)] += nu * nv * c[f][i];
                    }
                }
            }
        }
        y
    }

    /// Refuses a shape that does not exist or that cylindrical fields cannot
    /// hold: singular at a quadrature point, or with a wall that reaches the
    /// axis (`r ≤ 0`). `r > 0` everywhere follows from positive
    /// coefficients (a spline lies in their convex hull); where some are not,
    /// `r` is sampled on 8 × 8 points per span and the lowest value named.
    pub fn check_admissible(&self, x: &[f64]) -> Result<()> {
        let c = self.coefficients(x);
        if c[0].iter().any(|r| *r <= 0.0) {
            let (n_u, spans_v) = (self.n_u(), self.landscape.v.knots.spans());
            let (period, l0) = (
                self.landscape.u.knots.period(),
                self.landscape.v.knots.length(),
            );
            let mut worst = (f64::INFINITY, 0.0, 0.0);
            for i in 0..=8 * n_u {
                for j in 0..=8 * spans_v {
                    let (u, v) = (
                        period * i as f64 / (8 * n_u) as f64,
                        l0 * j as f64 / (8 * spans_v) as f64,
                    );
                    let r = self.jet_at(x, u, v)[0];
                    if r < worst.0 {
                        worst = (r, u, v);
                    }
                }
            }
            if worst.0 <= 0.0 {
                return Err(Error::Shape(format!(
                    "the wall reaches the axis (r = {:.3e} at u = {:.4}, v = {:.4}): the cylindrical fields r, ψ, z of the surface model cannot hold a cell bent past its own radius",
                    worst.0, worst.1, worst.2
                )));
            }
        }
        if self.landscape.energy(x).is_none() {
            return Err(Error::Shape(
                "the surface is singular at a quadrature point (r ≤ 0 or x_u × x_v = 0 or x_v = 0)"
                    .into(),
            ));
        }
        Ok(())
    }

    /// The smallest `r` over the quadrature points of `x` (length), or
    /// `None` where none is finite.
    pub fn min_radius(&self, x: &[f64]) -> Option<f64> {
        self.landscape
            .jets(x)
            .iter()
            .map(|y| y[0])
            .fold(None, |m: Option<f64>, r| Some(m.map_or(r, |m| m.min(r))))
    }

    /// `x` re-evaluated on twice the Gauss points per span in `u` and in
    /// `v` (the energy's difference and the gradient there), and turned
    /// half a knot spacing about the axis on the model's own rule
    /// ([`SurfaceModel::turned`], the actuation turned with it: the energy's
    /// difference). Refused where `x` is singular on either rule or turned.
    pub fn rule_check(&self, x: &[f64], scene: &Scene) -> Result<RuleCheck> {
        let (q_u, q_v) = (self.landscape.u.q, self.landscape.v.q);
        let finer = SurfaceModel::with_rule(scene, 2 * q_u, 2 * q_v)?;
        let singular = || Error::Shape("the state is singular on the finer rule".into());
        let energy = self.landscape.energy(x).ok_or_else(singular)?;
        let (finer_energy, g) = finer.landscape.gradient(x).ok_or_else(singular)?;
        let metric = self.metric()?;
        let turn = 0.5 * self.landscape.u.knots.spacing();
        let turned_actuation;
        let landscape = if scene.actuation_depends_on_u() {
            turned_actuation = SurfaceModel::turned_model(scene, q_u, q_v, turn)?;
            &turned_actuation.landscape
        } else {
            &self.landscape
        };
        let turned_energy = landscape
            .energy(&self.turned(x, turn)?)
            .ok_or_else(|| Error::Shape("the state turned about the axis is singular".into()))?;
        let relative = |a: f64, b: f64| (a - b).abs() / b.abs().max(f64::MIN_POSITIVE);
        Ok(RuleCheck {
            energy,
            finer_energy,
            relative_difference: relative(energy, finer_energy),
            finer_gradient_norm: metric.dual_norm(&g),
            turned_energy,
            turn_difference: relative(turned_energy, energy),
        })
    }

    /// The exact Gram matrices `∫ N⁽ᵈ⁾ N⁽ᵈ⁾ du` (`d = 0, 1, 2`, dense `n_u ×
    /// n_u`) of the periodic basis, by `p_u + 1` points per span whatever
    /// the energy's rule.
    fn u_grams(&self) -> [Vec<f64>; 3] {
        let knots = self.landscape.u.knots.clone();
        let q = knots.degree() + 1;
        let basis = PeriodicBasis::new(knots, q);
        std::array::from_fn(|d| basis.derivative_gram(d))
    }

    /// `Σ_terms (1/2πR0) ∫∫ (δr_t² + R0² δψ_t² + δz_t²) du dv` on the free
    /// coefficients, for the terms `(weight, u order, v order)`: the
    /// Kronecker products of the exact `u` and `v` Gram matrices.
    fn gram(&self, terms: &[(f64, usize, usize)]) -> SymBanded {
        let dofs = self.dofs();
        let (n_u, n_v, p_v) = (self.n_u(), self.n_v(), self.landscape.v.degree());
        let gu = self.u_grams();
        let vbasis = Basis::new(self.landscape.v.knots.clone(), p_v + 1);
        let gv: Vec<SymBanded> = (0..3).map(|d| vbasis.derivative_gram(d)).collect();
        let fw = [1.0, self.r0 * self.r0, 1.0];
        let average = 1.0 / (2.0 * PI * self.r0);
        let mut m = SymBanded::zeros(dofs.free(), self.landscape.bandwidth());
        for jv in 0..n_v {
            for jv2 in jv..(jv + p_v + 1).min(n_v) {
                for iu in 0..n_u {
                    for iu2 in 0..n_u {
                        let value: f64 = terms
                            .iter()
                            .map(|&(w, du, dv)| w * gu[du][iu * n_u + iu2] * gv[dv].get(jv, jv2))
                            .sum();
                        if value == 0.0 {
                            continue;
                        }
                        for (f, w) in fw.iter().enumerate() {
                            if let (Some(a), Some(b)) =
                                (dofs.index(jv * n_u + iu, f), dofs.index(jv2 * n_u + iu2, f))
                            {
                                if a <= b || jv != jv2 {
                                    m.add(a, b, average * w * value);
                                }
                            }
                        }
                    }
                }
            }
        }
        m
    }

    /// The u-averaged L² metric `(1/2πR0) ∫∫ (δr² + R0² δψ² + δz²) du dv`
    /// on the free coefficients (length³ per squared coefficient): on
    /// `u`-constant directions the axisymmetric model's
    /// [`Model::l2_metric`], and the metric of [`crate::model::modes`].
    pub fn l2_metric(&self) -> SymBanded {
        self.gram(&[(1.0, 0, 0)])
    }

    /// The u-averaged H² metric: [`SurfaceModel::l2_metric`] plus `R0⁴` times
    /// `(1/2πR0) ∫∫ |∂²δ|² du dv` (`|∂²δ|² = δ_uu² + 2δ_uv² + δ_vv²` per
    /// field, weighted as there): on `u`-constant directions the axisymmetric
    /// [`Model::step_metric`].
    pub fn step_matrix(&self) -> SymBanded {
        let r4 = self.r0.powi(4);
        self.gram(&[(1.0, 0, 0), (r4, 0, 2), (2.0 * r4, 1, 1), (r4, 2, 0)])
    }

    /// The L² metric ready to apply and invert.
    pub fn metric(&self) -> Result<BandedMetric> {
        BandedMetric::new(self.l2_metric()).ok_or_else(|| {
            Error::Solver(
                "the surface's L² metric is not positive definite (no free coefficients?)".into(),
            )
        })
    }

    /// The endpoint finder's norms: steps in the H² metric, the gradient in
    /// the L² metric's dual (as [`crate::jobs::transition::solver_norms`]
    /// for the axisymmetric model).
    pub fn norms(&self) -> Result<Norms> {
        Ok(Norms {
            step: BandedMetric::new(self.step_matrix()).ok_or_else(|| {
                Error::Solver("the surface's H² metric is not positive definite".into())
            })?,
            residual: self.metric()?,
        })
    }
}

/// The surface model is the landscape of its free coefficients.
impl Landscape for SurfaceModel {
    fn dim(&self) -> usize {
        self.landscape.dim()
    }
    fn energy(&self, x: &[f64]) -> Option<f64> {
        self.landscape.energy(x)
    }
    fn gradient(&self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
        self.landscape.gradient(x)
    }
    fn hessian(&self, x: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
        self.landscape.hessian(x)
    }
    fn gradient_into(&self, x: &[f64], grad: &mut [f64]) -> Option<f64> {
        self.landscape.gradient_into(x, grad)
    }
    fn hessian_into(&self, x: &[f64], grad: &mut [f64], hess: &mut SymBanded) -> Option<f64> {
        self.landscape.hessian_into(x, grad, hess)
    }
}
