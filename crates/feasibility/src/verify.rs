//! Feasibility of `t_s`, verified by simulation (SPEC 9.3): for each `t_s`
//! of a grid, a batch over the dispersion flies the TS-NTSMC with that
//! `t_s` and the scenario's actuators, and `P(converged by t_s)` gets a
//! Clopper-Pearson 95 % interval; the verified minimal `t_s` is the
//! smallest whose lower bound reaches `1 - eps`.
//!
//! Each `t_s` is an ordinary batch ([`montecarlo::run_batch`]) of a scenario that keeps
//! only that controller with its `t_s` replaced, in `DIR/t_s-<value>/`, all
//! under the same seed: every `t_s` flies the same airships (common random
//! numbers), a rerun resumes every batch from its journal, and the derived
//! scenario is written beside it (`DIR/t_s-<value>.ron`) so that a cluster
//! can shard it with `cargo xtask montecarlo` like any other.

use controllers::ControllerConfig;
use montecarlo::{BatchConfig, clopper_pearson, run_batch};
use serde::Serialize;
use sim_runner::Scenario;

use crate::FeasibilityError;
use crate::a_priori::Feasibility;

/// The confidence of the intervals.
pub const CONFIDENCE: f64 = 0.95;

/// What to verify.
#[derive(Clone, Debug, PartialEq)]
pub struct VerifyOptions {
    /// The TS-NTSMC's label (`None`: the scenario's first TS-NTSMC).
    pub controller: Option<String>,
    /// The specified times to fly, s (each `> 0`).
    pub t_s: Vec<f64>,
    /// The tolerated share of airships that miss `t_s`, in `(0, 1)`.
    pub eps: f64,
}

/// One `t_s`, flown over the dispersion.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VerifiedCase {
    /// The specified time, s.
    pub t_s: f64,
    /// Airships flown.
    pub samples: usize,
    /// Of them, runs converged no later than `t_s`.
    pub converged_by_t_s: usize,
    /// Of them, runs that diverged.
    pub diverged: usize,
    /// `converged_by_t_s / samples`.
    pub p_hat: f64,
    /// Clopper-Pearson 95 % interval of `P(converged by t_s)`.
    pub lower: f64,
    /// Upper end.
    pub upper: f64,
    /// `lower >= 1 - eps`.
    pub verified: bool,
    /// The a-priori answer for this `t_s` over the dispersion box, when it
    /// was computed on the same grid value.
    pub a_priori_worst: Option<bool>,
    /// The batch's folder, relative to the verification's.
    pub batch: String,
}

/// `verify.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    /// The scenario's name.
    pub scenario: String,
    /// The TS-NTSMC verified (its label).
    pub controller: String,
    /// The batches' master seed.
    pub seed: u64,
    /// Airships per `t_s`.
    pub samples: u64,
    /// The tolerated miss rate.
    pub eps: f64,
    /// The intervals' confidence.
    pub confidence: f64,
    /// One entry per `t_s`, ascending.
    pub cases: Vec<VerifiedCase>,
    /// The smallest verified `t_s` of the grid.
    pub verified_minimal_t_s: Option<f64>,
    /// The a-priori smallest `t_s` for every airship of the box, if given.
    pub a_priori_minimal_t_s: Option<f64>,
    /// A sentence for people.
    pub verdict: String,
}

fn bad(arg: &'static str, value: impl std::fmt::Display, reason: &str) -> FeasibilityError {
    FeasibilityError::invalid(arg, value, reason)
}

/// The folder name of a `t_s` (`t_s-13`, `t_s-12.5`).
pub fn case_dir_name(t_s: f64) -> String {
    format!("t_s-{t_s}")
}

/// `scenario` with only the TS-NTSMC `label` (or the first), flying `t_s`.
pub fn scenario_for(
    scenario: &Scenario,
    label: Option<&str>,
    t_s: f64,
) -> Result<Scenario, FeasibilityError> {
    let entry = scenario
        .controllers
        .iter()
        .find(|c| {
            matches!(c.law, ControllerConfig::TsNtsmc(_)) && label.is_none_or(|l| l == c.label)
        })
        .ok_or_else(|| {
            bad(
                "--controller",
                label.unwrap_or("(none given)"),
                "names no TS-NTSMC of the scenario",
            )
        })?;
    let mut entry = entry.clone();
    if let ControllerConfig::TsNtsmc(p) = &mut entry.law {
        p.t_s = t_s;
    }
    entry.display = Some(format!("{} with t_s = {t_s} s", entry.display_name()));
    entry.paper_convergence_s = None;
    let mut s = scenario.clone();
    s.controllers = vec![entry];
    Ok(s)
}

/// Flies (or resumes) one batch per `t_s` of `opts` into
/// `cfg.out/t_s-<value>/` (each beside the scenario it flies,
/// `t_s-<value>.ron`), and returns the verification, with `a_priori`'s
/// answers beside the measured ones; [`write_verification`](crate::write_verification)
/// writes it. Everything is checked before anything runs.
pub fn verify(
    scenario: &Scenario,
    opts: &VerifyOptions,
    cfg: &BatchConfig,
    a_priori: Option<&Feasibility>,
) -> Result<Verification, FeasibilityError> {
    cfg.validate()?;
    if cfg.shard.is_some() {
        return Err(bad(
            "--shard",
            "given",
            "verification flies whole batches; shard the scenarios it writes (DIR/t_s-<value>.ron) with cargo xtask montecarlo instead",
        ));
    }
    if !(opts.eps > 0.0 && opts.eps < 1.0) {
        return Err(bad("--eps", opts.eps, "must be in (0, 1)"));
    }
    if opts.t_s.is_empty() {
        return Err(bad("--t-s", "[]", "give at least one t_s"));
    }
    let mut grid = opts.t_s.clone();
    for &t in &grid {
        if !(t.is_finite() && t > 0.0) {
            return Err(bad("--t-s", t, "each t_s must be finite and > 0"));
        }
    }
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    // Every derived scenario is checked before the first batch runs.
    let derived: Vec<Scenario> = grid
        .iter()
        .map(|&t| {
            let s = scenario_for(scenario, opts.controller.as_deref(), t)?;
            // As the batch will check it: no trace, `cfg.max_steps`.
            s.prepare_with(&cfg.limits())
                .map_err(FeasibilityError::from)?;
            Ok(s)
        })
        .collect::<Result<_, FeasibilityError>>()?;
    let label = derived[0].controllers[0].label.clone();
    let out = &cfg.out;
    std::fs::create_dir_all(out).map_err(|e| FeasibilityError::output(out, e))?;
    let mut cases = Vec::with_capacity(grid.len());
    for (t_s, s) in grid.iter().zip(&derived) {
        let name = case_dir_name(*t_s);
        let ron_path = out.join(format!("{name}.ron"));
        sim_runner::output::write_atomic(&ron_path, s.to_ron().as_bytes())?;
        let mut c = cfg.clone();
        c.out = out.join(&name);
        let report = run_batch(s, &ron_path.display().to_string(), &c)?;
        let Some(summary) = report.summary else {
            return Err(bad(
                "--stop-after",
                format!("{:?}", cfg.stop_after),
                "stopped before the batch of this t_s was complete; rerun to resume it",
            ));
        };
        let ctl = &summary.controllers[0];
        let n = summary.samples_in_file;
        let k = ctl.converged_by_t_s.unwrap_or(0);
        let diverged = ctl
            .outcomes
            .0
            .iter()
            .find(|(k, _)| k == "diverged")
            .map_or(0, |(_, v)| *v);
        let (lower, upper) = clopper_pearson(k as u64, n as u64, CONFIDENCE);
        let a_priori_worst = a_priori.and_then(|f| {
            f.cases
                .iter()
                .find(|c| c.t_s == *t_s)
                .map(|c| c.feasible_worst)
        });
        cases.push(VerifiedCase {
            t_s: *t_s,
            samples: n,
            converged_by_t_s: k,
            diverged,
            p_hat: if n > 0 { k as f64 / n as f64 } else { 0.0 },
            lower,
            upper,
            verified: lower >= 1.0 - opts.eps,
            a_priori_worst,
            batch: name,
        });
    }
    let verified_minimal_t_s = cases.iter().find(|c| c.verified).map(|c| c.t_s);
    let a_priori_minimal_t_s = a_priori.and_then(|f| f.smallest_feasible_worst_s);
    let verdict = verdict(&cases, opts.eps, cfg.samples, a_priori_minimal_t_s);
    let v = Verification {
        scenario: scenario.name.clone(),
        controller: label,
        seed: cfg.seed,
        samples: cfg.samples,
        eps: opts.eps,
        confidence: CONFIDENCE,
        cases,
        verified_minimal_t_s,
        a_priori_minimal_t_s,
        verdict,
    };
    Ok(v)
}

fn verdict(cases: &[VerifiedCase], eps: f64, samples: u64, a_priori: Option<f64>) -> String {
    // `samples` is the batch size every case flew.
    let need = 1.0 - eps;
    let verified: Vec<String> = cases
        .iter()
        .filter(|c| c.verified)
        .map(|c| format!("{}", c.t_s))
        .collect();
    let a = a_priori.map_or_else(
        || "no t_s of the a-priori grid was feasible for every airship of the box".to_string(),
        |t| format!("a priori: t_s >= {t} s for every airship of the box"),
    );
    if verified.is_empty() {
        // The first of the best lower bounds (the smallest such t_s).
        let best = cases
            .iter()
            .fold(None::<&VerifiedCase>, |b, c| match b {
                Some(b) if b.lower >= c.lower => Some(b),
                _ => Some(c),
            })
            .expect("at least one t_s");
        let floor = clopper_pearson(samples, samples, CONFIDENCE).0;
        let more = if floor < need {
            // (alpha/2)^(1/n) >= 1 - eps: the fewest samples that can verify.
            let n_min = ((1.0 - CONFIDENCE) / 2.0).ln() / need.ln();
            format!(
                "; {samples} samples cannot verify 1 - eps = {need} even if none miss (the bound is at most {floor:.3}): fly at least {}",
                n_min.ceil()
            )
        } else {
            String::new()
        };
        return format!(
            "no t_s of the grid is verified: at best t_s = {} s converges by t_s on {}/{} airships (95 % lower bound {:.3} < {need}){more}; {a}",
            best.t_s, best.converged_by_t_s, best.samples, best.lower
        );
    }
    let first = cases.iter().find(|c| c.verified).expect("one is");
    let all_after = cases
        .iter()
        .filter(|c| c.t_s >= first.t_s)
        .all(|c| c.verified);
    let with_n = format!(
        "{}/{} airships converge by t_s = {} s (95 % lower bound {:.3} >= {need})",
        first.converged_by_t_s, first.samples, first.t_s, first.lower
    );
    if all_after {
        format!("verified: t_s >= {} s ({with_n}); {a}", first.t_s)
    } else {
        format!(
            "verified at t_s = {} s only ({with_n}); {a}",
            verified.join(", ")
        )
    }
}
