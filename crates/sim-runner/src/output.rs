//! Writing results: atomic files, `summary.json`, `trace.csv`, the table.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use closed_loop::{Metrics, RunSummary};

use crate::ScenarioError;
use crate::scenario::ControllerEntry;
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

/// A file written atomically as a stream: bytes go to a temporary file
/// in the same folder (named as [`write_atomic`] names it, so
/// [`remove_stale_temporaries`] clears one a kill left), and
/// [`AtomicFile::commit`] flushes it to disk and renames it over the
/// target. Dropped without a commit, the temporary file is removed and the
/// old file stays.
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    file: Option<std::io::BufWriter<std::fs::File>>,
}

impl AtomicFile {
    /// Starts writing `path`.
    pub fn create(path: &Path) -> Result<AtomicFile, ScenarioError> {
        let file_name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!(".{file_name}.tmp-{}", std::process::id()));
        let file = std::fs::File::create(&tmp).map_err(|e| ScenarioError::io(path, e))?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            tmp,
            file: Some(std::io::BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// The target.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes to disk and renames over the target.
    pub fn commit(mut self) -> Result<(), ScenarioError> {
        let result = (|| {
            let file = self.file.take().expect("committed once");
            let file = file.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
            std::fs::rename(&self.tmp, &self.path)
        })();
        result.map_err(|e| {
            let _ = std::fs::remove_file(&self.tmp);
            ScenarioError::io(&self.path, e)
        })
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.as_mut().expect("not committed").write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.as_mut().expect("not committed").flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// One controller's results, as in `summary.json`'s `runs` array: the
/// run's identity and outcome, its [`Metrics`] (flattened: one key each),
/// and what the scenario says of the law.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComparisonRun {
    /// The scenario's label.
    pub label: String,
    /// Legend name.
    pub display: String,
    /// The law (`Ntsmc`, `TsNtsmc`, ...).
    pub controller: &'static str,
    /// `completed` or `diverged`.
    pub outcome: &'static str,
    /// Time of the divergence, s (null if completed).
    pub diverged_at_s: Option<f64>,
    /// Why it diverged (null if completed).
    pub why: Option<String>,
    /// SPEC 7.
    #[serde(flatten)]
    pub metrics: Metrics,
    /// Integration steps.
    pub steps: u64,
    /// Wall-clock time of this run, s.
    pub wall_s: f64,
    /// The law's specified time, s (null for laws without one).
    pub specified_time_s: Option<f64>,
    /// The paper's convergence time for this controller, s, if the scenario gives it.
    pub paper_convergence_s: Option<f64>,
    /// What the actuators did: demanded and achieved peaks, residual, each
    /// channel's range and time at its limits (absent with ideal actuators).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actuators: Option<actuators::ActuatorReport>,
}

impl ComparisonRun {
    /// The record of `entry`'s run `summary`, which took `wall_s`.
    pub fn new(entry: &ControllerEntry, summary: &RunSummary, wall_s: f64) -> Self {
        ComparisonRun {
            label: entry.label.clone(),
            display: entry.display_name().to_string(),
            controller: entry.law.kind(),
            outcome: summary.outcome.name(),
            diverged_at_s: summary.outcome.diverged_at_s(),
            why: summary.outcome.why().map(str::to_string),
            metrics: summary.metrics,
            steps: summary.steps,
            wall_s,
            specified_time_s: entry.law.specified_time_s(),
            paper_convergence_s: entry.paper_convergence_s,
            actuators: summary.actuators.clone(),
        }
    }
}

/// `summary.json` of `airship-sim run`.
#[derive(Clone, Debug, Serialize)]
pub struct ComparisonSummary {
    /// [`RUN_FORMAT`](crate::outdir::RUN_FORMAT): marks the folder as a run's outputs.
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
    pub runs: Vec<ComparisonRun>,
    /// Wall-clock time of the whole comparison, s.
    pub wall_s: f64,
}

/// `trace.csv` as bytes: a header row, then one row per logged sample;
/// floats in shortest round-trip form, so pandas, MATLAB and a re-read give
/// back the exact values. A run with actuators other than `Ideal` adds the
/// achieved wrench `tau_a1..tau_a6` and, for thrusters, each thrust
/// `thrust_<name>` (N), interval means like `u` and `tau`. A law flown
/// with a disturbance observer adds its estimate `d_hat1..d_hat6` (body
/// frame, N and N·m) at each row.
pub fn trace_csv(trace: &Trace) -> Result<Vec<u8>, csv::Error> {
    let act = trace.actuators.as_ref();
    let n_thrust = act.filter(|a| a.thrusters).map_or(0, |a| a.names.len());
    let dob = trace.disturbance.as_ref();
    let width = 37 + act.map_or(0, |_| 6) + n_thrust + dob.map_or(0, |_| 6);
    let mut w = csv::Writer::from_writer(Vec::with_capacity(trace.rows.len() * width * 20));
    let mut header: Vec<String> = TRACE_HEADER.iter().map(|h| h.to_string()).collect();
    if let Some(a) = act {
        header.extend((1..=6).map(|i| format!("tau_a{i}")));
        if a.thrusters {
            header.extend(a.names.iter().map(|n| format!("thrust_{n}")));
        }
    }
    if dob.is_some() {
        header.extend((1..=6).map(|i| format!("d_hat{i}")));
    }
    w.write_record(&header)?;
    let mut buf: Vec<String> = Vec::with_capacity(width);
    for (k, row) in trace.rows.iter().enumerate() {
        buf.clear();
        buf.extend(row.fields().iter().map(|v| v.to_string()));
        if let Some(a) = act {
            buf.extend(a.tau_a[k].iter().map(|v| v.to_string()));
            let m = a.names.len();
            if a.thrusters {
                buf.extend(a.outputs[k * m..(k + 1) * m].iter().map(|v| v.to_string()));
            }
        }
        if let Some(d) = dob {
            buf.extend(d[k].iter().map(|v| v.to_string()));
        }
        w.write_record(&buf)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}

/// The comparison table printed by `airship-sim run`.
pub fn comparison_table(runs: &[ComparisonRun]) -> String {
    let fmt_t = |t: Option<f64>| t.map_or("never".to_string(), |t| format!("{t:.3}"));
    let mut out = String::new();
    out.push_str(&format!(
        "{:<24} {:<10} {:<10} {:>12} {:>12} {:>10} {:>12} {:>10}\n",
        "controller", "law", "outcome", "t_conv (s)", "paper (s)", "diff", "specified", "guard"
    ));
    for r in runs {
        let diff = match (r.metrics.convergence_time_s, r.paper_convergence_s) {
            (Some(t), Some(p)) => format!("{:+.2} %", 100.0 * (t - p) / p),
            _ => "-".into(),
        };
        out.push_str(&format!(
            "{:<24} {:<10} {:<10} {:>12} {:>12} {:>10} {:>12} {:>10}\n",
            r.display,
            r.controller,
            r.outcome,
            fmt_t(r.metrics.convergence_time_s),
            r.paper_convergence_s
                .map_or("-".into(), |p| format!("{p:.2}")),
            diff,
            r.specified_time_s.map_or("-".into(), |p| format!("{p:.1}")),
            r.metrics.guard_activations,
        ));
    }
    for r in runs {
        if let Some(a) = &r.actuators {
            out.push_str(&actuator_lines(&r.display, a));
        }
    }
    out
}

/// What a run's actuators did, in words: per axis the peak the law
/// demanded against the peak achieved, the channels that sat at a limit,
/// the residual and the axes the layout cannot act on.
pub fn actuator_lines(display: &str, a: &actuators::ActuatorReport) -> String {
    let (dem, ach) = (a.peak_demanded.to_array(), a.peak_achieved.to_array());
    let mut out = format!("{display}: actuators\n");
    out.push_str("  axis          demanded peak   achieved peak\n");
    for (i, name) in actuators::AXES.iter().enumerate() {
        // 1 %: a lag alone leaves the achieved peak a hair below the
        // demanded one, which is not a shortfall worth a flag.
        let flag = if dem[i] > ach[i] * 1.01 + 1e-9 {
            "  short of the demand"
        } else {
            ""
        };
        out.push_str(&format!(
            "  {name:<12} {:>14.4} {:>15.4}{flag}\n",
            dem[i], ach[i]
        ));
    }
    for c in &a.channels {
        if c.time_at_max_s > 0.0 || c.time_at_min_s > 0.0 {
            out.push_str(&format!(
                "  {} at its limit {:.3} s (max {}) and {:.3} s (min {})\n",
                c.name, c.time_at_max_s, c.max, c.time_at_min_s, c.min
            ));
        }
    }
    out.push_str(&format!(
        "  allocation residual ||W (tau_c - tau_a)||: peak {:.4}, mean {:.4}\n",
        a.peak_residual, a.mean_residual
    ));
    if !a.unreachable_axes.is_empty() {
        out.push_str(&format!(
            "  the layout cannot act on: {}\n",
            a.unreachable_axes.join(", ")
        ));
    }
    out
}

/// The output folder of one controller's files.
pub fn run_dir(out: &Path, label: &str) -> PathBuf {
    out.join(label)
}

/// Whether `name` is a temporary of [`write_atomic`] (`.NAME.tmp-PID`).
pub(crate) fn is_atomic_temporary(name: &str) -> bool {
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
