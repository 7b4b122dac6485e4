//! The `Plant` trait: what an integrator needs from a rigid-body model.

use lanes::Real;

use crate::linalg::Vec6;
use crate::{Airship, Dynamics, Kinematics, State};

/// A 6-DOF vehicle whose state is `(eta, V)`: the one thing an integrator
/// asks of it is the state derivative under a body wrench.
///
/// The caller evaluates [`Kinematics`] once per stage and passes it in, so
/// the plant and the controller share one set of trigonometry. `T` is
/// `f64`, or a lane vector for a plant that integrates one sample per lane.
pub trait Plant<T: Real = f64> {
    /// Number of scalar states.
    const STATE_DIM: usize = 12;

    /// `d/dt (eta, V)` at `state` under the total body wrench `tau`
    /// (N, N·m: control plus disturbance), with `kin` evaluated at
    /// `state.eta`.
    fn derivative(&self, state: &State<T>, kin: &Kinematics<T>, tau: &Vec6<T>) -> State<T>;
}

impl Plant for Airship {
    #[inline(always)]
    fn derivative(&self, state: &State, kin: &Kinematics, tau: &Vec6) -> State {
        self.dynamics().derivative(state, kin, tau)
    }
}

impl<T: Real> Plant<T> for Dynamics<T> {
    #[inline(always)]
    fn derivative(&self, state: &State<T>, kin: &Kinematics<T>, tau: &Vec6<T>) -> State<T> {
        State {
            eta: kin.eta_dot(&state.nu),
            nu: self.body_acceleration(state, kin, tau),
        }
    }
}
