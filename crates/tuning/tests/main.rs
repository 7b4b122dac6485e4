//! The tuning's tests: the parser and the validation (bad input refused
//! before anything runs), the search on a problem with a known optimum, and
//! a small tuning: the same bytes whatever `--jobs`, and after a kill and a
//! resume, with no candidate flown twice.

mod new_law;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sim_runner::Scenario;
use tuning::search::{key, minimise};
use tuning::{
    Limit, Objective, Optimiser, ParamSpec, Statistic, TuneArgs, TuneConfig, TuneError, TuneSpec,
    TuningFile, tune,
};

/// `f` as the search's batch cost, counting points and batches.
fn batchwise<'a>(
    f: impl Fn(&[f64]) -> f64 + 'a,
    points: &'a mut usize,
    batches: &'a mut Vec<usize>,
    stop_after: Option<usize>,
) -> impl FnMut(&[Vec<f64>]) -> Option<Vec<f64>> + 'a {
    move |us| {
        if stop_after.is_some_and(|n| *points + us.len() > n) {
            return None;
        }
        *points += us.len();
        batches.push(us.len());
        Some(us.iter().map(|u| f(u)).collect())
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tuning-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn arg_of(e: TuneError) -> &'static str {
    match e {
        TuneError::InvalidArgument { arg, .. } => arg,
        other => panic!("not an argument error: {other}"),
    }
}

#[test]
fn params_and_objectives_parse_or_say_why() {
    let p: ParamSpec = "kappa=1:10:log".parse().unwrap();
    assert_eq!(
        (p.name.as_str(), p.lo, p.hi, p.log),
        ("kappa", 1.0, 10.0, true)
    );
    assert!((p.at(0.5) - 10f64.sqrt()).abs() < 1e-12 && (p.unit(p.at(0.3)) - 0.3).abs() < 1e-12);
    let q: ParamSpec = "gamma=0.1:2".parse().unwrap();
    assert!(!q.log && (q.at(0.5) - 1.05).abs() < 1e-12);
    for bad in [
        "kappa",
        "kappa=1",
        "kappa=3:1",
        "kappa=2:2",
        "kappa=0:1:log",
        "kappa=-1:1:log",
        "kappa=a:1",
        "kappa=1:NaN",
        "kappa=1:2:cubic",
    ] {
        let e = bad.parse::<ParamSpec>().unwrap_err();
        assert_eq!(arg_of(e), "--param", "{bad}");
    }
    let o: Objective = "p95:convergence_time_s".parse().unwrap();
    assert_eq!(o.statistic, Statistic::Quantile(0.95));
    assert_eq!(o.text(), "p95:convergence_time_s");
    assert_eq!(
        "mean:control_energy"
            .parse::<Objective>()
            .unwrap()
            .statistic,
        Statistic::Mean
    );
    for bad in ["p95", "p101:iae", "max:iae", "mean:chattering", "pxx:iae"] {
        assert_eq!(
            arg_of(bad.parse::<Objective>().unwrap_err()),
            "--objective",
            "{bad}"
        );
    }
    // Quantiles interpolate as the batch summaries do; an infinite value
    // (a diverged run) stays the worst.
    let mut v = vec![4.0, 1.0, 3.0, 2.0];
    assert_eq!("p50:iae".parse::<Objective>().unwrap().of(&mut v), 2.5);
    let mut v = vec![1.0, f64::INFINITY, 2.0];
    assert_eq!(
        "p100:iae".parse::<Objective>().unwrap().of(&mut v),
        f64::INFINITY
    );
    assert_eq!("p50:iae".parse::<Objective>().unwrap().of(&mut v), 2.0);
    // Limits and optimisers.
    let l: Limit = "p99:peak_force_n <= 2000".parse().unwrap();
    assert_eq!(
        (l.of.text(), l.max),
        ("p99:peak_force_n".to_string(), 2000.0)
    );
    assert_eq!(l.text(), "p99:peak_force_n<=2000");
    assert_eq!(
        (l.breach(1000.0), l.breach(3000.0), l.breach(f64::INFINITY)),
        (0.0, 0.5, 1.0)
    );
    for bad in [
        "p99:peak_force_n",
        "p99:peak_force_n<=x",
        "p99:peak_force_n<=0",
        "p99:peak_force_n<=-3",
        "p99:peak_force_n<=inf",
        "max:iae<=3",
    ] {
        assert_eq!(
            arg_of(bad.parse::<Limit>().unwrap_err()),
            "--limit",
            "{bad}"
        );
    }
    assert_eq!(
        "nelder-mead".parse::<Optimiser>().unwrap(),
        Optimiser::NelderMead
    );
    assert_eq!(
        "particle-swarm".parse::<Optimiser>().unwrap(),
        Optimiser::ParticleSwarm { particles: 12 }
    );
    assert_eq!(
        "particle-swarm:5".parse::<Optimiser>().unwrap().text(),
        "particle-swarm:5"
    );
    for bad in [
        "pso",
        "particle-swarm:1",
        "particle-swarm:x",
        "nelder-mead:3",
    ] {
        assert_eq!(
            arg_of(bad.parse::<Optimiser>().unwrap_err()),
            "--optimiser",
            "{bad}"
        );
    }
}

fn short_paper(t_end_s: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.sim.t_end_s = t_end_s;
    s.sim.log_interval_s = 0.0;
    s
}

fn spec(params: &[&str], objective: &str) -> TuneSpec {
    TuneSpec {
        controller: "ntsmc".into(),
        params: params.iter().map(|p| p.parse().unwrap()).collect(),
        objective: objective.parse().unwrap(),
        // 3 airships bound P(diverged) at 0.708 at best: no constraint here.
        max_diverged: None,
        min_converged_by_t_s: None,
        limits: vec![],
        optimiser: Optimiser::NelderMead,
        samples: 3,
        seed: 1,
        holdout_samples: 4,
        holdout_seed: 2,
        max_evals: 5,
    }
}

#[test]
fn a_tuning_is_checked_against_its_scenario_before_anything_runs() {
    let s = short_paper(2.0);
    let ok = spec(&["kappa=2:4"], "p50:iae");
    ok.validate(&s).unwrap();
    let cases: Vec<(TuneSpec, &str)> = vec![
        (
            TuneSpec {
                controller: "nope".into(),
                ..ok.clone()
            },
            "--controller",
        ),
        (spec(&["gamma=1:2"], "p50:iae"), "--param"),
        (spec(&["kappa=2:4", "kappa=1:3"], "p50:iae"), "--param"),
        (
            TuneSpec {
                params: vec![],
                ..ok.clone()
            },
            "--param",
        ),
        (
            TuneSpec {
                max_diverged: Some(0.0),
                ..ok.clone()
            },
            "--max-diverged",
        ),
        (
            TuneSpec {
                max_diverged: Some(1.5),
                ..ok.clone()
            },
            "--max-diverged",
        ),
        (
            TuneSpec {
                min_converged_by_t_s: Some(0.05),
                ..ok.clone()
            },
            "--min-converged-by-t-s",
        ),
        (
            TuneSpec {
                holdout_seed: 1,
                ..ok.clone()
            },
            "--holdout-seed",
        ),
        (
            TuneSpec {
                samples: 0,
                ..ok.clone()
            },
            "--samples",
        ),
        (
            TuneSpec {
                max_evals: 1,
                ..ok.clone()
            },
            "--max-evals",
        ),
        (
            TuneSpec {
                holdout_samples: 0,
                ..ok.clone()
            },
            "--holdout-samples",
        ),
        (
            TuneSpec {
                limits: vec![Limit {
                    of: "p50:iae".parse().unwrap(),
                    max: f64::NAN,
                }],
                ..ok.clone()
            },
            "--limit",
        ),
        (
            TuneSpec {
                optimiser: Optimiser::ParticleSwarm { particles: 8 },
                ..ok.clone()
            },
            "--max-evals",
        ),
        // Metrics of actuators, on the paper's ideal ones.
        (spec(&["kappa=2:4"], "mean:mean_residual"), "--objective"),
        (
            TuneSpec {
                limits: vec!["p95:time_at_limits_s<=1".parse().unwrap()],
                ..ok.clone()
            },
            "--limit",
        ),
    ];
    let dir = temp_dir("refused");
    for (bad, arg) in cases {
        assert_eq!(arg_of(bad.validate(&s).unwrap_err()), arg);
        // And `tune` refuses it before writing anything.
        let out = dir.join("out");
        let cfg = TuneConfig {
            spec: bad,
            jobs: Some(1),
            out: out.clone(),
            stop_after: None,
            progress: false,
            t_end_s: None,
        };
        assert_eq!(arg_of(tune(&s, &cfg).unwrap_err()), arg);
        assert!(!out.exists());
    }
    // The TS-NTSMC takes the convergence-by-t_s constraint and its own gains.
    let ts = TuneSpec {
        controller: "ts-ntsmc-20".into(),
        min_converged_by_t_s: Some(0.05),
        ..spec(
            &["gamma=1:20:log", "lambda1_pos=0.5:5"],
            "mean:control_energy",
        )
    };
    ts.validate(&s).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

/// The search finds a known optimum inside the cube, and a resumed search
/// (the points seen so far given back) retraces it without calling the
/// cost again for any of them.
#[test]
fn the_search_finds_a_known_optimum_and_resumes_without_reevaluating() {
    let f = |u: &[f64]| (u[0] - 0.3).powi(2) + 2.0 * (u[1] - 0.7).powi(2) + 0.1;
    let nm = Optimiser::NelderMead;
    let none = BTreeMap::new();
    let (mut calls, mut batches) = (0, Vec::new());
    let log = minimise(
        nm,
        &[0.5, 0.5],
        200,
        7,
        &none,
        batchwise(f, &mut calls, &mut batches, None),
    );
    assert_eq!(calls, log.len());
    assert_eq!(batches[0], 3, "the first simplex flies together");
    let (best, cost) = log.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!(
        (best[0] - 0.3).abs() < 1e-3 && (best[1] - 0.7).abs() < 1e-3,
        "{best:?}"
    );
    assert!((cost - 0.1).abs() < 1e-6);
    // An optimum on the cube's edge is found there, never outside.
    let (mut n, mut b) = (0, Vec::new());
    let edge = minimise(
        nm,
        &[0.5, 0.5],
        200,
        7,
        &none,
        batchwise(|u| (u[0] + 1.0).powi(2) + u[1], &mut n, &mut b, None),
    );
    assert!(
        edge.iter()
            .all(|(u, _)| u.iter().all(|x| (0.0..=1.0).contains(x)))
    );
    let (e, _) = edge.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!(e[0] < 1e-3 && e[1] < 1e-3, "{e:?}");
    // Stopped after 7 points, then resumed: the same trajectory.
    let (mut n, mut b) = (0, Vec::new());
    let first = minimise(
        nm,
        &[0.5, 0.5],
        200,
        7,
        &none,
        batchwise(f, &mut n, &mut b, Some(7)),
    );
    assert_eq!(first.len(), 7);
    let seen: BTreeMap<Vec<u64>, f64> = first.iter().map(|(u, c)| (key(u), *c)).collect();
    let (mut again, mut b) = (0, Vec::new());
    let resumed = minimise(
        nm,
        &[0.5, 0.5],
        200,
        7,
        &seen,
        batchwise(f, &mut again, &mut b, None),
    );
    assert_eq!(
        resumed, log,
        "the resumed search retraces the uninterrupted one"
    );
    assert_eq!(again, log.len() - 7, "no point evaluated twice");
}

/// The particle swarm: the start is a particle, each generation flies as
/// one batch, it finds the optimum of a problem with several minima
/// (where Nelder-Mead from the start stays in the nearest), draws the same
/// swarm from the same seed, and resumes mid-generation without
/// evaluating any point twice.
#[test]
fn the_swarm_flies_generations_together_finds_the_global_optimum_and_resumes() {
    // Two basins: a shallow one at (0.2, 0.2) next to the start, the
    // deepest at (0.8, 0.75).
    let f = |u: &[f64]| {
        let g = |x: f64, y: f64, w: f64, d: f64| {
            d * (-((u[0] - x).powi(2) + (u[1] - y).powi(2)) / w).exp()
        };
        1.0 - g(0.2, 0.2, 0.02, 0.5) - g(0.8, 0.75, 0.02, 0.9)
    };
    let pso = Optimiser::ParticleSwarm { particles: 10 };
    let none = BTreeMap::new();
    let (mut n, mut batches) = (0, Vec::new());
    let log = minimise(
        pso,
        &[0.25, 0.25],
        300,
        11,
        &none,
        batchwise(f, &mut n, &mut batches, None),
    );
    assert_eq!(
        log[0].0,
        vec![0.25, 0.25],
        "the start is the first particle"
    );
    assert_eq!(log.len(), n);
    assert!(log.len() <= 300);
    assert_eq!(batches[0], 10, "the first generation flies together");
    assert!(batches.iter().all(|b| *b <= 10));
    assert!(batches.len() > 10, "{batches:?}");
    let (best, cost) = log.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!(
        (best[0] - 0.8).abs() < 0.02 && (best[1] - 0.75).abs() < 0.02,
        "{best:?} {cost}"
    );
    let (mut m, mut b) = (0, Vec::new());
    let local = minimise(
        Optimiser::NelderMead,
        &[0.25, 0.25],
        300,
        11,
        &none,
        batchwise(f, &mut m, &mut b, None),
    );
    let (nm_best, _) = local.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!(
        (nm_best[0] - 0.2).abs() < 0.05,
        "Nelder-Mead stays local: {nm_best:?}"
    );
    // The same seed, the same swarm; another seed, another.
    let (mut n2, mut b2) = (0, Vec::new());
    let same = minimise(
        pso,
        &[0.25, 0.25],
        300,
        11,
        &none,
        batchwise(f, &mut n2, &mut b2, None),
    );
    assert_eq!(same, log);
    let (mut n3, mut b3) = (0, Vec::new());
    let other = minimise(
        pso,
        &[0.25, 0.25],
        300,
        12,
        &none,
        batchwise(f, &mut n3, &mut b3, None),
    );
    assert_ne!(other[1], log[1]);
    // Killed in the second generation (the caller kept 14 points, as a
    // journal keeps those written before the kill), then resumed.
    let kept: BTreeMap<Vec<u64>, f64> = log[..14].iter().map(|(u, c)| (key(u), *c)).collect();
    let (mut again, mut b4) = (0, Vec::new());
    let resumed = minimise(
        pso,
        &[0.25, 0.25],
        300,
        11,
        &kept,
        batchwise(f, &mut again, &mut b4, None),
    );
    assert_eq!(
        resumed, log,
        "the resumed swarm retraces the uninterrupted one"
    );
    assert_eq!(again, log.len() - 14, "no point evaluated twice");
}

fn run(s: &Scenario, out: &Path, jobs: usize, stop_after: Option<usize>) -> tuning::TuneRun {
    let cfg = TuneConfig {
        spec: spec(&["kappa=2:4", "c_pos=1:3"], "p50:iae"),
        jobs: Some(jobs),
        out: out.to_path_buf(),
        stop_after,
        progress: false,
        // The paper's 400 s horizon flown as 2 s: tuned.ron keeps 400 s.
        t_end_s: Some(2.0),
    };
    tune(s, &cfg).unwrap()
}

/// A small tuning of the NTSMC (kappa and c on 3 airships, 5 candidates):
/// the same files with one or two workers, and after a kill (2 candidates)
/// and a resume, which flies only the other 3.
#[test]
fn a_tuning_gives_the_same_bytes_whatever_the_jobs_and_resumes() {
    let s = Scenario::paper();
    let dir = temp_dir("determinism");
    let (a, b, c) = (dir.join("a"), dir.join("b"), dir.join("c"));
    let ra = run(&s, &a, 1, None);
    assert_eq!(ra.computed, 5);
    assert_eq!(ra.report.candidates.len(), 5);
    assert!(
        ra.report.complete && ra.report.best.is_some(),
        "{}",
        ra.report.verdict
    );
    let rb = run(&s, &b, 2, None);
    let partial = run(&s, &c, 1, Some(2));
    assert!(!partial.report.complete && partial.computed == 2);
    assert!(
        !c.join("tune.json").exists(),
        "an unfinished tuning writes no result"
    );
    // A kill mid-write leaves a torn last line: it is cut before anything
    // is appended after it.
    let journal = c.join("candidates.jsonl");
    let text = std::fs::read_to_string(&journal).unwrap();
    std::fs::write(&journal, format!("{text}{{\"u\": [\"3fe")).unwrap();
    let rc = run(&s, &c, 2, None);
    assert_eq!(
        rc.computed, 3,
        "the journal's candidates are not flown again"
    );
    assert_eq!(
        std::fs::read_to_string(&journal).unwrap().lines().count(),
        5,
        "the torn line was cut before appending"
    );
    // And the journal reads back whole.
    assert_eq!(run(&s, &c, 1, None).computed, 0);
    assert!(rb.computed == 5);
    for f in [
        "tune.json",
        "tuned.ron",
        "tune_progress.svg",
        "tune_before_after.svg",
    ] {
        let x = std::fs::read(a.join(f)).unwrap();
        assert_eq!(x, std::fs::read(b.join(f)).unwrap(), "{f}: 1 vs 2 workers");
        assert_eq!(x, std::fs::read(c.join(f)).unwrap(), "{f}: resumed");
    }
    // The tuned scenario loads, carries the winner's gains, and says so.
    let text = std::fs::read_to_string(a.join("tuned.ron")).unwrap();
    assert!(text.starts_with("// Tuned by cargo xtask tune: kappa, c_pos of controller \"ntsmc\""));
    let tuned = Scenario::from_ron(&text, &a.join("tuned.ron")).unwrap();
    assert_eq!(
        (tuned.sim.t_end_s, tuned.sim.log_interval_s),
        (400.0, 0.05),
        "the scenario's own horizon"
    );
    assert!(text.contains("2 s each"), "{text}");
    let best = &ra.report.candidates[ra.report.best.unwrap()];
    let controllers::ControllerConfig::Ntsmc(p) = tuned.controllers[0].law else {
        panic!("the NTSMC")
    };
    assert_eq!(p.kappa, best.params["kappa"]);
    assert_eq!(p.c[..3], [best.params["c_pos"]; 3]);
    // Another tuning in the same folder is refused.
    let other = TuneConfig {
        spec: spec(&["kappa=2:5"], "p50:iae"),
        jobs: Some(1),
        out: a.clone(),
        stop_after: None,
        progress: false,
        t_end_s: None,
    };
    assert!(matches!(
        tune(&s, &other),
        Err(TuneError::OtherTuning { .. })
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The paper's scenario file with `section` written into it.
fn with_section(dir: &Path, name: &str, section: &str) -> PathBuf {
    let paper = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper.ron"
    ))
    .unwrap();
    let text = paper.replacen(
        "    name: \"paper\",",
        &format!("    tuning: {section},\n    name: \"paper\","),
        1,
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// The section error of the tuning `path`'s section describes.
fn spec_error(path: &Path) -> (usize, usize, String, String) {
    section_error(
        TuningFile::load(path)
            .unwrap()
            .spec(&TuneArgs::default())
            .unwrap_err(),
    )
}

fn section_error(e: TuneError) -> (usize, usize, String, String) {
    match e {
        TuneError::Section {
            line,
            col,
            field,
            message,
            ..
        } => (line, col, field, message),
        other => panic!("not a section error: {other}"),
    }
}

/// A `tuning:` section gives every option the command line does; a flag
/// overrides its field; the runner skips the section (same identity); and
/// a wrong value names the line, column and field it is written at.
#[test]
fn a_tuning_section_is_read_overridden_by_flags_and_located_when_wrong() {
    let dir = temp_dir("section");
    let good = with_section(
        &dir,
        "good.ron",
        r#"(
        controller: "ntsmc",
        params: ["kappa=0.5:30:log", "c_att=0.05:2:log"],
        objective: "p95:convergence_time_s",
        max_diverged: 0.01,
        limits: ["p95:peak_force_n<=30000"],
        optimiser: "particle-swarm:6",
        samples: 368,
        seed: 5,
        holdout_samples: 1000,
        holdout_seed: 6,
        max_evals: 30,
        t_end_s: 60.0,
    )"#,
    );
    let file = TuningFile::load(&good).unwrap();
    assert_eq!(
        file.scenario.hash(),
        Scenario::paper().hash(),
        "the runner skips the section"
    );
    assert_eq!(file.scenario.to_ron(), Scenario::paper().to_ron());
    let (spec, t_end) = file.spec(&TuneArgs::default()).unwrap();
    assert_eq!(spec.controller, "ntsmc");
    assert_eq!(spec.params.len(), 2);
    assert_eq!(
        (spec.params[1].name.as_str(), spec.params[1].log),
        ("c_att", true)
    );
    assert_eq!(spec.limits[0].text(), "p95:peak_force_n<=30000");
    assert_eq!(spec.optimiser, Optimiser::ParticleSwarm { particles: 6 });
    assert_eq!(
        (
            spec.max_diverged,
            spec.samples,
            spec.seed,
            spec.holdout_samples,
            spec.holdout_seed,
            spec.max_evals,
            t_end
        ),
        (Some(0.01), 368, 5, 1000, 6, 30, Some(60.0))
    );
    // Flags override their fields, and only those.
    let args = TuneArgs {
        params: vec!["kappa=1:10".into()],
        samples: Some(9),
        optimiser: Some("nelder-mead".into()),
        ..TuneArgs::default()
    };
    let (over, _) = file.spec(&args).unwrap();
    assert_eq!(
        over.params,
        vec!["kappa=1:10".parse::<ParamSpec>().unwrap()]
    );
    assert_eq!(
        (over.samples, over.optimiser, over.seed),
        (9, Optimiser::NelderMead, 5)
    );
    // Without a section and without --controller: the flag is asked for.
    let plain = TuningFile::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper.ron"
    )))
    .unwrap();
    assert!(plain.section.is_none());
    assert_eq!(
        arg_of(plain.spec(&TuneArgs::default()).unwrap_err()),
        "--controller"
    );

    // Wrong values: where they are written.
    let line_of = |path: &Path, needle: &str| {
        std::fs::read_to_string(path)
            .unwrap()
            .lines()
            .position(|l| l.contains(needle))
            .unwrap()
            + 1
    };
    // A gain the law does not have, second in the list.
    let p = with_section(
        &dir,
        "gain.ron",
        "(\n        controller: \"ntsmc\",\n        params: [\"kappa=1:2\",\n            \"gamma=1:2\"],\n    )",
    );
    let (line, col, field, message) = spec_error(&p);
    assert_eq!(
        (line, field.as_str()),
        (line_of(&p, "gamma=1:2"), "tuning.params[1]")
    );
    assert_eq!(col, 13);
    assert!(message.contains("Ntsmc has no such gain"), "{message}");
    // An eps out of range; a flag that overrides it puts it right.
    let p = with_section(
        &dir,
        "eps.ron",
        "(\n        controller: \"ntsmc\",\n        params: [\"kappa=1:2\"],\n        max_diverged: 1.5,\n    )",
    );
    let f = TuningFile::load(&p).unwrap();
    let (line, _, field, message) = section_error(f.spec(&TuneArgs::default()).unwrap_err());
    assert_eq!(
        (line, field.as_str()),
        (line_of(&p, "max_diverged"), "tuning.max_diverged")
    );
    assert!(message.contains("(0, 1)"), "{message}");
    let fixed = TuneArgs {
        max_diverged: Some(0.01),
        ..TuneArgs::default()
    };
    assert_eq!(f.spec(&fixed).unwrap().0.max_diverged, Some(0.01));
    // A gain given twice: the second copy is at fault.
    let p = with_section(
        &dir,
        "twice.ron",
        "(\n        controller: \"ntsmc\",\n        params: [\"kappa=1:2\",\n            \"c_att=1:2\",\n            \"kappa=1:3\"],\n    )",
    );
    let (line, _, field, _) = spec_error(&p);
    assert_eq!(
        (line, field.as_str()),
        (line_of(&p, "kappa=1:3"), "tuning.params[2]")
    );
    // A default that clashes with the section: the section's field is named.
    let p = with_section(
        &dir,
        "seed.ron",
        "(\n        controller: \"ntsmc\",\n        params: [\"kappa=1:2\"],\n        seed: 2,\n    )",
    );
    let (line, _, field, message) = spec_error(&p);
    assert_eq!(
        (line, field.as_str()),
        (line_of(&p, "seed: 2"), "tuning.seed")
    );
    assert!(
        message.contains("--holdout-seed 2 (not in the section)"),
        "{message}"
    );
    // Malformed text, an unknown field, a wrong type: RON's position.
    for (name, section, needle, says) in [
        (
            "bounds.ron",
            "(\n        params: [\n            \"kappa=3:1\"],\n    )",
            "kappa=3:1",
            "empty or inverted",
        ),
        (
            "limit.ron",
            "(\n        limits: [\"p99:peak_force_n<=-1\"],\n    )",
            "p99:peak",
            "finite and > 0",
        ),
        (
            "typo.ron",
            "(\n        controler: \"ntsmc\",\n    )",
            "controler",
            "`controller`",
        ),
        (
            "type.ron",
            "(\n        samples: \"many\",\n    )",
            "many",
            "integer",
        ),
    ] {
        let p = with_section(&dir, name, section);
        let (line, _, _, message) = section_error(TuningFile::load(&p).unwrap_err());
        assert_eq!(line, line_of(&p, needle), "{name}: {message}");
        assert!(message.contains(says), "{name}: {message}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A limit on a statistic of the batch: its value is recorded, and a
/// candidate that breaks it is infeasible and costs more the further.
#[test]
fn a_limit_is_measured_and_breaking_it_costs() {
    let s = tuning::eval::candidate_scenario(
        &short_paper(2.0),
        "ntsmc",
        Scenario::paper().controllers[0].law,
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let runs = tuning::eval::fly(&s, 1, 3, &pool).unwrap();
    let mut forces: Vec<f64> = runs.iter().map(|r| r.peak_force_n()).collect();
    forces.sort_by(f64::total_cmp);
    let p50 = forces[1];
    let mut sp = spec(&["kappa=2:4"], "p50:iae");
    sp.limits = vec![format!("p50:peak_force_n<={}", 2.0 * p50).parse().unwrap()];
    let ok = tuning::eval::evaluate(&sp, &sp.objective, &runs);
    assert_eq!(ok.limits, vec![p50]);
    assert!(ok.feasible && ok.cost == ok.statistic);
    sp.limits = vec![format!("p50:peak_force_n<={}", p50 / 2.0).parse().unwrap()];
    let half = tuning::eval::evaluate(&sp, &sp.objective, &runs);
    sp.limits = vec![format!("p50:peak_force_n<={}", p50 / 4.0).parse().unwrap()];
    let quarter = tuning::eval::evaluate(&sp, &sp.objective, &runs);
    assert!(!half.feasible && !quarter.feasible);
    assert!(half.cost > tuning::eval::PENALTY && quarter.cost > half.cost);
}

/// A particle-swarm tuning with a limit: the same bytes with one or two
/// workers (a generation's candidates fly together), and after a kill in
/// the first generation and a resume.
#[test]
fn a_swarm_tuning_gives_the_same_bytes_whatever_the_jobs_and_resumes() {
    let s = Scenario::paper();
    let dir = temp_dir("swarm");
    let cfg = |out: &Path, jobs: usize, stop_after: Option<usize>| TuneConfig {
        spec: TuneSpec {
            optimiser: Optimiser::ParticleSwarm { particles: 4 },
            max_evals: 8,
            limits: vec!["p50:peak_force_n<=100000".parse().unwrap()],
            ..spec(&["kappa=2:4", "c_pos=1:3"], "p50:iae")
        },
        jobs: Some(jobs),
        out: out.to_path_buf(),
        stop_after,
        progress: false,
        t_end_s: Some(2.0),
    };
    let (a, b, c) = (dir.join("a"), dir.join("b"), dir.join("c"));
    let ra = tune(&s, &cfg(&a, 1, None)).unwrap();
    assert_eq!(ra.computed, 8);
    assert!(ra.report.best.is_some(), "{}", ra.report.verdict);
    assert!(
        ra.report.verdict.contains("p50:peak_force_n"),
        "{}",
        ra.report.verdict
    );
    tune(&s, &cfg(&b, 2, None)).unwrap();
    let partial = tune(&s, &cfg(&c, 2, Some(3))).unwrap();
    assert!(!partial.report.complete && partial.computed == 3);
    assert_eq!(tune(&s, &cfg(&c, 1, None)).unwrap().computed, 5);
    for f in ["tune.json", "tuned.ron", "tune_progress.svg"] {
        let x = std::fs::read(a.join(f)).unwrap();
        assert_eq!(x, std::fs::read(b.join(f)).unwrap(), "{f}: 1 vs 2 workers");
        assert_eq!(x, std::fs::read(c.join(f)).unwrap(), "{f}: resumed");
    }
    let text = std::fs::read_to_string(a.join("tuned.ron")).unwrap();
    assert!(text.contains("(particle-swarm:4)"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A budget below the first simplex, or the first generation, ends the
/// search with what it flew (no panic inside argmin).
#[test]
fn a_budget_below_the_first_batch_ends_the_search() {
    let f = |u: &[f64]| u[0] + u[1];
    for opt in [
        Optimiser::NelderMead,
        Optimiser::ParticleSwarm { particles: 5 },
    ] {
        let (mut n, mut b) = (0, Vec::new());
        let log = minimise(
            opt,
            &[0.5, 0.5],
            2,
            1,
            &BTreeMap::new(),
            batchwise(f, &mut n, &mut b, None),
        );
        assert_eq!(log.len(), 2, "{opt:?}");
    }
}
