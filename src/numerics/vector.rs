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
    for (s, y) in pairs.iter().rev() {
        let a = dot(s, &q) / dot(y, s);
        q.iter_mut().zip(y).for_each(|(qi, yi)| *qi -= a * yi);
        alphas.push(a);
    }
    let mut q = initial(q);
    for ((s, y), a) in pairs.iter().zip(alphas.into_iter().rev()) {
        let b = dot(y, &q) / dot(y, s);
        q.iter_mut().zip(s).for_each(|(qi, si)| *qi += (a - b) * si);
    }
    q
}
