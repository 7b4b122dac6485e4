//! The one error type of this crate.

/// What is wrong with an actuator configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ActuatorError {
    /// A field is outside its range, not finite, or inconsistent.
    #[error("`{field}` = {value}: {reason}")]
    Invalid {
        /// The field as written in a scenario file, from the `actuators`
        /// section (e.g. `Thrusters.thrusters[2].direction`).
        field: String,
        /// The offending value, as written.
        value: String,
        /// What was expected.
        reason: String,
    },
}

impl ActuatorError {
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Debug,
        reason: impl Into<String>,
    ) -> Self {
        ActuatorError::Invalid {
            field: field.into(),
            value: format!("{value:?}"),
            reason: reason.into(),
        }
    }
}
