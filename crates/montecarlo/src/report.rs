//! The final files' content: `samples.csv`, `summary.json`, the table.

use airship_model::ParamId;
use disturbances::Dispersion;
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};
use sim_runner::{Prepared, Scenario};

use crate::Shard;
use crate::journal::Manifest;
use crate::sample::SampleRecord;
use crate::stats::{Stats, standardized_regression};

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
    /// Every diverged run, by sample then scenario order.
    pub diverged: Vec<DivergedRun>,
    /// Standardised regression coefficients of the metrics on the factors.
    pub sensitivity: Sensitivity,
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

/// The metric `name` of run `c` of a sample, if it counts: convergence time
/// of converged runs, IAE and peak force of completed runs.
pub(crate) fn metric_of(rec: &SampleRecord, c: usize, name: &str) -> Option<f64> {
    let r = &rec.runs[c];
    let v = match name {
        "convergence_time_s" => r.convergence_time_s?,
        "iae" if r.completed() => r.iae,
        "peak_force_n" if r.completed() => r.peak_force_n(),
        _ => return None,
    };
    v.is_finite().then_some(v)
}

/// Builds `summary.json` from the records, sorted by sample.
pub fn summary(
    manifest: &Manifest,
    scenario: &Scenario,
    prepared: &Prepared,
    shard: Option<Shard>,
    records: &[SampleRecord],
) -> BatchSummary {
    let n = records.len();
    let params: &[ParamId] = &scenario.dispersion.params;
    let named = |v: &[f64]| {
        Ordered(
            params
                .iter()
                .zip(v)
                .map(|(p, x)| (p.name().to_string(), *x))
                .collect(),
        )
    };
    let controllers = scenario
        .controllers
        .iter()
        .enumerate()
        .map(|(c, entry)| {
            let runs = || records.iter().map(move |r| &r.runs[c]);
            let completed = runs().filter(|r| r.completed()).count();
            let converged = runs().filter(|r| r.converged()).count();
            let by_t_s = entry
                .law
                .specified_time_s()
                .map(|_| runs().filter(|r| r.converged_by_t_s == Some(true)).count());
            let col = |name: &str| -> Vec<f64> {
                records
                    .iter()
                    .filter_map(|r| metric_of(r, c, name))
                    .collect()
            };
            ControllerSummary {
                label: entry.label.clone(),
                display: entry.display_name().to_string(),
                law: entry.law.kind().to_string(),
                specified_time_s: entry.law.specified_time_s(),
                outcomes: Ordered(vec![
                    ("completed".to_string(), completed),
                    ("diverged".to_string(), n - completed),
                ]),
                converged,
                fraction_converged: converged as f64 / n as f64,
                converged_by_t_s: by_t_s,
                fraction_converged_by_t_s: by_t_s.map(|b| b as f64 / n as f64),
                convergence_time_s: Stats::of(&col("convergence_time_s")),
                iae: Stats::of(&col("iae")),
                peak_force_n: Stats::of(&col("peak_force_n")),
            }
        })
        .collect();
    let diverged = records
        .iter()
        .flat_map(|rec| {
            rec.runs.iter().filter_map(move |r| {
                Some(DivergedRun {
                    sample: rec.sample,
                    label: r.label.clone(),
                    t_s: r.diverged_at_s?,
                    why: r.why.clone().unwrap_or_default(),
                    params: named(&rec.values),
                    factors: named(&rec.factors),
                })
            })
        })
        .collect();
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
        position_tol_m: prepared.metrics.position_tol_m,
        dispersion: scenario.dispersion.clone(),
        controllers,
        diverged,
        sensitivity: sensitivity(scenario, records),
    }
}

fn sensitivity(scenario: &Scenario, records: &[SampleRecord]) -> Sensitivity {
    let params = &scenario.dispersion.params;
    let mut used = Vec::new();
    let mut left_out = Vec::new();
    for (i, p) in params.iter().enumerate() {
        if scenario.airship.get(*p) == 0.0 {
            left_out.push(LeftOut {
                param: p.name().to_string(),
                reason: "nominal value is 0, so its factor has no effect".to_string(),
            });
        } else {
            used.push(i);
        }
    }
    let controllers = scenario
        .controllers
        .iter()
        .enumerate()
        .map(|(c, entry)| ControllerSensitivity {
            label: entry.label.clone(),
            metrics: SENSITIVITY_METRICS
                .iter()
                .map(|&metric| {
                    let rows: Vec<(&SampleRecord, f64)> = records
                        .iter()
                        .filter_map(|r| metric_of(r, c, metric).map(|y| (r, y)))
                        .collect();
                    let y: Vec<f64> = rows.iter().map(|(_, y)| *y).collect();
                    let cols: Vec<Vec<f64>> = used
                        .iter()
                        .map(|&i| rows.iter().map(|(r, _)| r.factors[i]).collect())
                        .collect();
                    let col_refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
                    let fit = standardized_regression(&col_refs, &y);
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
                        n: rows.len(),
                        r2: fit.as_ref().map(|f| f.r2),
                        src: Ordered(src),
                        most_influential,
                    }
                })
                .collect(),
        })
        .collect();
    Sensitivity {
        method: "standardised regression coefficients: least squares (faer QR, sequential) of the z-scored \
                 metric on the z-scored factors over the runs where the metric counts (convergence time: \
                 converged runs; IAE, peak force: completed runs)"
            .to_string(),
        params: used.iter().map(|&i| params[i].name().to_string()).collect(),
        left_out,
        controllers,
    }
}

/// The columns of `samples.csv`.
pub fn csv_header(scenario: &Scenario) -> Vec<String> {
    let mut h: Vec<String> = [
        "sample",
        "seed",
        "label",
        "controller",
        "outcome",
        "diverged_at_s",
        "why",
        "convergence_time_s",
        "attitude_convergence_s",
        "converged_by_t_s",
        "iae",
        "ise",
        "peak_tau1",
        "peak_tau2",
        "peak_tau3",
        "peak_tau4",
        "peak_tau5",
        "peak_tau6",
        "control_energy",
        "chattering",
        "guard_activations",
        "final_position_error_m",
        "steps",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if !scenario.actuators.is_ideal() {
        h.extend(["mean_residual", "time_at_limits_s"].map(String::from));
    }
    let params = &scenario.dispersion.params;
    h.extend(params.iter().map(|p| p.name().to_string()));
    h.extend(params.iter().map(|p| format!("f_{}", p.name())));
    h
}

/// `samples.csv` as bytes: one row per (sample, controller), samples in
/// increasing order, controllers in scenario order; floats in shortest
/// round-trip form; empty cells for absent values.
pub fn samples_csv(
    scenario: &Scenario,
    seed: u64,
    records: &[SampleRecord],
) -> Result<Vec<u8>, csv::Error> {
    let header = csv_header(scenario);
    let mut w = csv::Writer::from_writer(Vec::with_capacity(
        records.len() * scenario.controllers.len() * 600,
    ));
    w.write_record(&header)?;
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let actuated = !scenario.actuators.is_ideal();
    let mut row: Vec<String> = Vec::with_capacity(header.len());
    for rec in records {
        for r in &rec.runs {
            row.clear();
            row.push(rec.sample.to_string());
            row.push(seed.to_string());
            row.push(r.label.clone());
            row.push(r.controller.clone());
            row.push(r.outcome.clone());
            row.push(opt(r.diverged_at_s));
            row.push(r.why.clone().unwrap_or_default());
            row.push(opt(r.convergence_time_s));
            row.push(opt(r.attitude_convergence_s));
            row.push(r.converged_by_t_s.map_or(String::new(), |b| b.to_string()));
            row.push(r.iae.to_string());
            row.push(r.ise.to_string());
            row.extend(r.peak_tau.iter().map(|v| v.to_string()));
            row.push(r.control_energy.to_string());
            row.push(r.chattering.to_string());
            row.push(r.guard_activations.to_string());
            row.push(r.final_position_error_m.to_string());
            row.push(r.steps.to_string());
            if actuated {
                row.push(opt(r.mean_residual));
                row.push(opt(r.time_at_limits_s));
            }
            row.extend(rec.values.iter().map(|v| v.to_string()));
            row.extend(rec.factors.iter().map(|v| v.to_string()));
            w.write_record(&row)?;
        }
    }
    w.into_inner().map_err(|e| e.into_error().into())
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
