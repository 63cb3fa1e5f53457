//! Vector helpers on `&[f64]`, and the L-BFGS two-loop recursion for any inner
//! product (the endpoint finder's and the band's).

use std::collections::VecDeque;

/// Euclidean dot product of two vectors.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Euclidean norm of a vector.
pub fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// `a + s b`.
pub fn axpy(a: &[f64], s: f64, b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + s * y).collect()
}

/// The two-loop recursion (Nocedal & Wright, Algorithm 7.4): `H q` for the
/// L-BFGS inverse-Hessian approximation of the correction `pairs` `(s, y)`
/// (oldest first) in the inner product `dot`, with `initial` applying the
/// initial inverse Hessian (to the vector after the first loop).
pub fn two_loop(
    pairs: &VecDeque<(Vec<f64>, Vec<f64>)>,
    q: &[f64],
    dot: impl Fn(&[f64], &[f64]) -> f64,
    initial: impl FnOnce(Vec<f64>) -> Vec<f64>,
) -> Vec<f64> {
    let mut q = q.to_vec();
    let mut alphas = Vec::with_capacity(pairs.len());
    first_loop(pairs, &mut q, &dot, &mut alphas);
    let mut q = initial(q);
    second_loop(pairs, &mut q, &dot, &alphas);
    q
}

/// [`two_loop`] in place: `q` becomes `H q`, with `initial` applying the
/// initial inverse Hessian in place and `alphas` for the first loop's
/// coefficients (no allocation where it has room for one per pair).
pub fn two_loop_in_place(
    pairs: &VecDeque<(Vec<f64>, Vec<f64>)>,
    q: &mut [f64],
    dot: impl Fn(&[f64], &[f64]) -> f64,
    initial: impl FnOnce(&mut [f64]),
    alphas: &mut Vec<f64>,
) {
    alphas.clear();
    first_loop(pairs, q, &dot, alphas);
    initial(q);
    second_loop(pairs, q, &dot, alphas);
}

/// The two-loop recursion's first loop (newest pair first), its coefficients
/// pushed onto `alphas`.
fn first_loop(
    pairs: &VecDeque<(Vec<f64>, Vec<f64>)>,
    q: &mut [f64],
    dot: &impl Fn(&[f64], &[f64]) -> f64,
    alphas: &mut Vec<f64>,
) {
    for (s, y) in pairs.iter().rev() {
        let a = dot(s, q) / dot(y, s);
        q.iter_mut().zip(y).for_each(|(qi, yi)| *qi -= a * yi);
        alphas.push(a);
    }
}

/// The two-loop recursion's second loop (oldest pair first), with the first
/// loop's `alphas` (newest first).
fn second_loop(
    pairs: &VecDeque<(Vec<f64>, Vec<f64>)>,
    q: &mut [f64],
    dot: &impl Fn(&[f64], &[f64]) -> f64,
    alphas: &[f64],
) {
    for ((s, y), a) in pairs.iter().zip(alphas.iter().rev()) {
        let b = dot(y, q) / dot(y, s);
        q.iter_mut().zip(s).for_each(|(qi, si)| *qi += (a - b) * si);
    }
}
