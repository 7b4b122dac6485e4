//! Writing results: atomic files, `summary.json`, `trace.csv`, the table.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::ScenarioError;
use crate::run::{Metrics, Outcome};
use crate::trace::{TRACE_HEADER, Trace};

/// Writes `bytes` to `path` atomically: to a temporary file in the same
/// folder, flushed to disk, then renamed over `path`. A reader sees the old
/// file or the new one, never a mix; a failure leaves the old file intact.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ScenarioError> {
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{file_name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        ScenarioError::io(path, e)
    })
}

/// One controller's results, as in `summary.json`'s `runs` array.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunRecord {
    /// The scenario's label.
    pub label: String,
    /// Legend name.
    pub display: String,
    /// `Ntsmc`, `TsNtsmc` or `LinearSmc`.
    pub controller: &'static str,
    /// `completed` or `diverged`.
    pub outcome: &'static str,
    /// Time of the divergence, s (null if completed).
    pub diverged_at_s: Option<f64>,
    /// Why it diverged (null if completed).
    pub why: Option<String>,
    /// Position convergence time, s (null if never).
    pub convergence_time_s: Option<f64>,
    /// Attitude convergence time, s (null if never).
    pub attitude_convergence_s: Option<f64>,
    /// Per-axis convergence times, s, `eta` order.
    pub axis_convergence_s: [Option<f64>; 6],
    /// `∫ ||e_pos|| dt`, m·s.
    pub iae: f64,
    /// `∫ ||e_pos||² dt`, m²·s.
    pub ise: f64,
    /// Peak `|tau_i|`, N or N·m.
    pub peak_tau: [f64; 6],
    /// `∫ ||tau||² dt`, N²·s.
    pub control_energy: f64,
    /// Total variation of `u` per second, N/s.
    pub chattering: f64,
    /// Steps with the NTSMC's eps guard active.
    pub guard_activations: u64,
    /// `||e_pos||` at the end, m.
    pub final_position_error_m: f64,
    /// Integration steps.
    pub steps: u64,
    /// Wall-clock time of this run, s.
    pub wall_s: f64,
    /// The TS-NTSMC's specified time, s (null for other laws).
    pub specified_time_s: Option<f64>,
    /// The paper's convergence time for this controller, s, if the scenario gives it.
    pub paper_convergence_s: Option<f64>,
}

impl RunRecord {
    /// Builds the record of one run.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        label: &str,
        display: &str,
        controller: &'static str,
        outcome: &Outcome,
        m: &Metrics,
        steps: u64,
        wall_s: f64,
        specified_time_s: Option<f64>,
        paper_convergence_s: Option<f64>,
    ) -> Self {
        let (diverged_at_s, why) = match outcome {
            Outcome::Completed => (None, None),
            Outcome::Diverged { t_s, why } => (Some(*t_s), Some(why.clone())),
        };
        RunRecord {
            label: label.to_string(),
            display: display.to_string(),
            controller,
            outcome: outcome.name(),
            diverged_at_s,
            why,
            convergence_time_s: m.convergence_time_s,
            attitude_convergence_s: m.attitude_convergence_s,
            axis_convergence_s: m.axis_convergence_s,
            iae: m.iae,
            ise: m.ise,
            peak_tau: m.peak_tau,
            control_energy: m.control_energy,
            chattering: m.chattering,
            guard_activations: m.guard_activations,
            final_position_error_m: m.final_position_error_m,
            steps,
            wall_s,
            specified_time_s,
            paper_convergence_s,
        }
    }
}

/// `summary.json` of `airship-sim run`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// [`RUN_FORMAT`]: marks the folder as a run's outputs.
    pub format: &'static str,
    /// Scenario name.
    pub scenario: String,
    /// The scenario's identity ([`Scenario::hash`](crate::Scenario::hash)).
    pub scenario_hash: String,
    /// The code that ran it ([`CODE_VERSION`](crate::CODE_VERSION)).
    pub code_version: &'static str,
    /// The scenario file, as given (informational).
    pub scenario_file: String,
    /// Step, s.
    pub dt_s: f64,
    /// Horizon, s.
    pub t_end_s: f64,
    /// Position tolerance of the convergence time, m.
    pub position_tol_m: f64,
    /// One record per controller, in scenario order.
    pub runs: Vec<RunRecord>,
    /// Wall-clock time of the whole comparison, s.
    pub wall_s: f64,
}

/// `trace.csv` as bytes: a header row, then one row per logged sample;
/// floats in shortest round-trip form, so pandas, MATLAB and a re-read give
/// back the exact values.
pub fn trace_csv(trace: &Trace) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::with_capacity(trace.rows.len() * 37 * 20));
    w.write_record(TRACE_HEADER)?;
    let mut buf: Vec<String> = Vec::with_capacity(37);
    for row in &trace.rows {
        buf.clear();
        buf.extend(row.fields().iter().map(|v| v.to_string()));
        w.write_record(&buf)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}

/// The comparison table printed by `airship-sim run`.
pub fn table(runs: &[RunRecord]) -> String {
    let fmt_t = |t: Option<f64>| t.map_or("never".to_string(), |t| format!("{t:.3}"));
    let mut out = String::new();
    out.push_str(&format!(
        "{:<24} {:<10} {:<10} {:>12} {:>12} {:>10} {:>12} {:>10}\n",
        "controller", "law", "outcome", "t_conv (s)", "paper (s)", "diff", "specified", "guard"
    ));
    for r in runs {
        let diff = match (r.convergence_time_s, r.paper_convergence_s) {
            (Some(t), Some(p)) => format!("{:+.2} %", 100.0 * (t - p) / p),
            _ => "-".into(),
        };
        out.push_str(&format!(
            "{:<24} {:<10} {:<10} {:>12} {:>12} {:>10} {:>12} {:>10}\n",
            r.display,
            r.controller,
            r.outcome,
            fmt_t(r.convergence_time_s),
            r.paper_convergence_s
                .map_or("-".into(), |p| format!("{p:.2}")),
            diff,
            r.specified_time_s.map_or("-".into(), |p| format!("{p:.1}")),
            r.guard_activations,
        ));
    }
    out
}

/// The output folder of one controller's files.
pub fn run_dir(out: &Path, label: &str) -> PathBuf {
    out.join(label)
}

/// Whether `name` is a temporary of [`write_atomic`] (`.NAME.tmp-PID`).
fn is_atomic_temporary(name: &str) -> bool {
    name.starts_with('.')
        && name.rsplit_once(".tmp-").is_some_and(|(head, pid)| {
            head.len() > 1 && !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())
        })
}

/// Removes the temporaries [`write_atomic`] leaves in `dir` when a process
/// is killed between writing and renaming (`.NAME.tmp-PID`). Only for a
/// folder the caller holds a lock on, so no live writer owns them. Returns
/// what was removed.
pub fn remove_stale_temporaries(dir: &Path) -> Result<Vec<PathBuf>, ScenarioError> {
    let mut removed = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(removed),
        Err(e) => return Err(ScenarioError::io(dir, e)),
    };
    for entry in entries {
        let entry = entry.map_err(|e| ScenarioError::io(dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if is_atomic_temporary(&name) && entry.file_type().is_ok_and(|t| t.is_file()) {
            let path = entry.path();
            std::fs::remove_file(&path).map_err(|e| ScenarioError::io(&path, e))?;
            removed.push(path);
        }
    }
    Ok(removed)
}

/// The format tag of an `airship-sim run` folder's `summary.json`: what
/// tells [`OutDir::claim`] that a folder holds a run's outputs.
pub const RUN_FORMAT: &str = "airship-smc run v1";

/// An output folder claimed for one run: its outputs are written into a
/// staging folder beside it (`.NAME.run-PID`) and appear in `NAME` all at
/// once when [`OutDir::commit`] renames it there, or not at all.
///
/// The staging folder is locked (an advisory lock, released even by a
/// kill), so a later claim can tell a live run's staging folder from a dead
/// one's and removes only the latter.
#[derive(Debug)]
pub struct OutDir {
    out: PathBuf,
    staging: PathBuf,
    _lock: std::fs::File,
    committed: bool,
}

fn out_error(out: &Path, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::OutDir {
        path: out.to_path_buf(),
        reason: reason.into(),
    }
}

/// Whether `name` is one of the files an `airship-sim run` writes at the
/// top of its folder.
fn is_run_file(name: &str) -> bool {
    name == "summary.json"
        || crate::figures::FIGURE_NAMES
            .iter()
            .any(|f| name == format!("{f}.svg") || name == format!("{f}.png"))
        || is_atomic_temporary(name)
}

/// Whether `dir` is a controller folder of a run: `trace.csv` (or its
/// temporary) and nothing else.
fn is_label_dir(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries.flatten().all(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            (n == "trace.csv" || is_atomic_temporary(&n))
                && e.file_type().is_ok_and(|t| t.is_file())
        })
    })
}

/// The scenario hash recorded by the run in `out`, if its `summary.json`
/// is a run's (`None` inside: a run from before hashes were recorded).
fn recorded_run(out: &Path) -> Result<Option<Option<String>>, ScenarioError> {
    use std::io::Read;
    let path = out.join("summary.json");
    let mut text = String::new();
    match std::fs::File::open(&path) {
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

impl OutDir {
    /// Checks `out` before anything runs and prepares its staging folder.
    ///
    /// Refuses, with a message saying what to do: a path that exists and is
    /// not a folder (`/dev/null`); a folder holding anything but an
    /// `airship-sim run`'s outputs (never deleted, even with `replace`); a
    /// folder holding another scenario's run unless `replace`. A folder
    /// holding a run of the same scenario (`scenario_hash`) is replaced.
    /// Staging folders of runs that died are removed, and a folder a kill
    /// left set aside mid-replacement is put back first.
    pub fn claim(out: &Path, scenario_hash: &str, replace: bool) -> Result<OutDir, ScenarioError> {
        let name = out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| n != "." && n != "..")
            .ok_or_else(|| out_error(out, "must name a folder (not `.`, `..` or a root)"))?;
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| ScenarioError::io(&parent, e))?;
        Self::recover(&parent, &name, out)?;
        Self::inspect(out, scenario_hash, replace)?;
        let staging = parent.join(format!(".{name}.run-{}", std::process::id()));
        if staging.exists() {
            std::fs::remove_dir_all(&staging).map_err(|e| ScenarioError::io(&staging, e))?;
        }
        std::fs::create_dir(&staging).map_err(|e| ScenarioError::io(&staging, e))?;
        let lock = std::fs::File::open(&staging).map_err(|e| ScenarioError::io(&staging, e))?;
        // Best effort: where directories cannot be locked, stale staging
        // folders are simply not cleaned.
        let _ = lock.try_lock();
        Ok(OutDir {
            out: out.to_path_buf(),
            staging,
            _lock: lock,
            committed: false,
        })
    }

    /// Removes dead runs' staging folders beside `out`; puts back a folder
    /// set aside by a replacement that was killed between its two renames.
    fn recover(parent: &Path, name: &str, out: &Path) -> Result<(), ScenarioError> {
        let Ok(entries) = std::fs::read_dir(parent) else {
            return Ok(());
        };
        let (run_prefix, old_prefix) = (format!(".{name}.run-"), format!(".{name}.old-"));
        let mut olds = Vec::new();
        for e in entries.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            let is_run = n.starts_with(&run_prefix);
            let is_old = n.starts_with(&old_prefix);
            if !(is_run || is_old) || !e.file_type().is_ok_and(|t| t.is_dir()) {
                continue;
            }
            let path = e.path();
            let Ok(f) = std::fs::File::open(&path) else {
                continue;
            };
            // A live run holds its folders' locks: leave them alone.
            if f.try_lock().is_err() {
                continue;
            }
            drop(f);
            if is_old {
                olds.push(path);
            } else {
                std::fs::remove_dir_all(&path).map_err(|e| ScenarioError::io(&path, e))?;
            }
        }
        for old in olds {
            if !out.exists() {
                std::fs::rename(&old, out).map_err(|e| ScenarioError::io(&old, e))?;
            } else {
                std::fs::remove_dir_all(&old).map_err(|e| ScenarioError::io(&old, e))?;
            }
        }
        Ok(())
    }

    fn inspect(out: &Path, scenario_hash: &str, replace: bool) -> Result<(), ScenarioError> {
        let meta = match std::fs::symlink_metadata(out) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(ScenarioError::io(out, e)),
        };
        if !meta.is_dir() {
            return Err(out_error(
                out,
                "exists and is not a folder; name a new or empty folder",
            ));
        }
        let mut foreign = Vec::new();
        let mut any = false;
        for e in std::fs::read_dir(out).map_err(|e| ScenarioError::io(out, e))? {
            let e = e.map_err(|e| ScenarioError::io(out, e))?;
            any = true;
            let n = e.file_name().to_string_lossy().into_owned();
            let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
            let ours = if is_dir {
                is_label_dir(&e.path())
            } else {
                is_run_file(&n)
            };
            if !ours {
                foreign.push(n);
            }
        }
        if !any {
            return Ok(());
        }
        let recorded = recorded_run(out)?;
        if !foreign.is_empty() || recorded.is_none() {
            foreign.sort();
            let shown: Vec<String> = foreign.iter().take(5).map(|n| crate::shorten(n)).collect();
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
                        "one run before scenario hashes were recorded".into(),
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

    /// Moves the staged outputs into place: the previous folder (if any)
    /// is set aside, the staging folder renamed to `out`, the old one
    /// removed. A failure puts the previous folder back.
    pub fn commit(mut self) -> Result<(), ScenarioError> {
        let out = self.out.clone();
        let occupied = std::fs::read_dir(&out).is_ok_and(|mut d| d.next().is_some());
        if occupied {
            let name = out
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let old = out.with_file_name(format!(".{name}.old-{}", std::process::id()));
            std::fs::rename(&out, &old).map_err(|e| ScenarioError::io(&out, e))?;
            // Locked like the staging folder, so a claim racing this one
            // does not take it for a dead run's.
            let old_lock = std::fs::File::open(&old).ok();
            if let Some(f) = &old_lock {
                let _ = f.try_lock();
            }
            if let Err(e) = std::fs::rename(&self.staging, &out) {
                let _ = std::fs::rename(&old, &out);
                return Err(ScenarioError::io(&out, e));
            }
            drop(old_lock);
            std::fs::remove_dir_all(&old).map_err(|e| ScenarioError::io(&old, e))?;
        } else {
            if out.is_dir() {
                // An empty folder: rename(2) replaces it, but not on every
                // platform; remove it first.
                std::fs::remove_dir(&out).map_err(|e| ScenarioError::io(&out, e))?;
            }
            std::fs::rename(&self.staging, &out).map_err(|e| ScenarioError::io(&out, e))?;
        }
        if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty())
            && let Ok(d) = std::fs::File::open(parent)
        {
            let _ = d.sync_all();
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}
