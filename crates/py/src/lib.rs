//! `airship_smc._native`: the Python door to the toolkit (PyO3).
//!
//! A thin layer over the runner and the batch engine, with no physics or
//! statistics of its own: a [`sim_runner::Scenario`] is loaded from a file,
//! RON text or a dict of the same field names (validated as the CLI
//! validates it); [`sim_runner::run_all`] flies its controllers; a Monte
//! Carlo batch is [`montecarlo::run_samples`] over the samples, summarised
//! by [`montecarlo::BatchAcc`] into the `summary.json` of
//! `cargo xtask montecarlo`, with the columns of its `samples.csv`;
//! [`sim_runner::feasibility`], [`tuning::tune`] and
//! [`identification::identify`] are called as their command lines call
//! them. Computation runs with the GIL released. The Python package
//! (`python/airship_smc`) wraps these functions in typed results and
//! pandas frames.
//!
//! Errors raise `ScenarioError`, `MonteCarloError`, `TuneError` or
//! `IdentifyError` (all `ValueError`s)
//! with the CLI's message and, as attributes, the field path and, for a
//! file, its path, line and column.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use closed_loop::Isa;
use feasibility::{Feasibility, FeasibilityError, FeasibilityOptions};
use montecarlo::table::{Cell, Kind};
use montecarlo::{BatchAcc, EXACT_UP_TO, Manifest, MonteCarloError, SampleRecord};
use numpy::IntoPyArray;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use sim_runner::{Limits, MAX_SCENARIO_BYTES, Scenario, ScenarioError};

create_exception!(
    _native,
    ScenarioErrorPy,
    PyValueError,
    "A scenario that cannot be read or is invalid: the CLI's message, with `field`, `path`, `line` and `col` attributes (None where they do not apply)."
);
create_exception!(
    _native,
    TuneErrorPy,
    PyValueError,
    "A tuning that cannot run (a bad argument or `tuning:` section, an output folder holding another tuning): the CLI's message, with `field`, `path`, `line` and `col` attributes (None where they do not apply)."
);
create_exception!(
    _native,
    IdentifyErrorPy,
    PyValueError,
    "An identification that cannot run (a log refused, a bad `fit` or argument, logs that do not match the scenario): the CLI's message, with `field`, `path`, `row` and `column` attributes (None where they do not apply)."
);
create_exception!(
    _native,
    MonteCarloErrorPy,
    PyValueError,
    "A Monte Carlo batch that cannot run (bad arguments, a sample's plant or disturbances refused): the CLI's message, with a `field` attribute."
);

/// Sets an exception's context attributes (None where they do not apply;
/// setting them on a fresh exception instance cannot fail).
fn with_context(
    err: PyErr,
    field: Option<String>,
    path: Option<String>,
    line: Option<usize>,
    col: Option<usize>,
) -> PyErr {
    Python::attach(|py| {
        let v = err.value(py);
        let _ = v.setattr("field", field);
        let _ = v.setattr("path", path);
        let _ = v.setattr("line", line);
        let _ = v.setattr("col", col);
    });
    err
}

/// A `ScenarioError` exception with the CLI's message and its context.
fn scenario_err(e: &ScenarioError) -> PyErr {
    // The CLI's limit flags are arguments of `run` / `montecarlo` here.
    let message = e
        .to_string()
        .replace("--max-steps", "max_steps=")
        .replace("--max-trace-rows", "max_trace_rows=");
    let err = ScenarioErrorPy::new_err(message);
    let (field, path, line, col) = match e {
        ScenarioError::Parse {
            path,
            line,
            col,
            field,
            ..
        } => (field.clone(), Some(path.clone()), Some(*line), Some(*col)),
        ScenarioError::Invalid {
            field,
            path,
            location,
            ..
        } => (
            Some(field.clone()),
            path.clone(),
            location.map(|l| l.0),
            location.map(|l| l.1),
        ),
        ScenarioError::Io { path, .. } | ScenarioError::Unreadable { path, .. } => {
            (None, Some(path.clone()), None, None)
        }
        _ => (None, None, None, None),
    };
    let path = path.map(|p| p.display().to_string());
    with_context(err, field, path, line, col)
}

/// A `MonteCarloError` exception (a scenario error inside it keeps its
/// class and context).
fn montecarlo_err(e: MonteCarloError) -> PyErr {
    if let MonteCarloError::Scenario { source, .. } = &e {
        return scenario_err(source);
    }
    // The CLI's flags are this function's arguments here.
    let (message, field) = match &e {
        MonteCarloError::InvalidArgument { arg, value, reason } => {
            let arg = arg.trim_start_matches("--");
            (format!("{arg} = {value}: {reason}"), Some(arg.to_string()))
        }
        _ => (e.to_string(), None),
    };
    let err = MonteCarloErrorPy::new_err(message);
    Python::attach(|py| {
        let _ = err.value(py).setattr("field", field);
    });
    err
}

/// A dict's field path as the CLI writes it (`controllers[1].law.t_s`: an
/// enum's variant is not a field); `None` at the root.
fn field_path(path: &serde_path_to_error::Path) -> Option<String> {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for seg in path.iter() {
        match seg {
            Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            Segment::Map { key } => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key);
            }
            Segment::Enum { .. } | Segment::Unknown => {}
        }
    }
    (!out.is_empty()).then_some(out)
}

/// A serde value to Python: dicts, lists, floats and None, as `json.load`
/// gives for the same value in JSON (so a summary compares equal to the
/// CLI's `summary.json`), but for non-finite floats, which stay floats.
fn to_py<'py, T: serde::Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let v = pythonize::pythonize(py, value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    tuples_to_lists(v)
}

/// pythonize writes fixed-size arrays and tuples as Python tuples; JSON
/// readers give lists.
fn tuples_to_lists(v: Bound<'_, PyAny>) -> PyResult<Bound<'_, PyAny>> {
    if let Ok(t) = v.cast::<PyTuple>() {
        let items = t
            .iter()
            .map(tuples_to_lists)
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(PyList::new(v.py(), items)?.into_any());
    }
    if let Ok(l) = v.cast::<PyList>() {
        for i in 0..l.len() {
            l.set_item(i, tuples_to_lists(l.get_item(i)?)?)?;
        }
    } else if let Ok(d) = v.cast::<PyDict>() {
        for (k, x) in d.iter() {
            d.set_item(k, tuples_to_lists(x)?)?;
        }
    }
    Ok(v)
}

/// A validated scenario: the RON's contents and what the runner built
/// from them. Immutable; edit with `to_dict` / `with_changes`.
#[pyclass(frozen, module = "airship_smc._native", name = "Scenario")]
struct PyScenario {
    inner: Arc<Loaded>,
}

struct Loaded {
    /// Validated (every constructor checks it as `Scenario::prepare` does;
    /// a call prepares it again with its own limits).
    scenario: Scenario,
    /// The file it came from, if any (`None` for text or a dict).
    path: Option<PathBuf>,
    /// The RON it was read from (a file's or text's; `None` for a dict),
    /// whose `tuning:` section `tune` reads.
    text: Option<String>,
}

impl PyScenario {
    /// A validated `scenario`. The cost limits are checked when it runs,
    /// against that call's arguments.
    fn new(scenario: Scenario, path: Option<PathBuf>, text: Option<String>) -> Self {
        PyScenario {
            inner: Arc::new(Loaded {
                scenario,
                path,
                text,
            }),
        }
    }
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a RON scenario file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        // What Scenario::load does (parse, then validate: an error names
        // the file, line, column and field), keeping the text.
        let (scenario, text) = py
            .detach(|| {
                let text = sim_runner::scenario::read_capped(&path, MAX_SCENARIO_BYTES)?;
                Ok((Scenario::from_ron_with(&text, &path, &Limits::NONE)?, text))
            })
            .map_err(|e: ScenarioError| scenario_err(&e))?;
        Ok(PyScenario::new(scenario, Some(path), Some(text)))
    }

    /// Parses and validates RON text (`path` names it in messages).
    #[staticmethod]
    #[pyo3(signature = (text, path = "<string>"))]
    fn from_ron(py: Python<'_>, text: &str, path: &str) -> PyResult<Self> {
        let file = PathBuf::from(path);
        let scenario = py
            .detach(|| Scenario::from_ron_with(text, &file, &Limits::NONE))
            .map_err(|e| scenario_err(&e))?;
        Ok(PyScenario::new(scenario, None, Some(text.to_string())))
    }

    /// Builds and validates a scenario from a dict of the RON's field
    /// names and units (as `to_dict` gives; enums are `{"Variant": {...}}`
    /// or `"Variant"`).
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let mut de = pythonize::Depythonizer::from_object(d);
        let scenario: Scenario = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let field = field_path(e.path());
            let message = match &field {
                Some(f) => format!("`{f}`: {}", e.inner()),
                None => e.inner().to_string(),
            };
            with_context(ScenarioErrorPy::new_err(message), field, None, None, None)
        })?;
        // What a file's parse validates (Scenario::from_ron_with).
        d.py()
            .detach(|| scenario.prepare_with(&Limits::NONE))
            .map_err(|e| scenario_err(&e))?;
        Ok(PyScenario::new(scenario, None, None))
    }

    /// The scenario as a dict (nested dicts and lists, floats in SI units).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.scenario)
    }

    /// The scenario as RON text (what `airship-sim` reads).
    fn to_ron(&self) -> String {
        self.inner.scenario.to_ron()
    }

    /// Its name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.scenario.name
    }

    /// The file it was loaded from (None for text or a dict).
    #[getter]
    fn path(&self) -> Option<String> {
        self.inner.path.as_ref().map(|p| p.display().to_string())
    }

    /// The controllers' labels, in scenario order.
    #[getter]
    fn controllers(&self) -> Vec<String> {
        let c = &self.inner.scenario.controllers;
        c.iter().map(|e| e.label.clone()).collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, controllers={:?})",
            self.inner.scenario.name,
            self.controllers()
        )
    }
}

/// A column of the per-sample table, filled row by row.
enum Column {
    U64(Vec<u64>),
    F64(Vec<f64>),
    Text(Vec<Option<String>>),
    Bool(Vec<Option<bool>>),
}

impl Column {
    fn new(kind: Kind) -> Self {
        match kind {
            Kind::U64 => Column::U64(Vec::new()),
            Kind::F64 | Kind::OptF64 => Column::F64(Vec::new()),
            Kind::Text | Kind::OptText => Column::Text(Vec::new()),
            Kind::OptBool => Column::Bool(Vec::new()),
        }
    }

    fn push(&mut self, cell: &Cell<'_>) {
        match (self, cell) {
            (Column::U64(v), Cell::U64(x)) => v.push(*x),
            (Column::F64(v), Cell::F64(x)) => v.push(*x),
            (Column::F64(v), Cell::OptF64(x)) => v.push(x.unwrap_or(f64::NAN)),
            (Column::Text(v), Cell::Text(x)) => v.push(Some(x.to_string())),
            (Column::Text(v), Cell::OptText(x)) => v.push(x.map(str::to_string)),
            (Column::Bool(v), Cell::OptBool(x)) => v.push(*x),
            _ => unreachable!("montecarlo::table::cells follows columns()"),
        }
    }

    /// Its pandas dtype.
    fn dtype(&self) -> &'static str {
        match self {
            Column::U64(_) => "uint64",
            Column::F64(_) => "float64",
            Column::Text(_) => "string",
            Column::Bool(_) => "boolean",
        }
    }

    fn into_py(self, py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
        Ok(match self {
            Column::U64(v) => v.into_pyarray(py).into_any(),
            Column::F64(v) => v.into_pyarray(py).into_any(),
            Column::Text(v) => PyList::new(py, v)?.into_any(),
            Column::Bool(v) => PyList::new(py, v)?.into_any(),
        })
    }
}

/// One controller's `(label, summary, trace columns)`.
type RunTuple<'py> = (String, Bound<'py, PyAny>, Option<Bound<'py, PyDict>>);

/// Flies every controller of `scenario` on its single-run plant (one
/// thread per controller, the GIL released), within the CLI's limits on
/// steps and trace rows (`max_steps`, `max_trace_rows`: its defaults). Returns, per controller in
/// scenario order, `(label, summary, trace)`: the summary as in
/// `summary.json`'s `runs`, the trace a dict of column arrays (the
/// columns of `trace.csv`) or None without `trace`.
#[pyfunction]
#[pyo3(name = "run", signature = (scenario, trace = true, max_steps = None, max_trace_rows = None))]
fn run_py<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    trace: bool,
    max_steps: Option<u64>,
    max_trace_rows: Option<u64>,
) -> PyResult<Vec<RunTuple<'py>>> {
    let inner = Arc::clone(&scenario.inner);
    // The CLI's limits (its defaults unless given), checked before any step.
    let limits = Limits {
        max_steps: max_steps.unwrap_or(Limits::DEFAULT_MAX_STEPS),
        max_trace_rows: trace.then(|| max_trace_rows.unwrap_or(Limits::DEFAULT_MAX_TRACE_ROWS)),
    };
    let results = py
        .detach(|| {
            let prepared = inner.scenario.prepare_with(&limits)?;
            Ok(sim_runner::run_all(&inner.scenario, &prepared, trace))
        })
        .map_err(|e: ScenarioError| scenario_err(&e))?;
    results
        .into_iter()
        .map(|r| {
            let summary = to_py(py, &r.record)?;
            let trace = r.trace.map(|t| trace_columns(py, t)).transpose()?;
            Ok((r.record.label.clone(), summary, trace))
        })
        .collect()
}

/// `trace.csv`'s columns as arrays (moved, not copied, into numpy).
fn trace_columns(py: Python<'_>, t: sim_runner::trace::Trace) -> PyResult<Bound<'_, PyDict>> {
    let n = t.rows.len();
    let mut cols: Vec<(String, Vec<f64>)> = sim_runner::trace::TRACE_HEADER
        .iter()
        .map(|h| (h.to_string(), Vec::with_capacity(n)))
        .collect();
    for row in &t.rows {
        for (c, v) in cols.iter_mut().zip(row.fields()) {
            c.1.push(v);
        }
    }
    if let Some(a) = &t.actuators {
        for i in 0..6 {
            let v = a.tau_a.iter().map(|w| w[i]).collect();
            cols.push((format!("tau_a{}", i + 1), v));
        }
        if a.thrusters {
            let m = a.names.len();
            for (j, name) in a.names.iter().enumerate() {
                let v = (0..n).map(|k| a.outputs[k * m + j]).collect();
                cols.push((format!("thrust_{name}"), v));
            }
        }
    }
    let d = PyDict::new(py);
    for (name, v) in cols {
        d.set_item(name, v.into_pyarray(py))?;
    }
    Ok(d)
}

/// Runs samples `0..samples` of the batch with master seed `seed` on
/// `jobs` threads (None: one per core), the GIL released while they fly.
/// The calling thread folds their records in sample order as they come,
/// and at least every 100 ms calls `progress(done, total)` when samples
/// were added (with the GIL) and checks for Ctrl-C; an exception from
/// either stops the batch (the workers finish the groups they are flying).
/// Returns `(columns, dtypes, summary)`: the columns of `samples.csv`
/// (arrays of numbers, lists of text and optional booleans; a missing
/// number is NaN), each column's pandas dtype, and `summary.json`: the
/// values of `cargo xtask montecarlo` with this seed and `--max-steps`.
#[pyfunction]
#[pyo3(name = "montecarlo", signature = (scenario, samples, seed, jobs = None, progress = None, max_steps = None))]
fn montecarlo_py<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    samples: u64,
    seed: u64,
    jobs: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    max_steps: Option<u64>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>, Bound<'py, PyAny>)> {
    // The CLI's checks, with its messages (named after the arguments).
    let mut config = montecarlo::BatchConfig::new(".")
        .samples(samples)
        .seed(seed);
    config.jobs = jobs;
    config.validate().map_err(montecarlo_err)?;
    let threads =
        jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let inner = Arc::clone(&scenario.inner);
    let sc = &inner.scenario;
    let limits = Limits {
        max_steps: max_steps.unwrap_or(Limits::DEFAULT_MAX_STEPS),
        max_trace_rows: None,
    };
    let prep = py
        .detach(|| sc.prepare_with(&limits))
        .map_err(|e| scenario_err(&e))?;
    let file = inner
        .path
        .as_ref()
        .map_or_else(|| "<python>".to_string(), |p| p.display().to_string());
    let manifest = Manifest::new(&sc.name, &file, sc.to_ron(), seed, samples, None);
    manifest.check_size().map_err(montecarlo_err)?;

    let isa = Isa::detect();
    let group = isa.lanes() as u64;
    let n_groups = samples.div_ceil(group);
    let defs = montecarlo::table::columns(sc);
    let mut columns: Vec<Column> = defs.iter().map(|c| Column::new(c.kind)).collect();
    let mut acc = BatchAcc::new(sc, EXACT_UP_TO);
    let actuated = !sc.actuators.is_ideal();
    let mut fold = |records: &[SampleRecord]| {
        let mut cells = Vec::new();
        for rec in records {
            acc.push(rec);
            for run in &rec.runs {
                montecarlo::table::cells(seed, actuated, rec, run, &mut cells);
                for (col, cell) in columns.iter_mut().zip(&cells) {
                    col.push(cell);
                }
            }
        }
    };

    // Workers take groups in order from one counter, so the records that
    // wait for an earlier group are at most a few groups' (memory does not
    // grow with the sample count).
    let next_group = AtomicU64::new(0);
    let stop = AtomicBool::new(false);
    type Message = (u64, Result<Vec<SampleRecord>, MonteCarloError>);
    let (tx, mut rx) = mpsc::channel::<Message>();
    let outcome: PyResult<()> = std::thread::scope(|scope| {
        for _ in 0..threads.min(n_groups.max(1) as usize) {
            let (tx, next_group, stop, prep) = (tx.clone(), &next_group, &stop, &prep);
            scope.spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let g = next_group.fetch_add(1, Ordering::Relaxed);
                    if g >= n_groups {
                        break;
                    }
                    let ks: Vec<u64> = (g * group..((g + 1) * group).min(samples)).collect();
                    let records = montecarlo::run_samples(sc, prep, seed, &ks, isa);
                    if tx.send((g, records)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut waiting: BTreeMap<u64, Vec<SampleRecord>> = BTreeMap::new();
        let (mut folded, mut done, mut reported) = (0u64, 0u64, 0u64);
        let result = loop {
            let (msg, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(100)), rx));
            rx = back;
            match msg {
                Ok((g, Ok(records))) => {
                    waiting.insert(g, records);
                }
                Ok((_, Err(e))) => break Err(montecarlo_err(e)),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break Ok(()),
            }
            while let Some(records) = waiting.remove(&folded) {
                fold(&records);
                done += records.len() as u64;
                folded += 1;
            }
            if done > reported {
                reported = done;
                if let Some(cb) = &progress
                    && let Err(e) = cb.call1((done, samples))
                {
                    break Err(e);
                }
            }
            if let Err(e) = py.check_signals() {
                break Err(e);
            }
        };
        // Stop the workers and wait for them without the GIL.
        stop.store(true, Ordering::Relaxed);
        py.detach(move || for _ in rx {});
        result
    });
    outcome?;
    let summary = py.detach(|| acc.summary(&manifest, sc, &prep, None));
    let (table, dtypes) = (PyDict::new(py), PyDict::new(py));
    for (def, col) in defs.iter().zip(columns) {
        dtypes.set_item(&def.name, col.dtype())?;
        table.set_item(&def.name, col.into_py(py)?)?;
    }
    Ok((table, dtypes, to_py(py, &summary)?))
}

/// The feasibility of `t_s` (SPEC 9) for each TS-NTSMC of the scenario
/// (or `controller` only): the `feasibility.json` of `airship-sim
/// feasibility` as a dict. `t_s` is the grid of specified times (None:
/// the CLI's 1 to 100 s in 100 steps); `step_s` the integration step.
#[pyfunction]
#[pyo3(name = "feasibility", signature = (scenario, t_s = None, step_s = 0.01, controller = None))]
fn feasibility_py<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    t_s: Option<Vec<f64>>,
    step_s: f64,
    controller: Option<String>,
) -> PyResult<Bound<'py, PyAny>> {
    let options = FeasibilityOptions {
        t_s: t_s.unwrap_or_else(|| FeasibilityOptions::grid(1.0, 100.0, 100)),
        step_s,
        controller,
    };
    let inner = Arc::clone(&scenario.inner);
    let f: Feasibility = py
        .detach(|| {
            let prepared = inner.scenario.prepare_with(&Limits::NONE)?;
            feasibility::feasibility(&inner.scenario, &prepared, &options)
        })
        .map_err(|e| match e {
            FeasibilityError::Scenario(s) => scenario_err(&s),
            other => PyValueError::new_err(other.to_string()),
        })?;
    to_py(py, &f)
}

/// A `TuneError` exception (scenario and batch errors keep their class).
fn tune_err(e: tuning::TuneError) -> PyErr {
    use tuning::TuneError as E;
    let (message, field, path, line, col) = match e {
        E::Scenario { source } => return scenario_err(&source),
        E::Batch { source } => return montecarlo_err(*source),
        E::InvalidArgument { arg, value, reason } => {
            // The CLI's `--max-evals` is `max_evals` here, its repeated
            // `--param` and `--limit` the lists `params` and `limits`.
            let arg = match arg {
                "--param" => "params".to_string(),
                "--limit" => "limits".to_string(),
                a => a.trim_start_matches("--").replace('-', "_"),
            };
            (
                format!("{arg} = {value}: {reason}"),
                Some(arg),
                None,
                None,
                None,
            )
        }
        E::Section {
            ref path,
            line,
            col,
            ref field,
            ..
        } => (
            e.to_string(),
            Some(field.clone()),
            Some(path.display().to_string()),
            Some(line),
            Some(col),
        ),
        other => (other.to_string(), None, None, None, None),
    };
    with_context(TuneErrorPy::new_err(message), field, path, line, col)
}

/// Tunes one controller's gains over the dispersion (SPEC 9.4), as
/// `cargo xtask tune` does with the same arguments (each overrides the
/// scenario's `tuning:` section field of its name): candidates and the
/// journal under `out` (a rerun resumes), then `tune.json` and
/// `tuned.ron`. Returns `(report, files)`: `tune.json` as a dict and the
/// files written. The GIL is released while candidates fly.
#[pyfunction]
#[pyo3(name = "tune", signature = (
    scenario, out, *, controller = None, params = Vec::new(), objective = None,
    max_diverged = None, min_converged_by_t_s = None, limits = Vec::new(), optimiser = None,
    samples = None, seed = None, holdout_samples = None, holdout_seed = None,
    max_evals = None, t_end_s = None, jobs = None, progress = false,
))]
#[allow(clippy::too_many_arguments)]
fn tune_py<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    out: PathBuf,
    controller: Option<String>,
    params: Vec<String>,
    objective: Option<String>,
    max_diverged: Option<f64>,
    min_converged_by_t_s: Option<f64>,
    limits: Vec<String>,
    optimiser: Option<String>,
    samples: Option<u64>,
    seed: Option<u64>,
    holdout_samples: Option<u64>,
    holdout_seed: Option<u64>,
    max_evals: Option<usize>,
    t_end_s: Option<f64>,
    jobs: Option<usize>,
    progress: bool,
) -> PyResult<(Bound<'py, PyAny>, Vec<String>)> {
    let args = tuning::TuneArgs {
        controller,
        params,
        objective,
        max_diverged,
        min_converged_by_t_s,
        limits,
        optimiser,
        samples,
        seed,
        holdout_samples,
        holdout_seed,
        max_evals,
        t_end_s,
    };
    let inner = Arc::clone(&scenario.inner);
    let path = inner
        .path
        .clone()
        .unwrap_or_else(|| PathBuf::from("<python>"));
    let run = py
        .detach(|| {
            let (section, text) = match &inner.text {
                Some(t) => (tuning::TuningFile::section(t, &path)?, t.clone()),
                None => (None, inner.scenario.to_ron()),
            };
            let file = tuning::TuningFile {
                scenario: inner.scenario.clone(),
                section,
                path,
                text,
            };
            let (spec, t_end_s) = file.spec(&args)?;
            let cfg = tuning::TuneConfig {
                spec,
                jobs,
                out,
                stop_after: None,
                progress,
                t_end_s,
            };
            tuning::tune(&file.scenario, &cfg)
        })
        .map_err(tune_err)?;
    let files = run.files.iter().map(|f| f.display().to_string()).collect();
    Ok((to_py(py, &run.report)?, files))
}

/// An `IdentifyError` exception (a scenario error keeps its class).
fn identify_err(e: identification::IdentifyError) -> PyErr {
    use identification::IdentifyError as E;
    let (message, field, path, row, column) = match e {
        E::Scenario(source) => return scenario_err(&source),
        E::InvalidArgument { arg, value, reason } => {
            // The CLI's `--fit`, `--windows-s`... are the arguments of
            // the same names here (`--half-window/--smoother-order`: both
            // named in the message, the first as the field).
            let names: Vec<String> = arg
                .split('/')
                .map(|a| a.trim_start_matches("--").replace('-', "_"))
                .collect();
            (
                format!("{} = {value}: {reason}", names.join("/")),
                names.into_iter().next(),
                None,
                None,
                None,
            )
        }
        E::Log {
            ref path,
            row,
            ref column,
            ..
        } => (
            e.to_string(),
            None,
            Some(path.display().to_string()),
            row,
            column.clone(),
        ),
        E::Io { ref path, .. } | E::Mismatch { ref path, .. } | E::Output { ref path, .. } => {
            let path = Some(path.display().to_string());
            (e.to_string(), None, path, None, None)
        }
        other => (other.to_string(), None, None, None, None),
    };
    let err = IdentifyErrorPy::new_err(message);
    Python::attach(|py| {
        let v = err.value(py);
        let _ = v.setattr("field", field);
        let _ = v.setattr("path", path);
        let _ = v.setattr("row", row);
        let _ = v.setattr("column", column);
    });
    err
}

/// Identifies the scenario's airship from logged flights (SPEC 10), as
/// `airship-sim identify` does with the same arguments: equation error,
/// output error over `windows_s` (`inf`: whole segments), and, with
/// `test` logs, the base and the identified airship replayed side by side
/// on them. With `out`, writes `identify.json`, `identify.csv`,
/// `identified.ron` and the validation's files there. Returns `(report,
/// identified, files)`: `identify.json` as a dict, the identified
/// scenario, the files written. The GIL is released while it fits.
#[pyfunction]
#[pyo3(name = "identify", signature = (
    scenario, train, *, fit, test = Vec::new(), out = None, windows_s = None,
    max_iterations = 20, optimiser = "levenberg-marquardt", attitude_weight_m_per_rad = 0.3,
    stride = 6, half_window = 7, smoother_order = 3, equation_error_only = false, plots = true,
))]
#[allow(clippy::too_many_arguments)]
fn identify_py<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    train: Vec<PathBuf>,
    fit: Vec<String>,
    test: Vec<PathBuf>,
    out: Option<PathBuf>,
    windows_s: Option<Vec<f64>>,
    max_iterations: u64,
    optimiser: &str,
    attitude_weight_m_per_rad: f64,
    stride: usize,
    half_window: usize,
    smoother_order: usize,
    equation_error_only: bool,
    plots: bool,
) -> PyResult<(Bound<'py, PyAny>, PyScenario, Vec<String>)> {
    use identification::output_error::{Optimiser, OutputErrorConfig};
    use identification::{IdentifyConfig, IdentifyError, rgblimp, smoother::SavitzkyGolay};
    let optimiser: Optimiser = optimiser.parse().map_err(|reason: String| {
        identify_err(IdentifyError::InvalidArgument {
            arg: "optimiser",
            value: optimiser.to_string(),
            reason,
        })
    })?;
    let mut cfg = IdentifyConfig::new(fit);
    cfg.equation_error.smoother = SavitzkyGolay {
        half_window,
        order: smoother_order,
    };
    cfg.output_error = (!equation_error_only).then(|| {
        let default = OutputErrorConfig::default();
        OutputErrorConfig {
            stages_s: windows_s.unwrap_or(default.stages_s.clone()),
            stride,
            attitude_weight_m_per_rad,
            max_iterations,
            optimiser,
            ..default
        }
    });
    let inner = Arc::clone(&scenario.inner);
    let path = inner
        .path
        .clone()
        .unwrap_or_else(|| PathBuf::from("<python>"));
    let (id, files) = py
        .detach(|| {
            let read = |logs: &[PathBuf]| -> Result<Vec<_>, IdentifyError> {
                logs.iter().map(|p| rgblimp::read_any(p)).collect()
            };
            let (train, test) = (read(&train)?, read(&test)?);
            let id = identification::identify(&inner.scenario, &path, &train, &test, &cfg)?;
            let files = match &out {
                Some(out) => identification::write_identification(&id, &test, out, plots)?,
                None => Vec::new(),
            };
            Ok::<_, IdentifyError>((id, files))
        })
        .map_err(identify_err)?;
    let identified_path = files
        .iter()
        .find(|f| f.ends_with("identified.ron"))
        .cloned();
    let report = to_py(py, &id)?;
    let identified = PyScenario::new(id.scenario, identified_path, None);
    let files = files.iter().map(|f| f.display().to_string()).collect();
    Ok((report, identified, files))
}

/// The module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_function(wrap_pyfunction!(run_py, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo_py, m)?)?;
    m.add_function(wrap_pyfunction!(feasibility_py, m)?)?;
    m.add_function(wrap_pyfunction!(tune_py, m)?)?;
    m.add_function(wrap_pyfunction!(identify_py, m)?)?;
    m.add("TuneError", m.py().get_type::<TuneErrorPy>())?;
    m.add("IdentifyError", m.py().get_type::<IdentifyErrorPy>())?;
    m.add("ScenarioError", m.py().get_type::<ScenarioErrorPy>())?;
    m.add("MonteCarloError", m.py().get_type::<MonteCarloErrorPy>())?;
    m.add("CODE_VERSION", sim_runner::CODE_VERSION)?;
    m.add("TRACE_COLUMNS", sim_runner::trace::TRACE_HEADER.to_vec())?;
    Ok(())
}
