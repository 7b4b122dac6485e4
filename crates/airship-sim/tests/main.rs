//! Integration tests of the `airship-sim` command line, run as a user runs
//! it (one binary, modules by theme): `run` and its output folder, `check`
//! and every bad field a scenario can have, `feasibility`, and the limits
//! that keep absurd input from running.

mod cli;
mod common;
mod feasibility;
mod hardening;
mod replay;
mod validation;

pub use common::{root, temp_dir};
