//! Conventional sliding mode control with a linear surface: the baseline
//! the paper argues against (asymptotic, not finite-time, convergence).

use airship_model::{Airship, Dynamics, Kinematics, Real, State, Vec6};
use serde::{Deserialize, Serialize};
use sliding_manifolds::{LinearManifold, sat_lanes};

use crate::{ControlError, ControlOutput, Controller, RefSample, tracking_error};

/// Scenario-file form: `LinearSmc(lambda: (...), k: (...), phi: (...))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearSmcParams {
    /// Surface slopes `lambda_i > 0`, 1/s: on `s = 0`, `e_i` decays like `exp(-lambda_i t)`.
    pub lambda: Vec6,
    /// Switching gains `k_i > 0`, m/s² or rad/s² (an acceleration).
    pub k: Vec6,
    /// Boundary-layer widths `phi_i >= 0`, m/s or rad/s (0: a pure sign).
    pub phi: Vec6,
}

impl LinearSmcParams {
    /// Gains that give a comparable transient on the paper scenario:
    /// `lambda = 0.2`, `k = 0.5`, `phi = 0.05`.
    pub fn example() -> Self {
        LinearSmcParams {
            lambda: [0.2; 6],
            k: [0.5; 6],
            phi: [0.05; 6],
        }
    }

    /// Validates the gains and builds the law on the nominal model.
    pub fn build(&self, nominal: Airship) -> Result<LinearSmc, ControlError> {
        let manifold =
            LinearManifold::new(self.lambda).map_err(|source| ControlError::Manifold {
                controller: "LinearSmc",
                source,
            })?;
        const K: [&str; 6] = ["k[0]", "k[1]", "k[2]", "k[3]", "k[4]", "k[5]"];
        const PHI: [&str; 6] = ["phi[0]", "phi[1]", "phi[2]", "phi[3]", "phi[4]", "phi[5]"];
        for i in 0..6 {
            crate::error::positive("LinearSmc", K[i], self.k[i])?;
            if !(self.phi[i].is_finite() && self.phi[i] >= 0.0) {
                return Err(ControlError::InvalidParam {
                    controller: "LinearSmc",
                    field: PHI[i],
                    value: self.phi[i],
                    reason: "must be finite and >= 0",
                });
            }
        }
        Ok(LinearSmc {
            manifold,
            k: self.k,
            phi: self.phi,
            nominal,
            nominal_dynamics: *nominal.dynamics(),
        })
    }
}

/// `s = lambda e + e_dot`,
/// `u = M_eta (eta_d_ddot - lambda e_dot - k sat(s / phi)) + N_eta eta_dot + G_eta`.
///
/// On the nominal model `s_i s_dot_i = -k_i s_i sat(s_i/phi_i) <= 0`, and on
/// the surface the error only decays exponentially.
///
/// `LinearSmc<F64x<N>>` ([`LinearSmc::lanes`]) flies `N` samples at once,
/// each lane with the bits `LinearSmc` gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearSmc<T: Real = f64> {
    manifold: LinearManifold,
    k: Vec6,
    phi: Vec6,
    nominal: Airship,
    nominal_dynamics: Dynamics<T>,
}

impl<T: Real> LinearSmc<T> {
    /// The law for `T::LANES` samples in lock-step (the same gains and
    /// nominal model in every lane).
    pub fn lanes(law: &LinearSmc) -> Self {
        LinearSmc {
            manifold: law.manifold,
            k: law.k,
            phi: law.phi,
            nominal: law.nominal,
            nominal_dynamics: Dynamics::splat(&law.nominal),
        }
    }

    /// The nominal airship the law inverts.
    pub fn nominal(&self) -> &Airship {
        &self.nominal
    }
}

impl<T: Real> Controller<T> for LinearSmc<T> {
    #[inline(always)]
    fn control(
        &mut self,
        _time_s: f64,
        state: &State<T>,
        kin: &Kinematics<T>,
        r: &RefSample,
    ) -> ControlOutput<T> {
        let (e, e_dot) = tracking_error(state, kin, r);
        let s = self.manifold.s(&e, &e_dot);
        let lambda = self.manifold.lambda();
        let a_des: Vec6<T> = airship_model::array_from_fn(|i| {
            T::splat(r.eta_d_ddot[i])
                - e_dot[i] * lambda[i]
                - sat_lanes(s[i], self.phi[i]) * self.k[i]
        });
        ControlOutput {
            u: self
                .nominal_dynamics
                .earth_inverse_dynamics(state, kin, &a_des),
            s,
            guard_active: Default::default(),
            disturbance: [T::zero(); 6],
        }
    }
}

impl crate::LawParams for LinearSmcParams {
    type Law = LinearSmc;
    const GAINS: &'static [crate::Gain<Self>] = &[
        crate::Gain::position("lambda_pos", |p| &mut p.lambda),
        crate::Gain::attitude("lambda_att", |p| &mut p.lambda),
        crate::Gain::position("k_pos", |p| &mut p.k),
        crate::Gain::attitude("k_att", |p| &mut p.k),
        crate::Gain::position("phi_pos", |p| &mut p.phi),
        crate::Gain::attitude("phi_att", |p| &mut p.phi),
    ];

    fn build(&self, nominal: Airship) -> Result<LinearSmc, ControlError> {
        LinearSmcParams::build(self, nominal)
    }
}

impl crate::Lanes for LinearSmc {
    type Group = LinearSmc<airship_model::F64x<{ crate::GROUP_LANES }>>;

    fn group(&self) -> Self::Group {
        LinearSmc::lanes(self)
    }
}
