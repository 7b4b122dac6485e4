//! # feasibility
//!
//! Which specified times `t_s` of the TS-NTSMC the airship's actuators can
//! fly (SPEC 9), in one place, both ways:
//!
//! - **a priori** ([`a_priori`], SPEC 9.2): on the nominal plant with
//!   `s(0) = 0` the TS-NTSMC keeps `e = zeta(t)`, so the airship flies the
//!   plan `eta_p = eta_d + zeta` in closed form; the wrench along it is the
//!   inverse dynamics `tau_p = Y(eta_p, V_p, V_dot_p) theta`, whose range
//!   over the dispersion box is exact per instant. A `t_s` is feasible when
//!   that wrench, plus the switching margin, stays in what the actuators
//!   can hold for the whole run. No simulation.
//! - **verified** ([`verify`], SPEC 9.3): for each `t_s` of a grid, a batch
//!   over the dispersion (`montecarlo`) flies the TS-NTSMC with the
//!   scenario's actuators; `P(converged by t_s)` gets a Clopper-Pearson
//!   95 % interval, and the verified minimal `t_s` is the smallest whose
//!   lower bound reaches `1 - eps`.
//!
//! [`files`] writes both: `feasibility.json`, `verify.json`, their figures
//! and the table `airship-sim feasibility` prints.
//!
//! ## Example
//! ```
//! use feasibility::{FeasibilityOptions, feasibility};
//! use sim_runner::Scenario;
//!
//! let scenario = Scenario::paper(); // ideal actuators: every t_s flies
//! let prepared = scenario.prepare()?;
//! let options = FeasibilityOptions {
//!     t_s: vec![10.0, 20.0],
//!     step_s: 0.05,
//!     controller: None,
//! };
//! let f = feasibility(&scenario, &prepared, &options)?;
//! assert!(f.cases.iter().all(|c| c.feasible_worst));
//! // The first instant needs the Munk moment of the initial surge and sway.
//! assert!(f.initial.wrench_nominal[5].abs() > 200.0);
//! # Ok::<(), feasibility::FeasibilityError>(())
//! ```

pub mod a_priori;
mod error;
pub mod files;
pub mod verify;

pub use a_priori::{Feasibility, FeasibilityOptions, TsCheck, feasibility};
pub use error::FeasibilityError;
pub use files::{feasibility_table, write_feasibility, write_verification};
pub use verify::{CONFIDENCE, Verification, VerifiedCase, VerifyOptions, verify};
