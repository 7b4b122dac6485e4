//! The cascaded PID of open-source blimp autopilots: the baseline a user
//! would otherwise fly.
//!
//! Modelled on ArduPilot's position controllers (`AC_PosControl`, and
//! `Blimp/Loiter.cpp` with `libraries/AC_PID`): a position loop that asks
//! for a velocity, around a velocity loop (PID, the integrator limited and,
//! while the output saturates, allowed only to shrink; the derivative
//! low-pass filtered, the output limited). Here on all six axes of `eta`,
//! in the earth frame, with no model of the airship:
//!
//! ```text
//! v_t = eta_d_dot + clamp(-pos_p e, ±vel_max)        position loop
//! err = v_t - eta_dot                                velocity error
//! out = vel_p err + I + D
//! I  <- clamp(I + vel_i err dt, ±i_max), while |out| > out_max only if it shrinks I
//! D  <- D + alpha (vel_d (err - err_prev) / dt - D),  alpha = dt / (dt + 1 / (2 pi d_filter_hz))
//! u   = clamp(vel_p err + I + D, ±out_max)
//! ```
//!
//! Where it differs from Blimp's Loiter: the reference velocity is fed
//! forward (as `AC_PosControl` does) and only the correction is limited;
//! the position loop is a P; the loops run in the earth frame, not the
//! body's; angles are not wrapped (as for every law here: the references
//! stay far from ±pi). `d_filter_hz = 0` means no filter, as AC_PID's `FLTD`.
//!
//! It is a sampled law ([`Controller::is_sampled`]): each call is one
//! update, `dt` the time since the previous call (the first call has
//! `dt = 0`: no integration, no derivative). The runner calls it once per
//! control period: with `ZohRk4`, its period; with `Rk4`, every step
//! (scenarios refuse that, so that its rate is written down). Its `s` is
//! `-err`, positive where the airship is ahead of where the position loop
//! wants it, as `lambda e + e_dot` of the sliding-mode laws.

use airship_model::{Kinematics, Real, State, Vec6};
use serde::{Deserialize, Serialize};

use crate::{ControlError, ControlOutput, Controller, RefSample, tracking_error};

/// Scenario-file form:
/// `Pid(pos_p: (...), vel_max: (...), vel_p: (...), vel_i: (...), vel_d: (...), i_max: (...), d_filter_hz: (...), out_max: (...))`,
/// each a value per axis of `eta` (x, y, z in m; roll, pitch, yaw in rad).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidParams {
    /// Position loop gain, 1/s: the velocity asked for per unit of error.
    /// `>= 0`.
    pub pos_p: Vec6,
    /// Largest correction velocity the position loop asks for, m/s or
    /// rad/s. `> 0`.
    pub vel_max: Vec6,
    /// Velocity loop proportional gain, N/(m/s) or N·m/(rad/s). `>= 0`.
    pub vel_p: Vec6,
    /// Velocity loop integral gain, N/m or N·m/rad. `>= 0`.
    pub vel_i: Vec6,
    /// Velocity loop derivative gain, N/(m/s²) or N·m/(rad/s²). `>= 0`.
    pub vel_d: Vec6,
    /// Integrator limit, N or N·m (`IMAX`). `>= 0`.
    pub i_max: Vec6,
    /// Cutoff of the first-order filter on the derivative, Hz (`FLTD`);
    /// `0`: no filter. `>= 0`.
    pub d_filter_hz: Vec6,
    /// Output limit, N or N·m. `> 0`.
    pub out_max: Vec6,
}

impl PidParams {
    /// Gains for the paper's airship, tuned by hand on its scenario with a
    /// 0.01 s hold (`ZohRk4(control_dt_s: 0.01)`): from the paper's
    /// initial error of 70 m, position within 1.1 cm of the reference
    /// and yaw within 0.01 rad after 100 s. The attitude loops are stiff
    /// and integrate fast: the hull's Munk moment `(m_v - m_u) u v` is a
    /// large, slowly varying yaw torque.
    pub fn example() -> Self {
        PidParams {
            pos_p: [0.4, 0.4, 0.4, 1.0, 1.0, 1.0],
            vel_max: [2.0, 2.0, 1.0, 0.3, 0.3, 0.3],
            vel_p: [10.0, 10.0, 10.0, 100.0, 100.0, 100.0],
            vel_i: [5.0, 5.0, 5.0, 50.0, 50.0, 50.0],
            vel_d: [0.0; 6],
            i_max: [20.0, 20.0, 20.0, 50.0, 50.0, 50.0],
            d_filter_hz: [5.0; 6],
            out_max: [20.0, 20.0, 20.0, 50.0, 50.0, 50.0],
        }
    }

    /// Validates the gains and builds the law.
    pub fn build(&self) -> Result<Pid, ControlError> {
        fn each(
            name: [&'static str; 6],
            v: &Vec6,
            ok: fn(f64) -> bool,
            reason: &'static str,
        ) -> Result<(), ControlError> {
            for i in 0..6 {
                if !ok(v[i]) {
                    return Err(ControlError::InvalidParam {
                        controller: "Pid",
                        field: name[i],
                        value: v[i],
                        reason,
                    });
                }
            }
            Ok(())
        }
        macro_rules! fields {
            ($f:literal) => {
                [
                    concat!($f, "[0]"),
                    concat!($f, "[1]"),
                    concat!($f, "[2]"),
                    concat!($f, "[3]"),
                    concat!($f, "[4]"),
                    concat!($f, "[5]"),
                ]
            };
        }
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let (ge0, gt0) = ("must be finite and >= 0", "must be finite and > 0");
        each(fields!("pos_p"), &self.pos_p, nonneg, ge0)?;
        each(fields!("vel_max"), &self.vel_max, pos, gt0)?;
        each(fields!("vel_p"), &self.vel_p, nonneg, ge0)?;
        each(fields!("vel_i"), &self.vel_i, nonneg, ge0)?;
        each(fields!("vel_d"), &self.vel_d, nonneg, ge0)?;
        each(fields!("i_max"), &self.i_max, nonneg, ge0)?;
        each(fields!("d_filter_hz"), &self.d_filter_hz, nonneg, ge0)?;
        each(fields!("out_max"), &self.out_max, pos, gt0)?;
        Ok(Pid {
            p: *self,
            state: PidState::default(),
        })
    }
}

/// What the PID carries from one update to the next, per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidState<T: Real = f64> {
    /// The integrator, N or N·m.
    pub integrator: Vec6<T>,
    /// The filtered derivative term, N or N·m.
    pub derivative: Vec6<T>,
    /// The velocity error of the previous update.
    pub last_error: Vec6<T>,
    /// The time of the previous update, s (`None`: none yet).
    pub last_time_s: Option<f64>,
}

impl<T: Real> Default for PidState<T> {
    fn default() -> Self {
        PidState {
            integrator: [T::zero(); 6],
            derivative: [T::zero(); 6],
            last_error: [T::zero(); 6],
            last_time_s: None,
        }
    }
}

/// The cascaded PID ([module docs](self)).
///
/// `Pid<F64x<N>>` ([`Pid::lanes`]) flies `N` samples at once, each lane
/// with the bits `Pid` gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pid<T: Real = f64> {
    p: PidParams,
    state: PidState<T>,
}

impl<T: Real> Pid<T> {
    /// The law for `T::LANES` samples in lock-step (the same gains in
    /// every lane, each lane its own state, starting afresh).
    pub fn lanes(law: &Pid) -> Self {
        Pid {
            p: law.p,
            state: PidState::default(),
        }
    }

    /// The gains.
    pub fn params(&self) -> &PidParams {
        &self.p
    }

    /// The state carried to the next update.
    pub fn state(&self) -> &PidState<T> {
        &self.state
    }
}

/// `v` within `±limit`; a non-finite `v` stays as it is (`max`/`min`
/// alone would turn a NaN into a limit, and hide a diverged lane from the
/// runner's check of `u`).
fn clamp<T: Real>(v: T, limit: f64) -> T {
    let c = v.max(T::splat(-limit)).min(T::splat(limit));
    T::select(v.is_finite(), c, v)
}

impl<T: Real> Controller<T> for Pid<T> {
    #[inline(always)]
    fn control(
        &mut self,
        time_s: f64,
        state: &State<T>,
        kin: &Kinematics<T>,
        r: &RefSample,
    ) -> ControlOutput<T> {
        let (e, e_dot) = tracking_error(state, kin, r);
        let p = &self.p;
        let st = &mut self.state;
        let dt = st.last_time_s.map_or(0.0, |t0| time_s - t0);
        // v_t - eta_dot = (eta_d_dot + clamp(-pos_p e)) - eta_dot.
        let err: Vec6<T> =
            airship_model::array_from_fn(|i| clamp(e[i] * (-p.pos_p[i]), p.vel_max[i]) - e_dot[i]);
        let mut u = [T::zero(); 6];
        for i in 0..6 {
            if dt > 0.0 {
                let f = p.d_filter_hz[i];
                let alpha = if f > 0.0 {
                    dt / (dt + 1.0 / (2.0 * std::f64::consts::PI * f))
                } else {
                    1.0
                };
                let raw = (err[i] - st.last_error[i]) * (p.vel_d[i] / dt);
                st.derivative[i] += (raw - st.derivative[i]) * alpha;
                // AC_PID's limit: while the output saturates, the
                // integrator may only shrink.
                let out = err[i] * p.vel_p[i] + st.integrator[i] + st.derivative[i];
                let saturated = out.abs().gt(T::splat(p.out_max[i]));
                let shrinks = (st.integrator[i] * err[i]).lt(T::zero());
                let stepped = clamp(st.integrator[i] + err[i] * (p.vel_i[i] * dt), p.i_max[i]);
                st.integrator[i] = T::select(!saturated | shrinks, stepped, st.integrator[i]);
            }
            u[i] = clamp(
                err[i] * p.vel_p[i] + st.integrator[i] + st.derivative[i],
                p.out_max[i],
            );
        }
        st.last_error = err;
        st.last_time_s = Some(time_s);
        ControlOutput {
            u,
            // Positive where the airship is ahead of where the position
            // loop wants it, as the sliding variables of the other laws.
            s: err.map(|v| -v),
            guard_active: Default::default(),
            disturbance: [T::zero(); 6],
        }
    }

    fn reset(&mut self) {
        self.state = PidState::default();
    }

    /// One call is one control period's update (its integrator and
    /// derivative advance by the time since the last call).
    fn is_sampled(&self) -> bool {
        true
    }
}

/// A sampled law that needs no model: the nominal airship is not used.
impl crate::LawParams for PidParams {
    type Law = Pid;
    const GAINS: &'static [crate::Gain<Self>] = &[
        crate::Gain::position("pos_p_pos", |p| &mut p.pos_p),
        crate::Gain::attitude("pos_p_att", |p| &mut p.pos_p),
        crate::Gain::position("vel_p_pos", |p| &mut p.vel_p),
        crate::Gain::attitude("vel_p_att", |p| &mut p.vel_p),
        crate::Gain::position("vel_i_pos", |p| &mut p.vel_i),
        crate::Gain::attitude("vel_i_att", |p| &mut p.vel_i),
        crate::Gain::position("vel_d_pos", |p| &mut p.vel_d),
        crate::Gain::attitude("vel_d_att", |p| &mut p.vel_d),
    ];

    fn build(&self, _nominal: airship_model::Airship) -> Result<Pid, ControlError> {
        PidParams::build(self)
    }
}

impl crate::Lanes for Pid {
    type Group = Pid<airship_model::F64x<{ crate::GROUP_LANES }>>;

    fn group(&self) -> Self::Group {
        Pid::lanes(self)
    }
}
