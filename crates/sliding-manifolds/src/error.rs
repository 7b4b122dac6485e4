//! The one error type of this crate.

/// What can go wrong when building a manifold, a `zeta` function or a
/// switching function.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ManifoldError {
    /// A design parameter is outside its admissible range (or not finite).
    #[error("parameter `{field}` = {value:?}: {reason}")]
    InvalidParam {
        /// The parameter's field name as written in a scenario file; vector
        /// components are 0-based, e.g. `c[2]`, `lambda1[5]`.
        field: &'static str,
        /// The offending value (an integer parameter is shown as a float).
        value: f64,
        /// What was expected.
        reason: &'static str,
    },
    /// An initial condition handed to [`crate::QuinticZeta::new`] is NaN or
    /// infinite (the run has already diverged).
    #[error("initial condition `{name}` is not finite ({value:?})")]
    NonFiniteInput {
        /// Which component (`e0[i]`, `de0[i]`, `dde0[i]`).
        name: &'static str,
        /// The value found.
        value: f64,
    },
}

/// `["name[0]", ..., "name[5]"]` as `&'static str`s, for error fields.
macro_rules! indexed_names {
    ($n:literal) => {
        [
            concat!($n, "[0]"),
            concat!($n, "[1]"),
            concat!($n, "[2]"),
            concat!($n, "[3]"),
            concat!($n, "[4]"),
            concat!($n, "[5]"),
        ]
    };
}
pub(crate) use indexed_names;

/// Positive containment (`x.is_finite() && x > 0.0`), so NaN fails.
pub(crate) fn check_positive(field: &'static str, value: f64) -> Result<(), ManifoldError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ManifoldError::InvalidParam {
            field,
            value,
            reason: "must be finite and > 0",
        })
    }
}

/// [`check_positive`] on every component, naming the first that fails.
pub(crate) fn check_positive_vec(
    names: &[&'static str; 6],
    values: &crate::Vec6,
) -> Result<(), ManifoldError> {
    names
        .iter()
        .zip(values)
        .try_for_each(|(n, v)| check_positive(n, *v))
}
