//! Helpers the batch tests share (the test binary `main` and the
//! full-disk harness `full_disk`).

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use montecarlo::{BatchConfig, Progress, Shard};
use sim_runner::Scenario;

/// A fresh, empty temporary folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("montecarlo-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The paper scenario cut to `t_end_s`, TS-NTSMC controllers only, written
/// to `dir/scenario.ron`.
pub fn short_paper(dir: &Path, t_end_s: f64) -> PathBuf {
    let mut s = Scenario::paper();
    s.name = "paper-short".into();
    s.sim.t_end_s = t_end_s;
    s.controllers.retain(|c| c.law.specified_time_s().is_some());
    assert_eq!(s.controllers.len(), 2);
    let path = dir.join("scenario.ron");
    std::fs::write(&path, s.to_ron()).unwrap();
    path
}

/// The records of `dir`'s journal, in file order (all checks on).
pub fn journal_records(dir: &Path) -> Vec<montecarlo::SampleRecord> {
    montecarlo::journal::JournalReader::open(dir, u64::MAX, Shard::WHOLE)
        .unwrap()
        .map(Result::unwrap)
        .collect()
}

pub fn cfg(out: &Path, samples: u64, jobs: usize) -> BatchConfig {
    BatchConfig::new(out)
        .samples(samples)
        .jobs(jobs)
        .progress(Progress::Off)
}

/// Every final file of a batch folder.
pub const FINAL_FILES: [&str; 9] = [
    "samples.csv",
    "diverged.csv",
    "summary.json",
    "convergence_histogram.svg",
    "convergence_histogram.png",
    "error_envelope.svg",
    "error_envelope.png",
    "sensitivity_scatter.svg",
    "sensitivity_scatter.png",
];

pub fn assert_same_files(a: &Path, b: &Path) {
    for f in FINAL_FILES {
        let x = std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{}: {e}", a.join(f).display()));
        let y = std::fs::read(b.join(f)).unwrap_or_else(|e| panic!("{}: {e}", b.join(f).display()));
        assert!(
            x == y,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}
