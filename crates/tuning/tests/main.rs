//! The tuning's tests: the parser and the validation (bad input refused
//! before anything runs), the search on a problem with a known optimum, and
//! a small tuning: the same bytes whatever `--jobs`, and after a kill and a
//! resume, with no candidate flown twice.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sim_runner::Scenario;
use tuning::search::{key, minimise};
use tuning::{Objective, ParamSpec, Statistic, TuneConfig, TuneError, TuneSpec, tune};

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
    let mut calls = 0;
    let log = minimise(&[0.5, 0.5], 200, &BTreeMap::new(), |u| {
        calls += 1;
        Some(f(u))
    });
    assert_eq!(calls, log.len());
    let (best, cost) = log.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!(
        (best[0] - 0.3).abs() < 1e-3 && (best[1] - 0.7).abs() < 1e-3,
        "{best:?}"
    );
    assert!((cost - 0.1).abs() < 1e-6);
    // An optimum on the cube's edge is found there, never outside.
    let edge = minimise(&[0.5, 0.5], 200, &BTreeMap::new(), |u| {
        Some((u[0] + 1.0).powi(2) + u[1])
    });
    assert!(
        edge.iter()
            .all(|(u, _)| u.iter().all(|x| (0.0..=1.0).contains(x)))
    );
    let (e, _) = edge.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    assert!(e[0] < 1e-3 && e[1] < 1e-3, "{e:?}");
    // Stopped after 7 points, then resumed: the same trajectory.
    let mut n = 0;
    let first = minimise(&[0.5, 0.5], 200, &BTreeMap::new(), |u| {
        n += 1;
        (n <= 7).then(|| f(u))
    });
    assert_eq!(first.len(), 7);
    let seen: BTreeMap<Vec<u64>, f64> = first.iter().map(|(u, c)| (key(u), *c)).collect();
    let mut again = 0;
    let resumed = minimise(&[0.5, 0.5], 200, &seen, |u| {
        again += 1;
        Some(f(u))
    });
    assert_eq!(
        resumed, log,
        "the resumed search retraces the uninterrupted one"
    );
    assert_eq!(again, log.len() - 7, "no point evaluated twice");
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
