//! Continuation in the stretching moduli: a shape relaxed from a built-in guess
//! ([`relax`]), and a band between minima of a scene with stiff stretching
//! ([`crate::jobs::stiffen_band`], on the stages made here), are first relaxed
//! with `K_rod` and `K_con` scaled down, then carried over to ten times the
//! stiffness at each stage, up to the scene's.
//!
//! Why: at stiff stretching the minimum energy path follows a curved manifold of
//! nearly inextensible shapes, and the straight band between two minima cuts far
//! across it (at `K = 1e8` its images sit at energies of 1e5). Where the
//! stretching is soft, the band converges from the straight start; each stage's
//! band then lies within the quadratic range of the next stage's path. The
//! stages start where the stretching-to-bending ratio `K R0² / B` (`B` the
//! largest bending or twist modulus) is [`START_RATIO`], the ratio of the
//! default scene at `K = 1e4`, whose band converges from the straight start.
//! The endpoint finder meets the same manifold: from `twist:2` at `K = 1e10` it
//! needs 541 Newton iterations on 16 coefficients (projected stretching), 101
//! through the stages.

use crate::error::Result;
use crate::jobs::nested::Nested;
use crate::jobs::norms::solver_norms;
use crate::model::Model;
use crate::numerics::minimize::{self, LbfgsState, NewtonState};
use crate::numerics::Silent;
use crate::scene::{ModelKind, Scene};
use argmin::core::observers::Observe;

/// The stretching-to-bending ratio `max(K_rod, K_con) R0² / max(B1, B2, T,
/// B_con)` of the softest stage.
pub const START_RATIO: f64 = 5e3;

/// The factor between the stiffness of successive stages.
pub const STEP: f64 = 10.0;

/// The stretching-to-bending ratio `max(K_rod, K_con) R0² / max(B1, B2, T,
/// B_con)` of `scene`, or `None` without bending or twist moduli.
pub fn ratio(scene: &Scene) -> Option<f64> {
    let m = &scene.moduli;
    let bending = m.b1.max(m.b2).max(m.t).max(m.b_con);
    (bending > 0.0).then(|| m.k_rod.max(m.k_con) * scene.r0 * scene.r0 / bending)
}

/// The factors on the stretching moduli of the softened stages, softest first:
/// `START_RATIO / ratio` times `1, STEP, STEP², …` while below 1. Empty (no
/// continuation) unless the scene's ratio exceeds `STEP · START_RATIO`, and for
/// the reduced model (no stretching).
pub fn factors(scene: &Scene) -> Vec<f64> {
    if scene.model != ModelKind::Full {
        return vec![];
    }
    match ratio(scene) {
        Some(r) if r > STEP * START_RATIO => {
            let mut f = START_RATIO / r;
            let mut out = vec![];
            while f < 1.0 - 1e-12 {
                out.push(f);
                f *= STEP;
            }
            out
        }
        _ => vec![],
    }
}

/// `scene` with `K_rod` and `K_con` multiplied by `factor`.
pub fn softened(scene: &Scene, factor: f64) -> Scene {
    let mut s = scene.clone();
    s.moduli.k_rod *= factor;
    s.moduli.k_con *= factor;
    s
}

/// One softened stage of a relaxation.
#[derive(Clone, Debug)]
pub struct RelaxStage {
    /// The factor on the scene's `K_rod` and `K_con`.
    pub factor: f64,
    /// Newton iterations of this stage.
    pub iterations: u64,
    /// The stage's minimum energy.
    pub energy: f64,
}

/// A relaxation through the softened stages ([`relax`]).
pub struct Relaxed {
    /// The stages, softest first (none for a scene that is not stiff).
    pub stages: Vec<RelaxStage>,
    /// The relaxation on the scene itself: nested from the guess where there are
    /// no stages, else direct from the stiffest stage's minimum.
    pub nested: Nested,
    /// Why the stages were given up for the relaxation from the guess, if they
    /// were (a stage that did not end at a minimum).
    pub given_up: Option<String>,
}

/// Relaxes `model` of `scene` from the built-in guess `x0`: for a stiff scene
/// ([`factors`]) first at each softened stretching (the softest by nested
/// iteration, each later one from the stage before), then at the scene's own from
/// the last stage's minimum; else by nested iteration alone. `observer` follows
/// the relaxation at the scene's stretching. A stage that does not end at a
/// minimum gives the stages up: the guess is then relaxed as without them.
pub fn relax<O>(scene: &Scene, model: &Model, x0: Vec<f64>, observer: Option<O>) -> Result<Relaxed>
where
    O: Observe<NewtonState> + Observe<LbfgsState> + 'static,
{
    let direct = |stages, given_up, observer| -> Result<Relaxed> {
        Ok(Relaxed {
            stages,
            nested: crate::jobs::nested::relax(scene, model, x0.clone(), observer)?,
            given_up,
        })
    };
    let factors = factors(scene);
    if factors.is_empty() {
        return direct(vec![], None, observer);
    }
    let mut x = x0.clone();
    let mut stages = vec![];
    for (j, &factor) in factors.iter().enumerate() {
        let soft = softened(scene, factor);
        let m = Model::new(&soft);
        let rel = if j == 0 {
            crate::jobs::nested::relax(&soft, &m, x, None::<Silent>)?.relaxation
        } else {
            let norms = solver_norms(&soft, &m)?;
            minimize::relax(m.landscape(), &norms, x, &soft.solver, None::<Silent>)?
        };
        if !rel.is_minimum() {
            let why = format!(
                "the stage at {factor:.1e} × K did not end at a minimum ({})",
                rel.status
            );
            return direct(stages, Some(why), observer);
        }
        stages.push(RelaxStage {
            factor,
            iterations: rel.iterations,
            energy: rel.energy,
        });
        x = rel.x;
    }
    let norms = solver_norms(scene, model)?;
    let relaxation = minimize::relax(model.landscape(), &norms, x, &scene.solver, observer)?;
    Ok(Relaxed {
        stages,
        nested: Nested {
            levels: vec![],
            relaxation,
            fallback: None,
        },
        given_up: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(k: f64) -> Scene {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
                .unwrap()
                .replace("K_rod = 100.0", &format!("K_rod = {k:?}"))
                .replace("K_con = 100.0", &format!("K_con = {k:?}"));
        Scene::from_toml(&text, "default", "test").unwrap()
    }

    /// The default scene (`B2 = 2`, `R0 = 1`): no stages up to `K = 1e5`, then
    /// stages from `K = 1e4` in decades below the scene's `K`.
    #[test]
    fn stages_start_at_the_ratio_of_k_1e4_and_step_by_decades() {
        for k in [1e2, 1e4, 1e5] {
            assert!(factors(&scene(k)).is_empty(), "K = {k:e}");
        }
        let ks = |k: f64| -> Vec<f64> { factors(&scene(k)).iter().map(|f| f * k).collect() };
        let close = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9 * y)
        };
        assert!(close(&ks(1e6), &[1e4, 1e5]), "{:?}", ks(1e6));
        assert!(close(&ks(1e8), &[1e4, 1e5, 1e6, 1e7]), "{:?}", ks(1e8));
        assert!(close(&ks(3e6), &[1e4, 1e5, 1e6]), "{:?}", ks(3e6));
    }
}
