//! The one error type of this crate.

/// What can go wrong when building or evaluating the airship model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A parameter is outside its physical range (or not finite).
    #[error("parameter `{field}` = {value:?}: {reason}")]
    InvalidParam {
        /// The parameter's field name, as written in a scenario file.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What was expected.
        reason: &'static str,
    },
    /// The pitch angle is within `PITCH_SINGULAR_TOL_RAD` of ±90°, where the
    /// Euler-angle rate matrix `T` is singular.
    #[error(
        "pitch {pitch_rad} rad is within 1e-6 rad of ±90°: Euler-angle kinematics are singular"
    )]
    PitchSingular {
        /// The pitch angle that was met.
        pitch_rad: f64,
    },
    /// A state component is NaN or infinite.
    #[error("state component `{name}` is not finite ({value:?})")]
    NonFiniteState {
        /// Which component (`x`, `roll`, `u`, `p`, ...).
        name: &'static str,
        /// The value found.
        value: f64,
    },
}
