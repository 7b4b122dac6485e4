//! The `tuning:` section of a scenario file: what `cargo xtask tune` takes
//! on its command line, field by field, in the same notation, so that a
//! tuning is kept beside the scenario it tunes:
//!
//! ```ron
//! tuning: (
//!     controller: "ntsmc",
//!     params: ["kappa=0.5:30:log", "c_att=0.05:2:log"],
//!     objective: "p95:convergence_time_s",
//!     max_diverged: 0.01,
//!     limits: ["p95:peak_force_n<=30000"],
//!     samples: 368,
//!     t_end_s: 60.0,
//! ),
//! ```
//!
//! A flag given on the command line overrides its field. Errors in the
//! section name the file, the line and column, and the field, as the
//! scenario's own errors do.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Deserializer};
use sim_runner::{FieldPath, Scenario};

use crate::TuneError;
use crate::spec::{Limit, Objective, Optimiser, ParamSpec, TuneSpec};

/// A value written as its command-line text (`"kappa=1:30:log"`), parsed
/// as it is read so that RON points at the string when it is malformed.
#[derive(Clone, Debug, PartialEq)]
pub struct Text<T>(pub T);

impl<'de, T: FromStr<Err = TuneError>> Deserialize<'de> for Text<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map(Text).map_err(|e| match e {
            TuneError::InvalidArgument { reason, .. } => {
                serde::de::Error::custom(format!("{s:?}: {reason}"))
            }
            other => serde::de::Error::custom(other.to_string()),
        })
    }
}

/// The section, every field optional (a flag or the default fills it).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuningSection {
    /// `--controller`.
    pub controller: Option<String>,
    /// `--param`, each `name=lo:hi[:log]`.
    #[serde(default)]
    pub params: Vec<Text<ParamSpec>>,
    /// `--objective`.
    pub objective: Option<Text<Objective>>,
    /// `--max-diverged`.
    pub max_diverged: Option<f64>,
    /// `--min-converged-by-t-s`.
    pub min_converged_by_t_s: Option<f64>,
    /// `--limit`, each `statistic:metric<=max`.
    #[serde(default)]
    pub limits: Vec<Text<Limit>>,
    /// `--optimiser`.
    pub optimiser: Option<Text<Optimiser>>,
    /// `--samples`.
    pub samples: Option<u64>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--holdout-samples`.
    pub holdout_samples: Option<u64>,
    /// `--holdout-seed`.
    pub holdout_seed: Option<u64>,
    /// `--max-evals`.
    pub max_evals: Option<usize>,
    /// `--t-end-s`.
    pub t_end_s: Option<f64>,
}

/// What the command line gave (`None`, empty: not given). With the `cli`
/// feature it is the flags themselves (`clap::Args`), so a command
/// flattens it rather than repeating each.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct TuneArgs {
    /// The controller's label.
    #[cfg_attr(feature = "cli", arg(long))]
    pub controller: Option<String>,
    /// A tuned gain and its bounds, `name=lo:hi` or `name=lo:hi:log`;
    /// repeat for each (kappa, c_pos, c_att; gamma, lambda1_pos, ...).
    #[cfg_attr(feature = "cli", arg(long = "param", value_name = "NAME=LO:HI[:log]"))]
    pub params: Vec<String>,
    /// What to minimise: `mean` or `pNN` of convergence_time_s, iae,
    /// control_energy, peak_force_n or peak_torque_nm
    /// [default: p95:convergence_time_s].
    #[cfg_attr(feature = "cli", arg(long))]
    pub objective: Option<String>,
    /// Constraint: P(diverged) <= EPS on its 95 % upper bound.
    #[cfg_attr(feature = "cli", arg(long, value_name = "EPS"))]
    pub max_diverged: Option<f64>,
    /// TS-NTSMC constraint: P(converged by t_s) >= 1 - EPS on its lower bound.
    #[cfg_attr(feature = "cli", arg(long, value_name = "EPS"))]
    pub min_converged_by_t_s: Option<f64>,
    /// Constraint on a statistic, e.g. `p99:peak_force_n<=2000` (the
    /// demanded wrench within actuator limits); repeat for each.
    #[cfg_attr(feature = "cli", arg(long = "limit", value_name = "STAT:METRIC<=MAX"))]
    pub limits: Vec<String>,
    /// `nelder-mead` (local, from the scenario's gains), or
    /// `particle-swarm[:N]` (global, N particles flown together,
    /// default 12) [default: nelder-mead].
    #[cfg_attr(feature = "cli", arg(long))]
    pub optimiser: Option<String>,
    /// Airships every candidate flies [default: 64].
    #[cfg_attr(feature = "cli", arg(long))]
    pub samples: Option<u64>,
    /// Their seed [default: 1].
    #[cfg_attr(feature = "cli", arg(long))]
    pub seed: Option<u64>,
    /// Held-out airships for the winner and the scenario's own gains
    /// [default: 256].
    #[cfg_attr(feature = "cli", arg(long))]
    pub holdout_samples: Option<u64>,
    /// Their seed (must differ from --seed) [default: 2].
    #[cfg_attr(feature = "cli", arg(long))]
    pub holdout_seed: Option<u64>,
    /// Most candidates evaluated [default: 40].
    #[cfg_attr(feature = "cli", arg(long))]
    pub max_evals: Option<usize>,
    /// Fly a shorter horizon than the scenario's, s.
    #[cfg_attr(feature = "cli", arg(long))]
    pub t_end_s: Option<f64>,
}

/// Defaults of what neither the flags nor the section give.
pub mod defaults {
    /// `--objective`.
    pub const OBJECTIVE: &str = "p95:convergence_time_s";
    /// `--samples`.
    pub const SAMPLES: u64 = 64;
    /// `--seed`.
    pub const SEED: u64 = 1;
    /// `--holdout-samples`.
    pub const HOLDOUT_SAMPLES: u64 = 256;
    /// `--holdout-seed`.
    pub const HOLDOUT_SEED: u64 = 2;
    /// `--max-evals`.
    pub const MAX_EVALS: usize = 40;
}

/// A scenario file read for tuning: the scenario, its `tuning:` section
/// (if any) and the text, for positions.
#[derive(Clone, Debug)]
pub struct TuningFile {
    /// The scenario, loaded and validated as `airship-sim` loads it.
    pub scenario: Scenario,
    /// Its `tuning:` section.
    pub section: Option<TuningSection>,
    /// The file.
    pub path: PathBuf,
    /// Its text.
    pub text: String,
}

#[derive(Deserialize)]
#[serde(rename = "Scenario")]
struct SectionOnly {
    #[serde(default)]
    tuning: Option<TuningSection>,
}

impl TuningFile {
    /// Reads `path`: the scenario with its errors, then the section with
    /// its own (file, line, column, field).
    pub fn load(path: &Path) -> Result<TuningFile, TuneError> {
        let text = sim_runner::scenario::read_capped(path, sim_runner::MAX_SCENARIO_BYTES)?;
        let scenario = Scenario::from_ron(&text, path)?;
        let section = Self::section(&text, path)?;
        Ok(TuningFile {
            scenario,
            section,
            path: path.to_path_buf(),
            text,
        })
    }

    /// The `tuning:` section of scenario text.
    pub fn section(text: &str, path: &Path) -> Result<Option<TuningSection>, TuneError> {
        let opts = ron::Options::default().with_default_extension(sim_runner::RON_EXTENSIONS);
        let only: SectionOnly = opts.from_str(text).map_err(|e| {
            let (line, col) = (e.span.start.line, e.span.start.col);
            let field =
                sim_runner::FieldPath::at_offset(text, sim_runner::offset_of(text, line, col));
            TuneError::Section {
                path: path.to_path_buf(),
                line,
                col,
                field: field.to_string(),
                message: sim_runner::shorten_words(&e.code.to_string()),
            }
        })?;
        Ok(only.tuning)
    }

    /// The tuning the flags and the section describe together (a flag
    /// overrides its field), checked against the scenario, and the horizon
    /// the candidates fly. An error in a value the section gave names its
    /// line and column.
    pub fn spec(&self, args: &TuneArgs) -> Result<(TuneSpec, Option<f64>), TuneError> {
        let none = TuningSection::default();
        let sec = self.section.as_ref().unwrap_or(&none);
        // (field, given by a flag, given by the section)
        let given = [
            (
                "controller",
                args.controller.is_some(),
                sec.controller.is_some(),
            ),
            ("params", !args.params.is_empty(), !sec.params.is_empty()),
            (
                "objective",
                args.objective.is_some(),
                sec.objective.is_some(),
            ),
            (
                "max_diverged",
                args.max_diverged.is_some(),
                sec.max_diverged.is_some(),
            ),
            (
                "min_converged_by_t_s",
                args.min_converged_by_t_s.is_some(),
                sec.min_converged_by_t_s.is_some(),
            ),
            ("limits", !args.limits.is_empty(), !sec.limits.is_empty()),
            (
                "optimiser",
                args.optimiser.is_some(),
                sec.optimiser.is_some(),
            ),
            ("samples", args.samples.is_some(), sec.samples.is_some()),
            ("seed", args.seed.is_some(), sec.seed.is_some()),
            (
                "holdout_samples",
                args.holdout_samples.is_some(),
                sec.holdout_samples.is_some(),
            ),
            (
                "holdout_seed",
                args.holdout_seed.is_some(),
                sec.holdout_seed.is_some(),
            ),
            (
                "max_evals",
                args.max_evals.is_some(),
                sec.max_evals.is_some(),
            ),
            ("t_end_s", args.t_end_s.is_some(), sec.t_end_s.is_some()),
        ];
        let from_section: BTreeSet<&'static str> = given
            .iter()
            .filter(|(_, flag, field)| !flag && *field)
            .map(|(key, ..)| *key)
            .collect();

        let controller = args
            .controller
            .clone()
            .or_else(|| sec.controller.clone())
            .ok_or_else(|| {
                TuneError::invalid(
                    "--controller",
                    "(none)",
                    "name the controller to tune (or give `controller` in the scenario's `tuning:` section)",
                )
            })?;
        let params = if args.params.is_empty() {
            sec.params.iter().map(|p| p.0.clone()).collect()
        } else {
            args.params
                .iter()
                .map(|p| p.parse())
                .collect::<Result<Vec<ParamSpec>, _>>()?
        };
        let objective = match (&args.objective, &sec.objective) {
            (Some(o), _) => o.parse()?,
            (None, Some(o)) => o.0,
            (None, None) => defaults::OBJECTIVE.parse()?,
        };
        let limits = if args.limits.is_empty() {
            sec.limits.iter().map(|l| l.0).collect()
        } else {
            args.limits
                .iter()
                .map(|l| l.parse())
                .collect::<Result<Vec<Limit>, _>>()?
        };
        let optimiser = match (&args.optimiser, &sec.optimiser) {
            (Some(o), _) => o.parse()?,
            (None, Some(o)) => o.0,
            (None, None) => Optimiser::NelderMead,
        };
        let spec = TuneSpec {
            controller,
            params,
            objective,
            max_diverged: args.max_diverged.or(sec.max_diverged),
            min_converged_by_t_s: args.min_converged_by_t_s.or(sec.min_converged_by_t_s),
            limits,
            optimiser,
            samples: args.samples.or(sec.samples).unwrap_or(defaults::SAMPLES),
            seed: args.seed.or(sec.seed).unwrap_or(defaults::SEED),
            holdout_samples: args
                .holdout_samples
                .or(sec.holdout_samples)
                .unwrap_or(defaults::HOLDOUT_SAMPLES),
            holdout_seed: args
                .holdout_seed
                .or(sec.holdout_seed)
                .unwrap_or(defaults::HOLDOUT_SEED),
            max_evals: args
                .max_evals
                .or(sec.max_evals)
                .unwrap_or(defaults::MAX_EVALS),
        };
        let t_end_s = args.t_end_s.or(sec.t_end_s);
        let checked = spec.validate(&self.scenario).and_then(|()| match t_end_s {
            Some(t) if !(t.is_finite() && t > 0.0) => {
                Err(TuneError::invalid("--t-end-s", t, "must be finite and > 0"))
            }
            _ => Ok(()),
        });
        match checked {
            Ok(()) => Ok((spec, t_end_s)),
            Err(TuneError::InvalidArgument { arg, value, reason }) => {
                // The field at fault, or the section's field it clashes
                // with (a default `--holdout-seed` against the section's
                // `seed`, the default `--max-evals` against its swarm).
                let own = field_of(arg);
                let Some(key) = std::iter::once(own)
                    .chain(clashes_with(own).iter().copied())
                    .find(|k| from_section.contains(k))
                else {
                    return Err(TuneError::InvalidArgument { arg, value, reason });
                };
                let shown = if key == own {
                    format!("{value}: {reason}")
                } else {
                    format!("{arg} {value} (not in the section) clashes: {reason}")
                };
                // The element of a list the value is (a gain by name, the
                // later copy of one given twice; a limit by its text), else
                // the field.
                let base = FieldPath::root().key("tuning").key(key);
                let index = match key {
                    "params" if key == own && reason.contains("twice") => {
                        spec.params.iter().rposition(|p| p.name == value)
                    }
                    "params" if key == own => spec.params.iter().position(|p| p.name == value),
                    "limits" if key == own => spec.limits.iter().position(|l| l.text() == value),
                    _ => None,
                };
                let field = index.map_or(base.clone(), |i| base.index(i));
                let (line, col) = field
                    .locate(&self.text)
                    .or_else(|| base.locate(&self.text))
                    .unwrap_or((1, 1));
                Err(TuneError::Section {
                    path: self.path.clone(),
                    line,
                    col,
                    field: field.to_string(),
                    message: shown,
                })
            }
            Err(e) => Err(e),
        }
    }
}

/// The fields a check of `field` compares it with.
fn clashes_with(field: &str) -> &'static [&'static str] {
    match field {
        "holdout_seed" => &["seed"],
        "seed" => &["holdout_seed"],
        "max_evals" => &["optimiser", "params"],
        "min_converged_by_t_s" => &["controller"],
        _ => &[],
    }
}

/// The section's field of a command-line flag.
fn field_of(arg: &str) -> &'static str {
    match arg {
        "--controller" => "controller",
        "--param" => "params",
        "--objective" => "objective",
        "--max-diverged" => "max_diverged",
        "--min-converged-by-t-s" => "min_converged_by_t_s",
        "--limit" => "limits",
        "--optimiser" => "optimiser",
        "--samples" => "samples",
        "--seed" => "seed",
        "--holdout-samples" => "holdout_samples",
        "--holdout-seed" => "holdout_seed",
        "--max-evals" => "max_evals",
        "--t-end-s" => "t_end_s",
        _ => "",
    }
}
