//! The conventional linear sliding manifold of a baseline SMC (not in the
//! paper; its introduction contrasts TSMC with it).

use lanes::Real;
use serde::{Deserialize, Serialize};

use crate::error::{check_positive_vec, indexed_names};
use crate::{ManifoldError, Vec6};

const LAMBDA_NAMES: [&str; 6] = indexed_names!("lambda");

/// `s = lambda e + e_dot` with `lambda = diag(lambda_i) > 0` (1/s): on
/// `s = 0` each error decays as `exp(-lambda_i t)`, asymptotically only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearManifold {
    lambda: Vec6,
}

impl LinearManifold {
    /// Validates `lambda_i` (finite, `> 0`; errors name `lambda[i]`).
    pub fn new(lambda: Vec6) -> Result<Self, ManifoldError> {
        check_positive_vec(&LAMBDA_NAMES, &lambda)?;
        Ok(Self { lambda })
    }

    /// The manifold value `s_i = lambda_i e_i + e_dot_i` (per lane for a
    /// lane vector `T`).
    #[inline]
    pub fn s<T: Real>(&self, e: &[T; 6], e_dot: &[T; 6]) -> [T; 6] {
        lanes::array_from_fn(|i| e[i] * self.lambda[i] + e_dot[i])
    }

    /// The gains `lambda_i`, 1/s.
    #[inline]
    pub fn lambda(&self) -> &Vec6 {
        &self.lambda
    }
}

/// Scenario-file form of [`LinearManifold`]: `(lambda: (...))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearParams {
    /// Diagonal gains, 1/s, axes in `eta` order (`> 0`).
    pub lambda: Vec6,
}

impl LinearParams {
    /// Validates and builds the manifold.
    pub fn build(&self) -> Result<LinearManifold, ManifoldError> {
        LinearManifold::new(self.lambda)
    }
}
