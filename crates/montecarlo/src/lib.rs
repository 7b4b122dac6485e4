//! # montecarlo
//!
//! Robustness of the controllers over the parameter uncertainty (SPEC 5):
//! the batch engine behind `cargo xtask montecarlo` and `cargo xtask merge`.
//!
//! ## A batch
//! A batch is `N` samples of one scenario under one master seed `S`.
//! Sample `k` (0-based) is an airship whose parameters are
//! `scenario.dispersion.sample_params(&scenario.airship, S, k)` (the
//! dispersion's distribution, spread and parameter list; zero nominal values
//! stay zero), disturbed by `scenario.disturbances`, each with
//! [`DisturbanceModel::for_sample`](disturbances::DisturbanceModel::for_sample)`(k)`
//! (so a gust's realisation differs per sample). Every controller of the
//! scenario, built on the NOMINAL model, flies that same airship from the
//! scenario's initial state with [`sim_runner::simulate`] ([`run_sample`]).
//! No trace is kept: an observer records only the position-error norm on a
//! coarse grid of [`ENVELOPE_INTERVALS`]` + 1` times for the envelope figure.
//! A scenario with `plant: Sample(seed: S, index: k)` replays sample `k`
//! alone in `airship-sim run`.
//!
//! ## Independent of threads and shards
//! Sample `k` depends only on `(S, k)`: its random draws come from
//! [`disturbances::sample_rng`]`(S, k)`, its plant and disturbances are built
//! afresh, and the controllers are reset per run. Samples run in parallel on a
//! local rayon pool of `jobs` threads and finish in any order, but they are
//! journalled in sample order (a record that finishes early waits for the
//! earlier ones), and every final file is computed in one streaming pass
//! over the journal, with sums in that order and sequential solves. So `--jobs 1` and `--jobs 8`,
//! a single run and any sharding merged, and a run resumed after a kill
//! all write byte-identical `samples.csv` (or `samples.parquet`),
//! `summary.json` and figures.
//! (No wall-clock time is written to any file.)
//!
//! ## Journal and resume
//! `DIR/journal/manifest.json` records the batch identity: the scenario's
//! canonical RON text and its FNV-1a hash, the seed, `N` and the shard.
//! `DIR/journal/samples.bin` holds one record per finished sample, in
//! sample order (all its controllers' metrics, its factors and parameter
//! values), appended and flushed with `sync_data` as samples complete (one
//! flush per lock-step group):
//! a length-prefixed, CRC-32-checked postcard frame ([`journal`]), about
//! 0.6 kB per sample of three controllers, floats as their exact bits
//! (`cargo xtask journal DIR` prints the records as JSON lines).
//! `DIR/journal/state.ron` ([`journal::Checkpoint`]) holds what the records
//! do not: each controller's error envelope over the journal's first
//! records, saved when the batch starts, every 10 s and when it stops. A
//! rerun with the same arguments cuts the journal back to what the state
//! covers (a torn last frame with it), computes only the missing samples, and, once
//! the shard is complete, writes the final files from the journal and the
//! state alone, so they equal those of an uninterrupted run. A rerun into
//! the same folder with a different scenario, seed, sample count or shard is
//! refused ([`MonteCarloError::BatchMismatch`]). Memory stays flat, running
//! and writing the final files alike: records go to the journal, the final
//! pass streams them ([`accum`]: exact statistics up to
//! [`BatchConfig::exact_up_to`] samples, sketches beyond). A folder is locked
//! while a batch or a merge writes it (an advisory lock on
//! `journal/lock`, released even by a kill): a second process is refused
//! ([`MonteCarloError::Busy`]) rather than interleaving its records.
//!
//! ## Shards
//! `--shard I/K` runs the samples with `k % K == I`. A shard folder is a
//! batch folder like any other: its journal and manifest, and final files
//! that describe only its samples (`summary.json` names the shard). [`merge`]
//! (`cargo xtask merge DIR... --out DIR`) checks that the folders are shards
//! `0/K .. K-1/K` of one batch, each once and each complete, and writes
//! exactly the files the unsharded batch writes (plus the journal in sample
//! order and a whole-batch manifest), streaming the shards' journals
//! interleaved: memory O(K), not O(samples).
//!
//! ## Outputs
//! Written atomically (temporary file, then rename) into `DIR`:
//! - `samples.csv` and/or `samples.parquet` ([`table`], chosen by
//!   [`BatchConfig::table`]: CSV up to [`table::PARQUET_ABOVE`] samples,
//!   Parquet above): one row per (sample, controller), samples increasing,
//!   controllers in scenario order: `sample`, `seed` (the master seed),
//!   `label`, `controller` (the law), `outcome` (`completed`/`diverged`),
//!   `diverged_at_s`, `why`, `convergence_time_s` (empty if never or
//!   diverged), `attitude_convergence_s`, `converged_by_t_s` (TS-NTSMC:
//!   `true` when `convergence_time_s <= t_s`; empty for other laws), `iae`,
//!   `ise`, `peak_tau1..6`, `control_energy`, `chattering`,
//!   `guard_activations`, `final_position_error_m`, `steps`, then the true
//!   value of each dispersion parameter (`m_kg`, ...) and its factor
//!   (`f_m_kg`, ...). Floats in shortest round-trip form (`f64::to_string`)
//!   in the CSV, `DOUBLE` in Parquet, whose nulls are the CSV's empty cells.
//! - `summary.json` ([`BatchSummary`]): scenario, file, hash, seed, sample count,
//!   shard, the dispersion; per controller the outcome counts, converged
//!   count and fraction, the fraction converged by `t_s` (TS-NTSMC), and
//!   `{n, mean, std, min, p5, p50, p95, max}` ([`Stats`]) of the convergence
//!   time (converged runs), the IAE and the peak force `max(peak_tau1..3)`
//!   (completed runs); the `diverged` runs with their parameters; and the
//!   `sensitivity` table: per controller and metric, the standardised
//!   regression coefficients ([`standardized_regression`]) on the factors of
//!   the parameters with a non-zero nominal value (the others are listed as
//!   left out), with `R²`; `quantiles` says whether the statistics are
//!   exact or sketched. Absent values are `null`, never NaN.
//! - `diverged.csv`: every diverged run (`sample`, `label`, `t_s`, `why`,
//!   the parameters and factors); `summary.json` counts them and lists the
//!   first [`DIVERGED_LISTED`].
//! - `convergence_histogram`, `error_envelope` (p5-p95 band and median of
//!   `log10 ||e_pos||` per controller) and `sensitivity_scatter`
//!   (convergence time against each controller's most influential factor),
//!   each as `.svg` and `.png`.
//!
//! A diverged run is counted and listed, never an error.
//!
//! ## Example
//! ```
//! use montecarlo::{BatchConfig, Progress, run_batch};
//! use sim_runner::Scenario;
//!
//! let mut scenario = Scenario::paper();
//! scenario.sim.t_end_s = 1.0; // a quick look
//! scenario.controllers.truncate(2);
//! let dir = std::env::temp_dir().join(format!("montecarlo-doc-{}", std::process::id()));
//! let cfg = BatchConfig::new(&dir).samples(2).seed(7).jobs(2).progress(Progress::Off);
//!
//! let report = run_batch(&scenario, "paper (1 s)", &cfg)?;
//! assert!(report.complete && report.computed == 2);
//! let summary = report.summary.unwrap();
//! assert_eq!(summary.controllers.len(), 2);
//! assert_eq!(summary.controllers[0].outcomes.get("completed"), Some(&2));
//! let csv = std::fs::read_to_string(dir.join("samples.csv"))?;
//! assert_eq!(csv.lines().count(), 1 + 2 * 2); // header + (sample, controller) rows
//! assert!(csv.lines().next().unwrap().contains(",m_kg,") && csv.contains("f_z_c_m"));
//!
//! // Rerunning finds every sample in the journal and computes none.
//! let again = run_batch(&scenario, "paper (1 s)", &cfg)?;
//! assert_eq!((again.reused, again.computed), (2, 0));
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod accum;
mod batch;
mod config;
mod error;
mod exact;
mod figures;
pub mod journal;
mod progress;
pub mod report;
mod sample;
pub mod stats;
pub mod table;

pub use accum::{EXACT_UP_TO, SKETCH_ALPHA};
pub use batch::{BatchReport, MergeReport, merge, run_batch, run_batch_file};
pub use config::{BatchConfig, MAX_JOBS, Progress, Shard};
pub use error::MonteCarloError;
pub use journal::{Manifest, fnv1a64};
pub use report::{BatchAcc, BatchSummary, DIVERGED_LISTED, QuantileMethod, batch_table};
pub use sample::{ENVELOPE_INTERVALS, SampleRecord, SampleRun, run_sample, run_samples};
pub use stats::{Regression, Stats, clopper_pearson, quantile_sorted, standardized_regression};
pub use table::{TableFormat, samples_csv};
