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
//! iteration per mode usually do. A caller that slices many pencils of one
//! shape keeps a [`Slicing`], the work arrays, and allocates nothing after the
//! first.

use crate::numerics::banded::{BandLu, BandWork, SymBanded};
use crate::numerics::vector::dot;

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
    let mut modes = guess.to_vec();
    Slicing::default().negative_modes(h, m, resolution, (&mut modes, &mut vec![]))?;
    Some(modes)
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
    let mut work = Slicing::default();
    let (mut hi, mut step) = (0.0, resolution);
    let mut below = work.count(h, m, hi, resolution)?;
    while below < k {
        hi += step;
        step *= 4.0;
        if !hi.is_finite() {
            return None;
        }
        below = work.count(h, m, hi, resolution)?;
    }
    let mut modes = vec![];
    work.modes_below(h, m, (hi, below), k, resolution, (&mut modes, &mut vec![]))?;
    modes.truncate(k);
    Some(modes)
}

/// The `k` lowest eigenpairs of `H v = λ M v` as [`lowest_modes`] (fewer if
/// the dimension is smaller; ascending, M-orthonormal, whatever their
/// signs), for a pencil whose eigenvalues come in equal groups (a symmetry's
/// multiplicities, e.g. pairs): a bracket of several eigenvalues narrower
/// than `group` (relative, of `resolution + |λ|`) is refined as one group,
/// by `steps` steps of block inverse iteration from its midpoint, instead of
/// being bisected to [`CLUSTER`] = 1e-12 (some 40 more factorizations per
/// group). Each step divides the error of the group's vectors by about the
/// distance of the next eigenvalue from the shift over `group` times the
/// group's: with `group = 1e-3` and the next eigenvalue 10 % away, 6 steps
/// leave about 1e-12 of the vectors and 1e-24 of the eigenvalues. The
/// bracket's top starts at the smallest diagonal ratio `h_ii/m_ii` (a
/// Rayleigh quotient, so at least the lowest eigenvalue) and doubles its
/// distance from there.
pub fn lowest_modes_grouped(
    h: &SymBanded,
    m: &SymBanded,
    k: usize,
    resolution: f64,
    (group, steps): (f64, usize),
) -> Option<Vec<Mode>> {
    assert!(
        resolution > 0.0,
        "lowest_modes_grouped: resolution must be > 0"
    );
    assert!(
        group > 0.0 && steps > 0,
        "lowest_modes_grouped: a group's width and steps"
    );
    let k = k.min(h.n());
    if k == 0 {
        return Some(vec![]);
    }
    let mut work = Slicing {
        grouping: Some((group, steps)),
        ..Slicing::default()
    };
    let smallest = (0..h.n())
        .map(|i| h.get(i, i) / m.get(i, i))
        .fold(f64::INFINITY, f64::min);
    if !smallest.is_finite() {
        return None;
    }
    let mut step = smallest.abs().max(resolution);
    let mut hi = smallest.max(0.0) + resolution;
    let mut below = work.count(h, m, hi, resolution)?;
    while below < k {
        hi += step;
        step *= 2.0;
        if !hi.is_finite() {
            return None;
        }
        below = work.count(h, m, hi, resolution)?;
    }
    let mut modes = vec![];
    work.modes_below(h, m, (hi, below), k, resolution, (&mut modes, &mut vec![]))?;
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
    let mut work = Slicing::default();
    let mut lo = (0..n)
        .map(|i| h.get(i, i) / m.get(i, i))
        .fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return None;
    }
    let mut step = lo.abs().max(resolution);
    let mut hi = lo + step;
    while work.count(h, m, hi, resolution)? < n {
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
        if work.count(h, m, mid, resolution)? < n {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The `M`-norm `√(xᵀMx)`.
fn norm_m(m: &SymBanded, x: &[f64]) -> f64 {
    m.bilinear(x, x).max(0.0).sqrt()
}

/// The work arrays of the slicing: they hold nothing from one call to the
/// next, so one thread keeps one for every pencil it slices (a band's images,
/// iteration after iteration), and it allocates nothing after its first
/// pencil of a shape ([`Slicing::reserve`]), unless a pencil has more than 4
/// negative modes for the first time. The modes found, and the spare ones
/// whose vectors they reuse, are the caller's.
#[derive(Debug, Default)]
pub struct Slicing {
    /// the shape `(n, kd)` last reserved for
    shape: (usize, usize),
    /// the inertia counts' and the LU factorizations' work arrays
    band: BandWork,
    /// `H − θM` and its LU factor
    shifted: SymBanded,
    lu: BandLu,
    /// the vectors being refined are `vectors[..used]` (the others are kept
    /// for their storage)
    vectors: Vec<Vec<f64>>,
    used: usize,
    /// one inverse-iteration step's solutions, for `vectors[first..used]`
    solved: Vec<Vec<f64>>,
    /// `H v` and `M v` of one vector
    hv: Vec<f64>,
    mv: Vec<f64>,
    /// `H vⱼ` and `M vⱼ` of every vector (the Rayleigh–Ritz step)
    hvs: Vec<Vec<f64>>,
    mvs: Vec<Vec<f64>>,
    /// the Rayleigh–Ritz step's `k × k` arrays, row-major
    dense: Dense,
    /// the bisection's open brackets `(a, b, count(a), count(b))` and those
    /// it has narrowed enough `(a, b, eigenvalues in them)`
    open: Vec<(f64, f64, usize, usize)>,
    brackets: Vec<(f64, f64, usize)>,
    /// `(relative width, inverse-iteration steps)` of a bracket of several
    /// eigenvalues refined as one group ([`lowest_modes_grouped`]); `None`
    /// for [`CLUSTER`] and [`STEPS`]
    grouping: Option<(f64, usize)>,
}

/// The `k × k` arrays of a Rayleigh–Ritz step, row-major.
#[derive(Debug, Default)]
struct Dense {
    hk: Vec<f64>,
    mk: Vec<f64>,
    /// the Cholesky factor `L` of `mk`, then its inverse
    l: Vec<f64>,
    linv: Vec<f64>,
    /// `L⁻¹ hk L⁻ᵀ`, then its eigenvalues on the diagonal
    c: Vec<f64>,
    /// scratch for a product
    t: Vec<f64>,
    /// the eigenvectors of `c` (columns), then `y = L⁻ᵀ q`
    q: Vec<f64>,
    y: Vec<f64>,
    order: Vec<usize>,
}

impl Dense {
    /// Its `k × k` arrays.
    fn arrays(&mut self) -> [&mut Vec<f64>; 8] {
        let Dense {
            hk,
            mk,
            l,
            linv,
            c,
            t,
            q,
            y,
            order: _,
        } = self;
        [hk, mk, l, linv, c, t, q, y]
    }
}

/// `v` resized to `n` zeros (no allocation where it is large enough).
fn zeroed(v: &mut Vec<f64>, n: usize) {
    v.clear();
    v.resize(n, 0.0);
}

/// `modes` made `k` long: the modes dropped (from the end) are kept in
/// `spare` for their vectors' storage, and the modes added taken from there
/// where it has some (their values unspecified).
fn resize_modes(modes: &mut Vec<Mode>, spare: &mut Vec<Mode>, k: usize) {
    while modes.len() > k {
        if let Some(mode) = modes.pop() {
            spare.push(mode);
        }
    }
    while modes.len() < k {
        modes.push(spare.pop().unwrap_or(Mode {
            lambda: 0.0,
            v: vec![],
        }));
    }
}

/// `v` made `n` long, its entries unspecified (for a buffer that is then
/// overwritten whole).
fn sized(v: &mut Vec<f64>, n: usize) {
    v.resize(n, 0.0);
}

/// `pool[..count]`, each made `n` long with unspecified entries (the pool
/// grown where it is shorter).
fn ensure(pool: &mut Vec<Vec<f64>>, count: usize, n: usize) {
    while pool.len() < count {
        pool.push(vec![]);
    }
    for v in &mut pool[..count] {
        sized(v, n);
    }
}

/// The negative modes (or a cluster's size) that [`Slicing::reserve`] makes
/// room for.
const RESERVED_MODES: usize = 4;

impl Slicing {
    /// Room for the slicing of `n × n` pencils of half-bandwidth `kd` with up
    /// to [`RESERVED_MODES`] negative modes, so that slicing them allocates
    /// nothing (unless a bisection needs more than 64 halvings; the list of
    /// modes filled is the caller's). [`Slicing::negative_modes`] calls it for
    /// each new shape; capacities only grow, and a shape already reserved for
    /// costs nothing.
    pub fn reserve(&mut self, n: usize, kd: usize) {
        if self.shape == (n, kd) {
            return;
        }
        self.shape = (n, kd);
        let k = RESERVED_MODES;
        self.band.reserve(n, kd);
        self.shifted.reset(n, kd);
        self.lu.reserve(n, kd);
        for pool in [
            &mut self.vectors,
            &mut self.solved,
            &mut self.hvs,
            &mut self.mvs,
        ] {
            while pool.len() < k {
                pool.push(Vec::with_capacity(n));
            }
        }
        for v in [&mut self.hv, &mut self.mv] {
            v.reserve(n);
        }
        let d = &mut self.dense;
        for a in d.arrays() {
            a.reserve(k * k);
        }
        d.order.reserve(k);
        // the bisection's stack grows by one open bracket per halving
        self.open.reserve(64);
        self.brackets.reserve(k);
    }

    /// Every eigenpair of `H v = λ M v` with `λ < 0` into `modes`, as
    /// [`negative_modes_near`] with `modes` on entry as its guesses (none:
    /// [`negative_modes`]); modes no longer needed go to `spare`, and new ones
    /// reuse those there. `None` (and `modes` unspecified) where that fails.
    pub fn negative_modes(
        &mut self,
        h: &SymBanded,
        m: &SymBanded,
        resolution: f64,
        (modes, spare): (&mut Vec<Mode>, &mut Vec<Mode>),
    ) -> Option<()> {
        assert!(resolution > 0.0, "negative_modes: resolution must be > 0");
        self.reserve(h.n(), h.kd());
        let k = self.count(h, m, 0.0, resolution)?;
        if k == 0 {
            resize_modes(modes, spare, 0);
            return Some(());
        }
        let fits = modes.len() == k
            && modes
                .iter()
                .all(|g| g.lambda < 0.0 && g.lambda.is_finite() && g.v.len() == h.n());
        if fits
            && self
                .refine_guesses(h, m, resolution, (modes, spare))
                .is_some()
        {
            return Some(());
        }
        self.modes_below(h, m, (0.0, k), k, resolution, (modes, spare))?;
        let negative = modes.iter().take_while(|mode| mode.lambda < 0.0).count();
        resize_modes(modes, spare, negative);
        Some(())
    }

    /// The work arrays of the banded factorizations, for a caller's own (they
    /// hold nothing between calls either).
    pub fn band_work(&mut self) -> &mut BandWork {
        &mut self.band
    }

    /// The count of eigenvalues of `H v = λ M v` below `theta`; a shift whose
    /// factorization breaks down (a pivot overflows) is moved by `1e-9` of the
    /// scale: the count is that of a point just as good.
    fn count(
        &mut self,
        h: &SymBanded,
        m: &SymBanded,
        theta: f64,
        resolution: f64,
    ) -> Option<usize> {
        h.count_below_in(m, theta, &mut self.band).or_else(|| {
            h.count_below_in(m, theta + 1e-9 * (theta.abs() + resolution), &mut self.band)
        })
    }

    /// A shift below every eigenvalue: `−resolution · 4^j` for the least `j`
    /// with no eigenvalue below it.
    fn lower_bound(&mut self, h: &SymBanded, m: &SymBanded, resolution: f64) -> Option<f64> {
        let mut lo = -resolution;
        while self.count(h, m, lo, resolution)? > 0 {
            lo *= 4.0;
            if !lo.is_finite() {
                return None;
            }
        }
        Some(lo)
    }

    /// The LU factor of `H − θM` into [`Slicing::lu`], with `θ` moved by a
    /// quarter of `width` (the bracket's) where it is exactly an eigenvalue.
    fn factor(&mut self, h: &SymBanded, m: &SymBanded, mut theta: f64, width: f64) {
        loop {
            self.shifted.copy_from(h);
            self.shifted.add_scaled(-theta, m);
            if self.shifted.lu_into(&mut self.lu, &mut self.band) {
                return;
            }
            theta += 0.25 * width.max(f64::EPSILON * theta.abs());
        }
    }

    /// Appends a copy of `x` to the vectors being refined.
    fn push_vector(&mut self, x: impl Iterator<Item = f64>) {
        if self.used == self.vectors.len() {
            self.vectors.push(vec![]);
        }
        let v = &mut self.vectors[self.used];
        v.clear();
        v.extend(x);
        self.used += 1;
    }

    /// The guesses `modes` refined one by one (each shift within `λ < 0`), and
    /// the Ritz pairs on them into `modes`; `None` unless every pair has a
    /// negative eigenvalue and a relative residual of at most [`ACCEPT`].
    fn refine_guesses(
        &mut self,
        h: &SymBanded,
        m: &SymBanded,
        resolution: f64,
        (modes, spare): (&mut Vec<Mode>, &mut Vec<Mode>),
    ) -> Option<()> {
        self.used = 0;
        for g in modes.iter() {
            let first = self.used;
            self.push_vector(g.v.iter().copied());
            orthonormalize(&mut self.vectors[..self.used], first, m)?;
            // the guess's Rayleigh quotient on this pencil is the better shift
            // (its error is quadratic in the vector's); a guess that is an
            // eigenvector already (an image that did not move) needs no
            // factorization
            let (small, rho) = self.converged(h, m, first, resolution);
            if small {
                continue;
            }
            let theta = if rho < 0.0 { rho } else { g.lambda };
            let width = ISOLATED * (resolution + theta.abs());
            let bracket = (f64::NEG_INFINITY, 0.0);
            let start = (theta, GUESS_STEPS);
            self.refine(h, m, first, bracket, start, width, resolution)?;
        }
        self.rayleigh_ritz(h, m, (modes, spare))?;
        let (hv, mv) = (&mut self.hv, &mut self.mv);
        modes
            .iter()
            .all(|mode| {
                mode.lambda < 0.0
                    && relative_residual(h, m, &mode.v, (hv, mv), resolution).0 <= ACCEPT
            })
            .then_some(())
    }

    /// The eigenpairs of the `k` lowest eigenvalues (and of any cluster the
    /// `k`-th belongs to) among those below `hi`, where `count_hi` eigenvalues
    /// lie below `hi` (`k ≤ count_hi`): all Ritz pairs on the vectors found,
    /// ascending, into `modes`.
    fn modes_below(
        &mut self,
        h: &SymBanded,
        m: &SymBanded,
        (hi, count_hi): (f64, usize),
        k: usize,
        resolution: f64,
        modes: (&mut Vec<Mode>, &mut Vec<Mode>),
    ) -> Option<()> {
        let lo = self.lower_bound(h, m, resolution)?.min(hi - resolution);
        self.open.clear();
        self.brackets.clear();
        self.open.push((lo, hi, 0, count_hi));
        while let Some((a, b, ca, cb)) = self.open.pop() {
            if cb <= ca || ca >= k {
                continue;
            }
            let scale = resolution + a.abs().max(b.abs());
            let width = b - a;
            let mid = 0.5 * (a + b);
            let cluster = self.grouping.map_or(CLUSTER, |g| g.0);
            if (cb - ca == 1 && width <= ISOLATED * scale)
                || width <= cluster * scale
                || mid <= a
                || mid >= b
            {
                self.brackets.push((a, b, cb - ca));
                continue;
            }
            // Rounding can make the inertia counts of a nearly singular
            // `H − θM` non-monotone in θ; the count at the midpoint is kept
            // between the ends'.
            let cm = self.count(h, m, mid, resolution)?.clamp(ca, cb);
            self.open.push((mid, b, cm, cb));
            self.open.push((a, mid, ca, cm));
        }
        let dim = h.n();
        self.used = 0;
        for j in 0..self.brackets.len() {
            let (a, b, size) = self.brackets[j];
            let first = self.used;
            for i in 0..size {
                self.push_vector(start_vector(dim, first + i));
            }
            // from the bracket's midpoint, moving the shift within the bracket
            let steps = match self.grouping {
                Some((_, steps)) if size > 1 => steps,
                _ => STEPS,
            };
            self.refine(
                h,
                m,
                first,
                (a, b),
                (0.5 * (a + b), steps),
                b - a,
                resolution,
            )?;
        }
        self.rayleigh_ritz(h, m, modes)
    }

    /// Whether the Rayleigh quotient `ρ = vᵀHv` of `vectors[j]` (`vᵀMv = 1`)
    /// has a relative residual `‖Hv − ρMv‖ / (‖Mv‖ (|ρ| + resolution))` of at
    /// most [`RESIDUAL`]; and `ρ`.
    fn converged(
        &mut self,
        h: &SymBanded,
        m: &SymBanded,
        j: usize,
        resolution: f64,
    ) -> (bool, f64) {
        let buffers = (&mut self.hv, &mut self.mv);
        let (residual, rho) = relative_residual(h, m, &self.vectors[j], buffers, resolution);
        (residual <= RESIDUAL, rho)
    }

    /// Inverse iteration of `vectors[first..used]` (M-orthonormal to the
    /// vectors before them at every step) from the shift `theta` in the bracket
    /// `(a, b]`, `steps` steps per shift: one shift for several vectors (a
    /// cluster); for one (an isolated eigenvalue) the shift then moves to the
    /// Rayleigh quotient while that stays in the bracket (Rayleigh quotient
    /// iteration, cubic near the eigenvalue), at most [`MAX_SHIFTS`] shifts,
    /// until [`Slicing::converged`]. A shift that is an eigenvalue exactly is
    /// moved by a quarter of `width`. `None` if a vector vanishes in the
    /// orthonormalization.
    #[allow(clippy::too_many_arguments)]
    fn refine(
        &mut self,
        h: &SymBanded,
        m: &SymBanded,
        first: usize,
        (a, b): (f64, f64),
        (mut theta, steps): (f64, usize),
        width: f64,
        resolution: f64,
    ) -> Option<()> {
        let size = self.used - first;
        ensure(&mut self.solved, size, h.n());
        for _ in 0..MAX_SHIFTS {
            self.factor(h, m, theta, width);
            let mut overflow = false;
            for _ in 0..steps {
                for (v, x) in self.vectors[first..self.used].iter().zip(&mut self.solved) {
                    m.mul_vec_into(v, x);
                    self.lu.solve_in_place(x);
                }
                // a shift at an eigenvalue to rounding (a pivot of the size of
                // rounding errors) can overflow: the vectors are then kept
                overflow = self.solved[..size].iter().flatten().any(|x| !x.is_finite());
                if overflow {
                    break;
                }
                for (v, x) in self.vectors[first..self.used]
                    .iter_mut()
                    .zip(&mut self.solved)
                {
                    std::mem::swap(v, x);
                }
                orthonormalize(&mut self.vectors[..self.used], first, m)?;
            }
            if overflow || size > 1 {
                break;
            }
            let (small, rho) = self.converged(h, m, first, resolution);
            if small {
                break;
            }
            if rho > a && rho <= b {
                theta = rho;
            }
        }
        Some(())
    }

    /// The Ritz pairs of `H v = λ M v` on the span of `vectors[..used]`
    /// (M-orthonormal), ascending, into `modes`: the `k × k` pencil reduced by
    /// the Cholesky factor of its `M` part and solved by Jacobi rotations.
    fn rayleigh_ritz(
        &mut self,
        h: &SymBanded,
        m: &SymBanded,
        (modes, spare): (&mut Vec<Mode>, &mut Vec<Mode>),
    ) -> Option<()> {
        let (k, n) = (self.used, h.n());
        let vectors = &self.vectors[..k];
        ensure(&mut self.hvs, k, n);
        ensure(&mut self.mvs, k, n);
        for ((v, hv), mv) in vectors.iter().zip(&mut self.hvs).zip(&mut self.mvs) {
            h.mul_vec_into(v, hv);
            m.mul_vec_into(v, mv);
        }
        let d = &mut self.dense;
        for a in d.arrays() {
            zeroed(a, k * k);
        }
        for i in 0..k {
            for j in 0..k {
                d.hk[i * k + j] =
                    0.5 * (dot(&vectors[i], &self.hvs[j]) + dot(&vectors[j], &self.hvs[i]));
                d.mk[i * k + j] =
                    0.5 * (dot(&vectors[i], &self.mvs[j]) + dot(&vectors[j], &self.mvs[i]));
            }
        }
        cholesky_dense(&d.mk, &mut d.l, k)?;
        invert_lower(&d.l, &mut d.linv, k)?;
        // c = L⁻¹ hk L⁻ᵀ, symmetrized
        multiply(&d.linv, &d.hk, &mut d.t, k, false);
        multiply(&d.t, &d.linv, &mut d.c, k, true);
        for i in 0..k {
            for j in i + 1..k {
                let s = 0.5 * (d.c[i * k + j] + d.c[j * k + i]);
                (d.c[i * k + j], d.c[j * k + i]) = (s, s);
            }
        }
        jacobi(&mut d.c, &mut d.q, k);
        // y = L⁻ᵀ q
        for i in 0..k {
            for j in 0..k {
                let mut s = 0.0;
                for p in 0..k {
                    s += d.linv[p * k + i] * d.q[p * k + j];
                }
                d.y[i * k + j] = s;
            }
        }
        d.order.clear();
        d.order.extend(0..k);
        let c = &d.c;
        d.order
            .sort_by(|&a, &b| c[a * k + a].total_cmp(&c[b * k + b]));
        let vectors = &self.vectors[..k];
        let (order, y, c) = (&self.dense.order, &self.dense.y, &self.dense.c);
        resize_modes(modes, spare, k);
        for (mode, &i) in modes.iter_mut().zip(order) {
            zeroed(&mut mode.v, n);
            for (j, u) in vectors.iter().enumerate() {
                mode.v
                    .iter_mut()
                    .zip(u)
                    .for_each(|(x, b)| *x += y[j * k + i] * b);
            }
            mode.lambda = c[i * k + i];
        }
        Some(())
    }
}

/// The relative residual `‖Hv − ρMv‖ / (‖Mv‖ (|ρ| + resolution))` of `v`
/// (`vᵀMv = 1`) and its Rayleigh quotient `ρ = vᵀHv`, with `H v` and `M v`
/// in `(hv, mv)`.
fn relative_residual(
    h: &SymBanded,
    m: &SymBanded,
    v: &[f64],
    (hv, mv): (&mut Vec<f64>, &mut Vec<f64>),
    resolution: f64,
) -> (f64, f64) {
    sized(hv, v.len());
    sized(mv, v.len());
    h.mul_vec_into(v, hv);
    m.mul_vec_into(v, mv);
    let rho = dot(v, hv);
    (ritz_residual(hv, mv, rho, resolution), rho)
}

/// The relative residual `‖Hv − ρ Mv‖ / (‖Mv‖ (|ρ| + resolution))` of the
/// Ritz pair `(ρ, v)`, from `hv = Hv` and `mv = Mv`.
pub(crate) fn ritz_residual(hv: &[f64], mv: &[f64], rho: f64, resolution: f64) -> f64 {
    let residual: f64 = hv.iter().zip(mv).map(|(x, y)| (x - rho * y).powi(2)).sum();
    residual.sqrt() / (dot(mv, mv).sqrt() * (rho.abs() + resolution))
}

/// The Cholesky factor `L` (lower, row-major) of the `k × k` symmetric `a`;
/// `None` unless `a` is positive definite.
fn cholesky_dense(a: &[f64], l: &mut [f64], k: usize) -> Option<()> {
    for j in 0..k {
        let mut d = a[j * k + j];
        for p in 0..j {
            d -= l[j * k + p] * l[j * k + p];
        }
        if !(d > 0.0) {
            return None;
        }
        let d = d.sqrt();
        l[j * k + j] = d;
        for i in j + 1..k {
            let mut s = a[i * k + j];
            for p in 0..j {
                s -= l[i * k + p] * l[j * k + p];
            }
            l[i * k + j] = s / d;
        }
    }
    Some(())
}

/// The inverse of the lower triangular `k × k` `l` (row-major) into `inv`;
/// `None` at a zero diagonal entry.
fn invert_lower(l: &[f64], inv: &mut [f64], k: usize) -> Option<()> {
    for j in 0..k {
        if l[j * k + j] == 0.0 {
            return None;
        }
        inv[j * k + j] = 1.0 / l[j * k + j];
        for i in j + 1..k {
            let mut s = 0.0;
            for p in j..i {
                s += l[i * k + p] * inv[p * k + j];
            }
            inv[i * k + j] = -s / l[i * k + i];
        }
    }
    Some(())
}

/// `out = a b` (`a bᵀ` where `transpose_b`) of `k × k` row-major arrays.
fn multiply(a: &[f64], b: &[f64], out: &mut [f64], k: usize, transpose_b: bool) {
    for i in 0..k {
        for j in 0..k {
            let mut s = 0.0;
            for p in 0..k {
                let bpj = if transpose_b {
                    b[j * k + p]
                } else {
                    b[p * k + j]
                };
                s += a[i * k + p] * bpj;
            }
            out[i * k + j] = s;
        }
    }
}

/// The eigenvalues (left on the diagonal of `c`) and eigenvectors (the
/// columns of `q`) of the symmetric `k × k` `c` (row-major) by cyclic Jacobi
/// rotations, until the off-diagonal part is below `ε` of the whole (at most
/// 60 sweeps; quadratic convergence makes it a handful).
fn jacobi(c: &mut [f64], q: &mut [f64], k: usize) {
    for i in 0..k {
        for j in 0..k {
            q[i * k + j] = if i == j { 1.0 } else { 0.0 };
        }
    }
    for _ in 0..60 {
        let total: f64 = c.iter().map(|x| x * x).sum();
        let off: f64 = (0..k)
            .flat_map(|i| (0..k).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| c[i * k + j] * c[i * k + j])
            .sum();
        if !(off > f64::EPSILON * f64::EPSILON * total) {
            return;
        }
        for p in 0..k {
            for r in p + 1..k {
                let apr = c[p * k + r];
                if apr == 0.0 {
                    continue;
                }
                let theta = (c[r * k + r] - c[p * k + p]) / (2.0 * apr);
                let t = if theta.abs() > 1e150 {
                    0.5 / theta
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                let cs = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * cs;
                for i in 0..k {
                    let (x, y) = (c[i * k + p], c[i * k + r]);
                    c[i * k + p] = cs * x - sn * y;
                    c[i * k + r] = sn * x + cs * y;
                }
                for i in 0..k {
                    let (x, y) = (c[p * k + i], c[r * k + i]);
                    c[p * k + i] = cs * x - sn * y;
                    c[r * k + i] = sn * x + cs * y;
                }
                for i in 0..k {
                    let (x, y) = (q[i * k + p], q[i * k + r]);
                    q[i * k + p] = cs * x - sn * y;
                    q[i * k + r] = sn * x + cs * y;
                }
            }
        }
    }
}

/// A deterministic start vector, different for each index (a low-discrepancy
/// sequence), so that it is not orthogonal to any fixed mode in practice.
pub(crate) fn start_vector(dim: usize, index: usize) -> impl Iterator<Item = f64> {
    let golden = 0.618_033_988_749_894_9;
    (0..dim).map(move |i| {
        ((i + 1) as f64 * golden * (index + 1) as f64 + 0.1 * index as f64).fract() - 0.5
    })
}

/// Modified Gram–Schmidt in `M` of `vectors[first..]` against all earlier ones and
/// each other; `None` if a vector vanishes (it lay in the span of the others).
fn orthonormalize(vectors: &mut [Vec<f64>], first: usize, m: &SymBanded) -> Option<()> {
    for j in first..vectors.len() {
        let (done, rest) = vectors.split_at_mut(j);
        let v = &mut rest[0];
        for _ in 0..2 {
            for u in done.iter() {
                let c = m.bilinear(v, u);
                v.iter_mut().zip(u).for_each(|(x, y)| *x -= c * y);
            }
        }
        let mut n = norm_m(m, v);
        if n.is_infinite() {
            // inverse iteration at a shift that is an eigenvalue to rounding
            // grows a vector whose square overflows: scaled first
            let big = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            v.iter_mut().for_each(|x| *x /= big);
            n = norm_m(m, v);
        }
        if !(n > 0.0) || !n.is_finite() {
            return None;
        }
        v.iter_mut().for_each(|x| *x /= n);
    }
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// Whether the guesses are refined without the bisection.
    fn refined(h: &SymBanded, m: &SymBanded, guess: &[Mode]) -> bool {
        let mut modes = guess.to_vec();
        Slicing::default()
            .refine_guesses(h, m, 1.0, (&mut modes, &mut vec![]))
            .is_some()
    }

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

    /// Two interleaved copies of the textbook second-difference matrix
    /// (`2` on the diagonal, `−1` beside it: eigenvalues `2 − 2 cos(jπ/(n +
    /// 1))`, here each twice), shifted by `−0.05` so that the lowest pairs are
    /// negative, in the identity metric and in a tridiagonal one coupling
    /// only each copy's own entries: `lowest_modes_grouped` gives the lowest
    /// eight, the pairs equal, as the closed form (identity) and the dense
    /// decomposition and `lowest_modes` (both) give them, with eigenvectors
    /// to the residual of rounding.
    #[test]
    fn grouped_lowest_modes_are_the_textbook_pairs() {
        let n = 60;
        let mut h = SymBanded::zeros(2 * n, 2);
        let mut coupled = SymBanded::zeros(2 * n, 2);
        for i in 0..n {
            for c in 0..2 {
                h.add(2 * i + c, 2 * i + c, 2.0 - 0.05);
                coupled.add(2 * i + c, 2 * i + c, 2.0 + 0.1 * (i % 3) as f64);
                if i + 1 < n {
                    h.add(2 * i + c, 2 * i + 2 + c, -1.0);
                    coupled.add(2 * i + c, 2 * i + 2 + c, 0.4);
                }
            }
        }
        let identity = {
            let mut m = SymBanded::zeros(2 * n, 2);
            m.add_diagonal(1.0);
            m
        };
        for (m, closed) in [(&identity, true), (&coupled, false)] {
            let res = resolution(&h, m);
            let grouped = lowest_modes_grouped(&h, m, 8, res, (1e-3, 6)).unwrap();
            let plain = lowest_modes(&h, m, 8, res).unwrap();
            let (exact, _) = dense(&h, m);
            assert!(grouped[0].lambda < 0.0 && grouped[2].lambda < 0.0);
            for (j, mode) in grouped.iter().enumerate() {
                let expect = if closed {
                    let q = (j / 2 + 1) as f64 * std::f64::consts::PI / (n + 1) as f64;
                    2.0 - 2.0 * q.cos() - 0.05
                } else {
                    exact[j]
                };
                assert!(
                    (mode.lambda - expect).abs() < 1e-12,
                    "{j}: {} vs {expect}",
                    mode.lambda
                );
                assert!((mode.lambda - exact[j]).abs() < 1e-12);
                assert!((mode.lambda - plain[j].lambda).abs() < 1e-12);
                let (hv, mv) = (h.mul_vec(&mode.v), m.mul_vec(&mode.v));
                let r: f64 = hv
                    .iter()
                    .zip(&mv)
                    .map(|(a, b)| (a - mode.lambda * b).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!(r < 1e-10, "{j}: residual {r:e}");
                assert!((dot(&mode.v, &mv) - 1.0).abs() < 1e-12);
            }
            for pair in grouped.chunks(2) {
                assert!((pair[0].lambda - pair[1].lambda).abs() < 1e-13);
            }
        }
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
                assert!(refined(&h, &m, &guesses[0]));
            }
            assert!(refined(&h, &m, &guesses[1]), "{lambdas:?}");
            assert!(!refined(&h, &m, &guesses[4]), "{lambdas:?}");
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
