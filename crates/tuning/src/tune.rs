//! `cargo xtask tune`: the search, its journal, the held-out check and the
//! files it writes.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use controllers::ControllerConfig;
use serde::Serialize;
use sim_runner::Scenario;

use crate::TuneError;
use crate::eval::{Evaluation, candidate_scenario, evaluate, fly_many};
use crate::search::{key, minimise};
use crate::spec::TuneSpec;

/// How to run a tuning.
#[derive(Clone, Debug)]
pub struct TuneConfig {
    /// What to tune.
    pub spec: TuneSpec,
    /// Worker threads (`None`: one per core). Any count gives the same bytes.
    pub jobs: Option<usize>,
    /// Output folder.
    pub out: PathBuf,
    /// Test hook: evaluate at most this many new candidates, then stop as
    /// a kill would (the journal keeps them).
    pub stop_after: Option<usize>,
    /// Print a line per candidate on stderr.
    pub progress: bool,
    /// Fly this horizon instead of the scenario's, s (`tuned.ron` keeps the
    /// scenario's own).
    pub t_end_s: Option<f64>,
}

/// One candidate of the search.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// Order of first evaluation, from 0.
    pub index: usize,
    /// The tuned gains, by name.
    pub params: BTreeMap<String, f64>,
    /// In-sample result.
    pub in_sample: Evaluation,
}

/// `tune.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TuneReport {
    /// The scenario's name.
    pub scenario: String,
    /// The tuning.
    pub spec: TuneSpec,
    /// The objective as written (`p95:convergence_time_s`).
    pub objective: String,
    /// The horizon every candidate flew, s.
    pub t_end_s: f64,
    /// The scenario's own gains (the start).
    pub start: BTreeMap<String, f64>,
    /// Every candidate, in evaluation order.
    pub candidates: Vec<Candidate>,
    /// The index of the best feasible candidate (`None`: none was).
    pub best: Option<usize>,
    /// The scenario's own gains and the winner, in-sample and held out.
    pub before_in_sample: Evaluation,
    /// Held-out result of the scenario's own gains.
    pub before_held_out: Evaluation,
    /// Held-out result of the winner.
    pub winner_held_out: Option<Evaluation>,
    /// Whether the whole search ran (else it was stopped and resumes).
    pub complete: bool,
    /// A sentence for people.
    pub verdict: String,
    /// The objective's metric on each held-out airship: the scenario's own
    /// gains, then the winner's (for the figure; not in `tune.json`).
    #[serde(skip)]
    pub held_out_values: (Vec<f64>, Vec<f64>),
}

/// What [`tune`] did, beyond `tune.json`.
#[derive(Clone, Debug)]
pub struct TuneRun {
    /// `tune.json`'s content.
    pub report: TuneReport,
    /// Candidates flown by this call (the rest came from the journal).
    pub computed: usize,
    /// Files written.
    pub files: Vec<PathBuf>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct JournalLine {
    /// The unit-cube coordinates' bits.
    u: Vec<String>,
    /// The evaluation, every float as its bits.
    samples: u64,
    statistic: String,
    diverged: u64,
    diverged_upper: String,
    converged_by_t_s: Option<u64>,
    converged_by_t_s_lower: Option<String>,
    /// Each limit's statistic.
    #[serde(default)]
    limits: Vec<String>,
    feasible: bool,
    cost: String,
}

/// Mixed into the tuning seed for the swarm's own draws, so that they are
/// not the airships' stream.
const SWARM_SALT: u64 = 0x5357_4152_4d00_0001;

fn hex(x: f64) -> String {
    format!("{:016x}", x.to_bits())
}

fn unhex(s: &str) -> Option<f64> {
    u64::from_str_radix(s, 16).ok().map(f64::from_bits)
}

impl JournalLine {
    fn new(u: &[f64], e: &Evaluation) -> Self {
        JournalLine {
            u: u.iter().map(|x| hex(*x)).collect(),
            samples: e.samples,
            statistic: hex(e.statistic),
            diverged: e.diverged,
            diverged_upper: hex(e.diverged_upper),
            converged_by_t_s: e.converged_by_t_s,
            converged_by_t_s_lower: e.converged_by_t_s_lower.map(hex),
            limits: e.limits.iter().map(|x| hex(*x)).collect(),
            feasible: e.feasible,
            cost: hex(e.cost),
        }
    }

    fn parse(&self) -> Option<(Vec<f64>, Evaluation)> {
        let u = self
            .u
            .iter()
            .map(|s| unhex(s))
            .collect::<Option<Vec<f64>>>()?;
        let lower = match &self.converged_by_t_s_lower {
            Some(s) => Some(unhex(s)?),
            None => None,
        };
        Some((
            u,
            Evaluation {
                samples: self.samples,
                statistic: unhex(&self.statistic)?,
                diverged: self.diverged,
                diverged_upper: unhex(&self.diverged_upper)?,
                converged_by_t_s: self.converged_by_t_s,
                converged_by_t_s_lower: lower,
                limits: self
                    .limits
                    .iter()
                    .map(|s| unhex(s))
                    .collect::<Option<Vec<f64>>>()?,
                feasible: self.feasible,
                cost: unhex(&self.cost)?,
            },
        ))
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> TuneError + '_ {
    move |source| TuneError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), TuneError> {
    sim_runner::output::write_atomic(path, bytes).map_err(TuneError::from)
}

/// The law with the gains at `u`.
fn law_at(base: &ControllerConfig, spec: &TuneSpec, u: &[f64]) -> ControllerConfig {
    let mut law = *base;
    for (p, x) in spec.params.iter().zip(u) {
        law.set_gain(&p.name, p.at(*x));
    }
    law
}

fn params_at(spec: &TuneSpec, u: &[f64]) -> BTreeMap<String, f64> {
    spec.params
        .iter()
        .zip(u)
        .map(|(p, x)| (p.name.clone(), p.at(*x)))
        .collect()
}

/// Tunes `cfg.spec` on `scenario` into `cfg.out`: checks everything first;
/// flies the scenario's own gains, then the search's candidates, each on
/// the same airships (common random numbers), journalling each as it
/// finishes (`candidates.jsonl`); then the winner and the start on the
/// held-out airships. Writes `tune.json`, `tuned.ron` (the scenario with
/// the winner's gains and a comment saying what was tuned, on what, and
/// what it achieved) and the figures. A rerun resumes: candidates in the
/// journal are not flown again, and the files are the same bytes.
pub fn tune(original: &Scenario, cfg: &TuneConfig) -> Result<TuneRun, TuneError> {
    let spec = &cfg.spec;
    spec.validate(original)?;
    if let Some(0) = cfg.jobs {
        return Err(TuneError::invalid("--jobs", 0, "must be >= 1"));
    }
    // What the candidates fly: the horizon asked for, and no trace.
    let mut flown = original.clone();
    if let Some(t) = cfg.t_end_s {
        if !(t.is_finite() && t > 0.0) {
            return Err(TuneError::invalid("--t-end-s", t, "must be finite and > 0"));
        }
        flown.sim.t_end_s = t;
    }
    flown.sim.log_interval_s = 0.0;
    let scenario = &flown;
    scenario.validate()?;
    let base = scenario
        .controllers
        .iter()
        .find(|c| c.label == spec.controller)
        .expect("validated")
        .law;
    let jobs = cfg
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| TuneError::invalid("--jobs", jobs, e.to_string()))?;
    let out = &cfg.out;
    std::fs::create_dir_all(out).map_err(io(out))?;
    // The identity of this tuning: the scenario and the spec.
    let identity = format!(
        "{} {}",
        scenario.hash(),
        serde_json::to_string(spec).expect("plain data")
    );
    let id_path = out.join("tune-identity.txt");
    match std::fs::read_to_string(&id_path) {
        Ok(found) if found != identity => {
            return Err(TuneError::OtherTuning {
                path: out.clone(),
                found,
                want: identity,
            });
        }
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            write_atomic(&id_path, identity.as_bytes())?;
        }
        Err(e) => return Err(io(&id_path)(e)),
    }
    // The journal: what earlier runs of this tuning evaluated.
    let journal_path = out.join("candidates.jsonl");
    let mut seen: BTreeMap<Vec<u64>, f64> = BTreeMap::new();
    let mut evals: BTreeMap<Vec<u64>, Evaluation> = BTreeMap::new();
    if let Ok(text) = std::fs::read_to_string(&journal_path) {
        let lines: Vec<&str> = text.lines().collect();
        let mut torn = false;
        for (i, line) in lines.iter().enumerate() {
            let Ok(j) = serde_json::from_str::<JournalLine>(line) else {
                // A torn last line (a kill mid-write) is dropped, and cut
                // from the file before anything is appended after it.
                if i + 1 == lines.len() {
                    torn = true;
                    break;
                }
                return Err(TuneError::Journal {
                    path: journal_path.clone(),
                    line: i + 1,
                    message: "not a candidate record".into(),
                });
            };
            let (u, e) = j.parse().ok_or_else(|| TuneError::Journal {
                path: journal_path.clone(),
                line: i + 1,
                message: "a value is not a float's bits".into(),
            })?;
            seen.insert(key(&u), e.cost);
            evals.insert(key(&u), e);
        }
        if torn || (!text.is_empty() && !text.ends_with('\n')) {
            let kept: String = lines[..lines.len() - usize::from(torn)]
                .iter()
                .map(|l| format!("{l}\n"))
                .collect();
            write_atomic(&journal_path, kept.as_bytes())?;
        }
    }
    let mut journal = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&journal_path)
        .map_err(io(&journal_path))?;
    let start: Vec<f64> = spec
        .params
        .iter()
        .map(|p| p.unit(base.gain(&p.name).unwrap_or(p.at(0.5))))
        .collect();
    // The candidates `laws`, flown together on airships `0..n` of `seed`:
    // each one's evaluation and objective values.
    let fly_laws = |laws: &[ControllerConfig], seed: u64, n: u64| {
        let scenarios: Vec<Scenario> = laws
            .iter()
            .map(|law| candidate_scenario(scenario, &spec.controller, *law))
            .collect();
        let runs = fly_many(&scenarios, seed, n, &pool)?;
        Ok::<_, TuneError>(
            runs.iter()
                .map(|r| {
                    let values: Vec<f64> = r.iter().map(|x| spec.objective.metric.of(x)).collect();
                    (evaluate(spec, &spec.objective, r), values)
                })
                .collect::<Vec<_>>(),
        )
    };
    let before_in_sample = fly_laws(&[base], spec.seed, spec.samples)?.remove(0).0;
    let reused = evals.len();
    let mut computed = 0usize;
    let mut stopped = false;
    let mut failure: Option<TuneError> = None;
    let log = minimise(
        spec.optimiser,
        &start,
        spec.max_evals,
        spec.seed ^ SWARM_SALT,
        &seen,
        |us| {
            if failure.is_some() {
                return None;
            }
            // The test hook's kill: the candidates it allows are flown
            // and journalled, the rest are lost as a kill would lose them.
            let allowed = cfg.stop_after.map(|n| n.saturating_sub(computed));
            if allowed == Some(0) {
                stopped = true;
                return None;
            }
            let laws: Vec<ControllerConfig> = us.iter().map(|u| law_at(&base, spec, u)).collect();
            let flown = match fly_laws(&laws, spec.seed, spec.samples) {
                Ok(f) => f,
                Err(err) => {
                    failure = Some(err);
                    return None;
                }
            };
            let mut costs = Vec::with_capacity(us.len());
            for (u, (e, _)) in us.iter().zip(flown) {
                if allowed.is_some_and(|a| costs.len() >= a) {
                    stopped = true;
                    return None;
                }
                let line = serde_json::to_string(&JournalLine::new(u, &e)).expect("plain data");
                if let Err(err) = writeln!(journal, "{line}").and_then(|_| journal.sync_data()) {
                    failure = Some(io(&journal_path)(err));
                    return None;
                }
                computed += 1;
                if cfg.progress {
                    eprintln!(
                        "tune: candidate {} {:?}: cost {:.6e}{}",
                        reused + computed,
                        params_at(spec, u),
                        e.cost,
                        if e.feasible {
                            ""
                        } else {
                            " (breaks a constraint)"
                        }
                    );
                }
                costs.push(e.cost);
                evals.insert(key(u), e);
            }
            Some(costs)
        },
    );
    if let Some(e) = failure {
        return Err(e);
    }
    let complete = !stopped;
    let candidates: Vec<Candidate> = log
        .iter()
        .enumerate()
        .map(|(index, (u, _))| Candidate {
            index,
            params: params_at(spec, u),
            in_sample: evals[&key(u)].clone(),
        })
        .collect();
    let best = candidates
        .iter()
        .filter(|c| c.in_sample.feasible)
        .min_by(|a, b| a.in_sample.cost.total_cmp(&b.in_sample.cost))
        .map(|c| c.index);
    // The scenario's own gains and the winner on the held-out airships,
    // flown together.
    let mut held_laws = vec![base];
    if let Some(i) = best {
        held_laws.push(law_at(&base, spec, &log[i].0));
    }
    let mut held = fly_laws(&held_laws, spec.holdout_seed, spec.holdout_samples)?.into_iter();
    let (before_held_out, before_values) = held.next().expect("the start was flown");
    let (winner_held_out, winner_values) = match held.next() {
        Some((e, v)) => (Some(e), v),
        None => (None, Vec::new()),
    };
    let start_params = params_at(spec, &start);
    let verdict = verdict(
        spec,
        &candidates,
        best,
        &before_in_sample,
        &before_held_out,
        winner_held_out.as_ref(),
    );
    let report = TuneReport {
        scenario: scenario.name.clone(),
        spec: spec.clone(),
        objective: spec.objective.text(),
        t_end_s: scenario.sim.t_end_s,
        start: start_params,
        candidates,
        best,
        before_in_sample,
        before_held_out,
        winner_held_out,
        complete,
        verdict,
        held_out_values: (before_values, winner_values),
    };
    let mut files = Vec::new();
    if complete {
        let path = out.join("tune.json");
        write_atomic(
            &path,
            &serde_json::to_vec_pretty(&report).expect("plain data"),
        )?;
        files.push(path);
        if let Some(i) = report.best {
            let path = out.join("tuned.ron");
            let mut tuned = original.clone();
            if let Some(c) = tuned
                .controllers
                .iter_mut()
                .find(|c| c.label == spec.controller)
            {
                c.law = law_at(&base, spec, &log[i].0);
            }
            let text = format!("{}{}", tuned_comment(&report, i), tuned.to_ron());
            write_atomic(&path, text.as_bytes())?;
            files.push(path);
        }
        files.extend(crate::figures::write(out, &report)?);
    }
    Ok(TuneRun {
        report,
        computed,
        files,
    })
}

fn bounds_text(spec: &TuneSpec, e: &Evaluation) -> String {
    let mut s = format!(
        "{}/{} diverged (95 % upper bound {:.3})",
        e.diverged, e.samples, e.diverged_upper
    );
    for (l, v) in spec.limits.iter().zip(&e.limits) {
        s.push_str(&format!(", {} = {v:.6} (limit {})", l.of.text(), l.max));
    }
    if let (Some(k), Some(lo)) = (e.converged_by_t_s, e.converged_by_t_s_lower) {
        s.push_str(&format!(
            ", {k}/{} converged by t_s (95 % lower bound {lo:.3})",
            e.samples
        ));
    }
    s
}

fn verdict(
    spec: &TuneSpec,
    candidates: &[Candidate],
    best: Option<usize>,
    before_in: &Evaluation,
    before_out: &Evaluation,
    winner_out: Option<&Evaluation>,
) -> String {
    let obj = spec.objective.text();
    match (best, winner_out) {
        (Some(i), Some(w)) => {
            let c = &candidates[i];
            format!(
                "best of {} candidates: {:?}: {obj} = {:.6} in-sample ({}) and {:.6} on {} held-out airships ({}); the scenario's own gains: {:.6} in-sample, {:.6} held out ({})",
                candidates.len(),
                c.params,
                c.in_sample.statistic,
                bounds_text(spec, &c.in_sample),
                w.statistic,
                w.samples,
                bounds_text(spec, w),
                before_in.statistic,
                before_out.statistic,
                bounds_text(spec, before_out)
            )
        }
        _ => {
            // What the sample count allows at best: none diverging, all
            // converging by t_s.
            let n = spec.samples;
            let (_, floor_up) = montecarlo::clopper_pearson(0, n, 0.95);
            let (floor_lo, _) = montecarlo::clopper_pearson(n, n, 0.95);
            let mut why = String::new();
            if spec.max_diverged.is_some_and(|e| floor_up > e) {
                why.push_str(&format!(
                    "; {n} airships cannot show P(diverged) <= {} (the upper bound is {floor_up:.3} even with none diverging): fly more",
                    spec.max_diverged.unwrap_or(0.0)
                ));
            }
            if spec
                .min_converged_by_t_s
                .is_some_and(|e| floor_lo < 1.0 - e)
            {
                why.push_str(&format!(
                    "; {n} airships cannot show P(converged by t_s) >= {} (the lower bound is {floor_lo:.3} even with all converging): fly more",
                    1.0 - spec.min_converged_by_t_s.unwrap_or(0.0)
                ));
            }
            format!(
                "none of {} candidates meets the constraints in-sample; the scenario's own gains: {}{why}",
                candidates.len(),
                bounds_text(spec, before_in)
            )
        }
    }
}

fn tuned_comment(r: &TuneReport, i: usize) -> String {
    let c = &r.candidates[i];
    let s = &r.spec;
    let w = r
        .winner_held_out
        .as_ref()
        .expect("a winner has a held-out result");
    let mut t = String::new();
    t.push_str(&format!(
        "// Tuned by cargo xtask tune: {} of controller {:?}, minimising {}\n",
        s.params
            .iter()
            .map(|p| p.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        s.controller,
        r.objective
    ));
    t.push_str(&format!(
        "// over {} airships (seed {}) of the scenario's dispersion, {} s each, {} candidates ({}).\n",
        s.samples,
        s.seed,
        r.t_end_s,
        r.candidates.len(),
        s.optimiser.text()
    ));
    t.push_str(&format!("// Gains: {:?}.\n", c.params));
    t.push_str(&format!(
        "// In-sample: {} = {:.6}; {}.\n",
        r.objective,
        c.in_sample.statistic,
        bounds_text(s, &c.in_sample)
    ));
    t.push_str(&format!(
        "// Held out ({} airships, seed {}): {} = {:.6}; {}.\n",
        s.holdout_samples,
        s.holdout_seed,
        r.objective,
        w.statistic,
        bounds_text(s, w)
    ));
    t.push_str(&format!(
        "// The scenario's own gains, held out: {} = {:.6}; {}.\n",
        r.objective,
        r.before_held_out.statistic,
        bounds_text(s, &r.before_held_out)
    ));
    t
}
