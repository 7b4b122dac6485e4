//! Actuators between a control law and the airship (SPEC 9.1).
//!
//! A law demands a body wrench `tau_c = J^T u` (N, N·m). An actuator turns
//! it into the achieved wrench `tau_a` that the plant receives:
//!
//! - [`ActuatorConfig::Ideal`]: `tau_a = tau_c`, the paper's idealisation
//!   and the default (every output of the paper scenario is unchanged).
//! - [`ActuatorConfig::WrenchBox`]: per-axis limits `|tau_a,i| <= max_i`,
//!   optional slew limits (N/s, N·m/s) and an optional first-order lag
//!   `T dtau_a/dt = sat(tau_c) - tau_a`.
//! - [`ActuatorConfig::Thrusters`]: `n` thrusters at body positions `r_j`
//!   (m, from the CG) pointing along unit `d_j`, each within
//!   `[min_n, max_n]`; the wrench map is `B = [d_j ; r_j x d_j]` and
//!   `tau_a = B f`. Each control update allocates
//!   `f = argmin ||W (B f - tau_c)||^2 + mu ||f||^2` within the ranges
//!   ([`alloc::BoxLsq`]).
//!
//! A lag or a slew limit makes a channel (a thrust, or a wrench axis of the
//! box) a state `y_j` with `dy_j/dt = clamp((y*_j - y_j) / T_j, ±slew_j)`,
//! `y*_j` the allocated (or saturated) setpoint and `T_j` the lag, or the
//! integration step when only a slew is given. The states are integrated
//! with the plant, so RK4 sees them ([`LagState`]); they start settled on
//! the first command. This crate knows body wrenches and geometry, nothing
//! of laws or runners.
//!
//! ```
//! use actuators::{Actuator, ActuatorConfig};
//! let cfg: ActuatorConfig = ron::from_str(
//!     "WrenchBox(max: (x_n: 5, y_n: 5, z_n: 5, roll_n_m: 1, pitch_n_m: 2, yaw_n_m: 2))",
//! ).unwrap();
//! let mut box_ = cfg.build(1e-3).unwrap().expect("not ideal");
//! let cmd = Actuator::<f64>::command(&mut box_, &[9.0, -1.0, 0.0, 0.5, -3.0, 0.0]);
//! let lag = Actuator::<f64>::settle(&box_, &cmd);
//! let (tau_a, _) = Actuator::<f64>::respond(&box_, &cmd, &lag);
//! assert_eq!(tau_a, [5.0, -1.0, 0.0, 0.5, -2.0, 0.0]);
//! ```

pub mod alloc;
mod error;
pub mod reach;

use airship_model::{Real, Vec6};
use serde::{Deserialize, Serialize};

pub use alloc::BoxLsq;
pub use error::ActuatorError;
pub use reach::{Need, Reach};

/// The most channels (thrusters) a layout may have.
pub const MAX_CHANNELS: usize = 16;

/// The most lanes an actuator keeps allocation warm starts for (the
/// widest lane vector of the workspace is 4).
pub const MAX_LANES: usize = 8;

/// The body axes' names, as a [`Wrench`] writes them.
pub const AXES: [&str; 6] = ["x_n", "y_n", "z_n", "roll_n_m", "pitch_n_m", "yaw_n_m"];

/// A body wrench (or a per-axis limit, weight or rate) by axis name.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wrench {
    /// Surge force, N.
    pub x_n: f64,
    /// Sway force, N.
    pub y_n: f64,
    /// Heave force, N.
    pub z_n: f64,
    /// Roll moment, N·m.
    pub roll_n_m: f64,
    /// Pitch moment, N·m.
    pub pitch_n_m: f64,
    /// Yaw moment, N·m.
    pub yaw_n_m: f64,
}

impl Wrench {
    /// As a vector `(X, Y, Z, K, M, N)`.
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.x_n,
            self.y_n,
            self.z_n,
            self.roll_n_m,
            self.pitch_n_m,
            self.yaw_n_m,
        ]
    }

    /// From a vector `(X, Y, Z, K, M, N)`.
    pub fn from_array(a: [f64; 6]) -> Self {
        Wrench {
            x_n: a[0],
            y_n: a[1],
            z_n: a[2],
            roll_n_m: a[3],
            pitch_n_m: a[4],
            yaw_n_m: a[5],
        }
    }

    fn ones() -> Self {
        Wrench::from_array([1.0; 6])
    }
}

/// One thruster of a layout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrusterConfig {
    /// Its name in reports and trace columns (default `t<index>`).
    #[serde(default)]
    pub name: Option<String>,
    /// Body-frame position from the CG, m.
    pub position_m: [f64; 3],
    /// Body-frame unit direction of positive thrust.
    pub direction: [f64; 3],
    /// Least thrust, N (0 for a propeller that cannot reverse).
    pub min_n: f64,
    /// Greatest thrust, N.
    pub max_n: f64,
    /// First-order lag time constant, s (default none).
    #[serde(default)]
    pub lag_s: Option<f64>,
    /// Slew limit, N/s (default none).
    #[serde(default)]
    pub slew_n_per_s: Option<f64>,
}

fn default_regularisation() -> f64 {
    1e-6
}

/// The `actuators:` section of a scenario.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ActuatorConfig {
    /// Unlimited, instantaneous: `tau_a = tau_c` (the paper).
    #[default]
    Ideal,
    /// Per-axis limits on the body wrench.
    WrenchBox {
        /// `|tau_a,i| <= max_i` (N, N·m), each > 0.
        max: Wrench,
        /// Slew limits (N/s, N·m/s), each > 0 (default none).
        #[serde(default)]
        slew_per_s: Option<Wrench>,
        /// First-order lag of every axis, s (default none).
        #[serde(default)]
        lag_s: Option<f64>,
    },
    /// A thruster layout with bounded least-squares allocation.
    Thrusters {
        /// The thrusters (1 to [`MAX_CHANNELS`]).
        thrusters: Vec<ThrusterConfig>,
        /// `W`, the weight of each axis' error (each >= 0; an axis the
        /// layout cannot reach must have weight 0). Default 1 each.
        #[serde(default = "Wrench::ones")]
        axis_weights: Wrench,
        /// `mu > 0`, the thrust regularisation (default 1e-6).
        #[serde(default = "default_regularisation")]
        regularisation: f64,
    },
}

fn positive(field: impl FnOnce() -> String, v: f64) -> Result<(), ActuatorError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ActuatorError::invalid(field(), v, "must be finite and > 0"))
    }
}

impl ActuatorConfig {
    /// Whether this is [`ActuatorConfig::Ideal`].
    pub fn is_ideal(&self) -> bool {
        matches!(self, ActuatorConfig::Ideal)
    }

    /// Validates and builds the actuators for a run with step `dt_s`:
    /// `None` for [`ActuatorConfig::Ideal`]. Field names in errors start
    /// at the variant (`WrenchBox.max.yaw_n_m`).
    pub fn build(&self, dt_s: f64) -> Result<Option<Channels>, ActuatorError> {
        match self {
            ActuatorConfig::Ideal => Ok(None),
            ActuatorConfig::WrenchBox {
                max,
                slew_per_s,
                lag_s,
            } => {
                let m = max.to_array();
                for (a, v) in m.iter().enumerate() {
                    positive(|| format!("WrenchBox.max.{}", AXES[a]), *v)?;
                }
                let slew = match slew_per_s {
                    Some(s) => {
                        let s = s.to_array();
                        for (a, v) in s.iter().enumerate() {
                            positive(|| format!("WrenchBox.slew_per_s.{}", AXES[a]), *v)?;
                        }
                        Some(s)
                    }
                    None => None,
                };
                if let Some(l) = lag_s {
                    positive(|| "WrenchBox.lag_s".into(), *l)?;
                }
                let mut ch = Channels::empty(Kind::Box, 6, dt_s);
                for a in 0..6 {
                    ch.b[a][a] = 1.0;
                    ch.lo[a] = -m[a];
                    ch.hi[a] = m[a];
                    ch.lag_s[a] = lag_s.unwrap_or(0.0);
                    ch.slew[a] = slew.map_or(f64::INFINITY, |s| s[a]);
                    ch.names.push(AXES[a].to_string());
                }
                ch.finish();
                Ok(Some(ch))
            }
            ActuatorConfig::Thrusters {
                thrusters,
                axis_weights,
                regularisation,
            } => {
                let n = thrusters.len();
                if n == 0 {
                    return Err(ActuatorError::invalid(
                        "Thrusters.thrusters",
                        "[]",
                        "needs at least one thruster",
                    ));
                }
                if n > MAX_CHANNELS {
                    return Err(ActuatorError::invalid(
                        "Thrusters.thrusters",
                        n,
                        format!("at most {MAX_CHANNELS} thrusters"),
                    ));
                }
                positive(|| "Thrusters.regularisation".into(), *regularisation)?;
                let w = axis_weights.to_array();
                for (a, v) in w.iter().enumerate() {
                    if !(v.is_finite() && *v >= 0.0) {
                        return Err(ActuatorError::invalid(
                            format!("Thrusters.axis_weights.{}", AXES[a]),
                            v,
                            "must be finite and >= 0",
                        ));
                    }
                }
                let mut ch = Channels::empty(Kind::Thrusters, n, dt_s);
                for (j, t) in thrusters.iter().enumerate() {
                    let f = |k: &str| format!("Thrusters.thrusters[{j}].{k}");
                    for v in t.position_m {
                        if !v.is_finite() {
                            return Err(ActuatorError::invalid(
                                f("position_m"),
                                t.position_m,
                                "must be finite",
                            ));
                        }
                    }
                    let d = t.direction;
                    let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                    // False for a NaN norm too.
                    let is_unit = (norm - 1.0).abs() <= 1e-6;
                    if !is_unit {
                        return Err(ActuatorError::invalid(
                            f("direction"),
                            d,
                            format!("must be a unit vector (its norm is {norm})"),
                        ));
                    }
                    if !t.min_n.is_finite() {
                        return Err(ActuatorError::invalid(
                            f("min_n"),
                            t.min_n,
                            "must be finite",
                        ));
                    }
                    if !(t.max_n.is_finite() && t.max_n > t.min_n) {
                        return Err(ActuatorError::invalid(
                            f("max_n"),
                            t.max_n,
                            format!("must be finite and > min_n = {}", t.min_n),
                        ));
                    }
                    if let Some(l) = t.lag_s {
                        positive(|| f("lag_s"), l)?;
                    }
                    if let Some(s) = t.slew_n_per_s {
                        positive(|| f("slew_n_per_s"), s)?;
                    }
                    let r = t.position_m;
                    let m = [
                        r[1] * d[2] - r[2] * d[1],
                        r[2] * d[0] - r[0] * d[2],
                        r[0] * d[1] - r[1] * d[0],
                    ];
                    for a in 0..3 {
                        ch.b[a][j] = d[a];
                        ch.b[3 + a][j] = m[a];
                    }
                    ch.lo[j] = t.min_n;
                    ch.hi[j] = t.max_n;
                    ch.lag_s[j] = t.lag_s.unwrap_or(0.0);
                    ch.slew[j] = t.slew_n_per_s.unwrap_or(f64::INFINITY);
                    ch.names
                        .push(t.name.clone().unwrap_or_else(|| format!("t{j}")));
                }
                for (j, name) in ch.names.iter().enumerate() {
                    if ch.names[..j].contains(name) {
                        return Err(ActuatorError::invalid(
                            format!("Thrusters.thrusters[{j}].name"),
                            name,
                            "is used twice",
                        ));
                    }
                }
                for a in ch.unreachable_axes() {
                    if w[a] > 0.0 {
                        return Err(ActuatorError::invalid(
                            format!("Thrusters.axis_weights.{}", AXES[a]),
                            w[a],
                            format!(
                                "the layout cannot produce `{}` (no thruster has a component on it): give it weight 0 to let that axis go",
                                AXES[a]
                            ),
                        ));
                    }
                }
                ch.lsq = Some(BoxLsq::new(
                    &ch.b,
                    n,
                    &w,
                    *regularisation,
                    &ch.lo[..n],
                    &ch.hi[..n],
                ));
                ch.weights = w;
                ch.finish();
                Ok(Some(ch))
            }
        }
    }
}

/// What kind of layout a [`Channels`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// The channels are the six wrench axes (`B = I`).
    Box,
    /// The channels are thrusters.
    Thrusters,
}

/// Built actuators: `n` channels (the wrench axes of a box, or thrusters)
/// with their wrench map, ranges, lags and slew limits.
#[derive(Clone, Debug, PartialEq)]
pub struct Channels {
    kind: Kind,
    n: usize,
    /// `B[axis][channel]`.
    b: [[f64; MAX_CHANNELS]; 6],
    lo: [f64; MAX_CHANNELS],
    hi: [f64; MAX_CHANNELS],
    /// 0 without a lag.
    lag_s: [f64; MAX_CHANNELS],
    /// `INFINITY` without a slew limit.
    slew: [f64; MAX_CHANNELS],
    /// `1 / T_j` of a channel with a state (its lag, or the step for a
    /// slew alone), 0 for a channel that follows its setpoint.
    inv_tau: [f64; MAX_CHANNELS],
    weights: [f64; 6],
    names: Vec<String>,
    dt_s: f64,
    lsq: Option<BoxLsq>,
    /// The previous allocation of each lane: the next one's warm start.
    warm: [[f64; MAX_CHANNELS]; MAX_LANES],
}

impl Channels {
    fn empty(kind: Kind, n: usize, dt_s: f64) -> Self {
        Channels {
            kind,
            n,
            b: [[0.0; MAX_CHANNELS]; 6],
            lo: [0.0; MAX_CHANNELS],
            hi: [0.0; MAX_CHANNELS],
            lag_s: [0.0; MAX_CHANNELS],
            slew: [f64::INFINITY; MAX_CHANNELS],
            inv_tau: [0.0; MAX_CHANNELS],
            weights: [1.0; 6],
            names: Vec::with_capacity(n),
            dt_s,
            lsq: None,
            warm: [[0.0; MAX_CHANNELS]; MAX_LANES],
        }
    }

    fn finish(&mut self) {
        for j in 0..self.n {
            self.inv_tau[j] = if self.lag_s[j] > 0.0 {
                1.0 / self.lag_s[j]
            } else if self.slew[j].is_finite() {
                1.0 / self.dt_s
            } else {
                0.0
            };
        }
    }

    /// The number of channels.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are none (never, once built).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Channel `j`'s name (an axis of a box, a thruster's name).
    pub fn name(&self, j: usize) -> &str {
        &self.names[j]
    }

    /// Channel `j`'s range `(lo, hi)`, N or N·m.
    pub fn range(&self, j: usize) -> (f64, f64) {
        (self.lo[j], self.hi[j])
    }

    /// Whether the channels are thrusters (not the axes of a wrench box).
    pub fn is_thrusters(&self) -> bool {
        self.kind == Kind::Thrusters
    }

    /// The wrench map `B` (`[axis][channel]`, 6 x n).
    pub fn wrench_map(&self) -> [[f64; MAX_CHANNELS]; 6] {
        self.b
    }

    /// The axes (0..6, `X Y Z K M N`) no channel acts on: a zero row of `B`.
    pub fn unreachable_axes(&self) -> Vec<usize> {
        (0..6)
            .filter(|&a| self.b[a][..self.n].iter().all(|v| v.abs() <= 1e-12))
            .collect()
    }

    /// The axis weights `W`.
    pub fn weights(&self) -> [f64; 6] {
        self.weights
    }

    /// The setpoints for a demanded wrench (one lane): the saturated
    /// wrench of a box, the allocated thrusts of a layout.
    pub fn setpoints(&mut self, tau_c: &Vec6, lane: usize) -> [f64; MAX_CHANNELS] {
        let mut sp = [0.0; MAX_CHANNELS];
        match &self.lsq {
            None => {
                for a in 0..6 {
                    // NaN stays NaN, so the run reports it.
                    sp[a] = tau_c[a].clamp(self.lo[a], self.hi[a]);
                }
            }
            Some(lsq) => {
                let lane = lane.min(MAX_LANES - 1);
                let (f, _) = lsq.solve(tau_c, &self.warm[lane][..self.n]);
                if f[..self.n].iter().all(|v| v.is_finite()) {
                    self.warm[lane] = f;
                }
                sp = f;
            }
        }
        sp
    }

    /// The achieved wrench of channel outputs `y` (one lane).
    pub fn wrench_of(&self, y: &[f64]) -> Vec6 {
        let mut tau = [0.0; 6];
        self.wrench_into(y, &mut tau);
        tau
    }

    #[inline(always)]
    fn wrench_into<T: Real>(&self, y: &[T], tau: &mut Vec6<T>) {
        match self.kind {
            Kind::Box => tau.copy_from_slice(&y[..6]),
            Kind::Thrusters => {
                for (a, t) in tau.iter_mut().enumerate() {
                    let mut s = T::zero();
                    for j in 0..self.n {
                        s += y[j] * self.b[a][j];
                    }
                    *t = s;
                }
            }
        }
    }
}

/// The state an actuator adds to the integrated state, stepped by the
/// integrator as the plant's state is.
pub trait LagState<T: Real>: Copy {
    /// `self + h d`.
    fn add_scaled(&self, h: f64, d: &Self) -> Self;
    /// `self + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
    fn rk4(&self, h: f64, k: [&Self; 4]) -> Self;
}

impl<T: Real> LagState<T> for () {
    #[inline(always)]
    fn add_scaled(&self, _: f64, _: &Self) -> Self {}
    #[inline(always)]
    fn rk4(&self, _: f64, _: [&Self; 4]) -> Self {}
}

/// Channel outputs (thrusts, N; or a box's wrench axes), one per channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lags<T>(pub [T; MAX_CHANNELS]);

impl<T: Real> LagState<T> for Lags<T> {
    #[inline(always)]
    fn add_scaled(&self, h: f64, d: &Self) -> Self {
        Lags(airship_model::array_from_fn(|j| self.0[j] + d.0[j] * h))
    }
    #[inline(always)]
    fn rk4(&self, h: f64, [k1, k2, k3, k4]: [&Self; 4]) -> Self {
        let w = h / 6.0;
        Lags(airship_model::array_from_fn(|j| {
            self.0[j] + (k1.0[j] + (k2.0[j] + k3.0[j]) * 2.0 + k4.0[j]) * w
        }))
    }
}

/// An actuator, for `T = f64` (one run) or a lane vector (a lock-step
/// group, one run per lane).
pub trait Actuator<T: Real> {
    /// Its integrated state.
    type Lag: LagState<T>;
    /// What a control update produces and a zero-order hold keeps.
    type Command: Copy;
    /// At a control update: the command for the demanded wrench `tau_c`.
    fn command(&mut self, tau_c: &Vec6<T>) -> Self::Command;
    /// The state of actuators settled on `cmd` (the start of a run).
    fn settle(&self, cmd: &Self::Command) -> Self::Lag;
    /// The achieved wrench and the state's derivative under `cmd`.
    fn respond(&self, cmd: &Self::Command, lag: &Self::Lag) -> (Vec6<T>, Self::Lag);
    /// Forgets what earlier runs left (an allocation's warm start), so a
    /// run gives the same bits whatever ran before it. The runner calls it
    /// at the start of every run, with the law's `reset`.
    fn reset(&mut self) {}
    /// The built channels, for reports (`None` when ideal).
    fn channels(&self) -> Option<&Channels> {
        None
    }
    /// Channel `j`'s output (one per lane) under `cmd` and `lag`.
    fn output(&self, cmd: &Self::Command, lag: &Self::Lag, j: usize) -> T {
        let _ = (cmd, lag, j);
        T::zero()
    }
}

/// The paper's actuators: `tau_a = tau_c`, nothing integrated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ideal;

impl<T: Real> Actuator<T> for Ideal {
    type Lag = ();
    type Command = Vec6<T>;
    #[inline(always)]
    fn command(&mut self, tau_c: &Vec6<T>) -> Vec6<T> {
        *tau_c
    }
    #[inline(always)]
    fn settle(&self, _: &Vec6<T>) {}
    #[inline(always)]
    fn respond(&self, cmd: &Vec6<T>, _: &()) -> (Vec6<T>, ()) {
        (*cmd, ())
    }
}

impl<T: Real> Actuator<T> for Channels {
    type Lag = Lags<T>;
    /// The setpoints of every channel.
    type Command = Lags<T>;

    fn command(&mut self, tau_c: &Vec6<T>) -> Lags<T> {
        let mut sp = [[0.0; MAX_CHANNELS]; MAX_LANES];
        for (l, s) in sp.iter_mut().enumerate().take(T::LANES) {
            let t: Vec6 = tau_c.map(|v| v.lane(l));
            *s = self.setpoints(&t, l);
        }
        Lags(airship_model::array_from_fn(|j| T::from_fn(|l| sp[l][j])))
    }

    #[inline(always)]
    fn settle(&self, cmd: &Lags<T>) -> Lags<T> {
        *cmd
    }

    #[inline(always)]
    fn respond(&self, cmd: &Lags<T>, lag: &Lags<T>) -> (Vec6<T>, Lags<T>) {
        let mut y = [T::zero(); MAX_CHANNELS];
        let mut dy = [T::zero(); MAX_CHANNELS];
        for j in 0..self.n {
            y[j] = self.output(cmd, lag, j);
            if self.inv_tau[j] > 0.0 {
                let rate = (cmd.0[j] - lag.0[j]) * self.inv_tau[j];
                let s = T::splat(self.slew[j]);
                dy[j] = rate.min(s).max(-s);
            }
        }
        let mut tau = [T::zero(); 6];
        self.wrench_into(&y, &mut tau);
        (tau, Lags(dy))
    }

    fn reset(&mut self) {
        self.warm = [[0.0; MAX_CHANNELS]; MAX_LANES];
    }

    fn channels(&self) -> Option<&Channels> {
        Some(self)
    }

    #[inline(always)]
    fn output(&self, cmd: &Lags<T>, lag: &Lags<T>, j: usize) -> T {
        if self.inv_tau[j] > 0.0 {
            // An integrated output never leaves its range.
            lag.0[j].max(T::splat(self.lo[j])).min(T::splat(self.hi[j]))
        } else {
            cmd.0[j]
        }
    }
}

/// What a run's actuators did (SPEC 9.1), one lane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActuatorReport {
    /// Peak `|tau_c|` per axis, demanded by the law.
    pub peak_demanded: Wrench,
    /// Peak `|tau_a|` per axis, achieved.
    pub peak_achieved: Wrench,
    /// Peak `||W (tau_c - tau_a)||` (the weighted allocation residual).
    pub peak_residual: f64,
    /// Time-averaged `||W (tau_c - tau_a)||`.
    pub mean_residual: f64,
    /// The axes the layout cannot act on (`roll_n_m`, ...).
    pub unreachable_axes: Vec<String>,
    /// Each channel.
    pub channels: Vec<ChannelReport>,
}

/// What one channel did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChannelReport {
    /// Its name.
    pub name: String,
    /// Its range, N or N·m.
    pub min: f64,
    /// Its range, N or N·m.
    pub max: f64,
    /// Its least output.
    pub least: f64,
    /// Its greatest output.
    pub greatest: f64,
    /// Time at its upper limit, s.
    pub time_at_max_s: f64,
    /// Time at its lower limit, s.
    pub time_at_min_s: f64,
}

/// Accumulates an [`ActuatorReport`] over a run's accepted steps.
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorAcc {
    peak_dem: [f64; 6],
    peak_ach: [f64; 6],
    peak_res: f64,
    res_integral: f64,
    least: [f64; MAX_CHANNELS],
    greatest: [f64; MAX_CHANNELS],
    at_max_s: [f64; MAX_CHANNELS],
    at_min_s: [f64; MAX_CHANNELS],
}

impl Default for ActuatorAcc {
    fn default() -> Self {
        ActuatorAcc {
            peak_dem: [0.0; 6],
            peak_ach: [0.0; 6],
            peak_res: 0.0,
            res_integral: 0.0,
            least: [f64::INFINITY; MAX_CHANNELS],
            greatest: [f64::NEG_INFINITY; MAX_CHANNELS],
            at_max_s: [0.0; MAX_CHANNELS],
            at_min_s: [0.0; MAX_CHANNELS],
        }
    }
}

impl ActuatorAcc {
    /// One sample held for `dt_s`: the demanded and achieved wrenches and
    /// the channel outputs `y`.
    pub fn record(&mut self, ch: &Channels, dt_s: f64, tau_c: &Vec6, tau_a: &Vec6, y: &[f64]) {
        let mut r2 = 0.0;
        for a in 0..6 {
            self.peak_dem[a] = self.peak_dem[a].max(tau_c[a].abs());
            self.peak_ach[a] = self.peak_ach[a].max(tau_a[a].abs());
            let e = ch.weights[a] * (tau_c[a] - tau_a[a]);
            r2 += e * e;
        }
        let r = r2.sqrt();
        self.peak_res = self.peak_res.max(r);
        self.res_integral += r * dt_s;
        for j in 0..ch.n {
            self.least[j] = self.least[j].min(y[j]);
            self.greatest[j] = self.greatest[j].max(y[j]);
            let tol = 1e-9 * (ch.hi[j] - ch.lo[j]);
            if y[j] >= ch.hi[j] - tol {
                self.at_max_s[j] += dt_s;
            } else if y[j] <= ch.lo[j] + tol {
                self.at_min_s[j] += dt_s;
            }
        }
    }

    /// The report over `duration_s` of recorded time.
    pub fn finish(&self, ch: &Channels, duration_s: f64) -> ActuatorReport {
        ActuatorReport {
            peak_demanded: Wrench::from_array(self.peak_dem),
            peak_achieved: Wrench::from_array(self.peak_ach),
            peak_residual: self.peak_res,
            mean_residual: if duration_s > 0.0 {
                self.res_integral / duration_s
            } else {
                0.0
            },
            unreachable_axes: ch
                .unreachable_axes()
                .into_iter()
                .map(|a| AXES[a].to_string())
                .collect(),
            channels: (0..ch.n)
                .map(|j| ChannelReport {
                    name: ch.names[j].clone(),
                    min: ch.lo[j],
                    max: ch.hi[j],
                    least: self.least[j],
                    greatest: self.greatest[j],
                    time_at_max_s: self.at_max_s[j],
                    time_at_min_s: self.at_min_s[j],
                })
                .collect(),
        }
    }
}
