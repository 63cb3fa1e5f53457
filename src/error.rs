//! Errors that reach the user: each names what was wrong and, where it can, what to do.

use std::path::PathBuf;

/// Every failure `pellicle` reports.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene file that cannot be used: names the key and the reason.
    #[error("scene {file}: `{key}`: {reason}")]
    Scene {
        file: String,
        key: String,
        reason: String,
    },
    /// A file that could not be read or written.
    #[error("{}: {reason}", path.display())]
    File { path: PathBuf, reason: String },
    /// A saved shape that does not belong to this scene.
    #[error("{}: {reason}", path.display())]
    Mismatch { path: PathBuf, reason: String },
    /// A guess the scene cannot use.
    #[error("guess `{guess}`: {reason}")]
    Guess { guess: String, reason: String },
    /// A command-line argument the command cannot use (missing, out of range,
    /// naming what does not exist, a checkpoint of another command): says
    /// which and what to give instead.
    #[error("{0}")]
    Argument(String),
    /// A scene the job cannot take (a constraint, boundary condition or
    /// discretization it does not support): says what to do instead.
    #[error("{0}")]
    Refused(String),
    /// A Slurm array task's environment that names no task of the sweep.
    #[error("{0}")]
    Environment(String),
    /// A failure of the operating system (signal handlers, the program's own
    /// path).
    #[error("{0}")]
    System(String),
    /// A shape that does not exist (no embedding, singular strains): where, and
    /// by how much.
    #[error("{0}")]
    Shape(String),
    /// A job that did not reach what it needs (no minimum, no convergence, no
    /// first-order saddle), with the cause.
    #[error("{0}")]
    Solver(String),
    /// A failure of the endpoint finder.
    #[error(transparent)]
    Minimize(#[from] crate::numerics::minimize::MinimizeError),
    /// A failure of the band engine.
    #[error(transparent)]
    Neb(crate::numerics::neb::NebError),
    /// A branch that could not be followed.
    #[error(transparent)]
    Continuation(crate::numerics::continuation::ContinuationError),
    /// A job stopped by SIGTERM or SIGINT (through the observer of its bands
    /// or branches), its checkpoint written.
    #[error("{}", crate::numerics::resume::STOPPED)]
    Stopped,
}

impl From<crate::numerics::neb::NebError> for Error {
    /// [`Error::Stopped`] for a band stopped by its observer, else [`Error::Neb`].
    fn from(e: crate::numerics::neb::NebError) -> Self {
        match e {
            crate::numerics::neb::NebError::Stopped => Error::Stopped,
            e => Error::Neb(e),
        }
    }
}

impl From<crate::numerics::continuation::ContinuationError> for Error {
    /// [`Error::Stopped`] for a branch stopped by its observer, else
    /// [`Error::Continuation`].
    fn from(e: crate::numerics::continuation::ContinuationError) -> Self {
        match e {
            crate::numerics::continuation::ContinuationError::Stopped => Error::Stopped,
            e => Error::Continuation(e),
        }
    }
}

impl Error {
    /// A file error for `path` with `reason`.
    pub fn file(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
        Error::File {
            path: path.into(),
            reason: reason.to_string(),
        }
    }
}

/// The exit status of every command, and what a sweep reads from its points'
/// jobs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    /// 0: done, and what was asked for.
    Done = 0,
    /// 1: an error (printed on stderr).
    Failed = 1,
    /// 2: it did not converge (or stalled, or the refinement stopped short of
    /// its tolerance, or a branch did not reach its end, or a sweep's points
    /// failed).
    NotConverged = 2,
    /// 3: a critical point that is not what was asked (not a minimum, a
    /// saddle that is not first order, a state unstable in three dimensions).
    NotAsked = 3,
    /// 4: stopped by SIGTERM or SIGINT ([`Error::Stopped`]), its checkpoint
    /// written; a sweep stopped so.
    Stopped = 4,
}

impl Exit {
    /// Whether a job that exited with `code` finished (done, not converged,
    /// or not what was asked: its result file written).
    pub fn finished(code: i32) -> bool {
        [Exit::Done, Exit::NotConverged, Exit::NotAsked]
            .iter()
            .any(|e| *e as i32 == code)
    }
}

impl From<Exit> for std::process::ExitCode {
    fn from(e: Exit) -> Self {
        std::process::ExitCode::from(e as u8)
    }
}

/// Shorthand for results with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
