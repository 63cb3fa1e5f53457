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
    /// A numerical failure with its cause.
    #[error("{0}")]
    Numerics(String),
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

/// Shorthand for results with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
