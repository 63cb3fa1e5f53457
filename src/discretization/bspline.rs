//! Clamped B-spline bases on `[0, L]`, tabulated at Gauss–Legendre points.

use crate::numerics::banded::SymBanded;
use crate::numerics::gauss;

/// A clamped, uniform knot vector of degree `p` with `n` coefficients on `[0, length]`:
/// `p + 1` knots at each end and `n − p − 1` equally spaced interior knots, so that
/// there are `n − p` knot spans and the end values of a spline are its first and
/// last coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct Knots {
    pub degree: usize,
    pub knots: Vec<f64>,
}

impl Knots {
    /// Clamped uniform knots; needs `p ≥ 1`, `n ≥ p + 1`, `length > 0`.
    pub fn clamped(n: usize, p: usize, length: f64) -> Self {
        Knots::graded(n, p, length, 1.0)
    }

    /// Clamped knots graded toward both ends: the `n − p` span lengths grow
    /// geometrically from each end to the middle, where a span is `grading` times
    /// an end span (`grading ≥ 1`; `1` is uniform), symmetric about `length/2`.
    /// For resolving end layers (MODEL.md §4) at fixed `n`.
    pub fn graded(n: usize, p: usize, length: f64, grading: f64) -> Self {
        assert!(
            p >= 1 && n > p && length > 0.0 && grading >= 1.0 && grading.is_finite(),
            "bad knot vector request"
        );
        let spans = n - p;
        // Span k is r^min(k, spans − 1 − k) long (before scaling), with r chosen so
        // that the middle span (exponent (spans − 1)/2, rounded down) is `grading`.
        let middle = (spans - 1) / 2;
        let r = if middle == 0 {
            1.0
        } else {
            grading.powf(1.0 / middle as f64)
        };
        let widths: Vec<f64> = (0..spans)
            .map(|k| r.powi(k.min(spans - 1 - k) as i32))
            .collect();
        let total: f64 = widths.iter().sum();
        let mut knots = vec![0.0; p + 1];
        let mut at = 0.0;
        for w in &widths[..spans - 1] {
            at += w;
            knots.push(length * at / total);
        }
        knots.extend(std::iter::repeat_n(length, p + 1));
        Knots { degree: p, knots }
    }

    /// Clamped knots of degree `p` on `[0, length]` with the given interior knots
    /// (strictly increasing inside `(0, length)`): `interior.len() + p + 1`
    /// coefficients.
    pub fn from_interior(p: usize, length: f64, interior: &[f64]) -> Self {
        assert!(
            p >= 1
                && length > 0.0
                && interior.windows(2).all(|w| w[0] < w[1])
                && interior.iter().all(|&x| x > 0.0 && x < length),
            "bad interior knots"
        );
        let mut knots = vec![0.0; p + 1];
        knots.extend_from_slice(interior);
        knots.extend(std::iter::repeat_n(length, p + 1));
        Knots { degree: p, knots }
    }

    /// The interior knots (strictly between the clamped ends).
    pub fn interior(&self) -> &[f64] {
        &self.knots[self.degree + 1..self.knots.len() - self.degree - 1]
    }

    /// The knots that bisect the spans `spans` (indices `0 … spans() − 1`, span `k`
    /// being `[t_{p+k}, t_{p+k+1}]`), and the coefficients of the same splines on
    /// them (see [`Knots::insert`]).
    pub fn bisect(&self, spans: &[usize], coeffs: &[Vec<f64>]) -> (Knots, Vec<Vec<f64>>) {
        let p = self.degree;
        let mids: Vec<f64> = spans
            .iter()
            .map(|&k| 0.5 * (self.knots[p + k] + self.knots[p + k + 1]))
            .collect();
        self.insert(&mids, coeffs)
    }

    /// The knots with the interior knots `new` added (those already present, or
    /// outside `(0, L)`, are skipped), and the coefficients of the same splines on
    /// them: `coeffs[f]` is carried over exactly by knot insertion (Boehm 1980),
    /// so every spline is unchanged as a function.
    pub fn insert(&self, new: &[f64], coeffs: &[Vec<f64>]) -> (Knots, Vec<Vec<f64>>) {
        let mut knots = self.clone();
        let mut coeffs = coeffs.to_vec();
        let mut new: Vec<f64> = new
            .iter()
            .copied()
            .filter(|&x| x > 0.0 && x < self.length() && !self.interior().contains(&x))
            .collect();
        new.sort_by(f64::total_cmp);
        new.dedup();
        for x in new {
            let s = knots.span(x);
            for c in coeffs.iter_mut() {
                *c = knots.insert_coefficients(s, x, c);
            }
            knots.knots.insert(s + 1, x);
        }
        (knots, coeffs)
    }

    /// The coefficients after inserting the knot `x` into span `s`
    /// (`t_s ≤ x < t_{s+1}`): `Q_i = (1 − α_i) P_{i−1} + α_i P_i` with
    /// `α_i = (x − t_i)/(t_{i+p} − t_i)` for `s − p < i ≤ s`.
    fn insert_coefficients(&self, s: usize, x: f64, c: &[f64]) -> Vec<f64> {
        let p = self.degree;
        let t = &self.knots;
        (0..=c.len())
            .map(|i| {
                if i + p <= s {
                    c[i]
                } else if i > s {
                    c[i - 1]
                } else {
                    let a = (x - t[i]) / (t[i + p] - t[i]);
                    (1.0 - a) * c[i - 1] + a * c[i]
                }
            })
            .collect()
    }

    /// Number of coefficients (basis functions).
    pub fn n(&self) -> usize {
        self.knots.len() - self.degree - 1
    }

    /// Number of non-empty knot spans.
    pub fn spans(&self) -> usize {
        self.n() - self.degree
    }

    /// The length of the parameter interval.
    pub fn length(&self) -> f64 {
        self.knots[self.knots.len() - 1]
    }

    /// Index `s` with `knots[s] ≤ t < knots[s+1]` (the last span for `t = length`).
    pub fn span(&self, t: f64) -> usize {
        let p = self.degree;
        let n = self.n();
        if t >= self.knots[n] {
            return n - 1;
        }
        if t <= self.knots[p] {
            return p;
        }
        let (mut lo, mut hi) = (p, n);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if t < self.knots[mid] {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        lo
    }

    /// Greville abscissae `(t_{i+1} + … + t_{i+p}) / p`: interpolating a function at
    /// these points reproduces linear functions exactly.
    pub fn greville(&self) -> Vec<f64> {
        let p = self.degree;
        (0..self.n())
            .map(|i| self.knots[i + 1..=i + p].iter().sum::<f64>() / p as f64)
            .collect()
    }

    /// The coefficients of the spline that interpolates `f` at the Greville abscissae
    /// (well posed by the Schoenberg–Whitney condition; error `O(h^{p+1})` in value
    /// and `O(h^p)` in slope for smooth `f`, where taking `f(greville)` as the
    /// coefficients is only `O(h²)`; that is the fallback where rounding breaks
    /// the factorization of the normal equations).
    pub fn interpolate(&self, f: impl Fn(f64) -> f64) -> Vec<f64> {
        // The collocation matrix `A` (row i: the basis at the i-th abscissa) has
        // p + 1 entries per row within a band of width p; the normal equations
        // `AᵀA c = Aᵀf` keep a band of half-width p and are solved by banded
        // Cholesky in O(n p²) (A is well conditioned at the Greville abscissae).
        let g = self.greville();
        let (n, p) = (self.n(), self.degree);
        let rows: Vec<(usize, Vec<f64>)> = g
            .iter()
            .map(|&t| {
                let s = self.span(t);
                (s - p, self.basis_derivatives(s, t)[0].clone())
            })
            .collect();
        let mut normal = SymBanded::zeros(n, p);
        let mut rhs = vec![0.0; n];
        for ((first, b), &t) in rows.iter().zip(&g) {
            let value = f(t);
            for (k, bk) in b.iter().enumerate() {
                rhs[first + k] += bk * value;
                for (l, bl) in b.iter().enumerate().skip(k) {
                    normal.add(first + k, first + l, bk * bl);
                }
            }
        }
        match normal.cholesky() {
            Some(factor) => factor.solve(&rhs),
            // non-singular in exact arithmetic (Schoenberg–Whitney); where
            // rounding breaks the factorization (knots graded beyond reason),
            // the values at the abscissae, second-order accurate
            None => g.iter().map(|&t| f(t)).collect(),
        }
    }

    /// Values and first and second derivatives at `t` of the `p + 1` basis functions
    /// that are non-zero on span `s` (functions `s − p … s`), by the recurrences of
    /// Piegl & Tiller, *The NURBS Book*, Algorithm A2.3.
    pub fn basis_derivatives(&self, s: usize, t: f64) -> [Vec<f64>; 3] {
        let p = self.degree;
        let u = &self.knots;
        let mut ndu = vec![vec![0.0; p + 1]; p + 1];
        let mut left = vec![0.0; p + 1];
        let mut right = vec![0.0; p + 1];
        ndu[0][0] = 1.0;
        for j in 1..=p {
            left[j] = t - u[s + 1 - j];
            right[j] = u[s + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                ndu[j][r] = right[r + 1] + left[j - r];
                let temp = ndu[r][j - 1] / ndu[j][r];
                ndu[r][j] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            ndu[j][j] = saved;
        }
        let nd = 2.min(p);
        let mut ders = [vec![0.0; p + 1], vec![0.0; p + 1], vec![0.0; p + 1]];
        for j in 0..=p {
            ders[0][j] = ndu[j][p];
        }
        let mut a = [vec![0.0; p + 1], vec![0.0; p + 1]];
        for r in 0..=p {
            let (mut s1, mut s2) = (0usize, 1usize);
            a[0][0] = 1.0;
            for k in 1..=nd {
                let mut d = 0.0;
                let rk = r as isize - k as isize;
                let pk = p - k;
                if r >= k {
                    a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                    d = a[s2][0] * ndu[rk as usize][pk];
                }
                let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
                let j2 = if r as isize - 1 <= pk as isize {
                    k - 1
                } else {
                    p - r
                };
                for j in j1..=j2 {
                    let idx = (rk + j as isize) as usize;
                    a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                    d += a[s2][j] * ndu[idx][pk];
                }
                if r <= pk {
                    a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                    d += a[s2][k] * ndu[r][pk];
                }
                ders[k][r] = d;
                std::mem::swap(&mut s1, &mut s2);
            }
        }
        let mut factor = p as f64;
        for (k, row) in ders.iter_mut().enumerate().skip(1).take(nd) {
            for x in row.iter_mut() {
                *x *= factor;
            }
            factor *= (p - k) as f64;
        }
        ders
    }

    /// Value, first and second derivative of the spline with `coeffs` at `t`.
    pub fn evaluate(&self, coeffs: &[f64], t: f64) -> [f64; 3] {
        self.evaluate_fields([coeffs], t)[0]
    }

    /// [`Knots::evaluate`] for `F` splines on these knots at once (the basis is
    /// computed once): `[value, first, second derivative]` of each.
    pub fn evaluate_fields<const F: usize>(&self, coeffs: [&[f64]; F], t: f64) -> [[f64; 3]; F] {
        let s = self.span(t);
        let d = self.basis_derivatives(s, t);
        let first = s - self.degree;
        coeffs.map(|c| {
            std::array::from_fn(|k| d[k].iter().enumerate().map(|(a, b)| b * c[first + a]).sum())
        })
    }
}

/// The basis and its first two derivatives tabulated at given parameters (a
/// shape's sample points): fields on the same knots are evaluated there as
/// dot products, with no basis evaluation per field or per shape.
#[derive(Clone, Debug)]
pub struct Table {
    /// The parameters.
    pub t: Vec<f64>,
    /// Index of the first of the `p + 1` non-zero basis functions at each.
    first: Vec<usize>,
    /// `values[d][i * (p+1) + a]`: derivative `d` of basis function
    /// `first[i] + a` at `t[i]`.
    values: [Vec<f64>; 3],
    width: usize,
}

impl Knots {
    /// The basis tabulated at the parameters `ts` (each in `[0, length]`).
    pub fn tabulate(&self, ts: &[f64]) -> Table {
        let width = self.degree + 1;
        let mut table = Table {
            t: ts.to_vec(),
            first: Vec::with_capacity(ts.len()),
            values: std::array::from_fn(|_| Vec::with_capacity(ts.len() * width)),
            width,
        };
        for &t in ts {
            let s = self.span(t);
            table.first.push(s - self.degree);
            let d = self.basis_derivatives(s, t);
            for k in 0..3 {
                table.values[k].extend_from_slice(&d[k]);
            }
        }
        table
    }
}

impl Table {
    /// `[value, first, second derivative]` of each field with coefficients
    /// `coeffs` (on the tabulated knots) at the `i`-th parameter: the same
    /// sums as [`Knots::evaluate_fields`].
    pub fn fields<const F: usize>(&self, coeffs: [&[f64]; F], i: usize) -> [[f64; 3]; F] {
        let (first, w) = (self.first[i], self.width);
        coeffs.map(|c| {
            std::array::from_fn(|k| {
                self.values[k][i * w..(i + 1) * w]
                    .iter()
                    .enumerate()
                    .map(|(a, b)| b * c[first + a])
                    .sum()
            })
        })
    }
}

/// The basis tabulated at the Gauss points of every knot span: what the energy
/// quadrature needs, computed once per discretization.
#[derive(Clone, Debug)]
pub struct Basis {
    pub knots: Knots,
    /// Gauss points per span.
    pub q: usize,
    /// Parameter `v` of each quadrature point.
    pub v: Vec<f64>,
    /// Quadrature weight of each point (includes the span's half-length), so that
    /// `Σ weight · f(v) ≈ ∫₀^L f dv`.
    pub weight: Vec<f64>,
    /// Index of the first of the `p + 1` non-zero basis functions at each point.
    pub first: Vec<usize>,
    /// `values[d][k * (p+1) + a]`: derivative `d` (0, 1, 2) of basis function
    /// `first[k] + a` at point `k`.
    pub values: [Vec<f64>; 3],
}

impl Basis {
    /// Tabulate `knots` at `q` Gauss–Legendre points per span.
    pub fn new(knots: Knots, q: usize) -> Self {
        let (xg, wg) = gauss::legendre(q);
        let p = knots.degree;
        let mut b = Basis {
            q,
            v: vec![],
            weight: vec![],
            first: vec![],
            values: [vec![], vec![], vec![]],
            knots,
        };
        for s in p..p + b.knots.spans() {
            let (a, c) = (b.knots.knots[s], b.knots.knots[s + 1]);
            let half = 0.5 * (c - a);
            for (x, w) in xg.iter().zip(&wg) {
                let t = a + half * (1.0 + x);
                b.v.push(t);
                b.weight.push(w * half);
                b.first.push(s - p);
                let d = b.knots.basis_derivatives(s, t);
                for k in 0..3 {
                    b.values[k].extend_from_slice(&d[k]);
                }
            }
        }
        b
    }

    /// Degree `p`.
    pub fn degree(&self) -> usize {
        self.knots.degree
    }

    /// Number of coefficients `n`.
    pub fn n(&self) -> usize {
        self.knots.n()
    }

    /// Number of quadrature points.
    pub fn points(&self) -> usize {
        self.v.len()
    }

    /// Derivative `d` of the `p + 1` non-zero basis functions at point `k`.
    #[inline]
    pub fn at(&self, d: usize, k: usize) -> &[f64] {
        let m = self.degree() + 1;
        &self.values[d][k * m..(k + 1) * m]
    }

    /// The Gram (mass) matrix `M_ij = ∫₀^L N_i N_j dv`, banded with half-bandwidth `p`.
    /// The rule is exact when `q ≥ p + 1` (the integrand has degree `2p`).
    pub fn gram(&self) -> SymBanded {
        self.derivative_gram(0)
    }

    /// The Gram matrix of the `d`-th derivatives (`d ≤ 2`), `∫₀^L N_i⁽ᵈ⁾ N_j⁽ᵈ⁾ dv`
    /// (units: length^(1−2d)), banded with half-bandwidth `p`; exact when `q ≥ p + 1`.
    pub fn derivative_gram(&self, d: usize) -> SymBanded {
        let p = self.degree();
        let mut m = SymBanded::zeros(self.n(), p);
        for k in 0..self.points() {
            let nk = self.at(d, k);
            for a in 0..=p {
                for b in a..=p {
                    m.add(
                        self.first[k] + a,
                        self.first[k] + b,
                        self.weight[k] * nk[a] * nk[b],
                    );
                }
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn basis() -> Basis {
        Basis::new(Knots::clamped(9, 3, 2.5), 4)
    }

    #[test]
    fn bisection_keeps_every_spline_and_its_derivatives() {
        let kn = Knots::graded(12, 3, 2.0, 4.0);
        let c: Vec<f64> = (0..12)
            .map(|i| (0.7 * i as f64).sin() + 0.1 * i as f64)
            .collect();
        let (fine, fc) = kn.bisect(&[0, 3, 8, 3], std::slice::from_ref(&c));
        assert_eq!(fine.n(), 15);
        assert_eq!(fine.spans(), kn.spans() + 3);
        assert!(fine.knots.windows(2).all(|w| w[0] <= w[1]));
        for i in 0..=40 {
            let t = 2.0 * i as f64 / 40.0;
            let (a, b) = (kn.evaluate(&c, t), fine.evaluate(&fc[0], t));
            for d in 0..3 {
                assert!(
                    (a[d] - b[d]).abs() < 1e-12 * (1.0 + a[d].abs()),
                    "t = {t}, d = {d}: {a:?} {b:?}"
                );
            }
        }
    }

    #[test]
    fn partition_of_unity_and_derivatives_sum_to_zero() {
        let b = basis();
        for k in 0..b.points() {
            assert!((b.at(0, k).iter().sum::<f64>() - 1.0).abs() < 1e-14);
            assert!(b.at(1, k).iter().sum::<f64>().abs() < 1e-12);
            assert!(b.at(2, k).iter().sum::<f64>().abs() < 1e-10);
        }
    }

    #[test]
    fn derivatives_match_finite_differences_of_values() {
        let kn = Knots::clamped(11, 4, 3.0);
        let coeffs: Vec<f64> = (0..11)
            .map(|i| ((i * 7) % 5) as f64 - 1.3 * i as f64)
            .collect();
        for &t in &[0.1, 0.77, 1.5, 2.2, 2.9] {
            let h = 1e-5;
            let [f, d1, d2] = kn.evaluate(&coeffs, t);
            let fp = kn.evaluate(&coeffs, t + h)[0];
            let fm = kn.evaluate(&coeffs, t - h)[0];
            assert!((d1 - (fp - fm) / (2.0 * h)).abs() < 1e-7 * (1.0 + d1.abs()));
            assert!((d2 - (fp - 2.0 * f + fm) / (h * h)).abs() < 1e-3 * (1.0 + d2.abs()));
        }
    }

    #[test]
    fn greville_interpolation_reproduces_linear_functions_and_ends() {
        let kn = Knots::clamped(10, 3, 4.0);
        let g = kn.greville();
        let coeffs: Vec<f64> = g.iter().map(|v| 2.0 - 0.5 * v).collect();
        for &t in &[0.0, 0.3, 1.9, 3.99, 4.0] {
            let [f, d1, d2] = kn.evaluate(&coeffs, t);
            assert!((f - (2.0 - 0.5 * t)).abs() < 1e-13);
            assert!((d1 + 0.5).abs() < 1e-12);
            assert!(d2.abs() < 1e-10);
        }
        assert_eq!(kn.evaluate(&coeffs, 0.0)[0], coeffs[0]);
        assert!((kn.evaluate(&coeffs, 4.0)[0] - coeffs[9]).abs() < 1e-15);
    }

    #[test]
    fn greville_collocation_reproduces_cubics_and_converges_at_order_four() {
        let kn = Knots::clamped(12, 3, 2.0);
        let cubic = |t: f64| 1.0 - 2.0 * t + 0.7 * t * t - 0.3 * t * t * t;
        let c = kn.interpolate(cubic);
        for &t in &[0.0, 0.13, 0.9, 1.77, 2.0] {
            assert!((kn.evaluate(&c, t)[0] - cubic(t)).abs() < 1e-12);
        }
        // a smooth non-polynomial: the largest error falls like h⁴ (slope like h³)
        let f = |t: f64| (3.0 * t).sin();
        let errors = |n: usize| {
            let kn = Knots::clamped(n, 3, 1.0);
            let c = kn.interpolate(f);
            (0..=1000).fold((0.0f64, 0.0f64), |(e0, e1), i| {
                let t = i as f64 / 1000.0;
                let [v, d, _] = kn.evaluate(&c, t);
                (
                    e0.max((v - f(t)).abs()),
                    e1.max((d - 3.0 * (3.0 * t).cos()).abs()),
                )
            })
        };
        let (coarse, fine) = (errors(19), errors(35)); // 16 and 32 spans
        let order = |a: f64, b: f64| (a / b).log2();
        println!(
            "value order {:.2}, slope order {:.2}",
            order(coarse.0, fine.0),
            order(coarse.1, fine.1)
        );
        assert!(order(coarse.0, fine.0) > 3.5, "{coarse:?} {fine:?}");
        assert!(order(coarse.1, fine.1) > 2.5, "{coarse:?} {fine:?}");
    }

    #[test]
    fn gram_matrix_integrates_products() {
        let b = basis();
        let m = b.gram();
        // Σ_ij M_ij = ∫ 1 dv = L, and c^T M c = ∫ f² for f = v (Greville coefficients)
        let ones = vec![1.0; b.n()];
        let total: f64 = m.mul_vec(&ones).iter().sum();
        assert!((total - 2.5).abs() < 1e-13);
        let g = b.knots.greville();
        let mg = m.mul_vec(&g);
        let int_v2: f64 = g.iter().zip(&mg).map(|(a, b)| a * b).sum();
        assert!((int_v2 - 2.5f64.powi(3) / 3.0).abs() < 1e-12);
    }

    #[test]
    fn derivative_grams_integrate_products_of_derivatives() {
        // f = v² is in the cubic spline space, so its interpolant is exact:
        // ∫ f'² = 4L³/3 and ∫ f''² = 4L.
        let b = basis();
        let c = b.knots.interpolate(|v| v * v);
        let quadratic =
            |m: &SymBanded| -> f64 { c.iter().zip(&m.mul_vec(&c)).map(|(a, b)| a * b).sum() };
        let l = 2.5f64;
        assert!((quadratic(&b.derivative_gram(1)) - 4.0 * l.powi(3) / 3.0).abs() < 1e-11);
        assert!((quadratic(&b.derivative_gram(2)) - 4.0 * l).abs() < 1e-11);
        // Constants and linear functions have no second derivative.
        let g = b.knots.greville();
        let m2 = b.derivative_gram(2);
        assert!(m2.mul_vec(&g).iter().all(|x| x.abs() < 1e-10));
    }

    #[test]
    fn graded_knots_grow_geometrically_to_the_middle_and_keep_a_partition_of_unity() {
        for (n, grading) in [(19usize, 8.0), (20, 8.0), (7, 3.0), (16, 1.0)] {
            let k = Knots::graded(n, 3, 2.5, grading);
            let spans: Vec<f64> = k.knots[3..=n].windows(2).map(|w| w[1] - w[0]).collect();
            assert_eq!(spans.len(), n - 3);
            assert!((spans.iter().sum::<f64>() - 2.5).abs() < 1e-14);
            // symmetric, smallest at the ends, the middle span `grading` times the end one
            for (a, b) in spans.iter().zip(spans.iter().rev()) {
                assert!((a - b).abs() < 1e-14);
            }
            let (end, mid) = (spans[0], spans[(spans.len() - 1) / 2]);
            assert!((mid / end - grading).abs() < 1e-12 * grading, "{spans:?}");
            let b = Basis::new(k, 4);
            for q in 0..b.points() {
                let sum: f64 = b.at(0, q).iter().sum();
                assert!((sum - 1.0).abs() < 1e-13);
            }
        }
        assert_eq!(Knots::graded(16, 3, 2.5, 1.0), Knots::clamped(16, 3, 2.5));
    }
}
