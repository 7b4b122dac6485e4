//! The harness of the tests that cannot run everywhere (a CPU feature, a
//! system service): each is the one trial of its own test binary
//! (`harness = false`), reported as ignored, with `SKIPPED` and the reason
//! on stderr, where it cannot run, and never counted as passed.

use std::io::Write;
use std::process::ExitCode;

use libtest_mimic::{Arguments, Trial};

/// Whether the harness was asked only to list its tests (then nothing is
/// set up for them).
#[allow(dead_code)] // the harnesses that set nothing up do not ask
pub fn listing() -> bool {
    std::env::args().any(|a| a == "--list")
}

/// Runs `test` as the trial `name`, ignored when `skip` says why it
/// cannot run here.
pub fn run_trial(
    name: &'static str,
    skip: Option<String>,
    test: impl FnOnce() + Send + 'static,
) -> ExitCode {
    let args = Arguments::from_args();
    if let Some(why) = &skip {
        let _ = writeln!(std::io::stderr(), "\nSKIPPED {name}: {why}\n");
    }
    let trial = Trial::test(name, move || {
        test();
        Ok(())
    })
    .with_ignored_flag(skip.is_some());
    libtest_mimic::run(&args, vec![trial]).exit_code()
}
