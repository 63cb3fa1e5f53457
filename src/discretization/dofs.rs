//! Which spline coefficients are free and which the boundary conditions fix.

use crate::numerics::banded::SymBanded;

/// Fixed or free status of every coefficient of `fields` spline fields with `n`
/// coefficients each. Coefficients are interleaved, `(i, f) → i * fields + f`, so
/// that the Hessian of a local energy is banded.
#[derive(Clone, Debug, PartialEq)]
pub struct Dofs {
    n: usize,
    fields: usize,
    /// For each interleaved coefficient: `Ok(free index)` or `Err(fixed value)`.
    slots: Vec<Result<usize, f64>>,
    /// The interleaved index of each free coefficient.
    full_of_free: Vec<usize>,
    free: usize,
}

impl Dofs {
    /// `fixed(i, f)` returns the value of coefficient `i` of field `f` if it is fixed.
    pub fn new(n: usize, fields: usize, fixed: impl Fn(usize, usize) -> Option<f64>) -> Self {
        let mut slots = Vec::with_capacity(n * fields);
        let mut free = 0;
        for i in 0..n {
            for f in 0..fields {
                match fixed(i, f) {
                    Some(v) => slots.push(Err(v)),
                    None => {
                        slots.push(Ok(free));
                        free += 1;
                    }
                }
            }
        }
        let full_of_free = (0..slots.len()).filter(|&s| slots[s].is_ok()).collect();
        Dofs {
            n,
            fields,
            slots,
            full_of_free,
            free,
        }
    }

    /// Number of free coefficients.
    pub fn free(&self) -> usize {
        self.free
    }

    /// Coefficients per field.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of fields.
    pub fn fields(&self) -> usize {
        self.fields
    }

    /// Free index of coefficient `i` of field `f`, if it is free.
    pub fn index(&self, i: usize, f: usize) -> Option<usize> {
        self.slots[i * self.fields + f].ok()
    }

    /// Writes the interleaved full coefficients for free coefficients `x` to
    /// `out` (entry `i · fields + f`; resized to `n · fields`).
    pub fn fill(&self, x: &[f64], out: &mut Vec<f64>) {
        out.resize(self.slots.len(), 0.0);
        for (o, s) in out.iter_mut().zip(&self.slots) {
            *o = match *s {
                Ok(k) => x[k],
                Err(v) => v,
            };
        }
    }

    /// Writes the free entries of `full`, an array by the interleaved full
    /// coefficients (entry `i · fields + f`), to `out` (by free index).
    pub fn free_entries(&self, full: &[f64], out: &mut [f64]) {
        for (v, s) in full.iter().zip(&self.slots) {
            if let Ok(k) = *s {
                out[k] = *v;
            }
        }
    }

    /// Writes the free rows and columns of `full`, a symmetric banded matrix by
    /// the interleaved full coefficients, to `out` (by free index; the same
    /// half-bandwidth, which the free ordering never widens).
    pub fn free_band(&self, full: &SymBanded, out: &mut SymBanded) {
        let kd = out.kd();
        let free = &self.full_of_free;
        for (i, &si) in free.iter().enumerate() {
            let (from, to) = (full.upper_row(si), out.upper_row_mut(i));
            // where the next kd free coefficients are the next kd full ones
            // (no fixed one among them), the row is the full row
            if free.get(i + kd) == Some(&(si + kd)) {
                to.copy_from_slice(from);
                continue;
            }
            for (d, o) in to.iter_mut().enumerate() {
                *o = match free.get(i + d) {
                    Some(&sj) if sj - si <= kd => from[sj - si],
                    _ => 0.0,
                };
            }
        }
    }

    /// Whether coefficient `i` of field `f` is fixed.
    pub fn is_fixed(&self, i: usize, f: usize) -> bool {
        self.slots[i * self.fields + f].is_err()
    }

    /// The full coefficient array of field `f` for free coefficients `x`.
    pub fn field(&self, x: &[f64], f: usize) -> Vec<f64> {
        (0..self.n)
            .map(|i| match self.slots[i * self.fields + f] {
                Ok(k) => x[k],
                Err(v) => v,
            })
            .collect()
    }

    /// All fields' full coefficient arrays, `[field][i]`.
    pub fn fields_of(&self, x: &[f64]) -> Vec<Vec<f64>> {
        (0..self.fields).map(|f| self.field(x, f)).collect()
    }

    /// The free coefficients of full coefficient arrays `coeffs[field][i]`
    /// (fixed entries of `coeffs` are ignored).
    pub fn free_of(&self, coeffs: &[Vec<f64>]) -> Vec<f64> {
        let mut x = vec![0.0; self.free];
        for i in 0..self.n {
            for f in 0..self.fields {
                if let Ok(k) = self.slots[i * self.fields + f] {
                    x[k] = coeffs[f][i];
                }
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The free band is the dense full matrix's free rows and columns, with
    /// fixed coefficients at the ends, in the middle, and none (the rows copied
    /// whole, the rows near a fixed one entry by entry).
    #[test]
    fn the_free_band_is_the_free_rows_and_columns() {
        let (n, fields, kd) = (7, 3, 5);
        let cases: [&dyn Fn(usize, usize) -> Option<f64>; 3] = [
            &|i, f| (i == 0 || i == n - 1 && f == 2).then_some(1.0),
            &|i, f| (i == 3 && f == 1).then_some(1.0),
            &|_, _| None,
        ];
        for fixed in cases {
            let dofs = Dofs::new(n, fields, fixed);
            let size = n * fields;
            let mut full = SymBanded::zeros(size, kd);
            for i in 0..size {
                for j in i..(i + kd + 1).min(size) {
                    full.add(i, j, (1 + i * 31 + j * 7) as f64);
                }
            }
            let mut out = SymBanded::zeros(dofs.free(), kd);
            dofs.free_band(&full, &mut out);
            let (dense, free) = (full.to_dense(), out.to_dense());
            let rows = &dofs.full_of_free;
            for (a, &i) in rows.iter().enumerate() {
                for (b, &j) in rows.iter().enumerate() {
                    let expect = if a.abs_diff(b) <= kd {
                        dense[(i, j)]
                    } else {
                        0.0
                    };
                    assert_eq!(free[(a, b)], expect, "({a}, {b})");
                }
            }
        }
    }
}
