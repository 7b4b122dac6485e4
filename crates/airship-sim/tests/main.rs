//! Integration tests of the `airship-sim` command line, run as a user runs
//! it (one binary, modules by theme): `run` and its output folder, `check`
//! and every bad field a scenario can have, `feasibility`, and the limits
//! that keep absurd input from running.

mod cli;
mod feasibility;
mod hardening;
mod validation;

use std::path::PathBuf;

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh, empty temporary folder unique to this test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("airship-sim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
