//! The domain crate's error type.

use std::path::PathBuf;

/// Errors from domain algorithms and file readers.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An input violates a precondition (wrong size, missing landmark, degenerate geometry).
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// A numerical failure (singular system, no convergence, non-finite values).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// A file could not be read or written.
    #[error("{source} (file: {})", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is malformed.
    #[error("{msg} (file: {})", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, with a byte offset or line where known.
        msg: String,
    },
}

/// Result alias for the domain crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Shorthand for [`Error::InvalidInput`].
    pub fn invalid(msg: impl Into<String>) -> Self {
        Error::InvalidInput(msg.into())
    }
    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
    /// Shorthand for [`Error::Format`].
    pub fn format(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        Error::Format { path: path.into(), msg: msg.into() }
    }
}
