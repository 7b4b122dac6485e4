//! The metrics of a run, value by value, against independent computations.
//!
//! A [`Recording`] law wraps a real (or a hand-made) law and keeps every
//! call the runner makes: the time, the state, `u`, `tau = J^T u` and the
//! guard flag. The RK4 loop calls the law four times per step, in order:
//! call `4k` is stage 1 of step `k` at `t = k dt` on the step-start state,
//! calls `4k+1` and `4k+2` are the two middle stages at `(k + 1/2) dt`, call
//! `4k+3` is the last stage at `(k + 1) dt`. [`expected`] recomputes every
//! metric of the architecture doc ("Decisions the paper leaves open") from
//! that record and the run's final state, and [`check`] compares them with
//! what the runner reports: exactly where the arithmetic is the same, to a
//! relative 1e-12 where only the summation order differs.
//!
//! The runner may call the law once more at `t_end` on the final state (to
//! log a last trace row); that call belongs to no metric, so the record may
//! hold `4 steps` or `4 steps + 1` calls and the last one is ignored.
//!
//! Each test also computes the metric a plausibly wrong runner would report
//! (energy weighted 1/4 per stage, chattering from step starts only, the
//! final state in the IAE, the guard at stage 1 only, ...) and asserts it
//! is told apart from the right one, so the comparison cannot pass by luck.

use airship_model::{
    Airship, AirshipParams, Dynamics, F64x, Kinematics, ParamId, Perturbation, State, Vec6,
};
use closed_loop::{ClosedLoop, Isa, Metrics, MetricsConfig, Outcome, RunSummary, SimSettings};
use controllers::{
    AnyLaw, ControlOutput, Controller, ControllerConfig, Ntsmc, NtsmcParams, RefSample, Reference,
    TsNtsmc, TsNtsmcParams,
};
use sim_runner::{Prepared, Scenario};

// ---------------------------------------------------------------------------
// The record and the independent computation
// ---------------------------------------------------------------------------

/// One call of the law.
#[derive(Clone, Copy, Debug)]
struct Call {
    t: f64,
    x: State,
    u: Vec6,
    tau: Vec6,
    guard: bool,
}

/// A law that records every call of the law it wraps.
struct Recording<C> {
    law: C,
    calls: Vec<Call>,
}

impl<C> Recording<C> {
    fn new(law: C) -> Self {
        Recording {
            law,
            calls: Vec::new(),
        }
    }
}

impl<C: Controller> Controller for Recording<C> {
    fn control(
        &mut self,
        t_s: f64,
        state: &State,
        kin: &Kinematics,
        reference: &RefSample,
    ) -> ControlOutput {
        let out = self.law.control(t_s, state, kin, reference);
        self.calls.push(Call {
            t: t_s,
            x: *state,
            u: out.u,
            tau: kin.tau_from_u(&out.u),
            guard: out.guard_active,
        });
        out
    }

    fn reset(&mut self) {
        // The loop resets the law first: the record starts with the run.
        self.law.reset();
        self.calls.clear();
    }
}

/// How a run ended, as [`expected`] needs to know it.
#[derive(Clone, Copy)]
enum End<'a> {
    /// The horizon `t_end` was reached in this final state.
    Completed(f64, &'a State),
    /// Diverged after the accepted steps, `fin` being the last
    /// acceptable state (the start of the step that failed, or the state
    /// before an end state that failed its checks). Every metric covers the
    /// accepted steps only: their step-start errors, their four stages, a
    /// duration of `steps * dt`, and the error of `fin` as the final one.
    Diverged { fin: &'a State },
}

/// The four calls of each of the first `controlled` steps, after checking
/// that the record is laid out as the RK4 loop promises: the stage times,
/// stage 1 of step 0 on `x0`, and for a completed run at most one more call,
/// at `t_end` on the final state.
fn stages<'a>(
    calls: &'a [Call],
    controlled: usize,
    dt: f64,
    x0: &State,
    end: End<'_>,
) -> Vec<&'a [Call]> {
    let grouped = 4 * controlled;
    assert!(
        calls.len() >= grouped,
        "{} calls for {controlled} steps",
        calls.len()
    );
    if let End::Completed(t_end, fin) = end {
        assert!(
            calls.len() <= grouped + 1,
            "{} calls for {controlled} steps: at most one beyond 4 per step",
            calls.len()
        );
        if let Some(extra) = calls.get(grouped) {
            assert_eq!(extra.t, t_end, "the trailing call is at t_end");
            assert_eq!(extra.x, *fin, "the trailing call is on the final state");
        }
    }
    if let Some(c) = calls.first() {
        assert_eq!(c.x, *x0, "stage 1 of step 0 sees x0");
    }
    // Every call of the grouped steps, and of the step a run diverged in
    // (at most 4, those before the failing stage), at its stage time.
    let timed = match end {
        End::Completed(..) => grouped,
        End::Diverged { .. } => {
            assert!(calls.len() <= grouped + 4, "{} calls", calls.len());
            calls.len()
        }
    };
    for (j, c) in calls[..timed].iter().enumerate() {
        let (k, stage) = ((j / 4) as f64, j % 4);
        let t = [k * dt, (k + 0.5) * dt, (k + 0.5) * dt, (k + 1.0) * dt][stage];
        assert_eq!(c.t, t, "call {j}: stage {} of step {k}", stage + 1);
    }
    calls[..grouped].chunks(4).collect()
}

/// `eta - eta_d`.
fn err(x: &State, r: &RefSample) -> Vec6 {
    std::array::from_fn(|i| x.eta[i] - r.eta_d[i])
}

/// `||e_pos||²`, summed in the order x, y, z.
fn pos2(e: &Vec6) -> f64 {
    e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
}

/// The first sample time from which `bad` is false at every later sample
/// (`None` if it is true at the last one): the definition of a convergence
/// time, written as "one past the last bad sample".
fn converged_from(samples: &[(f64, Vec6)], bad: impl Fn(&Vec6) -> bool) -> Option<f64> {
    match samples.iter().rposition(|(_, e)| bad(e)) {
        None => Some(samples[0].0),
        Some(j) if j + 1 == samples.len() => None,
        Some(j) => Some(samples[j + 1].0),
    }
}

/// `|e| > tol`, or `e` NaN: out of tolerance.
fn outside(e: f64, tol: f64) -> bool {
    e.abs() > tol || e.is_nan()
}

/// Control energy with per-stage weights, written as the doc writes it:
/// `sum_k dt (w_1 |tau_1|² + w_2 |tau_2|² + w_3 |tau_3|² + w_4 |tau_4|²)`.
fn energy_with(groups: &[&[Call]], dt: f64, weights: [f64; 4]) -> f64 {
    let sq = |t: &Vec6| t.iter().map(|v| v * v).sum::<f64>();
    groups
        .iter()
        .map(|g| dt * (0..4).map(|s| weights[s] * sq(&g[s].tau)).sum::<f64>())
        .sum()
}

/// The RK4 weights 1/6, 2/6, 2/6, 1/6.
const RK4_WEIGHTS: [f64; 4] = [1.0 / 6.0, 2.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0];

/// `sum_j ||u_j - u_(j-1)||_1` over consecutive calls, in call order (the
/// first call has no predecessor and adds nothing).
fn total_variation<'a>(calls: impl IntoIterator<Item = &'a Call>) -> f64 {
    let mut tv = 0.0;
    let mut prev: Option<Vec6> = None;
    for c in calls {
        if let Some(p) = prev {
            let mut change = 0.0;
            for i in 0..6 {
                change += (c.u[i] - p[i]).abs();
            }
            tv += change;
        }
        prev = Some(c.u);
    }
    tv
}

/// `max |tau_i|` over some calls.
fn peak<'a>(calls: impl IntoIterator<Item = &'a Call>) -> Vec6 {
    let mut m = [0.0f64; 6];
    for c in calls {
        for i in 0..6 {
            m[i] = m[i].max(c.tau[i].abs());
        }
    }
    m
}

/// What [`expected`] derives, with the pieces the mutation checks reuse.
struct Expected<'a> {
    m: Metrics,
    /// The sampled step-start errors with their times (and the final
    /// state's, last, for a completed run).
    samples: Vec<(f64, Vec6)>,
    /// The calls of each step in the control integrals.
    groups: Vec<&'a [Call]>,
}

/// The metrics of a run of `controlled` RK4 steps, from the record of its
/// law calls: step-start errors of the recorded stage-1 states against the
/// reference sampled here, the final state's error, and the `tau`, `u` and
/// guard flag of every call.
fn expected<'a>(
    calls: &'a [Call],
    reference: &impl Reference,
    x0: &State,
    controlled: usize,
    dt: f64,
    cfg: &MetricsConfig,
    end: End<'_>,
) -> Expected<'a> {
    let groups = stages(calls, controlled, dt, x0, end);
    let sampled = controlled;
    let mut samples: Vec<(f64, Vec6)> = calls
        .iter()
        .step_by(4)
        .take(sampled)
        .map(|c| (c.t, err(&c.x, &reference.sample(c.t))))
        .collect();
    assert_eq!(
        samples.len(),
        sampled,
        "a recorded stage 1 per sampled step"
    );
    let mut m = Metrics::default();
    // IAE and ISE: the step starts, weight dt each (the same products
    // summed in the same order as the runner: compared exactly).
    for (_, e) in &samples {
        m.iae += pos2(e).sqrt() * dt;
        m.ise += pos2(e) * dt;
    }
    let duration = match end {
        End::Completed(t_end, fin) => {
            // The final state counts for convergence, with no weight.
            samples.push((t_end, err(fin, &reference.sample(t_end))));
            let (p, a) = (cfg.position_tol_m, cfg.attitude_tol_rad);
            let tol = [p, p, p, a, a, a];
            for i in 0..6 {
                m.axis_convergence_s[i] = converged_from(&samples, |e| outside(e[i], tol[i]));
            }
            m.convergence_time_s = converged_from(&samples, |e| (0..3).any(|i| outside(e[i], p)));
            m.attitude_convergence_s =
                converged_from(&samples, |e| (3..6).any(|i| outside(e[i], a)));
            t_end
        }
        // A diverged run converges nowhere: Metrics::default() has None.
        // Its final error is that of its last acceptable state, at the end
        // of the accepted steps.
        End::Diverged { fin, .. } => {
            let t_last = controlled as f64 * dt;
            samples.push((t_last, err(fin, &reference.sample(t_last))));
            t_last
        }
    };
    m.final_position_error_m = samples.last().map_or(0.0, |(_, e)| pos2(e).sqrt());
    m.peak_tau = peak(groups.iter().flat_map(|g| g.iter()));
    m.control_energy = energy_with(&groups, dt, RK4_WEIGHTS);
    m.chattering = if duration > 0.0 {
        total_variation(groups.iter().flat_map(|g| g.iter())) / duration
    } else {
        0.0
    };
    m.guard_activations = groups.iter().filter(|g| g.iter().any(|c| c.guard)).count() as u64;
    Expected { m, samples, groups }
}

/// `|a - b| <= rel * max(|a|, |b|)`.
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// Relative tolerance where the runner sums the same terms in another order
/// (its energy adds stage by stage, `tau²·w` with `w = dt/6` or `2·(dt/6)`;
/// [`energy_with`] adds `dt·(w_s·tau²)` per step): a few thousand positive
/// terms, so the two differ by far less than 1e-12 relatively.
const REL: f64 = 1e-12;

/// The runner's metrics against the independent ones, field by field.
fn check(label: &str, got: &Metrics, want: &Metrics) {
    assert_eq!(
        got.convergence_time_s, want.convergence_time_s,
        "{label}: position convergence"
    );
    assert_eq!(
        got.attitude_convergence_s, want.attitude_convergence_s,
        "{label}: attitude convergence"
    );
    assert_eq!(
        got.axis_convergence_s, want.axis_convergence_s,
        "{label}: per-axis convergence"
    );
    // Same terms, same order: exact.
    assert_eq!(got.iae, want.iae, "{label}: IAE");
    assert_eq!(got.ise, want.ise, "{label}: ISE");
    assert_eq!(
        got.final_position_error_m, want.final_position_error_m,
        "{label}: final position error"
    );
    // A maximum does not depend on the order: exact.
    assert_eq!(got.peak_tau, want.peak_tau, "{label}: peak tau");
    assert!(
        close(got.control_energy, want.control_energy, REL),
        "{label}: control energy {} vs {} (rel {:e})",
        got.control_energy,
        want.control_energy,
        (got.control_energy - want.control_energy).abs() / want.control_energy
    );
    // The changes are summed in call order, as the runner does, and divided
    // by the same t_end: exact.
    assert_eq!(got.chattering, want.chattering, "{label}: chattering");
    assert_eq!(
        got.guard_activations, want.guard_activations,
        "{label}: guard activations"
    );
}

/// Flies `law` (wrapped) with everything else of `prepared`, and returns
/// the summary and the record.
fn fly<C: Controller>(
    prepared: &Prepared,
    law: C,
    metrics: &MetricsConfig,
) -> (RunSummary, Vec<Call>) {
    let sim = SimSettings {
        metrics: *metrics,
        ..prepared.sim
    };
    let mut cl = ClosedLoop::new(prepared.plant, Recording::new(law), &prepared.reference)
        .with_disturbance(&prepared.disturbances);
    let summary = cl.run(prepared.initial, &sim, &mut ()).unwrap();
    (summary, cl.law().calls.clone())
}

/// The paper's scenario cut to `t_end_s`, tweaked and prepared.
fn paper(t_end_s: f64, tweak: impl FnOnce(&mut Scenario)) -> Prepared {
    let mut s = Scenario::paper();
    s.sim.t_end_s = t_end_s;
    tweak(&mut s);
    s.prepare().unwrap()
}

/// The NTSMC of the paper's scenario with its guard `eps` replaced.
fn with_ntsmc_eps(eps: f64) -> impl FnOnce(&mut Scenario) {
    move |s| {
        for c in &mut s.controllers {
            if let ControllerConfig::Ntsmc(n) = &mut c.law {
                *n = NtsmcParams { eps, ..*n };
            }
        }
    }
}

fn ts_ntsmc(p: &Prepared) -> TsNtsmc {
    p.controllers
        .iter()
        .find_map(|c| match c.law() {
            AnyLaw::TsNtsmc(l) => Some(*l),
            _ => None,
        })
        .expect("the paper compares a TS-NTSMC")
}

fn ntsmc(p: &Prepared) -> Ntsmc {
    p.controllers
        .iter()
        .find_map(|c| match c.law() {
            AnyLaw::Ntsmc(l) => Some(*l),
            _ => None,
        })
        .expect("the paper compares an NTSMC")
}

// ---------------------------------------------------------------------------
// Real laws: every metric against the record of the law's calls
// ---------------------------------------------------------------------------

#[test]
fn ts_ntsmc_metrics_are_those_of_the_record_of_its_calls() {
    // 3 s of the paper's TS-NTSMC (unit-vector switching, the lateral
    // disturbance): its u flips between RK4 stages, so every stage-rate
    // choice of the metrics shows in the numbers.
    let p = paper(3.0, |_| {});
    let (dt, t_end) = (p.sim.dt_s, p.sim.t_end_s());
    let (s, calls) = fly(&p, ts_ntsmc(&p), &p.sim.metrics);
    assert_eq!(s.outcome, Outcome::Completed);
    assert_eq!(s.steps, p.sim.n_steps);
    let n = s.steps as usize;
    let end = End::Completed(t_end, &s.final_state);
    let want = expected(&calls, &p.reference, &p.initial, n, dt, &p.sim.metrics, end);
    check("TS-NTSMC, 3 s", &s.metrics, &want.m);
    let m = &s.metrics;

    // The comparison tells a wrong runner apart (each line is a mutation
    // of the runner and the value it would report):
    // - energy with equal stage weights 1/4 instead of 1/6, 2/6, 2/6, 1/6;
    let quarter = energy_with(&want.groups, dt, [0.25; 4]);
    assert!(!close(quarter, m.control_energy, 1e-6), "1/4 weights");
    // - energy from the step starts only (a left Riemann sum);
    let left = energy_with(&want.groups, dt, [1.0, 0.0, 0.0, 0.0]);
    assert!(!close(left, m.control_energy, 1e-6), "stage 1 only");
    // - chattering from the step starts only: the stage-rate switching
    //   aliases away, the figure drops by orders of magnitude;
    let starts = total_variation(want.groups.iter().map(|g| &g[0])) / t_end;
    assert!(starts < 0.1 * m.chattering, "{starts} vs {}", m.chattering);
    assert!(
        m.chattering > 1e3,
        "the TS-NTSMC chatters: {}",
        m.chattering
    );
    // - chattering with the first call differenced against u = 0;
    let u0: f64 = calls[0].u.iter().map(|v| v.abs()).sum();
    assert_ne!(
        m.chattering,
        (m.chattering * t_end + u0) / t_end,
        "u0 = {u0}"
    );
    // - the final state in the IAE/ISE with weight dt;
    let e_fin = want.samples.last().unwrap().1;
    assert_ne!(
        m.iae,
        m.iae + pos2(&e_fin).sqrt() * dt,
        "IAE with the final state"
    );
    assert_ne!(m.ise, m.ise + pos2(&e_fin) * dt, "ISE with the final state");
    // - the peak over step starts only.
    assert_ne!(
        peak(want.groups.iter().map(|g| &g[0])),
        m.peak_tau,
        "peak at stage 1"
    );
}

#[test]
fn ts_ntsmc_convergence_times_are_those_of_the_record() {
    // The TS-NTSMC with t_s = 2.5 s over 3 s: the errors reach the default
    // tolerances (1 cm, 1 mrad) inside the run, axis by axis at different
    // times, so the convergence times are neither 0 nor None.
    let p = paper(3.0, |s| {
        for c in &mut s.controllers {
            if let ControllerConfig::TsNtsmc(t) = &mut c.law {
                *t = TsNtsmcParams::paper(2.5);
            }
        }
    });
    let (dt, t_end) = (p.sim.dt_s, p.sim.t_end_s());
    let (s, calls) = fly(&p, ts_ntsmc(&p), &p.sim.metrics);
    assert_eq!(s.outcome, Outcome::Completed);
    let n = s.steps as usize;
    let end = End::Completed(t_end, &s.final_state);
    let want = expected(&calls, &p.reference, &p.initial, n, dt, &p.sim.metrics, end);
    check("TS-NTSMC t_s = 2.5 s, 3 s", &s.metrics, &want.m);
    let m = &s.metrics;
    for (name, t) in [
        ("position", m.convergence_time_s),
        ("attitude", m.attitude_convergence_s),
    ] {
        let t = t.unwrap_or_else(|| panic!("{name} converges: {m:?}"));
        assert!(0.0 < t && t < t_end, "{name}: {t}");
    }
}

#[test]
fn ntsmc_guard_count_and_metrics_are_those_of_the_record() {
    // (a) The paper's start with eps = 3e4: ||h||² falls below eps at about
    // 2.85 s and stays there, and the step it crosses has stage 1 above eps
    // and a later stage below: a runner that looked at stage 1 only would
    // count one step fewer.
    let p = paper(10.0, with_ntsmc_eps(3e4));
    let (dt, t_end) = (p.sim.dt_s, p.sim.t_end_s());
    let (s, calls) = fly(&p, ntsmc(&p), &p.sim.metrics);
    assert_eq!(s.outcome, Outcome::Completed);
    let n = s.steps as usize;
    let end = End::Completed(t_end, &s.final_state);
    let want = expected(&calls, &p.reference, &p.initial, n, dt, &p.sim.metrics, end);
    check("NTSMC, eps 3e4, 10 s", &s.metrics, &want.m);
    let g = s.metrics.guard_activations;
    assert!(
        0 < g && g < s.steps,
        "the guard fires in part of the run: {g}"
    );
    let at_stage = |i: usize| want.groups.iter().filter(|g| g[i].guard).count() as u64;
    assert_ne!(g, at_stage(0), "a step with the guard after stage 1 only");
    // Counting guarded evaluations rather than steps would give this:
    let evaluations = want
        .groups
        .iter()
        .flat_map(|g| g.iter())
        .filter(|c| c.guard)
        .count();
    assert_ne!(g, evaluations as u64);

    // (b) A start with e_dot(0) = 0 up to rounding (the attitude on the
    // reference, V = J^-1 eta_d_dot): then h = 0 and the guard is active at
    // once; with eps = 1e-2 it lets go after 0.17 s, in a step whose stage 1
    // is guarded and whose stage 4 is not: a runner that looked at the last
    // stage (or stages 2-4) only would count one step fewer.
    let mut p = paper(2.0, with_ntsmc_eps(1e-2));
    let r0 = p.reference.sample(0.0);
    p.initial.eta[3..].copy_from_slice(&r0.eta_d[3..]);
    p.initial.nu = Kinematics::new(&p.initial.eta)
        .unwrap()
        .body_velocity(&r0.eta_d_dot);
    let (s, calls) = fly(&p, ntsmc(&p), &p.sim.metrics);
    assert_eq!(s.outcome, Outcome::Completed);
    let n = s.steps as usize;
    let end = End::Completed(p.sim.t_end_s(), &s.final_state);
    let want = expected(&calls, &p.reference, &p.initial, n, dt, &p.sim.metrics, end);
    check("NTSMC, e_dot(0) = 0, eps 1e-2, 2 s", &s.metrics, &want.m);
    let g = s.metrics.guard_activations;
    assert!(
        0 < g && g < s.steps,
        "the guard fires in part of the run: {g}"
    );
    assert!(calls[0].guard, "h = 0 at the start");
    let at_stage = |i: usize| want.groups.iter().filter(|g| g[i].guard).count() as u64;
    assert_ne!(g, at_stage(3), "a step with the guard before stage 4 only");
    let later = want
        .groups
        .iter()
        .filter(|g| g[1..].iter().any(|c| c.guard))
        .count();
    assert_ne!(g, later as u64, "a step with the guard at stage 1 only");
}

// ---------------------------------------------------------------------------
// Hand-made laws on a still airship: closed forms
// ---------------------------------------------------------------------------

/// A hand-made law: `u` is a function of the call's index since the last
/// reset (0, 1, 2, ...), whatever the state.
struct Scripted<F> {
    script: F,
    calls: u64,
}

impl<F: Fn(u64) -> Vec6> Scripted<F> {
    fn new(script: F) -> Self {
        Scripted { script, calls: 0 }
    }
}

impl<F: Fn(u64) -> Vec6> Controller for Scripted<F> {
    fn control(&mut self, _: f64, _: &State, _: &Kinematics, _: &RefSample) -> ControlOutput {
        let u = (self.script)(self.calls);
        self.calls += 1;
        ControlOutput {
            u,
            s: [0.0; 6],
            guard_active: false,
            disturbance: [0.0; 6],
        }
    }

    fn reset(&mut self) {
        self.calls = 0;
    }
}

/// RK4 with the law at every stage, `n` steps of `dt`, no trace, the
/// default bounds.
fn rk4(dt: f64, n: u64) -> SimSettings {
    SimSettings {
        max_steps: u64::MAX,
        ..SimSettings::rk4(dt, n)
    }
}

/// A reference that holds `eta_d`.
fn hold(eta_d: Vec6) -> impl Fn(f64) -> RefSample + Copy {
    move |_| RefSample {
        eta_d,
        ..RefSample::default()
    }
}

/// Flies a scripted law on `plant` with no disturbance, recording it.
#[allow(clippy::too_many_arguments)]
fn fly_scripted(
    plant: &Airship,
    script: impl Fn(u64) -> Vec6,
    x0: State,
    eta_d: Vec6,
    sim: &SimSettings,
    cfg: &MetricsConfig,
) -> (RunSummary, Vec<Call>) {
    let sim = SimSettings {
        metrics: *cfg,
        ..*sim
    };
    let reference = hold(eta_d);
    let mut cl = ClosedLoop::new(*plant, Recording::new(Scripted::new(script)), &reference);
    let s = cl.run(x0, &sim, &mut ()).unwrap();
    (s, cl.law().calls.clone())
}

/// The surge mass `m + m_u` of the paper's airship.
fn surge_mass() -> f64 {
    let p = AirshipParams::paper();
    p.m_kg + p.m_u_kg
}

/// Level (all angles 0, so `R = T = I`), at rest in every other axis,
/// neutrally buoyant: `g(eta) = 0` (the centre of buoyancy 5 cm above the
/// CG gives a moment only when tilted), and for a pure surge `C(V) V = 0`.
/// A constant earth-frame force `[F, 0, ...]` is then the body force
/// `[F, 0, ...]` and the motion is `x_ddot = F / (m + m_u)`, which RK4
/// integrates exactly (up to rounding).
fn level(x: f64, u: f64) -> State {
    State {
        eta: [x, 0.0, 10.0, 0.0, 0.0, 0.0],
        nu: [u, 0.0, 0.0, 0.0, 0.0, 0.0],
    }
}

const LEVEL: Vec6 = [0.0, 0.0, 10.0, 0.0, 0.0, 0.0];

#[test]
fn the_still_airship_is_what_the_closed_forms_assume() {
    let plant = Airship::paper();
    let kin = Kinematics::new(&LEVEL).unwrap();
    assert_eq!(plant.restoring(&kin), [0.0; 6], "g = 0 level");
    let f = [5.35, 0.0, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(kin.tau_from_u(&f), f, "tau = u level");
    assert_eq!(
        plant.coriolis(&level(0.0, 3.0).nu),
        [0.0; 6],
        "C(V)V = 0 in surge"
    );
}

/// `sum_{k=0}^{n-1} k^2` and `k^4`, exactly (as integers, then f64).
fn power_sums(n: u64) -> (f64, f64) {
    let (s2, s4) = (0..n).fold((0u128, 0u128), |(a, b), k| {
        let k = u128::from(k);
        (a + k * k, b + k * k * k * k)
    });
    (s2 as f64, s4 as f64)
}

#[test]
fn a_constant_surge_force_from_rest_gives_the_closed_form_metrics() {
    // e_x(t) = a t²/2 with a = F / (m + m_u); every other error is 0.
    let plant = Airship::paper();
    let (f, dt, n) = (5.35, 0.01, 200u64);
    let a = f / surge_mass();
    let t_end = n as f64 * dt;
    let sim = rk4(dt, n);
    let cfg = MetricsConfig::default();
    let u = [f, 0.0, 0.0, 0.0, 0.0, 0.0];
    let (s, calls) = fly_scripted(&plant, |_| u, level(0.0, 0.0), LEVEL, &sim, &cfg);
    assert_eq!(s.outcome, Outcome::Completed);
    // The motion is the closed form: RK4 is exact on a quadratic.
    let fin = &s.final_state;
    assert!(close(fin.eta[0], a * t_end * t_end / 2.0, 1e-13), "{fin:?}");
    assert!(close(fin.nu[0], a * t_end, 1e-13), "{fin:?}");
    assert_eq!(&fin.eta[1..], &LEVEL[1..], "no other motion");
    assert_eq!(&fin.nu[1..], &[0.0; 5], "no other motion");

    let m = &s.metrics;
    let (s2, s4) = power_sums(n);
    // IAE = sum_k a (k dt)²/2 dt, ISE = sum_k (a (k dt)²/2)² dt, over the
    // step starts k = 0..n-1 (the final state has weight 0: with it, IAE
    // would grow by a t_end²/2 dt = 0.01 m·s, 1.5% here).
    assert!(
        close(m.iae, a / 2.0 * dt.powi(3) * s2, 1e-12),
        "IAE {}",
        m.iae
    );
    assert!(
        close(m.ise, a * a / 4.0 * dt.powi(5) * s4, 1e-12),
        "ISE {}",
        m.ise
    );
    assert!(close(
        m.final_position_error_m,
        a * t_end * t_end / 2.0,
        1e-13
    ));
    // Every call sees tau = [F, 0, ...]: the peak exactly, the energy
    // F² t_end (1/4-weights would give it too: this case pins the scale,
    // the TS-NTSMC test the weights), no chattering.
    assert_eq!(m.peak_tau, u);
    assert!(
        close(m.control_energy, f * f * t_end, 1e-12),
        "{}",
        m.control_energy
    );
    assert_eq!(m.chattering, 0.0);
    assert_eq!(m.guard_activations, 0);
    // e_x grows past 1 cm at 0.14 s and stays out: x never converges; the
    // other axes are exactly on the reference from t = 0.
    let others = Some(0.0);
    assert_eq!(
        m.axis_convergence_s,
        [None, others, others, others, others, others]
    );
    assert_eq!(m.convergence_time_s, None);
    assert_eq!(m.attitude_convergence_s, Some(0.0));
    // And the record gives the same.
    let end = End::Completed(t_end, fin);
    check(
        "constant surge force",
        m,
        &expected(
            &calls,
            &hold(LEVEL),
            &level(0.0, 0.0),
            n as usize,
            dt,
            &cfg,
            end,
        )
        .m,
    );

    // The final state decides: with a tolerance between e_x at the last
    // step start (a 1.99²/2) and at t_end (a 2²/2), every step start is
    // within it and the final state is not, so x has not converged (a
    // runner that skipped the final state would say Some(0.0)).
    let e_last_start = a * ((n - 1) as f64 * dt).powi(2) / 2.0;
    let e_end = a * t_end * t_end / 2.0;
    let between = MetricsConfig {
        position_tol_m: 0.5 * (e_last_start + e_end),
        ..cfg
    };
    let (s, _) = fly_scripted(&plant, |_| u, level(0.0, 0.0), LEVEL, &sim, &between);
    assert_eq!(s.metrics.axis_convergence_s[0], None);
    assert_eq!(s.metrics.convergence_time_s, None);
    // Just above the final error, everything is within from t = 0.
    let above = MetricsConfig {
        position_tol_m: e_end * 1.001,
        ..cfg
    };
    let (s, _) = fly_scripted(&plant, |_| u, level(0.0, 0.0), LEVEL, &sim, &above);
    assert_eq!(s.metrics.axis_convergence_s[0], Some(0.0));
    assert_eq!(s.metrics.convergence_time_s, Some(0.0));
}

#[test]
fn a_braking_approach_converges_at_the_closed_form_time() {
    // From x = -a T²/2 at speed a T, braking at -a: e_x(t) = -a (T - t)²/2,
    // on the reference exactly at t_end = T.
    let plant = Airship::paper();
    let (f, dt, n) = (5.35, 0.01, 200u64);
    let a = f / surge_mass();
    let t_end = n as f64 * dt;
    let x0 = level(-a * t_end * t_end / 2.0, a * t_end);
    let sim = rk4(dt, n);
    // |e_x(k dt)| = a (dt (n - k))²/2 = 0.025 (n - k)² mm is within
    // 1.2 cm exactly for n - k <= 21 (1.1025 cm; 22 gives 1.21 cm).
    assert!((a - 0.5).abs() < 1e-12, "a = {a}");
    let cfg = MetricsConfig {
        position_tol_m: 0.012,
        ..MetricsConfig::default()
    };
    let u = [-f, 0.0, 0.0, 0.0, 0.0, 0.0];
    let (s, calls) = fly_scripted(&plant, |_| u, x0, LEVEL, &sim, &cfg);
    assert_eq!(s.outcome, Outcome::Completed);
    let m = &s.metrics;
    let t_c = Some((n - 21) as f64 * dt);
    let zero = Some(0.0);
    assert_eq!(m.axis_convergence_s, [t_c, zero, zero, zero, zero, zero]);
    assert_eq!(m.convergence_time_s, t_c);
    assert_eq!(m.attitude_convergence_s, zero);
    // IAE = sum_{j=1}^{n} a (j dt)²/2 dt (j = n - k), ISE likewise.
    let (s2, s4) = power_sums(n + 1);
    assert!(
        close(m.iae, a / 2.0 * dt.powi(3) * s2, 1e-12),
        "IAE {}",
        m.iae
    );
    assert!(
        close(m.ise, a * a / 4.0 * dt.powi(5) * s4, 1e-12),
        "ISE {}",
        m.ise
    );
    assert!(
        m.final_position_error_m < 1e-12,
        "{}",
        m.final_position_error_m
    );
    assert_eq!(m.peak_tau, [f, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(close(m.control_energy, f * f * t_end, 1e-12));
    assert_eq!(m.chattering, 0.0);
    let end = End::Completed(t_end, &s.final_state);
    check(
        "braking approach",
        m,
        &expected(&calls, &hold(LEVEL), &x0, n as usize, dt, &cfg, end).m,
    );
}

#[test]
fn a_force_that_flips_at_every_call_gives_the_closed_form_chattering() {
    // u = +F, -F, +F, -F, ... call by call: stage 1 of every step is +F.
    // Over a step RK4 then averages the acceleration to (1 - 2 + 2 - 1)/6 = 0
    // and moves x by a dt²/6: the airship creeps, x(k dt) = k a dt²/6.
    // F is a power of two, so the total variation 2F (4n - 1) is summed
    // exactly and the chattering is exact.
    let plant = Airship::paper();
    let (f, dt, n) = (4.0, 0.01, 200u64);
    let a = f / surge_mass();
    let t_end = n as f64 * dt;
    let sim = rk4(dt, n);
    let cfg = MetricsConfig::default();
    let flip = |j: u64| {
        let sign = if j.is_multiple_of(2) { 1.0 } else { -1.0 };
        [sign * f, 0.0, 0.0, 0.0, 0.0, 0.0]
    };
    let (s, calls) = fly_scripted(&plant, flip, level(0.0, 0.0), LEVEL, &sim, &cfg);
    assert_eq!(s.outcome, Outcome::Completed);
    let m = &s.metrics;
    // 4n calls, 4n - 1 changes of 2F each: the first call has no
    // predecessor (a runner that differenced it against u = 0 would add F;
    // one that sampled step starts only would see 0; one that included a
    // trailing call at t_end would add 2F).
    assert_eq!(m.chattering, 2.0 * f * (4 * n - 1) as f64 / t_end);
    assert_eq!(m.peak_tau, [f, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(close(m.control_energy, f * f * t_end, 1e-12));
    assert!(close(
        s.final_state.eta[0],
        n as f64 * a * dt * dt / 6.0,
        1e-12
    ));
    assert_eq!(
        s.final_state.nu[0], 0.0,
        "the surge speed averages out exactly"
    );
    // IAE = sum_k k a dt²/6 dt.
    let iae = a * dt.powi(3) / 6.0 * (n * (n - 1) / 2) as f64;
    assert!(close(m.iae, iae, 1e-12), "IAE {} vs {iae}", m.iae);
    let end = End::Completed(t_end, &s.final_state);
    check(
        "flipping force",
        m,
        &expected(
            &calls,
            &hold(LEVEL),
            &level(0.0, 0.0),
            n as usize,
            dt,
            &cfg,
            end,
        )
        .m,
    );
}

// ---------------------------------------------------------------------------
// Gimbal lock: a divergence, alone and in lock-step
// ---------------------------------------------------------------------------

/// The reason of a diverged run (panics on a completed one).
fn why(s: &RunSummary) -> (f64, &str) {
    match &s.outcome {
        Outcome::Diverged { time_s: t_s, why } => (*t_s, why.as_str()),
        other => panic!("expected a divergence, got {other:?}"),
    }
}

/// The kinematics refused a stage within 1e-6 rad of 90° pitch.
fn is_pitch_singular(why: &str) -> bool {
    why.contains("pitch") && why.contains("within 1e-6 rad")
}

/// An end-of-step state past 90° pitch: no stage landed on the singularity,
/// the step stepped over it.
fn is_pitch_crossed(why: &str) -> bool {
    why.contains("pitch") && why.contains("passed ±90°")
}

#[test]
fn a_run_into_gimbal_lock_diverges_at_the_stage_that_meets_it() {
    // Centre of buoyancy at the CG and neutral buoyancy: g = 0 at every
    // attitude. Roll, yaw and every other rate stay 0, so the earth-frame
    // moment u = [0, 0, 0, 0, M, 0] is the body pitch moment M, C(V)V = 0,
    // and pitch(t) = q0 t + alpha t²/2 with alpha = M / (I_y + I_q), which
    // RK4 integrates exactly: with q0 chosen for pitch(0.5 s) = 90°, stage 4
    // of step 499 (x + dt f(x3), the quadratic at 0.5 s) meets the
    // singularity.
    let params = AirshipParams {
        z_c_m: 0.0,
        ..AirshipParams::paper()
    };
    let plant = Airship::new(params).unwrap();
    let inertia = params.i_y_kg_m2 + params.i_q_kg_m2;
    let (dt, n) = (1e-3, 1000u64);
    let moment = 2.0 * inertia;
    let alpha = moment / inertia;
    let q0 = (std::f64::consts::FRAC_PI_2 - alpha * 0.5 * 0.5 / 2.0) / 0.5;
    let x0 = State {
        eta: LEVEL,
        nu: [0.0, 0.0, 0.0, 0.0, q0, 0.0],
    };
    // The reference 5 m ahead: a constant position error, so the error
    // integrals count the sampled step starts.
    let eta_d = [5.0, 0.0, 10.0, 0.0, 0.0, 0.0];
    let cfg = MetricsConfig::default();
    let u = [0.0, 0.0, 0.0, 0.0, moment, 0.0];
    let (s, calls) = fly_scripted(&plant, |_| u, x0, eta_d, &rk4(dt, n), &cfg);

    let (t_s, reason) = why(&s);
    assert!(is_pitch_singular(reason), "{reason}");
    assert_eq!(t_s, 499.0 * dt, "the time of the step it diverged in");
    assert_eq!(s.steps, 499);
    // The four stages of step 499 ran (the law sees every stage, as a
    // lock-step lane does); stage 4's kinematics failed, and the step with it.
    assert_eq!(calls.len(), 4 * 499 + 4);
    assert_eq!(calls[4 * 499 + 3].t, 0.5, "stage 4 of step 499");
    // The last acceptable state: the start of step 499.
    assert_eq!(s.final_state, calls[4 * 499].x);
    let t = 499.0 * dt;
    assert!(close(
        s.final_state.eta[4],
        q0 * t + alpha * t * t / 2.0,
        1e-12
    ));
    assert_eq!(&s.final_state.eta[..4], &LEVEL[..4], "no other motion");

    let m = &s.metrics;
    assert_eq!(
        m.convergence_time_s, None,
        "a diverged run converges nowhere"
    );
    assert_eq!(m.attitude_convergence_s, None);
    assert_eq!(m.axis_convergence_s, [None; 6], "not even y, z, roll, yaw");
    // A divergence inside step k: every metric covers the k = 499 accepted
    // steps (step starts 0..k, 0.499 s); step 499, which failed, adds
    // nothing (it used to add its step start to the error integrals).
    assert!(close(m.iae, 5.0 * 499.0 * dt, 1e-12), "IAE {}", m.iae);
    assert!(close(m.ise, 25.0 * 499.0 * dt, 1e-12), "ISE {}", m.ise);
    assert_eq!(m.final_position_error_m, 5.0);
    assert_eq!(m.peak_tau, u);
    assert!(close(m.control_energy, moment * moment * 499.0 * dt, 1e-12));
    assert_eq!(m.chattering, 0.0);
    let end = End::Diverged {
        fin: &s.final_state,
    };
    check(
        "gimbal lock, scripted",
        m,
        &expected(&calls, &hold(eta_d), &x0, 499, dt, &cfg, end).m,
    );
}

/// Bit-level equality of two summaries (`PartialEq` would equate 0 and -0).
fn same_bits(a: &RunSummary, b: &RunSummary) -> bool {
    let bits = |s: &RunSummary| -> Vec<u64> {
        s.final_state
            .eta
            .iter()
            .chain(&s.final_state.nu)
            .map(|v| v.to_bits())
            .collect()
    };
    format!("{a:?}") == format!("{b:?}") && bits(a) == bits(b)
}

/// The paper's scenario started 2 mrad short of 90° pitch, pitching up at
/// 10 mrad/s (nothing else moving but the reference), on four airships
/// whose rotational inertias are the nominal ones times `factors`. On the
/// stiffest ones (1e5 and more) the law's torque barely turns the pitch,
/// which reaches 90° at 0.2 s; on the nominal-ish ones the law turns it or
/// spins the airship up past the rate bounds first.
fn gimbal_lanes(factors: [f64; 4]) -> (Prepared, [Airship; 4]) {
    let mut p = paper(0.5, |_| {});
    p.initial.eta[3] = 0.0;
    p.initial.eta[4] = std::f64::consts::FRAC_PI_2 - 2e-3;
    p.initial.eta[5] = 0.02;
    p.initial.nu = [0.0, 0.0, 0.0, 0.0, 1e-2, 0.0];
    let plants = factors.map(|f| {
        let mut k = Perturbation::identity();
        for id in [
            ParamId::IX,
            ParamId::IY,
            ParamId::IZ,
            ParamId::IQ,
            ParamId::IR,
        ] {
            k.set(id, f);
        }
        Airship::new(AirshipParams::paper().perturbed(&k).unwrap()).unwrap()
    });
    (p, plants)
}

/// Each lane of `plants` flown alone (recorded) and in lock-step: the
/// summaries must agree bit for bit, and each single run's metrics must be
/// those of its record.
fn gimbal_lock_step<C, L>(label: &str, factors: [f64; 4], law: C, lanes_law: L)
where
    C: Controller + Copy,
    L: Controller<F64x<4>>,
{
    let (p, plants) = gimbal_lanes(factors);
    let dt = p.sim.dt_s;
    let alone: Vec<(RunSummary, Vec<Call>)> = plants
        .iter()
        .map(|plant| {
            let mut cl = ClosedLoop::new(*plant, Recording::new(law), &p.reference)
                .with_disturbance(&p.disturbances);
            let s = cl.run(p.initial, &p.sim, &mut ()).unwrap();
            (s, cl.law().calls.clone())
        })
        .collect();
    let together = ClosedLoop::new(
        Dynamics::<F64x<4>>::from_lanes(|l| plants[l]),
        lanes_law,
        &p.reference,
    )
    .with_disturbance(&p.disturbances)
    .run_lanes(Isa::detect(), p.initial, &p.sim, &mut [(); 4])
    .expect("RK4 runs in lock-step");
    for (l, ((single, calls), lane)) in alone.iter().zip(&together).enumerate() {
        assert!(
            same_bits(single, lane),
            "{label} lane {l}: alone {single:?}\nlock-step {lane:?}"
        );
        let n = single.steps as usize;
        let end = match &single.outcome {
            Outcome::Completed => End::Completed(p.sim.t_end_s(), &single.final_state),
            // Kinematics refused at stage 2-4 of step n, or the end state
            // of step n out of bounds: n accepted steps either way.
            Outcome::Diverged { why: reason, .. } => {
                assert!(
                    is_pitch_singular(reason)
                        || is_pitch_crossed(reason)
                        || reason.contains("exceeds bounds"),
                    "{reason}"
                );
                End::Diverged {
                    fin: &single.final_state,
                }
            }
            other => panic!("{other:?}"),
        };
        let want = expected(calls, &p.reference, &p.initial, n, dt, &p.sim.metrics, end);
        check(&format!("{label} lane {l}"), &single.metrics, &want.m);
    }
    // The stiff lanes meet 90° at stage 4 of step 199 (2 mrad short at
    // 10 mrad/s); each other lane stays below 90° at every stage it ran
    // (so it is not a lane that stepped over the singularity unseen).
    let mut singular = 0;
    for (l, (lane, (_, calls))) in together.iter().zip(&alone).enumerate() {
        match &lane.outcome {
            Outcome::Diverged {
                time_s: t_s,
                why: reason,
            } if is_pitch_singular(reason) => {
                singular += 1;
                assert_eq!(*t_s, lane.steps as f64 * dt, "{label} lane {l}");
            }
            // The end state of the step after the accepted ones: met at
            // the end of that step.
            Outcome::Diverged {
                time_s: t_s,
                why: reason,
            } if is_pitch_crossed(reason) || reason.contains("exceeds bounds") => {
                assert!(factors[l] < 1e5, "{label} lane {l}: {reason}");
                assert_eq!(*t_s, (lane.steps + 1) as f64 * dt, "{label} lane {l}");
            }
            _ => {
                assert!(factors[l] < 1e5, "{label} lane {l}: {:?}", lane.outcome);
                let top = calls.iter().map(|c| c.x.eta[4]).fold(f64::MIN, f64::max);
                assert!(
                    top < std::f64::consts::FRAC_PI_2,
                    "{label} lane {l}: pitch {top} past 90° unseen"
                );
            }
        }
        if factors[l] >= 1e5 {
            assert!(is_pitch_singular(why(lane).1), "{label} lane {l}");
            assert_eq!(why(lane).0, 199.0 * dt, "{label} lane {l}");
            assert_eq!(lane.steps, 199, "{label} lane {l}");
        }
    }
    assert!(
        0 < singular && singular < 4,
        "{label}: {singular} singular lanes"
    );
}

#[test]
fn lock_step_lanes_that_reach_gimbal_lock_diverge_as_single_runs_do() {
    // Factors picked so that every lane either meets the singularity or
    // stays below 90°: the TS-NTSMC spins the 3x airship past the rate
    // bound at 54 ms; the NTSMC flies the 1.5x one to the end and spins the
    // 3x one up at 0.16 s; the 1e5x-1e7x airships meet 90° at 0.2 s. (On most other inertias both laws carry the
    // pitch over 90° between two stages, which the runner does not see: see
    // `a_pitch_that_steps_over_90_degrees_is_a_divergence`.)
    let p = paper(0.5, |_| {});
    let ts = ts_ntsmc(&p);
    gimbal_lock_step(
        "TS-NTSMC",
        [3.0, 1e5, 1e6, 1e7],
        ts,
        TsNtsmc::<F64x<4>>::lanes(&ts),
    );
    let nt = ntsmc(&p);
    gimbal_lock_step(
        "NTSMC",
        [1.5, 3.0, 1e5, 1e6],
        nt,
        Ntsmc::<F64x<4>>::lanes(&nt),
    );
}

// ---------------------------------------------------------------------------
// Divergences the runner once missed or mis-reported
// ---------------------------------------------------------------------------

#[test]
fn a_pitch_that_steps_over_90_degrees_is_a_divergence() {
    // The nominal airship, level at rest, under a constant 100 N·m pitch
    // moment: pitch passes 90° at about 0.95 s, 1.7 mrad per stage, and no
    // stage lands within the 1e-6 rad the kinematics refuse. The run used
    // to complete with pitch 3.93 rad (225°); the state check now sees a
    // pitch past 90°.
    let plant = Airship::paper();
    let u = [0.0, 0.0, 0.0, 0.0, 100.0, 0.0];
    let cfg = MetricsConfig::default();
    let (s, calls) = fly_scripted(
        &plant,
        |_| u,
        level(0.0, 0.0),
        LEVEL,
        &rk4(1e-3, 1500),
        &cfg,
    );
    let top = calls.iter().map(|c| c.x.eta[4]).fold(f64::MIN, f64::max);
    assert!(
        top > std::f64::consts::FRAC_PI_2,
        "the pitch went past 90°: {top}"
    );
    let (t_s, reason) = why(&s);
    assert!(is_pitch_crossed(reason), "{reason}");
    // Met at the end of the step that crossed; the last acceptable state
    // is still below 90°.
    assert_eq!(t_s, (s.steps + 1) as f64 * 1e-3);
    assert!(s.final_state.eta[4] < std::f64::consts::FRAC_PI_2);
}

#[test]
fn the_final_position_error_of_a_diverged_run_is_that_of_its_final_state() {
    let plant = Airship::paper();
    let cfg = MetricsConfig::default();
    let f = [5.35, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut at_90 = level(3.0, 0.0);
    at_90.eta[4] = std::f64::consts::FRAC_PI_2;
    type Script = Box<dyn Fn(u64) -> Vec6>;
    let cases: [(&str, State, Script, u64); 3] = [
        // Out of bounds at t = 0 (20 km off): reported 0.
        (
            "x0 out of bounds",
            level(2e4, 0.0),
            Box::new(|_| [0.0; 6]),
            10,
        ),
        // Kinematics refused at t = 0 (3 m off): reported 0.
        ("x0 at 90° pitch", at_90, Box::new(|_| [0.0; 6]), 10),
        // A non-finite u at stage 1 of step 100 (dt = 0.01): final_state
        // is the start of step 100 (x = a t²/2 = 0.25 m), the error
        // reported was that of step 99 (0.245025 m).
        (
            "NaN u at step 100",
            level(0.0, 0.0),
            Box::new(move |j| if j == 400 { [f64::NAN; 6] } else { f }),
            200,
        ),
    ];
    let mut wrong = Vec::new();
    for (label, x0, script, n) in cases {
        let (s, _) = fly_scripted(&plant, script, x0, LEVEL, &rk4(0.01, n), &cfg);
        why(&s);
        let e = pos2(&err(&s.final_state, &hold(LEVEL)(0.0))).sqrt();
        if s.metrics.final_position_error_m != e {
            wrong.push(format!(
                "{label}: reports {} m, final state {e} m",
                s.metrics.final_position_error_m
            ));
        }
    }
    assert!(wrong.is_empty(), "{wrong:#?}");
}
