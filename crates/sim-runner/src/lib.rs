//! # sim-runner
//!
//! The scenario crate: RON scenario files validated down to the field and
//! its line ([`scenario`], [`ScenarioError`]), prepared into what the loop
//! core flies ([`Prepared::flight`], [`Prepared::sample`]); and the outputs
//! of a comparison, as `airship-sim run` writes them: the controllers side
//! by side ([`run_all`], [`run_and_write`]), `summary.json`,
//! `<label>/trace.csv` ([`trace`], [`output`]), the paper's figures
//! ([`figures`]), output folders claimed and swapped whole ([`outdir`]).
//!
//! The loop itself, its integrators, references, metrics and outcomes are
//! `closed-loop`'s; this crate composes them from a file.
//!
//! ## Example
//! ```
//! use closed_loop::Outcome;
//! use sim_runner::{Scenario, run_all};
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
pub mod outdir;
pub mod output;
pub mod scenario;
pub mod trace;

pub use compare::{Comparison, RunResult, WriteOptions, run_all, run_and_write};
pub use error::{FieldPath, ScenarioError, ValueText, offset_of, shorten, shorten_words};
pub use scenario::{
    ControllerEntry, Limits, MAX_SCENARIO_BYTES, MIN_DT_S, PlantConfig, Prepared, RON_EXTENSIONS,
    Scenario,
};

/// The code that computed a result: this workspace's version and the git
/// commit it was built from (`unknown` outside a git checkout; local
/// changes on top of the commit are not seen). Recorded in every
/// `summary.json` and batch manifest, so a result says what produced it.
pub const CODE_VERSION: &str = concat!(
    "airship-smc ",
    env!("CARGO_PKG_VERSION"),
    " (",
    env!("AIRSHIP_SMC_COMMIT"),
    ")"
);

/// 64-bit FNV-1a of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
pub use trace::{ActuatorTrace, Trace, TraceRecorder, TraceRow};
