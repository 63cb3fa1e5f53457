//! The number type of every formula that is differentiated: `f64` or a
//! forward-mode dual number, so that one formula gives values, gradients and
//! Hessians.

use num_dual::DualNum;

/// A number type the strain formulas can be evaluated in: `f64` or a dual number.
pub trait Scalar: DualNum<f64> + Copy {}
impl<T: DualNum<f64> + Copy> Scalar for T {}
