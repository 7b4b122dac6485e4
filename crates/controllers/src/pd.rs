//! A PD with model feed-forward (computed torque): the nominal model's
//! inverse dynamics along the reference, with proportional and derivative
//! feedback on the tracking error. The classic baseline of nonlinear
//! tracking control (Slotine & Li, *Applied Nonlinear Control*, 1991,
//! section 9.1), and the smallest law of this crate: everything the
//! toolkit needs of a law is in this file.

use airship_model::{Airship, Dynamics, F64x, Kinematics, Real, State, Vec6};
use serde::{Deserialize, Serialize};

use crate::{
    ControlError, ControlOutput, Controller, GROUP_LANES, Gain, Lanes, LawParams, RefSample,
    tracking_error,
};

/// Scenario-file form: `Pd(kp: (0.04, 0.04, 0.04, 1, 1, 1), kd: (0.4, 0.4,
/// 0.4, 2, 2, 2))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdParams {
    /// Proportional gains `kp_i > 0`, 1/s², `eta` order.
    pub kp: Vec6,
    /// Derivative gains `kd_i > 0`, 1/s, `eta` order.
    pub kd: Vec6,
}

impl PdParams {
    /// Critically damped gains on every axis: a 10 s time constant on
    /// position, 1 s on attitude (`kp = w²`, `kd = 2 w`).
    pub fn example() -> Self {
        let w = [0.1, 0.1, 0.1, 1.0, 1.0, 1.0];
        PdParams {
            kp: w.map(|w| w * w),
            kd: w.map(|w| 2.0 * w),
        }
    }
}

/// `u = M_eta (eta_d_ddot - kd e_dot - kp e) + N_eta eta_dot + G_eta` on the
/// nominal model: on it, each axis' error obeys `e'' + kd e' + kp e = 0`.
/// `s` reports `e_dot + (kp / kd) e`, zero on the error's slow line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pd<T: Real = f64> {
    params: PdParams,
    nominal: Airship,
    nominal_dynamics: Dynamics<T>,
}

impl LawParams for PdParams {
    type Law = Pd;
    const GAINS: &'static [Gain<Self>] = &[
        Gain::position("kp_pos", |p| &mut p.kp),
        Gain::attitude("kp_att", |p| &mut p.kp),
        Gain::position("kd_pos", |p| &mut p.kd),
        Gain::attitude("kd_att", |p| &mut p.kd),
    ];

    fn build(&self, nominal: Airship) -> Result<Pd, ControlError> {
        const KP: [&str; 6] = ["kp[0]", "kp[1]", "kp[2]", "kp[3]", "kp[4]", "kp[5]"];
        const KD: [&str; 6] = ["kd[0]", "kd[1]", "kd[2]", "kd[3]", "kd[4]", "kd[5]"];
        for i in 0..6 {
            crate::error::positive("Pd", KP[i], self.kp[i])?;
            crate::error::positive("Pd", KD[i], self.kd[i])?;
        }
        Ok(Pd {
            params: *self,
            nominal,
            nominal_dynamics: *nominal.dynamics(),
        })
    }
}

impl Lanes for Pd {
    type Group = Pd<F64x<GROUP_LANES>>;

    fn group(&self) -> Self::Group {
        Pd {
            params: self.params,
            nominal: self.nominal,
            nominal_dynamics: Dynamics::splat(&self.nominal),
        }
    }
}

impl<T: Real> Controller<T> for Pd<T> {
    #[inline(always)]
    fn control(
        &mut self,
        _time_s: f64,
        state: &State<T>,
        kin: &Kinematics<T>,
        r: &RefSample,
    ) -> ControlOutput<T> {
        let (e, e_dot) = tracking_error(state, kin, r);
        let (kp, kd) = (self.params.kp, self.params.kd);
        let a_des: Vec6<T> = airship_model::array_from_fn(|i| {
            T::splat(r.eta_d_ddot[i]) - e_dot[i] * kd[i] - e[i] * kp[i]
        });
        ControlOutput {
            u: self
                .nominal_dynamics
                .earth_inverse_dynamics(state, kin, &a_des),
            s: airship_model::array_from_fn(|i| e_dot[i] + e[i] * (kp[i] / kd[i])),
            guard_active: Default::default(),
            disturbance: [T::zero(); 6],
        }
    }
}
