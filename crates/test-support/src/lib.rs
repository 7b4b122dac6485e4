//! # test-support
//!
//! For the workspace's tests only (a dev-dependency; no library depends
//! on it). Some tests cannot run everywhere: a full disk needs root to
//! mount a small tmpfs, a system test needs the opt-in
//! `AIRSHIP_SMC_SYSTEM_TESTS=1`, a comparison with AVX2 needs the CPU.
//! Such a test is a trial of a `harness = false` test binary run by
//! [`run_trials`]: where it cannot run it is reported as *ignored*, with
//! `SKIPPED` and the reason on stderr, and never counted as passed.
//!
//! ```no_run
//! use test_support::{Tmpfs, run_trials};
//!
//! fn fills_the_disk() {
//!     let fs = Tmpfs::mount(std::path::Path::new("/tmp/t/fs"), "64k");
//!     // ... write until ENOSPC into fs.dir() ...
//! #   let _ = fs;
//! }
//!
//! fn main() -> std::process::ExitCode {
//!     let why = Tmpfs::unavailable(&std::env::temp_dir().join("probe"));
//!     run_trials(&[("fills_the_disk", fills_the_disk)], why)
//! }
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Output};

use libtest_mimic::{Arguments, Trial};

/// Whether the harness was asked only to list its tests (`--list`): then
/// nothing should be set up for them.
pub fn listing() -> bool {
    std::env::args().any(|a| a == "--list")
}

/// Runs `tests` (name, body) as the trials of this test binary, each
/// ignored with `skip`'s reason when it says they cannot run here.
pub fn run_trials(tests: &[(&'static str, fn())], skip: Option<String>) -> ExitCode {
    let trials = tests
        .iter()
        .map(|&(name, test)| {
            Trial::test(name, move || {
                test();
                Ok(())
            })
        })
        .collect();
    run(trials, skip)
}

/// Runs one test, which may own what it needs (a started service), as the
/// only trial of this test binary, ignored when `skip` says why.
pub fn run_trial(
    name: &'static str,
    skip: Option<String>,
    test: impl FnOnce() + Send + 'static,
) -> ExitCode {
    let trial = Trial::test(name, move || {
        test();
        Ok(())
    });
    run(vec![trial], skip)
}

fn run(trials: Vec<Trial>, skip: Option<String>) -> ExitCode {
    let args = Arguments::from_args();
    let trials: Vec<Trial> = trials
        .into_iter()
        .map(|t| {
            if let Some(why) = &skip {
                let _ = writeln!(std::io::stderr(), "\nSKIPPED {}: {why}\n", t.name());
            }
            t.with_ignored_flag(skip.is_some())
        })
        .collect();
    libtest_mimic::run(&args, trials).exit_code()
}

/// A small tmpfs mounted for one test, unmounted when dropped (also on a
/// panic): a real full disk, with no risk to the machine's own.
#[derive(Debug)]
pub struct Tmpfs {
    dir: PathBuf,
}

impl Tmpfs {
    /// Mounts one of `size` (`mount -o size=`, e.g. `"64k"`) at `dir`, or
    /// says why it cannot.
    pub fn try_mount(dir: &Path, size: &str) -> Result<Tmpfs, String> {
        let uid = Command::new("id").arg("-u").output().ok();
        if uid.is_none_or(|o| String::from_utf8_lossy(&o.stdout).trim() != "0") {
            return Err("needs root to mount a small tmpfs (a real full disk)".into());
        }
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        match Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .output()
        {
            Ok(o) if o.status.success() => Ok(Tmpfs {
                dir: dir.to_path_buf(),
            }),
            Ok(o) => Err(format!("mount -t tmpfs failed: {}", stderr(&o))),
            Err(e) => Err(format!("mount cannot run: {e}")),
        }
    }

    /// Mounts one where [`Tmpfs::unavailable`] said one can be.
    pub fn mount(dir: &Path, size: &str) -> Tmpfs {
        Tmpfs::try_mount(dir, size).expect("a tmpfs mounts (it did for the probe)")
    }

    /// Why no tmpfs can be mounted here (`None`: one can), found by
    /// mounting one under `probe`, which is removed after.
    pub fn unavailable(probe: &Path) -> Option<String> {
        let why = Tmpfs::try_mount(&probe.join("fs"), "64k").err();
        let _ = std::fs::remove_dir_all(probe);
        why
    }

    /// The mount point.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Gives the mounted filesystem a new size (space freed or taken).
    pub fn resize(&self, size: &str) {
        let o = Command::new("mount")
            .args(["-o", &format!("remount,size={size}")])
            .arg(&self.dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "remount: {}", stderr(&o));
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.dir).output();
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).trim().to_string()
}
