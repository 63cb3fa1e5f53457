//! What the program does with a scene: initial guesses ([`guess`]), one shape
//! ([`relax`]), the endpoint finder with nested levels and stiffening stages
//! ([`nested`], [`stiffen`]; their norms and the band's metric, [`norms`]),
//! the reduced model's constraints ([`inextensible`]), adaptive knots
//! ([`adapt`]; what the relaxations report, [`outcome`]), transitions and
//! chains of bands ([`transition`], [`stiffen_band`], [`chain`]; the lowest
//! path through a network of minima, [`lowest`]), branches of critical points
//! under a varied scene key ([`branch`]), every minimum of a scene and the
//! bands between them ([`minima`]; guess scans [`scan`], the mirror and flip
//! [`symmetry`]), the check of an axisymmetric state against
//! non-axisymmetric modes ([`stability`]), turns of 2-D states about the axis
//! ([`turns`]), a 2-D barrier's error estimate ([`surface_estimate`]) and the 2-D mesh
//! refined to a tolerance for a shape ([`surface_adapt`]) and for a band
//! ([`surface_band_adapt`]), the lowest path of a 2-D band that met
//! intermediate minima or stalled ([`surface_lowest`]), and the studies `converge` and
//! `compare`. Jobs read and write no file: a saved shape reaches them read
//! ([`guess::Guess::Shape`]), and their results go to `files` from the caller.

pub mod adapt;
pub mod branch;
pub mod branch_modes;
pub mod chain;
pub mod compare;
pub mod converge;
pub mod guess;
pub mod inextensible;
pub mod lowest;
pub mod minima;
pub mod nested;
pub mod norms;
pub mod outcome;
pub mod path;
pub mod relax;
pub mod scan;
pub mod stability;
pub mod stiffen;
pub mod stiffen_band;
pub mod surface;
pub mod surface_adapt;
pub mod surface_band;
pub mod surface_band_adapt;
pub mod surface_branch;
pub mod surface_estimate;
pub mod surface_guess;
pub mod surface_lowest;
pub mod surface_minima;
pub mod symmetry;
pub mod transition;
pub mod turns;
