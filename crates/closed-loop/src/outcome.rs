//! How a run ends, and why a loop refuses to fly at all.

use airship_model::State;
use controllers::RefSample;
use serde::{Deserialize, Serialize};

use crate::metrics::{Metrics, MetricsAcc};

/// How a run ended. A divergence is an outcome, not an error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Outcome {
    /// The horizon was reached.
    Completed,
    /// The state became non-finite, singular or left its bounds, or the
    /// loop was refused at the start ([`Refusal`]).
    Diverged {
        /// When, s since the start of the run.
        time_s: f64,
        /// Why, in words.
        why: String,
    },
}

impl Outcome {
    /// `completed` or `diverged`, for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Diverged { .. } => "diverged",
        }
    }

    /// When the run diverged, s (`None`: it completed).
    pub fn diverged_at_s(&self) -> Option<f64> {
        match self {
            Outcome::Completed => None,
            Outcome::Diverged { time_s, .. } => Some(*time_s),
        }
    }

    /// Why the run diverged (`None`: it completed).
    pub fn why(&self) -> Option<&str> {
        match self {
            Outcome::Completed => None,
            Outcome::Diverged { why, .. } => Some(why),
        }
    }
}

/// What a run returns.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// How it ended.
    pub outcome: Outcome,
    /// SPEC 7 metrics up to the end (or the divergence).
    pub metrics: Metrics,
    /// Integration steps taken.
    pub steps: u64,
    /// The last acceptable state.
    pub final_state: State,
    /// What the actuators did (`None` with ideal actuators).
    pub actuators: Option<actuators::ActuatorReport>,
}

/// Why a loop will not fly from its initial state with its settings: the
/// one list every integrator checks before its first step
/// ([`ClosedLoop::refusal`](crate::ClosedLoop::refusal)). A run that is
/// refused ends at `t = 0` as [`Outcome::Diverged`] with this reason.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Refusal {
    /// Sensors are sampled; an adaptive integrator's trial steps go back
    /// in time.
    SensorsNeedFixedStep,
    /// A sampled law (a PID) is one discrete update per period; an
    /// adaptive integrator's trial steps go back in time.
    SampledLawNeedsFixedStep,
    /// Actuators with a state (lags, slew limits, thrusters) are
    /// integrated with the plant at a fixed step; an adaptive integrator
    /// does not integrate them.
    ActuatorsNeedFixedStep,
    /// The sensors were built for a step other than the run's.
    SensorsForAnotherStep {
        /// Their period, steps.
        period_steps: u64,
        /// The step they were built for, s.
        built_for_dt_s: f64,
        /// The run's step, s.
        dt_s: f64,
    },
    /// The disturbances move air and the plant does not model moving air
    /// ([`Plant::models_air`](airship_model::Plant::models_air)).
    WindWithoutAir,
    /// The initial state fails the run's own checks (non-finite, at the
    /// pitch singularity, or past the bounds).
    InitialState(String),
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::SensorsNeedFixedStep => f.write_str(
                "sensors are sampled: they need a fixed step with a hold (ZohRk4), not DormandPrince",
            ),
            Refusal::SampledLawNeedsFixedStep => f.write_str(
                "a sampled law (a PID) needs a fixed step with a hold (ZohRk4), not DormandPrince",
            ),
            Refusal::ActuatorsNeedFixedStep => f.write_str(
                "actuators other than Ideal need a fixed-step integrator (Rk4 or ZohRk4), which integrates their state",
            ),
            Refusal::SensorsForAnotherStep {
                period_steps,
                built_for_dt_s,
                dt_s,
            } => write!(
                f,
                "the sensors were built for {period_steps} steps of {built_for_dt_s} s, not dt_s = {dt_s} s"
            ),
            Refusal::WindWithoutAir => f.write_str(
                "the disturbances move air (a wind) and the plant does not model moving air (Plant::models_air)",
            ),
            Refusal::InitialState(why) => f.write_str(why),
        }
    }
}

/// `||e_pos||`.
#[inline(always)]
pub(crate) fn position_error<T: airship_model::Real>(x: &State<T>, r: &RefSample) -> T {
    let mut e2 = T::zero();
    for i in 0..3 {
        let d = x.eta[i] - r.eta_d[i];
        e2 += d * d;
    }
    e2.sqrt()
}

/// The summary of a run that diverged at `t` (when the bad state or value
/// was met) after `steps` accepted steps: `x` is its last acceptable state,
/// at `t_last` (`steps * dt` for a fixed step), `r` the reference there.
/// Every metric covers the accepted steps, `[0, t_last]`, and the final
/// position error is that of `x`.
pub(crate) fn diverged(
    t: f64,
    why: String,
    mut acc: MetricsAcc,
    steps: u64,
    x: State,
    r: &RefSample,
    t_last: f64,
) -> RunSummary {
    acc.m.final_position_error_m = position_error(&x, r);
    RunSummary {
        outcome: Outcome::Diverged { time_s: t, why },
        metrics: acc.finish_diverged(t_last),
        steps,
        final_state: x,
        actuators: None,
    }
}
