//! Reference trajectories with analytic derivatives (SPEC 3).

use controllers::{RefSample, Reference};
use serde::{Deserialize, Serialize};

use crate::LoopError;

/// `base.name`, or `name` at the root: the relative field paths of a
/// reference's errors (a scenario prefixes `reference`).
fn key(base: &str, name: &str) -> String {
    if base.is_empty() {
        name.to_string()
    } else {
        format!("{base}.{name}")
    }
}

/// One additive term of a per-axis reference signal (m or rad by axis).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub enum Term {
    /// A constant value.
    Constant(f64),
    /// `rate t` (units per second).
    Ramp {
        /// Slope, units/s.
        rate: f64,
    },
    /// `amplitude sin(omega t + phase)`.
    Sine {
        /// Amplitude, m or rad.
        amplitude: f64,
        /// Angular frequency, rad/s.
        omega_rad_s: f64,
        /// Phase, rad (default 0).
        #[serde(default)]
        phase_rad: f64,
    },
}

impl Term {
    /// Value and its first two derivatives.
    #[inline(always)]
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        let [v, d, dd, _] = self.eval3(t);
        (v, d, dd)
    }

    /// Value and its first three derivatives (the third for a heading
    /// along the path, whose second derivative needs it).
    #[inline(always)]
    fn eval3(&self, t: f64) -> [f64; 4] {
        match *self {
            Term::Constant(c) => [c, 0.0, 0.0, 0.0],
            Term::Ramp { rate } => [rate * t, rate, 0.0, 0.0],
            Term::Sine {
                amplitude: a,
                omega_rad_s: w,
                phase_rad,
            } => {
                let (s, c) = airship_model::Real::sin_cos(w * t + phase_rad);
                [a * s, a * w * c, -a * w * w * s, -a * w * w * w * c]
            }
        }
    }

    fn validate(&self, path: &str) -> Result<(), LoopError> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(LoopError::invalid(key(path, name), v, "must be finite"))
            }
        };
        match *self {
            Term::Constant(c) => finite("Constant", c),
            Term::Ramp { rate } => finite("rate", rate),
            Term::Sine {
                amplitude,
                omega_rad_s,
                phase_rad,
            } => {
                finite("amplitude", amplitude)?;
                finite("omega_rad_s", omega_rad_s)?;
                finite("phase_rad", phase_rad)
            }
        }
    }
}

/// How the heading of a helix is chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Heading {
    /// Yaw follows the horizontal velocity (nose along the path).
    #[default]
    Tangent,
    /// A fixed yaw, rad.
    Fixed(f64),
}

/// A helix: `x = x_c + r cos(w t)`, `y = y_c + r sin(w t)`,
/// `z = z0 + z_rate t` (NED: a negative rate climbs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Helix {
    /// Centre of the circle `(x, y)`, m.
    pub centre_m: [f64; 2],
    /// Radius, m (`> 0`).
    pub radius_m: f64,
    /// Angular rate, rad/s (non-zero; its sign sets the direction).
    pub omega_rad_s: f64,
    /// Depth at t = 0, m (NED z).
    pub z0_m: f64,
    /// `dz/dt`, m/s (NED: negative climbs).
    #[serde(default)]
    pub z_rate_m_s: f64,
    /// Yaw along the path (default) or fixed.
    #[serde(default)]
    pub heading: Heading,
}

impl Helix {
    fn validate(&self, path: &str) -> Result<(), LoopError> {
        let finite = |n: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(LoopError::invalid(key(path, n), v, "must be finite"))
            }
        };
        finite("centre_m[0]", self.centre_m[0])?;
        finite("centre_m[1]", self.centre_m[1])?;
        finite("z0_m", self.z0_m)?;
        finite("z_rate_m_s", self.z_rate_m_s)?;
        if !(self.radius_m.is_finite() && self.radius_m > 0.0) {
            return Err(LoopError::invalid(
                key(path, "radius_m"),
                self.radius_m,
                "must be finite and > 0",
            ));
        }
        if !(self.omega_rad_s.is_finite() && self.omega_rad_s != 0.0) {
            return Err(LoopError::invalid(
                key(path, "omega_rad_s"),
                self.omega_rad_s,
                "must be finite and non-zero",
            ));
        }
        if let Heading::Fixed(y) = self.heading {
            finite("heading", y)?;
        }
        Ok(())
    }

    #[inline]
    fn sample(&self, t: f64) -> RefSample {
        let mut r = RefSample::default();
        let w = self.omega_rad_s;
        let (s, c) = airship_model::Real::sin_cos(w * t);
        let rr = self.radius_m;
        r.eta_d[0] = self.centre_m[0] + rr * c;
        r.eta_d[1] = self.centre_m[1] + rr * s;
        r.eta_d[2] = self.z0_m + self.z_rate_m_s * t;
        r.eta_d_dot[0] = -rr * w * s;
        r.eta_d_dot[1] = rr * w * c;
        r.eta_d_dot[2] = self.z_rate_m_s;
        r.eta_d_ddot[0] = -rr * w * w * c;
        r.eta_d_ddot[1] = -rr * w * w * s;
        match self.heading {
            // atan2(y_dot, x_dot) = w t + pi/2 (w > 0) or w t - pi/2, unwrapped.
            Heading::Tangent => {
                r.eta_d[5] = w * t + std::f64::consts::FRAC_PI_2.copysign(w);
                r.eta_d_dot[5] = w;
            }
            Heading::Fixed(yaw) => r.eta_d[5] = yaw,
        }
        r
    }
}

/// How a per-axis reference sets its yaw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum AxisHeading {
    /// Yaw is the sum of the `yaw` terms (the paper holds it at 0.02 rad).
    #[default]
    Terms,
    /// Yaw follows the horizontal path tangent, `atan2(y_dot, x_dot)`
    /// unwrapped, as a real airship points its nose along its path instead
    /// of crabbing sideways against the Munk moment. The `yaw` terms must be
    /// empty, and the horizontal speed must stay at or above
    /// [`MIN_TANGENT_SPEED_M_S`] over the horizon.
    Tangent,
}

impl AxisHeading {
    fn is_terms(&self) -> bool {
        *self == AxisHeading::Terms
    }
}

/// The least horizontal speed, m/s, at which a path tangent gives a heading:
/// below it the heading rate `(x' y'' - y' x'') / (x'^2 + y'^2)` grows as
/// the inverse of the speed, and no airship follows it.
pub const MIN_TANGENT_SPEED_M_S: f64 = 0.05;

/// Step, s, of the table that unwraps a tangent heading: between two
/// entries the heading must turn by less than half a turn for the branch to
/// be right, which a speed of [`MIN_TANGENT_SPEED_M_S`] and any path an
/// airship can fly satisfy by far.
const UNWRAP_STEP_S: f64 = 0.05;

/// The fastest turn, rad/s, a tangent heading may ask for: a quarter turn
/// per table step, so that the table's branch is right between entries.
const MAX_TURN_RAD_S: f64 = std::f64::consts::FRAC_PI_2 / UNWRAP_STEP_S;

/// Why a path has no usable tangent heading.
enum NoTangent {
    /// Slower than [`MIN_TANGENT_SPEED_M_S`] at `t`.
    Slow { t: f64, speed: f64 },
    /// Turning faster than [`MAX_TURN_RAD_S`] at `t`.
    Turn { t: f64, rate: f64 },
}

/// Time past the horizon, s, that the unwrap table still covers (the run's
/// last RK4 stages sample at `t_end + dt`).
const UNWRAP_MARGIN_S: f64 = 1.0;

/// A reference trajectory as written in a scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ReferenceConfig {
    /// Sums of constants, ramps and sinusoids per axis; an axis left out is 0.
    /// The paper's (SPEC 3): `x: [Sine(amplitude: 180.0, omega_rad_s: 0.01)]`, ...
    PerAxis {
        /// North, m.
        #[serde(default)]
        x: Vec<Term>,
        /// East, m.
        #[serde(default)]
        y: Vec<Term>,
        /// Down, m.
        #[serde(default)]
        z: Vec<Term>,
        /// Roll, rad.
        #[serde(default)]
        roll: Vec<Term>,
        /// Pitch, rad.
        #[serde(default)]
        pitch: Vec<Term>,
        /// Yaw, rad.
        #[serde(default)]
        yaw: Vec<Term>,
        /// `Terms` (default): yaw from `yaw`; `Tangent`: along the path.
        #[serde(default, skip_serializing_if = "AxisHeading::is_terms")]
        heading: AxisHeading,
    },
    /// A horizontal circle traversed at a constant rate while climbing or
    /// descending, e.g. `Helix(centre_m: (0.0, 0.0), radius_m: 60.0, ...)`.
    Helix(Helix),
}

impl ReferenceConfig {
    /// The paper's trajectory (SPEC 3).
    pub fn paper() -> Self {
        ReferenceConfig::PerAxis {
            x: vec![Term::Sine {
                amplitude: 180.0,
                omega_rad_s: 0.01,
                phase_rad: 0.0,
            }],
            y: vec![Term::Sine {
                amplitude: 120.0,
                omega_rad_s: 0.02,
                phase_rad: 0.0,
            }],
            z: vec![Term::Constant(10.0)],
            roll: vec![],
            pitch: vec![],
            yaw: vec![Term::Constant(0.02)],
            heading: AxisHeading::Terms,
        }
    }

    /// Checks every number, naming the field (relative: `PerAxis.heading`,
    /// `x[0].amplitude`, `Helix.radius_m`).
    pub fn validate(&self) -> Result<(), LoopError> {
        match self {
            ReferenceConfig::PerAxis {
                x,
                y,
                z,
                roll,
                pitch,
                yaw,
                heading,
            } => {
                if *heading == AxisHeading::Tangent && !yaw.is_empty() {
                    return Err(LoopError::invalid(
                        "PerAxis.heading",
                        "Tangent",
                        "sets the yaw from the path: leave out the yaw terms",
                    ));
                }
                for (name, terms) in [
                    ("x", x),
                    ("y", y),
                    ("z", z),
                    ("roll", roll),
                    ("pitch", pitch),
                    ("yaw", yaw),
                ] {
                    for (i, t) in terms.iter().enumerate() {
                        t.validate(&format!("{name}[{i}]"))?;
                    }
                }
                Ok(())
            }
            ReferenceConfig::Helix(h) => h.validate("Helix"),
        }
    }

    /// Validates and builds the evaluable trajectory for a run of
    /// `horizon_s` seconds (a tangent heading is unwrapped over it; see
    /// [`AxisHeading::Tangent`]).
    pub fn build(&self, horizon_s: f64) -> Result<PathReference, LoopError> {
        self.validate()?;
        match self {
            ReferenceConfig::PerAxis {
                x,
                y,
                z,
                roll,
                pitch,
                yaw,
                heading,
            } => {
                let axes = [x, y, z, roll, pitch, yaw].map(|v| v.clone());
                match heading {
                    AxisHeading::Terms => Ok(PathReference::PerAxis(axes)),
                    AxisHeading::Tangent => TangentPath::new(axes, horizon_s)
                        .map(PathReference::PerAxisTangent)
                        .map_err(|e| {
                            let reason = match e {
                                NoTangent::Slow { t, speed } => format!(
                                    "the horizontal speed falls to {speed:.3e} m/s at t = {t:.2} s, below {MIN_TANGENT_SPEED_M_S} m/s: the path has no tangent to point the nose along there"
                                ),
                                NoTangent::Turn { t, rate } => format!(
                                    "the path turns at {rate:.3e} rad/s at t = {t:.2} s, faster than {:.1} rad/s, which no airship's heading follows",
                                    MAX_TURN_RAD_S
                                ),
                            };
                            LoopError::invalid("PerAxis.heading", "Tangent", reason)
                        }),
                }
            }
            ReferenceConfig::Helix(h) => Ok(PathReference::Helix(*h)),
        }
    }
}

/// A per-axis path whose yaw follows its horizontal tangent.
///
/// With `x', x'', x'''` the derivatives of the north position (likewise `y`)
/// and `v^2 = x'^2 + y'^2`: `psi = atan2(y', x')` unwrapped,
/// `psi' = n / v^2` with `n = x' y'' - y' x''`, and
/// `psi'' = (n' v^2 - n (v^2)') / v^4` with `n' = x' y''' - y' x'''` and
/// `(v^2)' = 2 (x' x'' + y' y'')`. The branch of `atan2` comes from a table
/// sampled at build time, so that a sample stays a pure function of `t`.
#[derive(Clone, Debug, PartialEq)]
pub struct TangentPath {
    axes: [Vec<Term>; 6],
    /// Unwrapped heading at `j * UNWRAP_STEP_S`, rad.
    unwrapped: std::sync::Arc<[f64]>,
}

impl TangentPath {
    /// Unwraps the heading over `[0, horizon_s + 1 s]`; refuses a speed
    /// below [`MIN_TANGENT_SPEED_M_S`] or a turn faster than
    /// [`MAX_TURN_RAD_S`] at a table entry or half-way between two.
    fn new(axes: [Vec<Term>; 6], horizon_s: f64) -> Result<Self, NoTangent> {
        let mut path = TangentPath {
            axes,
            unwrapped: std::sync::Arc::from([]),
        };
        let n = ((horizon_s.max(0.0) + UNWRAP_MARGIN_S) / UNWRAP_STEP_S).ceil() as usize + 1;
        let mut table = Vec::with_capacity(n);
        let mut prev = 0.0;
        for j in 0..n {
            // The speed and the turn are checked at each entry and half-way
            // before it; the entry's own velocity gives its heading.
            let mut v = (0.0, 0.0);
            for t in [(j as f64 - 0.5) * UNWRAP_STEP_S, j as f64 * UNWRAP_STEP_S] {
                if t < 0.0 {
                    continue;
                }
                let [_, xd, xdd, _] = path.horizontal(0, t);
                let [_, yd, ydd, _] = path.horizontal(1, t);
                let speed = xd.hypot(yd);
                if speed.is_nan() || speed < MIN_TANGENT_SPEED_M_S {
                    return Err(NoTangent::Slow { t, speed });
                }
                let rate = (xd * ydd - yd * xdd) / (speed * speed);
                if rate.is_nan() || rate.abs() > MAX_TURN_RAD_S {
                    return Err(NoTangent::Turn { t, rate });
                }
                v = (xd, yd);
            }
            let raw = v.1.atan2(v.0);
            let psi = if j == 0 {
                raw
            } else {
                nearest_branch(raw, prev)
            };
            table.push(psi);
            prev = psi;
        }
        path.unwrapped = table.into();
        Ok(path)
    }

    /// Sum of axis `i`'s terms and of their first three derivatives.
    #[inline(always)]
    fn horizontal(&self, i: usize, t: f64) -> [f64; 4] {
        let mut acc = [0.0; 4];
        for term in &self.axes[i] {
            for (a, v) in acc.iter_mut().zip(term.eval3(t)) {
                *a += v;
            }
        }
        acc
    }

    #[inline]
    fn sample(&self, t: f64) -> RefSample {
        let mut r = RefSample::default();
        // z, roll and pitch from their terms; x and y with their third
        // derivatives below; yaw from the tangent.
        add_terms(&self.axes[2..5], 2, t, &mut r);
        let [x, xd, xdd, xddd] = self.horizontal(0, t);
        let [y, yd, ydd, yddd] = self.horizontal(1, t);
        (r.eta_d[0], r.eta_d_dot[0], r.eta_d_ddot[0]) = (x, xd, xdd);
        (r.eta_d[1], r.eta_d_dot[1], r.eta_d_ddot[1]) = (y, yd, ydd);
        let j = ((t.max(0.0) / UNWRAP_STEP_S).round() as usize).min(self.unwrapped.len() - 1);
        let v2 = xd * xd + yd * yd;
        let n = xd * ydd - yd * xdd;
        let n_dot = xd * yddd - yd * xddd;
        let v2_dot = 2.0 * (xd * xdd + yd * ydd);
        r.eta_d[5] = nearest_branch(yd.atan2(xd), self.unwrapped[j]);
        r.eta_d_dot[5] = n / v2;
        r.eta_d_ddot[5] = (n_dot * v2 - n * v2_dot) / (v2 * v2);
        r
    }
}

/// Adds the terms of `axes` (axis `first` onwards, `eta` order) and their
/// derivatives at `t` into `r`.
#[inline(always)]
fn add_terms(axes: &[Vec<Term>], first: usize, t: f64, r: &mut RefSample) {
    for (i, terms) in axes.iter().enumerate() {
        for term in terms {
            let (v, d, dd) = term.eval(t);
            r.eta_d[first + i] += v;
            r.eta_d_dot[first + i] += d;
            r.eta_d_ddot[first + i] += dd;
        }
    }
}

/// `raw + 2 pi k` nearest to `near`.
#[inline]
fn nearest_branch(raw: f64, near: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    raw + tau * ((near - raw) / tau).round()
}

/// An evaluable reference, built from a [`ReferenceConfig`].
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum PathReference {
    /// Per-axis sums of terms, `eta` order.
    PerAxis([Vec<Term>; 6]),
    /// Per-axis sums of terms, yaw along the path ([`AxisHeading::Tangent`]).
    PerAxisTangent(TangentPath),
    /// See [`Helix`].
    Helix(Helix),
}

impl Reference for PathReference {
    #[inline]
    fn sample(&self, t: f64) -> RefSample {
        let mut r = RefSample::default();
        match self {
            PathReference::PerAxis(axes) => add_terms(axes, 0, t, &mut r),
            PathReference::PerAxisTangent(p) => return p.sample(t),
            PathReference::Helix(h) => return h.sample(t),
        }
        r
    }
}
