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
    /// A command or job used in a way it does not support (a missing argument, a
    /// scene the job cannot take): says what to do instead.
    #[error("{0}")]
    Usage(String),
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
    /// A job stopped by SIGTERM or SIGINT (through the observer of its bands
    /// or branches), its checkpoint written.
    #[error("{}", crate::numerics::resume::STOPPED)]
    Stopped,
}

impl From<crate::numerics::neb::NebError> for Error {
    /// [`Error::Stopped`] for a band stopped by its observer, else [`Error::Neb`].
    fn from(e: crate::numerics::neb::NebError) -> Self {
        if e.0 == crate::numerics::resume::STOPPED {
            Error::Stopped
        } else {
            Error::Neb(e)
        }
    }
}

impl Error {
    /// A solver failure with `reason`; [`Error::Stopped`] for a run stopped by
    /// its observer.
    pub fn solver(reason: String) -> Self {
        if reason == crate::numerics::resume::STOPPED {
            Error::Stopped
        } else {
            Error::Solver(reason)
        }
    }

    /// A file error for `path` with `reason`.
    pub fn file(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
        Error::File {
            path: path.into(),
            reason: reason.to_string(),
        }
    }
}

/// The exit status of a job stopped by SIGTERM or SIGINT ([`Error::Stopped`];
/// its checkpoint written), and of a sweep stopped so.
pub const STOPPED_EXIT: u8 = 4;

/// Shorthand for results with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
