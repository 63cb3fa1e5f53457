//! The full pellicle model (MODEL.md §1–3): three spline fields `r, ψ, z`.

use crate::model::{Kinematics, Pellicle};
use crate::strain::{Jet, Scalar};

/// The full model's kinematics: the local variables are the jet itself,
/// `r, r', r'', ψ', ψ'', z', z''`.
#[derive(Clone, Copy, Debug)]
pub struct Full;

impl Kinematics<7> for Full {
    const VARIABLES: [(usize, usize); 7] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 1), (2, 2)];

    fn jet<T: Scalar>(&self, _r0: f64, y: [T; 7]) -> Option<Jet<T>> {
        Some(Jet {
            r: y[0],
            dr: y[1],
            ddr: y[2],
            dpsi: y[3],
            ddpsi: y[4],
            dz: y[5],
            ddz: y[6],
        })
    }
}

/// The full-model landscape.
pub type FullModel = Pellicle<Full, 7>;

/// The full-model landscape of `scene`.
pub fn full_model(scene: &crate::scene::Scene) -> FullModel {
    crate::model::build(scene, Full, 3, scene.moduli)
}
