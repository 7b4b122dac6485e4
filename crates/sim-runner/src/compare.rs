//! Running a scenario's controllers side by side, as `airship-sim run` does.

use std::path::Path;
use std::time::Instant;

use airship_model::Airship;
use controllers::{AnyController, Controller};
use disturbances::DisturbanceSet;

use crate::output::{RunRecord, Summary, run_dir, trace_csv, write_atomic};
use crate::run::{Observer, RunSummary, simulate_any};
use crate::scenario::{ControllerEntry, Prepared, Scenario};
use crate::trace::{Trace, TraceRecorder};
use crate::{ScenarioError, figures};

/// One controller's run.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// What `summary.json` says of it.
    pub record: RunRecord,
    /// The outcome, metrics and final state.
    pub summary: RunSummary,
    /// The logged rows, if asked for.
    pub trace: Option<Trace>,
}

/// Runs one controller on `plant` (the prepared single-run plant, or a
/// Monte Carlo sample's) and times it.
pub fn run_one(
    prepared: &Prepared,
    entry: &ControllerEntry,
    law: &AnyController,
    plant: &Airship,
    disturbances: &DisturbanceSet,
    record_trace: bool,
) -> RunResult {
    let mut law = *law;
    law.reset();
    let sim = &prepared.sim;
    let start = Instant::now();
    let (summary, trace) = if record_trace && sim.log_every > 0 {
        // Reserve for the rows a run will log, but no more than a million up
        // front: a huge horizon grows the trace as it goes.
        let rows = (sim.n_steps / sim.log_every + 2).min(1 << 20) as usize;
        let mut rec = TraceRecorder::with_capacity(rows);
        let s = simulate_prepared(prepared, &mut law, plant, disturbances, &mut rec);
        (s, Some(rec.trace))
    } else {
        (
            simulate_prepared(prepared, &mut law, plant, disturbances, &mut ()),
            None,
        )
    };
    let wall_s = start.elapsed().as_secs_f64();
    let record = RunRecord::new(
        &entry.label,
        entry.display_name(),
        entry.law.kind(),
        &summary.outcome,
        &summary.metrics,
        summary.steps,
        wall_s,
        entry.law.specified_time_s(),
        entry.paper_convergence_s,
    );
    RunResult {
        record,
        summary,
        trace,
    }
}

/// [`simulate_any`] with a prepared scenario's reference, initial state and settings.
fn simulate_prepared<O: Observer>(
    prepared: &Prepared,
    law: &mut AnyController,
    plant: &Airship,
    disturbances: &DisturbanceSet,
    observer: &mut O,
) -> RunSummary {
    simulate_any(
        plant,
        law,
        &prepared.reference,
        disturbances,
        prepared.initial,
        &prepared.sim,
        &prepared.metrics,
        observer,
    )
}

/// Every controller of the scenario on its single-run plant, one thread
/// each, results in scenario order.
pub fn run_all(scenario: &Scenario, prepared: &Prepared, record_trace: bool) -> Vec<RunResult> {
    std::thread::scope(|scope| {
        let handles: Vec<_> = scenario
            .controllers
            .iter()
            .zip(&prepared.controllers)
            .map(|(entry, law)| {
                scope.spawn(move || {
                    run_one(
                        prepared,
                        entry,
                        law,
                        &prepared.plant,
                        &prepared.disturbances,
                        record_trace,
                    )
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a run thread panicked"))
            .collect()
    })
}

/// What `airship-sim run` produced.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// `summary.json`'s content.
    pub summary: Summary,
    /// Files written, in order.
    pub files: Vec<std::path::PathBuf>,
}

/// Runs the scenario and writes `summary.json`, `<label>/trace.csv` and,
/// with `figures`, the paper's figures into `out` (created if needed).
/// The scenario must already be validated; nothing is written before every
/// run has finished.
pub fn run_and_write(
    scenario: &Scenario,
    scenario_file: &Path,
    prepared: &Prepared,
    out: &Path,
    with_figures: bool,
) -> Result<Comparison, ScenarioError> {
    let start = Instant::now();
    let results = run_all(scenario, prepared, true);
    let wall_s = start.elapsed().as_secs_f64();
    let mut files = Vec::new();
    std::fs::create_dir_all(out).map_err(|e| ScenarioError::io(out, e))?;
    for r in &results {
        let dir = run_dir(out, &r.record.label);
        std::fs::create_dir_all(&dir).map_err(|e| ScenarioError::io(&dir, e))?;
        let path = dir.join("trace.csv");
        let bytes = trace_csv(r.trace.as_ref().unwrap_or(&Trace::default())).map_err(|e| {
            ScenarioError::Output {
                path: path.clone(),
                message: e.to_string(),
            }
        })?;
        write_atomic(&path, &bytes)?;
        files.push(path);
    }
    if with_figures {
        let runs: Vec<(&ControllerEntry, &Trace)> = scenario
            .controllers
            .iter()
            .zip(&results)
            .filter_map(|(e, r)| r.trace.as_ref().map(|t| (e, t)))
            .collect();
        files.extend(figures::paper_figures(out, &runs)?);
    }
    let summary = Summary {
        scenario: scenario.name.clone(),
        scenario_file: scenario_file.display().to_string(),
        dt_s: prepared.sim.dt_s,
        t_end_s: prepared.sim.t_end_s(),
        position_tol_m: prepared.metrics.position_tol_m,
        runs: results.into_iter().map(|r| r.record).collect(),
        wall_s,
    };
    let path = out.join("summary.json");
    let mut json = serde_json::to_vec_pretty(&summary).map_err(|e| ScenarioError::Output {
        path: path.clone(),
        message: e.to_string(),
    })?;
    json.push(b'\n');
    write_atomic(&path, &json)?;
    files.push(path);
    Ok(Comparison { summary, files })
}
