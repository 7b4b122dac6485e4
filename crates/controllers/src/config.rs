//! One enum over every law, for scenario files and the runner: static
//! dispatch through a `match`, no `dyn` on the hot path.

use airship_model::{Airship, Kinematics, State};
use serde::{Deserialize, Serialize};

use crate::{
    ControlError, ControlOutput, Controller, LinearSmc, LinearSmcParams, Ntsmc, NtsmcParams, Pid,
    PidParams, RefSample, TsNtsmc, TsNtsmcParams,
};

/// A controller as written in a scenario file.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[allow(clippy::large_enum_variant)]
#[non_exhaustive]
pub enum ControllerConfig {
    /// SPEC 4.1.
    Ntsmc(NtsmcParams),
    /// SPEC 4.2.
    TsNtsmc(TsNtsmcParams),
    /// Linear-surface SMC baseline.
    LinearSmc(LinearSmcParams),
    /// The cascaded PID of blimp autopilots (a sampled law).
    Pid(PidParams),
}

impl ControllerConfig {
    /// The law's name as it appears in outputs (`Ntsmc`, `TsNtsmc`,
    /// `LinearSmc`, `Pid`).
    pub fn kind(&self) -> &'static str {
        match self {
            ControllerConfig::Ntsmc(_) => "Ntsmc",
            ControllerConfig::TsNtsmc(_) => "TsNtsmc",
            ControllerConfig::LinearSmc(_) => "LinearSmc",
            ControllerConfig::Pid(_) => "Pid",
        }
    }

    /// Whether the law is a discrete-time update that must be called once
    /// per control period (a zero-order hold), not at every RK4 stage.
    pub fn is_sampled(&self) -> bool {
        matches!(self, ControllerConfig::Pid(_))
    }

    /// The specified convergence time, for laws that have one.
    pub fn specified_time_s(&self) -> Option<f64> {
        match self {
            ControllerConfig::TsNtsmc(p) => Some(p.t_s),
            _ => None,
        }
    }

    /// Validates and builds the law on the nominal model.
    pub fn build(&self, nominal: Airship) -> Result<AnyController, ControlError> {
        Ok(match self {
            ControllerConfig::Ntsmc(p) => AnyController::Ntsmc(p.build(nominal)?),
            ControllerConfig::TsNtsmc(p) => AnyController::TsNtsmc(p.build(nominal)?),
            ControllerConfig::LinearSmc(p) => AnyController::LinearSmc(p.build(nominal)?),
            ControllerConfig::Pid(p) => AnyController::Pid(p.build()?),
        })
    }
}

/// Any of this crate's laws.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
#[non_exhaustive]
pub enum AnyController {
    /// SPEC 4.1.
    Ntsmc(Ntsmc),
    /// SPEC 4.2.
    TsNtsmc(TsNtsmc),
    /// Linear-surface SMC baseline.
    LinearSmc(LinearSmc),
    /// The cascaded PID.
    Pid(Pid),
}

impl Controller for AnyController {
    #[inline]
    fn control(
        &mut self,
        time_s: f64,
        state: &State,
        kin: &Kinematics,
        r: &RefSample,
    ) -> ControlOutput {
        match self {
            AnyController::Ntsmc(c) => c.control(time_s, state, kin, r),
            AnyController::TsNtsmc(c) => c.control(time_s, state, kin, r),
            AnyController::LinearSmc(c) => c.control(time_s, state, kin, r),
            AnyController::Pid(c) => c.control(time_s, state, kin, r),
        }
    }

    fn reset(&mut self) {
        match self {
            AnyController::Ntsmc(c) => c.reset(),
            AnyController::TsNtsmc(c) => c.reset(),
            AnyController::LinearSmc(c) => c.reset(),
            AnyController::Pid(c) => c.reset(),
        }
    }

    fn is_sampled(&self) -> bool {
        matches!(self, AnyController::Pid(_))
    }
}
