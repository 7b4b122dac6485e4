//! The fixed-step loop: RK4 at `dt_s`, the law at every stage or held for a
//! control period, for one run (`T = f64`) or a lock-step group
//! (`T = F64x<N>`). Every stage goes through [`ClosedLoop::stage`], every
//! state through [`state_ok`], every step through this loop; a lane that
//! fails a check retires with its own outcome while the others fly on, and
//! a single run is the one-lane case of that. So a sample gives the same
//! bits alone or in any lane of a group, by construction: there is no
//! second loop to agree with.

use actuators::{Actuator, ActuatorAcc, LagState, MAX_LANES};
use airship_model::{Mask, Plant, Real, State, Vec6};
use controllers::{ControlOutput, Controller, Reference};
use sensors::Sensing;

use crate::ClosedLoop;
use crate::checks::{error, explain, kinematics_error, state_ok};
use crate::disturbance::LaneDisturbance;
use crate::metrics::{ControlAcc, MetricsAcc};
use crate::observer::{ActuatorView, Observer, StepView};
use crate::outcome::{Outcome, RunSummary, diverged};
use crate::settings::{IntegratorConfig, SimSettings};
use crate::stage::{At, Command, Stage};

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

/// Lane `l` of a law's output.
#[inline(always)]
fn lane_output<T: Real>(out: &ControlOutput<T>, l: usize) -> ControlOutput {
    ControlOutput {
        u: out.u.map(|v| v.lane(l)),
        s: out.s.map(|v| v.lane(l)),
        guard_active: out.guard_active.lane(l),
        disturbance: out.disturbance.map(|v| v.lane(l)),
    }
}

/// The lanes of a run: each flying with its metrics, or done with its
/// summary.
struct Lanes {
    accs: Vec<Option<MetricsAcc>>,
    /// Each live lane's actuator record, when the actuators have channels.
    act_accs: Vec<Option<ActuatorAcc>>,
    done: Vec<Option<RunSummary>>,
    live: usize,
    /// Lanes retired during the current step, to park at `x0`.
    retired: Vec<usize>,
}

impl Lanes {
    fn new(n: usize, sim: &SimSettings, actuated: bool) -> Self {
        Lanes {
            accs: (0..n)
                .map(|_| Some(MetricsAcc::new(&sim.metrics)))
                .collect(),
            act_accs: (0..n)
                .map(|_| actuated.then(ActuatorAcc::default))
                .collect(),
            done: vec![None; n],
            live: n,
            retired: Vec::with_capacity(n),
        }
    }

    #[inline(always)]
    fn is_live(&self, l: usize) -> bool {
        self.done[l].is_none()
    }

    /// Ends lane `l` with the summary `f` makes of its metrics, the control
    /// integrals of `ctl` up to now, and the actuators' record over the
    /// `recorded_s` seconds of its accepted steps.
    fn retire<T: Real, A: Actuator<T>>(
        &mut self,
        l: usize,
        ctl: &ControlAcc<T>,
        act: &A,
        recorded_s: f64,
        f: impl FnOnce(MetricsAcc) -> RunSummary,
    ) {
        let mut acc = self.accs[l].take().expect("a live lane has its metrics");
        acc.ctl = ctl.lane(l);
        let mut summary = f(acc);
        summary.actuators = self.act_report(l, act, recorded_s);
        self.done[l] = Some(summary);
        self.live -= 1;
        self.retired.push(l);
    }

    fn act_report<T: Real, A: Actuator<T>>(
        &mut self,
        l: usize,
        act: &A,
        recorded_s: f64,
    ) -> Option<actuators::ActuatorReport> {
        let acc = self.act_accs[l].take()?;
        act.channels().map(|ch| acc.finish(ch, recorded_s))
    }
}

/// Each channel's output for command `cmd` from actuator state `lag`.
#[inline]
fn channel_outputs<T: Real, A: Actuator<T>>(
    act: &A,
    ch: &actuators::Channels,
    cmd: &A::Command,
    lag: &A::Lag,
) -> [T; actuators::MAX_CHANNELS] {
    let mut y = [T::zero(); actuators::MAX_CHANNELS];
    for (j, yj) in y.iter_mut().enumerate().take(ch.len()) {
        *yj = act.output(cmd, lag, j);
    }
    y
}

/// At step `k` (state `x` at its start): each lane's sensors measure it
/// when they are due, and, for a law `fresh` to update, what the lanes'
/// sensors give it (`None`: no sensors, the law sees `x`).
#[inline]
fn sense<T: Real>(sensors: &mut [Sensing], k: u64, x: &State<T>, fresh: bool) -> Option<State<T>> {
    let first = sensors.first()?;
    if first.is_due(k) {
        for (l, s) in sensors.iter_mut().enumerate() {
            s.measure(&x.lane(l));
        }
    }
    fresh.then(|| {
        let lane = |l: usize| sensors[l].seen();
        State {
            eta: airship_model::array_from_fn(|i| T::from_fn(|l| lane(l).eta[i])),
            nu: airship_model::array_from_fn(|i| T::from_fn(|l| lane(l).nu[i])),
        }
    })
}

/// Shows lane `l` of a step to `obs`: its time and reference `at`, the true
/// state `x`, the stage's output and wrench, and the channels' outputs `y`
/// when the actuators have channels.
#[inline(always)]
fn show<T: Real, A: Actuator<T>, O: Observer>(
    obs: &mut O,
    l: usize,
    at: &At<'_, T>,
    x: &State,
    st: &Stage<T, A>,
    y: Option<(usize, &[T; actuators::MAX_CHANNELS])>,
    log: bool,
) {
    let tau: Vec6 = st.tau.map(|v| v.lane(l));
    let control = lane_output(&st.out, l);
    let tau_a: Vec6;
    let outputs: [f64; actuators::MAX_CHANNELS];
    let actuators = match y {
        Some((n, y)) => {
            tau_a = st.tau_a.map(|v| v.lane(l));
            outputs = y.map(|v| v.lane(l));
            Some(ActuatorView {
                tau_a: &tau_a,
                outputs: &outputs[..n],
            })
        }
        None => None,
    };
    obs.observe(&StepView {
        time_s: at.time_s,
        state: x,
        reference: at.reference,
        control: &control,
        tau: &tau,
        actuators,
        log,
    });
}

/// Flies the loop from `x0` over the horizon of `sim` with RK4 at `dt_s`
/// (the law at every stage, or held for `control_dt_s` with
/// [`IntegratorConfig::ZohRk4`]): one run for `T = f64`, `T::LANES`
/// samples in lock-step otherwise, seen by `observers[l]`. The law, the
/// actuators and the sensors are reset first; the caller checked the start
/// ([`ClosedLoop::check_start`]) and the lane counts. Returns one summary
/// per lane.
///
/// A lane whose kinematics fail, whose law returns a non-finite `u`, or
/// whose state fails [`state_ok`] retires with its outcome and the metrics
/// of its accepted steps; the others fly on. A retired lane is parked at
/// `x0` so that NaN arithmetic cannot slow the others down.
///
/// With sensors (one per lane), the law sees lane `l`'s measurements
/// ([`Sensing::seen`]), taken of the state at the start of every step they
/// are due, and is held between its updates as a sampled law is. The
/// observers, the metrics and the state checks see the true state.
#[inline(always)]
pub(crate) fn fly<T, P, C, R, A, D, O>(
    cl: &mut ClosedLoop<'_, P, C, R, A, D>,
    x0: State,
    sim: &SimSettings,
    observers: &mut [O],
) -> Vec<RunSummary>
where
    T: Real,
    P: Plant<T>,
    C: Controller<T>,
    R: Reference + ?Sized,
    A: Actuator<T>,
    D: LaneDisturbance<T>,
    O: Observer,
{
    let hold_every = sim.integrator.hold_steps(sim.dt_s);
    let n = T::LANES;
    assert!(n <= MAX_LANES, "at most {MAX_LANES} lanes");
    let sensed = !cl.sensors.is_empty();
    cl.law.reset();
    cl.actuators.reset();
    for s in cl.sensors.iter_mut() {
        s.reset();
    }
    let dt = sim.dt_s;
    let reference = cl.reference;
    let mut r = reference.sample(0.0);
    let windy = cl.plant.models_air();
    // The law at every stage with Rk4 only: a hold of one step (`ZohRk4`
    // with `control_dt_s = dt_s`) holds the step's first output over its
    // four stages, as a sampled controller does, and a sampled law
    // (a PID) is always held so (scenarios refuse it without a hold).
    // Measurements are samples too: a law that reads them is held.
    let continuous =
        matches!(sim.integrator, IntegratorConfig::Rk4) && !cl.law.is_sampled() && !sensed;
    let mut lanes = Lanes::new(n, sim, cl.actuators.channels().is_some());
    let mut ctl = ControlAcc::<T>::new();
    let mut x = State::<T>::splat(&x0);
    // The actuators' state: settled on the first command (step 0's stage 1).
    let mut a: Option<A::Lag> = None;
    let air_at = |d: &D, time_s: f64| if windy { d.air(time_s) } else { None };
    let mut d_now = cl.disturbance.time_parts(0.0);
    let mut air_now = air_at(&cl.disturbance, 0.0);
    let mut held: Option<Stage<T, A>> = None;
    for k in 0..sim.n_steps {
        let t = k as f64 * dt;
        let t_mid = (k as f64 + 0.5) * dt;
        let t_next = (k + 1) as f64 * dt;
        let d_mid = cl.disturbance.time_parts(t_mid);
        let d_next = cl.disturbance.time_parts(t_next);
        let air_mid = air_at(&cl.disturbance, t_mid);
        let air_next = air_at(&cl.disturbance, t_next);
        let fresh = continuous || k % hold_every == 0;
        let seen = sense(&mut cl.sensors, k, &x, fresh);
        let rm = reference.sample(t_mid);
        let r_next = reference.sample(t_next);
        // The four RK4 stages in one loop, so that the stage (the law, the
        // actuators, the plant: the bulk of the code) is compiled once per
        // loop rather than four times: LLVM's time grows faster than the
        // function, and four inlined stages made a batch's build take
        // minutes per loop. The same operations in the same order.
        let ats = [
            At {
                time_s: t,
                reference: &r,
                parts: d_now.as_ref(),
                air: air_now.as_ref(),
            },
            At {
                time_s: t_mid,
                reference: &rm,
                parts: d_mid.as_ref(),
                air: air_mid.as_ref(),
            },
            At {
                time_s: t_mid,
                reference: &rm,
                parts: d_mid.as_ref(),
                air: air_mid.as_ref(),
            },
            At {
                time_s: t_next,
                reference: &r_next,
                parts: d_next.as_ref(),
                air: air_next.as_ref(),
            },
        ];
        let steps = [0.0, 0.5 * dt, 0.5 * dt, dt];
        let mut xs = [x; 4];
        let mut st: [Option<Stage<T, A>>; 4] = [None; 4];
        for i in 0..4usize {
            // Stage i > 0 starts from x along the previous stage's slope,
            // and the actuators from their state at the step start.
            let lag_i = match (i.checked_sub(1).and_then(|p| st[p].as_ref()), &st[0]) {
                (Some(prev), Some(first)) => {
                    xs[i] = x.add_scaled(steps[i], &prev.xdot);
                    Some(first.lag.add_scaled(steps[i], &prev.lag_dot))
                }
                _ => a,
            };
            if i == 1 && !continuous && fresh {
                held = st[0];
            }
            let command = match (i, held.as_ref()) {
                (0, _) if fresh => Command::Law {
                    seen: seen.as_ref(),
                },
                (_, _) if i > 0 && continuous => Command::Law { seen: None },
                (_, Some(h)) => Command::Held(h),
                // A hold always has a stage to hold: step 0 is fresh.
                (_, None) => Command::Law { seen: None },
            };
            st[i] = Some(cl.stage(&ats[i], &xs[i], command, lag_i.as_ref()));
        }
        let [Some(s1), Some(s2), Some(s3), Some(s4)] = &st else {
            unreachable!("every stage was evaluated")
        };
        let [_, x2, x3, x4] = &xs;
        let a0 = s1.lag;
        // Stage 1: a lane fails on its kinematics or a non-finite u.
        let mut u_sum = T::zero();
        for u in &s1.out.u {
            u_sum += *u;
        }
        let bad = !s1.ok | !u_sum.is_finite();
        if bad.any() {
            for l in (0..n).filter(|&l| bad.lane(l)) {
                if !lanes.is_live(l) {
                    continue;
                }
                let why = if s1.ok.lane(l) && sensed {
                    "the control law returned a non-finite u on the measured state".to_string()
                } else if s1.ok.lane(l) {
                    "the control law returned a non-finite u".to_string()
                } else {
                    kinematics_error(&x, l)
                };
                lanes.retire(l, &ctl, &cl.actuators, t, |acc| {
                    diverged(t, why, acc, k, x.lane(l), &r, t)
                });
            }
            if lanes.live == 0 {
                break;
            }
        }
        let log = sim.log_every > 0 && k % sim.log_every == 0;
        // The actuators at the step start, held for the step.
        let y = cl
            .actuators
            .channels()
            .map(|ch| (ch.len(), channel_outputs(&cl.actuators, ch, &s1.cmd, &a0)));
        for (l, obs) in observers.iter_mut().enumerate() {
            if lanes.is_live(l) {
                let y = y.as_ref().map(|(n, y)| (*n, y));
                show(obs, l, &ats[0], &x.lane(l), s1, y, log);
            }
        }
        let mut guard = s1.out.guard_active;
        let stages_ok = s2.ok & s3.ok & s4.ok;
        if !stages_ok.all() {
            for l in (0..n).filter(|&l| !stages_ok.lane(l)) {
                if !lanes.is_live(l) {
                    continue;
                }
                // The first failing stage explains it.
                let why = [(&s2, &x2), (&s3, &x3), (&s4, &x4)]
                    .iter()
                    .find(|(s, _)| !s.ok.lane(l))
                    .map(|(_, xs)| kinematics_error(xs, l))
                    .unwrap_or_default();
                lanes.retire(l, &ctl, &cl.actuators, t, |acc| {
                    diverged(t, why, acc, k, x.lane(l), &r, t)
                });
            }
        }
        let x_next = rk4_combine(&x, dt, &s1.xdot, &s2.xdot, &s3.xdot, &s4.xdot);
        // A non-finite stage makes x_next non-finite: checked before the
        // step enters any metric. The divergence is met at t_next; the
        // lane's last acceptable state is x, at t.
        let fine = state_ok(&x_next, &r_next, &sim.bounds);
        if !fine.all() {
            for l in (0..n).filter(|&l| !fine.lane(l)) {
                if !lanes.is_live(l) {
                    continue;
                }
                let why = explain(&x_next.lane(l), &r_next, &sim.bounds).unwrap_or_default();
                lanes.retire(l, &ctl, &cl.actuators, t, |acc| {
                    diverged(t_next, why, acc, k, x.lane(l), &r, t)
                });
            }
        }
        if lanes.live == 0 {
            break;
        }
        // The step is accepted for every live lane: its error at the step
        // start (weight dt) and its control integrals (the RK4 weights of
        // the stages; lanes retired before now took theirs already).
        for l in 0..n {
            if let Some(acc) = lanes.accs[l].as_mut() {
                acc.error(t, &error(&x.lane(l), &r), dt);
            }
        }
        if let (Some(ch), Some((_, y))) = (cl.actuators.channels(), y) {
            for l in 0..n {
                if let Some(aa) = lanes.act_accs[l].as_mut() {
                    let tau_c: Vec6 = s1.tau.map(|v| v.lane(l));
                    let tau_a: Vec6 = s1.tau_a.map(|v| v.lane(l));
                    let yl: [f64; actuators::MAX_CHANNELS] = y.map(|v| v.lane(l));
                    aa.record(ch, dt, &tau_c, &tau_a, &yl[..ch.len()]);
                }
            }
        }
        let w = dt / 6.0;
        for (st, wi) in [(&s1, w), (&s2, 2.0 * w), (&s3, 2.0 * w), (&s4, w)] {
            ctl.control(&st.out.u, &st.tau, wi);
        }
        if continuous {
            guard = guard | s2.out.guard_active | s3.out.guard_active | s4.out.guard_active;
        }
        for l in 0..n {
            if let Some(acc) = lanes.accs[l].as_mut() {
                acc.m.guard_activations += u64::from(guard.lane(l));
            }
        }
        x = x_next;
        a = Some(a0.rk4(dt, [&s1.lag_dot, &s2.lag_dot, &s3.lag_dot, &s4.lag_dot]));
        r = r_next;
        d_now = d_next;
        air_now = air_next;
        for l in lanes.retired.drain(..) {
            x.set_lane(l, &x0);
        }
    }
    if lanes.live > 0 {
        let t_end = sim.t_end_s();
        // The final sample: the law at the final state, as the next step
        // would have evaluated it (a new sample, or the held output).
        let fresh = continuous || sim.n_steps.is_multiple_of(hold_every);
        let seen = sense(&mut cl.sensors, sim.n_steps, &x, fresh);
        let command = match held.as_ref() {
            Some(h) if !fresh => Command::Held(h),
            _ => Command::Law {
                seen: seen.as_ref(),
            },
        };
        let at = At {
            time_s: t_end,
            reference: &r,
            parts: d_now.as_ref(),
            air: air_now.as_ref(),
        };
        let last = cl.stage_out_of_line(&at, &x, command, a.as_ref());
        let y = cl.actuators.channels().map(|ch| {
            (
                ch.len(),
                channel_outputs(&cl.actuators, ch, &last.cmd, &last.lag),
            )
        });
        for l in 0..n {
            let Some(mut acc) = lanes.accs[l].take() else {
                continue;
            };
            let xl = x.lane(l);
            // The final state counts for convergence (no integral weight).
            acc.error(t_end, &error(&xl, &r), 0.0);
            if last.ok.lane(l) {
                let y = y.as_ref().map(|(n, y)| (*n, y));
                show(&mut observers[l], l, &at, &xl, &last, y, sim.log_every > 0);
            }
            acc.ctl = ctl.lane(l);
            let actuators = lanes.act_report(l, &cl.actuators, t_end);
            lanes.done[l] = Some(RunSummary {
                outcome: Outcome::Completed,
                metrics: acc.finish(t_end),
                steps: sim.n_steps,
                final_state: xl,
                actuators,
            });
        }
    }
    lanes
        .done
        .into_iter()
        .map(|s| s.expect("every lane ended"))
        .collect()
}
