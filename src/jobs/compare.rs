//! The full model with stiff stretching against the reduced model (MODEL.md §4):
//! as `K_rod = K_con = K → ∞` the full minimum must approach the reduced one.

use crate::error::{Error, Result};
use crate::jobs::guess::{self, Guess};
use crate::model::Model;
use crate::numerics::minimize::{self, Relaxation};
use crate::numerics::Silent;
use crate::scene::{Boundary, ModelKind, Scene};
use std::time::Instant;

/// One stiffness of the comparison.
#[derive(Clone, Debug)]
pub struct Row {
    pub k: f64,
    pub full_energy: f64,
    pub reduced_energy: f64,
    /// `full − reduced`.
    pub gap: f64,
    pub full_seconds: f64,
    pub reduced_seconds: f64,
    pub full_iterations: u64,
    /// Whether the full relaxation stopped at the rounding floor of its gradient
    /// (above the tolerance, and accepted as a minimum).
    pub full_at_floor: bool,
}

/// The family-d full scene that matches `reduced` (which must fix `γ` at both
/// ends): `R_base = R0√(1+γ₀²)`, `R_top = R0√(1+γ_L²)`, `ψ(0) = z(0) = 0`, `ψ` and
/// `z` free at the top, `K_rod = K_con = k`, the other moduli, spontaneous strains
/// and discretization unchanged.
pub fn matching_full_scene(reduced: &Scene, k: f64) -> Result<Scene> {
    let (Some(g0), Some(gl)) = (reduced.boundary.base[0], reduced.boundary.top[0]) else {
        return Err(Error::Refused(format!(
            "scene `{}`: the comparison needs γ fixed at both ends",
            reduced.name
        )));
    };
    let mut full = reduced.clone();
    full.model = ModelKind::Full;
    full.moduli.k_rod = k;
    full.moduli.k_con = k;
    full.boundary = Boundary {
        base: vec![
            Some(reduced.r0 * (1.0 + g0 * g0).sqrt()),
            Some(0.0),
            Some(0.0),
        ],
        top: vec![Some(reduced.r0 * (1.0 + gl * gl).sqrt()), None, None],
        height: None,
        rotation_held: false,
    };
    full.name = format!("{}-full-K{k:e}", reduced.name);
    full.source = format!(
        "# derived from scene `{}`: family d with K_rod = K_con = {k:e}\n{}",
        reduced.name, reduced.source
    );
    Ok(full)
}

fn relax_quietly(model: &Model, x0: Vec<f64>, scene: &Scene) -> Result<Relaxation> {
    let norms = crate::jobs::norms::solver_norms(&scene, &model)?;
    let rel = minimize::relax(model.landscape(), &norms, x0, &scene.solver, None::<Silent>)?;
    rel.require_minimum(|why| {
        format!(
            "scene `{}`: the relaxation did not end at a minimum ({why})",
            scene.name
        )
    })?;
    Ok(rel)
}

/// Relaxes the reduced scene (from its `compressed` guess, the cone through its end
/// values) and, for each `k`, the matching full scene started from the reduced
/// minimum's surface (interpolated at the Greville points of the full basis).
pub fn full_versus_reduced(reduced: &Scene, ks: &[f64]) -> Result<Vec<Row>> {
    let red_model = Model::new(reduced);
    let t0 = Instant::now();
    let red = relax_quietly(
        &red_model,
        guess::start(reduced, &red_model, &Guess::Compressed)?,
        reduced,
    )?;
    let reduced_seconds = t0.elapsed().as_secs_f64();
    let mut rows = Vec::with_capacity(ks.len());
    for &k in ks {
        let mut scene = matching_full_scene(reduced, k)?;
        // The gradient's rounding floor grows with the stiffness.
        scene.solver.gradient_tol = reduced.solver.gradient_tol * (k / 100.0).max(1.0);
        let model = Model::new(&scene);
        let grev = model.basis().knots.greville();
        let pts = red_model.surface(&red.x, &grev)?;
        let coeffs = vec![
            pts.iter().map(|p| p.r[0]).collect(),
            pts.iter().map(|p| p.psi[0]).collect(),
            pts.iter().map(|p| p.z[0]).collect(),
        ];
        let t = Instant::now();
        let full = relax_quietly(&model, model.dofs().free_of(&coeffs), &scene)?;
        rows.push(Row {
            k,
            full_energy: full.energy,
            reduced_energy: red.energy,
            gap: full.energy - red.energy,
            full_seconds: t.elapsed().as_secs_f64(),
            reduced_seconds,
            full_iterations: full.iterations,
            full_at_floor: full.at_rounding_floor(),
        });
    }
    Ok(rows)
}

/// The comparison as a markdown table.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::from("| K | full energy | reduced energy | gap (full − reduced) | full time [s] | full iterations | reduced time [s] |\n|---|---|---|---|---|---|---|\n");
    for r in rows {
        s += &format!(
            "| {:.0e} | {:.12} | {:.12} | {:.3e} | {:.3} | {} | {:.3} |\n",
            r.k,
            r.full_energy,
            r.reduced_energy,
            r.gap,
            r.full_seconds,
            r.full_iterations,
            r.reduced_seconds
        );
    }
    s
}
