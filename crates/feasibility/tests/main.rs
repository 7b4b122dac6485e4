//! Integration tests of the feasibility of `t_s`: a priori (SPEC 9.2) and
//! verified by batches (SPEC 9.3). One binary, modules by half.

mod a_priori;
mod verify;

use std::path::{Path, PathBuf};

use montecarlo::{BatchConfig, Progress};

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh, empty temporary folder unique to this test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("feasibility-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A quiet batch of `samples` on `jobs` threads into `out`.
pub fn cfg(out: &Path, samples: u64, jobs: usize) -> BatchConfig {
    BatchConfig::new(out)
        .samples(samples)
        .jobs(jobs)
        .progress(Progress::Off)
}
