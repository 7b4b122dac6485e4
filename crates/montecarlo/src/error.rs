//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can stop a batch or a merge. A diverged sample is not an
/// error: it is a [`sim_runner::Outcome`] counted in the summary.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MonteCarloError {
    /// A command-line style argument is out of range (`--shard 3/2`,
    /// `--samples 0`, `--jobs 0`).
    #[error("{arg} {value}: {reason}")]
    InvalidArgument {
        /// The argument, as written on the command line (`--shard`).
        arg: &'static str,
        /// The value given.
        value: String,
        /// What was expected.
        reason: String,
    },
    /// The scenario file could not be read, parsed or validated (the
    /// message names the file, and the line, column and field).
    #[error("{source}")]
    Scenario {
        /// The scenario file.
        path: PathBuf,
        /// What sim-runner said (it names the field, line and column).
        #[source]
        source: Box<sim_runner::ScenarioError>,
    },
    /// A sample's plant or disturbances could not be built.
    #[error("sample {sample}: {what}: {source}")]
    Sample {
        /// The sample index.
        sample: u64,
        /// What was being built (`perturbed airship`, `disturbances`).
        what: &'static str,
        /// Why it failed.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A journal or manifest is not what this engine writes.
    #[error("{}{}: {message}", path.display(), line.map_or(String::new(), |l| format!(":{l}")))]
    Journal {
        /// The file.
        path: PathBuf,
        /// 1-based line (of a text file), when one line is at fault.
        line: Option<usize>,
        /// What is wrong with it.
        message: String,
    },
    /// A record of the journal (`journal/samples.bin`) is not one this
    /// engine writes, or not the one that belongs where it is.
    #[error("{}: record {record} (byte {offset}): {message}", path.display())]
    JournalRecord {
        /// The journal.
        path: PathBuf,
        /// 1-based record number.
        record: u64,
        /// Byte offset of its frame.
        offset: u64,
        /// What is wrong with it.
        message: String,
    },
    /// Appending a sample to the journal failed (a full disk, a quota, an
    /// I/O error). The partial line was cut, every worker stopped, and the
    /// journal resumes once the cause is gone.
    #[error(
        "{}: writing sample {sample} failed: {source}; {}, and the batch stopped: {records} samples are safe in the journal; free space (or fix the cause) and rerun the same command to resume",
        path.display(),
        if *rolled_back { "the partial record was removed" } else { "the partial record could not be removed now (the next run cuts it)" }
    )]
    JournalWrite {
        /// The journal.
        path: PathBuf,
        /// The sample being written.
        sample: u64,
        /// Complete records in the journal.
        records: u64,
        /// Whether the partial line was cut at once.
        rolled_back: bool,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A record was not appended because an earlier append failed.
    #[error("{}: sample {sample} not recorded: an earlier write failed ({why})", path.display())]
    JournalStopped {
        /// The journal.
        path: PathBuf,
        /// The sample not written.
        sample: u64,
        /// The first failure.
        why: String,
    },
    /// The output folder holds another batch: different scenario, seed,
    /// sample count or shard.
    #[error(
        "{} already holds a different batch ({differences}); use another --out or delete the folder",
        dir.display()
    )]
    BatchMismatch {
        /// The output folder.
        dir: PathBuf,
        /// What differs, e.g. `seed: 1 in the folder, 2 asked`.
        differences: String,
    },
    /// Another process is writing the same batch folder.
    #[error(
        "{} is in use by another process (its journal is locked); wait for it to finish, or use another --out",
        dir.display()
    )]
    Busy {
        /// The output folder.
        dir: PathBuf,
    },
    /// Shards cannot be merged.
    #[error("cannot merge: {message}")]
    Merge {
        /// What is wrong, naming the shard (`shard 2/4 is missing`).
        message: String,
        /// The shard concerned, `(index, count)`, if one is.
        shard: Option<(u64, u64)>,
    },
    /// Writing an output file failed.
    #[error("{}: {source}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// What went wrong (a serialiser's or the runner's error).
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Rendering a figure failed.
    #[error("figure {}: {source}", path.display())]
    Plot {
        /// The figure's stem (`DIR/error_envelope`).
        path: PathBuf,
        /// What plots said.
        #[source]
        source: plots::PlotError,
    },
}

impl MonteCarloError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        MonteCarloError::Io {
            path: path.into(),
            source,
        }
    }

    /// Whether the input was bad (an argument, the scenario, a folder
    /// holding another batch) rather than a failure while running: the
    /// command lines exit with 2 for it.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            MonteCarloError::InvalidArgument { .. }
                | MonteCarloError::Scenario { .. }
                | MonteCarloError::BatchMismatch { .. }
        )
    }

    pub(crate) fn invalid(
        arg: &'static str,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        MonteCarloError::InvalidArgument {
            arg,
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    pub(crate) fn merge(message: impl Into<String>, shard: Option<(u64, u64)>) -> Self {
        MonteCarloError::Merge {
            message: message.into(),
            shard,
        }
    }

    pub(crate) fn output(
        path: impl Into<PathBuf>,
        e: impl Into<Box<dyn std::error::Error + Send + Sync>>,
    ) -> Self {
        MonteCarloError::Output {
            path: path.into(),
            source: e.into(),
        }
    }
}
