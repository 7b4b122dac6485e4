//! How a loop is flown (SPEC 6): the integrator, the step and horizon, the
//! state bounds past which a run has diverged, and the tolerances its
//! metrics are measured with.
//!
//! Time is `k * dt_s` from an integer step `k`, never accumulated. The
//! control law is evaluated at every RK4 stage (continuous-time control),
//! or held over a sample period (zero-order hold), or at every stage of an
//! adaptive Dormand-Prince 5(4) step.

use serde::{Deserialize, Serialize};

use crate::LoopError;
use crate::metrics::MetricsConfig;

/// The integrator of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum IntegratorConfig {
    /// Classic RK4 at `dt_s`, the control law evaluated at every stage.
    #[default]
    Rk4,
    /// A sampled controller: the body wrench is computed every
    /// `control_dt_s` (a whole number of steps) and held; the plant is
    /// integrated with RK4 at `dt_s` in between.
    ZohRk4 {
        /// Control period, s.
        control_dt_s: f64,
    },
    /// Adaptive Dormand-Prince 5(4) with the control at every stage. Steps
    /// land on every log time and on the horizon.
    DormandPrince {
        /// Relative tolerance (`> 0`).
        rtol: f64,
        /// Absolute tolerance (`> 0`).
        atol: f64,
        /// Largest step, s.
        max_dt_s: f64,
        /// Smallest step before the run is declared diverged, s.
        min_dt_s: f64,
    },
}

impl IntegratorConfig {
    /// RK4 at a fixed step (with or without a hold): what lock-step groups
    /// fly. Dormand-Prince steps are each run's own.
    pub fn is_fixed_step(&self) -> bool {
        !matches!(self, IntegratorConfig::DormandPrince { .. })
    }

    /// The variant's name (`Rk4`, `ZohRk4`, `DormandPrince`).
    pub fn name(&self) -> &'static str {
        match self {
            IntegratorConfig::Rk4 => "Rk4",
            IntegratorConfig::ZohRk4 { .. } => "ZohRk4",
            IntegratorConfig::DormandPrince { .. } => "DormandPrince",
        }
    }

    /// Checks the values against the step `dt_s`, naming the field.
    pub fn validate(&self, dt_s: f64) -> Result<(), LoopError> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(LoopError::invalid(name, v, "must be finite and > 0"))
            }
        };
        match *self {
            IntegratorConfig::Rk4 => Ok(()),
            IntegratorConfig::ZohRk4 { control_dt_s } => {
                let n = (control_dt_s / dt_s).round();
                if control_dt_s.is_finite()
                    && n >= 1.0
                    && (n * dt_s - control_dt_s).abs() <= 1e-9 * control_dt_s
                {
                    Ok(())
                } else {
                    Err(LoopError::invalid(
                        "control_dt_s",
                        control_dt_s,
                        format!("must be a whole multiple of dt_s = {dt_s:?}"),
                    ))
                }
            }
            IntegratorConfig::DormandPrince {
                rtol,
                atol,
                max_dt_s,
                min_dt_s,
            } => {
                pos("rtol", rtol)?;
                pos("atol", atol)?;
                pos("max_dt_s", max_dt_s)?;
                pos("min_dt_s", min_dt_s)?;
                if min_dt_s > max_dt_s {
                    return Err(LoopError::invalid(
                        "min_dt_s",
                        min_dt_s,
                        "must be <= max_dt_s",
                    ));
                }
                Ok(())
            }
        }
    }

    /// Steps per control update of a fixed-step integrator (1 for `Rk4`).
    pub(crate) fn hold_steps(&self, dt_s: f64) -> u64 {
        match *self {
            IntegratorConfig::ZohRk4 { control_dt_s } => {
                (control_dt_s / dt_s).round().max(1.0) as u64
            }
            _ => 1,
        }
    }
}

/// State bounds past which a run is `Diverged`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Bounds {
    /// Largest position error, m.
    pub max_position_error_m: f64,
    /// Largest body speed component, m/s.
    pub max_speed_m_s: f64,
    /// Largest body rate component, rad/s.
    pub max_rate_rad_s: f64,
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            max_position_error_m: 1e4,
            max_speed_m_s: 1e3,
            max_rate_rad_s: 1e2,
        }
    }
}

impl Bounds {
    /// Checks that every bound is `> 0`, naming the field.
    pub fn validate(&self) -> Result<(), LoopError> {
        for (name, v) in [
            ("max_position_error_m", self.max_position_error_m),
            ("max_speed_m_s", self.max_speed_m_s),
            ("max_rate_rad_s", self.max_rate_rad_s),
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err(LoopError::invalid(name, v, "must be > 0"));
            }
        }
        Ok(())
    }
}

/// The most steps an adaptive run may try by default (accepted or
/// rejected): 1e9, about 7 minutes of one TS-NTSMC run, 11.6 days of flight
/// at the paper's `dt_s = 1e-3`.
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000_000;

/// Validated settings of a flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSettings {
    /// Step, s (the first try of an adaptive integrator).
    pub dt_s: f64,
    /// Number of steps: the horizon is `n_steps * dt_s`.
    pub n_steps: u64,
    /// Log every this many steps (0: no trace).
    pub log_every: u64,
    /// Integrator.
    pub integrator: IntegratorConfig,
    /// Divergence bounds.
    pub bounds: Bounds,
    /// The most steps an adaptive integrator may try, accepted or rejected,
    /// before the run ends as diverged (fixed-step runs take `n_steps`).
    pub max_steps: u64,
    /// The tolerances of the convergence metrics.
    pub metrics: MetricsConfig,
}

impl SimSettings {
    /// RK4 with the law at every stage, `n_steps` of `dt_s`, default bounds
    /// and tolerances, no trace: the paper's integration. Set the fields
    /// for anything else.
    pub fn rk4(dt_s: f64, n_steps: u64) -> Self {
        SimSettings {
            dt_s,
            n_steps,
            log_every: 0,
            integrator: IntegratorConfig::Rk4,
            bounds: Bounds::default(),
            max_steps: DEFAULT_MAX_STEPS,
            metrics: MetricsConfig::default(),
        }
    }

    /// The horizon, s.
    pub fn t_end_s(&self) -> f64 {
        self.n_steps as f64 * self.dt_s
    }
}
