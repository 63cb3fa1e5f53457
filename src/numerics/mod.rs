//! Numerics that know no pellicle: the [`landscape::Landscape`] trait (a smooth
//! function with exact gradient and banded Hessian), banded linear algebra
//! (wide bands' inertia counts by a sparse factorization, [`sparse`]),
//! metrics, spectrum slicing, Gauss rules, dual-number scalars, the choice of
//! the CPU's wide vector instructions ([`wide`]), the endpoint
//! finder ([`minimize`]), the nudged elastic band ([`neb`]) and networks of
//! minima ([`network`]). Tested on
//! textbook potentials; imports nothing else of the crate. Its errors are its
//! own ([`minimize::MinimizeError`], [`neb::NebError`]).

pub mod banded;
pub mod continuation;
pub mod deflation;
pub mod fold;
pub mod gauss;
pub mod lanczos;
pub mod landscape;
pub mod metric;
pub mod minimize;
pub mod neb;
pub mod network;
pub mod resume;
pub mod scalar;
pub mod slicing;
pub mod sparse;
pub mod vector;
pub mod wide;

/// An observer of the endpoint finder and of the band that ignores everything.
pub struct Silent;
impl argmin::core::observers::Observe<minimize::NewtonState> for Silent {}
impl argmin::core::observers::Observe<minimize::LbfgsState> for Silent {}
impl neb::BandObserver for Silent {
    fn iteration(&mut self, _row: &neb::HistoryRow, _climbing: Option<usize>) {}
}
