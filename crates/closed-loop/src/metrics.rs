//! The metrics of SPEC 7, defined once: [`Metrics`] is what every record
//! and table of a run holds (a single run's `summary.json`, a batch's
//! journal and `samples.csv`), and its accumulators are fed by the loops.

use airship_model::{Real, Vec6};
use serde::{Deserialize, Serialize};

use crate::LoopError;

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
    /// Checks that both tolerances are finite and `> 0`, naming the field.
    pub fn validate(&self) -> Result<(), LoopError> {
        for (name, v) in [
            ("position_tol_m", self.position_tol_m),
            ("attitude_tol_rad", self.attitude_tol_rad),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(LoopError::invalid(name, v, "must be finite and > 0"));
            }
        }
        Ok(())
    }
}

/// The metrics of SPEC 7 for one run.
///
/// `F` is how a float is held: `f64`, or another representation of the
/// same numbers for a file that needs one (a batch journal writes exact
/// text; [`Metrics::map`] converts).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics<F = f64> {
    /// First time after which every position error stays within tolerance
    /// at every step to the end (`None`: never, or the run diverged).
    pub convergence_time_s: Option<F>,
    /// The same for the attitude errors.
    pub attitude_convergence_s: Option<F>,
    /// The same per axis (position axes at the position tolerance, angles
    /// at the attitude tolerance).
    pub axis_convergence_s: [Option<F>; 6],
    /// `∫ ||e_pos|| dt`, m·s.
    pub iae: F,
    /// `∫ ||e_pos||² dt`, m²·s.
    pub ise: F,
    /// `max |tau_i|` per body axis over every evaluation, N or N·m.
    pub peak_tau: [F; 6],
    /// `∫ ||tau||² dt`, N²·s (RK4 stage weights).
    pub control_energy: F,
    /// Total variation of `u` per second over every evaluation of the law
    /// in time order (all RK4 stages), `Σ ||u_j - u_(j-1)||_1 / T`, N/s.
    pub chattering: F,
    /// Steps in which the NTSMC's eps guard was active at any stage.
    pub guard_activations: u64,
    /// `||e_pos||` at the end (or at the last accepted step of a diverged
    /// run), m.
    pub final_position_error_m: F,
}

impl<F> Metrics<F> {
    /// The same metrics with every float converted by `f`.
    pub fn map<G>(self, f: impl Fn(F) -> G) -> Metrics<G> {
        Metrics {
            convergence_time_s: self.convergence_time_s.map(&f),
            attitude_convergence_s: self.attitude_convergence_s.map(&f),
            axis_convergence_s: self.axis_convergence_s.map(|t| t.map(&f)),
            iae: f(self.iae),
            ise: f(self.ise),
            peak_tau: self.peak_tau.map(&f),
            control_energy: f(self.control_energy),
            chattering: f(self.chattering),
            guard_activations: self.guard_activations,
            final_position_error_m: f(self.final_position_error_m),
        }
    }
}

impl Metrics {
    /// The largest peak force, `max(peak_tau[0..3])`, N.
    pub fn peak_force_n(&self) -> f64 {
        self.peak_tau[0].max(self.peak_tau[1]).max(self.peak_tau[2])
    }

    /// The largest peak moment, `max(peak_tau[3..6])`, N·m.
    pub fn peak_torque_nm(&self) -> f64 {
        self.peak_tau[3].max(self.peak_tau[4]).max(self.peak_tau[5])
    }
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
    pub(crate) fn new(cfg: &MetricsConfig) -> Self {
        let (p, a) = (cfg.position_tol_m, cfg.attitude_tol_rad);
        MetricsAcc {
            tol: [p, p, p, a, a, a],
            tol_pos: p,
            tol_att: a,
            m: Metrics {
                convergence_time_s: Some(0.0),
                attitude_convergence_s: Some(0.0),
                axis_convergence_s: [Some(0.0); 6],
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
