//! Symmetric banded matrices: storage, products and banded factorizations
//! (Cholesky, LU, inertia counts), so that the cost of Newton steps stays
//! linear in the number of unknowns. On wide bands ([`sparse::wide`]) the
//! factorizations are sparse ones ([`crate::numerics::sparse`]) behind the
//! same types, the banded ones the fallback where a sparse one cannot be
//! made.

use crate::numerics::sparse;
use crate::numerics::wide::on_avx2;
use nalgebra::DMatrix;
use std::cell::RefCell;

thread_local! {
    /// Each thread's work array for [`SymBanded::bilinear`] (which never
    /// calls itself, so the borrow is never nested).
    static PRODUCT: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// A symmetric `n × n` matrix with half-bandwidth `kd` (entries with `|i − j| > kd`
/// are zero). Only the upper band is stored: `band[i * (kd + 1) + (j − i)]` for
/// `i ≤ j ≤ i + kd`. The default is the empty matrix.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SymBanded {
    n: usize,
    kd: usize,
    band: Vec<f64>,
}

impl SymBanded {
    /// The zero matrix.
    pub fn zeros(n: usize, kd: usize) -> Self {
        SymBanded {
            n,
            kd,
            band: vec![0.0; n * (kd + 1)],
        }
    }

    /// Dimension.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Half-bandwidth.
    pub fn kd(&self) -> usize {
        self.kd
    }

    /// Entry `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        if j - i > self.kd {
            0.0
        } else {
            self.band[i * (self.kd + 1) + (j - i)]
        }
    }

    /// Adds `x` to entry `(i, j)` (and so to `(j, i)`); panics outside the band.
    pub fn add(&mut self, i: usize, j: usize, x: f64) {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        assert!(
            j - i <= self.kd,
            "entry ({i}, {j}) is outside the band {}",
            self.kd
        );
        self.band[i * (self.kd + 1) + (j - i)] += x;
    }

    /// Sets every entry to zero.
    pub fn set_zero(&mut self) {
        self.band.iter_mut().for_each(|x| *x = 0.0);
    }

    /// Makes this the `n × n` zero matrix of half-bandwidth `kd`, reusing the
    /// storage (no allocation where it is large enough).
    pub fn reset(&mut self, n: usize, kd: usize) {
        self.n = n;
        self.kd = kd;
        self.band.clear();
        self.band.resize(n * (kd + 1), 0.0);
    }

    /// Makes this a copy of `other`, reusing the storage (no allocation where
    /// it is large enough).
    pub fn copy_from(&mut self, other: &SymBanded) {
        self.n = other.n;
        self.kd = other.kd;
        self.band.clone_from(&other.band);
    }

    /// Row `i` of the upper band: entry `d` is `(i, i + d)` for `d ≤ kd`
    /// (entries past the matrix's end are unused).
    #[inline]
    pub fn upper_row(&self, i: usize) -> &[f64] {
        let w = self.kd + 1;
        &self.band[i * w..(i + 1) * w]
    }

    /// Row `i` of the upper band, mutably: entry `d` is `(i, i + d)` for
    /// `d ≤ kd` (entries past the matrix's end are unused).
    #[inline]
    pub fn upper_row_mut(&mut self, i: usize) -> &mut [f64] {
        let w = self.kd + 1;
        &mut self.band[i * w..(i + 1) * w]
    }

    /// Rows `first .. first + count` of the upper band, one after the other:
    /// entry `(first + i, first + i + d)` is at `i · (kd + 1) + d`.
    #[inline]
    pub fn rows_mut(&mut self, first: usize, count: usize) -> &mut [f64] {
        let w = self.kd + 1;
        &mut self.band[first * w..(first + count) * w]
    }

    /// Adds `s` to every diagonal entry.
    pub fn add_diagonal(&mut self, s: f64) {
        for i in 0..self.n {
            self.band[i * (self.kd + 1)] += s;
        }
    }

    /// Adds `s · b` (whose half-bandwidth is at most this one's).
    pub fn add_scaled(&mut self, s: f64, b: &SymBanded) {
        assert!(
            b.n == self.n && b.kd <= self.kd,
            "add_scaled: shapes differ"
        );
        if b.kd == self.kd {
            // the same storage (entries past the matrix's end are unused either way)
            for (x, y) in self.band.iter_mut().zip(&b.band) {
                *x += s * y;
            }
            return;
        }
        for i in 0..self.n {
            for d in 0..=b.kd.min(self.n - 1 - i) {
                self.band[i * (self.kd + 1) + d] += s * b.band[i * (b.kd + 1) + d];
            }
        }
    }

    /// The least shift `σ ≥ 0` (to within `2⁻¹²` of the bracket that contains it)
    /// for which `P = A + σB` has every eigenvalue of `P v = λ B v` at least
    /// `margin` (`B` symmetric positive definite, `margin > 0`, units of `A`'s
    /// eigenvalues), found by banded Cholesky factorizations of `P − margin·B`
    /// alone: `O(n kd²)` each, about 2 + 2 log₂(|λ_min|/margin) of them. Where `A`
    /// itself has no eigenvalue below `margin`, `σ = 0` and `P = A`. Returns `σ` and
    /// the Cholesky factor of `P`, or `None` if no finite shift works (non-finite
    /// entries).
    pub fn positive_definite_shift(
        &self,
        b: &SymBanded,
        margin: f64,
    ) -> Option<(f64, BandCholesky)> {
        assert!(margin > 0.0, "positive_definite_shift: margin must be > 0");
        let shifted = |sigma: f64| {
            let mut p = self.clone();
            p.add_scaled(sigma - margin, b);
            p.cholesky().is_some()
        };
        let sigma = if shifted(0.0) {
            0.0
        } else {
            let (mut lo, mut hi) = (0.0, margin);
            while !shifted(hi) {
                lo = hi;
                hi *= 4.0;
                if !hi.is_finite() {
                    return None;
                }
            }
            for _ in 0..12 {
                let mid = 0.5 * (lo + hi);
                if shifted(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            hi
        };
        let mut p = self.clone();
        p.add_scaled(sigma, b);
        Some((sigma, p.cholesky()?))
    }

    /// Whether every stored entry is finite (an entry is not finite exactly
    /// when its exponent bits are all ones; or-ing those tests, without a
    /// branch, lets the compiler vectorize the pass).
    pub fn is_finite(&self) -> bool {
        const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
        let not_finite = |x: &f64| (x.to_bits() & EXPONENT == EXPONENT) as u64;
        self.band.iter().fold(0, |any, x| any | not_finite(x)) == 0
    }

    /// The product `A x`.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        self.mul_vec_into(x, &mut y);
        y
    }

    /// The product `A x` into `y` (its old values are overwritten).
    pub fn mul_vec_into(&self, x: &[f64], y: &mut [f64]) {
        let this = self;
        on_avx2!(SymBanded::mul_vec_into_here, (this: &SymBanded, x: &[f64], y: &mut [f64]) -> ())
    }

    /// [`SymBanded::mul_vec_into`] for the instructions of its caller.
    #[inline(always)]
    fn mul_vec_into_here(this: &SymBanded, x: &[f64], y: &mut [f64]) {
        assert_eq!(x.len(), this.n);
        assert_eq!(y.len(), this.n);
        let w = this.kd + 1;
        y.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..this.n {
            // row i's entries within the matrix, and the x and y they meet
            let len = w.min(this.n - i);
            let row = &this.band[i * w..i * w + len];
            let (xs, ys) = (&x[i..i + len], &mut y[i..i + len]);
            // y_i is complete but for row i (the rows above added theirs), so
            // it is summed in a register in the same order as entry by entry
            let mut yi = ys[0] + row[0] * xs[0];
            for ((a, xd), yd) in row[1..].iter().zip(&xs[1..]).zip(&mut ys[1..]) {
                yi += a * xd;
                *yd += a * xs[0];
            }
            ys[0] = yi;
        }
    }

    /// Room in this thread's work array of [`SymBanded::bilinear`] for
    /// matrices of dimension `n`: for a caller that starts every thread of its
    /// pool with it, so that no later product on a thread allocates.
    pub fn reserve_thread(n: usize) {
        PRODUCT.with_borrow_mut(|y| y.reserve(n.saturating_sub(y.len())));
    }

    /// `aᵀ A b`: `Σᵢ (A b)ᵢ aᵢ` with [`SymBanded::mul_vec`]'s `A b`, into a
    /// work array of the thread's (no allocation after its first use at the
    /// dimension).
    pub fn bilinear(&self, a: &[f64], b: &[f64]) -> f64 {
        assert_eq!(a.len(), self.n);
        PRODUCT.with_borrow_mut(|y| {
            y.resize(self.n, 0.0);
            self.mul_vec_into(b, y);
            y.iter().zip(a).map(|(x, y)| x * y).sum()
        })
    }

    /// The product `|A| |x|` of the entries' magnitudes (a rounding-error scale).
    pub fn abs_mul_vec(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        self.abs_mul_vec_into(x, &mut y);
        y
    }

    /// [`SymBanded::abs_mul_vec`] into `y` (its old values are overwritten).
    pub fn abs_mul_vec_into(&self, x: &[f64], y: &mut [f64]) {
        assert_eq!(x.len(), self.n);
        assert_eq!(y.len(), self.n);
        let w = self.kd + 1;
        y.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..self.n {
            let row = &self.band[i * w..(i + 1) * w];
            y[i] += (row[0] * x[i]).abs();
            for d in 1..w.min(self.n - i) {
                y[i] += (row[d] * x[i + d]).abs();
                y[i + d] += (row[d] * x[i]).abs();
            }
        }
    }

    /// The same matrix as a dense one.
    pub fn to_dense(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.n, self.n, |i, j| self.get(i, j))
    }

    /// Banded Cholesky factor `A = L Lᵀ` in `O(n kd²)`, or `None` if `A` is not
    /// (numerically) positive definite: a pivot `≤ 0` or not finite. On a
    /// wide band ([`sparse::Kind::Cholesky`]), the sparse factor
    /// `A = Pᵀ L Lᵀ P` ([`sparse::Cholesky`]; banded where faer cannot
    /// analyse the pattern).
    pub fn cholesky(&self) -> Option<BandCholesky> {
        let mut c = BandCholesky::default();
        self.cholesky_into(&mut c).then_some(c)
    }

    /// [`SymBanded::cholesky`] into `c`, reusing its storage; false (and `c`
    /// unusable) where `A` is not positive definite.
    pub fn cholesky_into(&self, c: &mut BandCholesky) -> bool {
        (c.n, c.kd) = (self.n, self.kd);
        if let Some(factored) = self.cholesky_wide(0.0, None, c) {
            return factored;
        }
        c.l.clone_from(&self.band);
        factor_in_place(self.n, self.kd, &mut c.l)
    }

    /// The sparse Cholesky factor of `A + s·B` into `c` where this is wide
    /// ([`sparse::Kind::Cholesky`]): whether it is positive definite; `None` (and `c`
    /// left to the banded factor) where it is narrow or faer cannot analyse
    /// its pattern.
    fn cholesky_wide(&self, s: f64, b: Option<&SymBanded>, c: &mut BandCholesky) -> Option<bool> {
        c.wide = false;
        if !sparse::wide(sparse::Kind::Cholesky, self.kd) {
            return None;
        }
        let rows = |j: usize| (self.upper_row(j), b.map_or(&[][..], |b| b.upper_row(j)));
        let factored = c.sparse.factor(self.n, &rows, s)?;
        c.wide = true;
        Some(factored)
    }

    /// The banded Cholesky factor of `A + s·B` (`B`'s half-bandwidth at most this
    /// one's), as [`SymBanded::cholesky`] of the sum, without forming it apart.
    pub fn cholesky_shifted(&self, s: f64, b: &SymBanded) -> Option<BandCholesky> {
        let mut c = BandCholesky::default();
        self.cholesky_shifted_into(s, b, &mut c).then_some(c)
    }

    /// [`SymBanded::cholesky_shifted`] into `c`, reusing its storage; false
    /// (and `c` unusable) where `A + s·B` is not positive definite.
    pub fn cholesky_shifted_into(&self, s: f64, b: &SymBanded, c: &mut BandCholesky) -> bool {
        assert!(
            b.n == self.n && b.kd <= self.kd,
            "cholesky_shifted: shapes differ"
        );
        (c.n, c.kd) = (self.n, self.kd);
        if let Some(factored) = self.cholesky_wide(s, Some(b), c) {
            return factored;
        }
        let l = &mut c.l;
        l.clone_from(&self.band);
        for i in 0..self.n {
            for d in 0..=b.kd.min(self.n - 1 - i) {
                l[i * (self.kd + 1) + d] += s * b.band[i * (b.kd + 1) + d];
            }
        }
        factor_in_place(self.n, self.kd, l)
    }

    /// The number of eigenvalues of the pencil `A v = λ B v` below `theta` (`B`
    /// symmetric positive definite, half-bandwidth at most this one's): the number
    /// of negative pivots of the `LDLᵀ` factorization of `A − θB` without
    /// interchanges (Sylvester's law of inertia), `O(n kd²)`. A pivot that vanishes
    /// exactly is replaced by `−ε` times its row's scale (counted below `θ`, as a
    /// perturbation of `θ` by rounding would). `None` if a pivot is not finite.
    ///
    /// Right-looking: each pivot's row, scaled, updates the rows below it on and
    /// right of their diagonals (consecutive entries of the upper band), so the
    /// inner loop is one multiply-add over a contiguous row; the pivots are
    /// taken [`PIVOT_BLOCK`] at a time, each row below a block receiving the
    /// block's updates in one pass (the same operations on every entry in the
    /// same order as one pivot at a time, so the same bits, with a quarter of
    /// the passes over the trailing rows). On a wide band
    /// ([`sparse::Kind::Inertia`]), the count is the sparse `LDLᵀ`'s
    /// ([`sparse::count_below`]) where it has no vanishing pivot.
    pub fn count_below(&self, b: &SymBanded, theta: f64) -> Option<usize> {
        self.count_below_in(b, theta, &mut BandWork::default())
    }

    /// [`SymBanded::count_below`] in the work arrays `work`.
    pub fn count_below_in(&self, b: &SymBanded, theta: f64, work: &mut BandWork) -> Option<usize> {
        if sparse::wide(sparse::Kind::Inertia, self.kd) {
            let rows = |j: usize| (self.upper_row(j), b.upper_row(j));
            if let Some(below) = sparse::count_below(self.n, &rows, theta) {
                return Some(below);
            }
        }
        let this = self;
        on_avx2!(SymBanded::count_below_in_here, (this: &SymBanded, b: &SymBanded, theta: f64, work: &mut BandWork) -> Option<usize>)
    }

    /// [`SymBanded::count_below_in`] for the instructions of its caller.
    #[inline(always)]
    fn count_below_in_here(
        this: &SymBanded,
        b: &SymBanded,
        theta: f64,
        work: &mut BandWork,
    ) -> Option<usize> {
        work.matrix.copy_from(this);
        work.matrix.add_scaled(-theta, b);
        let (n, kd) = (this.n, this.kd);
        let w = kd + 1;
        let band = &mut work.matrix.band;
        // the block's pivot rows, each as it is when it pivots (zero past its end)
        let pivots = &mut work.rows;
        pivots.clear();
        pivots.resize(PIVOT_BLOCK * w, 0.0);
        let mut d = [0.0; PIVOT_BLOCK];
        let mut below = 0;
        let mut j0 = 0;
        while j0 < n {
            let nb = PIVOT_BLOCK.min(n - j0);
            // the block's pivots, each updating the block's later rows (over
            // their whole extent, so that they are final when they pivot)
            for jj in 0..nb {
                let j = j0 + jj;
                let last = (j + kd).min(n - 1);
                let len = last - j + 1;
                let row = &band[j * w..j * w + len];
                let mut dj = row[0];
                if !dj.is_finite() {
                    return None;
                }
                if dj == 0.0 {
                    let scale: f64 = row.iter().map(|x| x.abs()).sum();
                    dj = -f64::EPSILON * scale.max(f64::MIN_POSITIVE);
                }
                if dj < 0.0 {
                    below += 1;
                }
                d[jj] = dj;
                let p = &mut pivots[jj * w..(jj + 1) * w];
                p[..len].copy_from_slice(row);
                p[len..].iter_mut().for_each(|x| *x = 0.0);
                let p = &pivots[jj * w..jj * w + len];
                for i in j + 1..=last.min(j0 + nb - 1) {
                    let f = p[i - j] / dj;
                    let target = &mut band[i * w..i * w + (last - i + 1)];
                    for (x, q) in target.iter_mut().zip(&p[i - j..len]) {
                        *x -= f * q;
                    }
                }
            }
            below_block(band, pivots, &d, (j0, nb), (n, kd));
            j0 += nb;
        }
        Some(below)
    }

    /// The banded LU factorization with partial pivoting of this matrix (which may
    /// be indefinite), `O(n kd²)`: the factor's upper band grows to `2 kd` (as in
    /// LAPACK's `dgbtrf`). `None` if a pivot column vanishes (the matrix is
    /// singular) or an entry is not finite. On a wide band
    /// ([`sparse::Kind::Indefinite`]), the sparse symmetric factor `A = Pᵀ L B Lᵀ P`
    /// ([`sparse::Indefinite`]), banded where it cannot be made or a pivot
    /// inside a supernode vanishes.
    pub fn lu(&self) -> Option<BandLu> {
        let mut lu = BandLu::default();
        self.lu_into(&mut lu, &mut BandWork::default())
            .then_some(lu)
    }

    /// [`SymBanded::lu`] into `out`, reusing its storage, in the work arrays
    /// `scratch`; false (and `out` unusable) where it fails.
    pub fn lu_into(&self, out: &mut BandLu, scratch: &mut BandWork) -> bool {
        out.wide = false;
        if sparse::wide(sparse::Kind::Indefinite, self.kd) {
            if out.sparse.factor(self.n, &|j| self.upper_row(j)) == Some(true) {
                (out.n, out.kd, out.wide) = (self.n, self.kd, true);
                return true;
            }
        }
        let this = self;
        on_avx2!(SymBanded::lu_into_here, (this: &SymBanded, out: &mut BandLu, scratch: &mut BandWork) -> bool)
    }

    /// [`SymBanded::lu_into`] for the instructions of its caller.
    #[inline(always)]
    fn lu_into_here(this: &SymBanded, out: &mut BandLu, scratch: &mut BandWork) -> bool {
        let (n, kd) = (this.n, this.kd);
        // Row i of the work array holds columns i − kd ..= i + 2 kd.
        let w = 3 * kd + 1;
        let at = |i: usize, j: usize| i * w + (j + kd - i);
        let work = &mut scratch.rows;
        work.clear();
        work.resize(n * w, 0.0);
        // the upper band row by row (entry (i, i + d) at offset kd + d of row i),
        // and each row's entries left of the diagonal from the rows above
        for i in 0..n {
            let len = (kd + 1).min(n - i);
            let row = &this.band[i * (kd + 1)..i * (kd + 1) + len];
            work[at(i, i)..at(i, i) + len].copy_from_slice(row);
            for (d, &x) in row.iter().enumerate().skip(1) {
                work[at(i + d, i)] = x;
            }
        }
        let (lower, piv) = (&mut out.lower, &mut out.piv);
        lower.clear();
        lower.resize(n * kd, 0.0);
        piv.clear();
        piv.resize(n, 0);
        for j in 0..n {
            let last = (j + kd).min(n - 1);
            let right = (j + 2 * kd).min(n - 1);
            let mut r = j;
            for i in j + 1..=last {
                if work[at(i, j)].abs() > work[at(r, j)].abs() {
                    r = i;
                }
            }
            let pivot = work[at(r, j)];
            if pivot == 0.0 || !pivot.is_finite() {
                return false;
            }
            piv[j] = r;
            if r != j {
                for c in j..=right {
                    work.swap(at(j, c), at(r, c));
                }
            }
            // row i −= f · row j over columns j + 1 ..= right (consecutive in
            // both rows' storage)
            let split = (j + 1) * w;
            let (head, tail) = work.split_at_mut(split);
            let pivot_row = &head[at(j, j + 1)..=at(j, right)];
            for i in j + 1..=last {
                let base = at(i, j) - split;
                let f = tail[base] / pivot;
                lower[j * kd + (i - j - 1)] = f;
                let target = &mut tail[base + 1..=base + (right - j)];
                for (x, p) in target.iter_mut().zip(pivot_row) {
                    *x -= f * p;
                }
            }
        }
        let upper = &mut out.upper;
        upper.clear();
        upper.resize(n * (2 * kd + 1), 0.0);
        for (i, row) in upper.chunks_exact_mut(2 * kd + 1).enumerate() {
            let len = (2 * kd + 1).min(n - i);
            row[..len].copy_from_slice(&work[at(i, i)..at(i, i) + len]);
        }
        (out.n, out.kd) = (n, kd);
        true
    }
}

/// The rows below a block of [`PIVOT_BLOCK`] pivots (`nb` of them, from row
/// `j0`; `pivots` their rows as they pivoted, `d` their pivots) updated by
/// the block in one pass, in [`SymBanded::count_below_in`]'s elimination of
/// the upper band `band` of an `n × n` matrix of half-bandwidth `kd`.
#[inline(always)]
fn below_block(
    band: &mut [f64],
    pivots: &[f64],
    d: &[f64; PIVOT_BLOCK],
    (j0, nb): (usize, usize),
    (n, kd): (usize, usize),
) {
    let w = kd + 1;
    // the rows below the block: entry (i, k) is updated by the block's
    // pivots j with k ≤ j + kd (k ≥ i, so also i ≤ j + kd), in order
    let reach = (j0 + nb - 1 + kd).min(n - 1);
    for i in j0 + nb..=reach {
        let target = &mut band[i * w..i * w + (reach - i + 1)];
        // multipliers of the pivots that reach row i (zero for the others)
        let mut f = [0.0; PIVOT_BLOCK];
        for jj in 0..nb {
            let j = j0 + jj;
            if i <= j + kd {
                f[jj] = pivots[jj * w + (i - j)] / d[jj];
            }
        }
        // columns reached by every pivot of the block: k ≤ j0 + kd
        let full = if i <= j0 + kd {
            (j0 + kd).min(n - 1) - i + 1
        } else {
            0
        };
        if nb == PIVOT_BLOCK && full > 0 {
            let p: [&[f64]; PIVOT_BLOCK] = std::array::from_fn(|jj| {
                let o = jj * w + (i - j0 - jj);
                &pivots[o..o + full]
            });
            for (k, x) in target[..full].iter_mut().enumerate() {
                let mut t = *x;
                t -= f[0] * p[0][k];
                t -= f[1] * p[1][k];
                t -= f[2] * p[2][k];
                t -= f[3] * p[3][k];
                *x = t;
            }
        } else {
            for (k, x) in target[..full].iter_mut().enumerate() {
                for jj in 0..nb {
                    *x -= f[jj] * pivots[jj * w + (i + k - j0 - jj)];
                }
            }
        }
        // the columns past j0 + kd: only the later pivots reach them
        for (c, x) in target.iter_mut().enumerate().skip(full) {
            let k = i + c;
            for jj in 0..nb {
                let j = j0 + jj;
                if k <= j + kd && i <= j + kd {
                    *x -= f[jj] * pivots[jj * w + (k - j)];
                }
            }
        }
    }
}

/// Pivots eliminated together by [`SymBanded::count_below_in`].
const PIVOT_BLOCK: usize = 4;

/// The work arrays of [`SymBanded::count_below_in`] and
/// [`SymBanded::lu_into`], kept by a caller that factors many matrices of one
/// shape so that it allocates nothing after the first.
#[derive(Clone, Debug, Default)]
pub struct BandWork {
    matrix: SymBanded,
    rows: Vec<f64>,
}

impl BandWork {
    /// Room for the work of an `n × n` matrix of half-bandwidth `kd`, so that
    /// no later use on that shape allocates (nothing where both the count
    /// and the LU of that shape are sparse).
    pub fn reserve(&mut self, n: usize, kd: usize) {
        if !sparse::wide(sparse::Kind::Inertia, kd) || !sparse::wide(sparse::Kind::Indefinite, kd) {
            self.matrix.reset(n, kd);
            self.rows.reserve(n * (3 * kd + 1));
        }
    }
}

/// Factors the upper band `l` of an `n × n` matrix of half-bandwidth `kd` in
/// place into its Cholesky factor (`l[j · (kd + 1) + (i − j)] = L_ij`); false
/// at a pivot `≤ 0` or not finite.
fn factor_in_place(n: usize, kd: usize, l: &mut [f64]) -> bool {
    on_avx2!(factor_in_place_here, (n: usize, kd: usize, l: &mut [f64]) -> bool)
}

/// [`factor_in_place`] for the instructions of its caller.
#[inline(always)]
fn factor_in_place_here(n: usize, kd: usize, l: &mut [f64]) -> bool {
    let w = kd + 1;
    // l[j * w + (i − j)] holds L_ij for j ≤ i ≤ j + kd (column storage).
    // Right-looking: column j, once final, updates the rows below it on and
    // right of their diagonals (consecutive entries), each entry by the
    // columns before it in increasing order, the same operations as the
    // dot products of the left-looking form, so the same bits.
    for j in 0..n {
        let d = l[j * w];
        let positive = d > 0.0 && d.is_finite();
        if !positive {
            return false;
        }
        let d = d.sqrt();
        l[j * w] = d;
        let last = (j + kd).min(n - 1);
        let len = last - j + 1;
        for x in &mut l[j * w + 1..j * w + len] {
            *x /= d;
        }
        let (head, tail) = l.split_at_mut((j + 1) * w);
        let column = &head[j * w..j * w + len];
        for i in j + 1..=last {
            let lij = column[i - j];
            let target = &mut tail[(i - j - 1) * w..(i - j - 1) * w + (last - i + 1)];
            for (x, c) in target.iter_mut().zip(&column[i - j..]) {
                *x -= lij * c;
            }
        }
    }
    true
}

/// The banded LU factors of a [`SymBanded`] with partial pivoting: row
/// interchanges `piv`, the multipliers `lower` (`kd` per column) and the upper
/// factor `U` with half-bandwidth `2 kd` (`upper[i * (2kd + 1) + (j − i)]`);
/// or, where `wide`, its sparse symmetric factor.
#[derive(Clone, Debug, Default)]
pub struct BandLu {
    n: usize,
    kd: usize,
    upper: Vec<f64>,
    lower: Vec<f64>,
    piv: Vec<usize>,
    sparse: sparse::Indefinite,
    wide: bool,
}

impl BandLu {
    /// Room for the factors of an `n × n` matrix of half-bandwidth `kd`, so
    /// that no later factorization of that shape into it allocates
    /// (nothing for a wide one, which factors sparse).
    pub fn reserve(&mut self, n: usize, kd: usize) {
        if !sparse::wide(sparse::Kind::Indefinite, kd) {
            self.upper.reserve(n * (2 * kd + 1));
            self.lower.reserve(n * kd);
            self.piv.reserve(n);
        }
    }

    /// Solves `A x = b`.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        let mut y = b.to_vec();
        self.solve_in_place(&mut y);
        y
    }

    /// Solves `A x = y` in place (`y` becomes `x`).
    pub fn solve_in_place(&self, y: &mut [f64]) {
        let (n, kd) = (self.n, self.kd);
        assert_eq!(y.len(), n);
        if self.wide {
            return self.sparse.solve_in_place(y);
        }
        for j in 0..n {
            y.swap(j, self.piv[j]);
            for i in j + 1..(j + kd + 1).min(n) {
                y[i] -= self.lower[j * kd + (i - j - 1)] * y[j];
            }
        }
        let w = 2 * kd + 1;
        for i in (0..n).rev() {
            let row = &self.upper[i * w..(i + 1) * w];
            let mut s = y[i];
            for d in 1..w.min(n - i) {
                s -= row[d] * y[i + d];
            }
            y[i] = s / row[0];
        }
    }
}

/// A banded Cholesky factor `L` of a symmetric positive definite
/// [`SymBanded`], or, where `wide`, its sparse factor.
#[derive(Clone, Debug, Default)]
pub struct BandCholesky {
    n: usize,
    kd: usize,
    l: Vec<f64>,
    sparse: sparse::Cholesky,
    wide: bool,
}

impl BandCholesky {
    /// Room for the factor of an `n × n` matrix of half-bandwidth `kd`, so
    /// that no later factorization of that shape into it allocates
    /// (nothing for a wide one, which factors sparse).
    pub fn reserve(&mut self, n: usize, kd: usize) {
        if !sparse::wide(sparse::Kind::Cholesky, kd) {
            self.l.reserve(n * (kd + 1));
        }
    }

    /// Solves `L y = b` in place (`b` becomes `y`).
    fn solve_lower_in_place(&self, y: &mut [f64]) {
        assert_eq!(y.len(), self.n);
        let w = self.kd + 1;
        for i in 0..self.n {
            let mut s = y[i];
            for k in i.saturating_sub(self.kd)..i {
                s -= self.l[k * w + (i - k)] * y[k];
            }
            y[i] = s / self.l[i * w];
        }
    }

    /// Solves `Lᵀ x = y` in place (`y` becomes `x`).
    fn solve_upper_in_place(&self, x: &mut [f64]) {
        assert_eq!(x.len(), self.n);
        let w = self.kd + 1;
        for i in (0..self.n).rev() {
            let mut s = x[i];
            for k in i + 1..(i + w).min(self.n) {
                s -= self.l[i * w + (k - i)] * x[k];
            }
            x[i] = s / self.l[i * w];
        }
    }

    /// `xᵀ A⁻¹ x`: `‖L⁻¹ x‖²` of the banded factor, `x · A⁻¹x` of the
    /// sparse one.
    pub fn inverse_form(&self, x: &[f64]) -> f64 {
        let mut y = x.to_vec();
        if self.wide {
            self.sparse.solve_in_place(&mut y);
            return crate::numerics::vector::dot(x, &y);
        }
        self.solve_lower_in_place(&mut y);
        crate::numerics::vector::dot(&y, &y)
    }

    /// Solves `A x = b`.
    pub fn solve(&self, b: &[f64]) -> Vec<f64> {
        let mut x = b.to_vec();
        self.solve_in_place(&mut x);
        x
    }

    /// Solves `A x = b` in place (`b` becomes `x`).
    pub fn solve_in_place(&self, b: &mut [f64]) {
        if self.wide {
            return self.sparse.solve_in_place(b);
        }
        self.solve_lower_in_place(b);
        self.solve_upper_in_place(b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `is_finite` is false for a NaN or an infinity anywhere in the band and
    /// true for the extreme finite values.
    #[test]
    fn is_finite_finds_every_non_finite_entry() {
        let mut a = SymBanded::zeros(7, 2);
        for (i, x) in [f64::MAX, f64::MIN, f64::MIN_POSITIVE, 5e-324, -0.0]
            .into_iter()
            .enumerate()
        {
            a.add(i, i + 1, x);
        }
        assert!(a.is_finite());
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for (i, j) in [(0, 0), (3, 5), (6, 6)] {
                let mut b = a.clone();
                b.add(i, j, bad);
                assert!(!b.is_finite(), "{bad} at ({i}, {j})");
            }
        }
    }

    fn example(n: usize, kd: usize) -> SymBanded {
        let mut a = SymBanded::zeros(n, kd);
        for i in 0..n {
            a.add(i, i, 4.0 + kd as f64 * 2.0 + (i % 3) as f64);
            for d in 1..=kd.min(n - 1 - i.min(n - 1)) {
                if i + d < n {
                    a.add(i, i + d, -1.0 + 0.1 * ((i + d) % 4) as f64);
                }
            }
        }
        a
    }

    #[test]
    fn product_and_solve_agree_with_dense_algebra() {
        let a = example(17, 5);
        let dense = a.to_dense();
        let x: Vec<f64> = (0..17).map(|i| (i as f64 * 0.37).sin()).collect();
        let y = a.mul_vec(&x);
        let yd = &dense * nalgebra::DVector::from_vec(x.clone());
        for i in 0..17 {
            assert!((y[i] - yd[i]).abs() < 1e-13);
        }
        let chol = a
            .cholesky()
            .expect("diagonally dominant, so positive definite");
        let xs = chol.solve(&y);
        for i in 0..17 {
            assert!((xs[i] - x[i]).abs() < 1e-12, "{} vs {}", xs[i], x[i]);
        }
    }

    /// The least eigenvalue of `A v = λ B v` (dense, for the tests).
    fn least_eigenvalue(a: &SymBanded, b: &SymBanded) -> f64 {
        let l = b.to_dense().cholesky().unwrap().l();
        let li = l.try_inverse().unwrap();
        let c = &li * a.to_dense() * li.transpose();
        ((&c + c.transpose()) * 0.5)
            .symmetric_eigen()
            .eigenvalues
            .min()
    }

    #[test]
    fn the_positive_definite_shift_is_the_least_that_keeps_the_margin() {
        let b = example(12, 1);
        // positive definite with room to spare: untouched
        let a = example(12, 3);
        let (sigma, chol) = a.positive_definite_shift(&b, 1e-3).unwrap();
        assert_eq!(sigma, 0.0);
        let x: Vec<f64> = (0..12).map(|i| (i as f64).cos()).collect();
        let back = chol.solve(&a.mul_vec(&x));
        assert!(back.iter().zip(&x).all(|(p, q)| (p - q).abs() < 1e-12));
        // indefinite: shifted just enough, band kept
        for drop in [10.0, 30.0, 1e4] {
            let mut a = example(12, 3);
            a.add_diagonal(-drop);
            let before = least_eigenvalue(&a, &b);
            assert!(before < 0.0);
            let margin = 0.01;
            let (sigma, chol) = a.positive_definite_shift(&b, margin).unwrap();
            let mut p = a.clone();
            p.add_scaled(sigma, &b);
            assert_eq!(p.kd(), 3);
            let after = least_eigenvalue(&p, &b);
            assert!(after >= margin * (1.0 - 1e-9), "{drop}: {after}");
            // within 2⁻¹² of the bracket [σ*/4, σ*·4] of the least shift σ* = margin − λ_min
            let least = margin - before;
            assert!(
                sigma - least <= 4.0 * least / 4096.0 + 1e-12,
                "{drop}: {sigma} vs {least}"
            );
            let back = chol.solve(&p.mul_vec(&x));
            assert!(back.iter().zip(&x).all(|(p, q)| (p - q).abs() < 1e-8));
        }
    }

    /// The unblocked `LDLᵀ` of `A − θB` without interchanges, one pivot at a
    /// time (the oracle of the blocked [`SymBanded::count_below_in`]): the
    /// count and the eliminated band.
    fn count_below_unblocked(
        a: &SymBanded,
        b: &SymBanded,
        theta: f64,
    ) -> (Option<usize>, Vec<f64>) {
        let mut m = a.clone();
        m.add_scaled(-theta, b);
        let (n, kd) = (a.n, a.kd);
        let w = kd + 1;
        let band = &mut m.band;
        let mut below = 0;
        for j in 0..n {
            let last = (j + kd).min(n - 1);
            let row: Vec<f64> = band[j * w..j * w + (last - j + 1)].to_vec();
            let mut d = row[0];
            if !d.is_finite() {
                return (None, m.band);
            }
            if d == 0.0 {
                let scale: f64 = row.iter().map(|x| x.abs()).sum();
                d = -f64::EPSILON * scale.max(f64::MIN_POSITIVE);
            }
            if d < 0.0 {
                below += 1;
            }
            for i in j + 1..=last {
                let f = row[i - j] / d;
                let target = &mut band[i * w..i * w + (last - i + 1)];
                for (x, p) in target.iter_mut().zip(&row[i - j..]) {
                    *x -= f * p;
                }
            }
        }
        (Some(below), m.band)
    }

    /// The blocked inertia count leaves the same bits in every entry as one
    /// pivot at a time, and counts the same, for sizes that do and do not
    /// fill the last block, bandwidths from 0 to beyond the size, shifts
    /// across the spectrum, and an exactly vanishing pivot.
    #[test]
    fn the_blocked_inertia_count_is_the_unblocked_one_bit_for_bit() {
        for (n, kd) in [
            (1, 0),
            (5, 0),
            (7, 2),
            (9, 3),
            (13, 4),
            (30, 7),
            (31, 12),
            (6, 10),
        ] {
            let a = indefinite(n, kd);
            let b = example(n, kd.min(2));
            for theta in [-50.0, -3.3, 0.0, 0.7, 12.0, 200.0] {
                let mut work = BandWork::default();
                let count = a.count_below_in(&b, theta, &mut work);
                let (expect, band) = count_below_unblocked(&a, &b, theta);
                assert_eq!(count, expect, "n {n} kd {kd} θ {theta}");
                assert!(
                    work.matrix
                        .band
                        .iter()
                        .zip(&band)
                        .all(|(x, y)| x.to_bits() == y.to_bits()),
                    "n {n} kd {kd} θ {theta}"
                );
            }
        }
        // a pivot that vanishes exactly
        let mut a = SymBanded::zeros(6, 2);
        for i in 0..6 {
            a.add(i, i, if i == 2 { 0.0 } else { 1.0 + i as f64 });
        }
        a.add(2, 3, 0.5);
        let zero = SymBanded::zeros(6, 2);
        let mut work = BandWork::default();
        assert_eq!(
            a.count_below_in(&zero, 0.0, &mut work),
            count_below_unblocked(&a, &zero, 0.0).0
        );
    }

    /// The right-looking Cholesky factor has the same bits as the
    /// left-looking dot products it replaced.
    #[test]
    fn the_right_looking_cholesky_is_the_left_looking_one_bit_for_bit() {
        fn left_looking(n: usize, kd: usize, l: &mut [f64]) -> bool {
            let w = kd + 1;
            for j in 0..n {
                let mut d = l[j * w];
                for k in j.saturating_sub(kd)..j {
                    let ljk = l[k * w + (j - k)];
                    d -= ljk * ljk;
                }
                let positive = d > 0.0 && d.is_finite();
                if !positive {
                    return false;
                }
                let d = d.sqrt();
                l[j * w] = d;
                for i in j + 1..(j + w).min(n) {
                    let mut s = l[j * w + (i - j)];
                    for k in i.saturating_sub(kd)..j {
                        s -= l[k * w + (i - k)] * l[k * w + (j - k)];
                    }
                    l[j * w + (i - j)] = s / d;
                }
            }
            true
        }
        for (n, kd) in [(1, 0), (6, 0), (7, 2), (13, 4), (30, 7), (31, 12), (6, 10)] {
            let a = example(n, kd);
            let c = a.cholesky().unwrap();
            let mut l = a.band.clone();
            assert!(left_looking(n, kd, &mut l));
            assert!(
                c.l.iter().zip(&l).all(|(x, y)| x.to_bits() == y.to_bits()),
                "n {n} kd {kd}"
            );
        }
    }

    #[test]
    fn cholesky_refuses_an_indefinite_matrix() {
        let mut a = example(8, 2);
        a.add_diagonal(-100.0);
        assert!(a.cholesky().is_none());
    }

    /// A symmetric banded matrix with spread-out eigenvalues of both signs.
    fn indefinite(n: usize, kd: usize) -> SymBanded {
        let mut a = SymBanded::zeros(n, kd);
        for i in 0..n {
            let d = (i as f64 - 0.4 * n as f64) * (1.0 + 10.0 * (i % 2) as f64);
            a.add(i, i, d);
            for k in 1..=kd {
                if i + k < n {
                    a.add(i, i + k, (0.7 * (i * k) as f64 + 0.5).sin());
                }
            }
        }
        a
    }

    /// The eigenvalues of `A v = λ B v`, ascending (dense, for the tests).
    fn eigenvalues(a: &SymBanded, b: &SymBanded) -> Vec<f64> {
        let l = b.to_dense().cholesky().unwrap().l();
        let li = l.try_inverse().unwrap();
        let c = &li * a.to_dense() * li.transpose();
        let mut e: Vec<f64> = ((&c + c.transpose()) * 0.5)
            .symmetric_eigen()
            .eigenvalues
            .iter()
            .cloned()
            .collect();
        e.sort_by(f64::total_cmp);
        e
    }

    #[test]
    fn the_inertia_counts_the_eigenvalues_below_a_shift() {
        let (a, b) = (indefinite(23, 4), example(23, 2));
        let e = eigenvalues(&a, &b);
        assert!(e[0] < 0.0 && e[22] > 0.0);
        // shifts between the eigenvalues and beyond them
        let mut shifts = vec![e[0] - 1.0, e[22] + 1.0];
        shifts.extend(e.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        for theta in shifts {
            let expect = e.iter().filter(|&&x| x < theta).count();
            assert_eq!(a.count_below(&b, theta), Some(expect), "θ = {theta}");
        }
    }

    #[test]
    fn lu_solves_indefinite_systems_that_need_interchanges() {
        for (n, kd) in [(1, 0), (9, 1), (23, 4), (30, 7)] {
            let mut a = indefinite(n, kd);
            // a zero on the diagonal: no factorization without interchanges
            a.add(0, 0, -a.get(0, 0));
            let x: Vec<f64> = (0..n).map(|i| (1.3 * i as f64).cos()).collect();
            if n == 1 {
                assert!(a.lu().is_none(), "the zero matrix is singular");
                continue;
            }
            let back = a.lu().expect("nonsingular").solve(&a.mul_vec(&x));
            let err = back
                .iter()
                .zip(&x)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-10, "n = {n}, kd = {kd}: {err}");
        }
    }
}
