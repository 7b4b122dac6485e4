//! The run loop: one implementation for one run and for lock-step groups.
//!
//! [`fly`] integrates a closed loop (a [`Plant`], a [`Controller`], a
//! [`Reference`], a [`LaneDisturbance`]) with a number type `T`: `f64` for
//! one run, [`F64x<N>`](airship_model::F64x) for `N` samples in lock-step,
//! one per lane. Every stage goes through [`eval`], every state through
//! [`state_ok`], every step through the same loop; a lane that fails a check
//! retires with its own outcome while the others fly on, and a single run is
//! the one-lane case of that. So a sample gives the same bits alone or in
//! any lane of a group, by construction: there is no second loop to agree
//! with.
//!
//! The adaptive Dormand-Prince integrator ([`dormand_prince`]) takes its
//! own step sizes per run and so flies one run at a time, with the same
//! stage evaluation and state check.

use actuators::{Actuator, ActuatorAcc, Channels, Ideal, LagState};
use airship_model::{Air, Kinematics, Mask, Plant, Real, State, Vec6};
use controllers::{AnyController, ControlOutput, Controller, RefSample, Reference};
use disturbances::{Disturbance, TimeParts};
use sensors::{Sensing, SensorModel};

use crate::run::{
    Bounds, ControlAcc, IntegratorConfig, MetricsAcc, MetricsConfig, Observer, Outcome, RunSummary,
    SimSettings,
};

/// The most lanes a group may have (the widest lane vector of this crate
/// is 4; room to spare).
pub const MAX_LANES: usize = 8;

/// The disturbance of a closed loop, lane by lane.
///
/// A time-only split ([`TimeParts`]) lets the loop compute the disturbance
/// once per distinct stage time for every lane; otherwise it is evaluated
/// at each lane's state.
pub trait LaneDisturbance<T: Real> {
    /// The time-only parts of every lane at `t_s`, when every lane has them.
    fn time_parts(&self, t_s: f64) -> Option<TimeParts<T>>;
    /// The body wrench of every lane at `t_s` and its state.
    fn wrench(&self, t_s: f64, x: &State<T>, kin: &Kinematics<T>) -> Vec6<T>;
    /// The air of every lane at `t_s` (`None`: still air in every lane;
    /// a lane without wind has still air when another has some).
    fn air(&self, t_s: f64) -> Option<Air<T>>;
}

/// The same disturbance in every lane: one run, or a group of samples
/// whose disturbances are equal (its time parts are computed once).
#[derive(Clone, Copy, Debug)]
pub struct Same<'a, D: ?Sized>(pub &'a D);

/// Lane `l` disturbed by `lanes[l]` (`T::LANES` of them).
#[derive(Clone, Copy, Debug)]
pub struct PerLane<'a, D> {
    lanes: &'a [&'a D],
    /// Whose time parts every lane shares, if any.
    parts: Option<&'a D>,
}

impl<'a, D> PerLane<'a, D> {
    /// Every lane its own disturbance.
    pub fn new(lanes: &'a [&'a D]) -> Self {
        PerLane { lanes, parts: None }
    }

    /// Every lane its own disturbance, whose time parts are all those of
    /// `parts`: samples whose models differ only in their winds (a
    /// gust's per-sample seed), whose wrench is computed once for the
    /// group while each lane flies its own air. The caller vouches for
    /// the equality; the bits are those of [`PerLane::new`].
    pub fn sharing_parts(parts: &'a D, lanes: &'a [&'a D]) -> Self {
        PerLane {
            lanes,
            parts: Some(parts),
        }
    }
}

/// `f(l)` for every lane, assembled into lane vectors.
#[inline(always)]
fn per_lane<T: Real>(mut f: impl FnMut(usize) -> Vec6) -> Vec6<T> {
    let mut w = [[0.0; 6]; MAX_LANES];
    for (l, wl) in w.iter_mut().enumerate().take(T::LANES) {
        *wl = f(l);
    }
    airship_model::array_from_fn(|i| T::from_fn(|l| w[l][i]))
}

impl<T: Real, D: Disturbance + ?Sized> LaneDisturbance<T> for Same<'_, D> {
    #[inline(always)]
    fn time_parts(&self, t_s: f64) -> Option<TimeParts<T>> {
        self.0.time_parts(t_s).map(|p| TimeParts::splat(&p))
    }

    #[inline(always)]
    fn wrench(&self, t_s: f64, x: &State<T>, kin: &Kinematics<T>) -> Vec6<T> {
        per_lane(|l| self.0.wrench(t_s, &x.lane(l), &kin.lane(l)))
    }

    #[inline(always)]
    fn air(&self, t_s: f64) -> Option<Air<T>> {
        self.0.air(t_s).map(|a| Air::splat(&a))
    }
}

impl<T: Real, D: Disturbance> LaneDisturbance<T> for PerLane<'_, D> {
    #[inline(always)]
    fn time_parts(&self, t_s: f64) -> Option<TimeParts<T>> {
        if let Some(shared) = self.parts {
            return shared.time_parts(t_s).map(|p| TimeParts::splat(&p));
        }
        let mut parts = [TimeParts::default(); MAX_LANES];
        for (p, d) in parts.iter_mut().zip(self.lanes.iter().take(T::LANES)) {
            *p = d.time_parts(t_s)?;
        }
        Some(TimeParts::from_lanes(&parts[..T::LANES]))
    }

    #[inline(always)]
    fn wrench(&self, t_s: f64, x: &State<T>, kin: &Kinematics<T>) -> Vec6<T> {
        per_lane(|l| self.lanes[l].wrench(t_s, &x.lane(l), &kin.lane(l)))
    }

    #[inline(always)]
    fn air(&self, t_s: f64) -> Option<Air<T>> {
        let mut air = [Air::default(); MAX_LANES];
        let mut any = false;
        for (a, d) in air.iter_mut().zip(self.lanes.iter().take(T::LANES)) {
            if let Some(w) = d.air(t_s) {
                *a = w;
                any = true;
            }
        }
        any.then(|| Air::from_lanes(&air[..T::LANES]))
    }
}

/// One evaluation of the closed loop at a stage, every lane.
pub(crate) struct Stage<T: Real, A: Actuator<T> = Ideal> {
    pub(crate) xdot: State<T>,
    pub(crate) out: ControlOutput<T>,
    /// The law's demanded wrench `tau_c`.
    pub(crate) tau: Vec6<T>,
    /// The actuators' command for it (held with the law's output).
    pub(crate) cmd: A::Command,
    /// The achieved wrench `tau_a`, which the plant receives.
    pub(crate) tau_a: Vec6<T>,
    /// The actuator state this stage used, and its derivative.
    pub(crate) lag: A::Lag,
    pub(crate) lag_dot: A::Lag,
    /// Per lane, the kinematics were admissible ([`Kinematics::new`] would
    /// accept them): a lane that is not is diverged, whatever the rest.
    pub(crate) ok: T::Mask,
}

impl<T: Real, A: Actuator<T>> Clone for Stage<T, A> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T: Real, A: Actuator<T>> Copy for Stage<T, A> {}

/// The stage at `t`, `x`: kinematics once, shared by the law, the
/// disturbance and the plant. With `held`, the law is not called and its
/// output, body wrench and actuator command are applied (zero-order
/// hold). The actuators turn the law's wrench into the achieved one from
/// their state `lag` (`None`: settled on this stage's command, the start
/// of a run). `parts` is the disturbance's time-only split at `t`, when it
/// has one; `air`, the wind at `t` (`None`: still air).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn eval<T, P, C, A, D>(
    plant: &P,
    law: &mut C,
    act: &mut A,
    dist: &D,
    t: f64,
    x: &State<T>,
    r: &RefSample,
    held: Option<&Stage<T, A>>,
    lag: Option<&A::Lag>,
    parts: Option<&TimeParts<T>>,
    air: Option<&Air<T>>,
    seen: Option<&State<T>>,
) -> Stage<T, A>
where
    T: Real,
    P: Plant<T> + ?Sized,
    C: Controller<T> + ?Sized,
    A: Actuator<T>,
    D: LaneDisturbance<T> + ?Sized,
{
    let kin = Kinematics::evaluate(&x.eta);
    let ok = kin.admissible(&x.eta);
    let (out, tau, cmd) = match held {
        Some(h) => (h.out, h.tau, h.cmd),
        None => {
            // The law sees the measured state when there are sensors, and
            // turns its earth-frame `u` into a body wrench with the
            // attitude it measured (one call of the law either way).
            let measured;
            let (xl, kl) = match seen {
                Some(m) => {
                    measured = Kinematics::evaluate(&m.eta);
                    (m, &measured)
                }
                None => (x, &kin),
            };
            let out = law.control(t, xl, kl, r);
            let tau = kl.tau_from_u(&out.u);
            (out, tau, act.command(&tau))
        }
    };
    let lag = match lag {
        Some(l) => *l,
        None => act.settle(&cmd),
    };
    let (tau_a, lag_dot) = act.respond(&cmd, &lag);
    let d = match parts {
        Some(p) => p.apply(&kin),
        None => dist.wrench(t, x, &kin),
    };
    let total: Vec6<T> = airship_model::array_from_fn(|i| tau_a[i] + d[i]);
    Stage {
        xdot: match air {
            Some(a) => plant.derivative_in_air(x, &kin, &total, a),
            None => plant.derivative(x, &kin, &total),
        },
        out,
        tau,
        cmd,
        tau_a,
        lag,
        lag_dot,
        ok,
    }
}

/// [`eval`], not inlined: for the final sample of a run, so that the loop
/// holds one inlined copy of the stage fewer. (Compiled without the AVX2 of
/// a lock-step group's loop: the same IEEE operations, the same bits.)
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn eval_out_of_line<T, P, C, A, D>(
    plant: &P,
    law: &mut C,
    act: &mut A,
    dist: &D,
    t: f64,
    x: &State<T>,
    r: &RefSample,
    held: Option<&Stage<T, A>>,
    lag: Option<&A::Lag>,
    parts: Option<&TimeParts<T>>,
    air: Option<&Air<T>>,
    seen: Option<&State<T>>,
) -> Stage<T, A>
where
    T: Real,
    P: Plant<T> + ?Sized,
    C: Controller<T> + ?Sized,
    A: Actuator<T>,
    D: LaneDisturbance<T> + ?Sized,
{
    eval(plant, law, act, dist, t, x, r, held, lag, parts, air, seen)
}

/// `||e_pos||`, summed x, y, z.
#[inline(always)]
fn position_error<T: Real>(x: &State<T>, r: &RefSample) -> T {
    let mut e2 = T::zero();
    for i in 0..3 {
        let d = x.eta[i] - r.eta_d[i];
        e2 += d * d;
    }
    e2.sqrt()
}

/// The state checks of a run, per lane, in the order a failure is
/// explained: every component finite; pitch strictly within ±90° (a step's
/// end past it stepped over the singularity); the position error, body
/// speeds and body rates within `b`.
#[inline(always)]
fn state_tests<T: Real>(x: &State<T>, r: &RefSample, b: &Bounds) -> [T::Mask; 5] {
    let mut sum = T::zero();
    for v in x.eta.iter().chain(&x.nu) {
        sum += *v;
    }
    let pitch = x.eta[4].abs().lt(T::splat(std::f64::consts::FRAC_PI_2));
    let position = position_error(x, r).le(T::splat(b.max_position_error_m));
    let (mut speed, mut rate) = (T::Mask::default(), T::Mask::default());
    speed = !speed;
    rate = !rate;
    for i in 0..3 {
        speed = speed & x.nu[i].abs().le(T::splat(b.max_speed_m_s));
        rate = rate & x.nu[3 + i].abs().le(T::splat(b.max_rate_rad_s));
    }
    [sum.is_finite(), pitch, position, speed, rate]
}

/// Per lane, whether `x` is an acceptable state: the one check of every
/// run and every lane ([`explain`] says why a lane fails it).
#[inline(always)]
pub(crate) fn state_ok<T: Real>(x: &State<T>, r: &RefSample, b: &Bounds) -> T::Mask {
    let [finite, pitch, position, speed, rate] = state_tests(x, r, b);
    finite & pitch & position & speed & rate
}

/// Why `x` fails [`state_ok`], in words (`None` if it passes): the first
/// failing test, from the same functions, with the values that failed it.
pub(crate) fn explain(x: &State, r: &RefSample, b: &Bounds) -> Option<String> {
    let [finite, pitch, position, speed, rate] = state_tests(x, r, b);
    if !finite {
        let (name, v) = x.first_non_finite().unwrap_or(("state", f64::NAN));
        return Some(format!("state component `{name}` is not finite ({v})"));
    }
    if !pitch {
        return Some(format!(
            "pitch {:.6} rad passed ±90° between two steps: gimbal lock, the Euler-angle kinematics are singular there",
            x.eta[4]
        ));
    }
    if !position {
        return Some(format!(
            "position error {:.4e} m exceeds bounds.max_position_error_m",
            position_error(x, r)
        ));
    }
    for i in 0..3 {
        if !speed && x.nu[i].abs() > b.max_speed_m_s {
            return Some(format!(
                "body speed {} = {:.4e} m/s exceeds bounds.max_speed_m_s",
                State::NAMES[6 + i],
                x.nu[i]
            ));
        }
        if !rate && x.nu[3 + i].abs() > b.max_rate_rad_s {
            return Some(format!(
                "body rate {} = {:.4e} rad/s exceeds bounds.max_rate_rad_s",
                State::NAMES[9 + i],
                x.nu[3 + i]
            ));
        }
    }
    None
}

/// Why the kinematics refuse lane `l` of `x` (their error message).
fn kinematics_error<T: Real>(x: &State<T>, l: usize) -> String {
    match Kinematics::new(&x.lane(l).eta) {
        Err(e) => e.to_string(),
        Ok(_) => "the kinematics were refused".into(),
    }
}

#[inline(always)]
fn rk4_combine<T: Real>(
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

/// `e = eta - eta_d`.
#[inline(always)]
pub(crate) fn error(x: &State, r: &RefSample) -> Vec6 {
    airship_model::array_from_fn(|i| x.eta[i] - r.eta_d[i])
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
        outcome: Outcome::Diverged { t_s: t, why },
        metrics: acc.finish_diverged(t_last),
        steps,
        final_state: x,
        actuators: None,
    }
}

/// Lane `l` of a law's output.
#[inline(always)]
fn lane_output<T: Real>(out: &ControlOutput<T>, l: usize) -> ControlOutput {
    ControlOutput {
        u: out.u.map(|v| v.lane(l)),
        s: out.s.map(|v| v.lane(l)),
        guard_active: out.guard_active.lane(l),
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
    fn new(n: usize, cfg: &MetricsConfig, actuated: bool) -> Self {
        Lanes {
            accs: (0..n).map(|_| Some(MetricsAcc::new(cfg, 0.0))).collect(),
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

/// Flies the closed loop from `x0` over the horizon of `sim` with RK4 at
/// `dt_s` (the law at every stage, or held for `control_dt_s` with
/// [`IntegratorConfig::ZohRk4`]): one run for `T = f64`, `T::LANES`
/// samples in lock-step otherwise, lane `l` on lane `l` of `plant` and
/// `dist`, seen by `observers[l]`. The law and the actuators are reset
/// first. Returns one
/// summary per lane; `None` for [`IntegratorConfig::DormandPrince`], whose
/// step sizes are a run's own (see [`simulate`](crate::simulate)).
///
/// A lane whose kinematics fail, whose law returns a non-finite `u`, or
/// whose state fails [`state_ok`] retires with its outcome and the metrics
/// of its accepted steps; the others fly on. A retired lane is parked at
/// `x0` so that NaN arithmetic cannot slow the others down.
///
/// The law's wrench goes through `act` ([`Ideal`] for the paper's
/// unlimited actuators), whose state is integrated with the plant's.
///
/// With `sensors` (one per lane; empty: the paper's perfect state), the
/// law sees lane `l`'s measurements ([`Sensing::seen`]), taken of the
/// state at the start of every step they are due, and is held between
/// its updates as a sampled law is. The observers, the metrics and the
/// state checks see the true state.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn fly<T, P, C, A, R, D, O>(
    plant: &P,
    law: &mut C,
    act: &mut A,
    sensors: &mut [Sensing],
    reference: &R,
    dist: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observers: &mut [O],
) -> Option<Vec<RunSummary>>
where
    T: Real,
    P: Plant<T> + ?Sized,
    C: Controller<T> + ?Sized,
    A: Actuator<T>,
    R: Reference + ?Sized,
    D: LaneDisturbance<T> + ?Sized,
    O: Observer,
{
    let hold_every = match sim.integrator {
        IntegratorConfig::Rk4 => 1,
        IntegratorConfig::ZohRk4 { control_dt_s } => {
            (control_dt_s / sim.dt_s).round().max(1.0) as u64
        }
        IntegratorConfig::DormandPrince { .. } => return None,
    };
    let n = T::LANES;
    assert!(n <= MAX_LANES, "at most {MAX_LANES} lanes");
    assert_eq!(observers.len(), n, "one observer per lane");
    let sensed = !sensors.is_empty();
    assert!(
        !sensed || sensors.len() == n,
        "one set of sensors per lane, or none"
    );
    assert!(
        sensors
            .windows(2)
            .all(|w| w[0].model().period_steps() == w[1].model().period_steps()),
        "the lanes' sensors sample at one rate"
    );
    law.reset();
    act.reset();
    for s in sensors.iter_mut() {
        s.reset();
    }
    let dt = sim.dt_s;
    let mut r = reference.sample(0.0);
    // Sensors built for another step would sample at another rate; then
    // the initial state's checks.
    let wrong_rate = sensors
        .first()
        .map(Sensing::model)
        .filter(|m| (m.period_steps() as f64 * dt - m.period_s()).abs() > 1e-9 * m.period_s())
        .map(|m| {
            format!(
                "the sensors were built for {} steps of {} s, not dt_s = {dt} s",
                m.period_steps(),
                m.period_s() / m.period_steps() as f64
            )
        });
    // Wind needs a plant that models moving air ([`Plant::models_air`]);
    // a plant that does not is refused rather than flown in still air.
    let windy = plant.models_air();
    let air_at = |t_s: f64| if windy { dist.air(t_s) } else { None };
    let no_air = (!windy && dist.air(0.0).is_some()).then(|| {
        "the disturbances move air (a wind) and the plant does not model moving air (Plant::models_air)"
            .to_string()
    });
    if let Some(why) = wrong_rate
        .or(no_air)
        .or_else(|| explain(&x0, &r, &sim.bounds))
    {
        let acc = || MetricsAcc::new(metrics, 0.0);
        return Some(
            (0..n)
                .map(|_| diverged(0.0, why.clone(), acc(), 0, x0, &r, 0.0))
                .collect(),
        );
    }
    // The law at every stage with Rk4 only: a hold of one step (`ZohRk4`
    // with `control_dt_s = dt_s`) holds the step's first output over its
    // four stages, as a sampled controller does, and a sampled law
    // (a PID) is always held so (scenarios refuse it without a hold).
    // Measurements are samples too: a law that reads them is held.
    let continuous =
        matches!(sim.integrator, IntegratorConfig::Rk4) && !law.is_sampled() && !sensed;
    let mut lanes = Lanes::new(n, metrics, act.channels().is_some());
    let mut ctl = ControlAcc::<T>::new();
    let mut x = State::<T>::splat(&x0);
    // The actuators' state: settled on the first command (step 0's stage 1).
    let mut a: Option<A::Lag> = None;
    let mut d_now = dist.time_parts(0.0);
    let mut air_now = air_at(0.0);
    let mut held: Option<Stage<T, A>> = None;
    for k in 0..sim.n_steps {
        let t = k as f64 * dt;
        let t_mid = (k as f64 + 0.5) * dt;
        let t_next = (k + 1) as f64 * dt;
        let d_mid = dist.time_parts(t_mid);
        let d_next = dist.time_parts(t_next);
        let air_mid = air_at(t_mid);
        let air_next = air_at(t_next);
        let fresh = continuous || k % hold_every == 0;
        let seen = sense(sensors, k, &x, fresh);
        let rm = reference.sample(t_mid);
        let r_next = reference.sample(t_next);
        // The four RK4 stages in one loop, so that the stage (the law, the
        // actuators, the plant: the bulk of the code) is compiled once per
        // loop rather than four times: LLVM's time grows faster than the
        // function, and four inlined stages made a batch's build take
        // minutes per loop. The same operations in the same order.
        let times = [t, t_mid, t_mid, t_next];
        let refs = [&r, &rm, &rm, &r_next];
        let parts = [
            d_now.as_ref(),
            d_mid.as_ref(),
            d_mid.as_ref(),
            d_next.as_ref(),
        ];
        let airs = [
            air_now.as_ref(),
            air_mid.as_ref(),
            air_mid.as_ref(),
            air_next.as_ref(),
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
            let hold = match i {
                0 if fresh => None,
                0 => held.as_ref(),
                _ if continuous => None,
                _ => held.as_ref(),
            };
            st[i] = Some(eval(
                plant,
                law,
                act,
                dist,
                times[i],
                &xs[i],
                refs[i],
                hold,
                lag_i.as_ref(),
                parts[i],
                airs[i],
                if i == 0 { seen.as_ref() } else { None },
            ));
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
                lanes.retire(l, &ctl, act, t, |acc| {
                    diverged(t, why, acc, k, x.lane(l), &r, t)
                });
            }
            if lanes.live == 0 {
                break;
            }
        }
        let log = sim.log_every > 0 && k % sim.log_every == 0;
        // The actuators at the step start, held for the step.
        let y = act
            .channels()
            .map(|ch| channel_outputs(act, ch, &s1.cmd, &a0));
        for (l, obs) in observers.iter_mut().enumerate() {
            if lanes.is_live(l) {
                if let (Some(ch), Some(y)) = (act.channels(), y.as_ref()) {
                    let yl: [f64; actuators::MAX_CHANNELS] = y.map(|v| v.lane(l));
                    obs.actuated(&s1.tau_a.map(|v| v.lane(l)), &yl[..ch.len()]);
                }
                let tau: Vec6 = s1.tau.map(|v| v.lane(l));
                obs.sample(t, &x.lane(l), &r, &lane_output(&s1.out, l), &tau, log);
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
                lanes.retire(l, &ctl, act, t, |acc| {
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
                lanes.retire(l, &ctl, act, t, |acc| {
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
        if let (Some(ch), Some(y)) = (act.channels(), y) {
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
        let hold = if fresh { None } else { held.as_ref() };
        let seen = sense(sensors, sim.n_steps, &x, fresh);
        let last = eval_out_of_line(
            plant,
            law,
            act,
            dist,
            t_end,
            &x,
            &r,
            hold,
            a.as_ref(),
            d_now.as_ref(),
            air_now.as_ref(),
            seen.as_ref(),
        );
        for l in 0..n {
            let Some(mut acc) = lanes.accs[l].take() else {
                continue;
            };
            let xl = x.lane(l);
            // The final state counts for convergence (no integral weight).
            acc.error(t_end, &error(&xl, &r), 0.0);
            if last.ok.lane(l) {
                if let Some(ch) = act.channels() {
                    let y = channel_outputs(act, ch, &last.cmd, &last.lag);
                    let yl: [f64; actuators::MAX_CHANNELS] = y.map(|v| v.lane(l));
                    observers[l].actuated(&last.tau_a.map(|v| v.lane(l)), &yl[..ch.len()]);
                }
                let tau: Vec6 = last.tau.map(|v| v.lane(l));
                let out = lane_output(&last.out, l);
                observers[l].sample(t_end, &xl, &r, &out, &tau, sim.log_every > 0);
            }
            acc.ctl = ctl.lane(l);
            let actuators = lanes.act_report(l, act, t_end);
            lanes.done[l] = Some(RunSummary {
                outcome: Outcome::Completed,
                metrics: acc.finish(t_end),
                steps: sim.n_steps,
                final_state: xl,
                actuators,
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

/// Dormand-Prince 5(4) with FSAL, elementary step-size control, and steps
/// clipped to land on log times and the horizon: one run, its own steps,
/// with [`eval`] at every stage and [`state_ok`] at every step's end.
#[allow(clippy::too_many_arguments)]
pub(crate) fn dormand_prince<P, C, R, D, O>(
    plant: &P,
    law: &mut C,
    reference: &R,
    dist: &D,
    x0: State,
    sim: &SimSettings,
    mcfg: &MetricsConfig,
    observer: &mut O,
    [rtol, atol, max_dt, min_dt]: [f64; 4],
) -> RunSummary
where
    P: Plant + ?Sized,
    C: Controller + ?Sized,
    R: Reference + ?Sized,
    D: LaneDisturbance<f64> + ?Sized,
    O: Observer,
{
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
    law.reset();
    let t_end = sim.t_end_s();
    let log_dt = sim.log_every as f64 * sim.dt_s;
    let mut acc = MetricsAcc::new(mcfg, 0.0);
    // Trial steps are rejected and retried back in time: a discrete
    // update cannot be called so (scenarios refuse it before a run).
    if law.is_sampled() {
        let why =
            "a sampled law (a PID) needs a fixed step with a hold (ZohRk4), not DormandPrince";
        return diverged(0.0, why.into(), acc, 0, x0, &reference.sample(0.0), 0.0);
    }
    let mut x = x0;
    let mut t = 0.0;
    let mut h = sim.dt_s.min(max_dt);
    let mut steps = 0u64;
    // Index of the next log time to emit (log times are `i * log_dt`).
    let mut log_idx = 0u64;
    let mut r = reference.sample(0.0);
    if let Some(why) = explain(&x, &r, &sim.bounds) {
        return diverged(0.0, why, acc, 0, x, &r, 0.0);
    }
    let windy = plant.models_air();
    if !windy && dist.air(0.0).is_some() {
        let why = "the disturbances move air (a wind) and the plant does not model moving air (Plant::models_air)";
        return diverged(0.0, why.into(), acc, 0, x, &r, 0.0);
    }
    let air_at = |t_s: f64| if windy { dist.air(t_s) } else { None };
    // First-same-as-last: k1 of a step is the last stage of the previous one.
    let air0 = air_at(t);
    let mut k1 = eval(
        plant,
        law,
        &mut Ideal,
        dist,
        t,
        &x,
        &r,
        None,
        None,
        None,
        air0.as_ref(),
        None,
    );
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
            let ts = t + C[s] * h_try;
            let air = air_at(ts);
            let st = eval(
                plant,
                law,
                &mut Ideal,
                dist,
                ts,
                &xs,
                &reference.sample(ts),
                None,
                None,
                None,
                air.as_ref(),
                None,
            );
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
            observer.sample(t, &x, &r, &k1.out, &k1.tau, on_log);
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
    observer.sample(t_end, &x, &r, &k1.out, &k1.tau, log_dt > 0.0);
    RunSummary {
        outcome: Outcome::Completed,
        metrics: acc.finish(t_end),
        steps,
        final_state: x,
        actuators: None,
    }
}

/// Runs one closed loop from `x0` over the horizon of `sim`: the plant may
/// be any [`Plant`] (the [`Airship`](airship_model::Airship) of a scenario, a
/// user's own vehicle model), the law any [`Controller`].
///
/// Generic over every part, so the hot path is monomorphised. The law is
/// reset first. Returns the outcome and the metrics; `observer` sees every
/// step, and the final state of a completed run. The actuators are the
/// paper's ([`Ideal`]); [`simulate_actuated`] puts others between the law
/// and the plant.
#[allow(clippy::too_many_arguments)]
pub fn simulate<P, C, R, D, O>(
    plant: &P,
    law: &mut C,
    reference: &R,
    disturbance: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observer: &mut O,
) -> RunSummary
where
    P: Plant + ?Sized,
    C: Controller + ?Sized,
    R: Reference + ?Sized,
    D: Disturbance + ?Sized,
    O: Observer,
{
    simulate_actuated(
        plant,
        law,
        &mut Ideal,
        reference,
        disturbance,
        x0,
        sim,
        metrics,
        observer,
    )
}

/// [`simulate`] with the actuators `act` between the law and the plant
/// (a fixed-step integrator integrates their state; Dormand-Prince flies
/// ideal actuators only, which [`Scenario::prepare`](crate::Scenario::prepare)
/// enforces).
#[allow(clippy::too_many_arguments)]
pub fn simulate_actuated<P, C, A, R, D, O>(
    plant: &P,
    law: &mut C,
    act: &mut A,
    reference: &R,
    disturbance: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observer: &mut O,
) -> RunSummary
where
    P: Plant + ?Sized,
    C: Controller + ?Sized,
    A: Actuator<f64>,
    R: Reference + ?Sized,
    D: Disturbance + ?Sized,
    O: Observer,
{
    simulate_sensed(
        plant,
        law,
        act,
        None,
        reference,
        disturbance,
        x0,
        sim,
        metrics,
        observer,
    )
}

/// [`simulate_actuated`] with the law reading `sensors` (`None`: the true
/// state). Sensors are samples: the law is held between its updates
/// whatever the integrator says, and Dormand-Prince, whose trial steps go
/// back in time, does not fly them (an outcome, as for a sampled law;
/// scenarios refuse both before a run).
#[allow(clippy::too_many_arguments)]
pub fn simulate_sensed<P, C, A, R, D, O>(
    plant: &P,
    law: &mut C,
    act: &mut A,
    sensors: Option<&mut Sensing>,
    reference: &R,
    disturbance: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observer: &mut O,
) -> RunSummary
where
    P: Plant + ?Sized,
    C: Controller + ?Sized,
    A: Actuator<f64>,
    R: Reference + ?Sized,
    D: Disturbance + ?Sized,
    O: Observer,
{
    let dist = Same(disturbance);
    match sim.integrator {
        IntegratorConfig::DormandPrince { .. } if sensors.is_some() => {
            let why = "sensors are sampled: they need a fixed step with a hold (ZohRk4), not DormandPrince";
            let acc = MetricsAcc::new(metrics, 0.0);
            diverged(0.0, why.into(), acc, 0, x0, &reference.sample(0.0), 0.0)
        }
        IntegratorConfig::DormandPrince {
            rtol,
            atol,
            max_dt_s,
            min_dt_s,
        } => dormand_prince(
            plant,
            law,
            reference,
            &dist,
            x0,
            sim,
            metrics,
            observer,
            [rtol, atol, max_dt_s, min_dt_s],
        ),
        _ => {
            let sensors = match sensors {
                Some(s) => std::slice::from_mut(s),
                None => &mut [],
            };
            let runs = fly::<f64, _, _, _, _, _, _>(
                plant,
                law,
                act,
                sensors,
                reference,
                &dist,
                x0,
                sim,
                metrics,
                std::slice::from_mut(observer),
            );
            runs.and_then(|mut v| v.pop())
                .expect("a fixed-step run gives one summary")
        }
    }
}

/// [`simulate`] with a law a scenario built, dispatched once here rather
/// than at every stage: each arm instantiates the loop with the concrete
/// law, which the compiler then inlines into it.
#[allow(clippy::too_many_arguments)]
pub fn simulate_any<P, R, D, O>(
    plant: &P,
    law: &mut AnyController,
    reference: &R,
    disturbance: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observer: &mut O,
) -> RunSummary
where
    P: Plant + ?Sized,
    R: Reference + ?Sized,
    D: Disturbance + ?Sized,
    O: Observer,
{
    simulate_any_actuated(
        plant,
        law,
        None,
        reference,
        disturbance,
        x0,
        sim,
        metrics,
        observer,
    )
}

/// [`simulate_any`] with a scenario's built actuators (`None`: ideal).
#[allow(clippy::too_many_arguments)]
pub fn simulate_any_actuated<P, R, D, O>(
    plant: &P,
    law: &mut AnyController,
    actuators: Option<&Channels>,
    reference: &R,
    disturbance: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observer: &mut O,
) -> RunSummary
where
    P: Plant + ?Sized,
    R: Reference + ?Sized,
    D: Disturbance + ?Sized,
    O: Observer,
{
    simulate_any_sensed(
        plant,
        law,
        actuators,
        None,
        reference,
        disturbance,
        x0,
        sim,
        metrics,
        observer,
    )
}

/// [`simulate_any_actuated`] with the law reading sensors of the model
/// `sensors` (`None`: the true state; see [`simulate_sensed`]).
#[allow(clippy::too_many_arguments)]
pub fn simulate_any_sensed<P, R, D, O>(
    plant: &P,
    law: &mut AnyController,
    actuators: Option<&Channels>,
    sensors: Option<&SensorModel>,
    reference: &R,
    disturbance: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observer: &mut O,
) -> RunSummary
where
    P: Plant + ?Sized,
    R: Reference + ?Sized,
    D: Disturbance + ?Sized,
    O: Observer,
{
    let mut sensing = sensors.map(SensorModel::start);
    let sn = sensing.as_mut();
    match actuators {
        None => any_law(
            plant,
            law,
            &mut Ideal,
            sn,
            reference,
            disturbance,
            x0,
            sim,
            metrics,
            observer,
        ),
        Some(ch) => {
            let mut ch = ch.clone();
            any_law(
                plant,
                law,
                &mut ch,
                sn,
                reference,
                disturbance,
                x0,
                sim,
                metrics,
                observer,
            )
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn any_law<P, A, R, D, O>(
    plant: &P,
    law: &mut AnyController,
    act: &mut A,
    sn: Option<&mut Sensing>,
    reference: &R,
    disturbance: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observer: &mut O,
) -> RunSummary
where
    P: Plant + ?Sized,
    A: Actuator<f64>,
    R: Reference + ?Sized,
    D: Disturbance + ?Sized,
    O: Observer,
{
    let (x, s, m, o, d) = (x0, sim, metrics, observer, disturbance);
    match law {
        AnyController::Ntsmc(l) => simulate_sensed(plant, l, act, sn, reference, d, x, s, m, o),
        AnyController::TsNtsmc(l) => simulate_sensed(plant, l, act, sn, reference, d, x, s, m, o),
        AnyController::LinearSmc(l) => simulate_sensed(plant, l, act, sn, reference, d, x, s, m, o),
        AnyController::Pid(l) => simulate_sensed(plant, l, act, sn, reference, d, x, s, m, o),
        other => simulate_sensed(plant, other, act, sn, reference, d, x, s, m, o),
    }
}
