//! One Monte Carlo sample: a perturbed airship flown by every controller.

use airship_model::Airship;
use closed_loop::{Isa, Metrics, Observer, RunSummary, Sample, StepView, fly_samples};
use disturbances::DisturbanceSet;
use serde::{Deserialize, Serialize};
use sim_runner::{Prepared, Scenario};

use crate::{MonteCarloError, exact};

/// Intervals of the coarse time grid on which each run records its
/// position-error norm for the envelope figure (`ENVELOPE_INTERVALS + 1`
/// points from 0 to the horizon).
pub const ENVELOPE_INTERVALS: usize = 200;

/// One controller's run on one sample: the SPEC 7 metrics and the envelope
/// data. One element of [`SampleRecord::runs`]; one row of `samples.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleRun {
    /// The scenario's label of the controller.
    pub label: String,
    /// The law (`Ntsmc`, `TsNtsmc`, ...).
    pub controller: String,
    /// `completed` or `diverged`.
    pub outcome: String,
    /// Time of the divergence, s.
    #[serde(with = "exact::opt")]
    pub diverged_at_s: Option<f64>,
    /// Why it diverged.
    pub why: Option<String>,
    /// SPEC 7 (a diverged run converged nowhere).
    #[serde(with = "exact::metrics")]
    pub metrics: Metrics,
    /// Laws with a specified time (the TS-NTSMC): converged no later than
    /// it.
    pub converged_by_t_s: Option<bool>,
    /// Integration steps taken.
    pub steps: u64,
    /// With non-ideal actuators: the time-averaged allocation residual
    /// `||W (tau_c - tau_a)||`, what the law asked for and did not get
    /// (`None` with the paper's ideal actuators).
    #[serde(default, with = "exact::opt")]
    pub mean_residual: Option<f64>,
    /// With non-ideal actuators: the most any one channel spent at its
    /// limits (upper plus lower), s.
    #[serde(default, with = "exact::opt")]
    pub time_at_limits_s: Option<f64>,
    /// `||e_pos||` (m, as `f32`) at the grid times `j * t_end / 200`,
    /// `j = 0..=200`; shorter when the run diverged. Not in the journal:
    /// the batch accumulates it as it journals the record
    /// (`journal/state.ron`), so a record read back has none. (Every field
    /// is always written: the journal's binary frames have no field names
    /// to skip by.)
    #[serde(default, with = "exact::vec32")]
    pub envelope: Vec<f32>,
}

impl SampleRun {
    /// Whether the run completed and its position error converged.
    pub fn converged(&self) -> bool {
        self.metrics.convergence_time_s.is_some()
    }

    /// Whether the run completed.
    pub fn completed(&self) -> bool {
        self.diverged_at_s.is_none()
    }

    /// The largest peak force, `max(peak_tau[0..3])`, N.
    pub fn peak_force_n(&self) -> f64 {
        self.metrics.peak_force_n()
    }
}

/// Everything sample `k` produced: one record of the journal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleRecord {
    /// The sample index `k`.
    pub sample: u64,
    /// The factor `1 + d` of each dispersion parameter, in the dispersion's order.
    #[serde(with = "exact::vec")]
    pub factors: Vec<f64>,
    /// The plant's true value of each dispersion parameter, same order.
    #[serde(with = "exact::vec")]
    pub values: Vec<f64>,
    /// One run per scenario controller, in scenario order.
    pub runs: Vec<SampleRun>,
}

/// Records `||e_pos||` at the first step at or after each grid time.
struct EnvelopeObserver {
    t_end_s: f64,
    next: usize,
    next_t: f64,
    values: Vec<f32>,
}

impl EnvelopeObserver {
    fn new(t_end_s: f64) -> Self {
        EnvelopeObserver {
            t_end_s,
            next: 0,
            next_t: 0.0,
            values: Vec::with_capacity(ENVELOPE_INTERVALS + 1),
        }
    }

    fn grid_t(&self, j: usize) -> f64 {
        self.t_end_s * j as f64 / ENVELOPE_INTERVALS as f64
    }

    #[inline(always)]
    fn push_until(&mut self, t: f64, value: f64) {
        let slack = 1e-9 * self.t_end_s;
        while self.next <= ENVELOPE_INTERVALS && t >= self.next_t - slack {
            self.values.push(value as f32);
            self.next += 1;
            self.next_t = self.grid_t(self.next);
        }
    }
}

impl Observer for EnvelopeObserver {
    #[inline(always)]
    fn observe(&mut self, step: &StepView<'_>) {
        let t = step.time_s;
        if t >= self.next_t - 1e-9 * self.t_end_s {
            let (x, r) = (step.state, step.reference);
            let e: f64 = (0..3).map(|i| (x.eta[i] - r.eta_d[i]).powi(2)).sum();
            self.push_until(t, e.sqrt());
        }
    }
}

/// One sample's plant and disturbances.
struct SampleSetup {
    k: u64,
    params: airship_model::AirshipParams,
    perturbation: airship_model::Perturbation,
    plant: Airship,
    models: Vec<disturbances::DisturbanceModel>,
    dist: DisturbanceSet,
    /// The scenario's sensors for this sample (its own noise).
    sensors: Option<sensors::SensorModel>,
}

fn setup(
    scenario: &Scenario,
    prepared: &Prepared,
    seed: u64,
    k: u64,
) -> Result<SampleSetup, MonteCarloError> {
    let fail = |what: &'static str| {
        move |e: Box<dyn std::error::Error + Send + Sync>| MonteCarloError::Sample {
            sample: k,
            what,
            source: e,
        }
    };
    let dispersion = &scenario.dispersion;
    let params = dispersion
        .sample_params(&scenario.airship, seed, k)
        .map_err(|e| fail("perturbed parameters")(e.into()))?;
    let perturbation = dispersion.sample_at(seed, k);
    let plant = Airship::new(params).map_err(|e| fail("perturbed airship")(e.into()))?;
    let models: Vec<_> = scenario
        .disturbances
        .iter()
        .map(|d| d.for_sample(k))
        .collect();
    let mut dist =
        DisturbanceSet::from_models(&models).map_err(|e| fail("disturbances")(e.into()))?;
    // This sample's Dryden winds tabulated over the horizon, as the
    // scenario's are (the same bits, a cost per step that does not grow
    // with their sinusoids).
    dist.tabulate(prepared.sim.t_end_s());
    let sensors = prepared.sensors.as_ref().map(|s| s.for_sample(k));
    Ok(SampleSetup {
        k,
        params,
        perturbation,
        plant,
        models,
        dist,
        sensors,
    })
}

/// Runs sample `k` of the batch with master seed `seed`: the plant is
/// `scenario.dispersion.sample_params(&scenario.airship, seed, k)`, the
/// disturbances are `scenario.disturbances` with
/// [`DisturbanceModel::for_sample`](disturbances::DisturbanceModel::for_sample)`(k)`, and every
/// controller of `prepared` (built on the nominal model) flies it from the
/// scenario's initial state. A pure function of `(scenario, seed, k)`.
pub fn run_sample(
    scenario: &Scenario,
    prepared: &Prepared,
    seed: u64,
    k: u64,
) -> Result<SampleRecord, MonteCarloError> {
    let mut records = run_samples(scenario, prepared, seed, &[k], Isa::baseline())?;
    Ok(records.remove(0))
}

/// [`run_sample`] for each of `ks`, in order, with the same results bit for
/// bit: the runner flies them ([`fly_samples`]) in lock-step groups of
/// `isa.lanes()` where it can, one by one where it cannot.
pub fn run_samples(
    scenario: &Scenario,
    prepared: &Prepared,
    seed: u64,
    ks: &[u64],
    isa: Isa,
) -> Result<Vec<SampleRecord>, MonteCarloError> {
    let setups = ks
        .iter()
        .map(|&k| setup(scenario, prepared, seed, k))
        .collect::<Result<Vec<_>, _>>()?;
    let samples: Vec<Sample<'_>> = setups
        .iter()
        .map(|su| Sample {
            plant: &su.plant,
            disturbances: &su.dist,
            models: &su.models,
            sensors: su.sensors.as_ref(),
        })
        .collect();
    let t_end_s = prepared.sim.t_end_s();
    let flight = prepared.flight();
    // runs[c][j]: controller c on sample ks[j].
    let runs: Vec<Vec<SampleRun>> = scenario
        .controllers
        .iter()
        .zip(&prepared.controllers)
        .map(|(entry, law)| {
            fly_samples(&flight, law, &samples, isa, || {
                EnvelopeObserver::new(t_end_s)
            })
            .into_iter()
            .map(|(s, obs)| record(entry, s, obs))
            .collect()
        })
        .collect();
    let dispersion = &scenario.dispersion;
    Ok(setups
        .iter()
        .enumerate()
        .map(|(j, su)| SampleRecord {
            sample: su.k,
            factors: dispersion
                .params
                .iter()
                .map(|&id| su.perturbation.get(id))
                .collect(),
            values: dispersion
                .params
                .iter()
                .map(|&id| su.params.get(id))
                .collect(),
            runs: runs.iter().map(|r| r[j].clone()).collect(),
        })
        .collect())
}

/// A run's record; the envelope ends with the final state, which the
/// runner observes at `t_end` (or earlier, where the run diverged).
fn record(entry: &sim_runner::ControllerEntry, s: RunSummary, obs: EnvelopeObserver) -> SampleRun {
    let convergence_time_s = s.metrics.convergence_time_s;
    SampleRun {
        label: entry.label.clone(),
        controller: entry.law.kind().to_string(),
        outcome: s.outcome.name().to_string(),
        diverged_at_s: s.outcome.diverged_at_s(),
        why: s.outcome.why().map(str::to_string),
        metrics: s.metrics,
        converged_by_t_s: entry
            .law
            .specified_time_s()
            .map(|t_s| convergence_time_s.is_some_and(|t| t <= t_s)),
        steps: s.steps,
        mean_residual: s.actuators.as_ref().map(|a| a.mean_residual),
        time_at_limits_s: s.actuators.as_ref().map(|a| {
            a.channels
                .iter()
                .map(|c| c.time_at_max_s + c.time_at_min_s)
                .fold(0.0, f64::max)
        }),
        envelope: obs.values,
    }
}
