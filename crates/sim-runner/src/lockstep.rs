//! Lock-step runs: `N` samples of one law flown together, one per lane of
//! [`F64x<N>`], for Monte Carlo batches.
//!
//! Every sample of a batch runs the same instructions (same law, same
//! reference, same step); only the plant's parameters and the state differ.
//! So the time-only work (the reference, the disturbance's time parts) is
//! done once for `N` samples, and the plant and the law run on lane vectors
//! that the compiler maps to SIMD registers.
//!
//! **The same bits as [`simulate`](crate::simulate).** The plant and the
//! law are the generic code `simulate` instantiates with `f64`, and this
//! loop makes the checks of `simulate`'s RK4 loop in the same order, lane
//! by lane: a lane whose kinematics fail, whose law returns a non-finite
//! `u`, or whose state leaves its bounds is retired with the outcome,
//! metrics and message that `simulate` gives that sample; the others go on.
//! A retired lane is reset to the initial state so that it cannot slow the
//! others down with NaN arithmetic; its results are already final.

use airship_model::{Dynamics, F64x, Kinematics, Mask, Plant, Real, State, Vec6};
use controllers::{ControlOutput, Controller, RefSample, Reference};
use disturbances::TimeParts;

use crate::run::{ControlAcc, MetricsAcc, check_state, diverged, error, rk4_combine};
use crate::{IntegratorConfig, MetricsConfig, Observer, Outcome, RunSummary, SimSettings};

/// How many samples a lock-step group holds on this CPU: 4 with AVX2 (one
/// register per lane vector), 2 otherwise (one SSE2 register; measured, 4
/// lanes in two SSE2 registers spill and run a third slower than 2).
pub fn lockstep_lanes() -> usize {
    if lockstep_isa() == "avx2" { 4 } else { 2 }
}

/// Set to `baseline` to keep [`simulate_lockstep`] off AVX2 (to compare the
/// two copies, which must agree bit for bit).
pub const ISA_ENV: &str = "AIRSHIP_SMC_ISA";

/// The instruction set [`simulate_lockstep`] runs with on this CPU:
/// `"avx2"` or `"baseline"` (SSE2 on x86-64, the target's default
/// elsewhere, or whatever the CPU has when [`ISA_ENV`] is `baseline`).
pub fn lockstep_isa() -> &'static str {
    static ISA: std::sync::OnceLock<&'static str> = std::sync::OnceLock::new();
    ISA.get_or_init(|| {
        if std::env::var(ISA_ENV).is_ok_and(|v| v == "baseline") {
            return "baseline";
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return "avx2";
        }
        "baseline"
    })
}

/// One evaluation of the closed loop at a stage, for every lane.
struct Stage<const N: usize> {
    xdot: State<F64x<N>>,
    out: ControlOutput<F64x<N>>,
    tau: Vec6<F64x<N>>,
    /// The lane's kinematics were admissible (`Kinematics::new` would accept them).
    ok: <F64x<N> as Real>::Mask,
}

#[inline(always)]
fn eval<const N: usize, C: Controller<F64x<N>>>(
    plant: &Dynamics<F64x<N>>,
    law: &mut C,
    t: f64,
    x: &State<F64x<N>>,
    r: &RefSample,
    parts: &TimeParts<F64x<N>>,
) -> Stage<N> {
    let kin = Kinematics::evaluate(&x.eta);
    let ok = kin.admissible(&x.eta);
    let out = law.control(t, x, &kin, r);
    let tau = kin.tau_from_u(&out.u);
    let d = parts.apply(&kin);
    let total: Vec6<F64x<N>> = std::array::from_fn(|i| tau[i] + d[i]);
    Stage {
        xdot: plant.derivative(x, &kin, &total),
        out,
        tau,
        ok,
    }
}

fn lane_output<const N: usize>(out: &ControlOutput<F64x<N>>, l: usize) -> ControlOutput {
    ControlOutput {
        u: out.u.map(|v| v.lane(l)),
        s: out.s.map(|v| v.lane(l)),
        guard_active: out.guard_active.lane(l),
    }
}

/// Why `Kinematics::new` refuses lane `l` of `x` (its error message).
fn kinematics_error<const N: usize>(x: &State<F64x<N>>, l: usize) -> String {
    match Kinematics::new(&x.lane(l).eta) {
        Err(e) => e.to_string(),
        Ok(_) => "the kinematics were refused".into(),
    }
}

/// Per lane, whether `x` passes `check_state` (the vector form of its tests,
/// so a lane it flags is then explained by `check_state` itself).
#[inline(always)]
fn within_bounds<const N: usize>(
    x: &State<F64x<N>>,
    r: &RefSample,
    b: &crate::run::Bounds,
) -> <F64x<N> as Real>::Mask {
    let mut sum = F64x::<N>::zero();
    for v in x.eta.iter().chain(&x.nu) {
        sum += *v;
    }
    let mut ep2 = F64x::<N>::zero();
    for i in 0..3 {
        let d = x.eta[i] - r.eta_d[i];
        ep2 += d * d;
    }
    // `check_state`'s pitch test, `|pitch| < pi/2`.
    let pitch_ok = x.eta[4].abs().lt(F64x::splat(std::f64::consts::FRAC_PI_2));
    let mut ok = sum.is_finite() & pitch_ok & ep2.sqrt().le(F64x::splat(b.max_position_error_m));
    for i in 0..3 {
        ok = ok & x.nu[i].abs().le(F64x::splat(b.max_speed_m_s));
        ok = ok & x.nu[3 + i].abs().le(F64x::splat(b.max_rate_rad_s));
    }
    ok
}

/// The lanes of a lock-step run still flying.
struct Lanes {
    accs: Vec<Option<MetricsAcc>>,
    done: Vec<Option<RunSummary>>,
    live: usize,
}

impl Lanes {
    fn is_live(&self, l: usize) -> bool {
        self.done[l].is_none()
    }

    fn retire<const N: usize>(
        &mut self,
        l: usize,
        ctl: &ControlAcc<F64x<N>>,
        summary: impl FnOnce(MetricsAcc) -> RunSummary,
    ) {
        let mut acc = self.accs[l].take().expect("a live lane has its metrics");
        acc.ctl = ctl.lane(l);
        self.done[l] = Some(summary(acc));
        self.live -= 1;
    }
}

/// Flies `N` samples of one law from the same initial state `x0`: lane `l`
/// has the plant of lane `l` of `plant`, the disturbance of lane `l` of
/// `time_parts(t)`, and is observed by `observers[l]`. The law is reset
/// first. Returns one summary per lane, each what [`simulate`](crate::simulate)
/// returns for that sample, bit for bit; `None` for an integrator other than
/// RK4 with the law at every stage (the caller then runs the samples one by
/// one).
///
/// On an x86-64 CPU with AVX2 the loop runs in a copy compiled for AVX2
/// (chosen at run time), where a lane vector of 4 is one register rather
/// than two. The bits are the same: the compiler may not fuse a multiply
/// and an add, so AVX2 and SSE2 compute the same IEEE operations.
#[allow(clippy::too_many_arguments)]
pub fn simulate_lockstep<const N: usize, C, R, P, O>(
    plant: &Dynamics<F64x<N>>,
    law: &mut C,
    reference: &R,
    time_parts: P,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observers: &mut [O],
) -> Option<Vec<RunSummary>>
where
    C: Controller<F64x<N>>,
    R: Reference,
    P: Fn(f64) -> TimeParts<F64x<N>>,
    O: Observer,
{
    #[cfg(target_arch = "x86_64")]
    if lockstep_isa() == "avx2" {
        // The one `unsafe` of the workspace (xtask's tidy test keeps it so).
        // SAFETY: `lockstep_avx2` only enables AVX2, which the CPU has just
        // been checked for.
        #[allow(unsafe_code)]
        return unsafe {
            lockstep_avx2(
                plant, law, reference, time_parts, x0, sim, metrics, observers,
            )
        };
    }
    lockstep(
        plant, law, reference, time_parts, x0, sim, metrics, observers,
    )
}

/// [`lockstep`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn lockstep_avx2<const N: usize, C, R, P, O>(
    plant: &Dynamics<F64x<N>>,
    law: &mut C,
    reference: &R,
    time_parts: P,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observers: &mut [O],
) -> Option<Vec<RunSummary>>
where
    C: Controller<F64x<N>>,
    R: Reference,
    P: Fn(f64) -> TimeParts<F64x<N>>,
    O: Observer,
{
    lockstep(
        plant, law, reference, time_parts, x0, sim, metrics, observers,
    )
}

/// The loop of [`simulate_lockstep`], inlined into each of its copies.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lockstep<const N: usize, C, R, P, O>(
    plant: &Dynamics<F64x<N>>,
    law: &mut C,
    reference: &R,
    time_parts: P,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observers: &mut [O],
) -> Option<Vec<RunSummary>>
where
    C: Controller<F64x<N>>,
    R: Reference,
    P: Fn(f64) -> TimeParts<F64x<N>>,
    O: Observer,
{
    if sim.integrator != IntegratorConfig::Rk4 {
        return None;
    }
    assert_eq!(observers.len(), N, "one observer per lane");
    law.reset();
    let dt = sim.dt_s;
    let mut r = reference.sample(0.0);
    if let Some(why) = check_state(&x0, &r, &sim.bounds) {
        let acc = || MetricsAcc::new(metrics, 0.0);
        return Some(
            (0..N)
                .map(|_| diverged(0.0, why.clone(), acc(), 0, x0, &r, 0.0))
                .collect(),
        );
    }
    let mut lanes = Lanes {
        accs: (0..N)
            .map(|_| Some(MetricsAcc::new(metrics, 0.0)))
            .collect(),
        done: vec![None; N],
        live: N,
    };
    let mut ctl = ControlAcc::<F64x<N>>::new();
    let mut x = State::<F64x<N>>::splat(&x0);
    let mut d_now = time_parts(0.0);
    let mut retired = Vec::with_capacity(N);
    for k in 0..sim.n_steps {
        let t = k as f64 * dt;
        let t_mid = (k as f64 + 0.5) * dt;
        let t_next = (k + 1) as f64 * dt;
        let d_mid = time_parts(t_mid);
        let d_next = time_parts(t_next);
        let s1 = eval(plant, law, t, &x, &r, &d_now);
        let mut u_sum = F64x::<N>::zero();
        for u in &s1.out.u {
            u_sum += *u;
        }
        let bad = !s1.ok | !u_sum.is_finite();
        if bad.any() {
            for l in (0..N).filter(|&l| bad.lane(l)) {
                if !lanes.is_live(l) {
                    continue;
                }
                let why = if s1.ok.lane(l) {
                    "the control law returned a non-finite u".to_string()
                } else {
                    kinematics_error(&x, l)
                };
                lanes.retire(l, &ctl, |acc| diverged(t, why, acc, k, x.lane(l), &r, t));
                retired.push(l);
            }
        }
        let log = sim.log_every > 0 && k % sim.log_every == 0;
        for l in 0..N {
            if lanes.is_live(l) {
                let tau: Vec6 = s1.tau.map(|v| v.lane(l));
                observers[l].sample(t, &x.lane(l), &r, &lane_output(&s1.out, l), &tau, log);
            }
        }
        let rm = reference.sample(t_mid);
        let r_next = reference.sample(t_next);
        let x2 = x.add_scaled(0.5 * dt, &s1.xdot);
        let s2 = eval(plant, law, t_mid, &x2, &rm, &d_mid);
        let x3 = x.add_scaled(0.5 * dt, &s2.xdot);
        let s3 = eval(plant, law, t_mid, &x3, &rm, &d_mid);
        let x4 = x.add_scaled(dt, &s3.xdot);
        let s4 = eval(plant, law, t_next, &x4, &r_next, &d_next);
        let stages_ok = s2.ok & s3.ok & s4.ok;
        if !stages_ok.all() {
            for l in (0..N).filter(|&l| !stages_ok.lane(l)) {
                if !lanes.is_live(l) {
                    continue;
                }
                // The first failing stage explains it, as in `simulate`.
                let why = [(&s2, &x2), (&s3, &x3), (&s4, &x4)]
                    .iter()
                    .find(|(s, _)| !s.ok.lane(l))
                    .map(|(_, xs)| kinematics_error(xs, l))
                    .unwrap_or_default();
                lanes.retire(l, &ctl, |acc| diverged(t, why, acc, k, x.lane(l), &r, t));
                retired.push(l);
            }
        }
        let x_next = rk4_combine(&x, dt, &s1.xdot, &s2.xdot, &s3.xdot, &s4.xdot);
        let fine = within_bounds(&x_next, &r_next, &sim.bounds);
        if !fine.all() {
            for l in (0..N).filter(|&l| !fine.lane(l)) {
                if !lanes.is_live(l) {
                    continue;
                }
                if let Some(why) = check_state(&x_next.lane(l), &r_next, &sim.bounds) {
                    lanes.retire(l, &ctl, |acc| {
                        diverged(t_next, why, acc, k, x.lane(l), &r, t)
                    });
                    retired.push(l);
                }
            }
        }
        if lanes.live == 0 {
            break;
        }
        // The step is accepted for every live lane: its error at the step
        // start enters the metrics now, as in `simulate`.
        for l in 0..N {
            if let Some(acc) = lanes.accs[l].as_mut() {
                acc.error(t, &error(&x.lane(l), &r), dt);
            }
        }
        let w = dt / 6.0;
        for (st, wi) in [(&s1, w), (&s2, 2.0 * w), (&s3, 2.0 * w), (&s4, w)] {
            ctl.control(&st.out.u, &st.tau, wi);
        }
        let guard =
            s1.out.guard_active | s2.out.guard_active | s3.out.guard_active | s4.out.guard_active;
        for l in 0..N {
            if let Some(acc) = lanes.accs[l].as_mut() {
                acc.m.guard_activations += u64::from(guard.lane(l));
            }
        }
        x = x_next;
        r = r_next;
        d_now = d_next;
        for l in retired.drain(..) {
            x.set_lane(l, &x0);
        }
    }
    let t_end = sim.t_end_s();
    // The final sample of each completed lane, as `simulate` makes it: the
    // law at the final state, observed where the kinematics admit it.
    if lanes.live > 0 {
        let last = eval(plant, law, t_end, &x, &r, &d_now);
        for l in (0..N).filter(|&l| lanes.is_live(l) && last.ok.lane(l)) {
            let tau: Vec6 = last.tau.map(|v| v.lane(l));
            let out = lane_output(&last.out, l);
            observers[l].sample(t_end, &x.lane(l), &r, &out, &tau, sim.log_every > 0);
        }
    }
    for l in 0..N {
        if lanes.is_live(l) {
            let xl = x.lane(l);
            let mut acc = lanes.accs[l].take().expect("a live lane has its metrics");
            acc.error(t_end, &error(&xl, &r), 0.0);
            acc.ctl = ctl.lane(l);
            lanes.done[l] = Some(RunSummary {
                outcome: Outcome::Completed,
                metrics: acc.finish(t_end),
                steps: sim.n_steps,
                final_state: xl,
            });
        }
    }
    Some(
        lanes
            .done
            .into_iter()
            .map(|s| s.expect("every lane ended"))
            .collect(),
    )
}
