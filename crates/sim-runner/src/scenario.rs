//! Scenario files (RON): the airship, the initial state, the reference, the
//! disturbances, the dispersion for Monte Carlo, the integrator and the
//! controllers to compare. Everything is validated before anything runs.

use std::collections::BTreeMap;
use std::path::Path;

use actuators::{ActuatorConfig, ActuatorError};
use airship_model::{Airship, AirshipParams, ParamId, Perturbation, State};
use controllers::{AnyController, ControllerConfig, DobParams, InputLimits};

// The MPC plans in the actuators' channels: one bound for both.
const _: () = assert!(actuators::MAX_CHANNELS == controllers::MAX_INPUTS);
use disturbances::{Dispersion, DisturbanceModel, DisturbanceSet};
use sensors::{SensorConfig, SensorError};
use serde::{Deserialize, Serialize};

use closed_loop::{
    Bounds, Flight, IntegratorConfig, MetricsConfig, PathReference, ReferenceConfig, Sample,
    SimSettings,
};

use crate::error::{
    FieldPath, ScenarioError, from_control, from_disturbance, from_loop, from_model,
};

/// Position and attitude, angles by name.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// North, m.
    pub x_m: f64,
    /// East, m.
    pub y_m: f64,
    /// Down, m.
    pub z_m: f64,
    /// Roll, rad.
    pub roll_rad: f64,
    /// Pitch, rad.
    pub pitch_rad: f64,
    /// Yaw, rad.
    pub yaw_rad: f64,
}

/// Body velocity, components by name.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyVelocity {
    /// Surge, m/s.
    pub u_m_s: f64,
    /// Sway, m/s.
    pub v_m_s: f64,
    /// Heave, m/s.
    pub w_m_s: f64,
    /// Roll rate, rad/s.
    pub p_rad_s: f64,
    /// Pitch rate, rad/s.
    pub q_rad_s: f64,
    /// Yaw rate, rad/s.
    pub r_rad_s: f64,
}

/// The initial state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    /// `eta(0)`.
    pub pose: Pose,
    /// `V(0)`.
    pub velocity: BodyVelocity,
}

impl InitialState {
    /// As a model state.
    pub fn state(&self) -> State {
        let p = &self.pose;
        let v = &self.velocity;
        State {
            eta: [p.x_m, p.y_m, p.z_m, p.roll_rad, p.pitch_rad, p.yaw_rad],
            nu: [v.u_m_s, v.v_m_s, v.w_m_s, v.p_rad_s, v.q_rad_s, v.r_rad_s],
        }
    }
}

/// Which airship the plant is, for a single run (Monte Carlo draws its own).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PlantConfig {
    /// The nominal airship: the controllers' model is exact.
    #[default]
    Nominal,
    /// Nominal parameters times the given factors, e.g. `Factors({m_kg: 1.15})`.
    Factors(#[serde(deserialize_with = "unique_factors")] BTreeMap<ParamId, f64>),
    /// Sample `index` of the scenario's dispersion under master seed `seed`:
    /// the same airship Monte Carlo sample `index` flies.
    Sample {
        /// Master seed.
        seed: u64,
        /// Sample index.
        index: u64,
    },
}

/// A `Factors` map, refusing a parameter given twice (a plain map would
/// keep the last silently).
fn unique_factors<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<BTreeMap<ParamId, f64>, D::Error> {
    struct Unique;
    impl<'de> serde::de::Visitor<'de> for Unique {
        type Value = BTreeMap<ParamId, f64>;

        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a map of parameter names to factors")
        }

        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut m: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            while let Some((k, v)) = m.next_entry::<ParamId, f64>()? {
                if out.insert(k, v).is_some() {
                    return Err(serde::de::Error::custom(format!(
                        "parameter `{}` is given twice",
                        k.name()
                    )));
                }
            }
            Ok(out)
        }
    }
    d.deserialize_map(Unique)
}

/// Whether `label` may name a controller (and its output folder): 1-64
/// of `A-Z a-z 0-9 - _`, so never `.`, `..` or a file beside it.
pub(crate) fn label_ok(label: &str) -> bool {
    !label.is_empty()
        && label.len() <= 64
        && label
            .chars()
            .all(|ch| ch.is_ascii_alphanumeric() || "-_".contains(ch))
}

/// One controller of the comparison.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerEntry {
    /// Short name, used for output folders and CSV rows: letters, digits,
    /// `-` and `_` only.
    pub label: String,
    /// Name for legends and tables (default: the label).
    #[serde(default)]
    pub display: Option<String>,
    /// The law and its gains.
    pub law: ControllerConfig,
    /// The convergence time the paper reports for it, s, for the comparison table.
    #[serde(default)]
    pub paper_convergence_s: Option<f64>,
    /// A disturbance observer the law flies with
    /// (`disturbance_observer: (bandwidth_rad_s: 2.0)`; none by
    /// default): its estimate of the lumped disturbance is taken out of the
    /// law's wrench, once per control period ([`controllers::dob`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance_observer: Option<DobParams>,
}

impl ControllerEntry {
    /// The legend name.
    pub fn display_name(&self) -> &str {
        self.display.as_deref().unwrap_or(&self.label)
    }
}

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, echoed in every output.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The nominal airship (the controllers' model; default Table 1).
    #[serde(default)]
    pub airship: AirshipParams,
    /// The plant of a single run (default nominal).
    #[serde(default)]
    pub plant: PlantConfig,
    /// `eta(0)`, `V(0)`.
    pub initial: InitialState,
    /// The desired trajectory.
    pub reference: ReferenceConfig,
    /// Body wrenches added to the control (default none).
    #[serde(default)]
    pub disturbances: Vec<DisturbanceModel>,
    /// The actuators between the laws and the plant (default `Ideal`,
    /// the paper's unlimited wrench).
    #[serde(default, skip_serializing_if = "ActuatorConfig::is_ideal")]
    pub actuators: ActuatorConfig,
    /// What the laws see of the state (default `Perfect`, the paper's
    /// true state; `Noisy(...)`: sampled, delayed, noisy measurements).
    #[serde(default, skip_serializing_if = "SensorConfig::is_perfect")]
    pub sensors: SensorConfig,
    /// Parameter uncertainty for Monte Carlo (default uniform ±15 % on Table 1).
    #[serde(default)]
    pub dispersion: Dispersion,
    /// Integration settings.
    pub sim: SimConfig,
    /// Metric tolerances.
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// The controllers to compare, each on the same airship.
    pub controllers: Vec<ControllerEntry>,
    /// The `tuning:` section, read by `cargo xtask tune` (the `tuning`
    /// crate, above this one); a run skips it, and it is no part of the
    /// scenario's identity ([`Scenario::hash`]) or of its RON.
    #[serde(default, skip_serializing)]
    pub tuning: Option<serde::de::IgnoredAny>,
}

fn default_log_interval() -> f64 {
    0.05
}

/// Integration settings of a scenario.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// Horizon, s (a whole number of steps).
    pub t_end_s: f64,
    /// Fixed step, s (also the initial step of an adaptive integrator).
    pub dt_s: f64,
    /// The integrator (default RK4 with the control at every stage).
    #[serde(default)]
    pub integrator: IntegratorConfig,
    /// Trace logging interval, s (a whole number of steps; default 0.05).
    #[serde(default = "default_log_interval")]
    pub log_interval_s: f64,
    /// State bounds past which a run counts as diverged.
    #[serde(default)]
    pub bounds: Bounds,
}

/// The smallest accepted step, s. Below a nanosecond a step is a typo (a
/// run of the paper's 400 s would be 4e11 steps), not a choice.
pub const MIN_DT_S: f64 = 1e-9;

/// The largest step count that is counted exactly (`k * dt` with an exact
/// `k as f64`).
const MAX_EXACT_STEPS: f64 = 9_007_199_254_740_992.0; // 2^53

/// Whole multiple of `dt` within rounding, or an error naming `field`.
fn whole_steps(path: FieldPath, value: f64, dt: f64) -> Result<u64, ScenarioError> {
    if !(value.is_finite() && value > 0.0) {
        return Err(ScenarioError::invalid(
            path,
            value,
            "must be finite and > 0",
        ));
    }
    let n = (value / dt).round();
    if n > MAX_EXACT_STEPS {
        return Err(ScenarioError::invalid(
            path,
            value,
            format!(
                "is {:.3e} steps of dt_s = {dt:?} s, more than the 2^53 a run can count",
                value / dt
            ),
        ));
    }
    if n >= 1.0 && (n * dt - value).abs() <= 1e-9 * value {
        Ok(n as u64)
    } else {
        Err(ScenarioError::invalid(
            path,
            value,
            format!("must be a whole multiple of dt_s = {dt:?} s"),
        ))
    }
}

/// What a run may cost, checked before it starts: a horizon of `1e11` s
/// at `dt_s = 1e-3` would otherwise start 1e14 steps and a trace that grows
/// until memory runs out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest number of integration steps of one run (default
    /// [`Limits::DEFAULT_MAX_STEPS`]).
    pub max_steps: u64,
    /// Largest number of trace rows one run logs (default
    /// [`Limits::DEFAULT_MAX_TRACE_ROWS`]); `None` when no trace is kept (a
    /// Monte Carlo batch).
    pub max_trace_rows: Option<u64>,
}

impl Limits {
    /// 1e9 steps: about 7 minutes of one TS-NTSMC run here, 11.6 days of
    /// flight at the paper's `dt_s = 1e-3`.
    pub const DEFAULT_MAX_STEPS: u64 = closed_loop::DEFAULT_MAX_STEPS;
    /// 1e6 rows: about 250 MB in memory and 700 MB of `trace.csv` per
    /// controller (the paper's runs log 8,001).
    pub const DEFAULT_MAX_TRACE_ROWS: u64 = 1_000_000;

    /// No limit (to rebuild a scenario that was already accepted).
    pub const NONE: Limits = Limits {
        max_steps: u64::MAX,
        max_trace_rows: None,
    };

    /// The limits of a run without a trace (Monte Carlo samples).
    pub fn without_trace(self) -> Limits {
        Limits {
            max_trace_rows: None,
            ..self
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_steps: Self::DEFAULT_MAX_STEPS,
            max_trace_rows: Some(Self::DEFAULT_MAX_TRACE_ROWS),
        }
    }
}

/// Largest scenario file read, bytes (4 MiB; the shipped ones are about
/// 3 KB). A larger file, or a device such as `/dev/zero`, is refused
/// after reading at most this much.
pub const MAX_SCENARIO_BYTES: u64 = 4 << 20;

/// Reads at most [`MAX_SCENARIO_BYTES`] of `path` as UTF-8 text.
pub fn read_capped(path: &Path, limit: u64) -> Result<String, ScenarioError> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| ScenarioError::io(path, e))?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| ScenarioError::io(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(ScenarioError::Unreadable {
            path: path.to_path_buf(),
            reason: format!(
                "larger than {} MiB: not a scenario file (the limit is sim_runner::MAX_SCENARIO_BYTES)",
                limit >> 20
            ),
        });
    }
    String::from_utf8(bytes).map_err(|e| ScenarioError::Unreadable {
        path: path.to_path_buf(),
        reason: format!(
            "not UTF-8 text (invalid byte at offset {}): not a scenario file",
            e.utf8_error().valid_up_to()
        ),
    })
}

/// A hint for RON's terse messages where the text at the error shows the
/// usual cause.
fn parse_hint(text: &str, offset: usize, message: &str) -> Option<&'static str> {
    let rest = text.get(offset..)?;
    let before = text.get(..offset)?;
    if message.contains("Expected comma")
        && (rest.starts_with('.') || rest.starts_with('e') || rest.starts_with('E'))
        && before.ends_with(|c: char| c.is_ascii_digit())
    {
        return Some("this field takes a whole number: write `5`, not `5.0`");
    }
    None
}

/// The RON extensions scenario files are read with (`implicit_some`,
/// `unwrap_variant_newtypes`), for crates that read sections of them.
pub const RON_EXTENSIONS: ron::extensions::Extensions =
    ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES
        .union(ron::extensions::Extensions::IMPLICIT_SOME);

impl Scenario {
    /// Reads, parses and validates a scenario file with the default
    /// [`Limits`]. Every error names the file, the line and column, and the
    /// field.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        Self::load_with(path, &Limits::default())
    }

    /// [`Scenario::load`] with explicit limits. At most
    /// [`MAX_SCENARIO_BYTES`] are read.
    pub fn load_with(path: &Path, limits: &Limits) -> Result<Scenario, ScenarioError> {
        let text = read_capped(path, MAX_SCENARIO_BYTES)?;
        Self::from_ron_with(&text, path, limits)
    }

    /// Parses and validates scenario text; `path` is used in messages.
    pub fn from_ron(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        Self::from_ron_with(text, path, &Limits::default())
    }

    /// [`Scenario::from_ron`] with explicit limits.
    pub fn from_ron_with(
        text: &str,
        path: &Path,
        limits: &Limits,
    ) -> Result<Scenario, ScenarioError> {
        let opts = ron::Options::default().with_default_extension(RON_EXTENSIONS);
        let scenario: Scenario = opts.from_str(text).map_err(|e| {
            let (line, col) = (e.span.start.line, e.span.start.col);
            let offset = crate::error::offset_of(text, line, col);
            let raw = e.code.to_string();
            let mut message = crate::error::shorten_words(&raw);
            if let Some(hint) = parse_hint(text, offset, &raw) {
                message = format!("{message} ({hint})");
            }
            let field = FieldPath::at_offset(text, offset);
            ScenarioError::Parse {
                path: path.to_path_buf(),
                line,
                col,
                field: (!field.is_root()).then(|| field.to_string()),
                message,
            }
        })?;
        scenario
            .prepare_with(limits)
            .map_err(|e| e.with_source(path, text))?;
        Ok(scenario)
    }

    /// The identity of the scenario: `fnv1a64:` and the FNV-1a hash of its
    /// canonical RON ([`Scenario::to_ron`]), so comments, layout and the
    /// file's path do not matter but every value does.
    pub fn hash(&self) -> String {
        format!("fnv1a64:{:016x}", crate::fnv1a64(self.to_ron().as_bytes()))
    }

    /// The scenario as RON text (for records).
    pub fn to_ron(&self) -> String {
        let opts = ron::Options::default().with_default_extension(RON_EXTENSIONS);
        opts.to_string_pretty(self, ron::ser::PrettyConfig::default())
            .unwrap_or_default()
    }

    /// Checks everything that can be checked without running, naming the
    /// first bad field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.prepare().map(|_| ())
    }

    /// Validates and builds everything a run needs, with the default
    /// [`Limits`].
    pub fn prepare(&self) -> Result<Prepared, ScenarioError> {
        self.prepare_with(&Limits::default())
    }

    /// [`Scenario::prepare`] with explicit limits.
    pub fn prepare_with(&self, limits: &Limits) -> Result<Prepared, ScenarioError> {
        let root = FieldPath::root();
        if self.name.trim().is_empty() {
            return Err(ScenarioError::invalid(
                root.key("name"),
                format!("{:?}", self.name),
                "must not be empty or blank",
            ));
        }
        let nominal =
            Airship::new(self.airship).map_err(|e| from_model(&root.key("airship"), e))?;
        self.dispersion.validate().map_err(|e| {
            from_disturbance(&root.key("dispersion"), strip_prefix(e, "Dispersion."))
        })?;
        let plant_params = self.plant_params()?;
        let plant = Airship::new(plant_params).map_err(|e| from_model(&root.key("plant"), e))?;
        let x0 = self.initial.state();
        for (i, v) in x0.eta.iter().chain(&x0.nu).enumerate() {
            if !v.is_finite() {
                const FIELDS: [&str; 12] = [
                    "pose.x_m",
                    "pose.y_m",
                    "pose.z_m",
                    "pose.roll_rad",
                    "pose.pitch_rad",
                    "pose.yaw_rad",
                    "velocity.u_m_s",
                    "velocity.v_m_s",
                    "velocity.w_m_s",
                    "velocity.p_rad_s",
                    "velocity.q_rad_s",
                    "velocity.r_rad_s",
                ];
                return Err(ScenarioError::invalid(
                    root.key("initial").key(FIELDS[i]),
                    v,
                    "must be finite",
                ));
            }
        }
        if let Err(e) = airship_model::Kinematics::new(&x0.eta) {
            return Err(ScenarioError::invalid(
                root.key("initial.pose.pitch_rad"),
                x0.eta[4],
                e.to_string(),
            ));
        }
        self.reference
            .validate()
            .map_err(|e| from_loop(&root.key("reference"), e))?;
        let mut set = DisturbanceSet::none();
        for (i, d) in self.disturbances.iter().enumerate() {
            let built = d
                .build()
                .map_err(|e| from_disturbance(&root.key("disturbances").index(i), e))?;
            set.push_built(built);
        }
        let sim = self.sim_settings_with(limits)?;
        // The Dryden winds' knots over the horizon, once (the same bits).
        set.tabulate(sim.t_end_s());
        let actuators = self.actuators.build(sim.dt_s).map_err(|e| match e {
            ActuatorError::Invalid {
                field,
                value,
                reason,
            } => ScenarioError::invalid(root.key("actuators").key(&field), value, reason),
            other => ScenarioError::invalid(root.key("actuators"), "?", other.to_string()),
        })?;
        if actuators.is_some() && !sim.integrator.is_fixed_step() {
            return Err(ScenarioError::invalid(
                root.key("sim").key("integrator"),
                "DormandPrince",
                closed_loop::Refusal::ActuatorsNeedFixedStep.to_string(),
            ));
        }
        let sensors = self.sensors.build(sim.dt_s).map_err(|e| match e {
            SensorError::Invalid {
                field,
                value,
                reason,
            } => ScenarioError::invalid(root.key("sensors").key(&field), value, reason),
            other => ScenarioError::invalid(root.key("sensors"), "?", other.to_string()),
        })?;
        if let Some(m) = &sensors {
            // A law that would see one measurement for the whole run.
            // In whole steps: measurement 1 reaches the law at step
            // (latency + 1) period, which must come before the last.
            let t_end = sim.t_end_s();
            let at = root.key("sensors").key("Noisy");
            let period = m.period_steps();
            if period >= sim.n_steps {
                return Err(ScenarioError::invalid(
                    at.key("rate_hz"),
                    1.0 / m.period_s(),
                    format!("its period is not shorter than the horizon, sim.t_end_s = {t_end} s"),
                ));
            }
            if period.saturating_mul(m.latency_samples() as u64 + 1) >= sim.n_steps {
                return Err(ScenarioError::invalid(
                    at.key("latency_samples"),
                    m.latency_samples(),
                    format!(
                        "the law would see only the first measurement before the horizon, sim.t_end_s = {t_end} s"
                    ),
                ));
            }
        }
        if sensors.is_some() && !matches!(sim.integrator, IntegratorConfig::ZohRk4 { .. }) {
            return Err(ScenarioError::invalid(
                root.key("sim").key("integrator"),
                format!("{:?}", sim.integrator),
                "sensors are sampled: the laws that read them need a hold, ZohRk4(control_dt_s: ...)",
            ));
        }
        let reference = self
            .reference
            .build(sim.t_end_s())
            .map_err(|e| from_loop(&root.key("reference"), e))?;
        self.metrics
            .validate()
            .map_err(|e| from_loop(&root.key("metrics"), e))?;
        if self.controllers.is_empty() {
            return Err(ScenarioError::invalid(
                root.key("controllers"),
                "[]",
                "needs at least one controller",
            ));
        }
        // What a law that plans within the actuators' limits (the MPC)
        // sees: their channels, wrench map and ranges.
        let input_limits = match &actuators {
            None => InputLimits::unlimited(),
            Some(ch) => {
                let ranges: Vec<(f64, f64)> = (0..ch.len()).map(|j| ch.range(j)).collect();
                let lo: Vec<f64> = ranges.iter().map(|r| r.0).collect();
                let hi: Vec<f64> = ranges.iter().map(|r| r.1).collect();
                InputLimits::channels(&ch.wrench_map(), &lo, &hi)
                    .map_err(|e| from_control(&root.key("actuators"), e))?
            }
        };
        let mut controllers = Vec::with_capacity(self.controllers.len());
        for (i, c) in self.controllers.iter().enumerate() {
            let path = root.key("controllers").index(i);
            // No `.`: a label names a folder beside summary.json and the
            // figures, and must never collide with one of them.
            if !label_ok(&c.label) {
                return Err(ScenarioError::invalid(
                    path.key("label"),
                    format!("{:?}", c.label),
                    "must be 1-64 of A-Z a-z 0-9 - _: it names an output folder",
                ));
            }
            if self.controllers[..i].iter().any(|o| o.label == c.label) {
                return Err(ScenarioError::invalid(
                    path.key("label"),
                    format!("{:?}", c.label),
                    "is used twice",
                ));
            }
            if let Some(t) = c.paper_convergence_s
                && !(t.is_finite() && t > 0.0)
            {
                return Err(ScenarioError::invalid(
                    path.key("paper_convergence_s"),
                    t,
                    "must be finite and > 0",
                ));
            }
            if let Some(h) = c.law.horizon_s()
                && h > sim.t_end_s()
            {
                return Err(ScenarioError::invalid(
                    path.key("law").key("horizon"),
                    h,
                    format!(
                        "plans {h} s ahead, beyond the run's t_end_s = {} s",
                        sim.t_end_s()
                    ),
                ));
            }
            let built = c
                .law
                .build_limited(nominal, &input_limits)
                .map_err(|e| from_control(&path.key("law"), e))?;
            let dob = match &c.disturbance_observer {
                Some(d) => Some(
                    d.build(nominal)
                        .map_err(|e| from_control(&path.key("disturbance_observer"), e))?,
                ),
                None => None,
            };
            if controllers::Controller::is_sampled(&built)
                && !matches!(sim.integrator, IntegratorConfig::ZohRk4 { .. })
            {
                return Err(ScenarioError::invalid(
                    path.key("law"),
                    c.law.kind(),
                    "is a sampled law, updated once per control period: set sim.integrator to ZohRk4(control_dt_s: ...), its rate",
                ));
            }
            if let Some(d) = &c.disturbance_observer
                && !matches!(sim.integrator, IntegratorConfig::ZohRk4 { .. })
            {
                return Err(ScenarioError::invalid(
                    path.key("disturbance_observer"),
                    format!("(bandwidth_rad_s: {:?})", d.bandwidth_rad_s),
                    "updates once per control period: set sim.integrator to ZohRk4(control_dt_s: ...), its rate",
                ));
            }
            let built = built.with_observer(dob);
            controllers.push(built);
        }
        Ok(Prepared {
            nominal,
            plant,
            initial: x0,
            reference,
            disturbances: set,
            sim,
            controllers,
            actuators,
            sensors,
        })
    }

    /// The plant's parameters for a single run.
    pub fn plant_params(&self) -> Result<AirshipParams, ScenarioError> {
        let root = FieldPath::root().key("plant");
        match &self.plant {
            PlantConfig::Nominal => Ok(self.airship),
            PlantConfig::Factors(map) => {
                let mut p = Perturbation::identity();
                for (id, f) in map {
                    if !(f.is_finite() && *f > 0.0) {
                        return Err(ScenarioError::invalid(
                            root.key(id.name()),
                            f,
                            "factor must be finite and > 0",
                        ));
                    }
                    p.set(*id, *f);
                }
                self.airship.perturbed(&p).map_err(|e| from_model(&root, e))
            }
            PlantConfig::Sample { seed, index } => self
                .dispersion
                .sample_params(&self.airship, *seed, *index)
                .map_err(|e| match e {
                    // The sample's airship is the plant, not the nominal one.
                    disturbances::DisturbanceError::Model(m) => from_model(&root, m),
                    other => from_disturbance(&root, other),
                }),
        }
    }

    /// The validated integration settings, with the default [`Limits`].
    pub fn sim_settings(&self) -> Result<SimSettings, ScenarioError> {
        self.sim_settings_with(&Limits::default())
    }

    /// The validated integration settings within `limits`.
    pub fn sim_settings_with(&self, limits: &Limits) -> Result<SimSettings, ScenarioError> {
        let path = FieldPath::root().key("sim");
        let s = &self.sim;
        if !(s.dt_s.is_finite() && s.dt_s > 0.0) {
            return Err(ScenarioError::invalid(
                path.key("dt_s"),
                s.dt_s,
                "must be finite and > 0",
            ));
        }
        if s.dt_s < MIN_DT_S {
            return Err(ScenarioError::invalid(
                path.key("dt_s"),
                s.dt_s,
                format!("must be at least {MIN_DT_S:?} s"),
            ));
        }
        let n_steps = whole_steps(path.key("t_end_s"), s.t_end_s, s.dt_s)?;
        if n_steps > limits.max_steps {
            return Err(ScenarioError::invalid(
                path.key("t_end_s"),
                s.t_end_s,
                format!(
                    "is {n_steps} steps of dt_s = {:?} s; a run is limited to {} steps (raise the limit with --max-steps)",
                    s.dt_s, limits.max_steps
                ),
            ));
        }
        let log_every = if s.log_interval_s == 0.0 {
            0
        } else {
            whole_steps(path.key("log_interval_s"), s.log_interval_s, s.dt_s).map_err(
                |e| match e {
                    ScenarioError::Invalid {
                        field,
                        value,
                        reason,
                        path,
                        location,
                    } if s.log_interval_s == default_log_interval() => ScenarioError::Invalid {
                        field,
                        value,
                        reason: format!(
                            "{reason} (0.05 s is the default when log_interval_s is not given)"
                        ),
                        path,
                        location,
                    },
                    other => other,
                },
            )?
        };
        if let Some(max_rows) = limits.max_trace_rows
            && log_every > 0
        {
            // Every `log_every`-th step start, and the final state.
            let rows = n_steps.div_ceil(log_every) + 1;
            if rows > max_rows {
                return Err(ScenarioError::invalid(
                    path.key("log_interval_s"),
                    s.log_interval_s,
                    format!(
                        "logs {rows} trace rows per controller over t_end_s = {:?} s; a trace is limited to {max_rows} rows (a longer interval, 0.0 for no trace, or --max-trace-rows)",
                        s.t_end_s
                    ),
                ));
            }
        }
        s.integrator
            .validate(s.dt_s)
            .map_err(|e| from_loop(&path.key("integrator"), e))?;
        if let IntegratorConfig::DormandPrince { max_dt_s, .. } = s.integrator {
            // Adaptive steps are at most max_dt_s: at least this many.
            let fewest = (s.t_end_s / max_dt_s).ceil();
            if fewest > limits.max_steps as f64 {
                return Err(ScenarioError::invalid(
                    path.key("integrator").key("max_dt_s"),
                    max_dt_s,
                    format!(
                        "needs at least {fewest:e} steps over t_end_s = {:?} s; a run is limited to {} steps (raise the limit with --max-steps)",
                        s.t_end_s, limits.max_steps
                    ),
                ));
            }
        }
        s.bounds
            .validate()
            .map_err(|e| from_loop(&path.key("bounds"), e))?;
        Ok(SimSettings {
            dt_s: s.dt_s,
            n_steps,
            log_every,
            integrator: s.integrator,
            bounds: s.bounds,
            max_steps: limits.max_steps,
            // Checked by `prepare`, after the rest of the scenario.
            metrics: self.metrics,
        })
    }
}

fn strip_prefix(e: disturbances::DisturbanceError, prefix: &str) -> disturbances::DisturbanceError {
    use disturbances::DisturbanceError;
    match e {
        DisturbanceError::InvalidParam {
            field,
            value,
            reason,
        } => DisturbanceError::InvalidParam {
            field: field.strip_prefix(prefix).unwrap_or(&field).to_string(),
            value,
            reason,
        },
        DisturbanceError::DuplicateParam { field, param } => DisturbanceError::DuplicateParam {
            field: field.strip_prefix(prefix).unwrap_or(&field).to_string(),
            param,
        },
        other => other,
    }
}

/// A validated scenario, ready to run.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The controllers' model.
    pub nominal: Airship,
    /// The single-run plant.
    pub plant: Airship,
    /// `x(0)`.
    pub initial: State,
    /// The desired trajectory.
    pub reference: PathReference,
    /// The disturbances.
    pub disturbances: DisturbanceSet,
    /// Integration settings and metric tolerances.
    pub sim: SimSettings,
    /// One built law per scenario controller, in order.
    pub controllers: Vec<AnyController>,
    /// The actuators between the laws and the plant (`None`: ideal).
    pub actuators: Option<actuators::Channels>,
    /// What the laws see (`None`: the true state), with the single run's
    /// seed; a Monte Carlo sample flies `for_sample(k)` of it.
    pub sensors: Option<sensors::SensorModel>,
}

impl Prepared {
    /// What every run of the scenario shares: the initial state, the
    /// reference, the settings and the actuators.
    pub fn flight(&self) -> Flight<'_> {
        Flight {
            initial: self.initial,
            reference: &self.reference,
            sim: self.sim,
            actuators: self.actuators.as_ref(),
        }
    }

    /// The single run's sample: its plant, disturbances and sensors.
    pub fn sample(&self) -> Sample<'_> {
        Sample {
            plant: &self.plant,
            disturbances: &self.disturbances,
            models: &[],
            sensors: self.sensors.as_ref(),
        }
    }
}

/// The NTSMC reaching gain that reproduces the paper's 338.12 s (SPEC 4.1):
/// `cargo xtask kappa --tol-s 0.05` bisects it on `scenarios/paper.ron`
/// (2.7876 gives 338.1 s; 2.75 gives 354.7 s, 2.8125 gives 326.8 s).
pub const PAPER_NTSMC_KAPPA: f64 = 2.7876;

impl Scenario {
    /// The paper's comparison (SPEC 3-6, 8), as `scenarios/paper.ron` writes it:
    /// nominal plant, the lateral disturbance, NTSMC and TS-NTSMC with
    /// `t_s` = 20 s and 30 s, 400 s at `dt` = 1e-3 s.
    pub fn paper() -> Scenario {
        use controllers::{NtsmcParams, TsNtsmcParams};
        let entry = |label: &str, display: &str, law, paper| ControllerEntry {
            label: label.into(),
            display: Some(display.into()),
            law,
            paper_convergence_s: Some(paper),
            disturbance_observer: None,
        };
        Scenario {
            name: "paper".into(),
            description: "NTSMC vs TS-NTSMC (t_s = 20 s, 30 s), nominal plant, lateral disturbance"
                .into(),
            airship: AirshipParams::paper(),
            plant: PlantConfig::Nominal,
            actuators: ActuatorConfig::Ideal,
            sensors: SensorConfig::Perfect,
            initial: InitialState {
                pose: Pose {
                    x_m: 50.0,
                    y_m: -50.0,
                    z_m: 10.0,
                    roll_rad: 0.01,
                    pitch_rad: 0.01,
                    yaw_rad: 0.01,
                },
                velocity: BodyVelocity {
                    u_m_s: 15.0,
                    v_m_s: 2.5,
                    w_m_s: 0.0,
                    p_rad_s: 0.001,
                    q_rad_s: 0.001,
                    r_rad_s: 0.0,
                },
            },
            reference: ReferenceConfig::paper(),
            disturbances: vec![DisturbanceModel::paper_lateral()],
            dispersion: Dispersion::paper(),
            sim: SimConfig {
                t_end_s: 400.0,
                dt_s: 1e-3,
                integrator: IntegratorConfig::Rk4,
                log_interval_s: default_log_interval(),
                bounds: Bounds::default(),
            },
            metrics: MetricsConfig::default(),
            tuning: None,
            controllers: vec![
                entry(
                    "ntsmc",
                    "NTSMC",
                    ControllerConfig::Ntsmc(NtsmcParams::paper(PAPER_NTSMC_KAPPA)),
                    338.12,
                ),
                entry(
                    "ts-ntsmc-20",
                    "TS-NTSMC (t_s = 20 s)",
                    ControllerConfig::TsNtsmc(TsNtsmcParams::paper(20.0)),
                    20.0,
                ),
                entry(
                    "ts-ntsmc-30",
                    "TS-NTSMC (t_s = 30 s)",
                    ControllerConfig::TsNtsmc(TsNtsmcParams::paper(30.0)),
                    30.0,
                ),
            ],
        }
    }
}
