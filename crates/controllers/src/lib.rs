//! # controllers
//!
//! Tracking control laws for the 6-DOF airship of `airship-model`, as in
//! `SPEC.md` section 4: the NTSMC (paper (4)-(5)), the time-specified NTSMC
//! (paper (14)-(20)), a linear-surface SMC baseline, the cascaded PID
//! of open-source blimp autopilots ([`Pid`], a sampled law that needs no
//! model), a PD with model feed-forward ([`Pd`]), and super-twisting
//! sliding mode ([`SuperTwisting`], Levant 1993) on the linear or the
//! time-specified manifold, and linear time-varying MPC ([`Mpc`]) within
//! the actuators' limits. Any of them can fly
//! with a disturbance observer ([`dob`]: [`Observed`] around the law),
//! whose estimate of the lumped disturbance is taken out of its wrench.
//!
//! ## Adding a law
//! One file and one line: the law's parameters implement [`LawParams`]
//! (how it is built, its tunable [`Gain`]s), the law implements
//! [`Controller`] (generic over [`Real`](airship_model::Real), so that
//! [`Lanes`] gives it a lock-step form), and `laws.rs` lists it. `pd.rs` is
//! the smallest example; a tuning test flies, batches and tunes it.
//!
//! ## The contract
//! - [`Controller::control`] maps the true state, the kinematics evaluated
//!   once per integration stage, and a [`RefSample`] to the earth-frame
//!   generalised force `u` (N, N·m). The runner applies `tau = J^T u`.
//! - Every sliding-mode law inverts the **nominal** model it was built with
//!   (`M_eta`, `N_eta eta_dot`, `G_eta` of SPEC 2); only the plant is perturbed.
//! - Tracking error `e = eta - eta_d`, `e_dot = J V - eta_d_dot`.
//! - Laws are plain `Copy` structs; a call allocates nothing (but an
//!   MPC plan, which allocates its QP's scratch).
//! - [`Reference`] is defined here (a controller's input); the runner
//!   implements it.
//!
//! ## Example
//! ```
//! use airship_model::{Airship, Kinematics, State};
//! use controllers::{Controller, RefSample, TsNtsmcParams};
//!
//! let nominal = Airship::paper();
//! let mut law = TsNtsmcParams::paper(20.0).build(nominal)?;
//! let state = State {
//!     eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
//!     nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
//! };
//! let kin = Kinematics::new(&state.eta)?;
//! let reference = RefSample { eta_d: [0.0, 0.0, 10.0, 0.0, 0.0, 0.02], ..Default::default() };
//! let out = law.control(0.0, &state, &kin, &reference);
//! // zeta starts at the initial error, so the sliding variable starts at 0.
//! assert!(out.s.iter().all(|s| s.abs() < 1e-12));
//! let tau = kin.tau_from_u(&out.u); // the body wrench for the plant
//! assert!(tau.iter().all(|t| t.is_finite()));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod api;
pub mod box_qp;
pub mod dob;
mod error;
mod law;
mod laws;
mod linear_smc;
mod mpc;
mod ntsmc;
mod pd;
mod pid;
mod super_twisting;
mod ts_ntsmc;

pub use api::{ControlOutput, Controller, RefSample, Reference, tracking_error};
pub use dob::{Dob, DobParams, Observed};
pub use error::ControlError;
pub use law::{GROUP_LANES, Gain, Lanes, LawParams, LawVisitor};
pub use laws::{AnyController, AnyLaw, ControllerConfig};
pub use linear_smc::{LinearSmc, LinearSmcParams};
pub use mpc::{
    InputLimits, Linearise, LtvProblem, MAX_DECISIONS, MAX_INPUTS, Mpc, MpcLanes, MpcParams,
    condense,
};
pub use ntsmc::{DEFAULT_EPS, Ntsmc, NtsmcParams};
pub use pd::{Pd, PdParams};
pub use pid::{Pid, PidParams, PidState};
pub use super_twisting::{StSurface, SuperTwisting, SuperTwistingParams};
pub use ts_ntsmc::{InitialAcceleration, TsNtsmc, TsNtsmcParams};
