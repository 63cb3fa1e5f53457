//! Fields as B-splines: knot vectors and bases at Gauss points ([`bspline`]), the
//! free and fixed coefficients ([`dofs`]), a density's integral assembled into a
//! landscape with exact gradient and banded Hessian ([`assembly`]), the
//! locking-free projection of the stretching strains ([`projection`]), and
//! for surfaces without axial symmetry the periodic bases in `u`
//! ([`periodic`]) and the tensor-product landscape of a density of the
//! surface's jet ([`tensor`]). Knows no pellicle: a density is any function
//! of local field values.

pub mod assembly;
pub mod bspline;
pub mod dofs;
pub mod periodic;
pub mod projection;
pub mod tensor;
