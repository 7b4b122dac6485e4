//! What is tuned, against what, under which constraints (SPEC 9.4), as the
//! command line writes it: `--param kappa=1:10:log`, `--objective
//! p95:convergence_time_s`, `--max-diverged 0.01`,
//! `--min-converged-by-t-s 0.05`.

use std::str::FromStr;

use serde::Serialize;
use sim_runner::Scenario;

use crate::TuneError;

/// One tuned gain and its bounds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamSpec {
    /// Its name: one of the law's gains
    /// ([`ControllerConfig::gain_names`], which each law declares).
    pub name: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Searched on a log scale (gains that span decades); needs `lo > 0`.
    pub log: bool,
}

impl FromStr for ParamSpec {
    type Err = TuneError;

    /// `name=lo:hi` or `name=lo:hi:log`.
    fn from_str(s: &str) -> Result<Self, TuneError> {
        let bad = |why: &str| TuneError::invalid("--param", s, why);
        let (name, range) = s
            .split_once('=')
            .ok_or_else(|| bad("write it name=lo:hi or name=lo:hi:log"))?;
        let parts: Vec<&str> = range.split(':').collect();
        let log = match parts.as_slice() {
            [_, _] => false,
            [_, _, "log"] => true,
            [_, _, "lin"] => false,
            _ => return Err(bad("write it name=lo:hi or name=lo:hi:log")),
        };
        let num = |t: &str| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| bad(&format!("{t:?} is not a number")))
        };
        let (lo, hi) = (num(parts[0])?, num(parts[1])?);
        let p = ParamSpec {
            name: name.trim().to_string(),
            lo,
            hi,
            log,
        };
        p.check().map_err(|why| bad(&why))?;
        Ok(p)
    }
}

impl ParamSpec {
    fn check(&self) -> Result<(), String> {
        if !(self.lo.is_finite() && self.hi.is_finite()) {
            return Err("bounds must be finite".into());
        }
        if self.lo >= self.hi {
            return Err(format!(
                "empty or inverted bounds: {} >= {}",
                self.lo, self.hi
            ));
        }
        if self.log && self.lo <= 0.0 {
            return Err("a log-scale range needs lo > 0".into());
        }
        Ok(())
    }

    /// The value at `u` in `[0, 1]` (linear or logarithmic).
    pub fn at(&self, u: f64) -> f64 {
        if self.log {
            (self.lo.ln() + u * (self.hi.ln() - self.lo.ln())).exp()
        } else {
            self.lo + u * (self.hi - self.lo)
        }
    }

    /// The `u` of `value`, clamped to `[0, 1]`.
    pub fn unit(&self, value: f64) -> f64 {
        let u = if self.log {
            (value.max(f64::MIN_POSITIVE).ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (value - self.lo) / (self.hi - self.lo)
        };
        if u.is_finite() {
            u.clamp(0.0, 1.0)
        } else {
            0.5
        }
    }
}

/// A per-sample metric the objective is a statistic of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// Position convergence time, s (a run that never converges, or
    /// diverges, counts as infinite).
    ConvergenceTimeS,
    /// `∫ ||e_pos|| dt`, m·s.
    Iae,
    /// `∫ ||tau||² dt`, N²·s.
    ControlEnergy,
    /// Peak demanded force `max(peak_tau1..3)`, N.
    PeakForceN,
    /// Peak demanded moment `max(peak_tau4..6)`, N·m.
    PeakTorqueNm,
    /// With actuators: the time-averaged allocation residual
    /// `||W (tau_c - tau_a)||`, what the law asked for and did not get.
    MeanResidual,
    /// With actuators: the most any channel spent at its limits, s.
    TimeAtLimitsS,
}

impl Metric {
    /// Every metric, by its name.
    pub const ALL: [(&'static str, Metric); 7] = [
        ("convergence_time_s", Metric::ConvergenceTimeS),
        ("iae", Metric::Iae),
        ("control_energy", Metric::ControlEnergy),
        ("peak_force_n", Metric::PeakForceN),
        ("peak_torque_nm", Metric::PeakTorqueNm),
        ("mean_residual", Metric::MeanResidual),
        ("time_at_limits_s", Metric::TimeAtLimitsS),
    ];

    /// Whether only runs with actuators (not the paper's ideal ones)
    /// produce it.
    pub fn needs_actuators(self) -> bool {
        matches!(self, Metric::MeanResidual | Metric::TimeAtLimitsS)
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        Metric::ALL
            .iter()
            .find(|(_, m)| *m == self)
            .map_or("?", |(n, _)| n)
    }

    /// The sample's value; a diverged run is infinite (the worst), so that
    /// a statistic never rewards diverging.
    pub fn of(self, r: &montecarlo::SampleRun) -> f64 {
        if !r.completed() {
            return f64::INFINITY;
        }
        match self {
            Metric::ConvergenceTimeS => r.metrics.convergence_time_s.unwrap_or(f64::INFINITY),
            Metric::Iae => r.metrics.iae,
            Metric::ControlEnergy => r.metrics.control_energy,
            Metric::PeakForceN => r.metrics.peak_force_n(),
            Metric::PeakTorqueNm => r.metrics.peak_torque_nm(),
            Metric::MeanResidual => r.mean_residual.unwrap_or(f64::INFINITY),
            Metric::TimeAtLimitsS => r.time_at_limits_s.unwrap_or(f64::INFINITY),
        }
    }
}

/// The statistic of the batch that is minimised.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    /// The mean.
    Mean,
    /// The `p` quantile (`p95` is 0.95), by the same interpolation as the
    /// batch summaries.
    Quantile(f64),
}

/// `statistic:metric`, e.g. `p95:convergence_time_s` or `mean:control_energy`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Objective {
    /// The statistic.
    pub statistic: Statistic,
    /// Of this metric.
    pub metric: Metric,
}

impl FromStr for Objective {
    type Err = TuneError;

    fn from_str(s: &str) -> Result<Self, TuneError> {
        Objective::parse("--objective", s)
    }
}

impl Objective {
    /// `statistic:metric`, errors naming `arg`.
    fn parse(arg: &'static str, s: &str) -> Result<Self, TuneError> {
        let names: Vec<&str> = Metric::ALL.iter().map(|(n, _)| *n).collect();
        let bad = |why: String| TuneError::invalid(arg, s, why);
        let (stat, metric) = s.split_once(':').ok_or_else(|| {
            bad(
                "write it statistic:metric, e.g. p95:convergence_time_s or mean:control_energy"
                    .into(),
            )
        })?;
        let (stat, metric) = (stat.trim(), metric.trim());
        let statistic = match stat {
            "mean" => Statistic::Mean,
            q if q.starts_with('p') => {
                let p: f64 = q[1..]
                    .parse()
                    .map_err(|_| bad(format!("{q:?}: a quantile is p0 to p100")))?;
                if !(0.0..=100.0).contains(&p) {
                    return Err(bad(format!("{q:?}: a quantile is p0 to p100")));
                }
                Statistic::Quantile(p / 100.0)
            }
            other => return Err(bad(format!("{other:?}: the statistic is mean or pNN"))),
        };
        let metric = Metric::ALL
            .iter()
            .find(|(n, _)| *n == metric)
            .map(|(_, m)| *m)
            .ok_or_else(|| {
                bad(format!(
                    "{metric:?}: the metric is one of {}",
                    names.join(", ")
                ))
            })?;
        Ok(Objective { statistic, metric })
    }

    /// The statistic of `values` (which it sorts); infinite when the
    /// statistic reaches an infinite value.
    pub fn of(&self, values: &mut [f64]) -> f64 {
        if values.is_empty() {
            return f64::INFINITY;
        }
        values.sort_by(f64::total_cmp);
        match self.statistic {
            Statistic::Mean => values.iter().sum::<f64>() / values.len() as f64,
            Statistic::Quantile(p) => {
                let pos = p * (values.len() - 1) as f64;
                let (i, f) = (pos.floor() as usize, pos - pos.floor());
                let j = (i + 1).min(values.len() - 1);
                if f == 0.0 || values[i] == values[j] {
                    values[i]
                } else {
                    values[i] + f * (values[j] - values[i])
                }
            }
        }
    }

    /// `p95:convergence_time_s`.
    pub fn text(&self) -> String {
        let stat = match self.statistic {
            Statistic::Mean => "mean".to_string(),
            Statistic::Quantile(p) => format!("p{}", p * 100.0),
        };
        format!("{stat}:{}", self.metric.name())
    }
}

/// A bound on a statistic of the batch, `p99:peak_force_n<=2000`: how a
/// tuning respects actuator limits (the laws' demanded wrench, which
/// actuators clip) or any other budget. Judged on the in-sample statistic.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Limit {
    /// The bounded statistic.
    pub of: Objective,
    /// Its largest allowed value, in the metric's unit.
    pub max: f64,
}

impl FromStr for Limit {
    type Err = TuneError;

    /// `statistic:metric<=max`.
    fn from_str(s: &str) -> Result<Self, TuneError> {
        let (lhs, rhs) = s.split_once("<=").ok_or_else(|| {
            TuneError::invalid(
                "--limit",
                s,
                "write it statistic:metric<=max, e.g. p99:peak_force_n<=2000",
            )
        })?;
        let of = Objective::parse("--limit", lhs)?;
        let max: f64 = rhs.trim().parse().map_err(|_| {
            TuneError::invalid("--limit", s, format!("{:?} is not a number", rhs.trim()))
        })?;
        let l = Limit { of, max };
        l.check()
            .map_err(|why| TuneError::invalid("--limit", s, why))?;
        Ok(l)
    }
}

impl Limit {
    fn check(&self) -> Result<(), String> {
        if !(self.max.is_finite() && self.max > 0.0) {
            return Err(format!(
                "the bound must be finite and > 0, not {}",
                self.max
            ));
        }
        Ok(())
    }

    /// `p99:peak_force_n<=2000`.
    pub fn text(&self) -> String {
        format!("{}<={}", self.of.text(), self.max)
    }

    /// How far `value` breaks the bound, relative to it (0 when it holds,
    /// 1 when the statistic is infinite).
    pub fn breach(&self, value: f64) -> f64 {
        if value.is_finite() {
            ((value - self.max) / self.max).max(0.0)
        } else {
            1.0
        }
    }
}

/// The search over the unit cube, both argmin's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Optimiser {
    /// Nelder-Mead from the scenario's gains: few candidates, a local
    /// search; one candidate at a time, except the first simplex.
    NelderMead,
    /// A particle swarm, the scenario's gains one of its particles: a
    /// global search; a generation's candidates fly together, so
    /// candidates and samples share the cores.
    ParticleSwarm {
        /// Particles per generation.
        particles: usize,
    },
}

impl FromStr for Optimiser {
    type Err = TuneError;

    /// `nelder-mead`, `particle-swarm` (12 particles) or
    /// `particle-swarm:N`.
    fn from_str(s: &str) -> Result<Self, TuneError> {
        let bad = || {
            TuneError::invalid(
                "--optimiser",
                s,
                "nelder-mead, particle-swarm or particle-swarm:N (N particles, >= 2)",
            )
        };
        match s.split_once(':') {
            None if s == "nelder-mead" => Ok(Optimiser::NelderMead),
            None if s == "particle-swarm" => Ok(Optimiser::ParticleSwarm { particles: 12 }),
            Some(("particle-swarm", n)) => match n.trim().parse::<usize>() {
                Ok(particles) if particles >= 2 => Ok(Optimiser::ParticleSwarm { particles }),
                _ => Err(bad()),
            },
            _ => Err(bad()),
        }
    }
}

impl Optimiser {
    /// `nelder-mead`, `particle-swarm:12`.
    pub fn text(&self) -> String {
        match self {
            Optimiser::NelderMead => "nelder-mead".into(),
            Optimiser::ParticleSwarm { particles } => format!("particle-swarm:{particles}"),
        }
    }
}

/// A tuning: which controller, which gains, what to minimise, under what.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TuneSpec {
    /// The controller's label in the scenario.
    pub controller: String,
    /// The tuned gains (at least one, distinct names).
    pub params: Vec<ParamSpec>,
    /// The statistic minimised.
    pub objective: Objective,
    /// `P(diverged) <= eps`, judged on the 95 % Clopper-Pearson upper bound.
    pub max_diverged: Option<f64>,
    /// TS-NTSMC: `P(converged by t_s) >= 1 - eps`, judged on the lower bound.
    pub min_converged_by_t_s: Option<f64>,
    /// Bounds on statistics of the batch (`p99:peak_force_n<=2000`).
    pub limits: Vec<Limit>,
    /// The search.
    pub optimiser: Optimiser,
    /// Airships every candidate flies (common random numbers).
    pub samples: u64,
    /// Their master seed.
    pub seed: u64,
    /// Held-out airships the winner and the scenario's own gains fly.
    pub holdout_samples: u64,
    /// Their seed (never the tuning seed).
    pub holdout_seed: u64,
    /// Most candidates evaluated.
    pub max_evals: usize,
}

impl TuneSpec {
    /// Checks everything against `scenario` before anything runs.
    pub fn validate(&self, scenario: &Scenario) -> Result<(), TuneError> {
        let entry = scenario
            .controllers
            .iter()
            .find(|c| c.label == self.controller)
            .ok_or_else(|| {
                let labels: Vec<&str> = scenario
                    .controllers
                    .iter()
                    .map(|c| c.label.as_str())
                    .collect();
                TuneError::invalid(
                    "--controller",
                    &self.controller,
                    format!("no such controller; the scenario has {}", labels.join(", ")),
                )
            })?;
        if self.params.is_empty() {
            return Err(TuneError::invalid(
                "--param",
                "(none)",
                "tune at least one gain",
            ));
        }
        let names = entry.law.gain_names();
        for (i, p) in self.params.iter().enumerate() {
            if !names.contains(&p.name.as_str()) {
                return Err(TuneError::invalid(
                    "--param",
                    &p.name,
                    format!(
                        "{} has no such gain; it has {}",
                        entry.law.kind(),
                        names.join(", ")
                    ),
                ));
            }
            if self.params[..i].iter().any(|q| q.name == p.name) {
                return Err(TuneError::invalid("--param", &p.name, "given twice"));
            }
            p.check()
                .map_err(|why| TuneError::invalid("--param", &p.name, why))?;
        }
        for (arg, eps) in [
            ("--max-diverged", self.max_diverged),
            ("--min-converged-by-t-s", self.min_converged_by_t_s),
        ] {
            if let Some(e) = eps
                && !(e > 0.0 && e < 1.0)
            {
                return Err(TuneError::invalid(arg, e, "eps must be in (0, 1)"));
            }
        }
        if self.min_converged_by_t_s.is_some() && entry.law.specified_time_s().is_none() {
            return Err(TuneError::invalid(
                "--min-converged-by-t-s",
                &self.controller,
                format!("{} has no specified time t_s", entry.law.kind()),
            ));
        }
        if self.samples == 0 {
            return Err(TuneError::invalid("--samples", 0, "must be >= 1"));
        }
        if self.holdout_samples == 0 {
            return Err(TuneError::invalid("--holdout-samples", 0, "must be >= 1"));
        }
        if self.holdout_seed == self.seed {
            return Err(TuneError::invalid(
                "--holdout-seed",
                self.holdout_seed,
                "must differ from --seed: held-out airships are ones the tuning never saw",
            ));
        }
        for l in &self.limits {
            l.check()
                .map_err(|why| TuneError::invalid("--limit", l.text(), why))?;
        }
        let ideal = scenario.actuators.is_ideal();
        let no_actuators = |m: Metric| {
            format!(
                "{} needs actuators, and the scenario's are ideal (the paper's unlimited wrench)",
                m.name()
            )
        };
        if ideal && self.objective.metric.needs_actuators() {
            return Err(TuneError::invalid(
                "--objective",
                self.objective.text(),
                no_actuators(self.objective.metric),
            ));
        }
        if let Some(l) = self
            .limits
            .iter()
            .find(|l| ideal && l.of.metric.needs_actuators())
        {
            return Err(TuneError::invalid(
                "--limit",
                l.text(),
                no_actuators(l.of.metric),
            ));
        }
        let (first, what) = match self.optimiser {
            Optimiser::NelderMead => (self.params.len() + 1, "the first simplex"),
            Optimiser::ParticleSwarm { particles } => {
                if particles < 2 {
                    return Err(TuneError::invalid(
                        "--optimiser",
                        self.optimiser.text(),
                        "a swarm needs at least 2 particles",
                    ));
                }
                (particles, "the first generation")
            }
        };
        if self.max_evals < first {
            return Err(TuneError::invalid(
                "--max-evals",
                self.max_evals,
                format!("needs at least {first} ({what})"),
            ));
        }
        Ok(())
    }
}
