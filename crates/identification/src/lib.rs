//! # identification
//!
//! Meets a real airship (SPEC 10): flight logs read and checked, a
//! scenario's airship replayed on them to measure how far it drifts from
//! what flew, and its parameters fitted to them.
//!
//! - [`FlightLog`]: the toolkit's log format (CSV, optionally gzipped, or
//!   Parquet; docs in [`flight_log`]), refused with its file, row and
//!   column when malformed, split at gaps.
//! - Per-flight constants ([`Constant`], `<name>.constants.csv` beside a
//!   log): parameters known on one flight alone, applied wherever it is
//!   replayed or fitted ([`Model::for_log`]).
//! - The air: replays fly the scenario's steady winds ([`Model::plant`]),
//!   and `wind` is a parameter the output error fits ([`fit_params`]).
//! - [`rgblimp`]: the RGBlimp's published flights, mapped to that format.
//! - [`drift`]: the validation numbers of SPEC 10.4, from the start and as
//!   multi-step predictions.
//! - [`Model`]: a scenario's airship and actuators, and the body wrench
//!   each logged row applies.
//! - [`validate`] (with [`validation`]): several models on the same flights,
//!   side by side, as `validate.json`, `validate.csv` and figures.
//! - [`identify`]: a scenario's parameters fitted to logs (SPEC 10.2-10.3),
//!   named as a scenario writes them ([`fit_params`]): equation error on
//!   the regressor with a Savitzky-Golay smoother ([`equation_error`],
//!   [`smoother`]), then output error on replayed windows
//!   ([`output_error`]), with the cluster-robust covariance and what the
//!   logs cannot determine ([`estimate`]); written by
//!   [`write_identification`] as `identify.json`, `identify.csv` and
//!   `identified.ron` with the fit's dispersion.
//!
//! ```no_run
//! use identification::{DriftConfig, Model, rgblimp};
//! let model = Model::from_scenario("scenarios/rgblimp.ron".as_ref())?;
//! let flight = rgblimp::read("data/rgblimp/data_4.csv.gz".as_ref())?;
//! let tau = model.wrenches(&flight.log)?;
//! let d = identification::drift::flight_drift(model.airship(), &flight.log, &tau, &DriftConfig::default());
//! println!("{:.2} m mean drift", d.from_start.mean_position_m);
//! # Ok::<(), identification::IdentifyError>(())
//! ```

pub mod drift;
pub mod equation_error;
mod error;
pub mod estimate;
pub mod fit_params;
pub mod flight_log;
mod identify;
pub mod output_error;
pub mod rgblimp;
pub mod smoother;
pub mod validation;

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use actuators::{ActuatorConfig, Channels};
use airship_model::{Airship, Vec6};
use sim_runner::Scenario;

pub use drift::{DriftConfig, DriftSummary, FlightDrift};
pub use error::IdentifyError;
pub use flight_log::{Constant, FlightLog, Inputs};
pub use identify::{
    Correlations, EquationErrorReport, IDENTIFY_CSV_COLUMNS, Identification, IdentifyConfig,
    ParamEstimate, identify, identify_csv, identify_table, write_identification,
};

/// A scenario's airship and actuators: what a log is replayed on.
#[derive(Clone, Debug)]
pub struct Model {
    /// Its name in reports (the scenario's name).
    pub label: String,
    /// The scenario file.
    pub path: PathBuf,
    airship: Airship,
    channels: Option<Channels>,
    scenario: Box<Scenario>,
    wind_m_s: [f64; 3],
}

/// A flight's per-flight constants on the airship, resolved: each
/// parameter and its value on that flight.
pub type AirshipConstants = Vec<(fit_params::FitParam, f64)>;

impl Model {
    /// The nominal airship and the actuators of a scenario file.
    pub fn from_scenario(path: &Path) -> Result<Model, IdentifyError> {
        let scenario = Scenario::load(path)?;
        Model::new(&scenario, path)
    }

    /// The nominal airship and the actuators of a loaded scenario.
    pub fn new(scenario: &Scenario, path: &Path) -> Result<Model, IdentifyError> {
        let airship = Airship::new(scenario.airship).map_err(|e| IdentifyError::Mismatch {
            path: path.to_path_buf(),
            reason: format!("airship: {e}"),
        })?;
        let channels =
            scenario
                .actuators
                .build(scenario.sim.dt_s)
                .map_err(|e| IdentifyError::Mismatch {
                    path: path.to_path_buf(),
                    reason: format!("actuators: {e}"),
                })?;
        Ok(Model {
            label: scenario.name.clone(),
            path: path.to_path_buf(),
            airship,
            channels,
            wind_m_s: steady_wind(scenario),
            scenario: Box::new(scenario.clone()),
        })
    }

    /// The steady wind its flights are replayed in, m/s, earth frame
    /// `[north, east, down]`: the sum of the scenario's `SteadyWind`s
    /// (gusts, turbulence and force disturbances are not replayed: a log
    /// records one realisation of them).
    pub fn wind_m_s(&self) -> [f64; 3] {
        self.wind_m_s
    }

    /// The model `log` flew: this one with the log's per-flight constants
    /// ([`flight_log::read_constants`]) in place of the scenario's values,
    /// and those of them that are the airship's parameters (the rest move
    /// thrusters). Itself when the log has none. A name the scenario does
    /// not have, or constants that make the airship invalid, are refused
    /// at the constants file's row.
    pub fn for_log(
        &self,
        log: &FlightLog,
    ) -> Result<(Cow<'_, Model>, AirshipConstants), IdentifyError> {
        if log.constants.is_empty() {
            return Ok((Cow::Borrowed(self), Vec::new()));
        }
        let mut s = (*self.scenario).clone();
        let mut airship = Vec::new();
        for c in &log.constants {
            if let Some(rest) = c.name.strip_prefix("thrusters.") {
                set_thruster(&mut s.actuators, rest, c)?;
            } else {
                let f = fit_params::named(&c.name, &s.airship).map_err(|r| c.error(r))?;
                f.set(&mut s.airship, c.value);
                airship.push((f, c.value));
            }
        }
        let mut m = Model::new(&s, &self.path).map_err(|e| {
            let reason = match e {
                IdentifyError::Mismatch { reason, .. } => reason,
                other => other.to_string(),
            };
            IdentifyError::log(
                &log.constants[0].path,
                None,
                None,
                format!("with these constants, {}'s {reason}", self.path.display()),
            )
        })?;
        m.label = self.label.clone();
        Ok((Cow::Owned(m), airship))
    }

    /// The airship.
    pub fn airship(&self) -> &Airship {
        &self.airship
    }

    /// The airship in its steady wind: what a log is replayed on.
    pub fn plant(&self) -> closed_loop::InSteadyAir<'_, Airship> {
        closed_loop::InSteadyAir {
            plant: &self.airship,
            wind_m_s: self.wind_m_s,
        }
    }

    /// The body wrench of each row of `log`: its logged wrench, or its
    /// thrusts through the scenario's layout `tau = B f` (each thruster of
    /// the layout must be logged, and each logged thrust be one of the
    /// layout's; lags and ranges are not applied: the log says what the
    /// thrusters gave).
    pub fn wrenches(&self, log: &FlightLog) -> Result<Vec<Vec6>, IdentifyError> {
        match &log.inputs {
            Inputs::Wrench(w) => Ok(w.clone()),
            Inputs::Thrusts { names, values } => {
                let mismatch = |reason: String| IdentifyError::Mismatch {
                    path: log.path.clone(),
                    reason,
                };
                let ch = match &self.channels {
                    Some(ch) if ch.is_thrusters() => ch,
                    _ => {
                        return Err(mismatch(format!(
                            "the log gives thrusts, but scenario {} has no Thrusters layout to map them",
                            self.path.display()
                        )));
                    }
                };
                let layout: Vec<&str> = (0..ch.len()).map(|j| ch.name(j)).collect();
                let index: Vec<usize> = names
                    .iter()
                    .map(|n| {
                        layout.iter().position(|l| l == n).ok_or_else(|| {
                            mismatch(format!(
                                "column thrust_{n}_n: the layout of {} has no thruster `{n}` (it has {})",
                                self.path.display(),
                                layout.join(", ")
                            ))
                        })
                    })
                    .collect::<Result<_, _>>()?;
                if let Some(missing) = layout.iter().find(|l| !names.iter().any(|n| n == *l)) {
                    return Err(mismatch(format!(
                        "the log has no column thrust_{missing}_n for thruster `{missing}` of {}",
                        self.path.display()
                    )));
                }
                Ok(values
                    .iter()
                    .map(|row| {
                        let mut y = vec![0.0; ch.len()];
                        for (v, &j) in row.iter().zip(&index) {
                            y[j] = *v;
                        }
                        ch.wrench_of(&y)
                    })
                    .collect())
            }
        }
    }
}

/// The sum of `scenario`'s steady winds, m/s.
fn steady_wind(scenario: &Scenario) -> [f64; 3] {
    let mut w = [0.0; 3];
    for d in &scenario.disturbances {
        if let disturbances::DisturbanceModel::SteadyWind { velocity_m_s } = d {
            for (a, b) in w.iter_mut().zip(velocity_m_s) {
                *a += b;
            }
        }
    }
    w
}

/// `scenario` with one steady wind of `wind_m_s` in place of its steady
/// winds (none when it is still air), the other disturbances kept.
pub fn with_steady_wind(scenario: &Scenario, wind_m_s: [f64; 3]) -> Scenario {
    let mut s = scenario.clone();
    s.disturbances
        .retain(|d| !matches!(d, disturbances::DisturbanceModel::SteadyWind { .. }));
    if wind_m_s != [0.0; 3] {
        s.disturbances
            .push(disturbances::DisturbanceModel::SteadyWind {
                velocity_m_s: wind_m_s,
            });
    }
    s
}

/// Sets `thrusters.<rest>` (`<name>.position_m[i]`) to `c`'s value.
fn set_thruster(
    actuators: &mut ActuatorConfig,
    rest: &str,
    c: &Constant,
) -> Result<(), IdentifyError> {
    let ActuatorConfig::Thrusters { thrusters, .. } = actuators else {
        return Err(c.error(format!(
            "`{}`: the scenario has no Thrusters layout",
            c.name
        )));
    };
    let names: Vec<String> = thrusters
        .iter()
        .enumerate()
        .map(|(j, t)| t.name.clone().unwrap_or_else(|| format!("t{j}")))
        .collect();
    let axis = rest.rsplit_once(".position_m[").and_then(|(name, tail)| {
        let i: usize = tail.strip_suffix(']')?.parse().ok()?;
        (i < 3).then_some((name, i))
    });
    let Some((name, i)) = axis else {
        return Err(c.error(format!(
            "`{}`: a thruster's constant is thrusters.<name>.position_m[i], i = 0, 1 or 2",
            c.name
        )));
    };
    let Some(j) = names.iter().position(|n| n == name) else {
        return Err(c.error(format!(
            "`{}`: the layout has no thruster `{name}` (it has {})",
            c.name,
            names.join(", ")
        )));
    };
    thrusters[j].position_m[i] = c.value;
    Ok(())
}

/// What [`validate`] compares: models on flights.
#[derive(Clone, Debug)]
pub struct Validation {
    /// The models, in report order.
    pub models: Vec<Model>,
    /// The flights.
    pub flights: Vec<FlightLog>,
    /// How to replay.
    pub config: DriftConfig,
}

/// One model's drift on every flight.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ModelDrift {
    /// The model's label.
    pub model: String,
    /// Its scenario file.
    pub scenario: String,
    /// The averages over the flights.
    pub summary: DriftSummary,
    /// Per flight.
    pub flights: Vec<FlightDrift>,
}

/// Replays every flight on every model.
pub fn validate(v: &Validation) -> Result<Vec<ModelDrift>, IdentifyError> {
    if !(v.config.restart_every_s.is_finite() && v.config.restart_every_s > 0.0) {
        return Err(IdentifyError::InvalidArgument {
            arg: "--restart-every",
            value: v.config.restart_every_s.to_string(),
            reason: "must be finite and > 0 s".into(),
        });
    }
    if !(v.config.curve_step_s.is_finite() && v.config.curve_step_s > 0.0) {
        return Err(IdentifyError::InvalidArgument {
            arg: "curve_step_s",
            value: v.config.curve_step_s.to_string(),
            reason: "must be finite and > 0 s".into(),
        });
    }
    if v.config.substeps == 0 {
        return Err(IdentifyError::InvalidArgument {
            arg: "--substeps",
            value: "0".into(),
            reason: "must be at least 1".into(),
        });
    }
    v.models
        .iter()
        .map(|m| {
            let flights = v
                .flights
                .iter()
                .map(|log| {
                    let (m, _) = m.for_log(log)?;
                    let tau = m.wrenches(log)?;
                    Ok(drift::flight_drift(&m.plant(), log, &tau, &v.config))
                })
                .collect::<Result<Vec<_>, IdentifyError>>()?;
            Ok(ModelDrift {
                model: m.label.clone(),
                scenario: m.path.display().to_string(),
                summary: drift::summarise(&flights),
                flights,
            })
        })
        .collect()
}
