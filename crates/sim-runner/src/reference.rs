//! Reference trajectories with analytic derivatives (SPEC 3).

use controllers::{RefSample, Reference};
use serde::{Deserialize, Serialize};

use crate::error::{FieldPath, ScenarioError};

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
    #[inline(always)]
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        match *self {
            Term::Constant(c) => (c, 0.0, 0.0),
            Term::Ramp { rate } => (rate * t, rate, 0.0),
            Term::Sine {
                amplitude,
                omega_rad_s: w,
                phase_rad,
            } => {
                let (s, c) = airship_model::Real::sin_cos(w * t + phase_rad);
                (amplitude * s, amplitude * w * c, -amplitude * w * w * s)
            }
        }
    }

    fn validate(&self, path: &FieldPath) -> Result<(), ScenarioError> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ScenarioError::invalid(path.key(name), v, "must be finite"))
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
    fn validate(&self, path: &FieldPath) -> Result<(), ScenarioError> {
        let finite = |n: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ScenarioError::invalid(path.key(n), v, "must be finite"))
            }
        };
        finite("centre_m[0]", self.centre_m[0])?;
        finite("centre_m[1]", self.centre_m[1])?;
        finite("z0_m", self.z0_m)?;
        finite("z_rate_m_s", self.z_rate_m_s)?;
        if !(self.radius_m.is_finite() && self.radius_m > 0.0) {
            return Err(ScenarioError::invalid(
                path.key("radius_m"),
                self.radius_m,
                "must be finite and > 0",
            ));
        }
        if !(self.omega_rad_s.is_finite() && self.omega_rad_s != 0.0) {
            return Err(ScenarioError::invalid(
                path.key("omega_rad_s"),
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
        }
    }

    /// Checks every number, naming the field.
    pub fn validate(&self, path: &FieldPath) -> Result<(), ScenarioError> {
        match self {
            ReferenceConfig::PerAxis {
                x,
                y,
                z,
                roll,
                pitch,
                yaw,
            } => {
                for (name, terms) in [
                    ("x", x),
                    ("y", y),
                    ("z", z),
                    ("roll", roll),
                    ("pitch", pitch),
                    ("yaw", yaw),
                ] {
                    for (i, t) in terms.iter().enumerate() {
                        t.validate(&path.key(name).index(i))?;
                    }
                }
                Ok(())
            }
            ReferenceConfig::Helix(h) => h.validate(&path.key("Helix")),
        }
    }

    /// Builds the evaluable trajectory.
    pub fn build(&self) -> PathReference {
        match self {
            ReferenceConfig::PerAxis {
                x,
                y,
                z,
                roll,
                pitch,
                yaw,
            } => PathReference::PerAxis([x, y, z, roll, pitch, yaw].map(|v| v.clone())),
            ReferenceConfig::Helix(h) => PathReference::Helix(*h),
        }
    }
}

/// An evaluable reference, built from a [`ReferenceConfig`].
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum PathReference {
    /// Per-axis sums of terms, `eta` order.
    PerAxis([Vec<Term>; 6]),
    /// See [`Helix`].
    Helix(Helix),
}

impl Reference for PathReference {
    #[inline]
    fn sample(&self, t: f64) -> RefSample {
        let mut r = RefSample::default();
        match self {
            PathReference::PerAxis(axes) => {
                for (i, terms) in axes.iter().enumerate() {
                    for term in terms {
                        let (v, d, dd) = term.eval(t);
                        r.eta_d[i] += v;
                        r.eta_d_dot[i] += d;
                        r.eta_d_ddot[i] += dd;
                    }
                }
            }
            PathReference::Helix(h) => return h.sample(t),
        }
        r
    }
}
