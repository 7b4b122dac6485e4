//! Switching functions: the paper's unit vector, a vector boundary layer,
//! and the per-axis saturation of a linear SMC baseline.

use lanes::{Mask, Real};
use serde::{Deserialize, Serialize};

use crate::{ManifoldError, Vec6};

/// Euclidean norm, without spurious overflow or underflow: the plain sum of
/// squares is used when it is a normal number (the hot path), otherwise the
/// vector is rescaled by its largest component first. NaN propagates.
///
/// Lane by lane for a lane vector: a lane off the hot path takes the scalar
/// rescaling, so it gets the same bits as `f64`.
#[inline(always)]
pub fn norm<T: Real>(x: &[T; 6]) -> T {
    let mut n2 = T::zero();
    for v in x {
        n2 += *v * *v;
    }
    let normal = !n2.lt(T::splat(f64::MIN_POSITIVE)) & n2.le(T::splat(f64::MAX));
    if normal.all() {
        n2.sqrt()
    } else {
        T::from_fn(|l| {
            let xl = x.map(|v| v.lane(l));
            let nl = n2.lane(l);
            if (f64::MIN_POSITIVE..=f64::MAX).contains(&nl) {
                nl.sqrt()
            } else {
                norm_rescaled(&xl, nl)
            }
        })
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
        self.apply_lanes(x)
    }

    /// [`Switching::apply`] lane by lane: the common case (`1/d` finite in
    /// every lane) with shared instructions, any other lane by the scalar code.
    #[inline(always)]
    pub fn apply_lanes<T: Real>(&self, x: &[T; 6]) -> [T; 6] {
        let delta = self.delta();
        let d = norm(x) + delta;
        let inv = T::splat(1.0) / d;
        if (d.gt(T::zero()) & inv.is_finite()).all() {
            return x.map(|v| v * inv);
        }
        // Rare (s = 0 at the start of a run): recomputing a lane per
        // component keeps this allocation-free.
        std::array::from_fn(|i| {
            T::from_fn(|l| self.apply_scalar(&x.map(|v| v.lane(l)), d.lane(l))[i])
        })
    }

    /// The boundary-layer width, 0 for the unit vector.
    #[inline(always)]
    fn delta(&self) -> f64 {
        match *self {
            Switching::UnitVector => 0.0,
            Switching::BoundaryLayer { delta } => delta,
        }
    }

    /// The rare branches of [`Switching::apply`], with `d = ||x|| + delta`.
    #[cold]
    fn apply_scalar(&self, x: &Vec6, d: f64) -> Vec6 {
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
    sat_lanes(x, width)
}

/// [`sat`] lane by lane: the same selections, so a lane gives the bits of
/// `sat` on its value (NaN propagates, as `f64::clamp` lets it).
#[inline(always)]
pub fn sat_lanes<T: Real>(x: T, width: f64) -> T {
    debug_assert!(width >= 0.0, "sat width must be >= 0, got {width}");
    let (one, minus_one) = (T::splat(1.0), T::splat(-1.0));
    let y = if width > 0.0 { x / width } else { x };
    let hi = if width > 0.0 {
        y.gt(one)
    } else {
        y.gt(T::zero())
    };
    let lo = if width > 0.0 {
        y.lt(minus_one)
    } else {
        y.lt(T::zero())
    };
    T::select(hi, one, T::select(lo, minus_one, y))
}
