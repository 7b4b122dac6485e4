//! The one error type of this crate: settings out of range, and a loop
//! asked to fly in a way it cannot (a lock-step group with an adaptive
//! integrator). A run that diverges is an [`Outcome`](crate::Outcome),
//! never an error.

/// What can go wrong before a loop flies.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LoopError {
    /// A setting or a reference's value is out of range. `field` is relative
    /// to the value validated (`control_dt_s`, `PerAxis.x[0].amplitude`);
    /// a scenario prefixes its own path.
    #[error("`{field}` = {value}: {reason}")]
    Invalid {
        /// The field, e.g. `max_dt_s`.
        field: String,
        /// The offending value, as text (floats in shortest round-trip form).
        value: String,
        /// What was expected.
        reason: String,
    },
    /// An adaptive integrator takes each run's own step sizes, so a group
    /// of runs cannot share them.
    #[error("a lock-step group needs a fixed-step integrator (Rk4 or ZohRk4), not {integrator}")]
    NotFixedStep {
        /// The integrator asked for.
        integrator: &'static str,
    },
    /// A group's lanes and the observers (or sensors) given for them differ
    /// in number.
    #[error("a group of {lanes} lanes was given {given} {what}")]
    LaneCount {
        /// Lanes of the group.
        lanes: usize,
        /// How many were given.
        given: usize,
        /// `observers` or `sensors`.
        what: &'static str,
    },
    /// The lanes' sensors sample at different rates: they cannot share a step.
    #[error("the lanes' sensors sample at different rates ({first} and {other} steps)")]
    MixedSensorRates {
        /// Lane 0's period, steps.
        first: u64,
        /// Another lane's period, steps.
        other: u64,
    },
}

impl LoopError {
    /// An out-of-range `value` at `field`.
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl ValueText,
        reason: impl Into<String>,
    ) -> Self {
        LoopError::Invalid {
            field: field.into(),
            value: value.text(),
            reason: reason.into(),
        }
    }
}

/// How a value is quoted in a [`LoopError::Invalid`]: a float in Rust's
/// shortest round-trip form (`5e-324`), text as it is.
pub(crate) trait ValueText {
    fn text(&self) -> String;
}

impl ValueText for f64 {
    fn text(&self) -> String {
        format!("{self:?}")
    }
}

impl ValueText for &str {
    fn text(&self) -> String {
        (*self).to_string()
    }
}
