//! Running a scenario's controllers side by side, as `airship-sim run` does.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use closed_loop::{Observer, RunSummary, StepView, fly_one};
use controllers::AnyController;

use crate::outdir::{OutDir, RUN_FORMAT};
use crate::output::{ComparisonRun, ComparisonSummary, run_dir, trace_csv, write_atomic};
use crate::scenario::{ControllerEntry, Prepared, Scenario};
use crate::trace::{Trace, TraceRecorder};
use crate::{CODE_VERSION, ScenarioError, figures};

/// One controller's run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// What `summary.json` says of it.
    pub record: ComparisonRun,
    /// The outcome, metrics and final state.
    pub summary: RunSummary,
    /// The logged rows, if asked for.
    pub trace: Option<Trace>,
}

/// Passes every step on and publishes the simulated time every 2^14
/// steps, for a progress line.
struct Clocked<'a, O> {
    inner: O,
    t_bits: &'a AtomicU64,
    n: u32,
}

impl<O: Observer> Observer for Clocked<'_, O> {
    #[inline(always)]
    fn observe(&mut self, step: &StepView<'_>) {
        self.inner.observe(step);
        self.n = self.n.wrapping_add(1);
        if self.n & 0x3fff == 0 {
            self.t_bits.store(step.time_s.to_bits(), Ordering::Relaxed);
        }
    }
}

/// Runs one controller of the scenario on its single-run plant and times
/// it, publishing its simulated time in `t_bits`.
fn run_one_clocked(
    prepared: &Prepared,
    entry: &ControllerEntry,
    law: &AnyController,
    record_trace: bool,
    t_bits: &AtomicU64,
) -> RunResult {
    let sim = &prepared.sim;
    let (flight, sample) = (prepared.flight(), prepared.sample());
    let start = Instant::now();
    let (summary, trace) = if record_trace && sim.log_every > 0 {
        // Reserve for the rows a run will log (every `log_every`-th step
        // and the final state), but no more than a million up front.
        let rows = (sim.n_steps.div_ceil(sim.log_every) + 1).min(1 << 20) as usize;
        let mut obs = Clocked {
            inner: TraceRecorder::with_capacity(rows)
                .with_actuators(prepared.actuators.as_ref())
                .with_disturbance_estimate(law.observer().is_some()),
            t_bits,
            n: 0,
        };
        let s = fly_one(&flight, law, &sample, &mut obs);
        (s, Some(obs.inner.trace))
    } else {
        let mut obs = Clocked {
            inner: (),
            t_bits,
            n: 0,
        };
        (fly_one(&flight, law, &sample, &mut obs), None)
    };
    t_bits.store(sim.t_end_s().to_bits(), Ordering::Relaxed);
    let wall_s = start.elapsed().as_secs_f64();
    RunResult {
        record: ComparisonRun::new(entry, &summary, wall_s),
        summary,
        trace,
    }
}

/// Every controller of the scenario on its single-run plant, one thread
/// each, results in scenario order.
pub fn run_all(scenario: &Scenario, prepared: &Prepared, record_trace: bool) -> Vec<RunResult> {
    run_all_reporting(scenario, prepared, record_trace, None)
}

/// [`run_all`]; with `progress: Some(every)`, a run that lasts longer than
/// `every` prints a line on stderr every `every`: the simulated time of
/// each controller and an estimate of the time left.
fn run_all_reporting(
    scenario: &Scenario,
    prepared: &Prepared,
    record_trace: bool,
    progress: Option<Duration>,
) -> Vec<RunResult> {
    let clocks: Vec<AtomicU64> = scenario
        .controllers
        .iter()
        .map(|_| AtomicU64::new(0))
        .collect();
    let finished = AtomicBool::new(false);
    let t_end = prepared.sim.t_end_s();
    std::thread::scope(|scope| {
        let handles: Vec<_> = scenario
            .controllers
            .iter()
            .zip(&prepared.controllers)
            .zip(&clocks)
            .map(|((entry, law), clock)| {
                scope.spawn(move || run_one_clocked(prepared, entry, law, record_trace, clock))
            })
            .collect();
        if let Some(every) = progress {
            let (clocks, finished) = (&clocks, &finished);
            scope.spawn(move || {
                let start = Instant::now();
                let mut next = every;
                let tick = every.min(Duration::from_millis(100));
                while !finished.load(Ordering::Relaxed) {
                    std::thread::sleep(tick);
                    let elapsed = start.elapsed();
                    if elapsed < next || finished.load(Ordering::Relaxed) {
                        continue;
                    }
                    next = elapsed + every;
                    let fractions: Vec<f64> = clocks
                        .iter()
                        .map(|c| {
                            (f64::from_bits(c.load(Ordering::Relaxed)) / t_end).clamp(0.0, 1.0)
                        })
                        .collect();
                    let slowest = fractions.iter().copied().fold(1.0, f64::min);
                    let left = if slowest > 0.0 {
                        format!(
                            "about {:.0} s left",
                            elapsed.as_secs_f64() * (1.0 - slowest) / slowest
                        )
                    } else {
                        "time left unknown".into()
                    };
                    let each: Vec<String> = scenario
                        .controllers
                        .iter()
                        .zip(&fractions)
                        .map(|(c, f)| format!("{} {:.0} %", c.label, 100.0 * f))
                        .collect();
                    let _ = writeln!(
                        std::io::stderr(),
                        "airship-sim: {:.1} of {t_end} s simulated ({}); {:.0} s elapsed, {left}",
                        slowest * t_end,
                        each.join(", "),
                        elapsed.as_secs_f64(),
                    );
                }
            });
        }
        // Every run joined before any panic is passed on, so the progress
        // thread is told to stop whatever happened.
        let joined: Vec<_> = handles.into_iter().map(|h| h.join()).collect();
        finished.store(true, Ordering::Relaxed);
        joined
            .into_iter()
            .map(|r| r.unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    })
}

/// What `airship-sim run` produced.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// `summary.json`'s content.
    pub summary: ComparisonSummary,
    /// Files written, in order, at their final place under `out`.
    pub files: Vec<PathBuf>,
}

/// How [`run_and_write`] writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriteOptions {
    /// Render the paper's figures.
    pub figures: bool,
    /// Replace a folder holding another scenario's run (a folder holding
    /// anything else is never replaced).
    pub replace: bool,
    /// A progress line on stderr this often, the first after this long
    /// (`None`: silent). `airship-sim run` uses 10 s.
    pub progress: Option<Duration>,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            figures: true,
            replace: false,
            progress: None,
        }
    }
}

/// Runs the scenario and writes `summary.json`, `<label>/trace.csv` and,
/// with `opts.figures`, the paper's figures into `out`.
///
/// The folder is checked and claimed before anything runs ([`OutDir`]): a
/// path that is not a folder, a folder of other files, or (unless
/// `opts.replace`) another scenario's run are refused. The files are
/// written into a staging folder beside `out` and appear in `out` together
/// when all are written, or not at all; a run of the same scenario already
/// there is replaced whole.
pub fn run_and_write(
    scenario: &Scenario,
    scenario_file: &Path,
    prepared: &Prepared,
    out: &Path,
    opts: &WriteOptions,
) -> Result<Comparison, ScenarioError> {
    let hash = scenario.hash();
    let claim = OutDir::claim(out, &hash, opts.replace)?;
    let staging = claim.staging().to_path_buf();
    let start = Instant::now();
    let results = run_all_reporting(scenario, prepared, true, opts.progress);
    let wall_s = start.elapsed().as_secs_f64();
    let mut files = Vec::new();
    for r in &results {
        let dir = run_dir(&staging, &r.record.label);
        std::fs::create_dir_all(&dir).map_err(|e| ScenarioError::io(&dir, e))?;
        let path = dir.join("trace.csv");
        let bytes = trace_csv(r.trace.as_ref().unwrap_or(&Trace::default())).map_err(|e| {
            ScenarioError::Output {
                path: path.clone(),
                source: Box::new(e),
            }
        })?;
        write_atomic(&path, &bytes)?;
        files.push(path);
    }
    if opts.figures {
        let runs: Vec<(&ControllerEntry, &Trace)> = scenario
            .controllers
            .iter()
            .zip(&results)
            .filter_map(|(e, r)| r.trace.as_ref().map(|t| (e, t)))
            .collect();
        files.extend(figures::paper_figures(&staging, &runs)?);
        for (entry, trace) in &runs {
            let dir = run_dir(&staging, &entry.label);
            if let Some(f) = figures::actuator_figure(&dir, entry.display_name(), trace)? {
                files.extend(f);
            }
        }
    }
    let summary = ComparisonSummary {
        format: RUN_FORMAT,
        scenario: scenario.name.clone(),
        scenario_hash: hash,
        code_version: CODE_VERSION,
        scenario_file: scenario_file.display().to_string(),
        dt_s: prepared.sim.dt_s,
        t_end_s: prepared.sim.t_end_s(),
        position_tol_m: prepared.sim.metrics.position_tol_m,
        runs: results.into_iter().map(|r| r.record).collect(),
        wall_s,
    };
    let path = staging.join("summary.json");
    let mut json = serde_json::to_vec_pretty(&summary).map_err(|e| ScenarioError::Output {
        path: path.clone(),
        source: Box::new(e),
    })?;
    json.push(b'\n');
    write_atomic(&path, &json)?;
    files.push(path);
    claim.commit()?;
    let files = files
        .into_iter()
        .map(|f| {
            f.strip_prefix(&staging)
                .map_or(f.clone(), |rel| out.join(rel))
        })
        .collect();
    Ok(Comparison { summary, files })
}
