//! # tuning
//!
//! Gains chosen for the whole uncertainty, checked on airships they never
//! saw (SPEC 9.4): `cargo xtask tune`.
//!
//! - **What**: named gains of one controller (`kappa`, `c_pos`, `gamma`,
//!   `lambda1_att`, ...; each law's [`controllers::Gain`]s), each between bounds,
//!   linear or logarithmic, searched in the unit cube.
//! - **Against what**: a statistic (`mean`, `p95`, ...) of a per-sample
//!   metric (convergence time, IAE, control energy, peak force or moment,
//!   and with actuators the allocation residual and time at limits) over a
//!   batch of airships drawn from the scenario's dispersion. A diverged run,
//!   or for the convergence time one that never converges, counts as
//!   infinite, so no statistic rewards it.
//! - **Under what**: `P(diverged) <= eps` on its 95 % Clopper-Pearson upper
//!   bound and, for the TS-NTSMC, `P(converged by t_s) >= 1 - eps` on its
//!   lower bound; limits on any statistic ([`spec::Limit`],
//!   `p95:time_at_limits_s<=0.1`). A candidate that breaks one costs more
//!   than any that does not ([`eval::PENALTY`]), more as it breaks it
//!   further.
//! - **How**: argmin's Nelder-Mead from the scenario's own gains, or its
//!   particle swarm with them as one particle ([`spec::Optimiser`]). Every
//!   candidate flies the same airships (common random numbers); a batch of
//!   candidates (the first simplex, a generation) flies as one pool of
//!   candidate × sample tasks, bit-identical whatever the thread count.
//!   Each batch of candidates is journalled as it finishes, so a killed
//!   tuning resumes without flying a journalled candidate again.
//! - **Checked**: the winner and the scenario's own gains fly held-out
//!   airships (another seed); `tune.json` holds every candidate and both
//!   sides; `tuned.ron` is the scenario with the winner's gains and a
//!   comment of what was tuned, on what, and what it achieved.
//!
//! - **Where it is written**: on the command line, or in the scenario's
//!   `tuning:` section ([`section`]), which `sim-runner` skips.
//!
//! Layering: `tuning` drives `montecarlo`'s samples and knows the laws'
//! gains by name; nothing below it knows of it.

mod error;
pub mod eval;
mod figures;
pub mod search;
pub mod section;
pub mod spec;
pub mod tune;

pub use error::TuneError;
pub use section::{TuneArgs, TuningFile, TuningSection};
pub use spec::{Limit, Metric, Objective, Optimiser, ParamSpec, Statistic, TuneSpec};
pub use tune::{Candidate, TuneConfig, TuneReport, TuneRun, tune};
