//! # airship-model
//!
//! A fully actuated 6-DOF robotic airship, as in Yang & Yan's TS-NTSMC paper
//! (`SPEC.md` sections 1 and 2).
//!
//! ## Conventions (SPEC 1)
//! - Earth frame NED, body frame at the CG (x forward, y right, z down).
//! - `eta = [x, y, z, roll, pitch, yaw]` (m, rad), ZYX Euler angles;
//!   `V = [u, v, w, p, q, r]` (m/s, rad/s) in the body frame.
//! - `R = Rz(yaw) Ry(pitch) Rx(roll)` maps body to earth; `T` maps body rates
//!   to Euler rates; `eta_dot = J(eta) V` with `J = blockdiag(R, T)` (paper (1)).
//!   Pitch within 1e-6 rad of ±90° is an error ([`ModelError::PitchSingular`]).
//!
//! ## Dynamics (SPEC 2)
//! Body frame: `M V_dot + C(V) V + D(V) V + g(eta) = tau` with
//! `M = diag(m + m_u, m + m_v, m + m_w, Ix + Ip, Iy + Iq, Iz + Ir)`,
//! `C(V) V = [w x M1 v ; v x M1 v + w x M2 w]`, optional diagonal damping,
//! and weight at the CG against buoyancy `beta W` at `(x_c, y_c, z_c)`.
//! In moving [`Air`], damping and added mass see the relative velocity
//! `V_r = V - [R^T w ; 0]` ([`Dynamics::body_acceleration_in_air`]).
//!
//! Earth frame (paper (2)), used by controllers:
//! `M_eta eta_ddot + N_eta eta_dot + G_eta = u`, `tau = J^T u`, with
//! `M_eta = J^-T M J^-1`, `N_eta eta_dot = J^-T (C V + D V - M J^-1 J_dot V)`,
//! `G_eta = J^-T g`. [`EarthTerms`] holds them, built from 3x3 blocks.
//!
//! Inverse dynamics are linear in the parameters: [`Regressor`] is
//! `Y(eta, V, V_dot)` with `tau = Y theta` ([`theta`]), which bounds the
//! wrench exactly over a box of parameters ([`theta_box`], SPEC 9.2).
//!
//! ## Units
//! SI throughout: kg, m, s, rad, N, N·m. Field names carry their unit.
//!
//! ## Example
//! ```
//! use airship_model::{Airship, AirshipParams, Kinematics, Plant, State};
//!
//! let airship = Airship::new(AirshipParams::paper())?;
//! let state = State {
//!     eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
//!     nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
//! };
//! let kin = Kinematics::new(&state.eta)?;
//!
//! // Earth-frame force that holds eta_ddot = 0, and the body wrench it maps to.
//! let u = airship.earth_inverse_dynamics(&state, &kin, &[0.0; 6]);
//! let tau = kin.tau_from_u(&u);
//! let d = airship.derivative(&state, &kin, &tau);
//! let eta_ddot = airship.earth_acceleration(&state, &kin, &u);
//! assert!(eta_ddot.iter().all(|a| a.abs() < 1e-9));
//! assert!((d.eta[0] - kin.eta_dot(&state.nu)[0]).abs() < 1e-12);
//! # Ok::<(), airship_model::ModelError>(())
//! ```

mod aero;
mod dynamics;
mod earth;
mod error;
mod kinematics;
pub mod linalg;
mod params;
mod plant;
pub mod regressor;

pub use aero::{
    AeroLoads, LoadAxis, MAX_POWER, MAX_RATE_TERMS, MAX_TERMS, Poly, RateAxis, RateTerm, RateTerms,
    Term,
};
pub use dynamics::{Air, Airship, Dynamics, State};
pub use earth::EarthTerms;
pub use error::ModelError;
pub use kinematics::{Kinematics, PITCH_SINGULAR_TOL_RAD};
pub use lanes::{F64x, Mask, Real, array_from_fn};
pub use linalg::{Mat3, Mat6, Vec3, Vec6};
pub use params::{AirshipParams, Damping, G0_M_S2, ParamId, Perturbation};
pub use plant::Plant;
pub use regressor::{Interval, Regressor, THETA_LEN, THETA_NAMES, theta, theta_box};
