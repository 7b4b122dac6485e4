//! Open-loop flight: a plant flown by a logged input sequence, as a
//! flight log is replayed to see how far a model drifts from it (SPEC 10.4).
//! No law, no reference: the loop core owns it because it owns the
//! integrator.

use airship_model::{Air, Kinematics, ModelError, Plant, State, Vec3, Vec6};

use crate::fixed_step::rk4_combine;

/// One classic RK4 step of `plant` under the body wrench `tau` held over
/// the step (a zero-order hold, as a logged input is), of `h` seconds.
pub fn rk4_step<P: Plant>(plant: &P, x: &State, tau: &Vec6, h: f64) -> Result<State, ModelError> {
    let f = |s: &State| -> Result<State, ModelError> {
        if let Some((name, value)) = s.first_non_finite() {
            return Err(ModelError::NonFiniteState { name, value });
        }
        let kin = Kinematics::new(&s.eta)?;
        Ok(plant.derivative(s, &kin, tau))
    };
    let k1 = f(x)?;
    let k2 = f(&x.add_scaled(0.5 * h, &k1))?;
    let k3 = f(&x.add_scaled(0.5 * h, &k2))?;
    let k4 = f(&x.add_scaled(h, &k3))?;
    Ok(rk4_combine(x, h, &k1, &k2, &k3, &k4))
}

/// A plant in air moving at a steady velocity: its
/// [`Plant::derivative_in_air`] stands as its derivative, so that a replay
/// (or any integrator) flies it in that wind. Still air (a zero velocity)
/// is the plant's own derivative, bit for bit. A plant that does not
/// model air ([`Plant::models_air`], which this passes on) would fly
/// still air in it: check that before wrapping one.
#[derive(Clone, Copy, Debug)]
pub struct InSteadyAir<'a, P> {
    /// The plant.
    pub plant: &'a P,
    /// The air's velocity, m/s, earth frame `[north, east, down]`.
    pub wind_m_s: [f64; 3],
}

impl<P: Plant> Plant for InSteadyAir<'_, P> {
    #[inline(always)]
    fn derivative(&self, state: &State, kin: &Kinematics, tau: &Vec6) -> State {
        if self.wind_m_s == [0.0; 3] {
            return self.plant.derivative(state, kin, tau);
        }
        let air = Air {
            velocity_m_s: Vec3(self.wind_m_s),
            acceleration_m_s2: Vec3([0.0; 3]),
        };
        self.plant.derivative_in_air(state, kin, tau, &air)
    }

    fn models_air(&self) -> bool {
        self.plant.models_air()
    }
}

/// A replayed flight: the state at every time of the log that was reached.
#[derive(Clone, Debug, PartialEq)]
pub struct Replayed {
    /// `states[k]` is the state at `times_s[k]` (`states[0]` the start).
    pub states: Vec<State>,
    /// Why the replay stopped before the last time, if it did (a pitch of
    /// ±90°, a non-finite state): the model left the log's envelope, an
    /// outcome to report, not an error.
    pub stopped: Option<ModelError>,
}

/// Flies `plant` from `x0` at `times_s[0]` through `times_s`, holding
/// `inputs[k]` (the body wrench, N and N·m) from `times_s[k]` to
/// `times_s[k + 1]`, with `substeps` RK4 steps between two times.
/// `times_s` must increase and `inputs` have one wrench per time (the last
/// is not used).
pub fn replay<P: Plant>(
    plant: &P,
    x0: &State,
    times_s: &[f64],
    inputs: &[Vec6],
    substeps: u32,
) -> Replayed {
    assert_eq!(times_s.len(), inputs.len(), "one input per logged time");
    let substeps = substeps.max(1);
    let mut states = Vec::with_capacity(times_s.len());
    let mut x = *x0;
    states.push(x);
    for k in 1..times_s.len() {
        let h = (times_s[k] - times_s[k - 1]) / f64::from(substeps);
        for _ in 0..substeps {
            let next = rk4_step(plant, &x, &inputs[k - 1], h).and_then(|next| {
                match next.first_non_finite() {
                    Some((name, value)) => Err(ModelError::NonFiniteState { name, value }),
                    None => Ok(next),
                }
            });
            match next {
                Ok(next) => x = next,
                Err(e) => {
                    return Replayed {
                        states,
                        stopped: Some(e),
                    };
                }
            }
        }
        states.push(x);
    }
    Replayed {
        states,
        stopped: None,
    }
}
