//! The identification (SPEC 10): equation error, then output error from
//! the better of the base and that estimate, then validation of the base
//! and the identified airship side by side on held-out flights.

use std::path::{Path, PathBuf};

use airship_model::{Airship, AirshipParams, ParamId, Vec6};
use disturbances::{Dispersion, Distribution};
use serde::Serialize;
use sim_runner::Scenario;

use crate::equation_error::{self, EquationErrorConfig, EquationErrorFit, Rows};
use crate::estimate::{EXCITED, Normal, Spread, Undetermined, Z95, effects, spread, weakest};
use crate::fit_params::{FitParam, resolve_in, values_in, wind_of, with_values};
use crate::output_error::{self, Flight, OutputErrorConfig, Problem, Stage};
use crate::{
    AirshipConstants, DriftConfig, FlightLog, IdentifyError, Model, ModelDrift, Validation,
    validate, with_steady_wind,
};

/// What to fit, and how.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IdentifyConfig {
    /// The parameters and groups to fit, with optional bounds
    /// ([`crate::fit_params`]).
    pub fit: Vec<String>,
    /// The equation-error stage.
    pub equation_error: EquationErrorConfig,
    /// The output-error stages; `None` stops at the equation error.
    pub output_error: Option<OutputErrorConfig>,
    /// How the held-out flights are replayed.
    pub validation: DriftConfig,
}

impl IdentifyConfig {
    /// Every default, fitting `fit`.
    pub fn new(fit: Vec<String>) -> Self {
        IdentifyConfig {
            fit,
            equation_error: EquationErrorConfig::default(),
            output_error: Some(OutputErrorConfig::default()),
            validation: DriftConfig::default(),
        }
    }
}

/// One parameter's outcome.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamEstimate {
    /// Its name as a scenario writes it.
    pub name: String,
    /// The base scenario's value.
    pub base: f64,
    /// The identified value (the base value where undetermined).
    pub value: f64,
    /// Its standard deviation (`null` where undetermined).
    pub std: Option<f64>,
    /// Its 95 % interval, `value ± 1.96 std`.
    pub ci95: Option<[f64; 2]>,
    /// `lower` or `upper` when it ends at a bound.
    pub at_bound: Option<&'static str>,
    /// Its bounds (`null` for an infinite end).
    pub bounds: [Option<f64>; 2],
    /// Why the logs cannot determine it, if they cannot: it then keeps its
    /// base value.
    pub undetermined: Option<Undetermined>,
    /// Whether its 95 % interval holds zero although it was kept: a
    /// signed parameter the data determine but not its sign (it keeps its
    /// estimate, the best the data give; a reader should not build on
    /// it), a magnitude held at a bound, or any parameter when the output
    /// error is skipped (the equation error sets aside only what it cannot
    /// determine at all).
    pub poorly_determined: bool,
    /// The equation error's estimate (`null` where it was undetermined).
    pub equation_error: Option<f64>,
}

/// The correlations of the determined parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Correlations {
    /// The parameters, in the matrix's order.
    pub names: Vec<String>,
    /// `matrix[i][j]`, the correlation of `names[i]` and `names[j]`.
    pub matrix: Vec<Vec<f64>>,
    /// Their covariance, in their own units.
    pub covariance: Vec<Vec<f64>>,
}

/// The equation error's account.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EquationErrorReport {
    /// Regression rows.
    pub rows: usize,
    /// Gauss-Newton iterations.
    pub iterations: usize,
    /// Residual RMS per axis at the base, N and N·m.
    pub base_rms: Vec6,
    /// Residual RMS per axis at the fit, N and N·m.
    pub rms: Vec6,
    /// Condition number of its normalised regressor.
    pub condition: f64,
}

/// What [`identify`] gives.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Identification {
    /// The base scenario file.
    pub base: String,
    /// The training logs.
    pub train: Vec<String>,
    /// The held-out logs.
    pub test: Vec<String>,
    /// The per-flight constants of the logs that have any, by log path:
    /// each parameter's value on that flight (absent when none has any).
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub constants: std::collections::BTreeMap<String, std::collections::BTreeMap<String, f64>>,
    /// How it was fitted.
    pub config: IdentifyConfig,
    /// Each parameter, in the order named.
    pub parameters: Vec<ParamEstimate>,
    /// The final stage's correlations.
    pub correlations: Correlations,
    /// Condition number of the final stage's normalised Jacobian.
    pub condition: f64,
    /// The equation error's account.
    pub equation_error: EquationErrorReport,
    /// Where the output error started: `base` or `equation_error`.
    pub output_error_start: Option<&'static str>,
    /// The output-error stages.
    pub output_error: Vec<Stage>,
    /// The dispersion the fit leaves, written into `identified.ron`:
    /// correlated normal relative errors of the determined parameters a
    /// dispersion can carry (`null` if none).
    pub dispersion: Option<Dispersion>,
    /// The determined parameters a dispersion cannot carry (it perturbs
    /// the masses, inertias, centre of buoyancy and buoyancy ratio only).
    pub not_dispersed: Vec<String>,
    /// The base and the identified airship on the held-out flights.
    pub validation: Vec<ModelDrift>,
    /// The base scenario with the identified airship (`scenario.airship`).
    #[serde(skip)]
    pub scenario: Scenario,
}

fn label(logs: &[FlightLog]) -> Vec<String> {
    logs.iter().map(|l| l.path.display().to_string()).collect()
}

/// The per-flight constants of `logs`, by path, for the report.
fn constants_of<'a>(
    logs: impl Iterator<Item = &'a FlightLog>,
) -> std::collections::BTreeMap<String, std::collections::BTreeMap<String, f64>> {
    logs.filter(|l| !l.constants.is_empty())
        .map(|l| {
            let c = l
                .constants
                .iter()
                .map(|c| (c.name.clone(), c.value))
                .collect();
            (l.path.display().to_string(), c)
        })
        .collect()
}

/// The spread of a subset of a problem's parameters, from its normal
/// equations (their rows and columns).
fn sub_spread(nrm: &Normal, keep: &[usize]) -> Spread {
    let n = nrm.len();
    let mut sub = Normal::zeros(keep.len());
    for (a, &i) in keep.iter().enumerate() {
        sub.g[a] = nrm.g[i];
        for (b, &j) in keep.iter().enumerate() {
            sub.h[a * keep.len() + b] = nrm.h[i * n + j];
        }
    }
    sub.cost = nrm.cost;
    sub.residuals = nrm.residuals;
    sub.clusters = nrm
        .clusters
        .iter()
        .map(|g| keep.iter().map(|&i| g[i]).collect())
        .collect();
    spread(&sub)
}

/// Every output-error stage from `p`, then the spread at the end: the
/// last stage's normal equations (the objective it minimised), clustered
/// every [`output_error::CLUSTER_S`] along each window.
#[allow(clippy::too_many_arguments)]
fn stages_from(
    base: &AirshipParams,
    wind_m_s: [f64; 3],
    fit: &[FitParam],
    flights: &[Flight],
    oe: &OutputErrorConfig,
    mut p: Vec<f64>,
    stages: &mut Vec<Stage>,
) -> (Vec<f64>, (Normal, Spread)) {
    let initial = p.clone();
    for (k, &w) in oe.stages_s.iter().enumerate() {
        let problem = Problem::new(*base, fit, flights, w, oe).in_wind(wind_m_s);
        // A stage of short windows can end on a model that replays them
        // well and longer ones badly (unstable over the longer horizon):
        // the next stage then starts from the better of that end and the
        // first stage's start, on its own windows.
        let restarted = k > 0 && {
            let cost = |v: &[f64]| problem.evaluate(v, false).map_or(f64::INFINITY, |n| n.cost);
            cost(&initial) < cost(&p)
        };
        if restarted {
            p = initial.clone();
        }
        let (next, mut stage) =
            output_error::minimise(&problem, &p, oe.optimiser, oe.max_iterations, w);
        stage.restarted = restarted;
        p = next;
        stages.push(stage);
    }
    let last = *oe.stages_s.last().expect("at least one stage");
    let problem = Problem::new(*base, fit, flights, last, oe).in_wind(wind_m_s);
    let nrm = problem
        .evaluate(&p, true)
        .unwrap_or_else(|| Normal::zeros(fit.len()));
    let sp = spread(&nrm);
    (p, (nrm, sp))
}

/// The first point of `fit` on `base` along the line from `from` to `to`,
/// at `t = 1, 1/2, 1/4, ...` of the way, that is a physical airship. The
/// parameters set aside back at their base values may leave the mass
/// matrix indefinite beside the others' estimates (an inertia back, its
/// products not); the rest then restart as far along as keeps it positive
/// definite (on every flight, with its constants), at worst at `from`.
fn valid_start(
    base: &AirshipParams,
    fit: &[FitParam],
    flights: &[Flight],
    from: &[f64],
    to: &[f64],
) -> Vec<f64> {
    (0..=30)
        .map(|h| if h == 30 { 0.0 } else { 0.5f64.powi(h) })
        .map(|t| -> Vec<f64> { from.iter().zip(to).map(|(a, b)| a + t * (b - a)).collect() })
        .find(|p| output_error::airships(base, fit, p, flights).is_some())
        .unwrap_or_else(|| from.to_vec())
}

/// The better start of `problem` of the base values `from` and the
/// estimates, and whether it is the base.
fn rerun_start(problem: &Problem, from: Vec<f64>, estimates: Vec<f64>) -> (Vec<f64>, bool) {
    let cost = |v: &[f64]| problem.evaluate(v, false).map_or(f64::INFINITY, |n| n.cost);
    if cost(&from) < cost(&estimates) {
        (from, true)
    } else {
        (estimates, false)
    }
}

/// Identifies `cfg.fit` of `base`'s airship from `train`, and validates
/// the base and the identified airship on `test` (see the module docs).
pub fn identify(
    base: &Scenario,
    base_path: &Path,
    train: &[FlightLog],
    test: &[FlightLog],
    cfg: &IdentifyConfig,
) -> Result<Identification, IdentifyError> {
    if train.is_empty() {
        return Err(IdentifyError::InvalidArgument {
            arg: "--train",
            value: String::new(),
            reason: "needs at least one log".into(),
        });
    }
    if !cfg.equation_error.smoother.is_valid() {
        return Err(IdentifyError::InvalidArgument {
            arg: "--half-window/--smoother-order",
            value: format!(
                "{}/{}",
                cfg.equation_error.smoother.half_window, cfg.equation_error.smoother.order
            ),
            reason: "needs 1 <= order <= 4 and order below the window's length".into(),
        });
    }
    if !(cfg.equation_error.cluster_s.is_finite() && cfg.equation_error.cluster_s > 0.0) {
        return Err(IdentifyError::InvalidArgument {
            arg: "equation_error.cluster_s",
            value: cfg.equation_error.cluster_s.to_string(),
            reason: "must be finite and > 0 s".into(),
        });
    }
    if let Some(oe) = &cfg.output_error {
        if let Some(w) = oe.stages_s.iter().find(|w| w.is_nan() || **w <= 0.0) {
            return Err(IdentifyError::InvalidArgument {
                arg: "--windows-s",
                value: w.to_string(),
                reason: "each window must be > 0 s (inf: whole segments)".into(),
            });
        }
        if oe.stages_s.is_empty() {
            return Err(IdentifyError::InvalidArgument {
                arg: "--windows-s",
                value: String::new(),
                reason: "needs at least one stage (or --equation-error-only)".into(),
            });
        }
        if oe.stride == 0 {
            return Err(IdentifyError::InvalidArgument {
                arg: "--stride",
                value: "0".into(),
                reason: "must be at least 1".into(),
            });
        }
        if oe.substeps == 0 {
            return Err(IdentifyError::InvalidArgument {
                arg: "output_error.substeps",
                value: "0".into(),
                reason: "must be at least 1".into(),
            });
        }
        if !(oe.attitude_weight_m_per_rad.is_finite() && oe.attitude_weight_m_per_rad >= 0.0) {
            return Err(IdentifyError::InvalidArgument {
                arg: "--attitude-weight-m-per-rad",
                value: oe.attitude_weight_m_per_rad.to_string(),
                reason: "must be finite and >= 0 m/rad".into(),
            });
        }
    }
    let model = Model::new(base, base_path)?;
    let base_params = *model.airship().params();
    let wind0 = model.wind_m_s();
    let fit = resolve_in(&cfg.fit, &base_params, wind0)?;
    if let (None, Some(f)) = (
        &cfg.output_error,
        fit.iter().find(|f| f.wind_axis().is_some()),
    ) {
        return Err(IdentifyError::InvalidArgument {
            arg: "--fit",
            value: f.name.clone(),
            reason: "the wind is fitted by the output error (the equation error, in still \
                     air, does not see it): drop --equation-error-only or the wind"
                .into(),
        });
    }
    // A fitted parameter is one value for every flight: a flight cannot
    // know it beforehand.
    for log in train.iter().chain(test) {
        if let Some(c) = log
            .constants
            .iter()
            .find(|c| fit.iter().any(|f| f.name == c.name))
        {
            return Err(c.error(format!(
                "`{}` is fitted (--fit), so it cannot also be a per-flight constant",
                c.name
            )));
        }
    }
    // Each flight's wrenches through its own layout, and its constants.
    let (taus, constants): (Vec<Vec<Vec6>>, Vec<AirshipConstants>) = train
        .iter()
        .map(|l| {
            let (m, c) = model.for_log(l)?;
            Ok((m.wrenches(l)?, c))
        })
        .collect::<Result<Vec<_>, IdentifyError>>()?
        .into_iter()
        .unzip();

    // Equation error.
    let pairs: Vec<(&FlightLog, &[Vec6], &AirshipConstants)> = train
        .iter()
        .zip(&taus)
        .zip(&constants)
        .map(|((l, t), c)| (l, t.as_slice(), c))
        .collect();
    let rows = Rows::new(&pairs, &cfg.equation_error);
    let base_values = values_in(&base_params, wind0, &fit);
    // The equation error fits the airship; the wind waits for the output
    // error (free there, and never the equation error's estimate).
    let airship_idx: Vec<usize> = (0..fit.len())
        .filter(|&i| fit[i].wind_axis().is_none())
        .collect();
    let airship_fit: Vec<FitParam> = airship_idx.iter().map(|&i| fit[i].clone()).collect();
    let ee = equation_error::fit(&base_params, &airship_fit, &rows, &cfg.equation_error)
        .expanded(&airship_idx, &base_values);

    // Output error, on the parameters the equation error determined.
    let mut free: Vec<bool> = (0..fit.len())
        .map(|i| ee.free[i] || fit[i].wind_axis().is_some())
        .collect();
    let mut undetermined: Vec<(usize, Undetermined)> = ee.undetermined.clone();
    let mut current = base_values.clone();
    let mut stages = Vec::new();
    let mut start = None;
    let mut final_spread = None;
    if let Some(oe) = cfg
        .output_error
        .as_ref()
        .filter(|_| free.iter().any(|&f| f))
    {
        let flights: Vec<Flight> = train
            .iter()
            .zip(&taus)
            .zip(&constants)
            .map(|((l, t), c)| Flight::new(l, t).with_constants(c))
            .collect();
        let idx: Vec<usize> = (0..fit.len()).filter(|&i| free[i]).collect();
        let sub: Vec<FitParam> = idx.iter().map(|&i| fit[i].clone()).collect();
        let pick = |v: &[f64]| -> Vec<f64> { idx.iter().map(|&i| v[i]).collect() };
        let first = Problem::new(base_params, &sub, &flights, oe.stages_s[0], oe).in_wind(wind0);
        let cost = |v: &[f64]| first.evaluate(v, false).map_or(f64::INFINITY, |n| n.cost);
        let (from_ee, from_base) = (pick(&ee.values), pick(&base_values));
        let p = if cost(&from_ee) <= cost(&from_base) {
            start = Some("equation_error");
            from_ee
        } else {
            start = Some("base");
            from_base
        };
        let (mut p, mut sp) = stages_from(&base_params, wind0, &sub, &flights, oe, p, &mut stages);
        // What the replays cannot determine is set aside at its base value
        // (the spread of the rest recomputed), and the last stage runs once
        // more on the rest.
        let mut keep: Vec<usize> = (0..sub.len()).collect();
        let names: Vec<String> = sub.iter().map(|f| f.name.clone()).collect();
        let full = sp.0.clone();
        let sub_base: Vec<f64> = idx.iter().map(|&i| base_values[i]).collect();
        // Not excited: the replays barely move with it.
        let effect = effects(&full, &p, &sub_base);
        for (k, &e) in effect.iter().enumerate() {
            if e < EXCITED {
                keep.retain(|&j| j != k);
                free[idx[k]] = false;
                undetermined.push((idx[k], Undetermined::NotExcited));
            }
        }
        if keep.len() < sub.len() {
            sp.1 = sub_spread(&full, &keep);
        }
        // Confounded (only a combination is determined), or a magnitude
        // whose interval reaches zero (the data do not bound its size),
        // one at a time.
        loop {
            let vals: Vec<f64> = keep.iter().map(|&k| p[k]).collect();
            let magnitude: Vec<bool> = keep.iter().map(|&k| sub[k].is_magnitude()).collect();
            let at_bound: Vec<bool> = keep
                .iter()
                .map(|&k| p[k] <= sub[k].lo || p[k] >= sub[k].hi)
                .collect();
            let kept_names: Vec<String> = keep.iter().map(|&k| names[k].clone()).collect();
            match weakest(&sp.1, &vals, &magnitude, &at_bound, &kept_names) {
                Some((a, why)) => {
                    let k = keep.remove(a);
                    free[idx[k]] = false;
                    undetermined.push((idx[k], why));
                    sp.1 = sub_spread(&full, &keep);
                }
                _ => break,
            }
        }
        let kept_idx: Vec<usize> = keep.iter().map(|&k| idx[k]).collect();
        if keep.is_empty() {
            p.clear();
            sp.1 = spread(&Normal::zeros(0));
        } else if keep.len() < sub.len() {
            let mut base2 = base_params;
            for (k, f) in sub.iter().enumerate() {
                f.set(
                    &mut base2,
                    if keep.contains(&k) {
                        p[k]
                    } else {
                        base_values[idx[k]]
                    },
                );
            }
            let sub2: Vec<FitParam> = keep.iter().map(|&k| sub[k].clone()).collect();
            let from: Vec<f64> = keep.iter().map(|&k| base_values[idx[k]]).collect();
            let to: Vec<f64> = keep.iter().map(|&k| p[k]).collect();
            let p2 = valid_start(&base2, &sub2, &flights, &from, &to);
            // The last stage only: the earlier ones prepared its start,
            // which the rest still hold.
            let last_s = *oe.stages_s.last().expect("at least one stage");
            let last = OutputErrorConfig {
                stages_s: vec![last_s],
                ..oe.clone()
            };
            // The estimates compensated for what is now set aside, and
            // beside the base values they can replay far worse than the
            // base does (a damping set back to zero under masses that
            // needed it: a replay that blows up). The rerun then starts
            // from the base, whichever replays its windows better.
            let rerun = Problem::new(base2, &sub2, &flights, last_s, &last).in_wind(wind0);
            let (p2, from_base) = rerun_start(&rerun, from, p2);
            let (next, sp2) = stages_from(&base2, wind0, &sub2, &flights, &last, p2, &mut stages);
            if let Some(s) = stages.last_mut() {
                s.restarted |= from_base;
            }
            p = next;
            sp = sp2;
        }
        for (k, &i) in kept_idx.iter().enumerate() {
            current[i] = p[k];
        }
        final_spread = Some((kept_idx, sp.1));
    }
    let (kept, sp) = match final_spread {
        Some(v) => v,
        None => {
            current = ee.values.clone();
            (
                (0..fit.len()).filter(|&i| ee.free[i]).collect(),
                ee.spread.clone(),
            )
        }
    };
    let identified = with_values(&base_params, &fit, &current);
    let wind = wind_of(wind0, &fit, &current);
    Airship::new(identified).map_err(|e| IdentifyError::Mismatch {
        path: base_path.to_path_buf(),
        reason: format!("the identified airship is invalid: {e}"),
    })?;
    let parameters = report(&fit, &base_values, &current, &kept, &sp, &undetermined, &ee);
    let (dispersion, not_dispersed) = dispersion_of(&fit, &current, &kept, &sp);
    // The flights' air, when fitted, goes into the identified scenario, so
    // that validating it replays as the fit did.
    let mut scenario = if fit.iter().any(|f| f.wind_axis().is_some()) {
        with_steady_wind(base, wind)
    } else {
        base.clone()
    };
    scenario.airship = identified;
    if let Some(d) = &dispersion {
        scenario.dispersion = d.clone();
    }
    scenario.name = format!("{}-identified", base.name);
    scenario.description = format!(
        "{} identified from {} logs by airship-sim identify",
        base.name,
        train.len()
    );
    let validation = if test.is_empty() {
        Vec::new()
    } else {
        let mut identified_model = Model::new(&scenario, base_path)?;
        identified_model.label = scenario.name.clone();
        identified_model.path = PathBuf::from("identified.ron");
        validate(&Validation {
            models: vec![model, identified_model],
            flights: test.to_vec(),
            config: cfg.validation,
        })?
    };
    Ok(Identification {
        base: base_path.display().to_string(),
        train: label(train),
        test: label(test),
        constants: constants_of(train.iter().chain(test)),
        config: cfg.clone(),
        correlations: Correlations {
            names: kept.iter().map(|&i| fit[i].name.clone()).collect(),
            matrix: sp.correlation.clone(),
            covariance: sp.covariance.clone(),
        },
        condition: sp.condition,
        parameters,
        equation_error: EquationErrorReport {
            rows: ee.rows,
            iterations: ee.iterations,
            base_rms: ee.base_rms,
            rms: ee.rms,
            condition: ee.spread.condition,
        },
        output_error_start: start,
        output_error: stages,
        dispersion,
        not_dispersed,
        validation,
        scenario,
    })
}

/// The largest relative standard deviation a dispersion carries: beyond
/// it a relative error of the value means little (a value near zero) and
/// the truncation would redraw without end.
const MAX_DISPERSED_SIGMA: f64 = 0.225;

/// The correlated Gaussian dispersion of the determined parameters that
/// are [`ParamId`]s with a relative standard deviation `std / |value|` at
/// most [`MAX_DISPERSED_SIGMA`] (the fit's correlations, signed for the
/// values' signs, truncated at four of the largest deviations, at most
/// 0.9), and the names of the others.
pub(crate) fn dispersion_of(
    fit: &[FitParam],
    value: &[f64],
    kept: &[usize],
    sp: &Spread,
) -> (Option<Dispersion>, Vec<String>) {
    let mut ids = Vec::new();
    let mut at = Vec::new();
    let mut not = Vec::new();
    for (k, &i) in kept.iter().enumerate() {
        let id = ParamId::ALL.iter().find(|id| id.name() == fit[i].name);
        match id {
            Some(&id)
                if value[i] != 0.0
                    && sp.std[k].is_finite()
                    && sp.std[k] > 0.0
                    && sp.std[k] / value[i].abs() <= MAX_DISPERSED_SIGMA =>
            {
                ids.push(id);
                at.push(k);
            }
            _ => not.push(fit[i].name.clone()),
        }
    }
    if ids.is_empty() {
        return (None, not);
    }
    let sigma: Vec<f64> = at
        .iter()
        .map(|&k| sp.std[k] / value[kept[k]].abs())
        .collect();
    let correlation: Vec<Vec<f64>> = at
        .iter()
        .map(|&a| {
            at.iter()
                .map(|&b| {
                    if a == b {
                        1.0
                    } else {
                        // Relative errors are the errors over the values: a
                        // negative value flips the sign.
                        let sign = value[kept[a]].signum() * value[kept[b]].signum();
                        sign * sp.correlation[a][b]
                    }
                })
                .collect()
        })
        .collect();
    // Symmetric to the bit, as the dispersion checks.
    let n = at.len();
    let correlation: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i <= j {
                        correlation[i][j]
                    } else {
                        correlation[j][i]
                    }
                })
                .collect()
        })
        .collect();
    let bound = (4.0 * sigma.iter().copied().fold(0.0, f64::max)).min(0.9);
    let d = Dispersion {
        distribution: Distribution::Gaussian {
            sigma,
            correlation,
            bound,
        },
        params: ids,
    };
    match d.validate() {
        Ok(()) => (Some(d), not),
        Err(_) => {
            not.extend(d.params.iter().map(|p| p.name().to_string()));
            (None, not)
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn report(
    fit: &[FitParam],
    base: &[f64],
    value: &[f64],
    kept: &[usize],
    sp: &Spread,
    undetermined: &[(usize, Undetermined)],
    ee: &EquationErrorFit,
) -> Vec<ParamEstimate> {
    let finite = |x: f64| x.is_finite().then_some(x);
    fit.iter()
        .enumerate()
        .map(|(i, f)| {
            let k = kept.iter().position(|&j| j == i);
            let std = k.and_then(|k| finite(sp.std[k]));
            let v = value[i];
            let tol = 1e-9 * v.abs().max(1e-12);
            ParamEstimate {
                name: f.name.clone(),
                base: base[i],
                value: v,
                std,
                ci95: std.map(|s| [v - Z95 * s, v + Z95 * s]),
                at_bound: if k.is_some() && (v - f.lo).abs() <= tol {
                    Some("lower")
                } else if k.is_some() && (v - f.hi).abs() <= tol {
                    Some("upper")
                } else {
                    None
                },
                bounds: [finite(f.lo), finite(f.hi)],
                undetermined: undetermined.iter().find(|u| u.0 == i).map(|u| u.1.clone()),
                poorly_determined: std.is_some_and(|s| Z95 * s > v.abs()),
                equation_error: ee.free[i].then(|| ee.values[i]),
            }
        })
        .collect()
}

/// The columns of `identify.csv`, a row per parameter.
pub const IDENTIFY_CSV_COLUMNS: [&str; 12] = [
    "name",
    "base",
    "value",
    "std",
    "ci95_lo",
    "ci95_hi",
    "lower_bound",
    "upper_bound",
    "at_bound",
    "undetermined",
    "poorly_determined",
    "equation_error",
];

/// `identify.csv`: a row per parameter, empty cells where a value does
/// not exist (pandas reads them as NaN).
pub fn identify_csv(id: &Identification) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(IDENTIFY_CSV_COLUMNS).expect("in memory");
    let num = |x: Option<f64>| x.map(|v| format!("{v:e}")).unwrap_or_default();
    for p in &id.parameters {
        w.write_record([
            p.name.clone(),
            format!("{:e}", p.base),
            format!("{:e}", p.value),
            num(p.std),
            num(p.ci95.map(|c| c[0])),
            num(p.ci95.map(|c| c[1])),
            num(p.bounds[0]),
            num(p.bounds[1]),
            p.at_bound.unwrap_or_default().to_string(),
            match &p.undetermined {
                None => String::new(),
                Some(Undetermined::NotExcited) => "not_excited".into(),
                Some(Undetermined::Confounded { .. }) => "confounded".into(),
                Some(Undetermined::TooUncertain { .. }) => "too_uncertain".into(),
            },
            p.poorly_determined.to_string(),
            num(p.equation_error),
        ])
        .expect("in memory");
    }
    String::from_utf8(w.into_inner().expect("in memory")).expect("UTF-8")
}

/// The table `airship-sim identify` prints: each parameter, then the
/// validation.
pub fn identify_table(id: &Identification) -> String {
    let mut out = format!(
        "{:<28} {:>12} {:>12} {:>12}  note\n",
        "parameter", "base", "identified", "95% +-"
    );
    for p in &id.parameters {
        let note = match (&p.undetermined, p.at_bound, p.poorly_determined) {
            (Some(Undetermined::NotExcited), _, _) => "undetermined: not excited, kept".to_string(),
            (Some(Undetermined::Confounded { with }), _, _) => {
                format!("undetermined: confounded with {}, kept", with.join(", "))
            }
            (Some(Undetermined::TooUncertain { .. }), _, _) => {
                "undetermined: its interval reaches zero, kept".to_string()
            }
            (None, Some(b), _) => format!("at its {b} bound"),
            (None, None, true) => "poorly determined".to_string(),
            _ => String::new(),
        };
        out.push_str(&format!(
            "{:<28} {:>12.5e} {:>12.5e} {:>12}  {note}\n",
            p.name,
            p.base,
            p.value,
            p.std
                .map(|s| format!("{:.2e}", Z95 * s))
                .unwrap_or_else(|| "-".into()),
        ));
    }
    if !id.validation.is_empty() {
        out.push('\n');
        out.push_str(&crate::validation::validate_table(&id.validation));
    }
    out
}

/// Writes `identify.json`, `identify.csv`, `identified.ron` and the
/// validation's files (`validate.json`, `validate.csv`, with `figures` its
/// two figures) into `out`, each whole or not at all.
pub fn write_identification(
    id: &Identification,
    test: &[FlightLog],
    out: &Path,
    figures: bool,
) -> Result<Vec<PathBuf>, IdentifyError> {
    crate::validation::create_dir(out)?;
    let json = out.join("identify.json");
    let text = serde_json::to_string_pretty(id).expect("plain data serialises");
    sim_runner::output::write_atomic(&json, text.as_bytes())?;
    let csv = out.join("identify.csv");
    sim_runner::output::write_atomic(&csv, identify_csv(id).as_bytes())?;
    let ron = out.join("identified.ron");
    let header = format!(
        "// {} with its airship identified by airship-sim identify from:\n{}// See identify.json beside this file for every estimate's interval.\n",
        id.base,
        id.train
            .iter()
            .map(|t| format!("//   {t}\n"))
            .collect::<String>()
    );
    sim_runner::output::write_atomic(
        &ron,
        format!("{header}{}\n", id.scenario.to_ron()).as_bytes(),
    )?;
    let mut written = vec![json, csv, ron];
    if !id.validation.is_empty() {
        written.extend(crate::validation::write_validation(
            &id.validation,
            test,
            &id.config.validation,
            out,
            figures,
        )?);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit_params::{resolve, values};

    /// A noise-free 30 s surge log of `truth` at 20 Hz, and its wrenches.
    fn surge_log(truth: AirshipParams) -> (FlightLog, Vec<Vec6>) {
        let airship = Airship::new(truth).unwrap();
        let (dt, n) = (0.05, 600);
        let tau = |t: f64| -> Vec6 {
            let surge = 40.0 * (0.3 * t).sin() + 20.0 * (0.71 * t).sin();
            [surge, 0.0, 0.0, 0.0, 0.0, 0.0]
        };
        let mut x = airship_model::State {
            eta: [0.0, 0.0, -20.0, 0.0, 0.0, 0.0],
            nu: [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        };
        let (mut t, mut eta, mut nu, mut w) = (vec![], vec![], vec![], vec![]);
        for k in 0..n {
            let tk = k as f64 * dt;
            t.push(tk);
            eta.push(x.eta);
            nu.push(x.nu);
            w.push(tau(tk));
            x = closed_loop::rk4_step(&airship, &x, &tau(tk), dt).unwrap();
        }
        let log = FlightLog::from_columns(
            "surge.csv".as_ref(),
            t,
            eta,
            Some(nu),
            crate::Inputs::Wrench(w.clone()),
        )
        .unwrap();
        (log, w)
    }

    /// The rerun after a set-aside starts from the base when the estimates
    /// replay worse (here a surge damping far negative, whose replay grows
    /// without bound), and from the estimates when they replay better.
    #[test]
    fn the_rerun_starts_from_the_base_when_the_estimates_blow_up() {
        let mut truth = AirshipParams::paper();
        truth.damping.linear[0] = 5.0;
        let (log, w) = surge_log(truth);
        let flights = [Flight::new(&log, &w)];
        let mut base = truth;
        base.damping.linear[0] = 1.0;
        let fit = resolve(&["damping.linear[0]".to_string()], &base).unwrap();
        let oe = OutputErrorConfig::default();
        let problem = Problem::new(base, &fit, &flights, f64::INFINITY, &oe);
        assert_eq!(
            rerun_start(&problem, vec![1.0], vec![-60.0]),
            (vec![1.0], true)
        );
        assert_eq!(
            rerun_start(&problem, vec![1.0], vec![5.0]),
            (vec![5.0], false)
        );
    }

    /// A noise-free surge log of an airship with quadratic surge damping,
    /// fitted with linear damping only: short windows and whole flights
    /// then want different values. Started at the whole flight's best
    /// value, the 0.5 s stage moves away from it, so the whole-flight stage
    /// restarts from that start and ends where a whole-flight stage alone
    /// ends; started at the base, nothing restarts.
    #[test]
    fn a_stage_restarts_when_the_stage_before_made_its_windows_worse() {
        let mut truth = AirshipParams::paper();
        truth.damping.quadratic[0] = 4.0;
        let (log, w) = surge_log(truth);
        let flights = [Flight::new(&log, &w)];
        let mut base = truth;
        base.damping.quadratic[0] = 0.0;
        let fit = resolve(&["damping.linear[0]".to_string()], &base).unwrap();
        let oe = OutputErrorConfig {
            stages_s: vec![0.5, f64::INFINITY],
            stride: 2,
            max_iterations: 15,
            ..OutputErrorConfig::default()
        };
        let whole = OutputErrorConfig {
            stages_s: vec![f64::INFINITY],
            ..oe.clone()
        };
        let p0 = values(&base, &fit);
        let mut stages = Vec::new();
        let (best, _) = stages_from(
            &base,
            [0.0; 3],
            &fit,
            &flights,
            &whole,
            p0.clone(),
            &mut stages,
        );
        assert!(
            best[0] > 1.0,
            "the whole flight wants surge damping: {best:?}"
        );
        let mut stages = Vec::new();
        let (p, _) = stages_from(
            &base,
            [0.0; 3],
            &fit,
            &flights,
            &oe,
            best.clone(),
            &mut stages,
        );
        let short = Problem::new(base, &fit, &flights, 0.5, &oe);
        let long = Problem::new(base, &fit, &flights, f64::INFINITY, &oe);
        assert!(
            stages[1].restarted,
            "{stages:?}: the 0.5 s stage ended at a whole-flight cost of {} against {} at its start",
            long.evaluate(&p, false).unwrap().cost,
            long.evaluate(&best, false).unwrap().cost
        );
        assert!(!stages[0].restarted);
        // The short windows did want another value.
        let mut alone = Vec::new();
        let short_only = OutputErrorConfig {
            stages_s: vec![0.5],
            ..oe.clone()
        };
        let (q, _) = stages_from(
            &base,
            [0.0; 3],
            &fit,
            &flights,
            &short_only,
            best.clone(),
            &mut alone,
        );
        assert!(
            short.evaluate(&q, false).unwrap().cost < short.evaluate(&best, false).unwrap().cost
        );
        assert!(
            (q[0] - best[0]).abs() > 1e-3 * best[0].abs(),
            "{q:?} {best:?}"
        );
        // Restarted from the whole flight's best: it stays there.
        assert!(
            (p[0] - best[0]).abs() <= 1e-6 * best[0].abs(),
            "{p:?} {best:?}"
        );
        // From the base, the short stage helps the whole flight too.
        let mut from_base = Vec::new();
        stages_from(&base, [0.0; 3], &fit, &flights, &oe, p0, &mut from_base);
        assert!(!from_base[1].restarted, "{from_base:?}");
    }

    /// An inertia set aside at its base value beside a product estimated
    /// against a larger inertia: the product restarts as far toward its
    /// estimate as keeps the tensor positive definite.
    #[test]
    fn a_restart_keeps_the_airship_physical() {
        let mut base = AirshipParams::paper();
        base.i_x_kg_m2 = 1.0;
        base.i_y_kg_m2 = 1.0;
        let fit = resolve(&["i_xy_kg_m2".to_string()], &base).unwrap();
        // Estimated beside an inertia far larger than the base's.
        assert!(Airship::new(with_values(&base, &fit, &[1e3])).is_err());
        let p = valid_start(&base, &fit, &[], &[0.0], &[1e3]);
        assert!(p[0] > 0.0 && p[0] < 1e3, "{p:?}");
        assert!(Airship::new(with_values(&base, &fit, &p)).is_ok());
        assert!(Airship::new(with_values(&base, &fit, &[2.0 * p[0]])).is_err());
        // A valid estimate is kept as it is.
        assert_eq!(valid_start(&base, &fit, &[], &[0.0], &[0.5]), [0.5]);
    }

    /// A negative value flips its relative error's correlation; a
    /// parameter too uncertain for a relative error, or not a dispersion
    /// parameter, is left out and named.
    #[test]
    fn the_dispersion_signs_its_correlations() {
        let base = AirshipParams::paper();
        let fit = resolve(
            &["m_kg,z_c_m,i_z_kg_m2".to_string(), "x_c_m".to_string()],
            &base,
        )
        .unwrap();
        let value = [10.0, -0.5, 20.0, 1e-4];
        let std = [0.1, 0.01, 0.2, 0.01];
        let rho = 0.5;
        let correlation = (0..4)
            .map(|i| (0..4).map(|j| if i == j { 1.0 } else { rho }).collect())
            .collect();
        let sp = Spread {
            std: std.to_vec(),
            correlation,
            covariance: Vec::new(),
            condition: 1.0,
            unexcited: Vec::new(),
            confounded: Vec::new(),
        };
        let (d, not) = dispersion_of(&fit, &value, &[0, 1, 2, 3], &sp);
        let d = d.unwrap();
        assert_eq!(d.params, [ParamId::M, ParamId::ZC, ParamId::IZ]);
        assert_eq!(not, ["x_c_m"], "relative sigma 100: not dispersed");
        let Distribution::Gaussian {
            sigma,
            correlation,
            bound,
        } = &d.distribution
        else {
            panic!("{d:?}")
        };
        assert_eq!(sigma, &[0.01, 0.02, 0.01]);
        assert_eq!(correlation[0][1], -rho, "m_kg > 0, z_c_m < 0");
        assert_eq!(correlation[1][2], -rho);
        assert_eq!(correlation[0][2], rho);
        assert!((bound - 0.08).abs() < 1e-12);
    }
}
