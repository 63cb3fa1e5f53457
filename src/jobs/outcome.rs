//! What the relaxation jobs report beside the minimum, as plain data (no
//! computation, nothing else of `jobs`), so that the files that store them
//! (`files::shapefile`) need no job: the knots' refinement levels and their
//! result ([`Adapted`], [`crate::jobs::adapt`]), the bisection estimate
//! ([`Estimate`]), the projection's error bracket ([`Bracket`]), and the
//! height-constrained minimum ([`Constrained`], [`crate::jobs::inextensible`]).

use crate::model::Model;
use crate::numerics::minimize::Relaxation;
use crate::scene::Scene;

/// One level of the refinement.
#[derive(Clone, Debug)]
pub struct AdaptLevel {
    /// Coefficients per field.
    pub n: usize,
    /// Minimum energy on this level's knots.
    pub energy: f64,
    /// Minimum energy with every span bisected.
    pub fine_energy: f64,
    /// Estimated relative energy error `2^r/(2^r − 1) · |Π_h − Π_{h/2}| / |Π_{h/2}|` (the denominator raised to the rounding noise where smaller).
    pub estimate: f64,
    /// Newton iterations on this level and on its bisection.
    pub iterations: (u64, u64),
    /// Wall time since the start of the refinement [s].
    pub seconds: f64,
}

/// The result: the last level's scene (explicit knots), model and minimum.
pub struct Adapted {
    pub scene: Scene,
    pub model: Model,
    pub relaxation: Relaxation,
    pub levels: Vec<AdaptLevel>,
    /// The last level's indicator per span (energy units), in span order.
    pub indicators: Vec<f64>,
    /// Whether the last level's estimate is below the tolerance.
    pub converged: bool,
    /// Why the refinement stopped.
    pub reason: String,
    /// The tolerance on the estimated relative energy error.
    pub tolerance: f64,
}

/// The discretization error of a minimum, estimated against its bisection.
#[derive(Clone, Debug)]
pub struct Estimate {
    /// The minimum energy with every span bisected, from the same spline.
    pub fine_energy: f64,
    /// `2^r/(2^r − 1) · |Π_h − Π_{h/2}| / |Π_{h/2}|` (the denominator raised to the rounding noise where smaller), `r = 2(p − 1)`.
    pub relative: f64,
    /// Newton iterations of the bisected relaxation.
    pub iterations: u64,
    /// Whether `|Π_h − Π_{h/2}|` is at most 10 × the energies' rounding noise
    /// ([`crate::numerics::landscape::energy_noise`]): the estimate then only says that the
    /// error is below that noise.
    pub at_floor: bool,
}

/// The error bracket of a minimum with projected stretching: the projected
/// energy never exceeds the standard form's of the same shape (`bᵀAb ≤ bᵀG⁻¹b ≤
/// ∫ε²` on the same quadrature), and the standard form's minimum, which is
/// conforming, lies above the limit; so where the projected minimum lies below
/// the limit (end layers too thin for the mesh), the limit lies between the two
/// energies of the projected minimum.
#[derive(Clone, Copy, Debug)]
pub struct Bracket {
    /// The standard form's energy of the projected minimum.
    pub standard_energy: f64,
    /// `(E_standard − E_projected) / |E_projected|`: the strain energy the
    /// projection does not see, relative; where the projected minimum lies below
    /// the limit, its relative error is at most this.
    pub width: f64,
}

/// The constrained minimum.
#[derive(Clone, Debug)]
pub struct Constrained {
    /// The minimum of the Lagrangian at the final `μ`, with `x` the free
    /// coefficients, `energy` the elastic energy `Π` (without the multiplier
    /// term), `gradient_norm` that of the Lagrangian (the stationarity residual,
    /// in preset c among the antisymmetric shears) and `iterations` the Newton
    /// iterations of all the relaxations.
    pub relaxation: Relaxation,
    /// The axial force `μ = −dΠ*/dH` (energy per length; > 0 compresses).
    pub force: f64,
    /// The height `∫ z' dv` reached.
    pub height: f64,
    /// The target height `H`.
    pub target: f64,
    /// Values of `μ` tried (each a relaxation).
    pub outer: usize,
    /// Newton iterations of all the relaxations.
    pub inner_iterations: u64,
    /// Preset c: the end rotation held.
    pub rotation: Option<HeldRotation>,
}

/// Preset c's end rotation `ψ(L0) = 0`, held by the symmetry of the shear.
#[derive(Clone, Copy, Debug)]
pub struct HeldRotation {
    /// `ψ(L0) = ∫₀^L0 ψ' dv` of the minimum (radians; 0 up to rounding).
    pub value: f64,
    /// Directions of the whole space (no symmetry assumed) on the surface of
    /// both constraints along which the Lagrangian falls: 0 at a constrained
    /// minimum.
    pub unstable: usize,
}
