//! Sparse factorizations of wide symmetric banded matrices, faer's
//! supernodal ones on an approximate minimum degree ordering, one thread:
//! Sylvester inertia counts (`LDLᵀ` without pivoting), Cholesky factors
//! (`LLᵀ`) and factors of indefinite matrices (`LBLᵀ` with Bunch–Kaufman
//! pivoting inside each supernode). A wide band ([`wide`]) is mostly zeros
//! inside the band where it comes from a mesh of two dimensions: the sparse
//! factor has less fill and runs dense blocks (`benches/sparse` measures it
//! against the banded one). A matrix's
//! pattern is its entries that are nonzero (for a pencil's count, those of
//! either matrix); a pattern's symbolic analysis is kept per thread, the
//! last [`KEPT`] of them, and made again only for another pattern.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, IntranodeLbltRef, LltRef,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};
use std::cell::RefCell;
use std::sync::Arc;

/// A factorization that [`crate::numerics::banded::SymBanded`] makes
/// sparse on a wide band, from the half-bandwidth [`Kind::from`] on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The inertia count's `LDLᵀ` ([`count_below`]).
    Inertia,
    /// The Cholesky factor ([`Cholesky`]).
    Cholesky,
    /// The factor of an indefinite matrix ([`Indefinite`]), where the
    /// banded one is an LU with interchanges.
    Indefinite,
}

impl Kind {
    /// The half-bandwidth from which this factorization is sparse: where the
    /// sparse one is faster on the 2-D Hessians of
    /// `configs/surface/turned.toml` at n = 32 (`benches/sparse`,
    /// docs/surface.md "Banded or sparse").
    pub const fn from(self) -> usize {
        match self {
            Kind::Inertia => 160,
            Kind::Cholesky => 128,
            Kind::Indefinite => 64,
        }
    }
}

/// Whether a factorization `kind` of a matrix of half-bandwidth `kd` is
/// sparse: from [`Kind::from`] on, unless `PELLICLE_BANDED` is set in the
/// environment at the first call (then every factor is banded: to measure
/// the banded factors on wide meshes, or to test one against the other).
pub fn wide(kind: Kind, kd: usize) -> bool {
    use std::sync::OnceLock;
    static BANDED: OnceLock<bool> = OnceLock::new();
    kd >= kind.from() && !*BANDED.get_or_init(|| std::env::var_os("PELLICLE_BANDED").is_some())
}

/// The symbolic analyses each thread keeps (a band's Hessian and its
/// metric, or a pencil, have different patterns).
const KEPT: usize = 4;

/// A lower pattern (by columns, checked once) and its supernodal symbolic
/// analysis.
#[derive(Debug)]
struct Pattern {
    shape: SymbolicSparseColMat<usize>,
    symbolic: SymbolicCholesky<usize>,
}

thread_local! {
    /// The patterns this thread factored last, the latest last.
    static PATTERNS: RefCell<Vec<Arc<Pattern>>> = const { RefCell::new(Vec::new()) };
    /// This thread's work memory for numeric factorizations and solves.
    static WORK: RefCell<MemBuffer> = RefCell::new(MemBuffer::new(StackReq::empty()));
    /// This thread's matrix values and `LDLᵀ` values of [`count_below`].
    static PIVOTS: RefCell<(Vec<f64>, Vec<f64>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// The rows of a symmetric banded pencil's two matrices above their
/// diagonal: row `j` of each from its diagonal entry on (its half-bandwidth
/// plus one entries, or fewer at the end; the second may be empty).
pub type Rows<'a> = &'a dyn Fn(usize) -> (&'a [f64], &'a [f64]);

/// The entries of column `j` of the lower triangle of `a − θ b` (`n × n`,
/// by its `rows`) where `a` or `b` is nonzero: each row index and value, in
/// increasing rows.
fn column_entries<'a>(
    n: usize,
    rows: Rows<'a>,
    theta: f64,
    j: usize,
) -> impl Iterator<Item = (usize, f64)> + 'a {
    let (ra, rb) = rows(j);
    ra.iter()
        .take(n - j)
        .enumerate()
        .filter_map(move |(d, &ad)| {
            let bd = rb.get(d).copied().unwrap_or(0.0);
            (ad != 0.0 || bd != 0.0).then(|| (j + d, ad - theta * bd))
        })
}

/// The lower triangle of `a − θ b` (`n × n`, by its `rows`) by columns
/// (`col_ptr`, `row_idx`) on the entries where `a` or `b` is nonzero, its
/// values into `values`.
fn lower(n: usize, rows: Rows, theta: f64, values: &mut Vec<f64>) -> (Vec<usize>, Vec<usize>) {
    let (mut col_ptr, mut row_idx) = (vec![0], vec![]);
    values.clear();
    for j in 0..n {
        for (i, v) in column_entries(n, rows, theta, j) {
            row_idx.push(i);
            values.push(v);
        }
        col_ptr.push(row_idx.len());
    }
    (col_ptr, row_idx)
}

/// The symbolic analysis of the lower pattern `(col_ptr, row_idx)` of an
/// `n × n` matrix, supernodal, kept as this thread's latest (the oldest
/// dropped); `None` where faer refuses it.
fn analysed(n: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Option<Arc<Pattern>> {
    let shape = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
    let params = CholeskySymbolicParams {
        supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
        ..Default::default()
    };
    let symbolic =
        factorize_symbolic_cholesky(shape.as_ref(), Side::Lower, SymmetricOrdering::Amd, params)
            .ok()?;
    let pattern = Arc::new(Pattern { shape, symbolic });
    PATTERNS.with_borrow_mut(|kept| {
        if kept.len() == KEPT {
            kept.remove(0);
        }
        kept.push(pattern.clone());
    });
    Some(pattern)
}

/// `f` on this thread's work memory, grown to at least `req` (`None` where
/// it cannot be allocated).
fn in_work<R>(req: StackReq, f: impl FnOnce(&mut MemStack) -> R) -> Option<R> {
    WORK.with_borrow_mut(|work| {
        let bytes = req.unaligned_bytes_required();
        if work.len() < bytes {
            *work = MemBuffer::try_new(StackReq::new::<u8>(bytes)).ok()?;
        }
        Some(f(MemStack::new(work)))
    })
}

/// The matrix `a − θ b` (by its `rows`) on its analysed pattern: the
/// pattern, its values into `values`. A pattern this thread keeps is filled
/// in one pass over the band (and becomes the latest); another is analysed.
fn matrix(n: usize, rows: Rows, theta: f64, values: &mut Vec<f64>) -> Option<Arc<Pattern>> {
    let kept: Vec<Arc<Pattern>> = PATTERNS.with_borrow(|kept| kept.iter().rev().cloned().collect());
    for pattern in kept {
        if pattern.fill(n, rows, theta, values) {
            PATTERNS.with_borrow_mut(|kept| {
                kept.retain(|p| !Arc::ptr_eq(p, &pattern));
                kept.push(pattern.clone());
            });
            return Some(pattern);
        }
    }
    let (col_ptr, row_idx) = lower(n, rows, theta, values);
    analysed(n, col_ptr, row_idx)
}

impl Pattern {
    /// Whether the nonzero entries of `a − θ b` (`n × n`, by its `rows`) are
    /// this pattern; then their values are in `values`.
    fn fill(&self, n: usize, rows: Rows, theta: f64, values: &mut Vec<f64>) -> bool {
        let (col_ptr, row_idx) = (self.shape.col_ptr(), self.shape.row_idx());
        if col_ptr.len() != n + 1 {
            return false;
        }
        values.clear();
        for j in 0..n {
            let mut at = row_idx[col_ptr[j]..col_ptr[j + 1]].iter();
            for (i, v) in column_entries(n, rows, theta, j) {
                if at.next() != Some(&i) {
                    return false;
                }
                values.push(v);
            }
            if at.next().is_some() {
                return false;
            }
        }
        true
    }

    /// The matrix of this pattern with the `values`.
    fn with<'a>(&'a self, values: &'a [f64]) -> SparseColMatRef<'a, usize, f64> {
        SparseColMatRef::new(self.shape.as_ref(), values)
    }
}

/// `x` as a column for faer.
fn column(x: &mut [f64]) -> MatMut<'_, f64> {
    let n = x.len();
    MatMut::from_column_major_slice_mut(x, n, 1)
}

/// The number of eigenvalues of `a v = λ b v` below `theta` (`a`, `b`
/// symmetric `n × n` by their banded `rows`, `b` positive definite) by the
/// negative pivots of the sparse `LDLᵀ` of `a − θ b`; `None` where a pivot
/// vanishes or is not finite (the banded count then decides: it takes a
/// vanishing pivot as negative).
pub fn count_below(n: usize, rows: Rows, theta: f64) -> Option<usize> {
    PIVOTS.with_borrow_mut(|(values, pivots)| {
        let pattern = matrix(n, rows, theta, values)?;
        let symbolic = &pattern.symbolic;
        pivots.resize(symbolic.len_val(), 0.0);
        let req = symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default());
        in_work(req, |stack| {
            symbolic
                .factorize_numeric_ldlt(
                    pivots,
                    pattern.with(values),
                    Side::Lower,
                    LdltRegularization::default(),
                    Par::Seq,
                    stack,
                    Default::default(),
                )
                .ok()
        })??;
        negative_pivots(symbolic, pivots)
    })
}

/// The negative pivots of the supernodal factor `values` of `symbolic`;
/// `None` where one is zero or not finite.
fn negative_pivots(symbolic: &SymbolicCholesky<usize>, values: &[f64]) -> Option<usize> {
    let SymbolicCholeskyRaw::Supernodal(s) = symbolic.raw() else {
        return None;
    };
    let factor = SupernodalLdltRef::new(s, values);
    let mut below = 0;
    for k in 0..s.n_supernodes() {
        let block = factor.supernode(k).val();
        for j in 0..block.ncols() {
            let d = block[(j, j)];
            if !d.is_finite() || d == 0.0 {
                return None;
            }
            below += usize::from(d < 0.0);
        }
    }
    Some(below)
}

/// A sparse Cholesky factor `A = Pᵀ L Lᵀ P` (`P` the ordering's
/// permutation) of a symmetric positive definite matrix. The default holds
/// no factor.
#[derive(Clone, Debug, Default)]
pub struct Cholesky {
    pattern: Option<Arc<Pattern>>,
    /// The factored matrix's values on its pattern.
    input: Vec<f64>,
    values: Vec<f64>,
}

impl Cholesky {
    /// Factors `a + s b` (`n × n`, by the banded `rows` of `a` and `b`) into
    /// this, reusing its storage: `Some(true)` where it is factored,
    /// `Some(false)` where a pivot is not positive (the matrix is not
    /// positive definite), `None` where faer cannot analyse it.
    pub fn factor(&mut self, n: usize, rows: Rows, s: f64) -> Option<bool> {
        self.pattern = None;
        let pattern = matrix(n, rows, -s, &mut self.input)?;
        let symbolic = &pattern.symbolic;
        self.values.resize(symbolic.len_val(), 0.0);
        let req = symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default());
        let factored = in_work(req, |stack| {
            symbolic
                .factorize_numeric_llt(
                    &mut self.values,
                    pattern.with(&self.input),
                    Side::Lower,
                    Default::default(),
                    Par::Seq,
                    stack,
                    Default::default(),
                )
                .is_ok()
        })?;
        if factored {
            self.pattern = Some(pattern);
        }
        Some(factored)
    }

    /// Solves `A x = b` in place (`b` becomes `x`); all NaN where this
    /// holds no factor (its factorization failed) or the solve's work
    /// memory cannot be allocated.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let solved = self.pattern.as_ref().and_then(|pattern| {
            let symbolic = &pattern.symbolic;
            let req = symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
            in_work(req, |stack| {
                LltRef::new(symbolic, &self.values).solve_in_place_with_conj(
                    Conj::No,
                    column(b),
                    Par::Seq,
                    stack,
                )
            })
        });
        if solved.is_none() {
            b.fill(f64::NAN);
        }
    }
}

/// A sparse factor `A = Pᵀ L B Lᵀ P` of a symmetric, possibly indefinite,
/// matrix: `B` block diagonal with 1 × 1 and 2 × 2 blocks (Bunch–Kaufman
/// pivoting inside each supernode), `P` the ordering's permutation and the
/// pivoting's. The default holds no factor.
#[derive(Clone, Debug, Default)]
pub struct Indefinite {
    pattern: Option<Arc<Pattern>>,
    /// The factored matrix's values on its pattern.
    input: Vec<f64>,
    values: Vec<f64>,
    subdiagonal: Vec<f64>,
    forward: Vec<usize>,
    inverse: Vec<usize>,
}

impl Indefinite {
    /// Factors the symmetric `a` (`n × n`, by its banded `rows`, the upper
    /// band from each diagonal entry on) into this, reusing its storage:
    /// `Some(true)` where it is factored, `Some(false)` where an entry of
    /// the factor is not finite or a 1 × 1
    /// pivot vanishes (pivoting inside a supernode cannot avoid it; a
    /// banded LU with interchanges across the whole band may), `None`
    /// where faer cannot analyse it.
    pub fn factor<'a>(&mut self, n: usize, rows: &'a dyn Fn(usize) -> &'a [f64]) -> Option<bool> {
        self.pattern = None;
        let pencil = |j: usize| (rows(j), &[][..]);
        let pattern = matrix(n, &pencil, 0.0, &mut self.input)?;
        let symbolic = &pattern.symbolic;
        self.values.resize(symbolic.len_val(), 0.0);
        self.subdiagonal.resize(n, 0.0);
        for p in [&mut self.forward, &mut self.inverse] {
            p.resize(n, 0);
        }
        let params = Default::default();
        let req = symbolic.factorize_numeric_intranode_lblt_scratch::<f64>(Par::Seq, params);
        in_work(req, |stack| {
            symbolic.factorize_numeric_intranode_lblt(
                &mut self.values,
                &mut self.subdiagonal,
                &mut self.forward,
                &mut self.inverse,
                pattern.with(&self.input),
                Side::Lower,
                Par::Seq,
                stack,
                params,
            );
        })?;
        let sound = self
            .values
            .iter()
            .chain(&self.subdiagonal)
            .all(|x| x.is_finite())
            && self.pivots_nonzero(&pattern.symbolic);
        if sound {
            self.pattern = Some(pattern);
        }
        Some(sound)
    }

    /// Whether every 1 × 1 pivot of the factor is nonzero (a 2 × 2 block
    /// is where the subdiagonal entry beside it is nonzero).
    fn pivots_nonzero(&self, symbolic: &SymbolicCholesky<usize>) -> bool {
        let SymbolicCholeskyRaw::Supernodal(s) = symbolic.raw() else {
            return false;
        };
        let factor = SupernodalLdltRef::new(s, &self.values);
        let mut k = 0;
        for node in 0..s.n_supernodes() {
            let block = factor.supernode(node).val();
            for j in 0..block.ncols() {
                let in_block =
                    self.subdiagonal[k] != 0.0 || (k > 0 && self.subdiagonal[k - 1] != 0.0);
                if !in_block && block[(j, j)] == 0.0 {
                    return false;
                }
                k += 1;
            }
        }
        true
    }

    /// Solves `A x = b` in place (`b` becomes `x`); all NaN where this
    /// holds no factor (its factorization failed) or the solve's work
    /// memory cannot be allocated.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let solved = self.pattern.as_ref().and_then(|pattern| {
            let symbolic = &pattern.symbolic;
            let perm = PermRef::new_checked(&self.forward, &self.inverse, b.len());
            let req = symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
            in_work(req, |stack| {
                IntranodeLbltRef::new(symbolic, &self.values, &self.subdiagonal, perm)
                    .solve_in_place_with_conj(Conj::No, column(b), Par::Seq, stack)
            })
        });
        if solved.is_none() {
            b.fill(f64::NAN);
        }
    }
}
