//! The scene file format: serde structs that mirror the TOML tables, each
//! refusing unknown keys. Values are checked afterwards, by [`super::validate`]
//! and [`super::boundary`].

use super::{MetricKind, ModelKind, PreconditionerKind};
use crate::numerics::minimize::Method;
use crate::numerics::neb::optimizer::OptimizerKind;
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SceneFile {
    pub(super) name: Option<String>,
    pub(super) model: Option<ModelKind>,
    pub(super) geometry: GeometryFile,
    pub(super) moduli: ModuliFile,
    pub(super) spontaneous: Option<SpontaneousFile>,
    pub(super) boundary: BoundaryFile,
    pub(super) discretization: DiscretizationFile,
    pub(super) solver: Option<SolverFile>,
    pub(super) output: Option<OutputFile>,
    pub(super) neb: Option<NebFile>,
    pub(super) checkpoint: Option<CheckpointFile>,
    pub(super) stability: Option<StabilityFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GeometryFile {
    #[serde(rename = "R0")]
    pub(super) r0: f64,
    #[serde(rename = "L0")]
    pub(super) l0: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ModuliFile {
    pub(super) rho: f64,
    #[serde(rename = "K_rod")]
    pub(super) k_rod: Option<f64>,
    #[serde(rename = "K_con")]
    pub(super) k_con: Option<f64>,
    #[serde(rename = "B1")]
    pub(super) b1: f64,
    #[serde(rename = "B2")]
    pub(super) b2: f64,
    #[serde(rename = "T")]
    pub(super) t: f64,
    #[serde(rename = "B_con")]
    pub(super) b_con: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SpontaneousFile {
    pub(super) kappa1: Option<toml::Value>,
    pub(super) kappa2: Option<toml::Value>,
    pub(super) tau: Option<toml::Value>,
    pub(super) kappa_con: Option<toml::Value>,
    pub(super) around: Option<Vec<AroundFile>>,
}

/// `[[spontaneous.around]]`: one term of a spontaneous strain's Fourier
/// series around the cell.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct AroundFile {
    pub(super) strain: String,
    pub(super) m: i64,
    pub(super) cos: Option<toml::Value>,
    pub(super) sin: Option<toml::Value>,
}

#[derive(Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum Preset {
    A,
    B,
    C,
    D,
    Cone,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BoundaryFile {
    pub(super) preset: Option<Preset>,
    pub(super) delta: Option<f64>,
    #[serde(rename = "R_base")]
    pub(super) r_base: Option<f64>,
    #[serde(rename = "R_top")]
    pub(super) r_top: Option<f64>,
    #[serde(rename = "A")]
    pub(super) cone_a: Option<f64>,
    #[serde(rename = "B")]
    pub(super) cone_b: Option<f64>,
    pub(super) base: Option<EndFile>,
    pub(super) top: Option<EndFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EndFile {
    pub(super) r: Option<f64>,
    pub(super) psi: Option<f64>,
    pub(super) z: Option<f64>,
    pub(super) gamma: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DiscretizationFile {
    pub(super) n: Option<usize>,
    pub(super) p: Option<usize>,
    pub(super) q: Option<usize>,
    pub(super) grading: Option<f64>,
    pub(super) knots: Option<Vec<f64>>,
    pub(super) stretching: Option<String>,
    pub(super) n_u: Option<usize>,
    pub(super) p_u: Option<usize>,
    pub(super) q_u: Option<usize>,
    pub(super) tolerance: Option<f64>,
    pub(super) auto_adapt: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SolverFile {
    pub(super) method: Option<Method>,
    pub(super) gradient_tol: Option<f64>,
    pub(super) max_iter: Option<u64>,
    pub(super) lbfgs_memory: Option<usize>,
    pub(super) initial_radius: Option<f64>,
    pub(super) nested: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NebFile {
    pub(super) from: Option<String>,
    pub(super) to: Option<String>,
    pub(super) images: Option<usize>,
    pub(super) spring: Option<f64>,
    pub(super) climb: Option<bool>,
    pub(super) climb_threshold: Option<f64>,
    pub(super) force_tol: Option<f64>,
    pub(super) max_iter: Option<usize>,
    pub(super) optimizer: Option<OptimizerKind>,
    pub(super) max_step: Option<f64>,
    pub(super) metric: Option<MetricKind>,
    pub(super) perturbation: Option<f64>,
    pub(super) grow: Option<bool>,
    pub(super) lowest_path: Option<bool>,
    pub(super) preconditioner: Option<PreconditionerKind>,
    pub(super) shift: Option<f64>,
    pub(super) refresh: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CheckpointFile {
    pub(super) every: Option<usize>,
    pub(super) seconds: Option<f64>,
}

/// `[stability]`: the check against non-axisymmetric modes. `modes` is read
/// as a signed integer so that a negative one is refused with the reason.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct StabilityFile {
    pub(super) modes: Option<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct OutputFile {
    pub(super) path: Option<String>,
    pub(super) samples_v: Option<usize>,
    pub(super) samples_u: Option<usize>,
    pub(super) surfaces: Option<bool>,
}
