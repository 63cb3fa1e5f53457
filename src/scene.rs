//! Scenes: the TOML files under `configs/` that say what to compute. Parsing
//! refuses unknown keys, and [`Scene::from_toml`] validates every value before
//! any work is done, naming the key and the reason when it refuses one.

use crate::energy::{Moduli, Spontaneous};
use crate::error::{Error, Result};
use crate::minimize::{Method, SolverSettings};
use crate::neb::optimizer::OptimizerKind;
use crate::neb::NebSettings;
use serde::Deserialize;
use std::path::Path;

/// Fields of the full model: radius `r`, rotation `ψ`, height `z`.
pub const FIELD_NAMES: [&str; 3] = ["r", "psi", "z"];
/// The field of the reduced model: the shear `γ`.
pub const REDUCED_FIELD_NAMES: [&str; 1] = ["gamma"];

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
    /// Whether energy term `k` (in [`crate::energy::TERM_NAMES`] order) exists in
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
    /// Spontaneous `κ1*, κ2*, τ*, κ_con*` as functions of `v`.
    pub spontaneous: [Profile; 4],
    pub boundary: Boundary,
    pub discretization: Discretization,
    pub solver: SolverSettings,
    /// `solver.nested`: relax by nested iteration from coarser uniform meshes
    /// (`crate::nested`; default true).
    pub solver_nested: bool,
    pub output: OutputSettings,
    pub neb: NebScene,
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
    pub preconditioner: BandPreconditioner,
}

/// A spontaneous strain as a function of `v`: a constant, or a piecewise-linear
/// table whose `v` values increase strictly and cover `[0, L0]`.
#[derive(Clone, Debug, PartialEq)]
pub enum Profile {
    Constant(f64),
    Table { v: Vec<f64>, value: Vec<f64> },
}

impl Profile {
    /// The value at `v`.
    pub fn at(&self, v: f64) -> f64 {
        match self {
            Profile::Constant(c) => *c,
            Profile::Table { v: vs, value } => {
                let i = vs.partition_point(|x| *x <= v).clamp(1, vs.len() - 1);
                let t = (v - vs[i - 1]) / (vs[i] - vs[i - 1]);
                value[i - 1] + t * (value[i] - value[i - 1])
            }
        }
    }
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
    /// the shear's symmetry about the middle ([`crate::inextensible`]); `false`
    /// for the full model, whose ends fix `ψ` directly.
    pub rotation_held: bool,
}

/// B-spline discretization: `n` coefficients per field, degree `p`, `q` Gauss points
/// per span, knots graded toward both ends by `grading` (the middle span over an end
/// span; 1 is uniform, see [`crate::bspline::Knots::graded`]), or the explicit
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
}

/// How the stretching energy is discretized (`discretization.stretching`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stretching {
    /// `½ K ∫ ε² dv` at the Gauss points (`"standard"`; locks at stiff `K`).
    Standard,
    /// The strains' moments against the splines of degree `p − 1`, `½ K bᵀAb`
    /// (`"projected"`, locking-free; see [`crate::projection`]).
    Projected,
}

impl Discretization {
    /// The clamped knot vector on `[0, l0]`: the explicit interior knots, or `n`
    /// coefficients graded by `grading`.
    pub fn knots(&self, l0: f64) -> crate::bspline::Knots {
        match &self.interior {
            Some(k) => crate::bspline::Knots::from_interior(self.p, l0, k),
            None => crate::bspline::Knots::graded(self.n, self.p, l0, self.grading),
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
}

// ---- the file format -------------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    name: Option<String>,
    model: Option<ModelKind>,
    geometry: GeometryFile,
    moduli: ModuliFile,
    spontaneous: Option<SpontaneousFile>,
    boundary: BoundaryFile,
    discretization: DiscretizationFile,
    solver: Option<SolverFile>,
    output: Option<OutputFile>,
    neb: Option<NebFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GeometryFile {
    #[serde(rename = "R0")]
    r0: f64,
    #[serde(rename = "L0")]
    l0: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModuliFile {
    rho: f64,
    #[serde(rename = "K_rod")]
    k_rod: Option<f64>,
    #[serde(rename = "K_con")]
    k_con: Option<f64>,
    #[serde(rename = "B1")]
    b1: f64,
    #[serde(rename = "B2")]
    b2: f64,
    #[serde(rename = "T")]
    t: f64,
    #[serde(rename = "B_con")]
    b_con: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpontaneousFile {
    kappa1: Option<toml::Value>,
    kappa2: Option<toml::Value>,
    tau: Option<toml::Value>,
    kappa_con: Option<toml::Value>,
}

#[derive(Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Preset {
    A,
    B,
    C,
    D,
    Cone,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoundaryFile {
    preset: Option<Preset>,
    delta: Option<f64>,
    #[serde(rename = "R_base")]
    r_base: Option<f64>,
    #[serde(rename = "R_top")]
    r_top: Option<f64>,
    #[serde(rename = "A")]
    cone_a: Option<f64>,
    #[serde(rename = "B")]
    cone_b: Option<f64>,
    base: Option<EndFile>,
    top: Option<EndFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EndFile {
    r: Option<f64>,
    psi: Option<f64>,
    z: Option<f64>,
    gamma: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DiscretizationFile {
    n: Option<usize>,
    p: Option<usize>,
    q: Option<usize>,
    grading: Option<f64>,
    knots: Option<Vec<f64>>,
    stretching: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SolverFile {
    method: Option<Method>,
    gradient_tol: Option<f64>,
    max_iter: Option<u64>,
    lbfgs_memory: Option<usize>,
    initial_radius: Option<f64>,
    nested: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NebFile {
    from: Option<String>,
    to: Option<String>,
    images: Option<usize>,
    spring: Option<f64>,
    climb: Option<bool>,
    climb_threshold: Option<f64>,
    force_tol: Option<f64>,
    max_iter: Option<usize>,
    optimizer: Option<OptimizerKind>,
    max_step: Option<f64>,
    metric: Option<MetricKind>,
    perturbation: Option<f64>,
    grow: Option<bool>,
    preconditioner: Option<PreconditionerKind>,
    shift: Option<f64>,
    refresh: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputFile {
    path: Option<String>,
    samples_v: Option<usize>,
    samples_u: Option<usize>,
}

/// The band preconditioner of the `[neb]` table (default `local`): `neb.shift` and
/// `neb.refresh` belong to `preconditioner = "local"` and are refused with any other.
fn band_preconditioner(
    c: &Checker,
    nf: Option<&NebFile>,
    spring: f64,
) -> Result<BandPreconditioner> {
    let kind = nf
        .and_then(|n| n.preconditioner)
        .unwrap_or(PreconditionerKind::Local);
    let (shift, refresh) = (nf.and_then(|n| n.shift), nf.and_then(|n| n.refresh));
    if kind != PreconditionerKind::Local {
        for (key, given) in [
            ("neb.shift", shift.is_some()),
            ("neb.refresh", refresh.is_some()),
        ] {
            if given {
                return c.fail(key, "only used with `preconditioner = \"local\"`");
            }
        }
    }
    Ok(match kind {
        PreconditionerKind::None => BandPreconditioner::None,
        PreconditionerKind::Hessian => BandPreconditioner::Hessian,
        PreconditionerKind::Local => {
            let refresh = refresh.unwrap_or(10);
            if refresh == 0 {
                return c.fail(
                    "neb.refresh",
                    "must be at least 1 (iterations between Hessian updates)",
                );
            }
            BandPreconditioner::Local {
                shift: c.positive("neb.shift", shift.unwrap_or(10.0 * spring))?,
                refresh,
            }
        }
    })
}

// ---- validation ------------------------------------------------------------

struct Checker<'a> {
    file: &'a str,
}

impl Checker<'_> {
    fn fail<T>(&self, key: &str, reason: impl Into<String>) -> Result<T> {
        Err(Error::Scene {
            file: self.file.to_string(),
            key: key.to_string(),
            reason: reason.into(),
        })
    }

    fn finite(&self, key: &str, x: f64) -> Result<f64> {
        if x.is_finite() {
            Ok(x)
        } else {
            self.fail(key, format!("must be a finite number (got {x})"))
        }
    }

    fn positive(&self, key: &str, x: f64) -> Result<f64> {
        self.finite(key, x)?;
        if x > 0.0 {
            Ok(x)
        } else {
            self.fail(key, format!("must be > 0 (got {x})"))
        }
    }

    fn non_negative(&self, key: &str, x: f64) -> Result<f64> {
        self.finite(key, x)?;
        if x >= 0.0 {
            Ok(x)
        } else {
            self.fail(key, format!("a modulus must be ≥ 0 (got {x})"))
        }
    }

    fn profile(
        &self,
        key: &str,
        value: Option<&toml::Value>,
        default: f64,
        l0: f64,
    ) -> Result<Profile> {
        let Some(value) = value else {
            return Ok(Profile::Constant(default));
        };
        if let Some(x) = value
            .as_float()
            .or_else(|| value.as_integer().map(|i| i as f64))
        {
            return Ok(Profile::Constant(self.finite(key, x)?));
        }
        let Some(table) = value.as_table() else {
            return self.fail(
                key,
                "must be a number or a table { v = [...], value = [...] }",
            );
        };
        if let Some(extra) = table.keys().find(|k| *k != "v" && *k != "value") {
            return self.fail(
                &format!("{key}.{extra}"),
                "unknown key (a table has only `v` and `value`)",
            );
        }
        let numbers = |sub: &str| -> Result<Vec<f64>> {
            let k = format!("{key}.{sub}");
            let Some(arr) = table.get(sub).and_then(|a| a.as_array()) else {
                return self.fail(&k, "missing: a table needs arrays `v` and `value`");
            };
            arr.iter()
                .map(
                    |x| match x.as_float().or_else(|| x.as_integer().map(|i| i as f64)) {
                        Some(x) => self.finite(&k, x),
                        None => self.fail(&k, "must hold numbers only"),
                    },
                )
                .collect()
        };
        let (v, val) = (numbers("v")?, numbers("value")?);
        if v.len() < 2 || v.len() != val.len() {
            return self.fail(
                key,
                format!(
                    "`v` and `value` need the same length ≥ 2 (got {} and {})",
                    v.len(),
                    val.len()
                ),
            );
        }
        if v.windows(2).any(|w| w[1] <= w[0]) {
            return self.fail(&format!("{key}.v"), "must increase strictly");
        }
        if v[0] > 0.0 || v[v.len() - 1] < l0 {
            return self.fail(
                &format!("{key}.v"),
                format!(
                    "must cover [0, L0] = [0, {l0}] (got [{}, {}])",
                    v[0],
                    v[v.len() - 1]
                ),
            );
        }
        Ok(Profile::Table { v, value: val })
    }
}

impl Scene {
    /// Reads and validates the scene at `path`; the name defaults to the file stem.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::file(path, format!("cannot read the scene: {e}")))?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
        Scene::from_toml(&text, stem, &path.display().to_string())
    }

    /// Parses and validates scene text. `default_name` is used when the text sets no
    /// `name`; `file` is only used in error messages.
    pub fn from_toml(text: &str, default_name: &str, file: &str) -> Result<Self> {
        let c = Checker { file };
        let raw: SceneFile = toml::from_str(text).map_err(|e| {
            let key = e.span().map(|s| key_at(text, s.start)).unwrap_or_default();
            Error::Scene {
                file: file.to_string(),
                key,
                reason: e.message().to_string(),
            }
        })?;

        let name = raw.name.unwrap_or_else(|| default_name.to_string());
        let r0 = c.positive("geometry.R0", raw.geometry.r0)?;
        let l0 = c.positive("geometry.L0", raw.geometry.l0)?;

        let model = raw.model.unwrap_or(ModelKind::Full);
        let m = &raw.moduli;
        let stretch = |key: &str, k: Option<f64>| -> Result<f64> {
            match (model, k) {
                (ModelKind::Full, Some(k)) => c.non_negative(key, k),
                (ModelKind::Full, None) => c.fail(key, "missing: the full model needs both stretching moduli"),
                (ModelKind::Reduced, None) => Ok(0.0),
                (ModelKind::Reduced, Some(_)) => c.fail(key, "not used by the reduced model, whose rods and connectors are inextensible: remove it"),
            }
        };
        let moduli = Moduli {
            rho: c.positive("moduli.rho", m.rho)?,
            k_rod: stretch("moduli.K_rod", m.k_rod)?,
            k_con: stretch("moduli.K_con", m.k_con)?,
            b1: c.non_negative("moduli.B1", m.b1)?,
            b2: c.non_negative("moduli.B2", m.b2)?,
            t: c.non_negative("moduli.T", m.t)?,
            b_con: c.non_negative("moduli.B_con", m.b_con)?,
        };
        if moduli.of_terms().iter().all(|k| *k == 0.0) {
            return c.fail(
                "moduli",
                "all six moduli are zero: there is no energy to minimize",
            );
        }

        let sp = raw.spontaneous.as_ref();
        let spontaneous = [
            c.profile(
                "spontaneous.kappa1",
                sp.and_then(|s| s.kappa1.as_ref()),
                0.0,
                l0,
            )?,
            c.profile(
                "spontaneous.kappa2",
                sp.and_then(|s| s.kappa2.as_ref()),
                0.0,
                l0,
            )?,
            c.profile("spontaneous.tau", sp.and_then(|s| s.tau.as_ref()), 0.0, l0)?,
            c.profile(
                "spontaneous.kappa_con",
                sp.and_then(|s| s.kappa_con.as_ref()),
                -1.0 / r0,
                l0,
            )?,
        ];

        let boundary = match model {
            ModelKind::Full => boundary(&c, &raw.boundary, r0, l0)?,
            ModelKind::Reduced => reduced_boundary(&c, &raw.boundary, r0, l0)?,
        };

        let d = &raw.discretization;
        let p = d.p.unwrap_or(3);
        if p < 3 {
            return c.fail("discretization.p", format!("the degree must be ≥ 3 (got {p}): the strains need continuous second derivatives"));
        }
        let interior = match &d.knots {
            None => None,
            Some(k) => Some(interior_knots(&c, k, l0, p, d)?),
        };
        let n = match (d.n, &interior) {
            (Some(n), _) => n,
            (None, Some(k)) => k.len() + p + 1,
            (None, None) => {
                return c.fail(
                    "discretization.n",
                    "missing: give n (coefficients per field) or knots (the interior knots)",
                )
            }
        };
        if n < p + 1 {
            return c.fail(
                "discretization.n",
                format!(
                    "needs n ≥ p + 1 = {} coefficients per field (got {n})",
                    p + 1
                ),
            );
        }
        let q = d.q.unwrap_or(p + 1);
        if q < 1 {
            return c.fail(
                "discretization.q",
                "needs at least one Gauss point per span",
            );
        }
        let grading = c.finite("discretization.grading", d.grading.unwrap_or(1.0))?;
        if grading < 1.0 {
            return c.fail(
                "discretization.grading",
                format!(
                    "must be ≥ 1 (the middle span over an end span; 1 is uniform), got {grading}"
                ),
            );
        }
        let stretching = stretching(&c, d)?;
        let discretization = Discretization {
            n,
            p,
            q,
            grading,
            interior,
            stretching,
        };

        let s = raw.solver.as_ref();
        let solver = SolverSettings {
            method: s.and_then(|s| s.method).unwrap_or(Method::Newton),
            gradient_tol: c.positive(
                "solver.gradient_tol",
                s.and_then(|s| s.gradient_tol).unwrap_or(1e-8),
            )?,
            max_iter: s.and_then(|s| s.max_iter).unwrap_or(500),
            lbfgs_memory: s.and_then(|s| s.lbfgs_memory).unwrap_or(10),
            initial_radius: c.positive(
                "solver.initial_radius",
                s.and_then(|s| s.initial_radius).unwrap_or(0.5),
            )?,
        };
        if solver.max_iter == 0 {
            return c.fail("solver.max_iter", "must be ≥ 1");
        }
        if solver.lbfgs_memory == 0 {
            return c.fail("solver.lbfgs_memory", "must be ≥ 1");
        }

        let o = raw.output.as_ref();
        let output = OutputSettings {
            path: o
                .and_then(|o| o.path.clone())
                .unwrap_or_else(|| format!("paths/{name}.h5")),
            samples_v: o.and_then(|o| o.samples_v).unwrap_or(201),
            samples_u: o.and_then(|o| o.samples_u).unwrap_or(65),
        };
        if output.samples_v < 2 {
            return c.fail(
                "output.samples_v",
                format!("needs ≥ 2 samples (got {})", output.samples_v),
            );
        }
        if output.samples_u < 3 {
            return c.fail(
                "output.samples_u",
                format!("needs ≥ 3 samples (got {})", output.samples_u),
            );
        }

        let nf = raw.neb.as_ref();
        let optimizer = nf
            .and_then(|n| n.optimizer)
            .unwrap_or(OptimizerKind::Newton);
        if optimizer == OptimizerKind::Newton {
            let given = |f: fn(&NebFile) -> bool| nf.is_some_and(f);
            for (key, is_given) in [
                ("neb.spring", given(|n| n.spring.is_some())),
                ("neb.preconditioner", given(|n| n.preconditioner.is_some())),
                ("neb.refresh", given(|n| n.refresh.is_some())),
            ] {
                if is_given {
                    return c.fail(key, "not used by `optimizer = \"newton\"` (its images are spaced evenly by reparametrization, not springs, and its local models are the images' own Hessians): remove it, or choose `optimizer = \"fire\"` or `\"lbfgs\"`");
                }
            }
        }
        let settings = NebSettings {
            spring: c.positive("neb.spring", nf.and_then(|n| n.spring).unwrap_or(1.0))?,
            climb: nf.and_then(|n| n.climb).unwrap_or(true),
            climb_threshold: c.positive(
                "neb.climb_threshold",
                nf.and_then(|n| n.climb_threshold).unwrap_or(0.1),
            )?,
            force_tol: c.positive(
                "neb.force_tol",
                nf.and_then(|n| n.force_tol).unwrap_or(1e-5),
            )?,
            max_iter: nf.and_then(|n| n.max_iter).unwrap_or(5000),
            optimizer,
            max_step: c.positive("neb.max_step", nf.and_then(|n| n.max_step).unwrap_or(0.2))?,
            shift: match optimizer {
                OptimizerKind::Newton => {
                    c.positive("neb.shift", nf.and_then(|n| n.shift).unwrap_or(10.0))?
                }
                _ => 0.0,
            },
        };
        let images = nf.and_then(|n| n.images).unwrap_or(15);
        if images == 0 {
            return c.fail("neb.images", "a band needs at least one movable image");
        }
        let neb = NebScene {
            from: nf.and_then(|n| n.from.clone()),
            to: nf.and_then(|n| n.to.clone()),
            images,
            settings,
            metric: nf.and_then(|n| n.metric).unwrap_or(MetricKind::L2),
            perturbation: c.non_negative(
                "neb.perturbation",
                nf.and_then(|n| n.perturbation).unwrap_or(0.0),
            )?,
            grow: nf.and_then(|n| n.grow).unwrap_or(true),
            preconditioner: match optimizer {
                OptimizerKind::Newton => BandPreconditioner::None,
                _ => band_preconditioner(&c, nf, settings.spring)?,
            },
        };
        Ok(Scene {
            name,
            source: text.to_string(),
            model,
            r0,
            l0,
            moduli,
            spontaneous,
            boundary,
            discretization,
            solver,
            solver_nested: s.and_then(|s| s.nested).unwrap_or(true),
            output,
            neb,
        })
    }

    /// Names of the spline fields of the scene's model.
    pub fn field_names(&self) -> &'static [&'static str] {
        match self.model {
            ModelKind::Full => &FIELD_NAMES,
            ModelKind::Reduced => &REDUCED_FIELD_NAMES,
        }
    }

    /// Spontaneous strains `[κ1*, κ2*, τ*, κ_con*]` at `v`.
    pub fn spontaneous_at(&self, v: f64) -> Spontaneous {
        self.spontaneous.clone().map(|p| p.at(v))
    }

    /// This scene with the explicit interior knots `interior` (strictly
    /// increasing inside `(0, L0)`; degree, rule and everything else unchanged,
    /// also where the scene was changed after it was read). Its source is
    /// rewritten with `discretization.knots` in place of `n` and `grading`
    /// (comments are not kept), so that a file storing it can be read back with
    /// the same knots.
    pub fn with_knots(&self, interior: &[f64]) -> Result<Scene> {
        let fail = |e: String| {
            Error::Numerics(format!(
                "cannot rewrite scene `{}` with new knots: {e}",
                self.name
            ))
        };
        if !(interior.windows(2).all(|w| w[0] < w[1])
            && interior.iter().all(|&x| x > 0.0 && x < self.l0))
        {
            return Err(fail(
                "the knots are not strictly increasing inside (0, L0)".into(),
            ));
        }
        let mut table: toml::Table =
            toml::from_str(&self.source).map_err(|e| fail(e.to_string()))?;
        let d = table
            .get_mut("discretization")
            .and_then(|d| d.as_table_mut())
            .ok_or_else(|| fail("it has no [discretization] table".into()))?;
        d.remove("n");
        d.remove("grading");
        d.insert(
            "knots".into(),
            toml::Value::Array(interior.iter().map(|&x| toml::Value::Float(x)).collect()),
        );
        table.insert("name".into(), toml::Value::String(self.name.clone()));
        let mut scene = self.clone();
        scene.source = toml::to_string(&table).map_err(|e| fail(e.to_string()))?;
        scene.discretization.n = interior.len() + scene.discretization.p + 1;
        scene.discretization.grading = 1.0;
        scene.discretization.interior = Some(interior.to_vec());
        Ok(scene)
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
        if self.spontaneous != other.spontaneous {
            d.push("spontaneous strains");
        }
        if self.boundary != other.boundary {
            d.push("boundary conditions");
        }
        if self.discretization != other.discretization {
            d.push("discretization (n, p, q, grading, knots, stretching)");
        }
        d
    }
}

/// `discretization.stretching`: `"standard"` (the default) or `"projected"`.
fn stretching(c: &Checker, d: &DiscretizationFile) -> Result<Stretching> {
    match d.stretching.as_deref() {
        None | Some("standard") => Ok(Stretching::Standard),
        Some("projected") => Ok(Stretching::Projected),
        Some(other) => c.fail(
            "discretization.stretching",
            format!("unknown form `{other}`: use \"standard\" (the strains squared at the Gauss points) or \"projected\" (their moments against the splines of degree p − 1: locking-free at stiff K)"),
        ),
    }
}

/// The explicit interior knots `k` of `[discretization]`, checked: finite, strictly
/// increasing inside `(0, L0)`, not combined with `grading`, and consistent with
/// `n` if that is given too.
fn interior_knots(
    c: &Checker,
    k: &[f64],
    l0: f64,
    p: usize,
    d: &DiscretizationFile,
) -> Result<Vec<f64>> {
    const KEY: &str = "discretization.knots";
    if d.grading.is_some() {
        return c.fail(
            "discretization.grading",
            "cannot be combined with explicit knots: give one of grading and knots",
        );
    }
    if let Some(n) = d.n.filter(|&n| n != k.len() + p + 1) {
        return c.fail(
            "discretization.n",
            format!(
                "is {n}, but {} interior knots of degree {p} give n = {}: give one of n and knots, or make them agree",
                k.len(),
                k.len() + p + 1
            ),
        );
    }
    for (i, &x) in k.iter().enumerate() {
        if !(x > 0.0 && x < l0) {
            return c.fail(
                KEY,
                format!("knot {i} is {x}: interior knots lie strictly between 0 and L0 = {l0}"),
            );
        }
        if i > 0 && x <= k[i - 1] {
            return c.fail(
                KEY,
                format!(
                    "knot {i} ({x}) is not greater than knot {} ({}): interior knots are strictly increasing",
                    i - 1,
                    k[i - 1]
                ),
            );
        }
    }
    Ok(k.to_vec())
}

/// The dotted key of the line holding byte `pos` of `text`: the enclosing `[table]`
/// header joined with the key before `=` (for error messages from the parser).
fn key_at(text: &str, pos: usize) -> String {
    let pos = pos.min(text.len());
    let line_start = text[..pos].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("").trim();
    let key = line.split('=').next().unwrap_or("").trim();
    let header = |l: &str| l.trim_matches(|c| c == '[' || c == ']').trim().to_string();
    if line.starts_with('[') {
        return header(line);
    }
    match text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
    {
        Some(t) => format!("{}.{key}", header(t)),
        None => key.to_string(),
    }
}

/// A preset's parameter: required when `needed`, refused when given but unused.
fn preset_parameter(
    c: &Checker,
    preset: &str,
    key: &str,
    v: Option<f64>,
    needed: bool,
) -> Result<f64> {
    match (v, needed) {
        (Some(x), true) => c.finite(key, x),
        (None, true) => c.fail(key, format!("missing: preset {preset} needs it")),
        (Some(_), false) => c.fail(key, format!("not used by preset {preset}")),
        (None, false) => Ok(0.0),
    }
}

/// Refuses `base`/`top` keys of fields the model does not have.
fn refuse_end_keys(c: &Checker, b: &BoundaryFile, keys: &[&str], why: &str) -> Result<()> {
    for (end, e) in [("base", &b.base), ("top", &b.top)] {
        let Some(e) = e else { continue };
        for (key, given) in [
            ("r", e.r.is_some()),
            ("psi", e.psi.is_some()),
            ("z", e.z.is_some()),
            ("gamma", e.gamma.is_some()),
        ] {
            if given && keys.contains(&key) {
                return c.fail(&format!("boundary.{end}.{key}"), why);
            }
        }
    }
    Ok(())
}

/// Boundary conditions of the full model: a preset of MODEL.md §6 or explicit ends.
fn boundary(c: &Checker, b: &BoundaryFile, r0: f64, l0: f64) -> Result<Boundary> {
    let explicit = b.base.is_some() || b.top.is_some();
    refuse_end_keys(c, b, &["gamma"], "the shear γ is the unknown of the reduced model: set `model = \"reduced\"`, or fix r, psi, z")?;
    for (key, given) in [
        ("boundary.A", b.cone_a.is_some()),
        ("boundary.B", b.cone_b.is_some()),
    ] {
        if given {
            return c.fail(key, "only used by the reduced model's preset `cone`");
        }
    }
    let bc = match b.preset {
        Some(_) if explicit => {
            return c.fail(
                "boundary",
                "give either `preset` or explicit `base`/`top` tables, not both",
            )
        }
        None if !explicit => {
            return c.fail(
                "boundary",
                "missing: give `preset` (a, b, c or d) or explicit `base` and `top` tables",
            )
        }
        None => {
            for (key, given) in [
                ("boundary.delta", b.delta.is_some()),
                ("boundary.R_base", b.r_base.is_some()),
                ("boundary.R_top", b.r_top.is_some()),
            ] {
                if given {
                    return c.fail(key, "only used with a `preset`; with explicit ends give the values in `base`/`top`");
                }
            }
            let end = |e: &Option<EndFile>| {
                e.as_ref()
                    .map(|e| vec![e.r, e.psi, e.z])
                    .unwrap_or(vec![None; 3])
            };
            Boundary {
                base: end(&b.base),
                top: end(&b.top),
                height: None,
                rotation_held: false,
            }
        }
        Some(Preset::Cone) => {
            return c.fail(
                "boundary.preset",
                "preset `cone` belongs to the reduced model: set `model = \"reduced\"`",
            )
        }
        Some(preset) => {
            let (name, needs_delta, needs_rb, needs_rt) = match preset {
                Preset::A => ("a", false, true, false),
                Preset::B => ("b", true, false, false),
                Preset::C => ("c", true, false, false),
                _ => ("d", false, true, true),
            };
            let delta = preset_parameter(c, name, "boundary.delta", b.delta, needs_delta)?;
            let rb = preset_parameter(c, name, "boundary.R_base", b.r_base, needs_rb)?;
            let rt = preset_parameter(c, name, "boundary.R_top", b.r_top, needs_rt)?;
            if needs_delta && delta >= l0 {
                return c.fail("boundary.delta", format!("the compression must be below L0 = {l0} (got {delta}): the ends would meet or cross"));
            }
            if needs_rb && rb <= 0.0 {
                return c.fail("boundary.R_base", format!("must be > 0 (got {rb})"));
            }
            if needs_rt && rt <= 0.0 {
                return c.fail("boundary.R_top", format!("must be > 0 (got {rt})"));
            }
            match preset {
                Preset::A => Boundary {
                    base: vec![Some(rb), Some(0.0), Some(0.0)],
                    top: vec![Some(r0), None, None],
                    height: None,
                    rotation_held: false,
                },
                Preset::B => Boundary {
                    base: vec![Some(r0), Some(0.0), Some(0.0)],
                    top: vec![Some(r0), None, Some(l0 - delta)],
                    height: None,
                    rotation_held: false,
                },
                Preset::C => Boundary {
                    base: vec![Some(r0), Some(0.0), Some(0.5 * delta)],
                    top: vec![Some(r0), Some(0.0), Some(l0 - 0.5 * delta)],
                    height: None,
                    rotation_held: false,
                },
                _ => Boundary {
                    base: vec![Some(rb), Some(0.0), Some(0.0)],
                    top: vec![Some(rt), None, None],
                    height: None,
                    rotation_held: false,
                },
            }
        }
    };
    for (end, vals) in [("base", &bc.base), ("top", &bc.top)] {
        for (f, v) in FIELD_NAMES.iter().zip(vals) {
            if let Some(x) = v {
                c.finite(&format!("boundary.{end}.{f}"), *x)?;
            }
        }
        if let Some(r) = vals[0] {
            if r <= 0.0 {
                return c.fail(
                    &format!("boundary.{end}.r"),
                    format!("a radius must be > 0 (got {r})"),
                );
            }
        }
    }
    if bc.base[1].is_none() && bc.top[1].is_none() {
        return c.fail("boundary", "ψ is free at both ends, so the rotation ψ → ψ + c leaves the energy unchanged and no minimum is isolated: fix `psi` at one end");
    }
    if bc.base[2].is_none() && bc.top[2].is_none() {
        return c.fail("boundary", "z is free at both ends, so the translation z → z + c leaves the energy unchanged and no minimum is isolated: fix `z` at one end");
    }
    if let (Some(zb), Some(zt)) = (bc.base[2], bc.top[2]) {
        if zt <= zb {
            return c.fail(
                "boundary.top.z",
                format!("the top must be above the base (z = {zt} at the top, {zb} at the base)"),
            );
        }
    }
    Ok(bc)
}

/// Boundary conditions of the reduced model: `γ` fixed or free at each end, or the
/// preset `cone` (thesis Fig. 4.3): `γ² = A(1 − v/L0) + B v/L0` at the ends, i.e.
/// `γ(0) = √A`, `γ(L0) = √B`, embeddable as a cone iff `|B − A| ≤ 2L0/R0`.
/// (`ψ(0) = z(0) = 0` by construction, so there is no gauge to fix.)
fn reduced_boundary(c: &Checker, b: &BoundaryFile, r0: f64, l0: f64) -> Result<Boundary> {
    refuse_end_keys(
        c,
        b,
        &["r", "psi", "z"],
        "the reduced model's only field is `gamma` (r, ψ and z follow from it)",
    )?;
    for (key, given) in [
        (
            "boundary.delta",
            b.delta.is_some() && !matches!(b.preset, Some(Preset::B | Preset::C)),
        ),
        ("boundary.R_base", b.r_base.is_some()),
        ("boundary.R_top", b.r_top.is_some()),
    ] {
        if given {
            return c.fail(
                key,
                "not used by the reduced model (its presets: `cone` with A and B, `b` and `c` with delta)",
            );
        }
    }
    let explicit = b.base.is_some() || b.top.is_some();
    let bc = match b.preset {
        Some(_) if explicit => return c.fail("boundary", "give either `preset` or explicit `base`/`top` tables, not both"),
        Some(Preset::Cone) => {
            let a = preset_parameter(c, "cone", "boundary.A", b.cone_a, true)?;
            let bb = preset_parameter(c, "cone", "boundary.B", b.cone_b, true)?;
            for (key, x) in [("boundary.A", a), ("boundary.B", bb)] {
                if x < 0.0 {
                    return c.fail(key, format!("γ² must be ≥ 0 (got {x})"));
                }
            }
            let limit = 2.0 * l0 / r0;
            if (bb - a).abs() > limit {
                return c.fail("boundary.B", format!("the cone is not embeddable: |B − A| = {} exceeds 2 L0/R0 = {limit}", (bb - a).abs()));
            }
            Boundary { base: vec![Some(a.sqrt())], top: vec![Some(bb.sqrt())], height: None, rotation_held: false }
        }
        Some(Preset::B) => {
            let delta = preset_parameter(c, "b", "boundary.delta", b.delta, true)?;
            if !(delta > 0.0 && delta < l0) {
                return c.fail("boundary.delta", format!("the compression must lie strictly between 0 and L0 = {l0} (got {delta}): the reduced model holds the height L0 − δ by a force, which needs a compression"));
            }
            // r = R0 at both ends is γ = 0 there; z(L0) = L0 − δ is the height constraint
            Boundary { base: vec![Some(0.0)], top: vec![Some(0.0)], height: Some(l0 - delta), rotation_held: false }
        }
        Some(Preset::C) => {
            let delta = preset_parameter(c, "c", "boundary.delta", b.delta, true)?;
            if !(delta > 0.0 && delta < l0) {
                return c.fail("boundary.delta", format!("the compression must lie strictly between 0 and L0 = {l0} (got {delta}): the reduced model holds the height L0 − δ by a force, which needs a compression"));
            }
            // as b, and ψ(L0) = 0 held by the shear's symmetry about the middle
            Boundary { base: vec![Some(0.0)], top: vec![Some(0.0)], height: Some(l0 - delta), rotation_held: true }
        }
        Some(_) => return c.fail("boundary.preset", "presets a and d belong to the full model; the reduced model has `cone` (with A, B), `b` and `c` (with delta) or explicit `gamma` at the ends"),
        None => {
            for (key, given) in [("boundary.A", b.cone_a.is_some()), ("boundary.B", b.cone_b.is_some())] {
                if given {
                    return c.fail(key, "only used with `preset = \"cone\"`");
                }
            }
            let end = |e: &Option<EndFile>| vec![e.as_ref().and_then(|e| e.gamma)];
            Boundary { base: end(&b.base), top: end(&b.top), height: None, rotation_held: false }
        }
    };
    for (end, vals) in [("base", &bc.base), ("top", &bc.top)] {
        if let Some(x) = vals[0] {
            c.finite(&format!("boundary.{end}.gamma"), x)?;
        }
    }
    Ok(bc)
}
