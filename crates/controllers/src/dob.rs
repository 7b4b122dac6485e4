//! A disturbance observer that composes with any law: it estimates the
//! lumped disturbance `d` (wind load, model error, unmodelled drag) in the
//! body frame, per axis, and the law's wrench is flown with `d_hat`
//! subtracted, so the law sees the nominal airship it was designed for.
//!
//! It is the generalised-momentum form of the nonlinear disturbance
//! observer (Chen, Ballance, Gawthrop and O'Reilly, "A nonlinear
//! disturbance observer for robotic manipulators", IEEE TIE 47(4), 2000;
//! De Luca and Mattone, ICRA 2003), a reduced-order extended-state observer
//! whose extended state is `d`. On the body-frame model
//! `M V_dot + n(eta, V) = tau + d`, with `n = C(V) V + D(V) V + g(eta)`
//! minus the loads of the nominal airship, the observer
//! `d_hat_dot = lambda (M V_dot - (tau - n) - d_hat)` gives each axis the
//! first-order error dynamics `e_dot = -lambda e` for a constant `d`:
//! `d_hat(t) = d (1 - exp(-lambda t))`. It never differentiates `V` on its
//! own: over a control period `h` the momentum balance gives
//! `d_meas = (M (V_k - V_{k-1}) / h) - (tau_{k-1} - (n_{k-1} + n_k) / 2)`
//! (the held wrench, the trapezoid of `n`), and `d_hat` moves toward it by
//! `1 - exp(-lambda h)`, the exact step of the filter.
//!
//! It is a discrete update, once per control period: a law flown with it
//! is a sampled law (the scenario needs a `ZohRk4` integrator). It sees
//! the state the law sees (measured or estimated) and the wrench it
//! commanded, so an actuator that falls short (lag, saturation) is part of
//! what it estimates; with a wrench at its limit the estimate keeps asking
//! for more, the observer's form of windup, which the actuators' box then
//! clips.
//!
//! The measurement assumes the state moves little within a period, so
//! that the trapezoid of `n` is the mean the airship felt. A law whose
//! wrench swings by orders of magnitude from one period to the next breaks
//! that: the paper's TS-NTSMC on a one-step hold (`scenarios/paper.ron`
//! with `ZohRk4(control_dt_s: 0.001)`) swings its surge force by up to
//! 3e5 N from step to step on a 10.7 kg surge mass, the velocity moves by
//! more than 10 m/s within a step, and the yaw estimate drifts to
//! -20 N·m by 20 s and -1500 N·m by 400 s, where the only disturbance is
//! 0.2 N of sway. Fly such a law behind actuators (a wrench box, a lag),
//! which bound the swing.

use airship_model::{Airship, Dynamics, F64x, Kinematics, Real, State, Vec6};
use serde::{Deserialize, Serialize};

use crate::{ControlError, ControlOutput, Controller, GROUP_LANES, Lanes, RefSample};

/// Scenario-file form, a controller entry's
/// `disturbance_observer: (bandwidth_rad_s: 2.0)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DobParams {
    /// `lambda`, rad/s: the rate at which the estimate's error decays
    /// (every axis). Above the disturbance's bandwidth, below the control
    /// rate and the sensors' noise.
    pub bandwidth_rad_s: f64,
}

/// Bandwidths above this are refused, rad/s: past the control rate of any
/// scenario the estimate is the last period's noise.
pub const MAX_BANDWIDTH_RAD_S: f64 = 1e4;

impl DobParams {
    /// Validates the bandwidth and builds the observer on the nominal
    /// airship.
    pub fn build(&self, nominal: Airship) -> Result<Dob, ControlError> {
        let b = self.bandwidth_rad_s;
        if !(b.is_finite() && b > 0.0 && b <= MAX_BANDWIDTH_RAD_S) {
            return Err(ControlError::InvalidParam {
                controller: "disturbance_observer",
                field: "bandwidth_rad_s",
                value: b,
                reason: "must be finite, > 0 and at most 1e4 rad/s",
            });
        }
        Ok(Dob {
            bandwidth_rad_s: b,
            airship: nominal,
            nominal: *nominal.dynamics(),
            d_hat: [0.0; 6],
            last: None,
        })
    }
}

/// What the observer keeps of the last period.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Last<T> {
    time_s: f64,
    /// The body velocity it saw.
    nu: Vec6<T>,
    /// `n` there.
    n: Vec6<T>,
    /// The body wrench flown over the period since, `J^T u`.
    tau: Vec6<T>,
}

/// The observer, built on the nominal airship (one estimate per lane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dob<T: Real = f64> {
    bandwidth_rad_s: f64,
    /// The nominal airship, kept to build the lanes' form.
    airship: Airship,
    nominal: Dynamics<T>,
    d_hat: Vec6<T>,
    last: Option<Last<T>>,
}

impl Dob {
    /// This observer on lanes, not yet started.
    pub fn lanes<T: Real>(&self) -> Dob<T> {
        Dob {
            bandwidth_rad_s: self.bandwidth_rad_s,
            airship: self.airship,
            nominal: Dynamics::splat(&self.airship),
            d_hat: [T::zero(); 6],
            last: None,
        }
    }
}

impl<T: Real> Dob<T> {
    /// The estimate `d_hat`, body frame, N and N·m.
    pub fn estimate(&self) -> &Vec6<T> {
        &self.d_hat
    }

    /// `n(eta, V)` of the nominal airship: `-M V_dot` with no wrench.
    #[inline(always)]
    fn n(&self, state: &State<T>, kin: &Kinematics<T>) -> Vec6<T> {
        let a = self.nominal.body_acceleration(state, kin, &[T::zero(); 6]);
        self.nominal.mul_mass(&a).map(|v| -v)
    }

    /// Advances the estimate to `time_s` and the state there; returns `n`
    /// at the state, for [`Dob::flown`].
    #[inline(always)]
    fn update(&mut self, time_s: f64, state: &State<T>, kin: &Kinematics<T>) -> Vec6<T> {
        let n = self.n(state, kin);
        if let Some(l) = self.last {
            let h = time_s - l.time_s;
            if h > 0.0 {
                let dv: Vec6<T> = airship_model::array_from_fn(|i| state.nu[i] - l.nu[i]);
                let dp = self.nominal.mul_mass(&dv);
                let gain = T::splat(-(-self.bandwidth_rad_s * h).exp_m1());
                for i in 0..6 {
                    let f = l.tau[i] - (l.n[i] + n[i]) * 0.5;
                    let d_meas = dp[i] * (1.0 / h) - f;
                    self.d_hat[i] += (d_meas - self.d_hat[i]) * gain;
                }
            }
        }
        n
    }

    /// Records the wrench flown from `time_s` on.
    #[inline(always)]
    fn flown(&mut self, time_s: f64, state: &State<T>, n: Vec6<T>, tau: Vec6<T>) {
        self.last = Some(Last {
            time_s,
            nu: state.nu,
            n,
            tau,
        });
    }

    /// Forgets the estimate and the last period.
    fn reset(&mut self) {
        self.d_hat = [T::zero(); 6];
        self.last = None;
    }
}

/// A law flown with an optional disturbance observer: without one it is
/// the law, bit for bit; with one, `u = u_law - J^-T d_hat` and the law is
/// sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observed<L, T: Real = f64> {
    law: L,
    dob: Option<Dob<T>>,
}

impl<L, T: Real> Observed<L, T> {
    /// `law`, with `dob` if given.
    pub fn new(law: L, dob: Option<Dob<T>>) -> Self {
        Observed { law, dob }
    }

    /// The law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// The observer, if any.
    pub fn observer(&self) -> Option<&Dob<T>> {
        self.dob.as_ref()
    }

    /// This law flown with `dob` (or none).
    pub fn with_observer(self, dob: Option<Dob<T>>) -> Self {
        Observed { dob, ..self }
    }
}

/// A law alone, without an observer.
impl<L, T: Real> From<L> for Observed<L, T> {
    fn from(law: L) -> Self {
        Observed { law, dob: None }
    }
}

impl<T: Real, L: Controller<T>> Controller<T> for Observed<L, T> {
    #[inline(always)]
    fn control(
        &mut self,
        time_s: f64,
        state: &State<T>,
        kin: &Kinematics<T>,
        reference: &RefSample,
    ) -> ControlOutput<T> {
        let Some(dob) = self.dob.as_mut() else {
            return self.law.control(time_s, state, kin, reference);
        };
        let n = dob.update(time_s, state, kin);
        let mut out = self.law.control(time_s, state, kin, reference);
        // u = u_law - J^-T d_hat: the plant receives tau_law - d_hat.
        let d_u = kin.u_from_tau(&dob.d_hat);
        for i in 0..6 {
            out.u[i] -= d_u[i];
        }
        out.disturbance = dob.d_hat;
        dob.flown(time_s, state, n, kin.tau_from_u(&out.u));
        out
    }

    fn reset(&mut self) {
        self.law.reset();
        if let Some(d) = self.dob.as_mut() {
            d.reset();
        }
    }

    fn is_sampled(&self) -> bool {
        self.dob.is_some() || self.law.is_sampled()
    }
}

impl<L: Lanes + Copy> Lanes for Observed<L> {
    type Group = Observed<L::Group, F64x<GROUP_LANES>>;

    fn group(&self) -> Self::Group {
        Observed::new(self.law.group(), self.dob.map(|d| d.lanes()))
    }
}
