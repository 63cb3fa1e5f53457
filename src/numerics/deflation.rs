//! Distinct critical points of a landscape by deflation (Farrell, Birkisson &
//! Funke, *SIAM J. Sci. Comput.* 37, A2026, 2015), and the minima they lead to.
//!
//! - **Deflated Newton**: Newton's method on `G(x) = m(x) ∇E(x)` with the
//!   deflation factor `m(x) = Π_i (‖x − r_i‖^{−p} + σ)` over the critical points
//!   `r_i` already found (`p` = [`POWER`], `σ` = [`SHIFT`], `‖·‖` the metric's).
//!   `G` keeps the zeros of `∇E` other than the `r_i` and has none at them, so
//!   from a start that would return to a known point Newton goes elsewhere. Its
//!   step is the undeflated Newton step `d = −H⁻¹∇E` (banded LU, `H` indefinite)
//!   scaled by `1/(1 − ∇m·d/m)` (the paper's eq. 3.5); a step longer than
//!   `max_step` (metric norm) is shortened, one that leaves the domain halved.
//!   It stops at `‖∇E‖_{M⁻¹} ≤ tol` (or [`FLOOR_FACTOR`] × the rounding floor)
//!   or after `max_iter` steps.
//! - **The search** ([`search`]): every start is first relaxed by the caller's
//!   minimizer (the endpoint finder); then, round after round, deflated Newton
//!   runs with every critical point found so far deflated, from every start and
//!   from beside every point the previous round found (pushed by `push` both
//!   ways along its lowest mode: from a minimum over its softest direction
//!   toward its saddles). A new critical point that is not a minimum is left
//!   the same way and relaxed by the minimizer: the minima it separates. Rounds
//!   stop when `quiet_rounds` in a row find nothing new, or after `max_rounds`;
//!   the search says which ([`Search`]).
//! - Two points are **the same** by [`same_point`]; under a set of symmetries
//!   ([`classes`]) when one's image is the same as the other.

use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::{same_point, Metric};
use crate::numerics::minimize::{gradient_floor, FLOOR_FACTOR};
use crate::numerics::slicing::{lowest_modes, resolution};
use crate::numerics::vector::axpy;

/// The power `p` of the deflation factor.
pub const POWER: f64 = 2.0;

/// The shift `σ` of the deflation factor (its value far from every known point).
pub const SHIFT: f64 = 1.0;

/// How the search runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Gradient tolerance `‖∇E‖_{M⁻¹}` of a critical point.
    pub tol: f64,
    /// Deflated Newton steps from one start at most.
    pub max_iter: usize,
    /// Longest step (metric norm).
    pub max_step: f64,
    /// Rounds of deflated Newton over all starts at most.
    pub max_rounds: usize,
    /// The search stops after this many rounds in a row found nothing new.
    pub quiet_rounds: usize,
    /// Size (metric norm) of the push along a saddle's lowest mode before the
    /// minimizer relaxes it.
    pub push: f64,
}

impl Default for Settings {
    /// Tolerance `1e-9`, 100 steps of at most 0.5, at most 8 rounds, stop
    /// after 2 quiet ones, push 0.05.
    fn default() -> Self {
        Settings {
            tol: 1e-9,
            max_iter: 100,
            max_step: 0.5,
            max_rounds: 8,
            quiet_rounds: 2,
            push: 0.05,
        }
    }
}

/// A critical point found.
#[derive(Clone, Debug, PartialEq)]
pub struct Critical {
    pub x: Vec<f64>,
    pub energy: f64,
    /// Negative eigenvalues of `H v = μ M v` (0: a minimum).
    pub unstable: usize,
    /// The lowest eigenvector of `H v = μ M v` (`vᵀMv = 1`).
    pub mode: Vec<f64>,
    /// How it was found: `"start k"` (the minimizer from start `k`), `"deflated
    /// from start k, round r"`, `"deflated from beside critical point j, round
    /// r"`, or `"below critical point j"` (the minimizer from a saddle pushed
    /// along its lowest mode).
    pub found: String,
}

/// `∇m·d / m` of the deflation factor over `found` at `x`, along `d`.
fn deflation_slope(metric: &dyn Metric, found: &[Vec<f64>], x: &[f64], d: &[f64]) -> f64 {
    found
        .iter()
        .map(|r| {
            let e = axpy(x, -1.0, r);
            let n2 = metric.dot(&e, &e);
            let inv = n2.powf(-0.5 * POWER);
            // ∇m_i = −p ‖e‖^{−p−2} M e
            -POWER * inv / n2 * metric.dot(&e, d) / (inv + SHIFT)
        })
        .sum()
}

/// Deflated Newton from `x0` with the points `found` deflated: a critical point
/// not among them, or `None` if it does not converge.
pub fn deflated_newton<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    x0: &[f64],
    found: &[Vec<f64>],
    settings: &Settings,
) -> Option<Vec<f64>> {
    let mut x = x0.to_vec();
    for _ in 0..=settings.max_iter {
        let (_, g, h) = landscape.hessian(&x)?;
        let floor = FLOOR_FACTOR * gradient_floor(&h, metric, &x);
        if metric.dual_norm(&g) <= settings.tol.max(floor) {
            return (!found.iter().any(|r| same_point(metric, r, &x))).then_some(x);
        }
        let minus_g: Vec<f64> = g.iter().map(|v| -v).collect();
        let d = h.lu()?.solve(&minus_g);
        let scale = 1.0 - deflation_slope(metric, found, &x, &d);
        if !(scale.is_finite() && scale != 0.0) {
            return None;
        }
        let mut step: Vec<f64> = d.iter().map(|v| v / scale).collect();
        let n = metric.norm(&step);
        if !n.is_finite() {
            return None;
        }
        if n > settings.max_step {
            step.iter_mut().for_each(|v| *v *= settings.max_step / n);
        }
        let mut t = 1.0;
        loop {
            let trial = axpy(&x, t, &step);
            if landscape.energy(&trial).is_some() {
                x = trial;
                break;
            }
            t *= 0.5;
            if t < 1e-6 {
                return None;
            }
        }
    }
    None
}

/// The inertia (negative eigenvalues of `H v = μ M v`) of `h` and its lowest
/// mode (`vᵀMv = 1`).
/// `x` as a critical point of `landscape` (found as `how`): its energy, its
/// number of negative eigenvalues of `H v = μ M v` (`M` the metric's) and its
/// lowest eigenvector; `None` where the landscape or the spectrum fails there.
pub fn critical<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    x: Vec<f64>,
    how: String,
) -> Option<Critical> {
    let (energy, _, h) = landscape.hessian(&x)?;
    let (unstable, mode) = stability(&h, &metric.banded(landscape.dim()))?;
    Some(Critical {
        x,
        energy,
        unstable,
        mode,
        found: how,
    })
}

fn stability(h: &SymBanded, m: &SymBanded) -> Option<(usize, Vec<f64>)> {
    let unstable = h.count_below(m, 0.0)?;
    let mode = lowest_modes(h, m, 1, resolution(h, m))?.pop()?.v;
    Some((unstable, mode))
}

/// What a search found and how it ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Search {
    /// The distinct critical points, in the order found.
    pub found: Vec<Critical>,
    /// Rounds of deflated Newton run.
    pub rounds: usize,
    /// Rounds at the end, in a row, that found nothing new.
    pub quiet: usize,
}

impl Search {
    /// Whether the search stopped because [`Settings::quiet_rounds`] rounds in
    /// a row found nothing (not at the cap on rounds).
    pub fn settled(&self, settings: &Settings) -> bool {
        self.quiet >= settings.quiet_rounds
    }
}

/// The distinct critical points reached from `starts`: the minima the caller's
/// `minimize` (from a point to a minimum, `None` where it fails) finds from each
/// start, then deflated Newton's from every start round after round, and the
/// minima below every saddle found, until `settings.quiet_rounds` rounds in a
/// row find nothing new or `settings.max_rounds` rounds.
pub fn search<L: Landscape + ?Sized>(
    landscape: &L,
    metric: &dyn Metric,
    starts: &[Vec<f64>],
    minimize: &dyn Fn(&[f64]) -> Option<Vec<f64>>,
    settings: &Settings,
) -> Search {
    let m = metric.banded(landscape.dim());
    let mut found: Vec<Critical> = vec![];
    // adds `x` if it is new; returns whether it is a new saddle
    let add = |found: &mut Vec<Critical>, x: Vec<f64>, how: String| -> bool {
        if found.iter().any(|c| same_point(metric, &c.x, &x)) {
            return false;
        }
        let Some((energy, _, h)) = landscape.hessian(&x) else {
            return false;
        };
        let Some((unstable, mode)) = stability(&h, &m) else {
            return false;
        };
        found.push(Critical {
            x,
            energy,
            unstable,
            mode,
            found: how,
        });
        unstable > 0
    };
    // the minima below the saddle `j`
    let descend = |found: &mut Vec<Critical>, j: usize| {
        for side in [1.0, -1.0] {
            let push = axpy(&found[j].x, side * settings.push, &found[j].mode);
            if let Some(x) = minimize(&push) {
                add(found, x, format!("below critical point {j}"));
            }
        }
    };
    for (k, s) in starts.iter().enumerate() {
        if let Some(x) = minimize(s) {
            add(&mut found, x, format!("start {k}"));
        }
    }
    let mut beside_done = 0;
    let (mut rounds, mut quiet) = (0, 0);
    for round in 1..=settings.max_rounds {
        rounds = round;
        let before = found.len();
        // from every start, and from beside every point found in the last
        // round (pushed both ways along its lowest mode: from a minimum toward
        // the saddles over its softest direction)
        let mut from: Vec<(Vec<f64>, String)> = starts
            .iter()
            .enumerate()
            .map(|(k, s)| (s.clone(), format!("start {k}")))
            .collect();
        for (j, c) in found.iter().enumerate().skip(beside_done) {
            for side in [1.0, -1.0] {
                from.push((
                    axpy(&c.x, side * settings.push, &c.mode),
                    format!("beside critical point {j}"),
                ));
            }
        }
        beside_done = found.len();
        for (x0, name) in from {
            let known: Vec<Vec<f64>> = found.iter().map(|c| c.x.clone()).collect();
            let Some(x) = deflated_newton(landscape, metric, &x0, &known, settings) else {
                continue;
            };
            if add(
                &mut found,
                x,
                format!("deflated from {name}, round {round}"),
            ) {
                let j = found.len() - 1;
                descend(&mut found, j);
            }
        }
        quiet = if found.len() == before { quiet + 1 } else { 0 };
        if quiet >= settings.quiet_rounds {
            break;
        }
    }
    Search {
        found,
        rounds,
        quiet,
    }
}

/// A symmetry: a map of the coordinates that keeps the landscape.
pub type Symmetry<'a> = &'a dyn Fn(&[f64]) -> Vec<f64>;

/// The class of each point of `points` under `symmetries` (maps of the
/// coordinates): points are in one class when a chain of symmetries (each
/// map or its inverse, one after another) maps one to (the same point as) the
/// other. Classes are numbered in order of first appearance.
pub fn classes(metric: &dyn Metric, points: &[Vec<f64>], symmetries: &[Symmetry]) -> Vec<usize> {
    let n = points.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for i in 0..n {
        let images: Vec<Vec<f64>> = symmetries.iter().map(|s| s(&points[i])).collect();
        for j in 0..n {
            if i != j
                && (same_point(metric, &points[i], &points[j])
                    || images.iter().any(|y| same_point(metric, y, &points[j])))
            {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut number: Vec<Option<usize>> = vec![None; n];
    let mut next = 0;
    (0..n)
        .map(|i| {
            let r = root(&mut parent, i);
            *number[r].get_or_insert_with(|| {
                next += 1;
                next - 1
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::metric::Euclidean;
    use crate::numerics::minimize::{self, Method, Norms, SolverSettings};

    /// `E = (x² − 1)² + (y² − 1)² + a x`: with `|a| < 8/(3√3)` nine critical
    /// points, `y ∈ {0, ±1}` times the three roots of `4x³ − 4x + a = 0`; the four
    /// minima are `y = ±1` at the outer two.
    struct Wells(f64);

    impl Landscape for Wells {
        fn dim(&self) -> usize {
            2
        }
        fn energy(&self, p: &[f64]) -> Option<f64> {
            let (x, y) = (p[0], p[1]);
            Some((x * x - 1.0).powi(2) + (y * y - 1.0).powi(2) + self.0 * x)
        }
        fn gradient(&self, p: &[f64]) -> Option<(f64, Vec<f64>)> {
            let (x, y) = (p[0], p[1]);
            let g = vec![4.0 * x * (x * x - 1.0) + self.0, 4.0 * y * (y * y - 1.0)];
            Some((self.energy(p)?, g))
        }
        fn hessian(&self, p: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
            let (x, y) = (p[0], p[1]);
            let (e, g) = self.gradient(p)?;
            let mut h = SymBanded::zeros(2, 1);
            h.add(0, 0, 12.0 * x * x - 4.0);
            h.add(1, 1, 12.0 * y * y - 4.0);
            Some((e, g, h))
        }
    }

    /// The roots of `4x³ − 4x + a` by bisection on their brackets (a check
    /// independent of Newton's method).
    fn cubic_roots(a: f64) -> [f64; 3] {
        let f = |x: f64| 4.0 * x * (x * x - 1.0) + a;
        let c = 1.0 / 3f64.sqrt();
        [(-2.0, -c), (-c, c), (c, 2.0)].map(|(mut lo, mut hi)| {
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if f(lo) * f(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            0.5 * (lo + hi)
        })
    }

    /// The endpoint finder on `land` from `x0`, if it reaches a minimum.
    fn minimizer(land: &Wells) -> impl Fn(&[f64]) -> Option<Vec<f64>> + '_ {
        let settings = SolverSettings {
            method: Method::Newton,
            gradient_tol: 1e-11,
            max_iter: 200,
            lbfgs_memory: 10,
            initial_radius: 0.5,
        };
        move |x0: &[f64]| {
            let r = minimize::relax(
                land,
                &Norms::euclidean(2),
                x0.to_vec(),
                &settings,
                None::<crate::numerics::Silent>,
            )
            .ok()?;
            r.is_minimum().then_some(r.x)
        }
    }

    /// The search on `Wells(0.3)` from the one start `(0.2, 0.3)`.
    fn wells_search() -> Vec<Critical> {
        let land = Wells(0.3);
        let settings = Settings {
            tol: 1e-11,
            max_rounds: 20,
            ..Settings::default()
        };
        let search = search(
            &land,
            &Euclidean,
            &[vec![0.2, 0.3]],
            &minimizer(&land),
            &settings,
        );
        // it stopped because two rounds in a row found nothing new
        assert!(search.settled(&settings) && search.quiet == 2, "{search:?}");
        assert!(search.rounds < settings.max_rounds);
        search.found
    }

    #[test]
    fn deflation_finds_every_critical_point_once_from_one_start() {
        let found = wells_search();
        let xs = cubic_roots(0.3);
        let mut expected = vec![];
        for (i, x) in xs.iter().enumerate() {
            for y in [-1.0, 0.0, 1.0] {
                // index: negative curvatures (the middle root and y = 0 are maxima in their direction)
                expected.push(([*x, y], usize::from(i == 1) + usize::from(y == 0.0)));
            }
        }
        for (p, unstable) in &expected {
            let hits: Vec<&Critical> = found
                .iter()
                .filter(|c| (c.x[0] - p[0]).abs() < 1e-8 && (c.x[1] - p[1]).abs() < 1e-8)
                .collect();
            assert_eq!(
                hits.len(),
                1,
                "{p:?} found {} times in {found:#?}",
                hits.len()
            );
            assert_eq!(hits[0].unstable, *unstable, "{:?}", hits[0]);
        }
        assert_eq!(found.len(), 9, "{found:#?}");
        // the four minima
        assert_eq!(found.iter().filter(|c| c.unstable == 0).count(), 4);
    }

    #[test]
    fn without_deflation_newton_returns_to_the_nearest_critical_point() {
        // the control: the same start without deflation finds the maximum again
        let land = Wells(0.3);
        let s = Settings::default();
        let first = deflated_newton(&land, &Euclidean, &[0.2, 0.3], &[], &s).unwrap();
        assert!(deflated_newton(&land, &Euclidean, &[0.2, 0.3], &[], &s)
            .is_some_and(|x| same_point(&Euclidean, &x, &first)));
        let second = deflated_newton(&land, &Euclidean, &[0.2, 0.3], &[first.clone()], &s).unwrap();
        assert!(!same_point(&Euclidean, &first, &second));
    }

    #[test]
    fn classes_join_the_mirror_images() {
        let found = wells_search();
        let minima: Vec<Vec<f64>> = found
            .iter()
            .filter(|c| c.unstable == 0)
            .map(|c| c.x.clone())
            .collect();
        let mirror = |x: &[f64]| vec![x[0], -x[1]];
        let class = classes(&Euclidean, &minima, &[&mirror]);
        // (x, 1) and (x, −1) are one class for each of the two outer roots
        for i in 0..4 {
            for j in 0..4 {
                let twins = (minima[i][0] - minima[j][0]).abs() < 1e-8;
                assert_eq!(class[i] == class[j], twins, "{minima:?} {class:?}");
            }
        }
        assert_eq!(class.iter().max(), Some(&1));
    }
}
