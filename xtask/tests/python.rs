//! Issue 15: the Python package, installed as the README says, passes its
//! pytest suite and runs its example.
//!
//! In a fresh virtual environment under the target folder: pip installs
//! the package from `./python` (maturin builds the extension in the
//! workspace's release profile, reusing what this build compiled), then
//! `pytest python/tests` runs against the release binaries and
//! `python/examples/paper_figures.py` draws its figures. The environment
//! is removed at the end. Installing from PyPI changes the machine, so it
//! runs only when asked: `.ci/run` sets `AIRSHIP_SMC_SYSTEM_TESTS=1`;
//! elsewhere it is reported as ignored, with SKIPPED and how to enable it.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const SYSTEM_TESTS_ENV: &str = "AIRSHIP_SMC_SYSTEM_TESTS";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap()
}

/// The target folder this test was built in (`<target>/release/deps/..`).
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.ancestors().nth(3).unwrap().to_path_buf()
}

/// Written to the terminal, past the test harness's capture.
fn say(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// Runs `cmd`, panicking with its output if it fails; returns seconds.
fn run(what: &str, cmd: &mut Command) -> f64 {
    let start = Instant::now();
    let out = cmd.output().unwrap_or_else(|e| panic!("{what}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{what} failed:\n{text}");
    start.elapsed().as_secs_f64()
}

fn main() -> std::process::ExitCode {
    let skip = (std::env::var(SYSTEM_TESTS_ENV).as_deref() != Ok("1")).then(|| {
        format!(
            "installs numpy, pandas, pytest and maturin from PyPI into a virtual environment; run with {SYSTEM_TESTS_ENV}=1 to allow it (.ci/run does)"
        )
    });
    test_support::run_trial(
        "the_python_package_installs_and_passes_its_tests",
        skip,
        the_python_package_installs_and_passes_its_tests,
    )
}

fn the_python_package_installs_and_passes_its_tests() {
    let root = root();
    let target = target_dir();
    let venv = target.join("python-test-venv");
    let _ = std::fs::remove_dir_all(&venv);
    let python = venv.join("bin/python");
    let xtask = PathBuf::from(env!("CARGO_BIN_EXE_xtask"));
    let sim = xtask.with_file_name("airship-sim");
    let started = Instant::now();
    run(
        "python3 -m venv (Debian: apt-get install python3-venv)",
        Command::new("python3").arg("-m").arg("venv").arg(&venv),
    );
    let deps = run(
        "pip install the test dependencies",
        Command::new(&python).args([
            "-m",
            "pip",
            "install",
            "-q",
            "numpy",
            "pandas",
            "pytest",
            "matplotlib",
        ]),
    );
    // The README's command; maturin shares this build's target folder.
    let build = run(
        "pip install ./python",
        Command::new(&python)
            .args(["-m", "pip", "install", "-q", "./python"])
            .current_dir(&root)
            .env("CARGO_TARGET_DIR", &target),
    );
    let tests = run(
        "pytest python/tests",
        Command::new(&python)
            .args(["-m", "pytest", "-q", "python/tests"])
            .current_dir(&root)
            .env("AIRSHIP_SIM", &sim)
            .env("AIRSHIP_XTASK", &xtask)
            .env("CARGO_TARGET_DIR", &target),
    );
    let figures = target.join("python-test-figures");
    let _ = std::fs::remove_dir_all(&figures);
    let example = run(
        "python/examples/paper_figures.py",
        Command::new(&python)
            .arg("python/examples/paper_figures.py")
            .args(["--samples", "16", "--out"])
            .arg(&figures)
            .current_dir(&root),
    );
    for png in ["fig3_xy.png", "convergence_histogram.png"] {
        let len = std::fs::metadata(figures.join(png)).map_or(0, |m| m.len());
        assert!(len > 10_000, "{png}: {len} bytes");
    }
    let _ = std::fs::remove_dir_all(&venv);
    let _ = std::fs::remove_dir_all(&figures);
    say(&format!(
        "\npython package: venv + numpy, pandas, pytest, matplotlib {deps:.1} s, build and install {build:.1} s, pytest {tests:.1} s, example {example:.1} s; {:.1} s in all\n",
        started.elapsed().as_secs_f64()
    ));
}
