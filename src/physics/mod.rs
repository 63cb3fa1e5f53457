//! The continuum model of MODEL.md §1–4 at one point, with no splines: the jet
//! of a surface from the fields ([`kinematics`]), its strains ([`strain`]) and
//! the energy density ([`energy`]). Imports only [`crate::numerics`]'s scalar.

pub mod energy;
pub mod kinematics;
pub mod strain;
