//! # sim-runner
//!
//! Composes the workspace's crates into simulations (SPEC 3, 5-8):
//! reference trajectories with analytic derivatives ([`mod@reference`]), the
//! run loop with RK4 (control at every stage), a zero-order-hold sampled
//! controller and adaptive Dormand-Prince 5(4) ([`run`]), the metrics of
//! SPEC 7, RON scenario files validated down to the field and its line
//! ([`scenario`]), and the outputs of `airship-sim run`: `summary.json`,
//! `<label>/trace.csv` and the paper's figures ([`output`], [`figures`]).
//!
//! Time is `k * dt_s` from an integer step. A diverged run is an
//! [`Outcome`], never an error or a panic.
//!
//! ## Example
//! ```
//! use std::path::Path;
//! use sim_runner::{Outcome, Scenario, run_all};
//!
//! let mut scenario = Scenario::paper();
//! scenario.sim.t_end_s = 2.0; // a short look
//! let prepared = scenario.prepare()?;
//! let results = run_all(&scenario, &prepared, false);
//! assert_eq!(results.len(), 3);
//! assert!(results.iter().all(|r| r.summary.outcome == Outcome::Completed));
//! # Ok::<(), sim_runner::ScenarioError>(())
//! ```

mod compare;
mod error;
pub mod figures;
pub mod lockstep;
pub mod output;
pub mod reference;
pub mod run;
pub mod scenario;
pub mod trace;

pub use compare::{Comparison, RunResult, run_all, run_and_write, run_one};
pub use error::{FieldPath, ScenarioError};
pub use lockstep::{ISA_ENV, lockstep_isa, lockstep_lanes, simulate_lockstep};
pub use reference::{PathReference, ReferenceConfig, Term};
pub use run::{
    IntegratorConfig, Metrics, MetricsConfig, Observer, Outcome, RunSummary, SimSettings, simulate,
    simulate_any,
};
pub use scenario::{ControllerEntry, PlantConfig, Prepared, Scenario};
pub use trace::{Trace, TraceRecorder, TraceRow};
