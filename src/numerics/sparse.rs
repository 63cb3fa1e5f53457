//! Sylvester inertia counts of wide symmetric banded pencils by a sparse
//! `LDLᵀ` factorization (faer's supernodal one, on an approximate minimum
//! degree ordering, one thread). A band whose half-bandwidth is at least
//! [`WIDE`] is mostly zeros inside the band where it comes from a mesh of
//! two dimensions: the sparse factor has less fill and runs dense blocks
//! (`benches/sparse` measures it against the banded one). The pattern is
//! the entries where either matrix of the pencil is nonzero; its symbolic
//! analysis is kept per thread and made again only for another pattern.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Par, Side};
use std::cell::RefCell;

/// The half-bandwidth from which `SymBanded::count_below` factors sparse.
pub const WIDE: usize = 256;

/// A pattern's symbolic analysis and the work arrays of its numeric factor.
struct Analysed {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    work: MemBuffer,
}

thread_local! {
    /// The last pattern this thread factored.
    static LAST: RefCell<Option<Analysed>> = const { RefCell::new(None) };
}

/// The rows of a symmetric banded pencil's two matrices above their
/// diagonal: row `j` of each from its diagonal entry on (its half-bandwidth
/// plus one entries, or fewer at the end).
pub type Rows<'a> = &'a dyn Fn(usize) -> (&'a [f64], &'a [f64]);

/// The lower triangle of `a − θ b` (`n × n`, by its `rows`) by columns
/// (`col_ptr`, `row_idx`, the values) on the entries where `a` or `b` is
/// nonzero.
fn lower(n: usize, rows: Rows, theta: f64) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let (mut col_ptr, mut row_idx, mut values) = (vec![0], vec![], vec![]);
    for j in 0..n {
        let (ra, rb) = rows(j);
        for (d, &ad) in ra.iter().enumerate().take(n - j) {
            let bd = rb.get(d).copied().unwrap_or(0.0);
            if ad != 0.0 || bd != 0.0 {
                row_idx.push(j + d);
                values.push(ad - theta * bd);
            }
        }
        col_ptr.push(row_idx.len());
    }
    (col_ptr, row_idx, values)
}

/// The symbolic analysis of the lower pattern `(col_ptr, row_idx)` of an
/// `n × n` matrix, supernodal, with its numeric work arrays.
fn analyse(n: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Option<Analysed> {
    let pattern = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
    let params = CholeskySymbolicParams {
        supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
        ..Default::default()
    };
    let symbolic =
        factorize_symbolic_cholesky(pattern, Side::Lower, SymmetricOrdering::Amd, params).ok()?;
    let values = vec![0.0; symbolic.len_val()];
    let work = MemBuffer::try_new(
        symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
    )
    .ok()?;
    Some(Analysed {
        col_ptr,
        row_idx,
        symbolic,
        values,
        work,
    })
}

/// The number of eigenvalues of `a v = λ b v` below `theta` (`a`, `b`
/// symmetric `n × n` by their banded `rows`, `b` positive definite) by the
/// negative pivots of the sparse `LDLᵀ` of `a − θ b`; `None` where a pivot
/// vanishes or is not finite (the banded count then decides: it takes a
/// vanishing pivot as negative).
pub fn count_below(n: usize, rows: Rows, theta: f64) -> Option<usize> {
    let (col_ptr, row_idx, values) = lower(n, rows, theta);
    LAST.with_borrow_mut(|last| {
        let same = last
            .as_ref()
            .is_some_and(|l| l.col_ptr == col_ptr && l.row_idx == row_idx);
        if !same {
            *last = Some(analyse(n, col_ptr, row_idx)?);
        }
        let l = last.as_mut()?;
        let matrix = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, &l.col_ptr, None, &l.row_idx),
            &values,
        );
        l.symbolic
            .factorize_numeric_ldlt(
                &mut l.values,
                matrix,
                Side::Lower,
                LdltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut l.work),
                Default::default(),
            )
            .ok()?;
        negative_pivots(&l.symbolic, &l.values)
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
