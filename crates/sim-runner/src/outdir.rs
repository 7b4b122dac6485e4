//! The output folder of `airship-sim run`: claimed before the run, written
//! in a staging folder, swapped in when complete.
//!
//! A run locks `--out` itself (an advisory lock on the folder, released even
//! by a kill) from the claim to the end of the swap, so two runs never write
//! one folder and nothing changes under a run between its check and its
//! swap. The staging folder `.run-PID` lives inside `--out`, so the folder
//! may be a mount point or sit in a parent the user cannot write, and keeps
//! its own inode, owner and permissions.
//!
//! The swap moves the previous outputs into `.old-PID`, marks that done
//! (`.old-PID/.complete`), moves the staged outputs in, and removes both
//! hidden folders: renames only, milliseconds. A kill during it is finished
//! by the next claim (the staged outputs are complete before the swap
//! starts), so the folder never stays a mix of two runs.

use std::fs::File;
use std::path::{Path, PathBuf};

use crate::ScenarioError;
use crate::output::is_atomic_temporary;

/// The format tag of an `airship-sim run` folder's `summary.json`: what
/// tells [`OutDir::claim`] that a folder holds a run's outputs.
pub const RUN_FORMAT: &str = "airship-smc run v1";

/// The file a run writes last: a staging folder holding it is complete.
const LAST_FILE: &str = "summary.json";

/// An output folder claimed for one run ([`OutDir::claim`]), its outputs
/// staged until [`OutDir::commit`].
#[derive(Debug)]
pub struct OutDir {
    out: PathBuf,
    staging: PathBuf,
    /// The lock on `out`, held until the value is dropped.
    _lock: Option<File>,
    /// `out` did not exist before the claim.
    created: bool,
    /// The staged outputs were moved in (or deliberately kept).
    done: bool,
}

fn out_error(out: &Path, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::OutDir {
        path: out.to_path_buf(),
        reason: reason.into(),
    }
}

/// `NAME-DIGITS` with `NAME` = `prefix`: one of this module's hidden folders.
fn is_ours(name: &str, prefix: &str) -> bool {
    name.strip_prefix(prefix)
        .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
}

/// A staging or set-aside folder of a run (`.run-PID`, `.old-PID`).
fn is_hidden_folder(name: &str) -> bool {
    is_ours(name, ".run-") || is_ours(name, ".old-")
}

/// Whether `name` is one of the files a run writes at the top of its folder.
fn is_run_file(name: &str) -> bool {
    name == LAST_FILE
        || crate::figures::FIGURE_NAMES
            .iter()
            .any(|f| name == format!("{f}.svg") || name == format!("{f}.png"))
        || is_atomic_temporary(name)
}

/// Whether `dir` is a controller folder of a run: `trace.csv`, an actuated
/// run's `actuators.svg`/`.png` (or their temporaries) and nothing else.
fn is_label_dir(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries.flatten().all(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            let act = crate::figures::ACTUATOR_FIGURE;
            (n == "trace.csv"
                || n == format!("{act}.svg")
                || n == format!("{act}.png")
                || is_atomic_temporary(&n))
                && e.file_type().is_ok_and(|t| t.is_file())
        })
    })
}

/// The entries of `dir` a run's outputs consist of, and the others.
fn entries(dir: &Path) -> Result<(Vec<PathBuf>, Vec<String>), ScenarioError> {
    let (mut ours, mut foreign) = (Vec::new(), Vec::new());
    for e in std::fs::read_dir(dir).map_err(|e| ScenarioError::io(dir, e))? {
        let e = e.map_err(|e| ScenarioError::io(dir, e))?;
        let n = e.file_name().to_string_lossy().into_owned();
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        if is_dir && is_hidden_folder(&n) {
            continue;
        }
        let run_entry = if is_dir {
            crate::scenario::label_ok(&n) && is_label_dir(&e.path())
        } else {
            is_run_file(&n)
        };
        if run_entry {
            ours.push(e.path());
        } else {
            foreign.push(n);
        }
    }
    ours.sort();
    foreign.sort();
    Ok((ours, foreign))
}

/// The scenario hash recorded by the run in `dir`, if its `summary.json`
/// is a run's (`Some(None)`: a run from before hashes were recorded).
fn recorded_run(dir: &Path) -> Result<Option<Option<String>>, ScenarioError> {
    use std::io::Read;
    let path = dir.join(LAST_FILE);
    let mut text = String::new();
    match File::open(&path) {
        Ok(f) => {
            f.take(64 << 20)
                .read_to_string(&mut text)
                .map_err(|e| ScenarioError::io(&path, e))?;
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(ScenarioError::io(&path, e)),
    }
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Ok(None);
    };
    let ours = v.get("format").and_then(|f| f.as_str()) == Some(RUN_FORMAT)
        // Runs written before the format tag: a `runs` array of records.
        || (v.get("format").is_none() && v.get("runs").is_some_and(|r| r.is_array()));
    if !ours {
        return Ok(None);
    }
    Ok(Some(
        v.get("scenario_hash")
            .and_then(|h| h.as_str())
            .map(str::to_string),
    ))
}

/// Moves every entry of `from` into `to` (same file system: renames),
/// refusing to overwrite anything there.
fn move_entries(from: &[PathBuf], to: &Path) -> Result<(), ScenarioError> {
    for p in from {
        let name = p.file_name().unwrap_or_default();
        let dest = to.join(name);
        if std::fs::symlink_metadata(&dest).is_ok() {
            return Err(out_error(
                to,
                format!(
                    "{} appeared while the outputs were being moved in; it is left as it is, and the next run finishes the move",
                    dest.display()
                ),
            ));
        }
        std::fs::rename(p, &dest).map_err(|e| ScenarioError::io(p, e))?;
    }
    Ok(())
}

/// Every entry of `dir`, `.complete` excepted.
fn all_entries(dir: &Path) -> Result<Vec<PathBuf>, ScenarioError> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| ScenarioError::io(dir, e))? {
        let e = e.map_err(|e| ScenarioError::io(dir, e))?;
        if e.file_name() != ".complete" {
            v.push(e.path());
        }
    }
    v.sort();
    Ok(v)
}

/// The swap of [`OutDir::commit`], or its completion after a kill: the
/// previous outputs into `old` (marked complete), then `staging`'s into
/// `out`, then both hidden folders removed.
fn swap(out: &Path, staging: &Path, old: &Path) -> Result<(), ScenarioError> {
    let marker = old.join(".complete");
    if !marker.exists() {
        std::fs::create_dir_all(old).map_err(|e| ScenarioError::io(old, e))?;
        let (previous, _) = entries(out)?;
        move_entries(&previous, old)?;
        File::create(&marker).map_err(|e| ScenarioError::io(&marker, e))?;
    }
    move_entries(&all_entries(staging)?, out)?;
    std::fs::remove_dir_all(staging).map_err(|e| ScenarioError::io(staging, e))?;
    std::fs::remove_dir_all(old).map_err(|e| ScenarioError::io(old, e))?;
    Ok(())
}

impl OutDir {
    /// Checks `out` before anything runs, locks it, and prepares the
    /// staging folder inside it.
    ///
    /// Refuses, with a message saying what to do: a path that exists and is
    /// not a folder (`/dev/null`); a folder another run holds; a folder
    /// holding anything but an `airship-sim run`'s outputs (never deleted,
    /// even with `replace`); a folder holding another scenario's run unless
    /// `replace`. A run of the same scenario (`scenario_hash`) is replaced.
    /// What a killed run left is cleaned first: its staging folder, or a
    /// swap it had begun, which is finished.
    pub fn claim(out: &Path, scenario_hash: &str, replace: bool) -> Result<OutDir, ScenarioError> {
        let cannot = |e: std::io::Error| out_error(out, format!("cannot be created: {e}"));
        let created = match std::fs::symlink_metadata(out) {
            Ok(m) if m.is_dir() => false,
            Ok(m) if m.file_type().is_symlink() && out.is_dir() => false,
            Ok(_) => {
                return Err(out_error(
                    out,
                    "exists and is not a folder; name a new or empty folder",
                ));
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                std::fs::create_dir_all(out).map_err(cannot)?;
                true
            }
            Err(e) => return Err(cannot(e)),
        };
        let mut claim = OutDir {
            out: out.to_path_buf(),
            staging: out.join(format!(".run-{}", std::process::id())),
            _lock: None,
            created,
            done: false,
        };
        let lock = File::open(out).map_err(|e| ScenarioError::io(out, e))?;
        match lock.try_lock() {
            Ok(()) => claim._lock = Some(lock),
            Err(std::fs::TryLockError::WouldBlock) => {
                claim.done = true; // not ours to clean
                return Err(out_error(
                    out,
                    "is in use by another airship-sim run; wait for it, or name another folder",
                ));
            }
            // Where folders cannot be locked, runs go unguarded.
            Err(std::fs::TryLockError::Error(_)) => {}
        }
        claim.recover()?;
        claim.inspect(scenario_hash, replace)?;
        std::fs::create_dir(&claim.staging).map_err(|e| ScenarioError::io(&claim.staging, e))?;
        Ok(claim)
    }

    /// Finishes a swap a kill interrupted, removes dead runs' staging
    /// folders. No live run can own them: this one holds the folder's lock.
    fn recover(&self) -> Result<(), ScenarioError> {
        let (mut runs, mut olds) = (Vec::new(), Vec::new());
        for e in std::fs::read_dir(&self.out).map_err(|e| ScenarioError::io(&self.out, e))? {
            let e = e.map_err(|e| ScenarioError::io(&self.out, e))?;
            let n = e.file_name().to_string_lossy().into_owned();
            if !e.file_type().is_ok_and(|t| t.is_dir()) {
                continue;
            }
            if is_ours(&n, ".run-") {
                runs.push(e.path());
            } else if is_ours(&n, ".old-") {
                olds.push(e.path());
            }
        }
        for old in &olds {
            let pid = old
                .file_name()
                .map(|n| n.to_string_lossy().trim_start_matches(".old-").to_string())
                .unwrap_or_default();
            let staging = self.out.join(format!(".run-{pid}"));
            if staging.join(LAST_FILE).exists() || old.join(".complete").exists() {
                // The staged outputs were complete: finish the swap.
                if staging.is_dir() {
                    swap(&self.out, &staging, old)?;
                } else {
                    std::fs::remove_dir_all(old).map_err(|e| ScenarioError::io(old, e))?;
                }
            } else {
                // The swap had not begun its moves in: put the old back.
                move_entries(&all_entries(old)?, &self.out)?;
                std::fs::remove_dir_all(old).map_err(|e| ScenarioError::io(old, e))?;
            }
        }
        for run in runs.iter().filter(|r| r.exists()) {
            std::fs::remove_dir_all(run).map_err(|e| ScenarioError::io(run, e))?;
        }
        Ok(())
    }

    /// The claim's checks of what `out` holds (hidden folders aside).
    fn inspect(&self, scenario_hash: &str, replace: bool) -> Result<(), ScenarioError> {
        let out = &self.out;
        let (ours, mut foreign) = entries(out)?;
        if ours.is_empty() && foreign.is_empty() {
            return Ok(());
        }
        let recorded = recorded_run(out)?;
        if !foreign.is_empty() || recorded.is_none() {
            foreign.truncate(5);
            let shown: Vec<String> = foreign.iter().map(|n| crate::shorten(n)).collect();
            let what = if shown.is_empty() {
                "its summary.json is not an airship-sim run's".to_string()
            } else {
                format!("it holds {}", shown.join(", "))
            };
            return Err(out_error(
                out,
                format!(
                    "is not empty and is not an airship-sim run's folder ({what}); name a new or empty folder (nothing there is replaced, even with --replace)"
                ),
            ));
        }
        match recorded.flatten() {
            Some(h) if h == scenario_hash => Ok(()),
            _ if replace => Ok(()),
            other => Err(out_error(
                out,
                format!(
                    "holds the outputs of another scenario ({}); add --replace to replace them, or name another folder",
                    other.map_or(
                        "a run from before scenario hashes were recorded".into(),
                        |h| format!("hash {h}, this one is {scenario_hash}")
                    )
                ),
            )),
        }
    }

    /// The folder to write the run's files into.
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// The final folder.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Moves the staged outputs in place of the previous ones. Checks the
    /// folder again first: if files that are not a run's appeared in it
    /// during the run, nothing is moved and the error names the staging
    /// folder, which is kept.
    pub fn commit(mut self) -> Result<(), ScenarioError> {
        let (_, foreign) = entries(&self.out)?;
        if !foreign.is_empty() {
            self.done = true;
            return Err(out_error(
                &self.out,
                format!(
                    "files that are not a run's outputs appeared during the run ({}); nothing was replaced, and this run's outputs are in {}",
                    foreign
                        .iter()
                        .take(5)
                        .map(|n| crate::shorten(n))
                        .collect::<Vec<_>>()
                        .join(", "),
                    self.staging.display()
                ),
            ));
        }
        let old = self.out.join(format!(".old-{}", std::process::id()));
        swap(&self.out, &self.staging, &old)?;
        if let Ok(d) = File::open(&self.out) {
            let _ = d.sync_all();
        }
        self.done = true;
        Ok(())
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.staging);
            if self.created {
                // Only if still empty: a run that failed leaves no folder.
                let _ = std::fs::remove_dir(&self.out);
            }
        }
    }
}
