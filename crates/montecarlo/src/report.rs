//! The final files' content: `samples.csv`, `summary.json`, the table.

use disturbances::Dispersion;
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};
use std::path::{Path, PathBuf};

use sim_runner::output::AtomicFile;
use sim_runner::{Prepared, Scenario};

use crate::accum::{Column, EXACT_UP_TO, Envelope, RegressionAcc, SKETCH_ALPHA, metric_of};
use crate::journal::Manifest;
use crate::sample::{ENVELOPE_INTERVALS, SampleRecord};
use crate::stats::Stats;
use crate::{MonteCarloError, Shard};

/// Name/value pairs serialised as a JSON object in their given order.
#[derive(Clone, Debug, PartialEq)]
pub struct Ordered<T>(pub Vec<(String, T)>);

impl<T: Serialize> Serialize for Ordered<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<T> Ordered<T> {
    /// The value of `key`, if present.
    pub fn get(&self, key: &str) -> Option<&T> {
        self.0.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BatchSummary {
    /// The scenario's name.
    pub scenario: String,
    /// FNV-1a of the scenario's canonical RON: the batch's identity, with
    /// the seed and sample count (the file's path is not: two spellings of
    /// one file give the same bytes).
    pub scenario_hash: String,
    /// The code that computed the samples ([`sim_runner::CODE_VERSION`]).
    pub code_version: String,
    /// Master seed.
    pub seed: u64,
    /// Samples of the whole batch.
    pub samples: u64,
    /// The shard these files describe (`null`: the whole batch).
    pub shard: Option<Shard>,
    /// Samples described by these files.
    pub samples_in_file: usize,
    /// Horizon, s.
    pub t_end_s: f64,
    /// Integration step, s.
    pub dt_s: f64,
    /// Position tolerance of the convergence time, m.
    pub position_tol_m: f64,
    /// The parameter dispersion.
    pub dispersion: Dispersion,
    /// One entry per scenario controller.
    pub controllers: Vec<ControllerSummary>,
    /// Diverged runs, by sample then scenario order: every one up to
    /// [`DIVERGED_LISTED`], the first ones beyond (`diverged.csv` lists
    /// them all).
    pub diverged: Vec<DivergedRun>,
    /// Diverged runs in all.
    pub diverged_total: usize,
    /// How the quantiles were computed: from every value, or (above
    /// `exact_up_to` samples) from sketches.
    pub quantiles: QuantileMethod,
    /// Standardised regression coefficients of the metrics on the factors.
    pub sensitivity: Sensitivity,
}

/// Diverged runs `summary.json` lists one by one.
pub const DIVERGED_LISTED: usize = 1000;

/// How a batch's quantiles were computed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QuantileMethod {
    /// The metrics' (summary, histogram): `exact` (every value), or
    /// `ddsketch` when any metric of any controller has more values than
    /// `exact_up_to`.
    pub method: String,
    /// The error envelope's (its figure): `exact` up to
    /// `min(exact_up_to, 1000)` samples, else `ddsketch`.
    pub envelope: String,
    /// Samples up to which every statistic is exact.
    pub exact_up_to: u64,
    /// A sketched quantile's relative accuracy (it is within this fraction
    /// of the order statistic at rank `floor(q (n - 1))`).
    pub relative_accuracy: Option<f64>,
}

/// One controller over the batch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControllerSummary {
    /// The scenario's label.
    pub label: String,
    /// Legend name.
    pub display: String,
    /// The law.
    pub law: String,
    /// The TS-NTSMC's specified time, s.
    pub specified_time_s: Option<f64>,
    /// Count of each outcome (`completed`, `diverged`).
    pub outcomes: Ordered<usize>,
    /// Runs that completed with a convergence time.
    pub converged: usize,
    /// `converged / samples_in_file`.
    pub fraction_converged: f64,
    /// TS-NTSMC: runs converged no later than `t_s`.
    pub converged_by_t_s: Option<usize>,
    /// TS-NTSMC: `converged_by_t_s / samples_in_file`.
    pub fraction_converged_by_t_s: Option<f64>,
    /// Convergence time over the converged runs, s.
    pub convergence_time_s: Option<Stats>,
    /// IAE over the completed runs, m·s.
    pub iae: Option<Stats>,
    /// Peak force `max(peak_tau1..3)` over the completed runs, N.
    pub peak_force_n: Option<Stats>,
}

/// A diverged run, with the airship that did it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DivergedRun {
    /// Sample index.
    pub sample: u64,
    /// Controller label.
    pub label: String,
    /// Time of the divergence, s.
    pub t_s: f64,
    /// Why.
    pub why: String,
    /// True value of each dispersion parameter.
    pub params: Ordered<f64>,
    /// Factor of each dispersion parameter.
    pub factors: Ordered<f64>,
}

/// The sensitivity table of `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sensitivity {
    /// How the coefficients are computed.
    pub method: String,
    /// The parameters whose factors are regressors, in dispersion order.
    pub params: Vec<String>,
    /// Dispersion parameters left out, with the reason.
    pub left_out: Vec<LeftOut>,
    /// One entry per controller.
    pub controllers: Vec<ControllerSensitivity>,
}

/// A parameter left out of the regression.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LeftOut {
    /// Its name.
    pub param: String,
    /// Why.
    pub reason: String,
}

/// One controller's sensitivities.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControllerSensitivity {
    /// Controller label.
    pub label: String,
    /// One fit per metric.
    pub metrics: Vec<MetricSensitivity>,
}

/// The fit of one metric.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricSensitivity {
    /// `convergence_time_s`, `iae` or `peak_force_n`.
    pub metric: String,
    /// Observations used.
    pub n: usize,
    /// `R²` of the fit (`null`: not determined).
    pub r2: Option<f64>,
    /// SRC per parameter (`null`: not determined).
    pub src: Ordered<Option<f64>>,
    /// The parameter with the largest `|SRC|`.
    pub most_influential: Option<String>,
}

impl MetricSensitivity {
    /// The most influential parameter and its SRC.
    pub fn top(&self) -> Option<(&str, f64)> {
        let name = self.most_influential.as_deref()?;
        Some((name, (*self.src.get(name)?)?))
    }
}

/// The metrics the sensitivity table covers.
pub const SENSITIVITY_METRICS: [&str; 3] = ["convergence_time_s", "iae", "peak_force_n"];

/// Samples the sensitivity scatter plots (the first ones, in sample order:
/// a uniform draw, since samples are independent).
pub const SCATTER_POINTS: usize = EXACT_UP_TO as usize;

/// One controller's accumulators.
#[derive(Clone)]
pub(crate) struct ControllerAcc {
    completed: usize,
    converged: usize,
    by_t_s: usize,
    pub(crate) columns: [Column; 3],
    pub(crate) envelope: Envelope,
    regressions: Vec<RegressionAcc>,
    /// `(factors, convergence time)` of the first converged runs.
    pub(crate) scatter: Vec<(Vec<f64>, f64)>,
}

/// Everything `summary.json` and the figures need, accumulated record by
/// record in sample order ([`crate::accum`]): memory that does not grow
/// with the batch beyond `exact_up_to` samples.
#[derive(Clone)]
pub struct BatchAcc {
    pub(crate) n: usize,
    limit: u64,
    used: Vec<usize>,
    pub(crate) per: Vec<ControllerAcc>,
    diverged: Vec<DivergedRun>,
    diverged_total: usize,
    param_names: Vec<String>,
    /// The envelopes were accumulated elsewhere (as the batch journalled
    /// its records, which then hold none) and set here.
    envelopes_given: bool,
}

/// The floor of the envelope's log scale, m.
pub(crate) const LOG_FLOOR_M: f64 = 1e-9;

impl BatchAcc {
    /// Empty accumulators for `scenario`'s controllers and dispersion,
    /// exact up to `exact_up_to` samples.
    pub fn new(scenario: &Scenario, exact_up_to: u64) -> Self {
        let params = &scenario.dispersion.params;
        let used: Vec<usize> = (0..params.len())
            .filter(|&i| scenario.airship.get(params[i]) != 0.0)
            .collect();
        let per = scenario
            .controllers
            .iter()
            .map(|_| ControllerAcc {
                completed: 0,
                converged: 0,
                by_t_s: 0,
                columns: std::array::from_fn(|_| Column::new(exact_up_to)),
                envelope: Envelope::new(ENVELOPE_INTERVALS + 1, exact_up_to, LOG_FLOOR_M),
                regressions: SENSITIVITY_METRICS
                    .iter()
                    .map(|_| RegressionAcc::new(used.len(), exact_up_to))
                    .collect(),
                scatter: Vec::new(),
            })
            .collect();
        BatchAcc {
            n: 0,
            limit: exact_up_to,
            used,
            per,
            diverged: Vec::new(),
            diverged_total: 0,
            param_names: params.iter().map(|p| p.name().to_string()).collect(),
            envelopes_given: false,
        }
    }

    /// The controllers' envelopes, accumulated as the records were
    /// journalled; records pushed afterwards bring none.
    #[must_use]
    pub fn with_envelopes(mut self, envelopes: Vec<Envelope>) -> Self {
        for (acc, e) in self.per.iter_mut().zip(envelopes) {
            acc.envelope = e;
        }
        self.envelopes_given = true;
        self
    }

    /// Empty envelopes for `scenario`'s controllers, exact up to
    /// `exact_up_to` samples (at most [`crate::accum::ENVELOPE_EXACT_UP_TO`]).
    pub fn new_envelopes(scenario: &Scenario, exact_up_to: u64) -> Vec<Envelope> {
        scenario
            .controllers
            .iter()
            .map(|_| Envelope::new(ENVELOPE_INTERVALS + 1, exact_up_to, LOG_FLOOR_M))
            .collect()
    }

    /// Adds the next record (records come in sample order).
    pub fn push(&mut self, rec: &SampleRecord) {
        self.n += 1;
        for (c, acc) in self.per.iter_mut().enumerate() {
            let r = &rec.runs[c];
            acc.completed += usize::from(r.completed());
            acc.converged += usize::from(r.converged());
            acc.by_t_s += usize::from(r.converged_by_t_s == Some(true));
            for (m, name) in SENSITIVITY_METRICS.iter().enumerate() {
                if let Some(y) = metric_of(rec, c, name) {
                    acc.columns[m].push(y);
                    acc.regressions[m].push(self.used.iter().map(|&i| rec.factors[i]), y);
                    if m == 0 && acc.scatter.len() < SCATTER_POINTS {
                        acc.scatter.push((rec.factors.clone(), y));
                    }
                }
            }
            if !self.envelopes_given {
                acc.envelope.push(&r.envelope);
            }
            if let Some(t_s) = r.diverged_at_s {
                self.diverged_total += 1;
                if self.diverged.len() < DIVERGED_LISTED {
                    let named = |v: &[f64]| {
                        Ordered(
                            self.param_names
                                .iter()
                                .zip(v)
                                .map(|(p, x)| (p.clone(), *x))
                                .collect(),
                        )
                    };
                    self.diverged.push(DivergedRun {
                        sample: rec.sample,
                        label: r.label.clone(),
                        t_s,
                        why: r.why.clone().unwrap_or_default(),
                        params: named(&rec.values),
                        factors: named(&rec.factors),
                    });
                }
            }
        }
    }

    /// Samples added.
    pub fn samples(&self) -> usize {
        self.n
    }

    /// Whether any metric's quantiles come from a sketch.
    pub fn sketched(&self) -> bool {
        self.per
            .iter()
            .any(|c| c.columns.iter().any(Column::sketched))
    }

    /// Whether any envelope comes from sketches.
    pub fn envelope_sketched(&self) -> bool {
        self.per.iter().any(|c| c.envelope.sketched())
    }

    /// `summary.json`.
    pub fn summary(
        &self,
        manifest: &Manifest,
        scenario: &Scenario,
        prepared: &Prepared,
        shard: Option<Shard>,
    ) -> BatchSummary {
        let n = self.n;
        let controllers = scenario
            .controllers
            .iter()
            .zip(&self.per)
            .map(|(entry, acc)| {
                let by_t_s = entry.law.specified_time_s().map(|_| acc.by_t_s);
                ControllerSummary {
                    label: entry.label.clone(),
                    display: entry.display_name().to_string(),
                    law: entry.law.kind().to_string(),
                    specified_time_s: entry.law.specified_time_s(),
                    outcomes: Ordered(vec![
                        ("completed".to_string(), acc.completed),
                        ("diverged".to_string(), n - acc.completed),
                    ]),
                    converged: acc.converged,
                    fraction_converged: acc.converged as f64 / n as f64,
                    converged_by_t_s: by_t_s,
                    fraction_converged_by_t_s: by_t_s.map(|b| b as f64 / n as f64),
                    convergence_time_s: acc.columns[0].stats(),
                    iae: acc.columns[1].stats(),
                    peak_force_n: acc.columns[2].stats(),
                }
            })
            .collect();
        let sketched = self.sketched();
        BatchSummary {
            scenario: scenario.name.clone(),
            scenario_hash: manifest.scenario_hash.clone(),
            code_version: manifest.code_version.clone(),
            seed: manifest.seed,
            samples: manifest.samples,
            shard,
            samples_in_file: n,
            t_end_s: prepared.sim.t_end_s(),
            dt_s: prepared.sim.dt_s,
            position_tol_m: prepared.sim.metrics.position_tol_m,
            dispersion: scenario.dispersion.clone(),
            controllers,
            diverged: self.diverged.clone(),
            diverged_total: self.diverged_total,
            quantiles: QuantileMethod {
                method: if sketched { "ddsketch" } else { "exact" }.to_string(),
                envelope: if self.envelope_sketched() {
                    "ddsketch"
                } else {
                    "exact"
                }
                .to_string(),
                exact_up_to: self.limit,
                relative_accuracy: (sketched || self.envelope_sketched()).then_some(SKETCH_ALPHA),
            },
            sensitivity: self.sensitivity(scenario),
        }
    }

    fn sensitivity(&self, scenario: &Scenario) -> Sensitivity {
        let params = &scenario.dispersion.params;
        let left_out = (0..params.len())
            .filter(|i| !self.used.contains(i))
            .map(|i| LeftOut {
                param: params[i].name().to_string(),
                reason: "nominal value is 0, so its factor has no effect".to_string(),
            })
            .collect();
        let used = &self.used;
        let controllers = scenario
            .controllers
            .iter()
            .zip(&self.per)
            .map(|(entry, acc)| ControllerSensitivity {
                label: entry.label.clone(),
                metrics: SENSITIVITY_METRICS
                    .iter()
                    .zip(&acc.regressions)
                    .map(|(&metric, reg)| {
                        let fit = reg.fit();
                        let src: Vec<(String, Option<f64>)> = used
                            .iter()
                            .enumerate()
                            .map(|(j, &i)| {
                                (
                                    params[i].name().to_string(),
                                    fit.as_ref().and_then(|f| f.coefficients[j]),
                                )
                            })
                            .collect();
                        // Ties go to the earlier parameter (deterministic).
                        let most_influential = src
                            .iter()
                            .filter_map(|(name, b)| b.map(|b| (name, b.abs())))
                            .fold(None::<(&String, f64)>, |best, (name, a)| match best {
                                Some((_, ba)) if ba >= a => best,
                                _ => Some((name, a)),
                            })
                            .map(|(name, _)| name.clone());
                        MetricSensitivity {
                            metric: metric.to_string(),
                            n: reg.len() as usize,
                            r2: fit.as_ref().map(|f| f.r2),
                            src: Ordered(src),
                            most_influential,
                        }
                    })
                    .collect(),
            })
            .collect();
        Sensitivity {
            method: format!(
                "standardised regression coefficients: least squares of the z-scored metric on the z-scored \
                 factors over the runs where the metric counts (convergence time: converged runs; IAE, peak \
                 force: completed runs); up to {} runs by faer's QR (sequential) of the rows, above from \
                 co-moments accumulated in sample order (faer's Cholesky of the correlation matrix)",
                self.limit
            ),
            params: used.iter().map(|&i| params[i].name().to_string()).collect(),
            left_out,
            controllers,
        }
    }
}

/// Writes `diverged.csv`: every diverged run (`summary.json` lists the
/// first [`DIVERGED_LISTED`]), streamed: `sample`, `label`, `t_s`, `why`,
/// then each dispersion parameter's true value and factor.
pub(crate) struct DivergedRows {
    w: csv::Writer<AtomicFile>,
    path: PathBuf,
}

impl DivergedRows {
    /// Starts `diverged.csv` at `path`.
    pub(crate) fn create(path: &Path, scenario: &Scenario) -> Result<Self, MonteCarloError> {
        let f = AtomicFile::create(path).map_err(|e| MonteCarloError::output(path, e))?;
        let mut w = csv::Writer::from_writer(f);
        let params = &scenario.dispersion.params;
        let mut h: Vec<String> = ["sample", "label", "t_s", "why"].map(String::from).to_vec();
        h.extend(params.iter().map(|p| p.name().to_string()));
        h.extend(params.iter().map(|p| format!("f_{}", p.name())));
        w.write_record(&h)
            .map_err(|e| MonteCarloError::output(path, e))?;
        Ok(DivergedRows {
            w,
            path: path.to_path_buf(),
        })
    }

    /// The record's diverged runs.
    pub(crate) fn push(&mut self, rec: &SampleRecord) -> Result<(), MonteCarloError> {
        for r in &rec.runs {
            let Some(t_s) = r.diverged_at_s else { continue };
            let mut row = vec![
                rec.sample.to_string(),
                r.label.clone(),
                t_s.to_string(),
                r.why.clone().unwrap_or_default(),
            ];
            row.extend(rec.values.iter().map(|v| v.to_string()));
            row.extend(rec.factors.iter().map(|v| v.to_string()));
            self.w
                .write_record(&row)
                .map_err(|e| MonteCarloError::output(&self.path, e))?;
        }
        Ok(())
    }

    /// Flushes and renames into place.
    pub(crate) fn commit(self) -> Result<(), MonteCarloError> {
        let path = self.path;
        self.w
            .into_inner()
            .map_err(|e| MonteCarloError::output(&path, e.into_error()))?
            .commit()
            .map_err(|e| MonteCarloError::output(&path, e))
    }
}

/// The per-controller table `cargo xtask montecarlo` prints.
pub fn batch_table(s: &BatchSummary) -> String {
    let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
    let mut out = format!(
        "{} samples of {:?} (seed {}{}), dispersion {:?}\n",
        s.samples_in_file,
        s.scenario,
        s.seed,
        s.shard.map_or(String::new(), |sh| format!(", shard {sh}")),
        s.dispersion.distribution
    );
    out.push_str(&format!(
        "{:<24} {:>9} {:>8} {:>9} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9}\n",
        "controller",
        "completed",
        "diverged",
        "converged",
        "by t_s",
        "t mean",
        "t p5",
        "t p50",
        "t p95",
        "t max"
    ));
    for c in &s.controllers {
        let t = c.convergence_time_s;
        out.push_str(&format!(
            "{:<24} {:>9} {:>8} {:>8.1}% {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}\n",
            c.display,
            c.outcomes.get("completed").copied().unwrap_or(0),
            c.outcomes.get("diverged").copied().unwrap_or(0),
            100.0 * c.fraction_converged,
            c.fraction_converged_by_t_s
                .map_or("-".to_string(), |v| format!("{:.1}%", 100.0 * v)),
            f(t.map(|t| t.mean)),
            f(t.map(|t| t.p5)),
            f(t.map(|t| t.p50)),
            f(t.map(|t| t.p95)),
            f(t.map(|t| t.max)),
        ));
    }
    out.push_str("top sensitivities (SRC, R²):\n");
    for c in &s.sensitivity.controllers {
        let items: Vec<String> = c
            .metrics
            .iter()
            .map(|m| {
                let mut ranked: Vec<(&String, f64)> = m
                    .src
                    .0
                    .iter()
                    .filter_map(|(k, v)| v.map(|v| (k, v)))
                    .collect();
                ranked.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
                let top: Vec<String> = ranked
                    .iter()
                    .take(2)
                    .map(|(k, v)| format!("{k} {v:+.2}"))
                    .collect();
                format!(
                    "{}: {} (R² {})",
                    m.metric,
                    if top.is_empty() {
                        "-".to_string()
                    } else {
                        top.join(", ")
                    },
                    m.r2.map_or("-".to_string(), |r| format!("{r:.2}"))
                )
            })
            .collect();
        out.push_str(&format!("  {:<22} {}\n", c.label, items.join("; ")));
    }
    if !s.diverged.is_empty() {
        out.push_str(&format!(
            "{} diverged runs (see summary.json `diverged`)\n",
            s.diverged.len()
        ));
    }
    out
}
