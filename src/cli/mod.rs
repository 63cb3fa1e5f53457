//! The command line ([`line`]: the commands and their dispatch) and the
//! commands, one module each with its arguments' definition and its body:
//! [`relax`], [`neb`] (on 2-D scenes [`neb_surface`]), [`branch`] (on 2-D
//! scenes [`branch_surface`]) (`continue`), [`minima`], [`sweep`],
//! [`inspect`], [`converge`] and [`compare`]; a command's line built from
//! those definitions ([`argv`], for the sweep's points). What the command line shows: text summaries ([`report`]) and
//! progress bars ([`progress`]), observers of the solvers; and what a panic
//! shows ([`panic`]). The checkpoints the observers keep, and the tests'
//! pauses, are [`crate::control`]'s.

pub mod argv;
pub mod branch;
pub mod branch_surface;
pub mod compare;
pub mod converge;
pub mod inspect;
pub mod line;
pub mod minima;
pub mod neb;
pub mod neb_surface;
pub mod panic;
pub mod progress;
pub mod relax;
pub mod report;
pub mod sweep;
