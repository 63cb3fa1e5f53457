//! `pellicle`: stable shapes of euglenid pellicles from the full B-spline elastic
//! energy, and the transition paths between them by the nudged elastic band.
//!
//! Data flows one way: [`scene`] → [`discretization`] (B-spline bases at Gauss
//! points) → a [`numerics::landscape::Landscape`] ([`model`]: the [`physics`]
//! on the splines) → the endpoint finder ([`numerics::minimize`]) → the band
//! ([`numerics::neb`]), driven by [`jobs`] → HDF5 ([`files`]); checkpoints and
//! signals by [`control`]; many scenes at a time by [`sweep`]; shown by
//! [`cli`].
//!
//! The folders are layers; each imports only those before it in this list:
//! `numerics`, `error`, `physics`, `discretization`, `scene`, `model`, `jobs`,
//! `files`, `control`, `sweep`, `cli` (and `main.rs` all of them), and no
//! module reaches back to one that reaches it (`tests/layers.rs`). A guess
//! that is a saved shape is read by the caller ([`files::shapefile::resolve`],
//! [`files::surfaceshape::resolve`]) before the job sees it. Where each part
//! lives: `docs/source-layout.md`.

// No panic from input: `unwrap` and `expect` only where a panic is impossible,
// each with its reason (tests/panics.rs checks the same without clippy).
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod cli;
pub mod control;
pub mod discretization;
pub mod error;
pub mod files;
pub mod jobs;
pub mod model;
pub mod numerics;
pub mod physics;
pub mod scene;
pub mod sweep;
