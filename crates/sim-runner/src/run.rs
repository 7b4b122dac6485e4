//! The run loop (SPEC 6-7): integrators, outcomes and metrics.
//!
//! Time is `k * dt_s` from an integer step `k`, never accumulated. The
//! control law is evaluated at every RK4 stage (continuous-time control),
//! or held over a sample period (zero-order hold), or at every stage of an
//! adaptive Dormand-Prince 5(4) step.

use airship_model::{Airship, Kinematics, ModelError, Plant, Real, State, Vec6};
use controllers::{AnyController, ControlOutput, Controller, RefSample, Reference};
use disturbances::{Disturbance, TimeParts};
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

    /// One evaluation of the law: [`ControlAcc::control`].
    #[inline(always)]
    fn control(&mut self, u: &Vec6, tau: &Vec6, weight_s: f64) {
        self.ctl.control(u, tau, weight_s);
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

/// One evaluation of the closed loop at a stage.
#[derive(Clone, Copy)]
struct Stage {
    xdot: State,
    out: ControlOutput,
    tau: Vec6,
}

/// The closed loop: plant, law, reference and disturbance.
struct Loop<'a, C, R, D> {
    plant: &'a Airship,
    law: &'a mut C,
    reference: &'a R,
    disturbance: &'a D,
}

impl<C: Controller, R: Reference, D: Disturbance> Loop<'_, C, R, D> {
    /// Kinematics once, then the law, the disturbance and the plant share
    /// it. With `held`, the law is not called and that body wrench is
    /// applied (ZOH). `parts` is the disturbance's time-only split at `t`,
    /// when it has one (computed once per distinct stage time).
    #[inline(always)]
    fn eval(
        &mut self,
        t: f64,
        x: &State,
        r: &RefSample,
        held: Option<&Stage>,
        parts: Option<&TimeParts>,
    ) -> Result<Stage, ModelError> {
        let kin = Kinematics::new(&x.eta)?;
        let (out, tau) = match held {
            Some(h) => (h.out, h.tau),
            None => {
                let out = self.law.control(t, x, &kin, r);
                (out, kin.tau_from_u(&out.u))
            }
        };
        let d = match parts {
            Some(p) => p.apply(&kin),
            None => self.disturbance.wrench(t, x, &kin),
        };
        let total: Vec6 = std::array::from_fn(|i| tau[i] + d[i]);
        Ok(Stage {
            xdot: self.plant.derivative(x, &kin, &total),
            out,
            tau,
        })
    }
}

/// Why `x` is not an acceptable state, if it is not.
#[inline(always)]
pub(crate) fn check_state(x: &State, r: &RefSample, b: &Bounds) -> Option<String> {
    let sum: f64 = x.eta.iter().chain(&x.nu).sum();
    if !sum.is_finite() {
        let (name, v) = x.first_non_finite().unwrap_or(("state", sum));
        return Some(format!("state component `{name}` is not finite ({v})"));
    }
    // A pitch past ±90° was reached by stepping over the singularity
    // between two stages (no stage landed within 1e-6 rad of it).
    let pitch_ok = x.eta[4].abs() < std::f64::consts::FRAC_PI_2;
    if !pitch_ok {
        return Some(format!(
            "pitch {:.6} rad passed ±90° between two steps: gimbal lock, the Euler-angle kinematics are singular there",
            x.eta[4]
        ));
    }
    let ep = ((x.eta[0] - r.eta_d[0]).powi(2)
        + (x.eta[1] - r.eta_d[1]).powi(2)
        + (x.eta[2] - r.eta_d[2]).powi(2))
    .sqrt();
    if ep > b.max_position_error_m {
        return Some(format!(
            "position error {ep:.4e} m exceeds bounds.max_position_error_m"
        ));
    }
    for i in 0..3 {
        if x.nu[i].abs() > b.max_speed_m_s {
            return Some(format!(
                "body speed {} = {:.4e} m/s exceeds bounds.max_speed_m_s",
                State::NAMES[6 + i],
                x.nu[i]
            ));
        }
        if x.nu[3 + i].abs() > b.max_rate_rad_s {
            return Some(format!(
                "body rate {} = {:.4e} rad/s exceeds bounds.max_rate_rad_s",
                State::NAMES[9 + i],
                x.nu[3 + i]
            ));
        }
    }
    None
}

#[inline(always)]
pub(crate) fn rk4_combine<T: Real>(
    x: &State<T>,
    h: f64,
    k1: &State<T>,
    k2: &State<T>,
    k3: &State<T>,
    k4: &State<T>,
) -> State<T> {
    let mut out = *x;
    let w = h / 6.0;
    for i in 0..6 {
        out.eta[i] += (k1.eta[i] + (k2.eta[i] + k3.eta[i]) * 2.0 + k4.eta[i]) * w;
        out.nu[i] += (k1.nu[i] + (k2.nu[i] + k3.nu[i]) * 2.0 + k4.nu[i]) * w;
    }
    out
}

#[inline(always)]
pub(crate) fn error(x: &State, r: &RefSample) -> Vec6 {
    std::array::from_fn(|i| x.eta[i] - r.eta_d[i])
}

/// Runs one closed loop from `x0` over the horizon of `sim`.
///
/// Generic over every part, so the hot path is monomorphised. The law is
/// reset first. Returns the outcome and the metrics; `observer` sees every
/// step.
#[allow(clippy::too_many_arguments)]
pub fn simulate<C: Controller, R: Reference, D: Disturbance, O: Observer>(
    plant: &Airship,
    law: &mut C,
    reference: &R,
    disturbance: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observer: &mut O,
) -> RunSummary {
    law.reset();
    let mut lp = Loop {
        plant,
        law,
        reference,
        disturbance,
    };
    match sim.integrator {
        IntegratorConfig::Rk4 => fixed_step(&mut lp, x0, sim, metrics, observer, 1),
        IntegratorConfig::ZohRk4 { control_dt_s } => {
            let every = (control_dt_s / sim.dt_s).round().max(1.0) as u64;
            fixed_step(&mut lp, x0, sim, metrics, observer, every)
        }
        IntegratorConfig::DormandPrince {
            rtol,
            atol,
            max_dt_s,
            min_dt_s,
        } => dormand_prince(
            &mut lp,
            x0,
            sim,
            metrics,
            observer,
            [rtol, atol, max_dt_s, min_dt_s],
        ),
    }
}

/// [`simulate`] with a law a scenario built, dispatched once here rather
/// than at every stage: each arm instantiates the loop with the concrete
/// law, which the compiler then inlines into it.
#[allow(clippy::too_many_arguments)]
pub fn simulate_any<R: Reference, D: Disturbance, O: Observer>(
    plant: &Airship,
    law: &mut AnyController,
    reference: &R,
    disturbance: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observer: &mut O,
) -> RunSummary {
    match law {
        AnyController::Ntsmc(l) => {
            simulate(plant, l, reference, disturbance, x0, sim, metrics, observer)
        }
        AnyController::TsNtsmc(l) => {
            simulate(plant, l, reference, disturbance, x0, sim, metrics, observer)
        }
        AnyController::LinearSmc(l) => {
            simulate(plant, l, reference, disturbance, x0, sim, metrics, observer)
        }
        other => simulate(
            plant,
            other,
            reference,
            disturbance,
            x0,
            sim,
            metrics,
            observer,
        ),
    }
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
    let e = error(&x, r);
    acc.m.final_position_error_m = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
    RunSummary {
        outcome: Outcome::Diverged { t_s: t, why },
        metrics: acc.finish_diverged(t_last),
        steps,
        final_state: x,
    }
}

/// RK4 at `dt`; the law is evaluated at every stage when `hold_every == 1`,
/// otherwise at the first stage of every `hold_every`-th step and held.
fn fixed_step<C: Controller, R: Reference, D: Disturbance, O: Observer>(
    lp: &mut Loop<'_, C, R, D>,
    x0: State,
    sim: &SimSettings,
    mcfg: &MetricsConfig,
    observer: &mut O,
    hold_every: u64,
) -> RunSummary {
    let dt = sim.dt_s;
    let mut acc = MetricsAcc::new(mcfg, 0.0);
    let mut x = x0;
    let mut r = lp.reference.sample(0.0);
    let mut d_now = lp.disturbance.time_parts(0.0);
    let mut held: Option<Stage> = None;
    if let Some(why) = check_state(&x, &r, &sim.bounds) {
        return diverged(0.0, why, acc, 0, x, &r, 0.0);
    }
    for k in 0..sim.n_steps {
        let t = k as f64 * dt;
        let t_mid = (k as f64 + 0.5) * dt;
        let t_next = (k + 1) as f64 * dt;
        let continuous = hold_every == 1;
        let d_mid = lp.disturbance.time_parts(t_mid);
        let d_next = lp.disturbance.time_parts(t_next);
        let s1 = if continuous || k % hold_every == 0 {
            lp.eval(t, &x, &r, None, d_now.as_ref())
        } else {
            lp.eval(t, &x, &r, held.as_ref(), d_now.as_ref())
        };
        // A step that fails leaves the metrics as they were after step k-1:
        // they cover the accepted steps only.
        let s1 = match s1 {
            Ok(s) => s,
            Err(e) => return diverged(t, e.to_string(), acc, k, x, &r, t),
        };
        if !s1.out.u.iter().sum::<f64>().is_finite() {
            return diverged(
                t,
                "the control law returned a non-finite u".into(),
                acc,
                k,
                x,
                &r,
                t,
            );
        }
        let log = sim.log_every > 0 && k % sim.log_every == 0;
        observer.sample(t, &x, &r, &s1.out, &s1.tau, log);
        let mut guard = s1.out.guard_active;
        if !continuous && k % hold_every == 0 {
            held = Some(s1);
        }
        let hold = if continuous { None } else { held.as_ref() };
        let rm = lp.reference.sample(t_mid);
        let r_next = lp.reference.sample(t_next);
        // Stages 2-4, each a plain match: no closure, no tuple of stages to
        // move around (that was a measurable memcpy per step).
        let x2 = x.add_scaled(0.5 * dt, &s1.xdot);
        let s2 = match lp.eval(t_mid, &x2, &rm, hold, d_mid.as_ref()) {
            Ok(s) => s,
            Err(e) => return diverged(t, e.to_string(), acc, k, x, &r, t),
        };
        let x3 = x.add_scaled(0.5 * dt, &s2.xdot);
        let s3 = match lp.eval(t_mid, &x3, &rm, hold, d_mid.as_ref()) {
            Ok(s) => s,
            Err(e) => return diverged(t, e.to_string(), acc, k, x, &r, t),
        };
        let x4 = x.add_scaled(dt, &s3.xdot);
        let s4 = match lp.eval(t_next, &x4, &r_next, hold, d_next.as_ref()) {
            Ok(s) => s,
            Err(e) => return diverged(t, e.to_string(), acc, k, x, &r, t),
        };
        let x_next = rk4_combine(&x, dt, &s1.xdot, &s2.xdot, &s3.xdot, &s4.xdot);
        // A non-finite stage makes x_next non-finite: checked before the
        // step enters any metric. The divergence is met at t_next; the run's
        // last acceptable state is x, at t.
        if let Some(why) = check_state(&x_next, &r_next, &sim.bounds) {
            return diverged(t_next, why, acc, k, x, &r, t);
        }
        // The step is accepted: its error (step start, weight dt) and its
        // control integrals (the RK4 weights of the stages).
        acc.error(t, &error(&x, &r), dt);
        let w = dt / 6.0;
        for (st, wi) in [(&s1, w), (&s2, 2.0 * w), (&s3, 2.0 * w), (&s4, w)] {
            acc.control(&st.out.u, &st.tau, wi);
        }
        if continuous {
            guard |= s2.out.guard_active | s3.out.guard_active | s4.out.guard_active;
        }
        acc.m.guard_activations += u64::from(guard);
        x = x_next;
        r = r_next;
        d_now = d_next;
    }
    // The final state counts for convergence (no integral weight).
    let t_end = sim.t_end_s();
    acc.error(t_end, &error(&x, &r), 0.0);
    // The final row of a trace: the law at the final state, as the next
    // step would have evaluated it (a new sample, or the held wrench).
    let fresh = hold_every == 1 || sim.n_steps.is_multiple_of(hold_every);
    let hold = if fresh { None } else { held.as_ref() };
    if let Ok(s) = lp.eval(t_end, &x, &r, hold, d_now.as_ref()) {
        observer.sample(t_end, &x, &r, &s.out, &s.tau, sim.log_every > 0);
    }
    RunSummary {
        outcome: Outcome::Completed,
        metrics: acc.finish(t_end),
        steps: sim.n_steps,
        final_state: x,
    }
}

/// Dormand-Prince 5(4) with FSAL, elementary step-size control, and steps
/// clipped to land on log times and the horizon.
fn dormand_prince<C: Controller, R: Reference, D: Disturbance, O: Observer>(
    lp: &mut Loop<'_, C, R, D>,
    x0: State,
    sim: &SimSettings,
    mcfg: &MetricsConfig,
    observer: &mut O,
    [rtol, atol, max_dt, min_dt]: [f64; 4],
) -> RunSummary {
    const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    // 5th-order weights are A[6]; the error is (b5 - b4) · k.
    const E: [f64; 7] = [
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ];
    let t_end = sim.t_end_s();
    let log_dt = sim.log_every as f64 * sim.dt_s;
    let mut acc = MetricsAcc::new(mcfg, 0.0);
    let mut x = x0;
    let mut t = 0.0;
    let mut h = sim.dt_s.min(max_dt);
    let mut steps = 0u64;
    // Index of the next log time to emit (log times are `i * log_dt`).
    let mut log_idx = 0u64;
    let mut r = lp.reference.sample(0.0);
    // First-same-as-last: k1 of a step is the last stage of the previous one.
    let mut k1 = match lp.eval(t, &x, &r, None, None) {
        Ok(s) => s,
        Err(e) => return diverged(t, e.to_string(), acc, 0, x, &r, t),
    };
    let mut tries = 0u64;
    while t < t_end {
        tries += 1;
        if tries > sim.max_steps {
            let why = format!(
                "{} steps tried before t_end: more than the limit of {} (--max-steps)",
                tries - 1,
                sim.max_steps
            );
            return diverged(t, why, acc, steps, x, &r, t);
        }
        let on_log = log_dt > 0.0 && t >= log_idx as f64 * log_dt - 1e-9 * log_dt;
        let next_log = if log_dt > 0.0 {
            (log_idx + u64::from(on_log)) as f64 * log_dt
        } else {
            f64::INFINITY
        };
        let target = next_log.min(t_end);
        let h_try = h.min(target - t).min(max_dt);
        if t + h_try <= t {
            // The step no longer advances time (it is below t's resolution).
            let why = format!("the step {h_try:?} s no longer advances t = {t:?} s");
            return diverged(t, why, acc, steps, x, &r, t);
        }
        let mut ks = [k1; 7];
        let mut failed = None;
        for s in 1..7 {
            let mut xs = x;
            for j in 0..s {
                if A[s][j] != 0.0 {
                    xs = xs.add_scaled(h_try * A[s][j], &ks[j].xdot);
                }
            }
            let ts = t + C[s] * h_try;
            match lp.eval(ts, &xs, &lp.reference.sample(ts), None, None) {
                Ok(st) => ks[s] = st,
                Err(e) => {
                    failed = Some(e.to_string());
                    break;
                }
            }
        }
        // Stage 7 was evaluated at the 5th-order solution.
        let mut x5 = x;
        for j in 0..6 {
            if A[6][j] != 0.0 {
                x5 = x5.add_scaled(h_try * A[6][j], &ks[j].xdot);
            }
        }
        let mut err: f64 = 0.0;
        if failed.is_some() {
            err = f64::INFINITY;
        } else {
            let comp = |st: &State, i: usize| if i < 6 { st.eta[i] } else { st.nu[i - 6] };
            for i in 0..12 {
                let e = h_try * (0..7).map(|j| E[j] * comp(&ks[j].xdot, i)).sum::<f64>();
                let sc = atol + rtol * comp(&x, i).abs().max(comp(&x5, i).abs());
                err = err.max((e / sc).abs());
            }
            if err.is_nan() {
                err = f64::INFINITY;
            }
        }
        if err <= 1.0 {
            observer.sample(t, &x, &r, &k1.out, &k1.tau, on_log);
            let t_new = if target - (t + h_try) <= 1e-12 * target.max(1.0) {
                target
            } else {
                t + h_try
            };
            let r_new = lp.reference.sample(t_new);
            // Checked before the step enters any metric, as in RK4.
            if let Some(why) = check_state(&x5, &r_new, &sim.bounds) {
                return diverged(t_new, why, acc, steps, x, &r, t);
            }
            acc.error(t, &error(&x, &r), h_try);
            acc.control(&k1.out.u, &k1.tau, h_try);
            acc.m.guard_activations += u64::from(ks.iter().any(|st| st.out.guard_active));
            log_idx += u64::from(on_log);
            x = x5;
            t = t_new;
            r = r_new;
            k1 = ks[6];
            steps += 1;
            h = h_try * (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
        } else {
            h = h_try * (0.9 * err.powf(-0.25)).clamp(0.1, 0.5);
            if !h.is_finite() || h < min_dt {
                let why = failed
                    .unwrap_or_else(|| format!("step size fell below min_dt_s = {min_dt:?} s"));
                return diverged(t, why, acc, steps, x, &r, t);
            }
        }
    }
    acc.error(t_end, &error(&x, &r), 0.0);
    // First-same-as-last: `k1` is the law at the final state already.
    observer.sample(t_end, &x, &r, &k1.out, &k1.tau, log_dt > 0.0);
    RunSummary {
        outcome: Outcome::Completed,
        metrics: acc.finish(t_end),
        steps,
        final_state: x,
    }
}
