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

/// Kronrod nodes on `[0, 1]` of the 15-point Gauss–Kronrod rule (and their mirror
/// images); the odd-indexed ones are the 7-point Gauss nodes.
const XGK: [f64; 8] = [
    0.991455371120812639206854697526329,
    0.949107912342758524526189684047851,
    0.864864423359769072789712788640926,
    0.741531185599394439863864773280788,
    0.586087235467691130294144845693013,
    0.405845151377397166906606412076961,
    0.207784955007898467600689403773245,
    0.0,
];
const WGK: [f64; 8] = [
    0.022935322010529224963732008058970,
    0.063092092629978553290700663189204,
    0.104790010322250183839876322541518,
    0.140653259715525918745189590510238,
    0.169004726639267902826583426598550,
    0.190350578064785409913256402421014,
    0.204432940075298892414161999234649,
    0.209482141084727828012999174891714,
];
const WG: [f64; 4] = [
    0.129484966168869693270611432679082,
    0.279705391489276667901467771423780,
    0.381830050505118944950369775488975,
    0.417959183673469387755102040816327,
];

/// The 15-point Kronrod estimate of `∫_a^b f` and its difference from the 7-point Gauss one.
fn kronrod(f: &mut impl FnMut(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
    let fc = f(c);
    let (mut k, mut g) = (WGK[7] * fc, WG[3] * fc);
    for i in 0..7 {
        let pair = f(c - h * XGK[i]) + f(c + h * XGK[i]);
        k += WGK[i] * pair;
        if i % 2 == 1 {
            g += WG[i / 2] * pair;
        }
    }
    (k * h, (k - g).abs() * h)
}

/// `∫_a^b f` by globally adaptive Gauss–Kronrod (7/15) quadrature: the piece with
/// the largest error estimate is bisected until the estimates sum to at most `tol`.
/// Gives `None` if that takes more than [`MAX_PIECES`] pieces or `f` is not finite.
pub fn adaptive(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, tol: f64) -> Option<f64> {
    if a == b {
        return Some(0.0);
    }
    let (v, e) = kronrod(&mut f, a, b);
    let mut pieces = vec![(a, b, v, e)];
    loop {
        if pieces.iter().any(|p| !p.2.is_finite() || !p.3.is_finite()) {
            return None;
        }
        if pieces.iter().map(|p| p.3).sum::<f64>() <= tol {
            return Some(pieces.iter().map(|p| p.2).sum());
        }
        if pieces.len() >= MAX_PIECES {
            return None;
        }
        #[allow(
            clippy::expect_used,
            reason = "the pieces start as one and are only split"
        )]
        let worst = (0..pieces.len())
            .max_by(|&i, &j| pieces[i].3.total_cmp(&pieces[j].3))
            .expect("non-empty");
        let (lo, hi, _, _) = pieces.swap_remove(worst);
        let mid = 0.5 * (lo + hi);
        for (l, h) in [(lo, mid), (mid, hi)] {
            let (v, e) = kronrod(&mut f, l, h);
            pieces.push((l, h, v, e));
        }
    }
}

/// Most pieces [`adaptive`] makes before it gives up.
pub const MAX_PIECES: usize = 1000;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adaptive_rule_meets_its_tolerance_on_smooth_and_peaked_integrands() {
        let exact = 1.0f64.exp() - 1.0;
        let got = adaptive(f64::exp, 0.0, 1.0, 1e-13).unwrap();
        assert!((got - exact).abs() < 1e-13);
        // a near-singular integrand √(1 − x²) on [0, 1): π/4
        let got = adaptive(|x| (1.0 - x * x).max(0.0).sqrt(), 0.0, 1.0, 1e-10).unwrap();
        assert!((got - std::f64::consts::FRAC_PI_4).abs() < 1e-9);
        assert!(adaptive(|x| 1.0 / x, 0.0, 1.0, 1e-10).is_none());
    }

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
