//! The `Plant` trait: what an integrator needs from a rigid-body model.

use lanes::Real;

use crate::linalg::Vec6;
use crate::{Air, Airship, Dynamics, Kinematics, State};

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

    /// Whether [`Plant::derivative_in_air`] models moving air. The run
    /// loop refuses wind for a plant that says no (the default), rather
    /// than fly it in still air.
    fn models_air(&self) -> bool {
        false
    }

    /// `d/dt (eta, V)` in air moving as `air` (earth frame, uniform over
    /// the hull). The default is the still-air [`Plant::derivative`], never
    /// called by the run loop unless [`Plant::models_air`] says yes.
    fn derivative_in_air(
        &self,
        state: &State<T>,
        kin: &Kinematics<T>,
        tau: &Vec6<T>,
        air: &Air<T>,
    ) -> State<T> {
        let _ = air;
        self.derivative(state, kin, tau)
    }
}

impl Plant for Airship {
    #[inline(always)]
    fn derivative(&self, state: &State, kin: &Kinematics, tau: &Vec6) -> State {
        self.dynamics().derivative(state, kin, tau)
    }

    fn models_air(&self) -> bool {
        true
    }

    #[inline(always)]
    fn derivative_in_air(&self, state: &State, kin: &Kinematics, tau: &Vec6, air: &Air) -> State {
        self.dynamics().derivative_in_air(state, kin, tau, air)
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

    fn models_air(&self) -> bool {
        true
    }

    #[inline(always)]
    fn derivative_in_air(
        &self,
        state: &State<T>,
        kin: &Kinematics<T>,
        tau: &Vec6<T>,
        air: &Air<T>,
    ) -> State<T> {
        State {
            eta: kin.eta_dot(&state.nu),
            nu: self.body_acceleration_in_air(state, kin, tau, air),
        }
    }
}
