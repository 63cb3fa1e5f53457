//! Scenes: the TOML files under `configs/` that say what to compute, as the
//! types here hold them. Parsing refuses unknown keys ([`file`]), and
//! [`Scene::from_toml`] ([`source`]) validates every value before any work is
//! done ([`validate`] per table, [`boundary`] for the presets), naming the key
//! and the reason when it refuses one ([`check`]).

mod boundary;
mod check;
mod file;
pub mod resources;
pub mod source;
mod validate;

use crate::numerics::minimize::SolverSettings;
use crate::numerics::neb::NebSettings;
use crate::physics::energy::{Moduli, Spontaneous};
use serde::Deserialize;

/// Fields of the full model: radius `r`, rotation `ψ`, height `z`.
pub const FIELD_NAMES: [&str; 3] = ["r", "psi", "z"];
/// The field of the reduced model: the shear `γ`.
pub const REDUCED_FIELD_NAMES: [&str; 1] = ["gamma"];

/// The tables whose numeric keys define the energy landscape (and so may be
/// varied by `pellicle continue`).
pub const PARAMETER_TABLES: [&str; 4] = ["geometry", "moduli", "spontaneous", "boundary"];

/// Which model a scene uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// Three fields `r, ψ, z` and all six energy terms (MODEL.md §1–3).
    Full,
    /// Inextensible rods and connectors: the shear `γ` alone (MODEL.md §4).
    Reduced,
}

impl ModelKind {
    /// Whether energy term `k` (in [`crate::physics::energy::TERM_NAMES`] order) exists in
    /// this model: the reduced model has no stretching terms.
    pub fn has_term(&self, k: usize) -> bool {
        *self == ModelKind::Full || k >= 2
    }

    /// `"full"` or `"reduced"`, as in scene files.
    pub fn name(&self) -> &'static str {
        match self {
            ModelKind::Full => "full",
            ModelKind::Reduced => "reduced",
        }
    }
}

/// A validated scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Short name (the file stem unless the file sets `name`).
    pub name: String,
    /// The TOML text the scene was read from (stored in every output file).
    pub source: String,
    pub model: ModelKind,
    /// Reference radius `R0`.
    pub r0: f64,
    /// Reference length `L0`.
    pub l0: f64,
    pub moduli: Moduli,
    /// Spontaneous `κ1*, κ2*, τ*, κ_con*` as functions of `v` (their means
    /// over `u` where [`Scene::actuation`] adds terms that depend on `u`).
    pub spontaneous: [StrainProfile; 4],
    /// Terms of the spontaneous strains' Fourier series around the cell
    /// (`[[spontaneous.around]]`; none for uniform actuation), which need
    /// `discretization.n_u`.
    pub actuation: Vec<Actuation>,
    pub boundary: Boundary,
    pub discretization: Discretization,
    pub solver: SolverSettings,
    /// `solver.nested`: relax by nested iteration from coarser uniform meshes
    /// (`crate::jobs::nested`; default true).
    pub solver_nested: bool,
    pub output: OutputSettings,
    pub neb: NebScene,
    pub checkpoint: CheckpointEvery,
    /// `[stability]`: the check of an axisymmetric state against
    /// non-axisymmetric modes.
    pub stability: StabilitySettings,
    /// The discretization error the scene accepts, and whether the jobs adapt
    /// the knots by themselves where it is far exceeded.
    pub accuracy: Accuracy,
}

/// How accurate a scene's results must be (`discretization.tolerance`,
/// `discretization.auto_adapt`): where a minimum's estimated relative
/// discretization error exceeds [`Accuracy::AUTO_FACTOR`] × `tolerance`,
/// `relax` adapts the knots to `tolerance` (as `relax --adapt`), and `neb`
/// adapts them to its endpoints and barrier (as `neb --adapt`), unless
/// `auto_adapt` is false.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accuracy {
    /// The relative discretization error aimed at (default 1e-3, the level
    /// above which the jobs warn).
    pub tolerance: f64,
    pub auto_adapt: bool,
}

impl Accuracy {
    /// How far over the tolerance an estimate must be for the jobs to adapt
    /// the knots by themselves: a wide margin, so that a scene near its
    /// tolerance runs on its own knots and only a badly unresolved one (such
    /// as the locked `stress/stiff-k1e8`, 98 % off at n = 16) is adapted.
    pub const AUTO_FACTOR: f64 = 10.0;

    /// Whether an estimated relative error `estimate` calls for adapting.
    pub fn wants_adapting(&self, estimate: f64) -> bool {
        self.auto_adapt && estimate > Self::AUTO_FACTOR * self.tolerance
    }
}

/// The default highest mode of the check against non-axisymmetric shapes
/// (`stability.modes`), from the lowest eigenvalue of each mode `m = 1 ..=
/// 16, 24, 32, 48, 64` at the 43 relaxed minima of the shipped scenes of the
/// full model (tests/stability.rs): every minimum that is unstable in some
/// mode is unstable in one up to 3, and at every other the lowest eigenvalue
/// never falls from mode 2 on (it rises towards a plateau), so the modes up
/// to 4 give every verdict that the modes up to 64 give there. Each mode
/// costs about as much as a slicing of the Hessian at twice its size.
pub const DEFAULT_MODES: usize = 4;

/// The check of an axisymmetric state against non-axisymmetric shapes
/// (MODEL.md §7): its Fourier modes `m = 1 ..= modes` (none for 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StabilitySettings {
    pub modes: usize,
}

/// Which inner product the band uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MetricKind {
    /// The L² metric of the fields through the Gram matrix (converges under refinement).
    L2,
    /// The plain Euclidean metric on coefficients (for comparison).
    Euclidean,
}

/// What preconditions the band optimizer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PreconditionerKind {
    /// The optimizer follows the NEB forces in the band's metric.
    None,
    /// The mean Hessian of the two endpoints (Newton-like steps on stiff scenes).
    Hessian,
    /// Each image's own Hessian, made positive definite and shifted by `neb.shift`,
    /// recomputed every `neb.refresh` iterations (Newton-like steps along the whole
    /// band, for stiff scenes).
    Local,
}

/// The band optimizer's preconditioner as a scene resolves it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BandPreconditioner {
    None,
    /// The endpoints' mean Hessian.
    Hessian,
    /// Each image's own Hessian, shifted by `shift` (energy per squared metric
    /// length; default 10 × the spring constant, which has the same units) and
    /// recomputed every `refresh` iterations (default 10).
    Local {
        shift: f64,
        refresh: usize,
    },
}

/// The transition-path job of a scene: its endpoints and band settings.
#[derive(Clone, Debug, PartialEq)]
pub struct NebScene {
    /// Guesses (as for `relax --guess`) of the two endpoints, if the scene names them.
    pub from: Option<String>,
    pub to: Option<String>,
    /// Movable images of the initial band (a band from a path file keeps its own).
    pub images: usize,
    pub settings: NebSettings,
    pub metric: MetricKind,
    /// Metric size of the smooth perturbation added to the initial linear band.
    pub perturbation: f64,
    /// Whether the initial linear band grows from one movable image to `images`
    /// (stages relaxed without climbing, see `neb::grow`) instead of starting with
    /// all of them (default true).
    pub grow: bool,
    /// `neb.lowest_path` (default true): where the band between the two
    /// endpoints meets intermediate minima (or does not converge and its dips
    /// relax to minima other than its ends), the path reported is the lowest
    /// through the network of the minima it met ([`crate::jobs::lowest`]),
    /// not the chain the straight band split into (or the band); on a 2-D
    /// scene [`crate::jobs::surface_lowest`].
    pub lowest_path: bool,
    pub preconditioner: BandPreconditioner,
}

/// How often `neb` and `continue` write their checkpoints besides on SIGTERM
/// and SIGINT (`[checkpoint]`: `every`, `seconds`): after that many band
/// iterations or branch steps, or seconds, since the last one, whichever comes
/// first; never where neither is given.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CheckpointEvery {
    pub iterations: Option<usize>,
    /// Wall-clock seconds.
    pub seconds: Option<f64>,
}

/// A spontaneous strain as a function of `v`: a constant, or a piecewise-linear
/// table whose `v` values increase strictly and cover `[0, L0]`.
#[derive(Clone, Debug, PartialEq)]
pub enum StrainProfile {
    Constant(f64),
    Table { v: Vec<f64>, value: Vec<f64> },
}

impl StrainProfile {
    /// The value at `v`.
    pub fn at(&self, v: f64) -> f64 {
        match self {
            StrainProfile::Constant(c) => *c,
            StrainProfile::Table { v: vs, value } => {
                let i = vs.partition_point(|x| *x <= v).clamp(1, vs.len() - 1);
                let t = (v - vs[i - 1]) / (vs[i] - vs[i - 1]);
                value[i - 1] + t * (value[i] - value[i - 1])
            }
        }
    }
}

/// The spontaneous strains' names in scene files, in the order of
/// [`Spontaneous`] (`κ1*, κ2*, τ*, κ_con*`).
pub const STRAIN_NAMES: [&str; 4] = ["kappa1", "kappa2", "tau", "kappa_con"];

/// One term of a spontaneous strain's Fourier series in `u` (rods actuated
/// around the cell, MODEL.md §7 "Actuation"): `cos(v) cos(m u/R0) + sin(v)
/// sin(m u/R0)` added to strain `strain` ([`STRAIN_NAMES`] order), with
/// `m ≥ 1` and each coefficient a constant or a table in `v` (per unit
/// length, as the strain).
#[derive(Clone, Debug, PartialEq)]
pub struct Actuation {
    pub strain: usize,
    pub m: usize,
    pub cos: StrainProfile,
    pub sin: StrainProfile,
}

/// Fixed values at one end, one per field of the model (`[r, ψ, z]` or `[γ]`),
/// `None` where free.
pub type End = Vec<Option<f64>>;

/// Boundary conditions at the base `v = 0` and the top `v = L0`.
#[derive(Clone, Debug, PartialEq)]
pub struct Boundary {
    pub base: End,
    pub top: End,
    /// The reduced model's height constraint `∫₀^L0 z' dv = height` (preset `b`:
    /// `L0 − δ`), held by a Lagrange multiplier, the axial force; `None` for the
    /// full model, whose ends fix `z`.
    pub height: Option<f64>,
    /// The reduced model's end rotation `ψ(L0) = ψ(0) = 0` (preset `c`), held by
    /// the shear's symmetry about the middle ([`crate::jobs::inextensible`]); `false`
    /// for the full model, whose ends fix `ψ` directly.
    pub rotation_held: bool,
}

/// B-spline discretization: `n` coefficients per field, degree `p`, `q` Gauss points
/// per span, knots graded toward both ends by `grading` (the middle span over an end
/// span; 1 is uniform, see [`crate::discretization::bspline::Knots::graded`]), or the explicit
/// interior knots `interior` (then `n = interior.len() + p + 1` and `grading = 1`).
#[derive(Clone, Debug, PartialEq)]
pub struct Discretization {
    pub n: usize,
    pub p: usize,
    pub q: usize,
    pub grading: f64,
    /// Explicit interior knots (strictly increasing in `(0, L0)`), if the scene gives them.
    pub interior: Option<Vec<f64>>,
    /// How the stretching strains enter the energy.
    pub stretching: Stretching,
    /// The discretization around the cell (`discretization.n_u`, `p_u`,
    /// `q_u`) of a surface without axial symmetry; `None` (no `n_u`) for
    /// today's axisymmetric fields of `v` alone.
    pub around: Option<Around>,
}

/// The fields' discretization in `u` around the cell, for shapes without
/// axial symmetry ([`crate::model::surface`]): periodic B-splines of degree
/// `p` (≥ 3, default 3) on `n ≥ p + 1` uniform spans of the circumference
/// `2πR0`, integrated by `q ≥ p + 1` Gauss points per span (default `p + 1`,
/// the least that integrates every product of two splines exactly).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Around {
    pub n: usize,
    pub p: usize,
    pub q: usize,
}

/// How the stretching energy is discretized (`discretization.stretching`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stretching {
    /// `½ K ∫ ε² dv` at the Gauss points (`"standard"`; locks at stiff `K`).
    Standard,
    /// The strains' moments against the splines of degree `p − 1`, `½ K bᵀAb`
    /// (`"projected"`, locking-free; see [`crate::discretization::projection`]).
    Projected,
}

impl Discretization {
    /// The clamped knot vector on `[0, l0]`: the explicit interior knots, or `n`
    /// coefficients graded by `grading`.
    pub fn knots(&self, l0: f64) -> crate::discretization::bspline::Knots {
        match &self.interior {
            Some(k) => crate::discretization::bspline::Knots::from_interior(self.p, l0, k),
            None => crate::discretization::bspline::Knots::graded(self.n, self.p, l0, self.grading),
        }
    }
}

/// Where and how finely results are written.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSettings {
    /// Default output file (relative to the working directory).
    pub path: String,
    /// Number of uniform `v` samples for fields and strains.
    pub samples_v: usize,
    /// Number of `u` samples around the circumference for the 3D surface.
    pub samples_u: usize,
    /// `output.surfaces`: whether files store their shapes' 3-D surfaces
    /// (`None`: each kind's default, [`OutputSettings::surfaces_of`]).
    pub surfaces: Option<bool>,
}

/// The files whose shapes may carry their 3-D surfaces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceFile {
    /// A shape file (one shape): its surface is stored unless the scene says
    /// `output.surfaces = false`.
    Shape,
    /// A path file (a shape per image): the surfaces are stored only where the
    /// scene says `output.surfaces = true` (they are a pure function of the
    /// sampled `r, ψ, z`, which the Python package turns into the surface).
    Path,
}

impl OutputSettings {
    /// Whether a file of kind `file` stores its shapes' surfaces.
    pub fn surfaces_of(&self, file: SurfaceFile) -> bool {
        self.surfaces.unwrap_or(file == SurfaceFile::Shape)
    }
}

impl Scene {
    /// Names of the spline fields of the scene's model.
    pub fn field_names(&self) -> &'static [&'static str] {
        match self.model {
            ModelKind::Full => &FIELD_NAMES,
            ModelKind::Reduced => &REDUCED_FIELD_NAMES,
        }
    }

    /// Spontaneous strains `[κ1*, κ2*, τ*, κ_con*]` at `v` (their means over
    /// `u` where the actuation depends on `u`).
    pub fn spontaneous_at(&self, v: f64) -> Spontaneous {
        self.spontaneous.clone().map(|p| p.at(v))
    }

    /// Spontaneous strains at `(u, v)`: [`Scene::spontaneous_at`] plus the
    /// actuation's terms in `u`.
    pub fn spontaneous_around(&self, u: f64, v: f64) -> Spontaneous {
        let mut s = self.spontaneous_at(v);
        for a in &self.actuation {
            let angle = a.m as f64 * u / self.r0;
            s[a.strain] += a.cos.at(v) * angle.cos() + a.sin.at(v) * angle.sin();
        }
        s
    }

    /// Whether the spontaneous strains depend on `u`.
    pub fn actuation_depends_on_u(&self) -> bool {
        !self.actuation.is_empty()
    }

    /// Names of the scene properties in which `other` differs from `self` as a
    /// configuration space and energy: geometry, moduli, spontaneous strains,
    /// boundary conditions and discretization (not solver or output settings).
    pub fn differences(&self, other: &Scene) -> Vec<&'static str> {
        let mut d = vec![];
        if self.model != other.model {
            d.push("model");
        }
        if self.r0 != other.r0 || self.l0 != other.l0 {
            d.push("geometry");
        }
        if self.moduli != other.moduli {
            d.push("moduli");
        }
        if self.spontaneous != other.spontaneous || self.actuation != other.actuation {
            d.push("spontaneous strains");
        }
        if self.boundary != other.boundary {
            d.push("boundary conditions");
        }
        if self.discretization != other.discretization {
            d.push("discretization (n, p, q, grading, knots, stretching, n_u, p_u, q_u)");
        }
        d
    }
}
