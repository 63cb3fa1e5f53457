//! Text summaries printed by the command line.

use crate::numerics::minimize::Relaxation;
use crate::physics::energy::TERM_NAMES;
use crate::scene::Scene;
use std::fmt::Write;

/// The height constraint's line of a constrained reduced `relax`, and in preset c
/// the end rotation's.
pub fn constrained(c: &crate::jobs::inextensible::Constrained) -> String {
    let rotation = c.rotation.map_or(String::new(), |r| {
        format!(
            "end rotation: ψ(L0) = {:.1e} rad, held by the shear's antisymmetry about the middle (torque 0); in the whole space, on the surface of both constraints, {}\n",
            r.value,
            match r.unstable {
                0 => "a constrained minimum (no direction along which the Lagrangian falls)".to_string(),
                k => format!("{k} direction(s) along which the Lagrangian falls: not a minimum"),
            }
        )
    });
    rotation
        + &format!(
        "height constraint: ∫ z' dv = {:.15} (target {}, residual {:.1e}); axial force μ = −dΠ/dH = {:.10e} (energy per length, > 0 compresses); {} values of μ, {} Newton iterations in all\n",
        c.height,
        c.target,
        c.height - c.target,
        c.force,
        c.outer,
        c.inner_iterations
    )
}

/// The discretization error estimate line of `relax`.
pub fn estimate(e: &crate::jobs::adapt::Estimate) -> String {
    if e.at_floor {
        format!(
            "discretization error: with every span bisected the energy is {:.12e}, the same within the rounding noise: the error is below it\n",
            e.fine_energy
        )
    } else {
        format!(
            "discretization error: estimated {:.2e} relative (with every span bisected the energy is {:.12e}, {} Newton iterations)\n",
            e.relative, e.fine_energy, e.iterations
        )
    }
}

/// The levels of `relax --adapt`: coefficients, energies, the estimated relative
/// error and the time, then the last level's knots and largest indicator.
pub fn adaptation(a: &crate::jobs::adapt::Adapted) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "adaptive refinement (each level against its bisection; tolerance {:.1e} relative):",
        a.tolerance
    );
    let _ = writeln!(
        s,
        "| level | n | energy | bisected | estimate | Newton iterations | time [s] |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for (i, l) in a.levels.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {i} | {} | {:.10} | {:.10} | {:.2e} | {}, {} | {:.2} |",
            l.n, l.energy, l.fine_energy, l.estimate, l.iterations.0, l.iterations.1, l.seconds
        );
    }
    let k = &a.model.basis().knots;
    let p = k.degree;
    let len: Vec<f64> = (0..k.spans())
        .map(|i| k.knots[p + i + 1] - k.knots[p + i])
        .collect();
    let (min, max) = len
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &l| (a.min(l), b.max(l)));
    let worst = a.indicators.iter().cloned().fold(0.0, f64::max);
    let _ = writeln!(
        s,
        "knots: {} spans from {min:.3e} to {max:.3e} long; largest span indicator {worst:.2e}; {}",
        k.spans(),
        a.reason
    );
    s
}

/// The summary table of one relaxation: solver outcome, Hessian check and the
/// energy with each term's share.
pub fn relaxation(
    scene: &Scene,
    dim: usize,
    guess: &str,
    rel: &Relaxation,
    breakdown: &[f64; 6],
) -> String {
    let d = &scene.discretization;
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
        "{:?}: {} after {} iterations ({} evaluations); |grad|_M^-1 = {:.3e} (tolerance {:.1e})",
        rel.method,
        rel.status,
        rel.iterations,
        rel.evaluations,
        rel.gradient_norm,
        rel.gradient_tol
    );
    if rel.at_rounding_floor() {
        let _ = writeln!(
            s,
            "the gradient is at the rounding floor of double precision (|grad|_M^-1 <= {} eps·|H||x| = {:.1e}): accepted as converged",
            crate::numerics::minimize::FLOOR_FACTOR,
            crate::numerics::minimize::FLOOR_FACTOR * rel.floor_estimate
        );
    }
    let verdict = if rel.is_minimum() {
        "a minimum"
    } else {
        "NOT a minimum"
    };
    let _ = writeln!(
        s,
        "smallest Hessian eigenvalue {:.6e} (H v = lambda M v, L² metric); in the H² norm {:.3e} to {:.3e} (condition number {:.1e}): {verdict}",
        rel.spectrum.lowest,
        rel.spectrum.lowest_step,
        rel.spectrum.highest_step,
        rel.spectrum.condition()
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

/// The summary of a band run: endpoints, convergence, barriers, saddle check.
pub fn transition(
    scene: &Scene,
    a: &crate::jobs::transition::Endpoint,
    b: &crate::jobs::transition::Endpoint,
    t: &crate::jobs::transition::Transition,
) -> String {
    let (band, p, sd) = (&t.band, &t.profile, &t.saddle);
    let st = scene.neb.settings;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "scene `{}`: {} model, n = {}; {} images, {:?}, {:?} metric, {}",
        scene.name,
        scene.model.name(),
        scene.discretization.n,
        t.band.images.len() - 2,
        st.optimizer,
        scene.neb.metric,
        match st.optimizer {
            crate::numerics::neb::optimizer::OptimizerKind::Newton => format!("shift {}", st.shift),
            _ => format!("spring {}", st.spring),
        }
    );
    let _ = writeln!(
        s,
        "endpoints: {} (E = {:.12}), {} (E = {:.12}), both minima",
        a.origin, a.relaxation.energy, b.origin, b.relaxation.energy
    );
    let _ = writeln!(
        s,
        "band: {} after {} iterations (force tolerance {:.1e})",
        band.reason, band.iterations, st.force_tol
    );
    match &t.refinement {
        Some(r) => {
            let _ = writeln!(
                s,
                "saddle refinement of image {} on the exact Hessian: {} after {} Newton steps, |g|_M^-1 {:.3e} -> {:.3e}",
                sd.image,
                r.stop,
                r.iterations,
                r.gradient_norms[0],
                r.gradient_norms[r.gradient_norms.len() - 1]
            );
            let _ = writeln!(
                s,
                "highest image {} (E = {:.12}); saddle E = {:.12} at s = {:.6}",
                p.image_max.0, p.image_max.1, p.interpolated_max.1, p.interpolated_max.0
            );
        }
        None => {
            let _ = writeln!(
                s,
                "highest image {} (E = {:.12}); interpolated maximum E = {:.12} at s = {:.6}",
                p.image_max.0, p.image_max.1, p.interpolated_max.1, p.interpolated_max.0
            );
        }
    }
    let _ = writeln!(
        s,
        "barriers: forward {:.12}, backward {:.12}",
        p.forward_barrier, p.backward_barrier
    );
    let verdict = if sd.is_first_order() {
        "a first-order saddle"
    } else {
        "NOT a first-order saddle"
    };
    let _ = writeln!(
        s,
        "saddle check at image {}: {} negative Hessian eigenvalue(s) (lowest {:.6e}), |grad| = {:.3e} (metric {:.3e}): {verdict}",
        sd.image, sd.negative, sd.eigenvalues[0], sd.gradient_norm, t.saddle_force
    );
    s
}

/// "minimum" or "minima" for `k` of them.
fn minima_word(k: usize) -> &'static str {
    if k == 1 {
        "minimum"
    } else {
        "minima"
    }
}

/// The summary of a transition path: that of its joined band and, where the band
/// met intermediate minima, the chain of minima and saddles with each segment's
/// barriers.
/// The error bracket of a minimum with projected stretching, one line.
pub fn bracket(
    rel: &crate::numerics::minimize::Relaxation,
    b: &crate::jobs::adapt::Bracket,
) -> String {
    format!(
        "projected stretching: the standard form's energy of this shape is {:.12} ({:.2e} relative to the projected minimum {:.12} above it); where the projected minimum lies below the limit, the limit lies between the two\n",
        b.standard_energy, b.width, rel.energy
    )
}

/// One softened stage of a stiff scene's relaxation ([`crate::jobs::stiffen::relax`]),
/// one line.
pub fn relax_stage(scene: &Scene, st: &crate::jobs::stiffen::RelaxStage) -> String {
    format!(
        "stiffening: relaxed at K_rod = {:.3e}, K_con = {:.3e} ({:.1e} × the scene's) in {} iterations, E = {:.12}",
        st.factor * scene.moduli.k_rod,
        st.factor * scene.moduli.k_con,
        st.factor,
        st.iterations,
        st.energy
    )
}

/// One softened stage of a stiff scene's band ([`crate::jobs::stiffen`]), one line.
pub fn stage(scene: &Scene, st: &crate::jobs::stiffen_band::Stage) -> String {
    format!(
        "stiffening: band at K_rod = {:.3e}, K_con = {:.3e} ({:.1e} × the scene's): {} after {} iterations, forward barrier {:.10}",
        st.factor * scene.moduli.k_rod,
        st.factor * scene.moduli.k_con,
        st.factor,
        if st.converged { "converged" } else { "not converged" },
        st.iterations,
        st.forward_barrier
    )
}

pub fn chain(scene: &Scene, c: &crate::jobs::chain::Chain) -> String {
    let (a, b) = (&c.minima[0], &c.minima[c.minima.len() - 1]);
    let mut s = String::new();
    if !c.stiffening.is_empty() {
        let stages: usize = c.stiffening.iter().map(|st| st.iterations).sum();
        let _ = writeln!(
            s,
            "band carried over from softened stretching: {} stages, {stages} iterations before the band at the scene's K ({} in all)",
            c.stiffening.len(),
            c.iterations_in_all()
        );
    }
    s += &transition(scene, a, b, &c.whole);
    if c.segments.len() == 1 {
        return s;
    }
    let _ = writeln!(
        s,
        "the path passes {} intermediate {}: {} bands (after {} iterations of the bands that met them)",
        c.minima.len() - 2,
        minima_word(c.minima.len() - 2),
        c.segments.len(),
        c.split_iterations
    );
    if c.capped {
        let _ = writeln!(
            s,
            "  (the chain reached its cap of {} segments: a segment still passes an intermediate minimum)",
            crate::jobs::chain::MAX_SEGMENTS
        );
    }
    let (mins, saddles) = (c.minimum_images(), c.saddle_images());
    for (k, m) in c.minima.iter().enumerate() {
        let _ = writeln!(
            s,
            "  minimum {k} at image {:>3}: E = {:.12} ({})",
            mins[k], m.relaxation.energy, m.origin
        );
        if let Some(t) = c.segments.get(k) {
            let e = t.saddle.energy;
            let _ = writeln!(
                s,
                "  saddle  {k} at image {:>3}: E = {e:.12}, barriers {:.12} forward, {:.12} backward; {} negative eigenvalue(s); band {} after {} iterations",
                saddles[k],
                e - m.relaxation.energy,
                e - c.minima[k + 1].relaxation.energy,
                t.saddle.negative,
                if t.band.converged { "converged" } else { "NOT converged" },
                t.band.iterations
            );
        }
    }
    s
}

/// The barrier table and a text profile of the path file at `path`.
pub fn inspect(path: &std::path::Path) -> crate::error::Result<String> {
    let p = crate::files::pathfile::read_summary(path)?;
    let (sarc, energy, ft, ps, pe) = (
        &p.arclength,
        &p.energy,
        &p.tangential_force,
        &p.profile_s,
        &p.profile_energy,
    );
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: scene `{}`, {}",
        path.display(),
        p.scene_name,
        p.status
    );
    let _ = writeln!(
        s,
        "forward barrier {:.12}, backward barrier {:.12}; saddle E = {:.12} at s = {:.6}",
        p.forward_barrier, p.backward_barrier, p.saddle_energy, p.saddle_arclength
    );
    if let Some(c) = p.chain.as_ref().filter(|c| c.saddle_images.len() > 1) {
        let (mins, saddles) = (&c.minimum_images, &c.saddle_images);
        let _ = writeln!(
            s,
            "a chain of {} segments through {} intermediate {}:",
            saddles.len(),
            mins.len() - 2,
            minima_word(mins.len() - 2)
        );
        for k in 0..saddles.len() {
            let _ = writeln!(
                s,
                "  minimum at image {:>3} -> saddle at image {:>3} (forward barrier {:.12}, backward {:.12}{}) -> minimum at image {:>3}",
                mins[k],
                saddles[k],
                c.forward_barriers[k],
                c.backward_barriers[k],
                if c.first_order[k] == 1.0 { "" } else { "; NOT first order" },
                mins[k + 1]
            );
        }
    }
    let _ = writeln!(
        s,
        "{:>5} {:>12} {:>20} {:>14} {:>14}",
        "image", "arclength", "energy", "E - E_start", "tangential F"
    );
    for i in 0..energy.len() {
        let _ = writeln!(
            s,
            "{i:>5} {:>12.6} {:>20.12} {:>14.6e} {:>14.6e}",
            sarc[i],
            energy[i],
            energy[i] - energy[0],
            ft[i]
        );
    }
    // A text plot of the interpolated profile: 64 columns, 16 rows.
    let (w, h) = (64usize, 16usize);
    let (lo, hi) = pe
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    let smax = ps.last().copied().unwrap_or(1.0).max(f64::MIN_POSITIVE);
    let mut grid = vec![vec![' '; w]; h];
    let mut mark = |xs: &[f64], ys: &[f64], symbol: char| {
        for (x, y) in xs.iter().zip(ys) {
            let c = ((x / smax) * (w - 1) as f64).round() as usize;
            let r = if hi > lo {
                ((hi - y) / (hi - lo) * (h - 1) as f64).round() as usize
            } else {
                h - 1
            };
            grid[r.min(h - 1)][c.min(w - 1)] = symbol;
        }
    };
    mark(ps, pe, '*');
    mark(sarc, energy, 'o');
    let _ = writeln!(s, "energy {hi:.6} (top) to {lo:.6} (bottom) against arclength 0 to {smax:.4}; o images, * interpolation");
    for row in grid {
        let _ = writeln!(s, "|{}", row.into_iter().collect::<String>());
    }
    Ok(s)
}

/// The summary of `continue`: each branch's range, end and bifurcations.
pub fn continuation(c: &crate::jobs::branch::Continuation) -> String {
    let key = &c.key;
    let mut out = format!(
        "scene `{}`: {} model, n = {}; continue {key} from {} to {} (start: relax from {})\n",
        c.scene.name,
        c.scene.model.name(),
        c.scene.discretization.n,
        c.settings.from,
        c.settings.to,
        c.guess
    );
    for (k, b) in c.branches.iter().enumerate() {
        let points = &b.branch.points;
        let (first, last) = (&points[0], &points[points.len() - 1]);
        out += &format!(
            "branch {k} ({}): {} points, {}\n",
            b.origin.describe(),
            points.len(),
            b.branch.stop.describe()
        );
        for (i, p) in [(0, first), (points.len() - 1, last)] {
            out += &format!(
                "  {} {key} = {:.10}: E = {:.12}, psi(L0) = {:+.6}, {} unstable direction(s), lowest eigenvalue {}\n",
                if i == 0 { "first" } else { "last " },
                p.lambda,
                p.energy,
                b.end_rotation[i],
                p.unstable,
                p.lowest.first().map_or("none".to_string(), |l| format!("{l:.4e}"))
            );
        }
        for (j, bif) in b.branch.bifurcations.iter().enumerate() {
            let p = &points[bif.index];
            out += &format!(
                "  bifurcation {j}: {} at {key} = {:.12} (bracket {:.1e}, {} regula falsi steps): eigenvalue {} crosses zero, E = {:.12}, psi(L0) = {:+.6}\n",
                bif.kind.name(),
                p.lambda,
                bif.bracket,
                bif.iterations,
                bif.crossing,
                p.energy,
                b.end_rotation[bif.index]
            );
        }
        if let Some(modes) = &c.modes {
            out += &branch_modes(modes, k, key);
        }
    }
    for j in &c.jumps {
        out += &format!(
            "snap-through at fold {} of branch {} ({key} = {:.10}): E = {:.12} -> {:.12} just past it ({key} = {:.10}), psi(L0) = {:+.6} -> {:+.6}\n",
            j.bifurcation, j.branch, j.fold, j.fold_energy, j.energy, j.past, j.fold_end_rotation, j.end_rotation
        );
        if !j.barriers.is_empty() {
            out += &format!(
                "  {key:>24}  {:>20}  {:>20}  band\n",
                "forward barrier", "backward barrier"
            );
            for r in &j.barriers {
                out += &format!(
                    "  {:>24.12}  {:>20.12e}  {:>20.12e}  {}\n",
                    r.lambda,
                    r.forward,
                    r.backward,
                    if r.first_order {
                        format!("first-order saddle ({} iterations)", r.iterations)
                    } else {
                        format!("NOT a first-order saddle ({} iterations)", r.iterations)
                    }
                );
            }
        }
        out += &format!("  barriers stop: {}\n", j.barriers_stop);
    }
    out
}

/// The lines of branch `k`'s non-axisymmetric modes: the least lowest
/// eigenvalue of each mode over the branch's points where a point is, and
/// each located change of a mode's unstable directions.
fn branch_modes(modes: &crate::jobs::branch_modes::BranchModes, k: usize, key: &str) -> String {
    let Some(points) = modes.points.get(k) else {
        return String::new();
    };
    let least: Vec<String> = (0..modes.max_mode)
        .map(|m| {
            let (at, value) = points
                .iter()
                .enumerate()
                .map(|(i, p)| (i, p.lowest[m]))
                .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
            let unstable = points.iter().filter(|p| p.negative[m] > 0).count();
            format!(
                "m = {}: {value:.4e} (point {at}){}",
                m + 1,
                if unstable > 0 {
                    format!(", unstable at {unstable} of {} points", points.len())
                } else {
                    String::new()
                }
            )
        })
        .collect();
    let mut out = format!(
        "  non-axisymmetric modes along the branch (least lowest eigenvalue of H v = lambda M v): {}\n",
        least.join(", ")
    );
    for b in modes.bifurcations.iter().filter(|b| b.branch == k) {
        out += &format!(
            "  mode {} bifurcation after point {}: unstable directions {} -> {} at {key} = {:.12} (bracket {:.1e}, {} regula falsi steps), E = {:.12}: {}\n",
            b.m,
            b.after,
            b.before,
            b.past,
            b.lambda,
            b.bracket,
            b.steps,
            b.energy,
            if b.past > b.before {
                "the axisymmetric state loses stability to a non-axisymmetric shape"
            } else {
                "the axisymmetric state regains stability in this mode"
            }
        );
    }
    out
}

/// The summary of `minima`: the minima and the bands between them.
pub fn network(n: &crate::jobs::minima::Network) -> String {
    let r = &n.report;
    let symmetries: Vec<&str> = n.symmetries.iter().map(|m| m.name()).collect();
    let mut out = format!(
        "scene `{}`: {} model, n = {}; {} minima ({} classes{}), {} other critical points\n",
        n.scene.name,
        n.scene.model.name(),
        n.scene.discretization.n,
        n.minima.len(),
        n.minima.iter().map(|m| m.class + 1).max().unwrap_or(0),
        if symmetries.is_empty() {
            "; neither the mirror nor the flip is a symmetry".to_string()
        } else {
            format!(" up to the {}", symmetries.join(" and the "))
        },
        n.saddles.len(),
    );
    out += &search_account(
        r,
        &format!(
            "their images add {}, carrying from even moduli {}",
            r.from_images, r.carried
        ),
    );
    out += &format!(
        "{:>7}  {:>5}  {:>20}  {:>10}  {:>12}  found\n",
        "minimum", "class", "energy", "psi(L0)", "3D"
    );
    for (i, m) in n.minima.iter().enumerate() {
        let three = match m.stability.as_ref().map(|s| s.verdict()) {
            None => "-".to_string(),
            Some(crate::jobs::stability::Verdict::Stable { modes }) => format!("stable to {modes}"),
            Some(crate::jobs::stability::Verdict::Unstable { m, .. }) => format!("unstable m={m}"),
        };
        out += &format!(
            "{i:>7}  {:>5}  {:>20.12}  {:>+10.6}  {three:>12}  {}{}\n",
            m.class,
            m.critical.energy,
            m.end_rotation,
            m.critical.found,
            if m.folds_back {
                " (its profile folds back: z' < 0)"
            } else {
                ""
            }
        );
    }
    out + &edges_and_tree(&n.edges, &n.tree, n.minima.len())
}

/// The search's account in one line, with what the images (and carrying)
/// added in `images`.
fn search_account(r: &crate::jobs::minima::Report, images: &str) -> String {
    format!(
        "search: {} guesses reach {} minima; {images}, deflation {} ({} rounds, {}), bands {} ({} pass{}, {})\n",
        r.guesses,
        r.from_guesses,
        r.from_deflation,
        r.rounds,
        if r.settled { "each search ended with rounds that found nothing" } else { "stopped at the cap on rounds" },
        r.from_bands,
        r.passes,
        if r.passes == 1 { "" } else { "es" },
        if r.closed { "the last found no new minimum" } else { "stopped at the cap on passes with new minima still turning up" },
    )
}

/// A network's edges and disconnectivity tree (of `minima` minima) as
/// tables.
fn edges_and_tree(
    edges: &[crate::jobs::minima::Edge],
    tree: &[crate::numerics::network::Join],
    minima: usize,
) -> String {
    let mut out = String::new();
    if !edges.is_empty() {
        out += &format!(
            "{:>4} {:>4}  {:>20}  {:>20}  {:>20}  band\n",
            "from", "to", "saddle energy", "forward barrier", "backward barrier"
        );
        for e in edges {
            out += &format!(
                "{:>4} {:>4}  {:>20.12}  {:>20.12}  {:>20.12}  {}\n",
                e.from,
                e.to,
                e.saddle_energy,
                e.forward,
                e.backward,
                if let Some((a, b)) = e.mirrored {
                    format!("the symmetric image of band {a} - {b}")
                } else if e.first_order {
                    format!("first-order saddle ({} iterations)", e.iterations)
                } else {
                    format!("NOT a first-order saddle ({} iterations)", e.iterations)
                }
            );
        }
    }
    if !tree.is_empty() {
        out += "disconnectivity tree (minima k < K, joins K + j):\n";
        let k = minima;
        for (j, t) in tree.iter().enumerate() {
            out += &format!(
                "  join {:>3}: {:>4} + {:>4} at {:>20.12} (band {} - {})\n",
                k + j,
                t.left,
                t.right,
                t.energy,
                edges[t.edge].from,
                edges[t.edge].to
            );
        }
    }
    out
}

/// The 2-D network's table: the minima with their classes, finer-rule and
/// turned differences and turned copies, the search's account, the edges
/// and the tree.
pub fn surface_network(n: &crate::jobs::surface_minima::SurfaceNetwork) -> String {
    let r = &n.report;
    let around = n.scene.discretization.around.as_ref();
    let mut out = format!(
        "scene `{}`: surface model, n = {}, n_u = {}; {} {} ({} classes{}), {} other critical points\n",
        n.scene.name,
        n.scene.discretization.n,
        around.map_or(0, |a| a.n),
        n.minima.len(),
        minima_word(n.minima.len()),
        n.minima.iter().map(|m| m.class + 1).max().unwrap_or(0),
        if n.symmetries.is_empty() {
            "; neither the mirror nor a turn is a symmetry".to_string()
        } else {
            format!(" up to the {}", n.symmetries.join(" and every "))
        },
        n.saddles.len(),
    );
    out += &search_account(r, &format!("mirror images add {}", r.from_images));
    out += &format!(
        "{:>7}  {:>5}  {:>20}  {:>10}  {:>10}  {:>10}  {:>6}  found\n",
        "minimum", "class", "energy", "psi(L0)", "finer rule", "turned", "copies"
    );
    for (i, m) in n.minima.iter().enumerate() {
        out += &format!(
            "{i:>7}  {:>5}  {:>20.12}  {:>+10.6}  {:>10.1e}  {:>10.1e}  {:>6}  {}\n",
            m.class,
            m.critical.energy,
            m.end_rotation,
            m.rule.relative_difference,
            m.rule.turn_difference,
            m.turned_copies,
            m.critical.found,
        );
    }
    out + &edges_and_tree(&n.edges, &n.tree, n.minima.len())
}

/// The check of a state against non-axisymmetric modes in one line: each
/// mode's lowest eigenvalue (and its unstable directions, where it has some)
/// and the verdict, as for a minimum or (`saddle`) a first-order saddle among
/// axisymmetric shapes.
pub fn stability(st: &crate::jobs::stability::Stability, saddle: bool) -> String {
    let modes: Vec<String> = st
        .modes
        .iter()
        .map(|c| {
            let low = c.lowest.first().map_or("-".into(), |l| format!("{l:.3e}"));
            if c.negative > 0 {
                format!("m = {}: {low} ({} unstable)", c.m, c.negative)
            } else {
                format!("m = {}: {low}", c.m)
            }
        })
        .collect();
    let v = st.verdict();
    format!(
        "non-axisymmetric modes (lowest eigenvalue of H v = lambda M v, L2 metric averaged over u) {}: {}\n",
        modes.join(", "),
        if saddle { v.as_saddle() } else { v.as_minimum() }
    )
}

/// The lines of a 2-D relaxation after its table: the discretization
/// around the cell and the Hessian's inertia, the finer rule and the turn.
pub fn surface(scene: &crate::scene::Scene, r: &crate::jobs::surface::SurfaceRelaxed) -> String {
    let a = scene.discretization.around.as_ref();
    format!(
        "around the cell: n_u = {}, p_u = {}, q_u = {}; {} negative eigenvalues of the 2-D Hessian (inertia of its LDLᵀ); {:.2} s\nfiner rule (twice the Gauss points per span in u and v): energy {:.12}, relative difference {:.2e} (tolerance {:.0e}), gradient there {:.2e}\nturned half a knot spacing about the axis: energy {:.12}, relative difference {:.2e} (tolerance {:.0e})",
        a.map_or(0, |a| a.n),
        a.map_or(0, |a| a.p),
        a.map_or(0, |a| a.q),
        r.negative.map_or("unknown".to_string(), |k| k.to_string()),
        r.seconds,
        r.rule.finer_energy,
        r.rule.relative_difference,
        r.rule_tolerance,
        r.rule.finer_gradient_norm,
        r.rule.turned_energy,
        r.rule.turn_difference,
        r.rule_tolerance,
    )
}

/// The line of one level of `relax --adapt` on a 2-D scene: its mesh, energy
/// and estimate, the energy rises that choose the next level's directions,
/// and which it refined.
pub fn surface_level(l: &crate::jobs::surface_adapt::SurfaceLevel) -> String {
    let rise = |d: Option<f64>| d.map_or("undefined".to_string(), |d| format!("{d:+.2e}"));
    let next = next_mesh(l.refined, (l.bisected_along, l.spans_along));
    format!(
        "adapt: n = {}, n_u = {}, energy {:.10}, estimated relative error {:.2e}; bisected minimum coarsened around the cell {}, along it {}{next} ({:.1} s)",
        l.n,
        l.n_u,
        l.energy,
        l.estimate,
        rise(l.coarsened[0]),
        rise(l.coarsened[1]),
        l.seconds
    )
}

/// What the next level of a 2-D refinement refines, after `refined` (around
/// the cell, along it) with `bisected` of the level's `spans` along the cell.
fn next_mesh(refined: [bool; 2], (bisected, spans): (usize, usize)) -> String {
    let along = if bisected == spans {
        "every span along the cell bisected".to_string()
    } else {
        format!("{bisected} of {spans} spans along the cell bisected")
    };
    match refined {
        [true, true] => format!("; next: n_u doubled and {along}"),
        [true, false] => "; next: n_u doubled".to_string(),
        [false, true] => format!("; next: {along}"),
        [false, false] => String::new(),
    }
}

/// A band of `neb --adapt` on a 2-D scene, on one line.
pub fn band_level(l: &crate::jobs::surface_band_adapt::BandLevel) -> String {
    let change = |d: Option<f64>| d.map_or("undefined".to_string(), |d| format!("{d:.2e}"));
    let estimate = match (l.estimate, l.coarsened) {
        (Some(e), Some([u, v])) => format!(
            "estimated relative error {e:.2e}; bisected barrier coarsened around the cell changes by {}, along it by {}",
            change(u),
            change(v)
        ),
        (Some(e), None) => format!("estimated relative error {e:.2e}"),
        (None, _) => "no estimate".to_string(),
    };
    let next = next_mesh(l.refined, (l.bisected_along, l.spans_along));
    format!(
        "adapt: band on n = {}, n_u = {}: barrier {:.10}, turned {:.2e}, finer rule {:.2e}, {estimate}{next} ({:.1} s)",
        l.n, l.n_u, l.barrier, l.turned, l.finer_rule, l.seconds
    )
}

/// The 2-D lines of a band's report: the highest saddle's order by the 2-D
/// Hessian's inertia and every image's re-evaluation on the finer rule and
/// turned.
pub fn surface_path(
    scene: &crate::scene::Scene,
    p: &crate::jobs::surface_band::SurfacePath,
) -> String {
    let a = scene.discretization.around.as_ref();
    let saddle = &p.chain.whole.saddle;
    let (worst, d) = crate::model::surface::RuleCheck::worst(&p.rules, |r| r.relative_difference);
    let (turned, t) = crate::model::surface::RuleCheck::worst(&p.rules, |r| r.turn_difference);
    format!(
        "around the cell: n_u = {}, p_u = {}, q_u = {}; the highest saddle (image {}) has {} negative eigenvalues of the 2-D Hessian (inertia of its LDLᵀ){}\nfiner rule (twice the Gauss points per span in u and v): at the saddle relative difference {:.2e}; largest over the images {:.2e} (image {worst}; tolerance {tol:.0e})\nturned half a knot spacing about the axis: at the saddle relative difference {:.2e}; largest over the images {t:.2e} (image {turned}; tolerance {tol:.0e})\n{}",
        a.map_or(0, |a| a.n),
        a.map_or(0, |a| a.p),
        a.map_or(0, |a| a.q),
        saddle.image,
        saddle.negative,
        along_turn(saddle.along_symmetry),
        p.saddle_rule().relative_difference,
        d,
        p.saddle_rule().turn_difference,
        turned_barrier(&p.rules, saddle.image),
        tol = crate::jobs::surface::RULE_TOLERANCE
    )
}

/// The words for `k` negative eigenvalues of a saddle along the turn's
/// generator, not counted in its order (nothing where there is none).
fn along_turn(k: usize) -> String {
    if k == 0 {
        return String::new();
    }
    format!(", counted on the states orthogonal to the turn about the axis: its generator's direction has {k} more, a zero eigenvalue of the continuum (every turn is a symmetry of the scene) that the mesh pins below zero")
}

/// How the barrier from the first image to the highest saddle's image
/// `saddle` changes with every image turned half a knot spacing: the part
/// of its error that the mesh's pinning shows (a turn is a symmetry of the
/// continuum), not the whole (docs/surface.md).
fn turned_barrier(rules: &[crate::model::surface::RuleCheck], saddle: usize) -> String {
    let barrier = rules[saddle].energy - rules[0].energy;
    let turned = rules[saddle].turned_energy - rules[0].turned_energy;
    let change = turned - barrier;
    let relative = if barrier != 0.0 {
        format!(" ({:.1e} of itself)", (change / barrier).abs())
    } else {
        String::new()
    };
    format!(
        "turned half a knot spacing, the barrier from the first end {barrier:.6e} changes by {change:.2e}{relative}: the part of its error the mesh's pinning shows"
    )
}

/// The 2-D lines of a `continue`'s report: every point's re-evaluation on
/// the finer rule and turned.
pub fn surface_branch(
    scene: &crate::scene::Scene,
    sc: &crate::jobs::surface_branch::SurfaceContinuation,
) -> String {
    let a = scene.discretization.around.as_ref();
    let (worst, d) = crate::model::surface::RuleCheck::worst(&sc.rules, |r| r.relative_difference);
    let (turned, t) = crate::model::surface::RuleCheck::worst(&sc.rules, |r| r.turn_difference);
    format!(
        "around the cell: n_u = {}, p_u = {}, q_u = {}; stability by the inertia of the 2-D Hessian\nfiner rule (twice the Gauss points per span in u and v): largest relative difference over the {points} points {d:.2e} (point {worst}; tolerance {tol:.0e})\nturned half a knot spacing about the axis: largest relative difference over the {points} points {t:.2e} (point {turned}; tolerance {tol:.0e})",
        a.map_or(0, |a| a.n),
        a.map_or(0, |a| a.p),
        a.map_or(0, |a| a.q),
        points = sc.rules.len(),
        tol = crate::jobs::surface::RULE_TOLERANCE
    )
}
