//! The crate's one error type. A `t_s` that cannot be flown is an answer,
//! not an error.

use std::path::PathBuf;

use montecarlo::MonteCarloError;
use sim_runner::ScenarioError;

/// What can stop a feasibility check or its verification.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FeasibilityError {
    /// The scenario, or an option checked as one of its fields (`t_s`,
    /// `step_s`, the controller), is invalid: the message names the field
    /// and, for a file, its line and column.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// An argument of the verification is out of range (`--eps 2`).
    #[error("{arg} {value}: {reason}")]
    InvalidArgument {
        /// The argument, as written on the command line (`--eps`).
        arg: &'static str,
        /// The value given.
        value: String,
        /// What was expected.
        reason: String,
    },
    /// A batch of the verification failed (its own message says where).
    #[error(transparent)]
    Batch(#[from] MonteCarloError),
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

impl FeasibilityError {
    /// Whether the input was bad (a scenario, an argument, a batch folder
    /// holding another batch), rather than a failure while running: the
    /// command lines exit with 2 for it.
    pub fn is_bad_input(&self) -> bool {
        match self {
            FeasibilityError::Scenario(s) => s.is_bad_input(),
            FeasibilityError::InvalidArgument { .. } => true,
            FeasibilityError::Batch(m) => m.is_bad_input(),
            _ => false,
        }
    }

    /// The scenario field a [`FeasibilityError::Scenario`] names, if any.
    pub fn field(&self) -> Option<&str> {
        match self {
            FeasibilityError::Scenario(s) => s.field(),
            _ => None,
        }
    }

    pub(crate) fn invalid(arg: &'static str, value: impl ToString, reason: &str) -> Self {
        FeasibilityError::InvalidArgument {
            arg,
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }

    pub(crate) fn output(
        path: impl Into<PathBuf>,
        e: impl Into<Box<dyn std::error::Error + Send + Sync>>,
    ) -> Self {
        FeasibilityError::Output {
            path: path.into(),
            source: e.into(),
        }
    }
}
