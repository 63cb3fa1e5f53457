//! How a scene's jobs measure: the endpoint finder's norms and the band's
//! metric, from the model's Gram matrices (used by every relaxation and band,
//! so below all of them).

use crate::error::Result;
use crate::model::Model;
use crate::numerics::metric::{Euclidean, Metric};
use crate::numerics::minimize::Norms;
use crate::scene::{MetricKind, Scene};

/// The endpoint finder's norms for `scene`: steps in the model's H² norm, the
/// gradient in the dual of its L² metric.
pub fn solver_norms(scene: &Scene, model: &Model) -> Result<Norms> {
    Ok(Norms {
        step: model.step_metric(scene.r0)?,
        residual: model.metric(scene.r0)?,
    })
}

/// The band's metric for `scene`.
pub fn metric(scene: &Scene, model: &Model) -> Result<Box<dyn Metric>> {
    Ok(match scene.neb.metric {
        MetricKind::Euclidean => Box::new(Euclidean),
        MetricKind::L2 => Box::new(model.metric(scene.r0)?),
    })
}
