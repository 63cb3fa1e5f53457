//! `pellicle`: stable shapes of euglenid pellicles from the full B-spline elastic
//! energy (and, in later stages, the transition paths between them).
//!
//! Data flows one way: [`scene`] → [`bspline`] bases → a [`landscape::Landscape`]
//! ([`full`]) → the endpoint finder ([`minimize`]) → HDF5 ([`shapefile`]).
//! The minimizer knows only the landscape trait; the physics knows no optimizer.

pub mod adapt;
pub mod assembly;
pub mod banded;
pub mod bspline;
pub mod chain;
pub mod compare;
pub mod converge;
pub mod dofs;
pub mod energy;
pub mod error;
pub mod fold;
pub mod full;
pub mod gauss;
pub mod guess;
pub mod h5;
pub mod inextensible;
pub mod landscape;
pub mod metric;
pub mod minimize;
pub mod model;
pub mod neb;
pub mod nested;
pub mod pathfile;
pub mod progress;
pub mod projection;
pub mod reduced;
pub mod report;
pub mod samples;
pub mod scene;
pub mod shapefile;
pub mod slicing;
pub mod stiffen;
pub mod strain;
pub mod transition;
