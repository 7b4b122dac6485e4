//! One candidate's gains flown over a set of airships: the objective's
//! statistic and the constraints' Clopper-Pearson bounds.

use closed_loop::Isa;
use controllers::ControllerConfig;
use montecarlo::{SampleRun, clopper_pearson, run_samples};
use rayon::prelude::*;
use serde::Serialize;
use sim_runner::{Limits, Scenario};

use crate::TuneError;
use crate::spec::{Objective, TuneSpec};

/// Cost of a candidate that breaks a constraint: above any statistic, and
/// growing with the breach so that the search still has a direction.
pub const PENALTY: f64 = 1e12;

/// What one candidate did over one set of airships.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evaluation {
    /// Airships flown.
    pub samples: u64,
    /// The objective's statistic (infinite when it reaches runs that never
    /// converged or diverged).
    pub statistic: f64,
    /// Runs that diverged.
    pub diverged: u64,
    /// 95 % Clopper-Pearson upper bound of `P(diverged)`.
    pub diverged_upper: f64,
    /// TS-NTSMC: runs converged by `t_s`.
    pub converged_by_t_s: Option<u64>,
    /// TS-NTSMC: 95 % lower bound of `P(converged by t_s)`.
    pub converged_by_t_s_lower: Option<f64>,
    /// Each limit's statistic (`TuneSpec::limits`, in order).
    pub limits: Vec<f64>,
    /// Every constraint holds on its bound, and the statistic is finite.
    pub feasible: bool,
    /// What the search minimises: the statistic when feasible, else
    /// [`PENALTY`] times one plus the breach.
    pub cost: f64,
}

/// `scenario` with only `label`'s controller, its gains `law`.
pub fn candidate_scenario(scenario: &Scenario, label: &str, law: ControllerConfig) -> Scenario {
    let mut s = scenario.clone();
    s.controllers.retain(|c| c.label == label);
    if let Some(c) = s.controllers.first_mut() {
        c.law = law;
        c.paper_convergence_s = None;
    }
    s
}

/// The runs of `scenario`'s one controller on airships `0..samples` of
/// `seed`, in sample order, flown on `pool` in lock-step groups; the same
/// bits whatever the pool's size.
pub fn fly(
    scenario: &Scenario,
    seed: u64,
    samples: u64,
    pool: &rayon::ThreadPool,
) -> Result<Vec<SampleRun>, TuneError> {
    let mut all = fly_many(std::slice::from_ref(scenario), seed, samples, pool)?;
    Ok(all.remove(0))
}

/// [`fly`] for several candidates at once: every (candidate, lock-step
/// group) pair is one task of the pool, so candidates and samples share
/// the cores. Each candidate's runs come back in sample order, the same
/// bits whatever the pool's size or the number of candidates.
pub fn fly_many(
    scenarios: &[Scenario],
    seed: u64,
    samples: u64,
    pool: &rayon::ThreadPool,
) -> Result<Vec<Vec<SampleRun>>, TuneError> {
    let limits = Limits {
        max_steps: Limits::DEFAULT_MAX_STEPS,
        max_trace_rows: None,
    };
    let prepared = scenarios
        .iter()
        .map(|s| s.prepare_with(&limits))
        .collect::<Result<Vec<_>, _>>()?;
    let isa = Isa::detect();
    let lanes = isa.lanes() as u64;
    let tasks: Vec<(usize, Vec<u64>)> = (0..scenarios.len())
        .flat_map(|c| {
            (0..samples.div_ceil(lanes))
                .map(move |g| (c, (g * lanes..((g + 1) * lanes).min(samples)).collect()))
        })
        .collect();
    let flown: Vec<Result<Vec<SampleRun>, TuneError>> = pool.install(|| {
        tasks
            .par_iter()
            .map(|(c, ks)| {
                run_samples(&scenarios[*c], &prepared[*c], seed, ks, isa)
                    .map(|recs| recs.into_iter().map(|mut r| r.runs.remove(0)).collect())
                    .map_err(TuneError::from)
            })
            .collect()
    });
    let mut out: Vec<Vec<SampleRun>> = (0..scenarios.len())
        .map(|_| Vec::with_capacity(samples as usize))
        .collect();
    for ((c, _), g) in tasks.iter().zip(flown) {
        out[*c].extend(g?);
    }
    Ok(out)
}

/// The objective and the constraints of `runs` under `spec`.
pub fn evaluate(spec: &TuneSpec, objective: &Objective, runs: &[SampleRun]) -> Evaluation {
    let n = runs.len() as u64;
    let mut values: Vec<f64> = runs.iter().map(|r| objective.metric.of(r)).collect();
    let statistic = objective.of(&mut values);
    let diverged = runs.iter().filter(|r| !r.completed()).count() as u64;
    let diverged_upper = clopper_pearson(diverged, n, 0.95).1;
    let by_t_s = runs
        .iter()
        .map(|r| r.converged_by_t_s)
        .collect::<Option<Vec<bool>>>()
        .map(|v| v.iter().filter(|b| **b).count() as u64);
    let by_t_s_lower = by_t_s.map(|k| clopper_pearson(k, n, 0.95).0);
    let mut breach = 0.0;
    if let Some(eps) = spec.max_diverged {
        breach += (diverged_upper - eps).max(0.0);
    }
    if let (Some(eps), Some(lower)) = (spec.min_converged_by_t_s, by_t_s_lower) {
        breach += ((1.0 - eps) - lower).max(0.0);
    }
    let limits: Vec<f64> = spec
        .limits
        .iter()
        .map(|l| {
            let mut v: Vec<f64> = runs.iter().map(|r| l.of.metric.of(r)).collect();
            l.of.of(&mut v)
        })
        .collect();
    for (l, v) in spec.limits.iter().zip(&limits) {
        breach += l.breach(*v);
    }
    if !statistic.is_finite() {
        // The share of runs whose metric is infinite: the way back.
        breach += values.iter().filter(|v| !v.is_finite()).count() as f64 / n.max(1) as f64;
    }
    let feasible = breach == 0.0 && statistic.is_finite();
    Evaluation {
        samples: n,
        statistic,
        diverged,
        diverged_upper,
        converged_by_t_s: by_t_s,
        converged_by_t_s_lower: by_t_s_lower,
        limits,
        feasible,
        cost: if feasible {
            statistic
        } else {
            PENALTY * (1.0 + breach)
        },
    }
}
