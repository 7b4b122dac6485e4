//! The crate's one error type. A model that drifts far from a flight, or a
//! replay that leaves the envelope, is a result, not an error.

use std::path::{Path, PathBuf};

/// What can stop reading logs, replaying them or writing the report.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IdentifyError {
    /// A log could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: std::io::Error,
    },
    /// A log is malformed: the message names the file, and the row (1 is
    /// the header) and the column where they are known.
    #[error("{}{}{}: {reason}", path.display(), row.map(|r| format!(", row {r}")).unwrap_or_default(), column.as_ref().map(|c| format!(", column `{c}`")).unwrap_or_default())]
    Log {
        /// The file.
        path: PathBuf,
        /// The row, counting the header as row 1.
        row: Option<usize>,
        /// The column's name.
        column: Option<String>,
        /// What is wrong.
        reason: String,
    },
    /// A log and the scenario do not fit together (a thrust of a thruster
    /// the layout does not have).
    #[error("{}: {reason}", path.display())]
    Mismatch {
        /// The log.
        path: PathBuf,
        /// What does not fit.
        reason: String,
    },
    /// The scenario is invalid (its message names the field and position).
    #[error(transparent)]
    Scenario(#[from] sim_runner::ScenarioError),
    /// An argument is out of range.
    #[error("{arg} {value}: {reason}")]
    InvalidArgument {
        /// The argument, as on the command line.
        arg: &'static str,
        /// The value given.
        value: String,
        /// What was expected.
        reason: String,
    },
    /// Writing an output failed.
    #[error("{}: {source}", path.display())]
    Output {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Rendering a figure failed.
    #[error(transparent)]
    Plot(#[from] plots::PlotError),
}

impl IdentifyError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        IdentifyError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn log(
        path: &Path,
        row: Option<usize>,
        column: Option<&str>,
        reason: impl Into<String>,
    ) -> Self {
        IdentifyError::Log {
            path: path.to_path_buf(),
            row,
            column: column.map(str::to_string),
            reason: reason.into(),
        }
    }

    /// Whether the input was bad (a log, the scenario, an argument) rather
    /// than a failure while writing: the command line exits with 2 for it.
    pub fn is_bad_input(&self) -> bool {
        match self {
            IdentifyError::Io { .. }
            | IdentifyError::Log { .. }
            | IdentifyError::Mismatch { .. }
            | IdentifyError::InvalidArgument { .. } => true,
            IdentifyError::Scenario(s) => s.is_bad_input(),
            IdentifyError::Output { .. } | IdentifyError::Plot(_) => false,
        }
    }
}
