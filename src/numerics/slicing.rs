//! The negative part of the spectrum of a banded symmetric pencil `H v = λ M v`
//! (`M` positive definite) by spectrum slicing, without forming a dense matrix:
//! Sylvester inertia counts ([`SymBanded::count_below`]) bracket every negative
//! eigenvalue by bisection, inverse iteration with the banded LU factor of
//! `H − θM` at each bracket's midpoint gives its eigenvector (a block of them for a
//! cluster, Rayleigh quotient iteration for an isolated one), and a Rayleigh–Ritz
//! step on the vectors found cleans them up. Every factorization costs
//! `O(dim · kd²)`; there are about `log₂(|λ_min| / resolution) + 10 k` of them for
//! `k` negative eigenvalues. From the modes of a nearby pencil
//! ([`negative_modes_near`]) one inertia count and a Rayleigh quotient
//! iteration per mode usually do.

use crate::numerics::banded::{BandLu, SymBanded};
use crate::numerics::vector::dot;
use nalgebra::DMatrix;

/// Relative width (of `resolution + |λ|`) to which an isolated eigenvalue is
/// bracketed before inverse iteration.
const ISOLATED: f64 = 1e-2;

/// Relative width below which a bracket holding several eigenvalues is treated as
/// one cluster (a block of inverse iteration).
const CLUSTER: f64 = 1e-12;

/// Inverse-iteration steps per shift.
const STEPS: usize = 2;

/// Inverse-iteration steps per shift from a guess ([`negative_modes_near`]):
/// one more, since its shift is already close (a step is a solve; a shift is
/// a factorization, several times dearer).
const GUESS_STEPS: usize = 3;

/// Shifts (factorizations) per isolated eigenvalue at most: the midpoint, then
/// Rayleigh quotients.
const MAX_SHIFTS: usize = 4;

/// Relative residual `‖Hv − ρMv‖ / (‖Mv‖ (|ρ| + resolution))` at which the
/// Rayleigh quotient iteration of an isolated eigenvalue stops.
const RESIDUAL: f64 = 1e-11;

/// Relative residual (as for [`RESIDUAL`]) up to which the Ritz pairs refined
/// from guesses are accepted ([`negative_modes_near`]): about the worst that
/// the bisection leaves in a cluster, where no Rayleigh quotient iteration
/// follows (3e-10 in this module's tests).
const ACCEPT: f64 = 1e-9;

/// The LU factor of `H − θM`, with `θ` moved by a quarter of `width` (the
/// bracket's) where it is exactly an eigenvalue.
fn factor(h: &SymBanded, m: &SymBanded, mut theta: f64, width: f64) -> BandLu {
    loop {
        let mut shifted = h.clone();
        shifted.add_scaled(-theta, m);
        match shifted.lu() {
            Some(lu) => return lu,
            None => theta += 0.25 * width.max(f64::EPSILON * theta.abs()),
        }
    }
}

/// The eigenvalue resolution the callers of this module use for `H v = λ M v`:
/// `1e-12` of the largest diagonal ratio `|h_ii| / m_ii` (a bound on `|λ|_max`'s
/// order), at least `1e-12 · f64::MIN_POSITIVE`.
pub fn resolution(h: &SymBanded, m: &SymBanded) -> f64 {
    1e-12
        * (0..h.n())
            .map(|i| h.get(i, i).abs() / m.get(i, i))
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE)
}

/// One eigenpair of the pencil: `H v = λ M v`, `vᵀ M v = 1`.
#[derive(Clone, Debug)]
pub struct Mode {
    pub lambda: f64,
    pub v: Vec<f64>,
}

/// The count of eigenvalues of `H v = λ M v` below `theta`; a shift whose
/// factorization breaks down (a pivot overflows) is moved by `1e-9` of the scale:
/// the count is that of a point just as good.
fn count(h: &SymBanded, m: &SymBanded, theta: f64, resolution: f64) -> Option<usize> {
    h.count_below(m, theta)
        .or_else(|| h.count_below(m, theta + 1e-9 * (theta.abs() + resolution)))
}

/// A shift below every eigenvalue: `−resolution · 4^j` for the least `j` with no
/// eigenvalue below it.
fn lower_bound(h: &SymBanded, m: &SymBanded, resolution: f64) -> Option<f64> {
    let mut lo = -resolution;
    while count(h, m, lo, resolution)? > 0 {
        lo *= 4.0;
        if !lo.is_finite() {
            return None;
        }
    }
    Some(lo)
}

/// Every eigenpair of `H v = λ M v` with `λ < 0`, ascending, M-orthonormal.
/// `resolution` (> 0, units of `λ`) is the scale below which eigenvalue errors do
/// not matter to the caller: brackets are narrowed to `1e-2 (resolution + |λ|)`
/// before inverse iteration.
/// `None` if `H` or `M` has non-finite entries or no bracket is found.
pub fn negative_modes(h: &SymBanded, m: &SymBanded, resolution: f64) -> Option<Vec<Mode>> {
    negative_modes_near(h, m, resolution, &[])
}

/// Every eigenpair of `H v = λ M v` with `λ < 0`, as [`negative_modes`], from
/// `guess`: the negative modes of a nearby pencil (the same band image one
/// iteration before). Where there are as many negative eigenvalues as guesses,
/// each guess is refined by Rayleigh quotient iteration from its own vector
/// (and its Rayleigh quotient on this pencil where that is negative, else its
/// eigenvalue), without the bisection; the result is kept if every Ritz pair on
/// the refined vectors has a negative eigenvalue and a relative residual of at
/// most `ACCEPT` = 1e-9 (then they are the negative modes: there are exactly as
/// many). Otherwise, and without guesses, this is [`negative_modes`].
pub fn negative_modes_near(
    h: &SymBanded,
    m: &SymBanded,
    resolution: f64,
    guess: &[Mode],
) -> Option<Vec<Mode>> {
    assert!(resolution > 0.0, "negative_modes: resolution must be > 0");
    let k = count(h, m, 0.0, resolution)?;
    if k == 0 {
        return Some(vec![]);
    }
    let fits = guess.len() == k
        && guess
            .iter()
            .all(|g| g.lambda < 0.0 && g.lambda.is_finite() && g.v.len() == h.n());
    if fits {
        if let Some(modes) = refine_guesses(h, m, resolution, guess) {
            return Some(modes);
        }
    }
    let modes = modes_below(h, m, (0.0, k), k, resolution)?;
    Some(modes.into_iter().filter(|mode| mode.lambda < 0.0).collect())
}

/// The guesses of [`negative_modes_near`] refined one by one (each shift
/// within `λ < 0`), and the Ritz pairs on them; `None` unless every pair has
/// a negative eigenvalue and a relative residual of at most [`ACCEPT`].
fn refine_guesses(
    h: &SymBanded,
    m: &SymBanded,
    resolution: f64,
    guess: &[Mode],
) -> Option<Vec<Mode>> {
    let mut vectors: Vec<Vec<f64>> = vec![];
    for g in guess {
        let first = vectors.len();
        vectors.push(g.v.clone());
        orthonormalize(&mut vectors, first, &|x| norm_m(m, x), m)?;
        // the guess's Rayleigh quotient on this pencil is the better shift (its
        // error is quadratic in the vector's); a guess that is an eigenvector
        // already (an image that did not move) needs no factorization
        let (small, rho) = converged(h, m, &vectors[first], resolution);
        if small {
            continue;
        }
        let theta = if rho < 0.0 { rho } else { g.lambda };
        let width = ISOLATED * (resolution + theta.abs());
        let bracket = (f64::NEG_INFINITY, 0.0);
        let start = (theta, GUESS_STEPS);
        refine(h, m, &mut vectors, first, bracket, start, width, resolution)?;
    }
    let modes = rayleigh_ritz(h, m, &vectors)?;
    modes
        .iter()
        .all(|mode| mode.lambda < 0.0 && relative_residual(h, m, &mode.v, resolution).0 <= ACCEPT)
        .then_some(modes)
}

/// The `k` lowest eigenpairs of `H v = λ M v` (fewer if the dimension is smaller),
/// ascending, M-orthonormal, whatever their signs; `resolution` as for
/// [`negative_modes`].
pub fn lowest_modes(h: &SymBanded, m: &SymBanded, k: usize, resolution: f64) -> Option<Vec<Mode>> {
    assert!(resolution > 0.0, "lowest_modes: resolution must be > 0");
    let k = k.min(h.n());
    if k == 0 {
        return Some(vec![]);
    }
    let (mut hi, mut step) = (0.0, resolution);
    let mut below = count(h, m, hi, resolution)?;
    while below < k {
        hi += step;
        step *= 4.0;
        if !hi.is_finite() {
            return None;
        }
        below = count(h, m, hi, resolution)?;
    }
    let mut modes = modes_below(h, m, (hi, below), k, resolution)?;
    modes.truncate(k);
    Some(modes)
}

/// The largest eigenvalue of `H v = λ M v`, to `rel` relative (of `resolution +
/// |λ|`), by bisection on inertia counts. The bracket starts at the largest
/// diagonal ratio `h_ii / m_ii` (the Rayleigh quotient of a unit vector, so a
/// lower bound) and doubles its width until every eigenvalue lies below its top:
/// `O(log₂(λ_max / max h_ii/m_ii) + log₂(1/rel))` factorizations.
pub fn highest_eigenvalue(h: &SymBanded, m: &SymBanded, rel: f64, resolution: f64) -> Option<f64> {
    let n = h.n();
    let mut lo = (0..n)
        .map(|i| h.get(i, i) / m.get(i, i))
        .fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return None;
    }
    let mut step = lo.abs().max(resolution);
    let mut hi = lo + step;
    while count(h, m, hi, resolution)? < n {
        lo = hi;
        step *= 2.0;
        hi += step;
        if !hi.is_finite() {
            return None;
        }
    }
    while hi - lo > rel * (resolution + hi.abs()) {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if count(h, m, mid, resolution)? < n {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The eigenpairs of the `k` lowest eigenvalues (and of any cluster the `k`-th
/// belongs to) among those below `hi`, where `count_hi` eigenvalues lie below `hi`
/// (`k ≤ count_hi`): all Ritz pairs on the vectors found, ascending.
fn modes_below(
    h: &SymBanded,
    m: &SymBanded,
    (hi, count_hi): (f64, usize),
    k: usize,
    resolution: f64,
) -> Option<Vec<Mode>> {
    let count = |theta: f64| count(h, m, theta, resolution);
    let lo = lower_bound(h, m, resolution)?.min(hi - resolution);
    let mut open: Vec<(f64, f64, usize, usize)> = vec![(lo, hi, 0, count_hi)];
    let mut brackets = vec![];
    while let Some((a, b, ca, cb)) = open.pop() {
        if cb <= ca || ca >= k {
            continue;
        }
        let scale = resolution + a.abs().max(b.abs());
        let width = b - a;
        let mid = 0.5 * (a + b);
        if (cb - ca == 1 && width <= ISOLATED * scale)
            || width <= CLUSTER * scale
            || mid <= a
            || mid >= b
        {
            brackets.push((a, b, cb - ca));
            continue;
        }
        // Rounding can make the inertia counts of a nearly singular `H − θM`
        // non-monotone in θ; the count at the midpoint is kept between the ends'.
        let cm = count(mid)?.clamp(ca, cb);
        open.push((mid, b, cm, cb));
        open.push((a, mid, ca, cm));
    }
    let dim = h.n();
    let mut vectors: Vec<Vec<f64>> = vec![];
    for (a, b, size) in brackets {
        let first = vectors.len();
        vectors.extend((0..size).map(|j| start_vector(dim, first + j)));
        // from the bracket's midpoint, moving the shift within the bracket
        refine(
            h,
            m,
            &mut vectors,
            first,
            (a, b),
            (0.5 * (a + b), STEPS),
            b - a,
            resolution,
        )?;
    }
    rayleigh_ritz(h, m, &vectors)
}

/// The `M`-norm `√(xᵀMx)`.
fn norm_m(m: &SymBanded, x: &[f64]) -> f64 {
    dot(x, &m.mul_vec(x)).max(0.0).sqrt()
}

/// Whether the Rayleigh quotient `ρ = vᵀHv` of `v` (`vᵀMv = 1`) has a relative
/// residual `‖Hv − ρMv‖ / (‖Mv‖ (|ρ| + resolution))` of at most [`RESIDUAL`];
/// and `ρ`.
fn converged(h: &SymBanded, m: &SymBanded, v: &[f64], resolution: f64) -> (bool, f64) {
    let (residual, rho) = relative_residual(h, m, v, resolution);
    (residual <= RESIDUAL, rho)
}

/// The relative residual `‖Hv − ρMv‖ / (‖Mv‖ (|ρ| + resolution))` of `v`
/// (`vᵀMv = 1`) and its Rayleigh quotient `ρ = vᵀHv`.
fn relative_residual(h: &SymBanded, m: &SymBanded, v: &[f64], resolution: f64) -> (f64, f64) {
    let (hv, mv) = (h.mul_vec(v), m.mul_vec(v));
    let rho = dot(v, &hv);
    let residual: f64 = hv.iter().zip(&mv).map(|(x, y)| (x - rho * y).powi(2)).sum();
    (
        residual.sqrt() / (dot(&mv, &mv).sqrt() * (rho.abs() + resolution)),
        rho,
    )
}

/// Inverse iteration of `vectors[first..]` (M-orthonormal to the vectors
/// before them at every step) from the shift `theta` in the bracket `(a, b]`,
/// `steps` steps per shift: one shift for several vectors (a cluster); for one (an
/// isolated eigenvalue) the shift then moves to the Rayleigh quotient while
/// that stays in the bracket (Rayleigh quotient iteration, cubic near the
/// eigenvalue), at most [`MAX_SHIFTS`] shifts, until [`converged`]. A shift
/// that is an eigenvalue exactly is moved by a quarter of `width`. `None` if a
/// vector vanishes in the orthonormalization.
#[allow(clippy::too_many_arguments)]
fn refine(
    h: &SymBanded,
    m: &SymBanded,
    vectors: &mut Vec<Vec<f64>>,
    first: usize,
    (a, b): (f64, f64),
    (mut theta, steps): (f64, usize),
    width: f64,
    resolution: f64,
) -> Option<()> {
    let norm_m = |x: &[f64]| norm_m(m, x);
    let size = vectors.len() - first;
    for _ in 0..MAX_SHIFTS {
        let lu = factor(h, m, theta, width);
        let mut overflow = false;
        for _ in 0..steps {
            let solved: Vec<Vec<f64>> = vectors[first..]
                .iter()
                .map(|v| lu.solve(&m.mul_vec(v)))
                .collect();
            // a shift at an eigenvalue to rounding (a pivot of the size of
            // rounding errors) can overflow: the vectors are then kept
            overflow = solved.iter().flatten().any(|x| !x.is_finite());
            if overflow {
                break;
            }
            vectors.truncate(first);
            vectors.extend(solved);
            orthonormalize(vectors, first, &norm_m, m)?;
        }
        if overflow || size > 1 {
            break;
        }
        let (small, rho) = converged(h, m, &vectors[first], resolution);
        if small {
            break;
        }
        if rho > a && rho <= b {
            theta = rho;
        }
    }
    Some(())
}

/// A deterministic start vector, different for each index (a low-discrepancy
/// sequence), so that it is not orthogonal to any fixed mode in practice.
fn start_vector(dim: usize, index: usize) -> Vec<f64> {
    let golden = 0.618_033_988_749_894_9;
    (0..dim)
        .map(|i| ((i + 1) as f64 * golden * (index + 1) as f64 + 0.1 * index as f64).fract() - 0.5)
        .collect()
}

/// Modified Gram–Schmidt in `M` of `vectors[first..]` against all earlier ones and
/// each other; `None` if a vector vanishes (it lay in the span of the others).
fn orthonormalize(
    vectors: &mut [Vec<f64>],
    first: usize,
    norm_m: &dyn Fn(&[f64]) -> f64,
    m: &SymBanded,
) -> Option<()> {
    for j in first..vectors.len() {
        let (done, rest) = vectors.split_at_mut(j);
        let v = &mut rest[0];
        for _ in 0..2 {
            for u in done.iter() {
                let c = dot(&m.mul_vec(u), v);
                v.iter_mut().zip(u).for_each(|(x, y)| *x -= c * y);
            }
        }
        let mut n = norm_m(v);
        if n.is_infinite() {
            // inverse iteration at a shift that is an eigenvalue to rounding
            // grows a vector whose square overflows: scaled first
            let big = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            v.iter_mut().for_each(|x| *x /= big);
            n = norm_m(v);
        }
        if !(n > 0.0) || !n.is_finite() {
            return None;
        }
        v.iter_mut().for_each(|x| *x /= n);
    }
    Some(())
}

/// The Ritz pairs of `H v = λ M v` on the span of `vectors` (M-orthonormal),
/// ascending.
fn rayleigh_ritz(h: &SymBanded, m: &SymBanded, vectors: &[Vec<f64>]) -> Option<Vec<Mode>> {
    let k = vectors.len();
    let hv: Vec<Vec<f64>> = vectors.iter().map(|v| h.mul_vec(v)).collect();
    let mv: Vec<Vec<f64>> = vectors.iter().map(|v| m.mul_vec(v)).collect();
    let hk = DMatrix::from_fn(k, k, |i, j| {
        0.5 * (dot(&vectors[i], &hv[j]) + dot(&vectors[j], &hv[i]))
    });
    let mk = DMatrix::from_fn(k, k, |i, j| {
        0.5 * (dot(&vectors[i], &mv[j]) + dot(&vectors[j], &mv[i]))
    });
    let linv = mk.cholesky()?.l().try_inverse()?;
    let c = &linv * hk * linv.transpose();
    let eig = ((&c + c.transpose()) * 0.5).symmetric_eigen();
    let y = linv.transpose() * eig.eigenvectors;
    let mut modes: Vec<Mode> = (0..k)
        .map(|i| {
            let mut v = vec![0.0; h.n()];
            for (j, u) in vectors.iter().enumerate() {
                v.iter_mut().zip(u).for_each(|(x, b)| *x += y[(j, i)] * b);
            }
            Mode {
                lambda: eig.eigenvalues[i],
                v,
            }
        })
        .collect();
    modes.sort_by(|a, b| a.lambda.total_cmp(&b.lambda));
    Some(modes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tridiagonal SPD metric of dimension `n`.
    fn metric(n: usize) -> SymBanded {
        let mut m = SymBanded::zeros(n, 1);
        for i in 0..n {
            m.add(i, i, 2.0 + 0.1 * i as f64);
            if i + 1 < n {
                m.add(i, i + 1, 0.5);
            }
        }
        m
    }

    /// `M V diag(λ) Vᵀ M` restricted to the band `kd`, plus `M`-weighted noise
    /// inside the band: a banded pencil with eigenvalues near the prescribed ones.
    fn pencil(n: usize, kd: usize, lambdas: &[f64]) -> SymBanded {
        let mut h = SymBanded::zeros(n, kd);
        for i in 0..n {
            h.add(i, i, lambdas[i % lambdas.len()] * (1.0 + 0.01 * i as f64));
            for d in 1..=kd {
                if i + d < n {
                    h.add(i, i + d, 0.3 * ((i + 2 * d) as f64).sin());
                }
            }
        }
        h
    }

    /// The dense eigenpairs of the pencil, ascending.
    fn dense(h: &SymBanded, m: &SymBanded) -> (Vec<f64>, DMatrix<f64>) {
        let l = m.to_dense().cholesky().unwrap().l();
        let li = l.try_inverse().unwrap();
        let c = &li * h.to_dense() * li.transpose();
        let eig = ((&c + c.transpose()) * 0.5).symmetric_eigen();
        let v = li.transpose() * eig.eigenvectors;
        let mut order: Vec<usize> = (0..h.n()).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let values = order.iter().map(|&i| eig.eigenvalues[i]).collect();
        let vectors = DMatrix::from_fn(h.n(), h.n(), |r, c| v[(r, order[c])]);
        (values, vectors)
    }

    /// `negative_modes_near` finds the negative modes of the dense
    /// decomposition from guesses of a nearby pencil (one, several over eleven
    /// decades), from exact ones, and, falling back to the bisection, from
    /// guesses that do not fit: too few, too many, a vector that leads to a
    /// positive eigenvalue, a non-finite eigenvalue.
    #[test]
    fn negative_modes_from_guesses_are_the_dense_ones() {
        let n = 40;
        let m = metric(n);
        for lambdas in [
            vec![-2.0, 40.0, 40.0, 3.0, 9.0, 17.0, 6.0, 12.0],
            vec![-1e7, 5.0, -3.0, 2e3, -2.9, 1e2, -1e-4, 40.0, 8.0, 300.0],
        ] {
            let h = pencil(n, 3, &lambdas);
            let (values, vectors) = dense(&h, &m);
            let expect = values.iter().filter(|&&x| x < 0.0).count();
            // the pencil moved by 2 % (a band image one iteration before)
            let moved: Vec<f64> = lambdas.iter().map(|x| 1.02 * x).collect();
            let nearby = negative_modes(&pencil(n, 3, &moved), &m, 1.0).unwrap();
            let exact = negative_modes(&h, &m, 1.0).unwrap();
            let mut positive = exact.clone();
            positive[0].v = vectors.column(n - 1).iter().cloned().collect();
            let mut infinite = exact.clone();
            infinite[0].lambda = f64::NEG_INFINITY;
            let guesses = [
                nearby.clone(),
                exact.clone(),
                exact[..expect - 1].to_vec(),
                [exact.clone(), exact[..1].to_vec()].concat(),
                positive,
                infinite,
            ];
            // exact guesses, and a nearby isolated one, are refined without the
            // bisection (the nearby cluster of the second pencil may fall back);
            // the vector that leads to a positive eigenvalue is refused
            if expect == 1 {
                assert!(refine_guesses(&h, &m, 1.0, &guesses[0]).is_some());
            }
            assert!(
                refine_guesses(&h, &m, 1.0, &guesses[1]).is_some(),
                "{lambdas:?}"
            );
            assert!(
                refine_guesses(&h, &m, 1.0, &guesses[4]).is_none(),
                "{lambdas:?}"
            );
            for (case, guess) in guesses.iter().enumerate() {
                let modes = negative_modes_near(&h, &m, 1.0, guess).unwrap();
                assert_eq!(modes.len(), expect, "{lambdas:?}, guess {case}");
                for (i, mode) in modes.iter().enumerate() {
                    let scale = 1.0 + values[i].abs();
                    let err = (mode.lambda - values[i]).abs();
                    assert!(err < 1e-9 * scale, "guess {case}, mode {i}: {err:e}");
                    let u: Vec<f64> = vectors.column(i).iter().cloned().collect();
                    let overlap = dot(&u, &m.mul_vec(&mode.v)).abs();
                    assert!(overlap > 1.0 - 1e-8, "guess {case}, mode {i}: {overlap}");
                }
            }
        }
    }

    #[test]
    fn the_negative_modes_agree_with_the_dense_decomposition() {
        let n = 40;
        let m = metric(n);
        // none; one; several spread over eleven decades, with a near pair
        for lambdas in [
            vec![3.0, 50.0, 7.0],
            vec![-2.0, 40.0, 40.0, 3.0, 9.0, 17.0, 6.0, 12.0],
            vec![-1e7, 5.0, -3.0, 2e3, -2.9, 1e2, -1e-4, 40.0, 8.0, 300.0],
        ] {
            let h = pencil(n, 3, &lambdas);
            let (values, vectors) = dense(&h, &m);
            let expect = values.iter().filter(|&&x| x < 0.0).count();
            let modes = negative_modes(&h, &m, 1.0).unwrap();
            assert_eq!(modes.len(), expect, "{lambdas:?}");
            for (i, mode) in modes.iter().enumerate() {
                let scale = 1.0 + values[i].abs();
                assert!(
                    (mode.lambda - values[i]).abs() < 1e-9 * scale,
                    "{} vs {}",
                    mode.lambda,
                    values[i]
                );
                // the residual H v − λ M v and the normalization
                let (hv, mv) = (h.mul_vec(&mode.v), m.mul_vec(&mode.v));
                let r = hv
                    .iter()
                    .zip(&mv)
                    .map(|(a, b)| (a - mode.lambda * b).abs())
                    .fold(0.0, f64::max);
                assert!(r < 1e-8 * scale, "residual {r} at λ = {}", mode.lambda);
                assert!((dot(&mode.v, &mv) - 1.0).abs() < 1e-12);
                // the same line as the dense eigenvector
                let u: Vec<f64> = vectors.column(i).iter().cloned().collect();
                assert!(dot(&u, &m.mul_vec(&mode.v)).abs() > 1.0 - 1e-8);
            }
        }
    }

    #[test]
    fn the_lowest_modes_and_the_highest_eigenvalue_agree_with_the_dense_decomposition() {
        let n = 40;
        let m = metric(n);
        // positive definite (a small lowest eigenvalue), and indefinite
        for lambdas in [vec![3.0, 50.0, 0.01, 7.0], vec![-1e3, 5.0, -3.0, 2e3, 40.0]] {
            let h = pencil(n, 3, &lambdas);
            let (values, vectors) = dense(&h, &m);
            let modes = lowest_modes(&h, &m, 6, 1e-6).unwrap();
            assert_eq!(modes.len(), 6);
            for (i, mode) in modes.iter().enumerate() {
                let scale = 1.0 + values[i].abs();
                assert!(
                    (mode.lambda - values[i]).abs() < 1e-10 * scale,
                    "{} vs {}",
                    mode.lambda,
                    values[i]
                );
                let u: Vec<f64> = vectors.column(i).iter().cloned().collect();
                assert!(dot(&u, &m.mul_vec(&mode.v)).abs() > 1.0 - 1e-8, "mode {i}");
            }
            let top = highest_eigenvalue(&h, &m, 1e-9, 1e-6).unwrap();
            assert!(
                (top - values[n - 1]).abs() < 1e-8 * values[n - 1].abs(),
                "{top} vs {}",
                values[n - 1]
            );
        }
        // more modes than the dimension: all of them
        let h = pencil(5, 2, &[1.0, -2.0, 3.0]);
        assert_eq!(lowest_modes(&h, &metric(5), 9, 1e-6).unwrap().len(), 5);
    }

    /// A nearly diagonal pencil whose Rayleigh quotient is an eigenvalue to
    /// rounding: inverse iteration there grows the vector toward overflow (it
    /// reached 1e279 before the scaling in `orthonormalize`).
    #[test]
    fn a_shift_at_an_eigenvalue_to_rounding_does_not_overflow() {
        let mut m = SymBanded::zeros(2, 1);
        m.add(0, 0, 1.0);
        m.add(1, 1, 1.0);
        // the second: the pivot of the shifted factor is the 1e-304 coupling
        // (the solve overflowed to infinity before overflowing solves were kept)
        let x: f64 = 0.5752930996457584;
        for (diagonal, coupling) in [
            (
                [-0.0032149890979611406, 1.3322616703006795],
                2.208149817705026e-140,
            ),
            (
                [3.0 * x * x - 1.0, 1.0 + x * x],
                2.0 * x * 5.996513206813589e-305,
            ),
        ] {
            let mut h = SymBanded::zeros(2, 1);
            h.add(0, 0, diagonal[0]);
            h.add(0, 1, coupling);
            h.add(1, 1, diagonal[1]);
            for k in [1, 2] {
                let modes = lowest_modes(&h, &m, k, 1.3e-12).expect("the modes");
                assert_eq!(modes.len(), k);
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-13 * b.abs();
                assert!(close(modes[0].lambda, diagonal[0]), "{modes:?}");
                assert!((modes[0].v[0].abs() - 1.0).abs() < 1e-15, "{modes:?}");
                if k == 2 {
                    assert!(close(modes[1].lambda, diagonal[1]), "{modes:?}");
                }
            }
        }
    }
}
