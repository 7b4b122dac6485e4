//! The `Plant` trait: what an integrator needs from a rigid-body model.

use crate::linalg::Vec6;
use crate::{Airship, Kinematics, State};

/// A 6-DOF vehicle whose state is `(eta, V)`: the one thing an integrator
/// asks of it is the state derivative under a body wrench.
///
/// The caller evaluates [`Kinematics`] once per stage and passes it in, so
/// the plant and the controller share one set of trigonometry.
pub trait Plant {
    /// Number of scalar states.
    const STATE_DIM: usize = 12;

    /// `d/dt (eta, V)` at `state` under the total body wrench `tau`
    /// (N, N·m: control plus disturbance), with `kin` evaluated at
    /// `state.eta`.
    fn derivative(&self, state: &State, kin: &Kinematics, tau: &Vec6) -> State;
}

impl Plant for Airship {
    #[inline(always)]
    fn derivative(&self, state: &State, kin: &Kinematics, tau: &Vec6) -> State {
        State {
            eta: kin.eta_dot(&state.nu),
            nu: self.body_acceleration(state, kin, tau),
        }
    }
}
