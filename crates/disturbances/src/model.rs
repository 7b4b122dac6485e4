//! Disturbance wrenches (SPEC 5): the [`Disturbance`] trait, the scenario-file
//! models ([`DisturbanceModel`]), their built hot-path form
//! ([`BuiltDisturbance`]) and the composable sum ([`DisturbanceSet`]).

use std::fmt;
use std::sync::Arc;

use airship_model::{Air, Kinematics, Real, State, Vec3, Vec6};
use serde::{Deserialize, Serialize};

use crate::DisturbanceError;
use crate::error::check;
use crate::gust::{DrydenAxis, GustField, WindField};
use crate::seed::{DOMAIN_GUST_SAMPLE, derive_seed};

/// The most sinusoids a gust may have per axis (the cost of one evaluation
/// is `3 N` cosines).
pub const MAX_GUST_COMPONENTS: usize = 4096;

/// A body-frame wrench that depends on time and state.
///
/// Implementations must be deterministic, side-effect-free functions of
/// `(time_s, state)`: RK4 and adaptive integrators evaluate them at stage times,
/// out of order, and may re-evaluate a rejected step. No hidden mutable
/// state, no random draws per call. Closures
/// `Fn(f64, &State, &Kinematics) -> Vec6` implement it.
///
/// ```
/// use airship_model::{Kinematics, State, Vec6};
/// use disturbances::Disturbance;
///
/// // A user-defined disturbance: a yaw moment that grows with surge speed.
/// let munk = |_t: f64, s: &State, _k: &Kinematics| -> Vec6 { [0.0, 0.0, 0.0, 0.0, 0.0, 0.01 * s.nu[0]] };
/// let state = State { eta: [0.0; 6], nu: [15.0, 0.0, 0.0, 0.0, 0.0, 0.0] };
/// let kin = Kinematics::new(&state.eta)?;
/// assert_eq!(munk.wrench(0.0, &state, &kin)[5], 0.15);
/// # Ok::<(), airship_model::ModelError>(())
/// ```
pub trait Disturbance {
    /// The body-frame wrench `[X, Y, Z, K, M, N]` (N, N, N, N·m, N·m, N·m)
    /// at time `time_s` (s) and `state`, with `kin` evaluated at `state.eta`.
    fn wrench(&self, time_s: f64, state: &State, kin: &Kinematics) -> Vec6;

    /// The wrench split into parts that depend on time only, if it can be:
    /// `wrench(t, state, kin) == parts.apply(kin)`. An integrator that
    /// evaluates several stages at one time (RK4's two middle stages, a
    /// step's end and the next step's start) then computes them once. The
    /// default, `None`, means the wrench depends on the state otherwise.
    #[inline]
    fn time_parts(&self, _t_s: f64) -> Option<TimeParts> {
        None
    }

    /// The air this member moves at `time_s` (earth frame, uniform over the
    /// hull), if it is a wind: the plant feels it through the relative
    /// velocity, not as a wrench. The default, `None`, is still air.
    #[inline]
    fn air(&self, _t_s: f64) -> Option<Air> {
        None
    }
}

/// A disturbance that depends on time only: a body wrench plus a force
/// fixed in the earth frame, applied at the CG.
/// With `T` a lane vector, one sample's parts per lane.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TimeParts<T = f64> {
    /// Body-frame wrench `[X, Y, Z, K, M, N]`, N and N·m.
    pub body: Vec6<T>,
    /// Earth-frame (NED) force, N.
    pub earth_force_n: Vec3<T>,
}

impl<T: Real> TimeParts<T> {
    /// The body wrench at the attitude of `kin`: `body + [R^T f; 0]`.
    #[inline(always)]
    pub fn apply(&self, kin: &Kinematics<T>) -> Vec6<T> {
        let f = kin.r.tr_mul_vec(self.earth_force_n);
        let mut w = self.body;
        for i in 0..3 {
            w[i] += f.0[i];
        }
        w
    }

    /// Lane `l` is `parts[l]` (`parts.len() == T::LANES`).
    #[inline]
    pub fn from_lanes(parts: &[TimeParts]) -> Self {
        assert_eq!(parts.len(), T::LANES, "one TimeParts per lane");
        TimeParts {
            body: airship_model::array_from_fn(|i| T::from_fn(|l| parts[l].body[i])),
            earth_force_n: Vec3(airship_model::array_from_fn(|i| {
                T::from_fn(|l| parts[l].earth_force_n.0[i])
            })),
        }
    }

    /// The same parts in every lane.
    #[inline(always)]
    pub fn splat(p: &TimeParts) -> Self {
        TimeParts {
            body: p.body.map(T::splat),
            earth_force_n: Vec3::splat(p.earth_force_n),
        }
    }
}

impl TimeParts {
    #[inline(always)]
    fn add(&mut self, o: &TimeParts) {
        for i in 0..6 {
            self.body[i] += o.body[i];
        }
        self.earth_force_n += o.earth_force_n;
    }
}

impl<F> Disturbance for F
where
    F: Fn(f64, &State, &Kinematics) -> Vec6,
{
    #[inline]
    fn wrench(&self, time_s: f64, state: &State, kin: &Kinematics) -> Vec6 {
        self(time_s, state, kin)
    }
}

/// A body axis of the wrench `[X, Y, Z, K, M, N]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum BodyAxis {
    /// Force along body x (forward), N.
    Surge,
    /// Force along body y (right), N.
    Sway,
    /// Force along body z (down), N.
    Heave,
    /// Moment about body x, N·m.
    Roll,
    /// Moment about body y, N·m.
    Pitch,
    /// Moment about body z, N·m.
    Yaw,
}

impl BodyAxis {
    /// The axes in wrench order.
    pub const ALL: [BodyAxis; 6] = [
        BodyAxis::Surge,
        BodyAxis::Sway,
        BodyAxis::Heave,
        BodyAxis::Roll,
        BodyAxis::Pitch,
        BodyAxis::Yaw,
    ];

    /// Position in the wrench `[X, Y, Z, K, M, N]`.
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// A disturbance as written in a scenario file. Validate with
/// [`DisturbanceModel::validate`]; turn into its hot-path form with
/// [`DisturbanceModel::build`] (or collect several into a [`DisturbanceSet`]).
///
/// In RON: `BodySinusoid(axis: Sway, amplitude: 0.2, omega_rad_s: 0.0314159, phase_rad: 0.0)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub enum DisturbanceModel {
    /// `amplitude cos(omega t + phase)` on one body axis. Cosine convention:
    /// the paper's `0.2 cos(pi t / 100)` N in sway has phase 0
    /// ([`DisturbanceModel::paper_lateral`]).
    BodySinusoid {
        /// The axis it acts on.
        axis: BodyAxis,
        /// Amplitude, N (force axes) or N·m (moment axes).
        amplitude: f64,
        /// Angular frequency, rad/s (0 gives a constant `amplitude cos(phase)`).
        omega_rad_s: f64,
        /// Phase at `t = 0`, rad.
        phase_rad: f64,
    },
    /// A constant body-frame wrench `[X, Y, Z, K, M, N]` (N, N·m).
    ConstantBody {
        /// The wrench.
        wrench: Vec6,
    },
    /// A constant force fixed in the earth (NED) frame, e.g. a steady wind
    /// load, applied at the CG: body force `R^T force_n`, no moment.
    ConstantEarthForce {
        /// `[north, east, down]`, N.
        force_n: [f64; 3],
    },
    /// Dryden turbulence (MIL-F-8785C spectra) as a force at the CG: the
    /// earth-frame force is `Rz(azimuth) diag(force_per_m_s) v_gust`,
    /// mapped to the body with `R^T` ([`Dryden`]; `force_per_m_s` is
    /// required).
    DrydenGust(#[serde(deserialize_with = "gust")] Dryden),
    /// A steady wind: air moving at a constant velocity in the earth frame.
    /// Not a force: the plant feels it through the relative velocity in
    /// its damping and added mass (`airship_model::Air`), so an undamped
    /// airship (the paper's) feels it only through its added mass (a Munk
    /// moment when the air meets it off its axis). Winds add up.
    SteadyWind {
        /// Where the air goes, `[north, east, down]`, m/s (a 3 m/s wind
        /// from the west is `[0, 3, 0]`).
        velocity_m_s: [f64; 3],
    },
    /// Dryden turbulence (MIL-F-8785C spectra) as air velocity: the
    /// earth-frame wind `Rz(azimuth) v_gust(t)` and its derivative enter
    /// the plant as [`DisturbanceModel::SteadyWind`] does ([`Dryden`]
    /// without force gains). Add a `SteadyWind` for the mean wind the
    /// turbulence rides on.
    DrydenWind(#[serde(deserialize_with = "wind")] Dryden),
}

/// Dryden turbulence (MIL-F-8785C spectra), as both its variants write it:
/// the gust velocity in gust axes `[longitudinal, lateral, vertical]` (see
/// [`crate::DrydenAxis`]) is a seeded spectral sum. The airspeed maps the
/// spatial spectrum to time (Taylor's frozen turbulence) and is a constant
/// of the model, so the gust is a function of `t` only.
///
/// In RON: `DrydenWind(sigma_m_s: (0.5, 0.5, 0.3), length_scale_m: (200.0,
/// 200.0, 50.0), airspeed_m_s: 3.0, n_components: 32, seed: 1)`; a
/// `DrydenGust` adds `force_per_m_s`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dryden {
    /// Turbulence intensities `[sigma_u, sigma_v, sigma_w]`, m/s (>= 0;
    /// 0 switches an axis off).
    pub sigma_m_s: [f64; 3],
    /// Length scales `[L_u, L_v, L_w]`, m (> 0).
    pub length_scale_m: [f64; 3],
    /// Airspeed through the turbulence, m/s (> 0).
    pub airspeed_m_s: f64,
    /// Sinusoids per axis, 1 to [`MAX_GUST_COMPONENTS`].
    pub n_components: usize,
    /// Seed of the phase table.
    pub seed: u64,
    /// A gust's force per unit gust velocity along each gust axis, N/(m/s)
    /// (>= 0), e.g. `rho S C V` for a linearised drag. A wind, which moves
    /// air, has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_per_m_s: Option<[f64; 3]>,
    /// Azimuth of the longitudinal gust axis from north towards east, rad
    /// (default 0: gust axes are north, east, down).
    #[serde(default)]
    pub azimuth_rad: f64,
}

/// A `DrydenGust`'s fields: a gust has force gains.
fn gust<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Dryden, D::Error> {
    let g = Dryden::deserialize(d)?;
    if g.force_per_m_s.is_none() {
        return Err(serde::de::Error::custom(
            "a DrydenGust acts as a force: give its force_per_m_s, N per m/s of gust along each gust axis (a DrydenWind moves the air instead)",
        ));
    }
    Ok(g)
}

/// A `DrydenWind`'s fields: a wind has no force gains.
fn wind<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Dryden, D::Error> {
    let w = Dryden::deserialize(d)?;
    if w.force_per_m_s.is_some() {
        return Err(serde::de::Error::custom(
            "a DrydenWind moves the air: it takes no force_per_m_s (a DrydenGust pushes with one)",
        ));
    }
    Ok(w)
}

impl Dryden {
    /// Checks every field, named as `variant`'s (`DrydenWind.length_scale_m[1]`).
    fn validate(&self, v: &'static str) -> Result<(), DisturbanceError> {
        for i in 0..3 {
            let s = self.sigma_m_s[i];
            check(
                s.is_finite() && s >= 0.0,
                idx(v, "sigma_m_s", i),
                s,
                "must be finite and >= 0",
            )?;
        }
        for i in 0..3 {
            let l = self.length_scale_m[i];
            check(
                l.is_finite() && l > 0.0,
                idx(v, "length_scale_m", i),
                l,
                "must be finite and > 0",
            )?;
        }
        check(
            self.airspeed_m_s.is_finite() && self.airspeed_m_s > 0.0,
            name(v, "airspeed_m_s"),
            self.airspeed_m_s,
            "must be finite and > 0",
        )?;
        check(
            (1..=MAX_GUST_COMPONENTS).contains(&self.n_components),
            name(v, "n_components"),
            self.n_components as f64,
            "must be within 1 to 4096",
        )?;
        let gust = v == "DrydenGust";
        match self.force_per_m_s {
            Some(k) if gust => {
                for (i, k) in k.iter().enumerate() {
                    check(
                        k.is_finite() && *k >= 0.0,
                        idx(v, "force_per_m_s", i),
                        *k,
                        "must be finite and >= 0",
                    )?;
                }
            }
            Some(_) => check(
                false,
                name(v, "force_per_m_s"),
                f64::NAN,
                "a wind moves the air: it takes no force gains",
            )?,
            None => check(
                !gust,
                name(v, "force_per_m_s"),
                f64::NAN,
                "a gust acts as a force: give its force gains",
            )?,
        }
        check(
            self.azimuth_rad.is_finite(),
            name(v, "azimuth_rad"),
            self.azimuth_rad,
            "must be finite",
        )
    }

    /// The spectral sum and its force (zero for a wind), built.
    fn field(&self) -> GustField {
        GustField::new(
            self.sigma_m_s,
            self.length_scale_m,
            self.airspeed_m_s,
            self.n_components,
            self.seed,
            self.force_per_m_s.unwrap_or([0.0; 3]),
            self.azimuth_rad,
        )
    }
}

fn idx(variant: &'static str, field: &'static str, i: usize) -> impl FnOnce() -> String {
    move || format!("{variant}.{field}[{i}]")
}

fn name(variant: &'static str, field: &'static str) -> impl FnOnce() -> String {
    move || format!("{variant}.{field}")
}

impl DisturbanceModel {
    /// The paper's disturbance (SPEC 5): exactly `0.2 cos(pi t / 100)` N in
    /// body sway.
    pub fn paper_lateral() -> Self {
        DisturbanceModel::BodySinusoid {
            axis: BodyAxis::Sway,
            amplitude: 0.2,
            omega_rad_s: std::f64::consts::PI / 100.0,
            phase_rad: 0.0,
        }
    }

    /// A Dryden gust with MIL-F-8785C low-altitude scales and intensities
    /// (valid for 10 ft to 1000 ft, i.e. 3.048 m to 304.8 m), from the wind
    /// speed at 20 ft `W20` (m/s):
    /// `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2` (h in ft),
    /// `sigma_w = 0.1 W20`, `sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4`.
    /// Azimuth 0; set it afterwards if the mean wind is not from the north.
    pub fn dryden_low_altitude(
        altitude_m: f64,
        wind_speed_20ft_m_s: f64,
        airspeed_m_s: f64,
        n_components: usize,
        seed: u64,
        force_per_m_s: [f64; 3],
    ) -> Result<Self, DisturbanceError> {
        const FT_M: f64 = 0.3048;
        check(
            altitude_m.is_finite() && (10.0 * FT_M..=1000.0 * FT_M).contains(&altitude_m),
            || "dryden_low_altitude.altitude_m".to_owned(),
            altitude_m,
            "must be within 3.048 m to 304.8 m (MIL-F-8785C low altitude)",
        )?;
        check(
            wind_speed_20ft_m_s.is_finite() && wind_speed_20ft_m_s >= 0.0,
            || "dryden_low_altitude.wind_speed_20ft_m_s".to_owned(),
            wind_speed_20ft_m_s,
            "must be finite and >= 0",
        )?;
        let h_ft = altitude_m / FT_M;
        let k = 0.177 + 0.000823 * h_ft;
        let l_uv_m = h_ft / k.powf(1.2) * FT_M;
        let sigma_w = 0.1 * wind_speed_20ft_m_s;
        let sigma_uv = sigma_w / k.powf(0.4);
        let model = DisturbanceModel::DrydenGust(Dryden {
            sigma_m_s: [sigma_uv, sigma_uv, sigma_w],
            length_scale_m: [l_uv_m, l_uv_m, altitude_m],
            airspeed_m_s,
            n_components,
            seed,
            force_per_m_s: Some(force_per_m_s),
            azimuth_rad: 0.0,
        });
        model.validate()?;
        Ok(model)
    }

    /// Whether it moves air (a wind) rather than push with a wrench.
    pub fn is_wind(&self) -> bool {
        matches!(
            self,
            DisturbanceModel::SteadyWind { .. } | DisturbanceModel::DrydenWind(_)
        )
    }

    /// The variant's name as written in a scenario file.
    pub fn variant_name(&self) -> &'static str {
        match self {
            DisturbanceModel::BodySinusoid { .. } => "BodySinusoid",
            DisturbanceModel::ConstantBody { .. } => "ConstantBody",
            DisturbanceModel::ConstantEarthForce { .. } => "ConstantEarthForce",
            DisturbanceModel::DrydenGust(_) => "DrydenGust",
            DisturbanceModel::SteadyWind { .. } => "SteadyWind",
            DisturbanceModel::DrydenWind(_) => "DrydenWind",
        }
    }

    /// Checks every field, naming the first one out of range
    /// (`DrydenGust.length_scale_m[1]`). Written as positive containment, so
    /// NaN never passes.
    pub fn validate(&self) -> Result<(), DisturbanceError> {
        const FINITE: &str = "must be finite";
        let v = self.variant_name();
        match self {
            DisturbanceModel::BodySinusoid {
                amplitude,
                omega_rad_s,
                phase_rad,
                ..
            } => {
                check(
                    amplitude.is_finite(),
                    name(v, "amplitude"),
                    *amplitude,
                    FINITE,
                )?;
                check(
                    omega_rad_s.is_finite(),
                    name(v, "omega_rad_s"),
                    *omega_rad_s,
                    FINITE,
                )?;
                check(
                    phase_rad.is_finite(),
                    name(v, "phase_rad"),
                    *phase_rad,
                    FINITE,
                )?;
            }
            DisturbanceModel::ConstantBody { wrench } => {
                for (i, w) in wrench.iter().enumerate() {
                    check(w.is_finite(), idx(v, "wrench", i), *w, FINITE)?;
                }
            }
            DisturbanceModel::ConstantEarthForce { force_n } => {
                for (i, f) in force_n.iter().enumerate() {
                    check(f.is_finite(), idx(v, "force_n", i), *f, FINITE)?;
                }
            }
            DisturbanceModel::SteadyWind { velocity_m_s } => {
                for (i, w) in velocity_m_s.iter().enumerate() {
                    check(w.is_finite(), idx(v, "velocity_m_s", i), *w, FINITE)?;
                }
            }
            DisturbanceModel::DrydenGust(g) | DisturbanceModel::DrydenWind(g) => g.validate(v)?,
        }
        Ok(())
    }

    /// Validates and precomputes the hot-path form (the gust's frequency and
    /// phase tables; the only allocation and the only random draws happen
    /// here).
    pub fn build(&self) -> Result<BuiltDisturbance, DisturbanceError> {
        self.validate()?;
        Ok(match *self {
            DisturbanceModel::BodySinusoid {
                axis,
                amplitude,
                omega_rad_s,
                phase_rad,
            } => BuiltDisturbance::BodySinusoid {
                axis,
                amplitude,
                omega_rad_s,
                phase_rad,
            },
            DisturbanceModel::ConstantBody { wrench } => BuiltDisturbance::ConstantBody { wrench },
            DisturbanceModel::ConstantEarthForce { force_n } => {
                BuiltDisturbance::ConstantEarthForce {
                    force_n: Vec3(force_n),
                }
            }
            DisturbanceModel::DrydenGust(g) => BuiltDisturbance::DrydenGust(g.field()),
            DisturbanceModel::SteadyWind { velocity_m_s } => BuiltDisturbance::SteadyWind {
                velocity_m_s: Vec3(velocity_m_s),
            },
            DisturbanceModel::DrydenWind(w) => {
                BuiltDisturbance::DrydenWind(WindField::new(w.field()))
            }
        })
    }

    /// This model for Monte Carlo sample `sample_index`: a gust gets its own
    /// seed derived from `(seed, sample_index)` only (so each sample sees an
    /// independent realisation, reproducibly); every other model is returned
    /// unchanged.
    pub fn for_sample(&self, sample_index: u64) -> Self {
        let mut out = self.clone();
        if let DisturbanceModel::DrydenGust(d) | DisturbanceModel::DrydenWind(d) = &mut out {
            d.seed = derive_seed(d.seed, DOMAIN_GUST_SAMPLE, sample_index);
        }
        out
    }
}

/// A validated disturbance in its hot-path form: no allocation and no random
/// draw per call. Get one from [`DisturbanceModel::build`].
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum BuiltDisturbance {
    /// `amplitude cos(omega t + phase)` on one body axis.
    BodySinusoid {
        /// The axis.
        axis: BodyAxis,
        /// N or N·m.
        amplitude: f64,
        /// rad/s.
        omega_rad_s: f64,
        /// rad.
        phase_rad: f64,
    },
    /// A constant body wrench (N, N·m).
    ConstantBody {
        /// The wrench.
        wrench: Vec6,
    },
    /// A constant earth-frame force at the CG (N).
    ConstantEarthForce {
        /// `[north, east, down]`, N.
        force_n: Vec3,
    },
    /// A Dryden gust force at the CG.
    DrydenGust(GustField),
    /// A steady wind (m/s, earth frame): no wrench, air.
    SteadyWind {
        /// `[north, east, down]`, m/s.
        velocity_m_s: Vec3,
    },
    /// Dryden turbulence as wind: no wrench, air.
    DrydenWind(WindField),
}

impl BuiltDisturbance {
    /// The air it moves (earth frame), for the wind models; `None` for a
    /// wrench.
    #[inline]
    fn wind(&self, time_s: f64) -> Option<Air> {
        match self {
            BuiltDisturbance::SteadyWind { velocity_m_s } => Some(Air {
                velocity_m_s: *velocity_m_s,
                acceleration_m_s2: Vec3::ZERO,
            }),
            BuiltDisturbance::DrydenWind(w) => {
                let (velocity_m_s, acceleration_m_s2) = w.at(time_s);
                Some(Air {
                    velocity_m_s,
                    acceleration_m_s2,
                })
            }
            _ => None,
        }
    }

    /// A wind that moves no air at all (zero velocity, or zero
    /// intensities): the set leaves it out, so still air flies the bits
    /// of no wind.
    fn is_still_wind(&self) -> bool {
        match self {
            BuiltDisturbance::SteadyWind { velocity_m_s } => velocity_m_s.0 == [0.0; 3],
            BuiltDisturbance::DrydenWind(w) => DrydenAxis::ALL
                .iter()
                .all(|&a| w.gust().amplitude_m_s(a) == 0.0),
            _ => false,
        }
    }
}

#[inline(always)]
fn force_only(f: Vec3) -> Vec6 {
    [f.0[0], f.0[1], f.0[2], 0.0, 0.0, 0.0]
}

impl Disturbance for BuiltDisturbance {
    #[inline]
    fn wrench(&self, time_s: f64, _state: &State, kin: &Kinematics) -> Vec6 {
        match self {
            BuiltDisturbance::BodySinusoid {
                axis,
                amplitude,
                omega_rad_s,
                phase_rad,
            } => {
                let mut w = [0.0; 6];
                w[axis.index()] = amplitude * sinusoid_cos(omega_rad_s * time_s + phase_rad);
                w
            }
            BuiltDisturbance::ConstantBody { wrench } => *wrench,
            BuiltDisturbance::ConstantEarthForce { force_n } => {
                force_only(kin.r.tr_mul_vec(*force_n))
            }
            BuiltDisturbance::DrydenGust(g) => {
                force_only(kin.r.tr_mul_vec(g.force_earth_n(time_s)))
            }
            BuiltDisturbance::SteadyWind { .. } | BuiltDisturbance::DrydenWind(_) => [0.0; 6],
        }
    }

    #[inline]
    fn air(&self, time_s: f64) -> Option<Air> {
        self.wind(time_s)
    }

    #[inline]
    fn time_parts(&self, time_s: f64) -> Option<TimeParts> {
        let mut p = TimeParts::default();
        match self {
            BuiltDisturbance::BodySinusoid {
                axis,
                amplitude,
                omega_rad_s,
                phase_rad,
            } => p.body[axis.index()] = amplitude * sinusoid_cos(omega_rad_s * time_s + phase_rad),
            BuiltDisturbance::ConstantBody { wrench } => p.body = *wrench,
            BuiltDisturbance::ConstantEarthForce { force_n } => p.earth_force_n = *force_n,
            BuiltDisturbance::DrydenGust(g) => p.earth_force_n = g.force_earth_n(time_s),
            BuiltDisturbance::SteadyWind { .. } | BuiltDisturbance::DrydenWind(_) => {}
        }
        Some(p)
    }
}

/// `cos` of a sinusoid's phase, by `lanes::sin_cos` (within an ulp of the
/// library, and cheaper): one function for `wrench` and `time_parts`, so
/// both give the same bits.
#[inline(always)]
fn sinusoid_cos(phase_rad: f64) -> f64 {
    Real::sin_cos(phase_rad).1
}

/// A user-supplied disturbance in a [`DisturbanceSet`].
pub type CustomDisturbance = Arc<dyn Disturbance + Send + Sync>;

/// The sum of any number of disturbances: the total `tau_dist` added to the
/// control wrench. `Send + Sync` (shared across worker threads) and cheap to
/// clone (custom members are reference-counted).
///
/// On the hot path constant members are pre-summed (one body wrench, one
/// earth force), the rest dispatch through an enum; user members
/// ([`DisturbanceSet::with_custom`]) go through `dyn`.
#[derive(Clone, Default)]
pub struct DisturbanceSet {
    constant_body: Vec6,
    constant_earth_n: Vec3,
    has_earth: bool,
    members: Vec<BuiltDisturbance>,
    /// The steady winds' sum, if any moves air (still ones are left
    /// out), and the Dryden winds that move air: a call adds the steady
    /// sum first (one add, whatever their number).
    steady_wind_m_s: Option<Vec3>,
    dryden_winds: Vec<WindField>,
    custom: Vec<CustomDisturbance>,
    count: usize,
}

impl fmt::Debug for DisturbanceSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("DisturbanceSet")
            .field("constant_body", &self.constant_body)
            .field("constant_earth_n", &self.constant_earth_n)
            .field("members", &self.members)
            .field("steady_wind_m_s", &self.steady_wind_m_s)
            .field("dryden_winds", &self.dryden_winds)
            .field("custom", &self.custom.len())
            .finish()
    }
}

impl DisturbanceSet {
    /// No disturbance: the wrench is zero.
    pub fn none() -> Self {
        Self::default()
    }

    /// The paper's scenario: [`DisturbanceModel::paper_lateral`] alone.
    pub fn paper() -> Self {
        let mut s = Self::none();
        s.push_built(
            DisturbanceModel::paper_lateral()
                .build()
                .expect("the paper's disturbance is valid"),
        );
        s
    }

    /// Validates and builds every model. An error names the member by its
    /// position (`[2].DrydenGust.sigma_m_s[0]`).
    pub fn from_models(models: &[DisturbanceModel]) -> Result<Self, DisturbanceError> {
        let mut s = Self::none();
        for (i, m) in models.iter().enumerate() {
            let built = m.build().map_err(|e| match e {
                DisturbanceError::InvalidParam {
                    field,
                    value,
                    reason,
                } => DisturbanceError::InvalidParam {
                    field: format!("[{i}].{field}"),
                    value,
                    reason,
                },
                other => other,
            })?;
            s.push_built(built);
        }
        Ok(s)
    }

    /// Adds a built member.
    pub fn push_built(&mut self, d: BuiltDisturbance) {
        self.count += 1;
        match d {
            BuiltDisturbance::ConstantBody { wrench } => {
                for (a, b) in self.constant_body.iter_mut().zip(wrench) {
                    *a += b;
                }
            }
            BuiltDisturbance::ConstantEarthForce { force_n } => {
                self.constant_earth_n += force_n;
                self.has_earth = true;
            }
            w if w.is_still_wind() => {}
            BuiltDisturbance::SteadyWind { velocity_m_s } => {
                *self.steady_wind_m_s.get_or_insert(Vec3::ZERO) += velocity_m_s;
            }
            BuiltDisturbance::DrydenWind(f) => self.dryden_winds.push(f),
            other => self.members.push(other),
        }
    }

    /// Tabulates the members' Dryden winds over `[0, t_end_s]`
    /// ([`WindField::tabulate`]): the same bits, at a cost per call that
    /// does not grow with their number of sinusoids. The runner does it
    /// for a scenario's horizon.
    pub fn tabulate(&mut self, t_end_s: f64) {
        for f in &mut self.dryden_winds {
            f.tabulate(t_end_s);
        }
    }

    /// Whether any member may move air: a wind that is not still, or a
    /// custom member (those are asked at each call).
    pub fn has_wind(&self) -> bool {
        self.steady_wind_m_s.is_some() || !self.dryden_winds.is_empty() || !self.custom.is_empty()
    }

    /// Adds a user-defined disturbance (any `Disturbance + Send + Sync`,
    /// closures included).
    pub fn with_custom(mut self, d: impl Disturbance + Send + Sync + 'static) -> Self {
        self.count += 1;
        self.custom.push(Arc::new(d));
        self
    }

    /// Number of members added (built and custom).
    pub fn len(&self) -> usize {
        self.count
    }

    /// True when nothing was added (the wrench is identically zero).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
}

impl Disturbance for DisturbanceSet {
    #[inline]
    fn wrench(&self, time_s: f64, state: &State, kin: &Kinematics) -> Vec6 {
        let mut w = self.constant_body;
        if self.has_earth {
            let f = kin.r.tr_mul_vec(self.constant_earth_n);
            for i in 0..3 {
                w[i] += f.0[i];
            }
        }
        for m in &self.members {
            let d = m.wrench(time_s, state, kin);
            for i in 0..6 {
                w[i] += d[i];
            }
        }
        for c in &self.custom {
            let d = c.wrench(time_s, state, kin);
            for i in 0..6 {
                w[i] += d[i];
            }
        }
        w
    }

    /// `Some` unless a custom member is state-dependent (custom members
    /// are asked too).
    #[inline]
    fn time_parts(&self, time_s: f64) -> Option<TimeParts> {
        let mut p = TimeParts {
            body: self.constant_body,
            earth_force_n: self.constant_earth_n,
        };
        for m in &self.members {
            p.add(&m.time_parts(time_s)?);
        }
        for c in &self.custom {
            p.add(&c.time_parts(time_s)?);
        }
        Some(p)
    }

    /// The sum of the members' winds, `None` when none moves air.
    #[inline]
    fn air(&self, time_s: f64) -> Option<Air> {
        if !self.has_wind() {
            return None;
        }
        self.wind_at(time_s)
    }
}

impl DisturbanceSet {
    /// [`Disturbance::air`] of a set that has wind. Out of line, so that
    /// the run loop inlines only the still-air test: inlined, the sum
    /// changed the code generated for the whole loop, and a batch in still
    /// air ran 10 % slower (measured).
    #[inline(never)]
    fn wind_at(&self, time_s: f64) -> Option<Air> {
        let mut sum = Air::default();
        let mut any = false;
        if let Some(v) = self.steady_wind_m_s {
            sum.velocity_m_s += v;
            any = true;
        }
        for w in &self.dryden_winds {
            let (v, a) = w.at(time_s);
            sum.velocity_m_s += v;
            sum.acceleration_m_s2 += a;
            any = true;
        }
        let mut add = |a: Air| {
            sum.velocity_m_s += a.velocity_m_s;
            sum.acceleration_m_s2 += a.acceleration_m_s2;
            any = true;
        };
        for c in &self.custom {
            if let Some(a) = c.air(time_s) {
                add(a);
            }
        }
        any.then_some(sum)
    }
}
