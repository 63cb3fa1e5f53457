//! Gauss–Legendre quadrature on an interval.

/// Nodes and weights of the `q`-point Gauss–Legendre rule on `[-1, 1]`.
///
/// The rule integrates polynomials of degree `2q − 1` exactly. Nodes are the
/// roots of the Legendre polynomial `P_q`, found by Newton's method from
/// Chebyshev-like starting values and iterated until the update is below
/// `1e-15` (at most 100 steps; in practice 3–6).
pub fn legendre(q: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(q >= 1, "a Gauss rule needs at least one point");
    let mut nodes = vec![0.0; q];
    let mut weights = vec![0.0; q];
    for i in 0..q.div_ceil(2) {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (q as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (p, d) = legendre_and_derivative(q, x);
            dp = d;
            let dx = p / d;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        let (_, d) = legendre_and_derivative(q, x);
        dp = if d != 0.0 { d } else { dp };
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        nodes[i] = -x;
        nodes[q - 1 - i] = x;
        weights[i] = w;
        weights[q - 1 - i] = w;
    }
    if q % 2 == 1 {
        nodes[q / 2] = 0.0;
    }
    (nodes, weights)
}

/// `P_q(x)` and `P_q'(x)` by the three-term recurrence.
fn legendre_and_derivative(q: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=q {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    let p = if q == 0 { 1.0 } else { p1 };
    let pm1 = if q == 0 { 0.0 } else { p0 };
    let d = q as f64 * (x * p - pm1) / (x * x - 1.0);
    (p, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_polynomials_of_degree_2q_minus_1_exactly() {
        for q in 1..=10 {
            let (x, w) = legendre(q);
            for deg in 0..2 * q {
                let approx: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg as f64 + 1.0)
                };
                assert!(
                    (approx - exact).abs() < 1e-14,
                    "q={q} deg={deg}: {approx} vs {exact}"
                );
            }
            // and not degree 2q (for q >= 1 the rule is not exact there)
            let deg = 2 * q;
            let approx: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
            assert!((approx - 2.0 / (deg as f64 + 1.0)).abs() > 1e-6);
        }
    }
}
