//! What a batch is asked to do: sample count, seed, threads, shard, folder.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::MonteCarloError;

/// One shard of a batch: the samples `k` with `k % count == index`.
/// Read back from a manifest it is checked like `--shard` (a damaged
/// manifest with `count: 0` is an error, not a division by zero).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "RawShard")]
pub struct Shard {
    /// `I` of `I/K`, `0 <= index < count`.
    pub index: u64,
    /// `K` of `I/K`, `>= 1`.
    pub count: u64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShard {
    index: u64,
    count: u64,
}

impl TryFrom<RawShard> for Shard {
    type Error = String;

    fn try_from(r: RawShard) -> Result<Shard, String> {
        Shard::new(r.index, r.count).map_err(|e| e.to_string())
    }
}

impl Shard {
    /// The whole batch as one shard, `0/1`.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Shard `index` of `count`, checked.
    pub fn new(index: u64, count: u64) -> Result<Shard, MonteCarloError> {
        let value = format!("{index}/{count}");
        if count == 0 {
            return Err(MonteCarloError::invalid(
                "--shard",
                value,
                "the shard count K of I/K must be at least 1",
            ));
        }
        if index >= count {
            return Err(MonteCarloError::invalid(
                "--shard",
                value,
                format!(
                    "the shard index I of I/K must be less than K = {count} (shards are 0/{count} to {}/{count})",
                    count - 1
                ),
            ));
        }
        Ok(Shard { index, count })
    }

    /// Whether sample `k` belongs to this shard.
    pub fn contains(&self, k: u64) -> bool {
        k % self.count == self.index
    }

    /// This shard's samples of a batch of `samples`, increasing.
    pub fn samples(&self, samples: u64) -> impl Iterator<Item = u64> + use<> {
        (self.index..samples).step_by(self.count as usize)
    }

    /// How many samples of a batch of `samples` this shard holds.
    pub fn len(&self, samples: u64) -> u64 {
        if self.index >= samples {
            0
        } else {
            (samples - self.index).div_ceil(self.count)
        }
    }

    /// Whether this shard of a batch of `samples` holds none.
    pub fn is_empty(&self, samples: u64) -> bool {
        self.len(samples) == 0
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = MonteCarloError;

    /// Parses `I/K`, e.g. `1/4`.
    fn from_str(s: &str) -> Result<Shard, MonteCarloError> {
        let bad = || {
            MonteCarloError::invalid(
                "--shard",
                s,
                "expected I/K with whole numbers 0 <= I < K, e.g. 1/4",
            )
        };
        let (i, k) = s.trim().split_once('/').ok_or_else(bad)?;
        let i: u64 = i.trim().parse().map_err(|_| bad())?;
        let k: u64 = k.trim().parse().map_err(|_| bad())?;
        Shard::new(i, k)
    }
}

/// How a batch reports progress on stderr.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Progress {
    /// A progress bar (samples done, rate, ETA) when stderr is a terminal,
    /// otherwise a plain line every ~10 % or 30 s.
    #[default]
    Auto,
    /// The plain lines, even on a terminal.
    Log,
    /// Nothing.
    Off,
}

/// The most worker threads a batch starts: far more than any machine has
/// cores, few enough to start in milliseconds.
pub const MAX_JOBS: usize = 1024;

/// A batch's settings (the scenario is passed separately).
#[derive(Clone, Debug, PartialEq)]
pub struct BatchConfig {
    /// Number of samples `N` of the whole batch (all shards), `>= 1`.
    pub samples: u64,
    /// Master seed: sample `k` flies `dispersion.sample_params(airship, seed, k)`.
    pub seed: u64,
    /// Worker threads (`None`: one per core), `>= 1`.
    pub jobs: Option<usize>,
    /// Run only this shard's samples (`None`: all, the same as `0/1`).
    pub shard: Option<Shard>,
    /// Output folder (created if needed).
    pub out: PathBuf,
    /// Progress reporting.
    pub progress: Progress,
    /// The instruction set of lock-step groups (and so their width):
    /// [`Isa::detect`](closed_loop::Isa::detect) by default. Any choice gives
    /// the same bytes.
    pub isa: closed_loop::Isa,
    /// Largest number of integration steps of one run (the scenario is
    /// refused before anything is written if a run would take more).
    pub max_steps: u64,
    /// Test hook: compute at most this many samples in this invocation, then
    /// stop as a kill would (the journal keeps them; no final files are
    /// written unless the batch is then complete).
    pub stop_after: Option<usize>,
    /// Test hook: the worker flying the first group of missing samples
    /// waits this long before it starts, as for an airship much slower
    /// than the others, so the records after it fill the waiting buffer
    /// ([`BatchReport::peak_waiting`](crate::BatchReport::peak_waiting)).
    pub hold_first_group: Option<std::time::Duration>,
    /// Samples up to which every statistic is computed from all values;
    /// above, quantiles come from sketches ([`crate::accum`]). Part of the
    /// batch's identity (its manifest), since it changes the outputs.
    pub exact_up_to: u64,
    /// Which files hold the per-run table (not part of the batch's
    /// identity: a rerun may ask for another and gets it from the journal).
    pub table: crate::TableFormat,
}

impl BatchConfig {
    /// The limits a batch's scenario is checked with: no trace, at most
    /// [`BatchConfig::max_steps`] steps a run.
    pub fn limits(&self) -> sim_runner::Limits {
        sim_runner::Limits {
            max_steps: self.max_steps,
            max_trace_rows: None,
        }
    }

    /// The defaults of `cargo xtask montecarlo`: 256 samples, seed 1, every
    /// core, the whole batch, progress on stderr.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        BatchConfig {
            samples: 256,
            seed: 1,
            jobs: None,
            shard: None,
            out: out.into(),
            progress: Progress::Auto,
            isa: closed_loop::Isa::detect(),
            max_steps: sim_runner::Limits::DEFAULT_MAX_STEPS,
            stop_after: None,
            hold_first_group: None,
            exact_up_to: crate::accum::EXACT_UP_TO,
            table: crate::TableFormat::Auto,
        }
    }

    /// Sets the sample count.
    #[must_use]
    pub fn samples(mut self, n: u64) -> Self {
        self.samples = n;
        self
    }

    /// Sets the master seed.
    #[must_use]
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Sets the thread count.
    #[must_use]
    pub fn jobs(mut self, jobs: usize) -> Self {
        self.jobs = Some(jobs);
        self
    }

    /// Runs one shard only.
    #[must_use]
    pub fn shard(mut self, shard: Shard) -> Self {
        self.shard = Some(shard);
        self
    }

    /// Sets the files of the per-run table.
    #[must_use]
    pub fn table(mut self, t: crate::TableFormat) -> Self {
        self.table = t;
        self
    }

    /// Sets the progress reporting.
    #[must_use]
    pub fn progress(mut self, p: Progress) -> Self {
        self.progress = p;
        self
    }

    /// Checks the numbers, naming the argument at fault.
    pub fn validate(&self) -> Result<(), MonteCarloError> {
        if self.samples == 0 {
            return Err(MonteCarloError::invalid(
                "--samples",
                0,
                "a batch needs at least 1 sample",
            ));
        }
        match self.jobs {
            Some(0) => {
                return Err(MonteCarloError::invalid(
                    "--jobs",
                    0,
                    "needs at least 1 worker thread",
                ));
            }
            Some(j) if j > MAX_JOBS => {
                return Err(MonteCarloError::invalid(
                    "--jobs",
                    j,
                    format!(
                        "at most {MAX_JOBS} worker threads (this machine has {} cores)",
                        std::thread::available_parallelism().map_or(1, |n| n.get())
                    ),
                ));
            }
            _ => {}
        }
        if let Some(s) = self.shard {
            Shard::new(s.index, s.count)?;
            if s.index >= self.samples {
                return Err(MonteCarloError::invalid(
                    "--shard",
                    s,
                    format!(
                        "holds no sample of a batch of {} (use K <= --samples)",
                        self.samples
                    ),
                ));
            }
        }
        Ok(())
    }
}
