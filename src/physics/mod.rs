//! The continuum model of MODEL.md §1–4 and §7 at one point, with no splines:
//! the jet of an axisymmetric surface from the fields ([`kinematics`]), its
//! fundamental forms ([`strain`]), the strains of any surface from its forms
//! ([`forms`]), the general surface of fields of `(u, v)` ([`surface`]), and
//! the energy density ([`energy`]). Imports only [`crate::numerics`]'s scalar.

pub mod energy;
pub mod forms;
pub mod kinematics;
pub mod strain;
pub mod surface;
