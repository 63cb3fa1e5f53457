//! The full pellicle model (MODEL.md §1–3): three spline fields `r, ψ, z`.

use crate::model::pellicle::{build, Pellicle};
use crate::physics::kinematics::Full;

/// The full-model landscape.
pub type FullModel = Pellicle<Full, 7>;

/// The full-model landscape of `scene`.
pub fn full_model(scene: &crate::scene::Scene) -> FullModel {
    build(scene, Full, 3, scene.moduli)
}
