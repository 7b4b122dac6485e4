//! The nonsingular terminal sliding manifold of the NTSMC baseline
//! (paper (4), SPEC 4.1).

use lanes::Real;
use serde::{Deserialize, Serialize};

use crate::error::{check_positive_vec, indexed_names};
use crate::{FractionalPower, ManifoldError, Vec6};

const C_NAMES: [&str; 6] = indexed_names!("c");

/// `s = e + c e_dot^(a/b)` with `c = diag(c_i) > 0` (paper (4), SPEC 4.1).
///
/// On `s = 0` the error obeys `e_dot = -(e/c)^(b/a)`, which reaches 0 in
/// finite time because `b/a < 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NtsmManifold {
    c: Vec6,
    power: FractionalPower,
}

/// One evaluation of the NTSM manifold with everything the NTSMC law needs,
/// sharing one root per axis (see [`NtsmManifold::evaluate`]).
/// Per lane, for a lane vector `T`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NtsmSample<T = f64> {
    /// The manifold `s = e + c e_dot^(a/b)`.
    pub s: [T; 6],
    /// The diagonal of `∂s/∂e_dot = (a/b) c |e_dot|^(a/b-1)`.
    pub ds_de_dot: [T; 6],
    /// `e_dot^(2 - a/b)` (signed), for the term `-(b/a) M_eta c^-1 e_dot^(2-a/b)`.
    pub e_dot_two_minus: [T; 6],
}

impl NtsmManifold {
    /// Validates `c_i` (finite, `> 0`; errors name `c[i]`) and `a`, `b`
    /// (see [`FractionalPower::new`]).
    pub fn new(c: Vec6, a: u32, b: u32) -> Result<Self, ManifoldError> {
        let power = FractionalPower::new(a, b)?;
        check_positive_vec(&C_NAMES, &c)?;
        Ok(Self { c, power })
    }

    /// The paper's manifold: `c = 2` on every axis, `a/b = 5/3`.
    pub fn paper() -> Self {
        NtsmParams::paper()
            .build()
            .expect("the paper's gains are valid")
    }

    /// The manifold value `s_i = e_i + c_i sign(e_dot_i)|e_dot_i|^(a/b)`.
    #[inline]
    pub fn s(&self, e: &Vec6, e_dot: &Vec6) -> Vec6 {
        let [pow, _, _] = self.power.powers6(e_dot);
        lanes::array_from_fn(|i| e[i] + self.c[i] * pow[i])
    }

    /// The diagonal of `∂s/∂e_dot`, `(a/b) c_i |e_dot_i|^(a/b-1)`: `Phi` of
    /// SPEC 4.1 before `M_eta^-1`. It vanishes at `e_dot_i = 0`, which is
    /// where the NTSMC law needs its `eps` guard.
    #[inline]
    pub fn ds_de_dot(&self, e_dot: &Vec6) -> Vec6 {
        let p = self.power.ratio();
        let [_, m, _] = self.power.powers6(e_dot);
        lanes::array_from_fn(|i| p * self.c[i] * m[i])
    }

    /// `s`, `∂s/∂e_dot` and `e_dot^(2-a/b)` together, one root per axis:
    /// about a third of the cost of three separate calls.
    #[inline(always)]
    pub fn evaluate<T: Real>(&self, e: &[T; 6], e_dot: &[T; 6]) -> NtsmSample<T> {
        let p = self.power.ratio();
        let [pow, m, two_minus] = self.power.powers6(e_dot);
        NtsmSample {
            s: lanes::array_from_fn(|i| e[i] + pow[i] * self.c[i]),
            ds_de_dot: lanes::array_from_fn(|i| m[i] * (p * self.c[i])),
            e_dot_two_minus: two_minus,
        }
    }

    /// The gains `c_i`.
    #[inline]
    pub fn c(&self) -> &Vec6 {
        &self.c
    }

    /// The exponent `a/b`.
    #[inline]
    pub fn power(&self) -> &FractionalPower {
        &self.power
    }

    /// The parameters this manifold was built from (for run records).
    pub fn params(&self) -> NtsmParams {
        NtsmParams {
            c: self.c,
            a: self.power.a(),
            b: self.power.b(),
        }
    }
}

/// Scenario-file form of [`NtsmManifold`], e.g.
/// `(c: (2.0, 2.0, 2.0, 2.0, 2.0, 2.0), a: 5, b: 3)`.
///
/// `c_i` has the units that make `c_i e_dot_i^(a/b)` a tracking error
/// (m or rad), i.e. `s^(a/b)` times `(m or rad)^(1 - a/b)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NtsmParams {
    /// Diagonal gains `c_i > 0`, axes in `eta` order `[x, y, z, roll, pitch, yaw]`.
    pub c: Vec6,
    /// Numerator of the exponent (positive odd).
    pub a: u32,
    /// Denominator of the exponent (positive odd, `1 < a/b < 2`).
    pub b: u32,
}

impl NtsmParams {
    /// The paper's gains: `c = diag(2, ..., 2)`, `a = 5`, `b = 3` (SPEC 4.1).
    pub fn paper() -> Self {
        Self {
            c: [2.0; 6],
            a: 5,
            b: 3,
        }
    }

    /// Validates and builds the manifold.
    pub fn build(&self) -> Result<NtsmManifold, ManifoldError> {
        NtsmManifold::new(self.c, self.a, self.b)
    }
}

impl Default for NtsmParams {
    fn default() -> Self {
        Self::paper()
    }
}
