//! The adaptive integrator: Dormand-Prince 5(4) with FSAL, elementary
//! step-size control, and steps clipped to land on log times and the
//! horizon. One run at a time (its step sizes are its own), through the
//! same stage evaluation and state check as the fixed-step loop.

use actuators::Actuator;
use airship_model::{Plant, State};
use controllers::{Controller, Reference};

use crate::ClosedLoop;
use crate::checks::{error, explain, kinematics_error};
use crate::disturbance::LaneDisturbance;
use crate::metrics::MetricsAcc;
use crate::observer::{Observer, StepView};
use crate::outcome::{Outcome, RunSummary, diverged};
use crate::settings::SimSettings;
use crate::stage::{At, Command, Stage};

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
/// 5th-order weights are `A[6]`; the error is `(b5 - b4) · k`.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// One run from `x0` (which the caller checked) with the tolerances
/// `[rtol, atol, max_dt, min_dt]`, the law at every stage, `observer` at
/// every accepted step and at the horizon.
pub(crate) fn dormand_prince<P, L, R, Act, D, O>(
    cl: &mut ClosedLoop<'_, P, L, R, Act, D>,
    x0: State,
    sim: &SimSettings,
    observer: &mut O,
    [rtol, atol, max_dt, min_dt]: [f64; 4],
) -> RunSummary
where
    P: Plant,
    L: Controller,
    R: Reference + ?Sized,
    Act: Actuator<f64>,
    D: LaneDisturbance<f64>,
    O: Observer,
{
    cl.law.reset();
    cl.actuators.reset();
    let reference = cl.reference;
    let t_end = sim.t_end_s();
    let log_dt = sim.log_every as f64 * sim.dt_s;
    let mut acc = MetricsAcc::new(&sim.metrics);
    let mut x = x0;
    let mut t = 0.0;
    let mut h = sim.dt_s.min(max_dt);
    let mut steps = 0u64;
    // Index of the next log time to emit (log times are `i * log_dt`).
    let mut log_idx = 0u64;
    let mut r = reference.sample(0.0);
    let windy = cl.plant.models_air();
    // The disturbance at each stage's state: an adaptive step's stage times
    // are its own, so no time parts are shared.
    let stage = |cl: &mut ClosedLoop<'_, P, L, R, Act, D>, ts: f64, xs: &State| {
        let rs = reference.sample(ts);
        let air = if windy { cl.disturbance.air(ts) } else { None };
        let at = At {
            time_s: ts,
            reference: &rs,
            parts: None,
            air: air.as_ref(),
        };
        cl.stage(&at, xs, Command::Law { seen: None }, None)
    };
    // First-same-as-last: k1 of a step is the last stage of the previous one.
    let mut k1: Stage<f64, Act> = stage(cl, t, &x);
    if !k1.ok {
        return diverged(t, kinematics_error(&x, 0), acc, 0, x, &r, t);
    }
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
            let st = stage(cl, t + C[s] * h_try, &xs);
            if !st.ok {
                failed = Some(kinematics_error(&xs, 0));
                break;
            }
            ks[s] = st;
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
            observer.observe(&StepView {
                time_s: t,
                state: &x,
                reference: &r,
                control: &k1.out,
                tau: &k1.tau,
                actuators: None,
                log: on_log,
            });
            let t_new = if target - (t + h_try) <= 1e-12 * target.max(1.0) {
                target
            } else {
                t + h_try
            };
            let r_new = reference.sample(t_new);
            // Checked before the step enters any metric, as in RK4.
            if let Some(why) = explain(&x5, &r_new, &sim.bounds) {
                return diverged(t_new, why, acc, steps, x, &r, t);
            }
            acc.error(t, &error(&x, &r), h_try);
            acc.ctl.control(&k1.out.u, &k1.tau, h_try);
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
    observer.observe(&StepView {
        time_s: t_end,
        state: &x,
        reference: &r,
        control: &k1.out,
        tau: &k1.tau,
        actuators: None,
        log: log_dt > 0.0,
    });
    RunSummary {
        outcome: Outcome::Completed,
        metrics: acc.finish(t_end),
        steps,
        final_state: x,
        actuators: None,
    }
}
