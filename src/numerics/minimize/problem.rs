//! A [`Landscape`] seen through argmin's problem traits.

use crate::numerics::landscape::Landscape;
use argmin::core::{CostFunction, Error, Gradient};

/// Wraps a landscape for argmin. Outside the landscape's domain the cost is `+∞`,
/// so line searches and trust regions reject such points as failed steps.
pub struct LandscapeProblem<'a, L: ?Sized>(pub &'a L);

impl<L: Landscape + ?Sized> CostFunction for LandscapeProblem<'_, L> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, Error> {
        Ok(self.0.energy(x).unwrap_or(f64::INFINITY))
    }
}

impl<L: Landscape + ?Sized> Gradient for LandscapeProblem<'_, L> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    /// The gradient; at an inadmissible point (which a line search may probe) it
    /// is reported as an error rather than as NaN.
    fn gradient(&self, x: &Vec<f64>) -> Result<Vec<f64>, Error> {
        self.0
            .gradient(x)
            .map(|(_, g)| g)
            .ok_or_else(|| Error::msg("the gradient was requested at an inadmissible shape"))
    }
}
