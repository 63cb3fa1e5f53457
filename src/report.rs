//! Text summaries printed by the command line.

use crate::energy::TERM_NAMES;
use crate::minimize::Relaxation;
use crate::scene::Scene;
use std::fmt::Write;

/// The summary table of one relaxation: solver outcome, Hessian check and the
/// energy with each term's share.
pub fn relaxation(
    scene: &Scene,
    dim: usize,
    guess: &str,
    rel: &Relaxation,
    breakdown: &[f64; 6],
) -> String {
    let d = scene.discretization;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "scene `{}`: {} model, n = {}, p = {}, q = {} ({dim} free coefficients); guess {guess}",
        scene.name,
        scene.model.name(),
        d.n,
        d.p,
        d.q
    );
    let _ = writeln!(
        s,
        "{:?}: {} after {} iterations ({} evaluations); |grad| = {:.3e} (tolerance {:.1e})",
        rel.method,
        rel.status,
        rel.iterations,
        rel.evaluations,
        rel.gradient_norm,
        rel.gradient_tol
    );
    let verdict = if rel.is_minimum() {
        "a minimum"
    } else {
        "NOT a minimum"
    };
    let _ = writeln!(
        s,
        "smallest Hessian eigenvalue {:.6e} (largest |eigenvalue| {:.3e}): {verdict}",
        rel.min_eigenvalue, rel.max_abs_eigenvalue
    );
    let _ = writeln!(s, "{:<20} {:>22} {:>9}", "term", "energy", "share");
    for (k, (name, e)) in TERM_NAMES.iter().zip(breakdown).enumerate() {
        if !scene.model.has_term(k) {
            continue;
        }
        let share = if rel.energy > 0.0 {
            format!("{:.2}%", 100.0 * e / rel.energy)
        } else {
            "-".into()
        };
        let _ = writeln!(s, "{name:<20} {e:>22.15e} {share:>9}");
    }
    let _ = writeln!(s, "{:<20} {:>22.15e}", "total", rel.energy);
    s
}
