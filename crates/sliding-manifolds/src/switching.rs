//! Switching functions: the paper's unit vector, a vector boundary layer,
//! and the per-axis saturation of a linear SMC baseline.

use serde::{Deserialize, Serialize};

use crate::{ManifoldError, Vec6};

/// Euclidean norm, without spurious overflow or underflow: the plain sum of
/// squares is used when it is a normal number (the hot path), otherwise the
/// vector is rescaled by its largest component first. NaN propagates.
#[inline]
pub fn norm(x: &Vec6) -> f64 {
    let n2: f64 = x.iter().map(|v| v * v).sum();
    if (f64::MIN_POSITIVE..=f64::MAX).contains(&n2) {
        n2.sqrt()
    } else {
        norm_rescaled(x, n2)
    }
}

#[cold]
fn norm_rescaled(x: &Vec6, n2: f64) -> f64 {
    let m = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if m > 0.0 && m.is_finite() {
        // Divide (not multiply by 1/m): 1/m overflows for a subnormal m.
        m * x.iter().map(|v| (v / m) * (v / m)).sum::<f64>().sqrt()
    } else if m == 0.0 && !n2.is_nan() {
        0.0
    } else {
        // An infinite or NaN component: nothing meaningful to rescale.
        n2.sqrt()
    }
}

/// The discontinuous part of a sliding-mode law, applied to a vector `x`
/// (TS-NTSMC: `x = lambda2 s`, paper (20)).
///
/// Scenario files write `UnitVector` or `BoundaryLayer(delta: 0.1)`. Call
/// [`Switching::validate`] after deserialising.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Switching {
    /// `x / ||x||`, exactly 0 at `x = 0` (the paper's, SPEC 4.2). It
    /// chatters at the integration step.
    #[default]
    UnitVector,
    /// `x / (||x|| + delta)`, `delta >= 0` in the units of `x`: continuous,
    /// so it trades the chattering for a residual of order `delta`.
    /// `delta = 0` is the unit vector.
    BoundaryLayer {
        /// Boundary-layer width, units of `x` (finite, `>= 0`).
        delta: f64,
    },
}

impl Switching {
    /// `delta` must be finite and `>= 0` (error field `delta`).
    pub fn validate(&self) -> Result<(), ManifoldError> {
        match *self {
            Switching::UnitVector => Ok(()),
            Switching::BoundaryLayer { delta } if delta.is_finite() && delta >= 0.0 => Ok(()),
            Switching::BoundaryLayer { delta } => Err(ManifoldError::InvalidParam {
                field: "delta",
                value: delta,
                reason: "must be finite and >= 0",
            }),
        }
    }

    /// The switching vector for `x`; its norm is 1 (unit vector, `x != 0`),
    /// `< 1` (boundary layer, `delta > 0`), or 0 at `x = 0`.
    #[inline]
    pub fn apply(&self, x: &Vec6) -> Vec6 {
        let delta = match *self {
            Switching::UnitVector => 0.0,
            Switching::BoundaryLayer { delta } => delta,
        };
        let d = norm(x) + delta;
        if d > 0.0 {
            let inv = 1.0 / d;
            if inv.is_finite() {
                x.map(|v| v * inv)
            } else {
                // Subnormal norm: 1/d overflows, divide instead.
                x.map(|v| v / d)
            }
        } else {
            // x = 0 and delta = 0: the paper's convention s/||s|| = 0.
            [0.0; 6]
        }
    }
}

/// Per-axis saturation `sat(x / width)`, clamped to `[-1, 1]`, for the
/// boundary layer of a per-axis (linear) SMC baseline; `width` (units of
/// `x`) must be finite and `>= 0`, and `width = 0` gives `sign(x)` with
/// `sign(0) = 0`. NaN propagates.
#[inline]
pub fn sat(x: f64, width: f64) -> f64 {
    debug_assert!(width >= 0.0, "sat width must be >= 0, got {width}");
    if width > 0.0 {
        (x / width).clamp(-1.0, 1.0)
    } else if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x // 0, -0 or NaN
    }
}
