//! # closed-loop
//!
//! The closed loop of a plant, a law and a reference (SPEC 3, 6, 7), with
//! actuators, sensors and disturbances when wanted: the loop core every
//! run of the toolkit goes through, and nothing else (no files, no
//! scenario format, no plots).
//!
//! - [`ClosedLoop`] is the loop as a value: `ClosedLoop::new(plant, law,
//!   &reference)`, then [`with_actuators`](ClosedLoop::with_actuators),
//!   [`with_disturbance`](ClosedLoop::with_disturbance),
//!   [`with_sensors`](ClosedLoop::with_sensors); flown by
//!   [`run`](ClosedLoop::run) (one run, any integrator) or
//!   [`run_lanes`](ClosedLoop::run_lanes) (`N` samples in lock-step).
//! - The integrators: RK4 with the law at every stage, RK4 under a
//!   zero-order hold, adaptive Dormand-Prince 5(4) ([`IntegratorConfig`]).
//!   Each checks the start through one list ([`Refusal`]) and every stage
//!   through one evaluation; a run that diverges is an [`Outcome`], never
//!   an error or a panic.
//! - The metrics of SPEC 7 ([`Metrics`]), accumulated as the loop flies;
//!   [`Observer`]s see every step ([`StepView`]).
//! - References with analytic derivatives ([`ReferenceConfig`],
//!   [`PathReference`]).
//! - Batches: [`fly_samples`] flies a batch's samples in lock-step groups
//!   where the instruction set ([`Isa`]) gains from it, [`fly_one`] one
//!   sample, for whichever law a scenario names.
//!
//! Time is `k * dt_s` from an integer step, never accumulated.
//!
//! ## Example
//! ```
//! use airship_model::{Airship, State};
//! use closed_loop::{ClosedLoop, ReferenceConfig, SimSettings};
//! use controllers::NtsmcParams;
//! use disturbances::DisturbanceSet;
//!
//! let reference = ReferenceConfig::paper().build(10.0)?;
//! let law = NtsmcParams::paper(2.7876).build(Airship::paper())?;
//! let x0 = State {
//!     eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
//!     nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
//! };
//! let lateral = DisturbanceSet::paper();
//! let mut sim = SimSettings::rk4(1e-3, 10_000);
//! sim.log_every = 50;
//! let mut rows = 0;
//! let mut count = |_: &closed_loop::StepView<'_>| rows += 1;
//! let run = ClosedLoop::new(Airship::paper(), law, &reference)
//!     .with_disturbance(&lateral)
//!     .run(x0, &sim, &mut closed_loop::ObserveWith(&mut count))?;
//! assert_eq!(run.outcome, closed_loop::Outcome::Completed);
//! assert_eq!(run.steps, 10_000);
//! assert_eq!(rows, 10_001); // every step start and the final state
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod adaptive;
mod checks;
mod closed_loop;
mod disturbance;
mod error;
mod fixed_step;
mod flight;
mod lockstep;
mod metrics;
mod observer;
mod open_loop;
mod outcome;
pub mod reference;
mod settings;
mod stage;

pub use closed_loop::ClosedLoop;
pub use disturbance::{Calm, LaneDisturbance, PerLane, Same};
pub use error::LoopError;
pub use flight::{Flight, Sample, fly_one, fly_samples};
pub use lockstep::{ISA_ENV, Isa};
pub use metrics::{Metrics, MetricsConfig};
pub use observer::{ActuatorView, ObserveWith, Observer, StepView};
pub use open_loop::{InSteadyAir, Replayed, replay, rk4_step};
pub use outcome::{Outcome, Refusal, RunSummary};
pub use reference::{
    AxisHeading, Heading, Helix, MIN_TANGENT_SPEED_M_S, PathReference, ReferenceConfig,
    TangentPath, Term,
};
pub use settings::{Bounds, DEFAULT_MAX_STEPS, IntegratorConfig, SimSettings};

/// The README's Rust example, compiled and run as a doctest so the front
/// door cannot drift from the API.
#[doc = include_str!("../../../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
