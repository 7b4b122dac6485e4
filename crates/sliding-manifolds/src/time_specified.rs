//! The time-specified nonsingular terminal sliding manifold of TS-NTSMC
//! (paper (15), SPEC 4.2).

use lanes::Real;
use serde::{Deserialize, Serialize};

use crate::error::{check_positive, check_positive_vec, indexed_names};
use crate::{ManifoldError, QuinticZeta, Vec6, ZetaSample};

const LAMBDA1_NAMES: [&str; 6] = indexed_names!("lambda1");
const LAMBDA2_NAMES: [&str; 6] = indexed_names!("lambda2");

/// `s = lambda1 (e - zeta) + lambda2 (e_dot - zeta_dot)` with diagonal
/// `lambda1, lambda2 > 0` (paper (15): `s = Pi E - Pi xi`).
///
/// Because `zeta` starts at the initial error, `s(0) = 0`: there is no
/// reaching phase, and holding `s = 0` makes `e` follow `zeta`, which is 0
/// from `t_s` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeSpecifiedManifold {
    lambda1: Vec6,
    lambda2: Vec6,
}

impl TimeSpecifiedManifold {
    /// Validates every gain (finite, `> 0`; errors name `lambda1[i]` or
    /// `lambda2[i]`).
    pub fn new(lambda1: Vec6, lambda2: Vec6) -> Result<Self, ManifoldError> {
        check_positive_vec(&LAMBDA1_NAMES, &lambda1)?;
        check_positive_vec(&LAMBDA2_NAMES, &lambda2)?;
        Ok(Self { lambda1, lambda2 })
    }

    /// The manifold value for errors `e`, `e_dot` and `zeta` sampled at the
    /// same time.
    #[inline]
    pub fn s<T: Real>(&self, e: &[T; 6], e_dot: &[T; 6], z: &ZetaSample<T>) -> [T; 6] {
        lanes::array_from_fn(|i| {
            (e[i] - z.zeta[i]) * self.lambda1[i] + (e_dot[i] - z.zeta_dot[i]) * self.lambda2[i]
        })
    }

    /// `lambda1` (the diagonal).
    #[inline]
    pub fn lambda1(&self) -> &Vec6 {
        &self.lambda1
    }

    /// `lambda2` (the diagonal).
    #[inline]
    pub fn lambda2(&self) -> &Vec6 {
        &self.lambda2
    }
}

/// Scenario-file form of the TS-NTSM manifold and its `zeta`, e.g.
/// `(t_s: 20.0, lambda1: (2.0, 2.0, 2.0, 5.0, 5.0, 5.0), lambda2: (...))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TsParams {
    /// Specified convergence time, s (the paper's `t_s`; within
    /// [`TsParams::T_S_RANGE_S`]).
    pub t_s: f64,
    /// Diagonal of `lambda1`, axes in `eta` order (`> 0`).
    pub lambda1: Vec6,
    /// Diagonal of `lambda2`, axes in `eta` order (`> 0`).
    pub lambda2: Vec6,
}

impl TsParams {
    /// The accepted `t_s`, s: a microsecond to about 32 years. The
    /// quintic's coefficients scale as `t_s^-2`; outside this range they
    /// underflow or overflow for any initial error (`1e-300` would pass a
    /// plain `> 0` check and break the law at its first call).
    pub const T_S_RANGE_S: (f64, f64) = (1e-6, 1e9);

    /// The paper's gains (SPEC 4.2): `lambda1 = diag(2,2,2,5,5,5)`,
    /// `lambda2 = diag(0.001,0.002,0.002,0.01,0.01,0.01)`, with the given
    /// `t_s` (the paper runs 20 s and 30 s).
    pub fn paper(t_s: f64) -> Self {
        Self {
            t_s,
            lambda1: [2.0, 2.0, 2.0, 5.0, 5.0, 5.0],
            lambda2: [0.001, 0.002, 0.002, 0.01, 0.01, 0.01],
        }
    }

    /// Checks `t_s` and every gain; an error names the field.
    pub fn validate(&self) -> Result<(), ManifoldError> {
        self.build().map(|_| ())
    }

    /// Validates everything (including `t_s`) and builds the manifold.
    pub fn build(&self) -> Result<TimeSpecifiedManifold, ManifoldError> {
        check_positive("t_s", self.t_s)?;
        let (lo, hi) = Self::T_S_RANGE_S;
        if !(lo..=hi).contains(&self.t_s) {
            return Err(ManifoldError::InvalidParam {
                field: "t_s",
                value: self.t_s,
                reason: "must be within [1e-6, 1e9] s (TsParams::T_S_RANGE_S)",
            });
        }
        TimeSpecifiedManifold::new(self.lambda1, self.lambda2)
    }

    /// Freezes `zeta` for this `t_s` from the initial error, rate and
    /// acceleration (see [`QuinticZeta::new`]).
    pub fn zeta(&self, e0: &Vec6, de0: &Vec6, dde0: &Vec6) -> Result<QuinticZeta, ManifoldError> {
        QuinticZeta::new(e0, de0, dde0, self.t_s)
    }
}
