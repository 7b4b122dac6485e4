//! Which specified times `t_s` the airship's actuators can fly, a priori
//! (SPEC 9.2), without simulating.
//!
//! On the nominal plant with `s(0) = 0` the TS-NTSMC keeps `e = zeta(t)`:
//! the airship flies the plan `eta_p = eta_d + zeta`, known in closed form
//! for any `t_s`. The wrench that flies it is the inverse dynamics along
//! it, `tau_p = Y(eta_p, V_p, V_dot_p) theta` (the regressor form), so its
//! range over the dispersion box is exact per instant
//! ([`airship_model::Regressor::range`]). The switching term adds at most
//! `gamma ||J e_i||` on body axis `i` (the margin). A `t_s` is feasible
//! when, at every sampled instant of the whole horizon (after `t_s`
//! included: tracking `eta_d` itself costs wrench), the box of wrenches
//! `tau_p ± margin` (nominal) or `range ± margin` (worst case) lies inside
//! what the actuators can hold ([`actuators::Reach`]; a utilisation of at
//! most 1).
//!
//! After `t_s` the plan is the reference whatever `t_s`, so the reference's
//! own needs are computed once and every `t_s` only samples `[0, t_s]`.

use actuators::{AXES, Reach};
use airship_model::linalg::split;
use airship_model::{
    AeroLoads, Interval, Kinematics, Regressor, State, THETA_LEN, Vec6, theta, theta_box,
};
use controllers::{Controller, ControllerConfig, RefSample, Reference, TsNtsmcParams};
use serde::Serialize;
use sliding_manifolds::ZetaSample;

use sim_runner::{FieldPath, Prepared, Scenario, ScenarioError, ValueText};

/// What to sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct FeasibilityOptions {
    /// The specified times to check, s (each `> 0`).
    pub t_s: Vec<f64>,
    /// Sampling step of the plan, s (`> 0`). The plan is smooth (a quintic
    /// on the reference), so 0.01 s resolves its peaks to well under 0.1 %.
    pub step_s: f64,
    /// The TS-NTSMC whose gains are used (its label); `None`: the
    /// scenario's first TS-NTSMC.
    pub controller: Option<String>,
}

impl FeasibilityOptions {
    /// `count` values of `t_s` evenly from `from_s` to `to_s`.
    pub fn grid(from_s: f64, to_s: f64, count: usize) -> Vec<f64> {
        match count {
            0 => Vec::new(),
            1 => vec![from_s],
            n => (0..n)
                .map(|i| from_s + (to_s - from_s) * i as f64 / (n - 1) as f64)
                .collect(),
        }
    }
}

/// Where a need binds: an axis at an instant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Binding {
    /// The body axis (`X Y Z K M N`) the binding facet leans on.
    pub axis: &'static str,
    /// Time since the start, s.
    pub time_s: f64,
    /// The utilisation there (above 1: out of reach).
    pub utilisation: f64,
}

/// One specified time, checked.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TsCheck {
    /// The specified time, s.
    pub t_s: f64,
    /// Per body axis, the largest `|tau_p|` of the nominal airship along
    /// the plan, N or N·m.
    pub peak_nominal: Vec6,
    /// Per body axis, the largest `|tau_p|` over the dispersion box.
    pub peak_worst: Vec6,
    /// Per body axis, the instant of `peak_worst`, s.
    pub peak_worst_time_s: Vec6,
    /// Per body axis, the largest switching margin `gamma ||J e_i||`.
    pub margin: Vec6,
    /// The largest utilisation of the actuators, nominal airship plus
    /// margin (`None` with ideal actuators).
    pub utilisation_nominal: Option<f64>,
    /// The same over the dispersion box.
    pub utilisation_worst: Option<f64>,
    /// Within reach for the nominal airship.
    pub feasible_nominal: bool,
    /// Within reach for every airship of the box.
    pub feasible_worst: bool,
    /// Where the worst case binds most.
    pub binding: Option<Binding>,
}

/// The first instant's need, the same for every `t_s` (`zeta(0) = e(0)`:
/// the plan starts from the initial state).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InitialNeed {
    /// The nominal wrench at t = 0, N and N·m.
    pub wrench_nominal: Vec6,
    /// Per axis, the largest `|tau|` at t = 0 over the box.
    pub wrench_worst: Vec6,
    /// The utilisation at t = 0, worst case with margin.
    pub utilisation_worst: Option<f64>,
    /// Whether the initial state itself is out of the actuators' reach
    /// (then no `t_s` can be flown).
    pub out_of_reach: bool,
}

/// The answer: `feasibility.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Feasibility {
    /// The scenario's name.
    pub scenario: String,
    /// The TS-NTSMC whose gains were used.
    pub controller: String,
    /// The actuators: `ideal`, `wrench_box` or `thrusters`.
    pub actuators: &'static str,
    /// The axes the actuators act on.
    pub axes: Vec<&'static str>,
    /// A wrench box's limits per axis (`None` for ideal actuators and
    /// thrusters, whose reach is not a box).
    pub limits: Option<Vec6>,
    /// The relative half-width of each dispersed parameter, by its
    /// scenario name (`["m_kg", 0.15]`).
    pub dispersion: Vec<(airship_model::ParamId, f64)>,
    /// The plan's sampling step and horizon, s.
    pub step_s: f64,
    /// Horizon, s.
    pub horizon_s: f64,
    /// The switching gain the margin comes from.
    pub gamma: f64,
    /// At t = 0.
    pub initial: InitialNeed,
    /// Tracking the reference itself (the plan after `t_s`), from the
    /// largest `t_s` to the horizon: its worst utilisation and where.
    pub reference_binding: Option<Binding>,
    /// One entry per `t_s`, in the order given.
    pub cases: Vec<TsCheck>,
    /// The smallest feasible `t_s` of the grid, nominal airship.
    pub smallest_feasible_nominal_s: Option<f64>,
    /// The smallest feasible `t_s` of the grid, every airship of the box.
    pub smallest_feasible_worst_s: Option<f64>,
    /// The runs of consecutive grid values feasible for the nominal
    /// airship, `[first, last]` in s: feasibility need not be monotone in
    /// `t_s` (a long `t_s` stretches the quintic's excursion from an
    /// initial velocity error, and the plan strays further).
    pub windows_nominal_s: Vec<[f64; 2]>,
    /// The same for every airship of the box.
    pub windows_worst_s: Vec<[f64; 2]>,
    /// The directions of (weighted) wrench the actuators cannot produce
    /// at all, as unit vectors over the six axes (empty for a box, or for
    /// thrusters that span every weighted axis).
    pub unreachable_directions: Vec<Vec6>,
    /// A sentence for people.
    pub verdict: String,
}

/// What one instant of a plan needs.
#[derive(Clone, Copy, Debug)]
struct Instant {
    nominal: Vec6,
    range: [Interval; 6],
    margin: Vec6,
    /// (nominal, worst) utilisation and the worst's axis.
    use_nominal: f64,
    use_worst: f64,
    axis: usize,
}

struct Planner<'a> {
    g0: f64,
    theta: [f64; THETA_LEN],
    theta_box: [Interval; THETA_LEN],
    /// The aerodynamic loads, if the airship has them (not dispersed: a
    /// point added to the range).
    aero: Option<AeroLoads>,
    gamma: f64,
    reach: Option<&'a Reach>,
}

impl Planner<'_> {
    /// The need at the plan point `eta_d + zeta` (`None`: the plan passes
    /// the pitch singularity).
    fn at(&self, r: &RefSample, z: &ZetaSample) -> Option<Instant> {
        let eta: Vec6 = std::array::from_fn(|i| r.eta_d[i] + z.zeta[i]);
        let eta_dot: Vec6 = std::array::from_fn(|i| r.eta_d_dot[i] + z.zeta_dot[i]);
        let eta_ddot: Vec6 = std::array::from_fn(|i| r.eta_d_ddot[i] + z.zeta_ddot[i]);
        let kin = Kinematics::new(&eta).ok()?;
        let nu = kin.body_velocity(&eta_dot);
        let jdot_nu = kin.jdot_nu(&nu);
        let nu_dot = kin.body_velocity(&std::array::from_fn(|i| eta_ddot[i] - jdot_nu[i]));
        let y = Regressor::new(self.g0, &kin, &nu, &nu_dot);
        let mut nominal = y.apply(&self.theta);
        let mut range = y.range(&self.theta_box);
        if let Some(loads) = &self.aero {
            let (v, w) = split(&nu);
            for (col, c) in Regressor::aero(loads, v, w)
                .iter()
                .zip(loads.coefficients())
            {
                for i in 0..6 {
                    nominal[i] += col[i] * c;
                    range[i].lo += col[i] * c;
                    range[i].hi += col[i] * c;
                }
            }
        }
        // |(J^T u)_i| <= ||J e_i|| ||u||, ||u|| <= gamma: R's columns are
        // unit, T's are not.
        let t = kin.t;
        let margin: Vec6 = std::array::from_fn(|i| {
            if i < 3 {
                self.gamma
            } else {
                let c = i - 3;
                self.gamma * (0..3).map(|k| t.0[k][c] * t.0[k][c]).sum::<f64>().sqrt()
            }
        });
        let (mut use_nominal, mut use_worst, mut axis) = (0.0, 0.0, 0);
        if let Some(reach) = self.reach {
            let n = reach.need(&nominal, &margin);
            use_nominal = n.utilisation;
            let mid: Vec6 = std::array::from_fn(|i| 0.5 * (range[i].lo + range[i].hi));
            let half: Vec6 = std::array::from_fn(|i| 0.5 * (range[i].hi - range[i].lo) + margin[i]);
            let w = reach.need(&mid, &half);
            use_worst = w.utilisation;
            axis = w.axis;
        }
        Some(Instant {
            nominal,
            range,
            margin,
            use_nominal,
            use_worst,
            axis,
        })
    }
}

/// Running maxima over a stretch of a plan.
#[derive(Clone, Copy, Debug)]
struct Peaks {
    nominal: Vec6,
    worst: Vec6,
    worst_t: Vec6,
    margin: Vec6,
    use_nominal: f64,
    use_worst: f64,
    binding: Option<(usize, f64, f64)>,
    singular_at: Option<f64>,
}

impl Peaks {
    fn new() -> Self {
        Peaks {
            nominal: [0.0; 6],
            worst: [0.0; 6],
            worst_t: [0.0; 6],
            margin: [0.0; 6],
            use_nominal: 0.0,
            use_worst: 0.0,
            binding: None,
            singular_at: None,
        }
    }

    fn add(&mut self, t: f64, p: Option<Instant>) {
        let Some(p) = p else {
            self.singular_at.get_or_insert(t);
            return;
        };
        for i in 0..6 {
            self.nominal[i] = self.nominal[i].max(p.nominal[i].abs());
            let w = p.range[i].max_abs();
            if w > self.worst[i] {
                self.worst[i] = w;
                self.worst_t[i] = t;
            }
            self.margin[i] = self.margin[i].max(p.margin[i]);
        }
        self.use_nominal = self.use_nominal.max(p.use_nominal);
        self.use_worst = self.use_worst.max(p.use_worst);
        if self.binding.is_none_or(|(_, _, u)| p.use_worst > u) {
            self.binding = Some((p.axis, t, p.use_worst));
        }
    }

    fn merge(&mut self, o: &Peaks) {
        for i in 0..6 {
            self.nominal[i] = self.nominal[i].max(o.nominal[i]);
            if o.worst[i] > self.worst[i] {
                self.worst[i] = o.worst[i];
                self.worst_t[i] = o.worst_t[i];
            }
            self.margin[i] = self.margin[i].max(o.margin[i]);
        }
        self.use_nominal = self.use_nominal.max(o.use_nominal);
        self.use_worst = self.use_worst.max(o.use_worst);
        if let Some(b) = o.binding
            && self.binding.is_none_or(|(_, _, u)| b.2 > u)
        {
            self.binding = Some(b);
        }
        if self.singular_at.is_none() {
            self.singular_at = o.singular_at;
        }
    }
}

fn bad(field: &str, value: impl ValueText, reason: &str) -> crate::FeasibilityError {
    ScenarioError::invalid(FieldPath::root().key(field), value, reason).into()
}

/// Checks `opts.t_s` for the scenario's TS-NTSMC (SPEC 9.2).
pub fn feasibility(
    scenario: &Scenario,
    prepared: &Prepared,
    opts: &FeasibilityOptions,
) -> Result<Feasibility, crate::FeasibilityError> {
    if opts.t_s.is_empty() {
        return Err(bad("t_s", "[]", "give at least one t_s"));
    }
    for &t in &opts.t_s {
        if !(t.is_finite() && t > 0.0) {
            return Err(bad("t_s", t, "every t_s must be finite and > 0"));
        }
    }
    if !(opts.step_s.is_finite() && opts.step_s > 0.0) {
        return Err(bad("step_s", opts.step_s, "must be finite and > 0"));
    }
    let ts_laws: Vec<(&str, &TsNtsmcParams)> = scenario
        .controllers
        .iter()
        .filter_map(|c| match &c.law {
            ControllerConfig::TsNtsmc(p) => Some((c.label.as_str(), p)),
            _ => None,
        })
        .collect();
    let (label, base) = match &opts.controller {
        None => *ts_laws.first().ok_or_else(|| {
            bad(
                "controllers",
                "none",
                "the scenario has no TsNtsmc controller",
            )
        })?,
        Some(l) => *ts_laws.iter().find(|(x, _)| x == l).ok_or_else(|| {
            bad(
                "controller",
                l.as_str(),
                "no TsNtsmc controller has this label",
            )
        })?,
    };
    let horizon_s = prepared.sim.t_end_s();
    let n_steps = (horizon_s / opts.step_s).round().max(1.0) as u64;
    let step = horizon_s / n_steps as f64;
    let nominal = prepared.nominal;
    let params = *nominal.params();
    let rel = scenario.dispersion.distribution.max_abs();
    let dispersed = &scenario.dispersion.params;
    let reach = prepared.actuators.as_ref().map(|c| c.reach());
    let planner = Planner {
        g0: params.g0_m_s2,
        theta: theta(&params),
        theta_box: theta_box(
            &params,
            |id| if dispersed.contains(&id) { rel } else { 0.0 },
        ),
        aero: params.aero,
        gamma: base.gamma,
        reach: reach.as_ref(),
    };
    let x0: State = prepared.initial;
    let reference = &prepared.reference;
    // The plan for one t_s: the law's own quintic, frozen as a run would.
    let zeta_of = |t_s: f64| -> Result<_, crate::FeasibilityError> {
        let mut law = TsNtsmcParams { t_s, ..*base }
            .build(nominal)
            .map_err(|e| bad("t_s", t_s, &e.to_string()))?;
        let kin = Kinematics::new(&x0.eta).map_err(|e| bad("initial", "eta", &e.to_string()))?;
        law.control(0.0, &x0, &kin, &reference.sample(0.0));
        Ok(law)
    };
    let t_max = opts.t_s.iter().copied().fold(0.0, f64::max).min(horizon_s);
    let k_max = ((t_max / step).ceil() as u64).min(n_steps);
    // The reference alone from t_max on, and per step before it (suffix
    // maxima), so each t_s samples only [0, t_s].
    // suffix[k]: the reference alone over steps k..=n_steps, for k up to
    // k_max + 1 (every t_s <= t_max resumes at some k_s + 1 <= k_max + 1).
    let mut acc = Peaks::new();
    for k in k_max + 1..=n_steps {
        let t = k as f64 * step;
        acc.add(t, planner.at(&reference.sample(t), &ZetaSample::ZERO));
    }
    let mut suffix: Vec<Peaks> = vec![acc; k_max as usize + 2];
    for k in (0..=k_max).rev() {
        let t = k as f64 * step;
        acc.add(t, planner.at(&reference.sample(t), &ZetaSample::ZERO));
        suffix[k as usize] = acc;
    }
    let reference_binding = suffix[k_max as usize]
        .binding
        .map(|(axis, time_s, utilisation)| Binding {
            axis: AXES[axis],
            time_s,
            utilisation,
        });
    let limited = reach.is_some();
    let mut cases = Vec::with_capacity(opts.t_s.len());
    for &t_s in &opts.t_s {
        let law = zeta_of(t_s)?;
        let k_s = ((t_s / step).floor() as u64).min(n_steps);
        let mut p = Peaks::new();
        for k in 0..=k_s {
            let t = k as f64 * step;
            p.add(t, planner.at(&reference.sample(t), &law.zeta_at(t)));
        }
        // t_s itself (zeta = 0 there), then the reference.
        p.add(t_s, planner.at(&reference.sample(t_s), &law.zeta_at(t_s)));
        // k_s <= k_max: t_s <= t_max.
        p.merge(&suffix[k_s as usize + 1]);
        let regular = p.singular_at.is_none();
        cases.push(TsCheck {
            t_s,
            peak_nominal: p.nominal,
            peak_worst: p.worst,
            peak_worst_time_s: p.worst_t,
            margin: p.margin,
            utilisation_nominal: limited.then_some(p.use_nominal),
            utilisation_worst: limited.then_some(p.use_worst),
            feasible_nominal: regular && p.use_nominal <= 1.0,
            feasible_worst: regular && p.use_worst <= 1.0,
            binding: if limited {
                p.binding.map(|(axis, time_s, utilisation)| Binding {
                    axis: AXES[axis],
                    time_s,
                    utilisation,
                })
            } else {
                p.singular_at.map(|time_s| Binding {
                    axis: "pitch",
                    time_s,
                    utilisation: f64::INFINITY,
                })
            },
        });
    }
    let first = planner
        .at(&reference.sample(0.0), &zeta_of(opts.t_s[0])?.zeta_at(0.0))
        .ok_or_else(|| {
            bad(
                "initial",
                "pitch",
                "the initial state is at the pitch singularity",
            )
        })?;
    let initial = InitialNeed {
        wrench_nominal: first.nominal,
        wrench_worst: first.range.map(|r| r.max_abs()),
        utilisation_worst: limited.then_some(first.use_worst),
        out_of_reach: limited && first.use_worst > 1.0,
    };
    let smallest = |f: fn(&TsCheck) -> bool| {
        cases
            .iter()
            .filter(|c| f(c))
            .map(|c| c.t_s)
            .fold(None, |a: Option<f64>, t| Some(a.map_or(t, |a| a.min(t))))
    };
    let smallest_feasible_nominal_s = smallest(|c| c.feasible_nominal);
    let smallest_feasible_worst_s = smallest(|c| c.feasible_worst);
    let windows_nominal_s = windows(&cases, |c| c.feasible_nominal);
    let windows_worst_s = windows(&cases, |c| c.feasible_worst);
    let kind = match &prepared.actuators {
        None => "ideal",
        Some(c) if c.is_thrusters() => "thrusters",
        Some(_) => "wrench_box",
    };
    let limits = prepared
        .actuators
        .as_ref()
        .filter(|c| !c.is_thrusters())
        .map(|c| std::array::from_fn(|a| c.range(a).1));
    let unreachable_directions = reach.as_ref().map_or_else(Vec::new, |r| r.missing());
    let verdict = verdict(
        limited,
        &unreachable_directions,
        &initial,
        reference_binding.as_ref(),
        &windows_nominal_s,
        &windows_worst_s,
        &cases,
    );
    Ok(Feasibility {
        scenario: scenario.name.clone(),
        controller: label.to_string(),
        actuators: kind,
        axes: reach.as_ref().map_or_else(|| AXES.to_vec(), |r| r.axes()),
        limits,
        dispersion: dispersed.iter().map(|&id| (id, rel)).collect(),
        step_s: step,
        horizon_s,
        gamma: base.gamma,
        initial,
        reference_binding,
        cases,
        smallest_feasible_nominal_s,
        smallest_feasible_worst_s,
        windows_nominal_s,
        windows_worst_s,
        unreachable_directions,
        verdict,
    })
}

/// Runs of consecutive grid values (in ascending `t_s`) where `f` holds.
fn windows(cases: &[TsCheck], f: fn(&TsCheck) -> bool) -> Vec<[f64; 2]> {
    let mut sorted: Vec<&TsCheck> = cases.iter().collect();
    sorted.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let mut out: Vec<[f64; 2]> = Vec::new();
    let mut open = false;
    for c in sorted {
        match (f(c), open) {
            (true, true) => out.last_mut().expect("an open window")[1] = c.t_s,
            (true, false) => out.push([c.t_s, c.t_s]),
            (false, _) => {}
        }
        open = f(c);
    }
    out
}

/// `t_s >= a s` when the one window reaches the grid's end, else the
/// windows as `a-b s` joined.
fn describe_windows(windows: &[[f64; 2]], grid_max: f64) -> String {
    match windows {
        [[a, b]] if *b == grid_max => format!("t_s >= {a} s"),
        _ => {
            let parts: Vec<String> = windows
                .iter()
                .map(|[a, b]| {
                    if a == b {
                        format!("{a} s")
                    } else {
                        format!("{a}-{b} s")
                    }
                })
                .collect();
            format!("t_s in {}", parts.join(", "))
        }
    }
}

/// `0.940 pitch_n_m - 0.333 x_n`: the terms of a direction above 1e-3,
/// largest first.
fn describe_direction(d: &Vec6) -> String {
    let mut terms: Vec<usize> = (0..6).filter(|&a| d[a].abs() > 1e-3).collect();
    terms.sort_by(|&a, &b| d[b].abs().total_cmp(&d[a].abs()));
    let mut out = String::new();
    for (k, &a) in terms.iter().enumerate() {
        let sign = match (k, d[a] < 0.0) {
            (0, true) => "-",
            (0, false) => "",
            (_, true) => " - ",
            (_, false) => " + ",
        };
        out.push_str(&format!("{sign}{:.3} {}", d[a].abs(), AXES[a]));
    }
    out
}

fn verdict(
    limited: bool,
    missing: &[Vec6],
    initial: &InitialNeed,
    reference: Option<&Binding>,
    nominal: &[[f64; 2]],
    worst: &[[f64; 2]],
    cases: &[TsCheck],
) -> String {
    if !limited {
        return "ideal actuators: every t_s is feasible; the peaks say what real ones would need"
            .into();
    }
    let grid_max = cases
        .iter()
        .map(|c| c.t_s)
        .fold(f64::NEG_INFINITY, f64::max);
    // Where a window ends below the grid's largest t_s, say what binds
    // at the largest: longer is not always easier.
    let beyond = |w: &[[f64; 2]]| {
        match (w.last(), cases.iter().find(|c| c.t_s == grid_max)) {
        (Some([_, b]), Some(c)) if *b < grid_max => c
            .binding
            .as_ref()
            .map(|bd| {
                format!(
                    "; longer ones are not: at t_s = {grid_max} s the plan needs {:.3} of the reach on {} at t = {:.2} s (worst case over the box)",
                    bd.utilisation, bd.axis, bd.time_s
                )
            })
            .unwrap_or_default(),
        _ => String::new(),
    }
    };
    match (worst.is_empty(), nominal.is_empty()) {
        (false, _) => format!(
            "{} is within the actuators' reach for every airship of the dispersion box (of the grid's values){}",
            describe_windows(worst, grid_max),
            beyond(worst)
        ),
        (true, false) => format!(
            "{} is within reach for the nominal airship only; no t_s of the grid is for every airship of the box{}",
            describe_windows(nominal, grid_max),
            beyond(nominal)
        ),
        (true, true) => {
            if initial.out_of_reach && initial.utilisation_worst == Some(f64::INFINITY) {
                let dirs: Vec<String> = missing.iter().map(describe_direction).collect();
                format!(
                    "no t_s can be flown: the actuators cannot produce any wrench along {} (weighted), and the first instant already needs one; give the axis it leans on weight 0 or add an actuator that acts on it",
                    dirs.join(", nor along ")
                )
            } else if initial.out_of_reach {
                format!(
                    "no t_s can be flown: the initial state itself needs {:.3} of the actuators' reach",
                    initial.utilisation_worst.unwrap_or(f64::NAN)
                )
            } else if let Some(b) = reference.filter(|b| b.utilisation > 1.0) {
                format!(
                    "no t_s can be flown: tracking the reference itself needs {:.3} of the reach on {} at t = {:.2} s",
                    b.utilisation, b.axis, b.time_s
                )
            } else {
                let b = cases
                    .iter()
                    .filter_map(|c| c.binding.as_ref())
                    .min_by(|a, b| a.utilisation.total_cmp(&b.utilisation));
                match b {
                    Some(b) => format!(
                        "no t_s of the grid can be flown; the best binds on {} at t = {:.2} s ({:.3} of the reach)",
                        b.axis, b.time_s, b.utilisation
                    ),
                    None => "no t_s of the grid can be flown".into(),
                }
            }
        }
    }
}

impl Feasibility {
    /// The `t_s` a verification flies when none are given: 0.6 to 2 times the a-priori
    /// answer (worst case, else nominal, else the grid's middle), each moved
    /// to the nearest value of the a-priori grid.
    pub fn verify_grid(&self) -> Vec<f64> {
        let f = self;
        let grid: Vec<f64> = f.cases.iter().map(|c| c.t_s).collect();
        let Some(&middle) = grid.get(grid.len() / 2) else {
            return Vec::new();
        };
        let centre = f
            .smallest_feasible_worst_s
            .or(f.smallest_feasible_nominal_s)
            .unwrap_or(middle);
        let mut out: Vec<f64> = [0.6, 0.8, 0.9, 1.0, 1.25, 1.5, 2.0]
            .iter()
            .map(|m| {
                let want = centre * m;
                *grid
                    .iter()
                    .min_by(|a, b| (*a - want).abs().total_cmp(&(*b - want).abs()))
                    .expect("a non-empty grid")
            })
            .collect();
        out.sort_by(f64::total_cmp);
        out.dedup();
        out
    }

    /// Whether the actuators have a reach (not ideal) in any case.
    pub(crate) fn utilisation_any(&self) -> bool {
        self.cases.iter().any(|c| c.utilisation_worst.is_some())
    }
}
