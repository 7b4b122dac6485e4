//! `airship_smc._native`: the Python door to the toolkit (PyO3).
//!
//! A thin layer over the runner and the batch engine, with no physics or
//! statistics of its own: a [`sim_runner::Scenario`] is loaded from a file,
//! RON text or a dict of the same field names (validated as the CLI
//! validates it); [`sim_runner::run_all`] flies its controllers; a Monte
//! Carlo batch is [`montecarlo::run_samples`] over the samples, summarised
//! by [`montecarlo::BatchAcc`] into the `summary.json` of
//! `cargo xtask montecarlo`, with the columns of its `samples.csv`.
//! Computation runs with the GIL released. The Python package
//! (`python/airship_smc`) wraps these functions in typed results and
//! pandas frames.
//!
//! Errors raise `ScenarioError` or `MonteCarloError` (both `ValueError`s)
//! with the CLI's message and, as attributes, the field path and, for a
//! file, its path, line and column.

use std::path::PathBuf;
use std::sync::Arc;

use montecarlo::table::{Cell, Kind};
use montecarlo::{BatchAcc, EXACT_UP_TO, Manifest, MonteCarloError, SampleRecord};
use numpy::IntoPyArray;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rayon::prelude::*;
use sim_runner::{Feasibility, FeasibilityOptions, Isa, Prepared, Scenario, ScenarioError};

create_exception!(
    _native,
    ScenarioErrorPy,
    PyValueError,
    "A scenario that cannot be read or is invalid: the CLI's message, with `field`, `path`, `line` and `col` attributes (None where they do not apply)."
);
create_exception!(
    _native,
    MonteCarloErrorPy,
    PyValueError,
    "A Monte Carlo batch that cannot run (bad arguments, a sample's plant or disturbances refused): the CLI's message, with a `field` attribute."
);

/// A `ScenarioError` exception with the CLI's message and its context.
fn scenario_err(e: &ScenarioError) -> PyErr {
    let err = ScenarioErrorPy::new_err(e.to_string());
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
    Python::attach(|py| {
        let v = err.value(py);
        let path = path.map(|p| p.display().to_string());
        // Setting attributes on a fresh exception instance cannot fail.
        let _ = v.setattr("field", field);
        let _ = v.setattr("path", path);
        let _ = v.setattr("line", line);
        let _ = v.setattr("col", col);
    });
    err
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
    scenario: Scenario,
    prepared: Prepared,
    /// The file it came from, if any (`None` for text or a dict).
    path: Option<PathBuf>,
}

impl PyScenario {
    fn new(scenario: Scenario, path: Option<PathBuf>) -> PyResult<Self> {
        let prepared = scenario.prepare().map_err(|e| scenario_err(&e))?;
        Ok(PyScenario {
            inner: Arc::new(Loaded {
                scenario,
                prepared,
                path,
            }),
        })
    }
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a RON scenario file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let scenario = py
            .detach(|| Scenario::load(&path))
            .map_err(|e| scenario_err(&e))?;
        let prepared = scenario.prepare().map_err(|e| scenario_err(&e))?;
        Ok(PyScenario {
            inner: Arc::new(Loaded {
                scenario,
                prepared,
                path: Some(path),
            }),
        })
    }

    /// Parses and validates RON text (`path` names it in messages).
    #[staticmethod]
    #[pyo3(signature = (text, path = "<string>"))]
    fn from_ron(text: &str, path: &str) -> PyResult<Self> {
        let file = PathBuf::from(path);
        let scenario = Scenario::from_ron(text, &file).map_err(|e| scenario_err(&e))?;
        let prepared = scenario.prepare().map_err(|e| scenario_err(&e))?;
        Ok(PyScenario {
            inner: Arc::new(Loaded {
                scenario,
                prepared,
                path: None,
            }),
        })
    }

    /// Builds and validates a scenario from a dict of the RON's field
    /// names and units (as `to_dict` gives; enums are `{"Variant": {...}}`
    /// or `"Variant"`).
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let mut de = pythonize::Depythonizer::from_object(d);
        let scenario: Scenario = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let field = e.path().to_string();
            let err = ScenarioErrorPy::new_err(format!("`{field}`: {}", e.inner()));
            let _ = err.value(d.py()).setattr("field", field);
            for a in ["path", "line", "col"] {
                let _ = err.value(d.py()).setattr(a, d.py().None());
            }
            err
        })?;
        PyScenario::new(scenario, None)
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
/// thread per controller, the GIL released). Returns, per controller in
/// scenario order, `(label, summary, trace)`: the summary as in
/// `summary.json`'s `runs`, the trace a dict of column arrays (the
/// columns of `trace.csv`) or None without `trace`.
#[pyfunction]
#[pyo3(name = "run", signature = (scenario, trace = true))]
fn run_py<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    trace: bool,
) -> PyResult<Vec<RunTuple<'py>>> {
    let inner = Arc::clone(&scenario.inner);
    let results = py.detach(|| sim_runner::run_all(&inner.scenario, &inner.prepared, trace));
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
/// After each chunk of samples `progress(done, total)` is called (with
/// the GIL), and Ctrl-C stops the batch. Returns `(columns, dtypes,
/// summary)`: the columns of `samples.csv` (arrays of numbers, lists of
/// text and optional booleans; a missing number is NaN), each column's
/// pandas dtype, and `summary.json`: the values of `cargo xtask
/// montecarlo` with this seed.
#[pyfunction]
#[pyo3(name = "montecarlo", signature = (scenario, samples, seed, jobs = None, progress = None))]
fn montecarlo_py<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    samples: u64,
    seed: u64,
    jobs: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>, Bound<'py, PyAny>)> {
    // The CLI's checks, with its messages (named after its flags).
    let mut config = montecarlo::BatchConfig::new(".")
        .samples(samples)
        .seed(seed);
    config.jobs = jobs;
    config.validate().map_err(montecarlo_err)?;
    let threads =
        jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| MonteCarloErrorPy::new_err(format!("worker threads: {e}")))?;
    let inner = Arc::clone(&scenario.inner);
    let (sc, prep) = (&inner.scenario, &inner.prepared);
    let isa = Isa::detect();
    let group = isa.lanes() as u64;
    // A chunk keeps every thread busy with a few groups; its records are
    // folded into the summary and the table, then dropped (the memory of
    // a batch is its table, not its records).
    let chunk = group * threads as u64 * 4;
    let defs = montecarlo::table::columns(sc);
    let mut columns: Vec<Column> = defs.iter().map(|c| Column::new(c.kind)).collect();
    let mut acc = BatchAcc::new(sc, EXACT_UP_TO);
    let actuated = !sc.actuators.is_ideal();
    let mut done = 0;
    while done < samples {
        let end = (done + chunk).min(samples);
        let ks: Vec<u64> = (done..end).collect();
        let records: Vec<SampleRecord> = py
            .detach(|| {
                pool.install(|| {
                    ks.par_chunks(group as usize)
                        .map(|g| montecarlo::run_samples(sc, prep, seed, g, isa))
                        .collect::<Result<Vec<_>, _>>()
                })
            })
            .map_err(montecarlo_err)?
            .into_iter()
            .flatten()
            .collect();
        let mut cells = Vec::new();
        for rec in &records {
            acc.push(rec);
            for run in &rec.runs {
                montecarlo::table::cells(seed, actuated, rec, run, &mut cells);
                for (col, cell) in columns.iter_mut().zip(&cells) {
                    col.push(cell);
                }
            }
        }
        done = end;
        if let Some(cb) = &progress {
            cb.call1((done, samples))?;
        }
        py.check_signals()?;
    }
    let file = inner
        .path
        .as_ref()
        .map_or_else(|| "<python>".to_string(), |p| p.display().to_string());
    let manifest = Manifest::new(&sc.name, &file, sc.to_ron(), seed, samples, None);
    let summary = acc.summary(&manifest, sc, prep, None);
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
        .detach(|| sim_runner::feasibility(&inner.scenario, &inner.prepared, &options))
        .map_err(|e| scenario_err(&e))?;
    to_py(py, &f)
}

/// The module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_function(wrap_pyfunction!(run_py, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo_py, m)?)?;
    m.add_function(wrap_pyfunction!(feasibility_py, m)?)?;
    m.add("ScenarioError", m.py().get_type::<ScenarioErrorPy>())?;
    m.add("MonteCarloError", m.py().get_type::<MonteCarloErrorPy>())?;
    m.add("CODE_VERSION", sim_runner::CODE_VERSION)?;
    m.add("TRACE_COLUMNS", sim_runner::trace::TRACE_HEADER.to_vec())?;
    Ok(())
}
