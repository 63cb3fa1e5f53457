//! Nested iteration for the endpoint finder on uniform knots (`solver.nested`):
//! the guess is relaxed first on a coarse mesh, and each minimum is carried to a
//! mesh with twice the spans as the start of the next relaxation, up to the
//! scene's own. A guess on a fine mesh leaves a residual in a layer a few spans
//! wide at each end that Newton's method answers with grid-scale steps, cut by
//! its trust region; a start carried over from half the spans is already within
//! Newton's quadratic range there.
//!
//! Levels: the scene's spans halved until at most [`COARSEST`]; between levels a
//! shape is carried by interpolating each field at the finer level's Greville
//! abscissae (value error `O(h^{p+1})`), the guess down to the coarsest the same
//! way.

use crate::discretization::bspline::Knots;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::numerics::minimize::{self, LbfgsState, NewtonState, Relaxation};
use crate::scene::Scene;
use argmin::core::observers::Observe;

/// The coarsest level has at most this many spans.
pub const COARSEST: usize = 16;

/// One coarse level's relaxation: its coefficients per field, iterations and
/// energy.
#[derive(Clone, Debug)]
pub struct NestedLevel {
    pub n: usize,
    pub iterations: u64,
    pub energy: f64,
}

/// A nested relaxation: the coarse levels (coarsest first) and the relaxation on
/// the scene's own mesh.
pub struct Nested {
    pub levels: Vec<NestedLevel>,
    pub relaxation: Relaxation,
    /// Why the nesting was given up for a direct relaxation, if it was.
    pub fallback: Option<String>,
}

/// The coefficients of `x` (free coefficients of `from`) carried to `to` by
/// interpolating each field at `to`'s Greville abscissae.
pub fn transfer(from: &Model, to: &Model, x: &[f64]) -> Vec<f64> {
    let (fk, tk) = (&from.basis().knots, &to.basis().knots);
    let fields: Vec<Vec<f64>> = from
        .dofs()
        .fields_of(x)
        .iter()
        .map(|c| tk.interpolate(|v| fk.evaluate(c, v)[0]))
        .collect();
    to.dofs().free_of(&fields)
}

/// The uniform coarse levels of `scene` (coefficients per field, coarsest
/// first, without the scene's own), or none if its knots are not uniform.
fn coarse_levels(scene: &Scene) -> Vec<usize> {
    let d = &scene.discretization;
    if d.interior.is_some() || d.grading != 1.0 {
        return vec![];
    }
    let mut spans = d.n - d.p;
    let mut levels = vec![];
    while spans > COARSEST {
        spans /= 2;
        levels.push(spans + d.p);
    }
    levels.reverse();
    levels
}

/// Relaxes `x0` (free coefficients of `model`, the model of `scene`) by nested
/// iteration when `scene.solver_nested` is set and the knots are uniform with
/// more than [`COARSEST`] spans, else directly; `observer` follows the last
/// level only. If a coarse level fails (its start has no admissible shape, or its
/// relaxation stops short), the scene's mesh is relaxed directly from `x0` and
/// [`Nested::fallback`] says why.
pub fn relax<O>(scene: &Scene, model: &Model, x0: Vec<f64>, observer: Option<O>) -> Result<Nested>
where
    O: Observe<NewtonState> + Observe<LbfgsState> + 'static,
{
    let levels = if scene.solver_nested {
        coarse_levels(scene)
    } else {
        vec![]
    };
    let mut done = vec![];
    let (start, fallback) = match coarse(scene, model, &x0, &levels, &mut done) {
        Ok(start) => (start, None),
        Err(e) => (x0, Some(e.to_string())),
    };
    if fallback.is_some() {
        done.clear();
    }
    let relaxation = minimize::relax(
        model.landscape(),
        &crate::jobs::norms::solver_norms(scene, model)?,
        start,
        &scene.solver,
        observer,
    )?;
    Ok(Nested {
        levels: done,
        relaxation,
        fallback,
    })
}

/// The start on the scene's mesh from relaxing `x0` on the coarse `levels`
/// (`x0` itself if there are none), each level's result pushed to `done`.
fn coarse(
    scene: &Scene,
    model: &Model,
    x0: &[f64],
    levels: &[usize],
    done: &mut Vec<NestedLevel>,
) -> Result<Vec<f64>> {
    let mut previous: Option<(Model, Vec<f64>)> = None;
    for &n in levels {
        let knots = Knots::clamped(n, scene.discretization.p, scene.l0);
        let s = scene.with_knots(knots.interior())?;
        let m = Model::new(&s);
        let x = match &previous {
            None => transfer(model, &m, x0),
            Some((p, x)) => transfer(p, &m, x),
        };
        m.check_admissible(&x)?;
        let norms = crate::jobs::norms::solver_norms(&s, &m)?;
        let r = minimize::relax(
            m.landscape(),
            &norms,
            x,
            &s.solver,
            None::<crate::numerics::Silent>,
        )?;
        if !r.status.accepted() {
            return Err(Error::Solver(format!(
                "the relaxation on the coarse level n = {n} stopped: {}",
                r.status
            )));
        }
        done.push(NestedLevel {
            n,
            iterations: r.iterations,
            energy: r.energy,
        });
        previous = Some((m, r.x));
    }
    Ok(match previous {
        Some((p, x)) => transfer(&p, model, &x),
        None => x0.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scene of the default kind with `n` coefficients per field.
    fn scene(n: usize) -> Scene {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/default.toml"))
                .unwrap()
                .replace("n = 16", &format!("n = {n}"));
        Scene::from_toml(&text, "default", "configs/default.toml").unwrap()
    }

    #[test]
    fn levels_halve_the_spans_down_to_the_coarsest() {
        // 4096 coefficients of degree 3: 4093 spans → 2046, 1023, …, 15
        let levels = coarse_levels(&scene(4096));
        let spans: Vec<usize> = levels.iter().map(|n| n - 3).collect();
        assert_eq!(spans[0], 15);
        assert!(spans.windows(2).all(|w| w[1] / 2 == w[0]), "{spans:?}");
        assert_eq!(*spans.last().unwrap(), 4093 / 2);
        assert!(coarse_levels(&scene(19)).is_empty());
    }

    #[test]
    fn a_coarse_level_without_an_embedding_falls_back_to_the_direct_relaxation() {
        // the near-limit cone's guess interpolated on 16 spans leaves the
        // embeddable sliver (README, stress scenes); on its own n = 64 it is inside
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/configs/stress/near-limit.toml"
        );
        let sc = Scene::load(std::path::Path::new(path)).unwrap();
        let model = Model::new(&sc);
        let guess: crate::jobs::guess::Guess = "compressed".parse().unwrap();
        let x0 = crate::jobs::guess::start(&sc, &model, &guess).unwrap();
        let nested = relax(&sc, &model, x0, None::<crate::numerics::Silent>).unwrap();
        let why = nested.fallback.expect("the coarse level has no embedding");
        assert!(why.contains("no embedding"), "{why}");
        assert!(nested.levels.is_empty());
        assert!(nested.relaxation.status.accepted() && nested.relaxation.is_minimum());
    }

    #[test]
    fn a_spline_of_the_coarse_space_is_carried_to_a_nested_one_exactly() {
        // 14 spans → 28 spans: the fine space holds the coarse one, and
        // interpolation at the fine Greville abscissae reproduces its splines
        let (coarse, fine) = (Model::new(&scene(17)), Model::new(&scene(31)));
        let x: Vec<f64> = (0..coarse.landscape().dim())
            .map(|i| 1.0 + 0.3 * (i as f64 * 0.7).sin())
            .collect();
        let y = transfer(&coarse, &fine, &x);
        let (cf, ff) = (coarse.dofs().fields_of(&x), fine.dofs().fields_of(&y));
        let (ck, fk) = (&coarse.basis().knots, &fine.basis().knots);
        for (a, b) in cf.iter().zip(&ff) {
            for k in 0..=40 {
                let v = 4.0 * k as f64 / 40.0;
                let (va, vb) = (ck.evaluate(a, v), fk.evaluate(b, v));
                for d in 0..3 {
                    assert!(
                        (va[d] - vb[d]).abs() < 1e-10,
                        "v = {v}, d = {d}: {va:?} {vb:?}"
                    );
                }
            }
        }
    }
}
