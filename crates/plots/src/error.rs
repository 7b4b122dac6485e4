//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong while rendering. No input makes this crate
/// panic; bad input comes back as one of these.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The caller's data or layout cannot be drawn as given
    /// (mismatched lengths, a non-finite fixed range, a zero bin count, ...).
    #[error("invalid {what}: {reason}")]
    InvalidInput {
        /// Which item, e.g. `series "NTSMC" in panel "x error"`.
        what: String,
        /// Why it was rejected.
        reason: String,
    },
    /// The directory that should receive the files is missing or not a directory.
    #[error("output directory {path} is not usable: {source}")]
    OutputDir {
        /// The directory part of the output stem.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Writing, syncing or renaming an output file failed.
    #[error("cannot {op} {path}: {source}")]
    Io {
        /// What was being done (`"write"`, `"rename into place"`, ...).
        op: &'static str,
        /// The file concerned.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// plotters reported a drawing or encoding error.
    #[error("drawing {what} into {path} failed: {message}")]
    Draw {
        /// Which part was being drawn (`"panel 2 \"y error\""`, `"PNG encoding"`).
        what: String,
        /// The file being produced.
        path: PathBuf,
        /// plotters' own message.
        message: String,
    },
    /// The embedded font could not be registered with plotters.
    #[error("the embedded DejaVu Sans font could not be registered with plotters")]
    Font,
    /// plotters panicked; the panic was caught and no file was left behind.
    #[error("the plotting backend panicked while rendering {path}: {message}")]
    BackendPanic {
        /// The file being produced.
        path: PathBuf,
        /// The panic payload, if it was a string.
        message: String,
    },
}

impl PlotError {
    pub(crate) fn invalid(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidInput {
            what: what.into(),
            reason: reason.into(),
        }
    }
}
