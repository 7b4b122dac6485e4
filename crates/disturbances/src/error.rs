//! The one error type of this crate.

use airship_model::ModelError;

/// What can go wrong when validating or building a disturbance model or a
/// parameter dispersion.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DisturbanceError {
    /// A numeric field is outside its range (or not finite).
    #[error("`{field}` = {value:?}: {reason}")]
    InvalidParam {
        /// The field, as written in a scenario file, with its variant and
        /// index (e.g. `DrydenGust.length_scale_m[1]`).
        field: String,
        /// The offending value.
        value: f64,
        /// What was expected.
        reason: &'static str,
    },
    /// A dispersion lists the same parameter twice.
    #[error("`{field}` lists parameter `{param}` a second time")]
    DuplicateParam {
        /// The position of the repeat (e.g. `Dispersion.params[3]`).
        field: String,
        /// The parameter's scenario-file name (e.g. `m_kg`).
        param: &'static str,
    },
    /// Applying a sampled perturbation gave an invalid airship.
    #[error("perturbed airship parameters are invalid")]
    Model(#[from] ModelError),
}

/// Positive containment checks: each fails on NaN.
pub(crate) fn check(
    ok: bool,
    field: impl FnOnce() -> String,
    value: f64,
    reason: &'static str,
) -> Result<(), DisturbanceError> {
    if ok {
        Ok(())
    } else {
        Err(DisturbanceError::InvalidParam {
            field: field(),
            value,
            reason,
        })
    }
}
