//! What a run is asked and what it returns (SPEC 6-7): integrator
//! settings, bounds, outcomes, metrics and their accumulators, the
//! observer. The loop itself is in [`crate::engine`].
//!
//! Time is `k * dt_s` from an integer step `k`, never accumulated. The
//! control law is evaluated at every RK4 stage (continuous-time control),
//! or held over a sample period (zero-order hold), or at every stage of an
//! adaptive Dormand-Prince 5(4) step.

use airship_model::{Real, State, Vec6};
use controllers::{ControlOutput, RefSample};
use serde::{Deserialize, Serialize};

use crate::error::{FieldPath, ScenarioError};

/// The integrator of a scenario.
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
    /// land on every log time and on `t_end_s`.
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

    pub(crate) fn validate(&self, path: &FieldPath, dt_s: f64) -> Result<(), ScenarioError> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::invalid(
                    path.key(name),
                    v,
                    "must be finite and > 0",
                ))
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
                    Err(ScenarioError::invalid(
                        path.key("control_dt_s"),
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
                    return Err(ScenarioError::invalid(
                        path.key("min_dt_s"),
                        min_dt_s,
                        "must be <= max_dt_s",
                    ));
                }
                Ok(())
            }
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
    pub(crate) fn validate(&self, path: &FieldPath) -> Result<(), ScenarioError> {
        for (name, v) in [
            ("max_position_error_m", self.max_position_error_m),
            ("max_speed_m_s", self.max_speed_m_s),
            ("max_rate_rad_s", self.max_rate_rad_s),
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err(ScenarioError::invalid(path.key(name), v, "must be > 0"));
            }
        }
        Ok(())
    }
}

/// Tolerances of the convergence metrics (SPEC 7).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// Position tolerance, m (default 0.01).
    pub position_tol_m: f64,
    /// Attitude tolerance, rad (default 1e-3).
    pub attitude_tol_rad: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            position_tol_m: 0.01,
            attitude_tol_rad: 1e-3,
        }
    }
}

impl MetricsConfig {
    pub(crate) fn validate(&self, path: &FieldPath) -> Result<(), ScenarioError> {
        for (name, v) in [
            ("position_tol_m", self.position_tol_m),
            ("attitude_tol_rad", self.attitude_tol_rad),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ScenarioError::invalid(
                    path.key(name),
                    v,
                    "must be finite and > 0",
                ));
            }
        }
        Ok(())
    }
}

/// Validated integration settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSettings {
    /// Step, s.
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
}

impl SimSettings {
    /// The horizon, s.
    pub fn t_end_s(&self) -> f64 {
        self.n_steps as f64 * self.dt_s
    }
}

/// How a run ended. A divergence is an outcome, not an error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Outcome {
    /// The horizon was reached.
    Completed,
    /// The state became non-finite, singular or left its bounds.
    Diverged {
        /// When, s.
        t_s: f64,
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
}

/// The metrics of SPEC 7 for one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// First time after which every position error stays within tolerance
    /// at every step to the end (`None`: never).
    pub convergence_time_s: Option<f64>,
    /// The same for the attitude errors.
    pub attitude_convergence_s: Option<f64>,
    /// The same per axis (position axes at the position tolerance, angles
    /// at the attitude tolerance).
    pub axis_convergence_s: [Option<f64>; 6],
    /// `∫ ||e_pos|| dt`, m·s.
    pub iae: f64,
    /// `∫ ||e_pos||² dt`, m²·s.
    pub ise: f64,
    /// `max |tau_i|` per body axis over every evaluation, N or N·m.
    pub peak_tau: Vec6,
    /// `∫ ||tau||² dt`, N²·s (RK4 stage weights).
    pub control_energy: f64,
    /// Total variation of `u` per second over every evaluation of the law
    /// in time order (all RK4 stages), `Σ ||u_j - u_(j-1)||_1 / T`, N/s.
    pub chattering: f64,
    /// Steps in which the NTSMC's eps guard was active at any stage.
    pub guard_activations: u64,
    /// `||e_pos||` at the end, m.
    pub final_position_error_m: f64,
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
    /// The last finite state.
    pub final_state: State,
    /// What the actuators did (`None` with ideal actuators).
    pub actuators: Option<actuators::ActuatorReport>,
}

/// Sees the run at every step start (fixed step) or accepted step
/// (adaptive): the state, the reference, the law's output and the body
/// wrench it produced; and, when a run completes, once more at `t_end` with
/// the final state and the law evaluated there (an evaluation that enters
/// no metric), so a trace ends at the horizon. `log` marks the samples that
/// belong in a trace (the final one does whenever the run logs at all).
pub trait Observer {
    /// One sample.
    fn sample(
        &mut self,
        t_s: f64,
        x: &State,
        r: &RefSample,
        out: &ControlOutput,
        tau: &Vec6,
        log: bool,
    );

    /// With actuators other than `Ideal`, called just before each
    /// [`Observer::sample`]: the achieved wrench `tau_a` (N, N·m) and each
    /// channel's output (N for a thruster, the axis' unit for a wrench box),
    /// in channel order.
    #[inline(always)]
    fn actuated(&mut self, _tau_a: &Vec6, _outputs: &[f64]) {}
}

/// An observer lent to the loop (or behind `&mut dyn Observer`, as
/// a caller may pass them) observes as itself.
impl<O: Observer + ?Sized> Observer for &mut O {
    #[inline(always)]
    fn sample(
        &mut self,
        t_s: f64,
        x: &State,
        r: &RefSample,
        out: &ControlOutput,
        tau: &Vec6,
        log: bool,
    ) {
        (**self).sample(t_s, x, r, out, tau, log)
    }

    #[inline(always)]
    fn actuated(&mut self, tau_a: &Vec6, outputs: &[f64]) {
        (**self).actuated(tau_a, outputs)
    }
}

impl Observer for () {
    #[inline(always)]
    fn sample(&mut self, _: f64, _: &State, _: &RefSample, _: &ControlOutput, _: &Vec6, _: bool) {}
}

/// `|e| <= tol`, false for a NaN error (which then counts as out of tolerance).
#[inline(always)]
fn within(abs_e: f64, tol: f64) -> bool {
    abs_e <= tol
}

/// The control metrics, accumulated over every evaluation of the law; lane
/// by lane when `T` is a lane vector.
#[derive(Clone, Copy)]
pub(crate) struct ControlAcc<T: Real> {
    peak_tau: Vec6<T>,
    energy: T,
    tv: T,
    prev_u: Option<Vec6<T>>,
}

impl<T: Real> ControlAcc<T> {
    pub(crate) fn new() -> Self {
        ControlAcc {
            peak_tau: [T::zero(); 6],
            energy: T::zero(),
            tv: T::zero(),
            prev_u: None,
        }
    }

    /// One evaluation of the law, in time order: its share `weight_s` of
    /// the control-energy integral, its peak, and its change from the
    /// previous evaluation. Fed every RK4 stage, this sees the stage-rate
    /// chattering of a unit-vector law that step-start samples alias away.
    #[inline(always)]
    pub(crate) fn control(&mut self, u: &Vec6<T>, tau: &Vec6<T>, weight_s: f64) {
        let mut tau2 = T::zero();
        for i in 0..6 {
            self.peak_tau[i] = self.peak_tau[i].max(tau[i].abs());
            tau2 += tau[i] * tau[i];
        }
        self.energy += tau2 * weight_s;
        if let Some(p) = self.prev_u {
            let mut change = T::zero();
            for i in 0..6 {
                change += (u[i] - p[i]).abs();
            }
            self.tv += change;
        }
        self.prev_u = Some(*u);
    }

    /// Lane `l`.
    pub(crate) fn lane(&self, l: usize) -> ControlAcc<f64> {
        ControlAcc {
            peak_tau: self.peak_tau.map(|x| x.lane(l)),
            energy: self.energy.lane(l),
            tv: self.tv.lane(l),
            prev_u: self.prev_u.map(|u| u.map(|x| x.lane(l))),
        }
    }
}

/// Running SPEC 7 metrics.
pub(crate) struct MetricsAcc {
    tol: Vec6,
    tol_pos: f64,
    tol_att: f64,
    pub(crate) m: Metrics,
    pub(crate) ctl: ControlAcc<f64>,
}

impl MetricsAcc {
    pub(crate) fn new(cfg: &MetricsConfig, t0: f64) -> Self {
        let (p, a) = (cfg.position_tol_m, cfg.attitude_tol_rad);
        MetricsAcc {
            tol: [p, p, p, a, a, a],
            tol_pos: p,
            tol_att: a,
            m: Metrics {
                convergence_time_s: Some(t0),
                attitude_convergence_s: Some(t0),
                axis_convergence_s: [Some(t0); 6],
                ..Metrics::default()
            },
            ctl: ControlAcc::new(),
        }
    }

    #[inline(always)]
    fn track(slot: &mut Option<f64>, bad: bool, t: f64) {
        if bad {
            *slot = None;
        } else if slot.is_none() {
            *slot = Some(t);
        }
    }

    /// The tracking error at time `t` (a step start, or the final state):
    /// convergence at every step; `weight_s` is its share of the IAE and
    /// ISE integrals (0 for the final state).
    #[inline(always)]
    pub(crate) fn error(&mut self, t: f64, e: &Vec6, weight_s: f64) {
        let mut max_pos: f64 = 0.0;
        let mut max_att: f64 = 0.0;
        for i in 0..6 {
            let a = e[i].abs();
            Self::track(
                &mut self.m.axis_convergence_s[i],
                !within(a, self.tol[i]),
                t,
            );
            if i < 3 {
                max_pos = max_pos.max(a);
            } else {
                max_att = max_att.max(a);
            }
        }
        Self::track(
            &mut self.m.convergence_time_s,
            !within(max_pos, self.tol_pos),
            t,
        );
        Self::track(
            &mut self.m.attitude_convergence_s,
            !within(max_att, self.tol_att),
            t,
        );
        let e2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
        self.m.final_position_error_m = e2.sqrt();
        self.m.iae += e2.sqrt() * weight_s;
        self.m.ise += e2 * weight_s;
    }

    /// The metrics of a diverged run whose accepted steps cover `t_last`
    /// seconds: nothing converged, since the error did not stay within
    /// tolerance to the end of the horizon.
    pub(crate) fn finish_diverged(mut self, t_last: f64) -> Metrics {
        self.m.convergence_time_s = None;
        self.m.attitude_convergence_s = None;
        self.m.axis_convergence_s = [None; 6];
        self.finish(t_last)
    }

    pub(crate) fn finish(mut self, duration_s: f64) -> Metrics {
        self.m.peak_tau = self.ctl.peak_tau;
        self.m.control_energy = self.ctl.energy;
        self.m.chattering = if duration_s > 0.0 {
            self.ctl.tv / duration_s
        } else {
            0.0
        };
        self.m
    }
}
