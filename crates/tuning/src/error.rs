//! The tuning crate's errors.

use std::path::PathBuf;

/// Why a tuning could not be set up or finished. A candidate whose runs
/// diverge is an outcome (it costs more), never an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TuneError {
    /// A tuning argument is malformed or out of range (`--param`,
    /// `--objective`, an eps), named as on the command line.
    #[error("{arg} {value}: {reason}")]
    InvalidArgument {
        /// The argument (`--param`).
        arg: &'static str,
        /// The value given.
        value: String,
        /// What was expected.
        reason: String,
    },
    /// The scenario's `tuning:` section is malformed or out of range.
    #[error("{}:{line}:{col}: `{field}`: {message}", path.display())]
    Section {
        /// The scenario file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// The field, e.g. `tuning.params[1]`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The scenario could not be read or validated.
    #[error("{source}")]
    Scenario {
        /// What sim-runner said (field, line, column).
        #[source]
        source: Box<sim_runner::ScenarioError>,
    },
    /// A batch of samples could not be flown.
    #[error("{source}")]
    Batch {
        /// What the batch engine said.
        #[source]
        source: Box<montecarlo::MonteCarloError>,
    },
    /// The output folder holds another tuning.
    #[error("{}: holds another tuning ({found}); this one is {want}: name another folder", path.display())]
    OtherTuning {
        /// The folder.
        path: PathBuf,
        /// The identity found there.
        found: String,
        /// This tuning's identity.
        want: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A journal line is not what this crate writes.
    #[error("{}:{line}: {message}", path.display())]
    Journal {
        /// The journal.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A figure could not be drawn.
    #[error("{}: {source}", path.display())]
    Plot {
        /// The figure's stem.
        path: PathBuf,
        /// What the plotting crate said.
        #[source]
        source: plots::PlotError,
    },
}

impl TuneError {
    /// Whether the input was bad (an argument, the `tuning:` section, the
    /// scenario, a folder holding another tuning) rather than a failure
    /// while running: the command lines exit with 2 for it.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            TuneError::InvalidArgument { .. }
                | TuneError::Section { .. }
                | TuneError::Scenario { .. }
                | TuneError::OtherTuning { .. }
        )
    }

    pub(crate) fn invalid(
        arg: &'static str,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        TuneError::InvalidArgument {
            arg,
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

impl From<sim_runner::ScenarioError> for TuneError {
    fn from(e: sim_runner::ScenarioError) -> Self {
        TuneError::Scenario {
            source: Box::new(e),
        }
    }
}

impl From<montecarlo::MonteCarloError> for TuneError {
    fn from(e: montecarlo::MonteCarloError) -> Self {
        TuneError::Batch {
            source: Box::new(e),
        }
    }
}
