//! The number type of every formula that is differentiated: `f64`, or a
//! forward-mode dual number carrying exact first ([`Grad`]) or first and second
//! ([`Hess`]) derivatives by `M` variables, so that one formula gives values,
//! gradients and Hessians.
//!
//! The dual numbers are fixed-size arrays with no optional parts, so that the
//! compiler unrolls their arithmetic; [`Hess`] keeps only the upper triangle of
//! its second derivatives. The crate's derivative tests check them against
//! central differences, and the unit tests below against `num-dual`.

// index loops over several arrays at once read as the formulas they compute
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A number type the strain formulas can be evaluated in: `f64`, [`Grad`] or [`Hess`].
pub trait Scalar:
    Copy
    + From<f64>
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// The value (real part).
    fn re(&self) -> f64;
    /// The square root (of a positive value).
    fn sqrt(&self) -> Self;
}

impl Scalar for f64 {
    #[inline]
    fn re(&self) -> f64 {
        *self
    }
    #[inline]
    fn sqrt(&self) -> f64 {
        f64::sqrt(*self)
    }
}

/// A value and its gradient by `M` variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grad<const M: usize> {
    pub re: f64,
    /// `∂/∂y_j`
    pub d: [f64; M],
}

impl<const M: usize> Grad<M> {
    /// Variable `j` of `M` at value `re`.
    #[inline]
    pub fn variable(re: f64, j: usize) -> Self {
        let mut d = [0.0; M];
        d[j] = 1.0;
        Grad { re, d }
    }
}

/// A value, its gradient and its Hessian by `M` variables; `h[i][j]` is set for
/// `i ≤ j` only (the lower triangle stays zero: read it through [`Hess::second`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hess<const M: usize> {
    pub re: f64,
    /// `∂/∂y_j`
    pub d: [f64; M],
    /// `∂²/∂y_i∂y_j` for `i ≤ j`
    pub h: [[f64; M]; M],
}

impl<const M: usize> Hess<M> {
    /// Variable `j` of `M` at value `re`.
    #[inline]
    pub fn variable(re: f64, j: usize) -> Self {
        let mut d = [0.0; M];
        d[j] = 1.0;
        Hess {
            re,
            d,
            h: [[0.0; M]; M],
        }
    }

    /// `∂²/∂y_i∂y_j` for any `i, j`.
    #[inline]
    pub fn second(&self, i: usize, j: usize) -> f64 {
        self.h[i.min(j)][i.max(j)]
    }

    /// `f(self)` for `f(re) = f0` with `f' = f1`, `f'' = f2` (the chain rule).
    #[inline]
    fn chain(&self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut out = Hess {
            re: f0,
            d: [0.0; M],
            h: [[0.0; M]; M],
        };
        for i in 0..M {
            out.d[i] = f1 * self.d[i];
            for j in i..M {
                out.h[i][j] = f1 * self.h[i][j] + f2 * self.d[i] * self.d[j];
            }
        }
        out
    }
}

macro_rules! scalar_ops {
    ($t:ident) => {
        impl<const M: usize> From<f64> for $t<M> {
            #[inline]
            fn from(re: f64) -> Self {
                $t { re, ..Self::zero() }
            }
        }
        impl<const M: usize> Add<f64> for $t<M> {
            type Output = Self;
            #[inline]
            fn add(mut self, c: f64) -> Self {
                self.re += c;
                self
            }
        }
        impl<const M: usize> Sub<f64> for $t<M> {
            type Output = Self;
            #[inline]
            fn sub(mut self, c: f64) -> Self {
                self.re -= c;
                self
            }
        }
        impl<const M: usize> Div<f64> for $t<M> {
            type Output = Self;
            /// The value divided (so that it equals the `f64` formula's to the
            /// bit), the derivatives multiplied by `1/c`.
            #[inline]
            fn div(self, c: f64) -> Self {
                let re = self.re / c;
                $t {
                    re,
                    ..self * (1.0 / c)
                }
            }
        }
        impl<const M: usize> Neg for $t<M> {
            type Output = Self;
            #[inline]
            fn neg(self) -> Self {
                self * -1.0
            }
        }
    };
}

scalar_ops!(Grad);
scalar_ops!(Hess);

impl<const M: usize> Grad<M> {
    #[inline]
    fn zero() -> Self {
        Grad {
            re: 0.0,
            d: [0.0; M],
        }
    }
}

impl<const M: usize> Hess<M> {
    #[inline]
    fn zero() -> Self {
        Hess {
            re: 0.0,
            d: [0.0; M],
            h: [[0.0; M]; M],
        }
    }
}

impl<const M: usize> Mul<f64> for Grad<M> {
    type Output = Self;
    #[inline]
    fn mul(mut self, c: f64) -> Self {
        self.re *= c;
        self.d.iter_mut().for_each(|x| *x *= c);
        self
    }
}

/// `Add` and `Sub` of two dual numbers, entry by entry (of [`Hess`], its
/// stored upper triangle).
macro_rules! entrywise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const M: usize> $trait for Grad<M> {
            type Output = Self;
            #[inline]
            fn $method(mut self, b: Self) -> Self {
                self.re $op b.re;
                for i in 0..M {
                    self.d[i] $op b.d[i];
                }
                self
            }
        }

        impl<const M: usize> $trait for Hess<M> {
            type Output = Self;
            #[inline]
            fn $method(mut self, b: Self) -> Self {
                self.re $op b.re;
                for i in 0..M {
                    self.d[i] $op b.d[i];
                    for j in i..M {
                        self.h[i][j] $op b.h[i][j];
                    }
                }
                self
            }
        }
    };
}

entrywise!(Add, add, +=);
entrywise!(Sub, sub, -=);

impl<const M: usize> Mul for Grad<M> {
    type Output = Self;
    #[inline]
    fn mul(self, b: Self) -> Self {
        let mut d = [0.0; M];
        for i in 0..M {
            d[i] = self.re * b.d[i] + b.re * self.d[i];
        }
        Grad {
            re: self.re * b.re,
            d,
        }
    }
}

impl<const M: usize> Div for Grad<M> {
    type Output = Self;
    #[inline]
    fn div(self, b: Self) -> Self {
        let inv = 1.0 / b.re;
        let re = self.re / b.re;
        let mut d = [0.0; M];
        for i in 0..M {
            d[i] = (self.d[i] - re * b.d[i]) * inv;
        }
        Grad { re, d }
    }
}

impl<const M: usize> Scalar for Grad<M> {
    #[inline]
    fn re(&self) -> f64 {
        self.re
    }
    #[inline]
    fn sqrt(&self) -> Self {
        let re = self.re.sqrt();
        let f1 = 0.5 / re;
        let mut d = [0.0; M];
        for i in 0..M {
            d[i] = f1 * self.d[i];
        }
        Grad { re, d }
    }
}

impl<const M: usize> Mul<f64> for Hess<M> {
    type Output = Self;
    #[inline]
    fn mul(mut self, c: f64) -> Self {
        self.re *= c;
        for i in 0..M {
            self.d[i] *= c;
            for j in i..M {
                self.h[i][j] *= c;
            }
        }
        self
    }
}

impl<const M: usize> Mul for Hess<M> {
    type Output = Self;
    #[inline]
    fn mul(self, b: Self) -> Self {
        let mut out = Hess::zero();
        out.re = self.re * b.re;
        for i in 0..M {
            out.d[i] = self.re * b.d[i] + b.re * self.d[i];
            for j in i..M {
                out.h[i][j] = self.re * b.h[i][j]
                    + b.re * self.h[i][j]
                    + self.d[i] * b.d[j]
                    + b.d[i] * self.d[j];
            }
        }
        out
    }
}

impl<const M: usize> Div for Hess<M> {
    type Output = Self;
    /// `c = a/b` from `a = c b`: `c' = (a' − c b')/b`,
    /// `c'' = (a'' − c b'' − c' b'ᵀ − b' c'ᵀ)/b`.
    #[inline]
    fn div(self, b: Self) -> Self {
        let inv = 1.0 / b.re;
        let mut out = Hess::zero();
        out.re = self.re / b.re;
        for i in 0..M {
            out.d[i] = (self.d[i] - out.re * b.d[i]) * inv;
        }
        for i in 0..M {
            for j in i..M {
                out.h[i][j] =
                    (self.h[i][j] - out.re * b.h[i][j] - out.d[i] * b.d[j] - b.d[i] * out.d[j])
                        * inv;
            }
        }
        out
    }
}

impl<const M: usize> Scalar for Hess<M> {
    #[inline]
    fn re(&self) -> f64 {
        self.re
    }
    /// `s = √a` from `a = s²`: `s' = a'/(2s)`, `s'' = (a'' − 2 s' s'ᵀ)/(2s)`.
    #[inline]
    fn sqrt(&self) -> Self {
        let s = self.re.sqrt();
        let f1 = 0.5 / s;
        self.chain(s, f1, -f1 * f1 / s)
    }
}

/// `num-dual`'s dual numbers as the test oracle of [`Grad`] and [`Hess`].
#[cfg(test)]
mod oracle {
    use super::Scalar;
    use num_dual::{Dual2SVec64, DualNum, DualSVec64};

    impl<const M: usize> Scalar for DualSVec64<M> {
        fn re(&self) -> f64 {
            self.re
        }
        fn sqrt(&self) -> Self {
            <Self as DualNum<f64>>::sqrt(self)
        }
    }

    impl<const M: usize> Scalar for Dual2SVec64<M> {
        fn re(&self) -> f64 {
            self.re
        }
        fn sqrt(&self) -> Self {
            <Self as DualNum<f64>>::sqrt(self)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual2SVec64, DualSVec64};

    /// A formula using every operation, generic over the number type.
    fn formula<T: Scalar>(y: [T; 3]) -> T {
        let [a, b, c] = y;
        let s = (a * a + b * b + 1.0).sqrt();
        let q = (a * b - c * 2.0) / (s + c * c + 0.5);
        -(q * s) + a / (b * b + 2.0) - (c - 0.3) * 1.5 + T::from(0.25) / s
    }

    #[test]
    fn dual_numbers_agree_with_num_dual() {
        for y in [[0.3, -1.2, 0.7], [2.0, 0.1, -0.4], [-0.8, 1.5, 1.1]] {
            let g = formula(std::array::from_fn(|j| Grad::<3>::variable(y[j], j)));
            let h = formula(std::array::from_fn(|j| Hess::<3>::variable(y[j], j)));
            let gd = formula::<DualSVec64<3>>(std::array::from_fn(|j| {
                DualSVec64::from_re(y[j]).derivative(j)
            }));
            let hd = formula::<Dual2SVec64<3>>(std::array::from_fn(|j| {
                Dual2SVec64::from_re(y[j]).derivative(j)
            }));
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-14 * (1.0 + b.abs());
            assert!(close(g.re, gd.re) && close(h.re, gd.re));
            // the values are the f64 formula's to the bit
            assert_eq!(formula(y), g.re);
            assert_eq!(formula(y), h.re);
            let gv = gd.eps.unwrap_generic(nalgebra::Const::<3>, nalgebra::U1);
            let hv = hd
                .v2
                .unwrap_generic(nalgebra::Const::<3>, nalgebra::Const::<3>);
            for i in 0..3 {
                assert!(close(g.d[i], gv[i]), "{} vs {}", g.d[i], gv[i]);
                assert!(close(h.d[i], gv[i]));
                for j in 0..3 {
                    assert!(close(h.second(i, j), hv[(i, j)]), "{i},{j}");
                }
            }
        }
    }
}
