//! Periodic B-spline bases on `[0, period)` with uniform knots (the `u`
//! direction of a surface, around the cell), tabulated at Gauss–Legendre
//! points of every span: `n` coefficients of degree `p`, basis function `i`
//! supported on `[i h, (i + p + 1) h]` modulo the period (`h = period / n`),
//! so that span `s = [s h, (s + 1) h]` sees the functions `s − p … s`
//! (modulo `n`). Every function is the same cardinal B-spline shifted by a
//! multiple of `h`: a cyclic shift of the coefficients by one is a shift of
//! the spline by `h`.

use crate::discretization::bspline::Knots;
use crate::numerics::gauss;

/// Uniform periodic knots: `n ≥ p + 1` coefficients of degree `p ≥ 1` on a
/// period `period > 0` (a length).
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicKnots {
    n: usize,
    degree: usize,
    period: f64,
    /// The uniform knots `(k − p) h`, `k = 0 ..= n + 2p`, as an open knot
    /// vector whose span `s + p` is the periodic span `s` (for the
    /// Cox–de Boor recurrences of [`Knots::basis_derivatives`]).
    extended: Knots,
}

impl PeriodicKnots {
    /// The uniform periodic knots; panics unless `p ≥ 1`, `n ≥ p + 1` and
    /// `period > 0` is finite (the scene's validation refuses the others by
    /// name before a basis is built).
    pub fn new(n: usize, p: usize, period: f64) -> Self {
        assert!(
            p >= 1 && n > p && period > 0.0 && period.is_finite(),
            "bad periodic knot request"
        );
        let h = period / n as f64;
        let knots = (0..=n + 2 * p).map(|k| (k as f64 - p as f64) * h).collect();
        PeriodicKnots {
            n,
            degree: p,
            period,
            extended: Knots { degree: p, knots },
        }
    }

    /// Number of coefficients (and of spans) `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Degree `p`.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The period (length).
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The knot spacing `h = period / n` (length).
    pub fn spacing(&self) -> f64 {
        self.period / self.n as f64
    }

    /// `u` wrapped into `[0, period)` and its span `s` (`s h ≤ u < (s + 1) h`).
    pub fn span(&self, u: f64) -> (usize, f64) {
        let u = u.rem_euclid(self.period);
        let s = ((u / self.spacing()) as usize).min(self.n - 1);
        (s, u)
    }

    /// The coefficient index of local function `a` (`0 ..= p`) of span `s`:
    /// `(s − p + a) mod n`.
    #[inline]
    pub fn index(&self, s: usize, a: usize) -> usize {
        (s + self.n - self.degree + a) % self.n
    }

    /// The span of `u` and the values, first and second derivatives there of
    /// its `p + 1` non-zero basis functions (local function `a` is
    /// coefficient [`PeriodicKnots::index`]`(s, a)`).
    pub fn basis_derivatives(&self, u: f64) -> (usize, [Vec<f64>; 3]) {
        let (s, u) = self.span(u);
        (s, self.extended.basis_derivatives(s + self.degree, u))
    }

    /// Value, first and second derivative at `u` of the spline with
    /// coefficients `coeffs` (length `n`).
    pub fn evaluate(&self, coeffs: &[f64], u: f64) -> [f64; 3] {
        let (s, d) = self.basis_derivatives(u);
        std::array::from_fn(|k| {
            d[k].iter()
                .enumerate()
                .map(|(a, b)| b * coeffs[self.index(s, a)])
                .sum()
        })
    }

    /// The Greville abscissae `(i + (p + 1)/2) h` (each function's centre),
    /// wrapped into `[0, period)`.
    pub fn greville(&self) -> Vec<f64> {
        let h = self.spacing();
        (0..self.n)
            .map(|i| ((i as f64 + 0.5 * (self.degree + 1) as f64) * h).rem_euclid(self.period))
            .collect()
    }

    /// The collocation matrix of the basis at the Greville abscissae moved
    /// by `shift` (length): entry `(i, j)` is function `j` at `g_i + shift`.
    fn collocation(&self, shift: f64) -> nalgebra::DMatrix<f64> {
        let mut a = nalgebra::DMatrix::<f64>::zeros(self.n, self.n);
        for (row, &u) in self.greville().iter().enumerate() {
            let (s, d) = self.basis_derivatives(u + shift);
            for (k, b) in d[0].iter().enumerate() {
                a[(row, self.index(s, k))] += b;
            }
        }
        a
    }

    /// The coefficients of the periodic spline that interpolates `f` at the
    /// Greville abscissae (a circulant system, solved densely: `n` is a few
    /// dozen), or `None` where rounding makes it singular: in exact arithmetic
    /// it never is (the symbol of the cardinal B-spline sampled at its centres
    /// has no zero on the unit circle).
    pub fn interpolate(&self, f: impl Fn(f64) -> f64) -> Option<Vec<f64>> {
        let rhs = nalgebra::DVector::from_iterator(self.n, self.greville().iter().map(|&u| f(u)));
        self.collocation(0.0)
            .lu()
            .solve(&rhs)
            .map(|c| c.iter().copied().collect())
    }

    /// The matrix `T` that maps a spline's coefficients `c` to those of the
    /// spline interpolating `u ↦ Σ c_j N_j(u + shift)` at the Greville
    /// abscissae (as [`PeriodicKnots::interpolate`] would, for every `c` at
    /// once), or `None` where rounding makes the collocation singular.
    pub fn shift_operator(&self, shift: f64) -> Option<nalgebra::DMatrix<f64>> {
        self.collocation(0.0).lu().solve(&self.collocation(shift))
    }
}

/// A periodic basis tabulated at `q` Gauss–Legendre points on each of its
/// `n` spans (point `k = s q + j` on span `s`).
#[derive(Clone, Debug)]
pub struct PeriodicBasis {
    pub knots: PeriodicKnots,
    /// Gauss points per span.
    pub q: usize,
    /// Parameter `u` of each point (length).
    pub u: Vec<f64>,
    /// Quadrature weight of each point (length: `Σ weight = period`).
    pub weight: Vec<f64>,
    /// The span of each point.
    pub span: Vec<usize>,
    /// `values[d][k (p + 1) + a]`: derivative `d` (0, 1, 2) of the span's
    /// local function `a` at point `k`.
    pub values: [Vec<f64>; 3],
}

impl PeriodicBasis {
    /// `knots` tabulated at `q ≥ 1` Gauss points per span. The rule is exact
    /// for piecewise polynomials of degree `2q − 1` on the spans: for `q ≥ p
    /// + 1`, for every product of two splines' derivatives.
    pub fn new(knots: PeriodicKnots, q: usize) -> Self {
        let (xg, wg) = gauss::legendre(q);
        let h = knots.spacing();
        let mut b = PeriodicBasis {
            knots,
            q,
            u: vec![],
            weight: vec![],
            span: vec![],
            values: [vec![], vec![], vec![]],
        };
        for s in 0..b.knots.n() {
            for (x, w) in xg.iter().zip(&wg) {
                let u = h * (s as f64 + 0.5 * (1.0 + x));
                b.u.push(u);
                b.weight.push(0.5 * h * w);
                b.span.push(s);
                let d = b.knots.extended.basis_derivatives(s + b.knots.degree(), u);
                for (values, dk) in b.values.iter_mut().zip(&d) {
                    values.extend_from_slice(dk);
                }
            }
        }
        b
    }

    /// Number of points.
    pub fn points(&self) -> usize {
        self.u.len()
    }

    /// Derivative `d` of the `p + 1` non-zero functions at point `k`.
    #[inline]
    pub fn at(&self, d: usize, k: usize) -> &[f64] {
        let m = self.knots.degree() + 1;
        &self.values[d][k * m..(k + 1) * m]
    }

    /// The coefficient index of local function `a` at point `k`.
    #[inline]
    pub fn index(&self, k: usize, a: usize) -> usize {
        self.knots.index(self.span[k], a)
    }

    /// The dense (circulant) Gram matrix of the `d`-th derivatives,
    /// `∫ N_i⁽ᵈ⁾ N_j⁽ᵈ⁾ du` over a period (length^(1−2d)), `n × n`
    /// row-major; exact for `q ≥ p + 1`.
    pub fn derivative_gram(&self, d: usize) -> Vec<f64> {
        let (n, m) = (self.knots.n(), self.knots.degree() + 1);
        let mut g = vec![0.0; n * n];
        for k in 0..self.points() {
            let nk = self.at(d, k);
            for a in 0..m {
                for b in 0..m {
                    g[self.index(k, a) * n + self.index(k, b)] += self.weight[k] * nk[a] * nk[b];
                }
            }
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Partition of unity and its derivatives; a cyclic shift of the
    /// coefficients by one is the spline shifted by `h`; the rule of `p + 1`
    /// points per span integrates a product of two splines as a rule of
    /// twice as many points does; interpolation reproduces a spline; the
    /// shift operator maps a spline to the interpolant of its moved copy.
    #[test]
    fn the_periodic_basis_is_shift_invariant_and_exact() {
        for (n, p) in [(4, 3), (7, 3), (12, 4), (9, 2)] {
            let knots = PeriodicKnots::new(n, p, 2.0 * std::f64::consts::PI * 1.3);
            let h = knots.spacing();
            let c: Vec<f64> = (0..n)
                .map(|i| (1.7 * i as f64).sin() + 0.1 * i as f64)
                .collect();
            let mut shifted = c.clone();
            shifted.rotate_right(1);
            for k in 0..40 {
                let u = 0.37 * k as f64 - 3.0;
                let (_, d) = knots.basis_derivatives(u);
                let sums: Vec<f64> = d.iter().map(|x| x.iter().sum()).collect();
                assert!(
                    (sums[0] - 1.0).abs() < 1e-14 && sums[1].abs() < 1e-12 && sums[2].abs() < 1e-11
                );
                let a = knots.evaluate(&shifted, u + h);
                let b = knots.evaluate(&c, u);
                for j in 0..3 {
                    assert!(
                        (a[j] - b[j]).abs() < 1e-12 * (1.0 + b[j].abs()),
                        "n {n} p {p}"
                    );
                }
            }
            let exact = PeriodicBasis::new(knots.clone(), p + 1);
            let fine = PeriodicBasis::new(knots.clone(), 2 * p + 2);
            for d in 0..3 {
                let (a, b) = (exact.derivative_gram(d), fine.derivative_gram(d));
                let scale = b.iter().fold(0.0_f64, |s, x| s.max(x.abs()));
                for (x, y) in a.iter().zip(&b) {
                    assert!((x - y).abs() < 1e-13 * scale);
                }
            }
            let back = knots.interpolate(|u| knots.evaluate(&c, u)[0]).unwrap();
            for (x, y) in back.iter().zip(&c) {
                assert!((x - y).abs() < 1e-12);
            }
            // the shift operator is the interpolation of the moved spline
            let turn = 0.37 * knots.spacing();
            let moved = knots
                .interpolate(|u| knots.evaluate(&c, u + turn)[0])
                .unwrap();
            let t = knots.shift_operator(turn).unwrap();
            let by_t = &t * nalgebra::DVector::from_column_slice(&c);
            for (x, y) in by_t.iter().zip(&moved) {
                assert!((x - y).abs() < 1e-12, "{x} vs {y}");
            }
        }
    }
}
