//! The commands' bodies, one module each (their clap definitions and the
//! dispatch are in `main.rs`): [`relax`], [`neb`], [`branch`] (`continue`),
//! [`minima`], [`sweep`], and [`studies`] (`inspect`, `converge`,
//! `compare`). What the command line shows: text summaries ([`report`]) and
//! progress bars ([`progress`]), observers of the solvers; and what a panic
//! shows ([`panic`]). The checkpoints the observers keep, and the tests'
//! pauses, are [`crate::control`]'s.

pub mod branch;
pub mod minima;
pub mod neb;
pub mod panic;
pub mod progress;
pub mod relax;
pub mod report;
pub mod studies;
pub mod sweep;
