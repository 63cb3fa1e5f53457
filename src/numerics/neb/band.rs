//! What a band run is given and gives back: its settings ([`NebSettings`],
//! the optimizer's kind), the band it ends with ([`Band`]) and its history
//! rows, and the band engine's failures ([`NebError`]).

/// Which band optimizer a scene uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OptimizerKind {
    /// Newton-like steps of each image's local model with implicit springs and
    /// trust radii: its own step, [`super::newton::NewtonBand`].
    Newton,
    Fire,
    Lbfgs,
}

/// Why the band engine gave no band, each kind with its cause.
#[derive(Debug, thiserror::Error)]
pub enum NebError {
    /// Stopped by its observer at the top of an iteration ([`Flow::Stop`],
    /// [`crate::numerics::resume`]), its state kept to resume it.
    ///
    /// [`Flow::Stop`]: crate::numerics::resume::Flow::Stop
    #[error("{}", crate::numerics::resume::STOPPED)]
    Stopped,
    /// A band the engine cannot start: too few images, an endpoint or image
    /// outside the landscape's domain.
    #[error("{0}")]
    Band(String),
    /// A saved state that does not fit the band or its optimizer (a
    /// checkpoint of another run).
    #[error("{0}")]
    Saved(String),
    /// A step the band cannot take (an undefined Hessian, no move inside the
    /// domain).
    #[error("{0}")]
    Step(String),
}

/// Results of the band engine.
pub type Result<T> = std::result::Result<T, NebError>;

/// Settings of a band run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NebSettings {
    /// Spring constant (force per unit of distance difference, metric units).
    pub spring: f64,
    /// Whether the highest image climbs once the band is near the path.
    pub climb: bool,
    /// The climbing image switches on when the largest perpendicular force is below this.
    pub climb_threshold: f64,
    /// Converged when the largest perpendicular force and the climbing image's force are below this.
    pub force_tol: f64,
    /// Iteration cap.
    pub max_iter: usize,
    pub optimizer: OptimizerKind,
    /// Largest displacement of one image per iteration (metric norm); the Newton
    /// band's initial trust radius.
    pub max_step: f64,
    /// The Newton band's shift `μ` of its local models `|H| + μM` (energy per
    /// squared metric length; not used by the other optimizers).
    pub shift: f64,
}

/// One row of the optimization history.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HistoryRow {
    pub iteration: usize,
    /// Largest NEB force norm that the convergence test looks at.
    pub max_force: f64,
    pub max_energy: f64,
    /// Seconds since the start.
    pub seconds: f64,
}

/// A relaxed (or stopped) band.
#[derive(Clone, Debug)]
pub struct Band {
    /// All images, endpoints included.
    pub images: Vec<Vec<f64>>,
    pub energies: Vec<f64>,
    /// Euclidean gradients at every image.
    pub gradients: Vec<Vec<f64>>,
    /// `−∇E·τ` at the movable images (zero at the endpoints).
    pub tangential: Vec<f64>,
    /// `‖F⊥‖` at the movable images (zero at the endpoints).
    pub perpendicular: Vec<f64>,
    /// Index (into `images`) of the climbing image, if it was on at the end.
    pub climbing: Option<usize>,
    pub converged: bool,
    pub iterations: usize,
    /// Why the run stopped.
    pub reason: String,
    pub history: Vec<HistoryRow>,
}
