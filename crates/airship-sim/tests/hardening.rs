//! Issue 11: `airship-sim` against hostile but realistic use. Each test
//! reproduces a defect that was seen (its number in the issue in the doc
//! comment) and checks the fixed behaviour from the outside, as a user
//! meets it.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::common::{airship_sim, paper_with, s, snapshot, stderr, tree};

/// 5: `--out` naming something that is not a folder is refused before the
/// simulation, not after it (`/dev/null` failed only once every run was
/// done); nothing is written.
#[test]
fn out_is_checked_before_anything_runs() {
    let dir = crate::temp_dir("out-first");
    // 2e7 steps per controller: tens of seconds if it ran.
    let long = paper_with(&dir, "long", &[("t_end_s: 400.0", "t_end_s: 20000.0")]);
    let file = dir.join("a-file");
    std::fs::write(&file, "keep me").unwrap();
    for out in [Path::new("/dev/null"), file.as_path()] {
        let start = Instant::now();
        let o = airship_sim(&["run", s(&long), "--out", s(out)]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("not a folder"), "{}", stderr(&o));
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "refused after {:?}: it simulated first",
            start.elapsed()
        );
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
    assert_eq!(
        tree(&dir),
        ["a-file", "long.ron"],
        "nothing else was written"
    );
}

/// 5: a run into a folder holding another scenario's run is refused and
/// leaves it as it was; `--replace` replaces it whole (the paper's trace
/// folders used to stay beside the helix's summary.json).
#[test]
fn another_scenarios_run_is_refused_or_replaced_whole() {
    let dir = crate::temp_dir("replace");
    let paper = paper_with(&dir, "paper", &[("t_end_s: 400.0", "t_end_s: 1.0")]);
    let helix_text = std::fs::read_to_string(crate::root().join("scenarios/helix_gusts.ron"))
        .unwrap()
        .replace("t_end_s: 120.0", "t_end_s: 1.0");
    let helix = dir.join("helix.ron");
    std::fs::write(&helix, helix_text).unwrap();
    let out = dir.join("out");
    let o = airship_sim(&["run", s(&paper), "--out", s(&out), "--no-plots"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = tree(&out);
    assert_eq!(
        before,
        [
            "ntsmc/trace.csv",
            "summary.json",
            "ts-ntsmc-20/trace.csv",
            "ts-ntsmc-30/trace.csv"
        ]
    );
    let summary_before = std::fs::read(out.join("summary.json")).unwrap();

    let o = airship_sim(&["run", s(&helix), "--out", s(&out), "--no-plots"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another scenario") && stderr(&o).contains("--replace"),
        "{}",
        stderr(&o)
    );
    assert_eq!(tree(&out), before);
    assert_eq!(
        std::fs::read(out.join("summary.json")).unwrap(),
        summary_before
    );

    // The same scenario again replaces its own run without being asked.
    let o = airship_sim(&["run", s(&paper), "--out", s(&out), "--no-plots"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(tree(&out), before);

    let o = airship_sim(&[
        "run",
        s(&helix),
        "--out",
        s(&out),
        "--no-plots",
        "--replace",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        tree(&out),
        [
            "linear-smc/trace.csv",
            "summary.json",
            "ts-ntsmc-bl/trace.csv",
            "ts-ntsmc/trace.csv"
        ],
        "only the helix's files"
    );
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"scenario\": \"helix_gusts\""));
    // No staging or set-aside folder is left beside it.
    let siblings: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(siblings.is_empty(), "{siblings:?}");
}

/// 5: a folder holding anything but a run's outputs is never replaced,
/// even with `--replace` (which would otherwise delete a user's files).
#[test]
fn a_folder_of_other_files_is_never_replaced() {
    let dir = crate::temp_dir("foreign");
    let paper = paper_with(&dir, "paper", &[("t_end_s: 400.0", "t_end_s: 0.5")]);
    let out = dir.join("out");
    std::fs::create_dir_all(out.join("data")).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    for extra in [&[][..], &["--replace"][..]] {
        let mut args = vec!["run", s(&paper), "--out", s(&out), "--no-plots"];
        args.extend(extra);
        let o = airship_sim(&args);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("notes.txt"), "{}", stderr(&o));
    }
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(out.join("data").is_dir());
}

/// 3: an absurd horizon is refused before it starts (it used to run 1e14
/// steps, growing memory until the machine ran out), with the limit named
/// and a way to raise it; `1e12` no longer says "a whole multiple".
#[test]
fn absurd_horizons_are_refused_with_the_limit() {
    let dir = crate::temp_dir("horizon");
    for (t_end, steps) in [("1e11", "100000000000000"), ("1e12", "1000000000000000")] {
        let f = paper_with(
            &dir,
            &format!("t{t_end}"),
            &[("t_end_s: 400.0", &format!("t_end_s: {t_end}"))],
        );
        for cmd in ["check", "run"] {
            let start = Instant::now();
            let mut args = vec![cmd, s(&f)];
            let out = dir.join("out");
            if cmd == "run" {
                args.extend(["--out", s(&out)]);
            }
            let o = airship_sim(&args);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{e}");
            assert!(e.contains("`sim.t_end_s`") && e.contains(steps), "{e}");
            assert!(
                e.contains("--max-steps") && !e.contains("whole multiple"),
                "{e}"
            );
            assert!(start.elapsed() < Duration::from_secs(5));
            assert!(!out.exists());
        }
    }
    // Raised, the same horizon passes the step limit and meets the trace's.
    let f = paper_with(&dir, "long", &[("t_end_s: 400.0", "t_end_s: 2e6")]);
    let o = airship_sim(&["check", s(&f)]);
    assert!(stderr(&o).contains("--max-steps"), "{}", stderr(&o));
    let o = airship_sim(&["check", s(&f), "--max-steps", "3000000000"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("`sim.log_interval_s`") && e.contains("--max-trace-rows"),
        "{e}"
    );
    let o = airship_sim(&[
        "check",
        s(&f),
        "--max-steps",
        "3000000000",
        "--max-trace-rows",
        "50000000",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A step of 5e-324 s is blamed on dt_s, in a short message.
    let f = paper_with(&dir, "tiny-dt", &[("dt_s: 0.001", "dt_s: 5e-324")]);
    let o = airship_sim(&["check", s(&f)]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("`sim.dt_s` = 5e-324") && e.len() < 200, "{e}");
}

/// 3: an adaptive integrator cannot escape the step limit: a `max_dt_s`
/// that needs more steps than allowed is refused, and a step too small to
/// advance time ends the run as diverged instead of looping forever.
#[test]
fn adaptive_steps_are_bounded_too() {
    let dir = crate::temp_dir("dp-steps");
    let dp = |max_dt: &str, min_dt: &str| {
        format!(
            "integrator: DormandPrince(rtol: 1e-6, atol: 1e-9, max_dt_s: {max_dt}, min_dt_s: {min_dt})"
        )
    };
    let f = paper_with(
        &dir,
        "tiny-max",
        &[
            ("t_end_s: 400.0", "t_end_s: 1.0"),
            ("integrator: Rk4", &dp("1e-18", "1e-19")),
        ],
    );
    let o = airship_sim(&["check", s(&f)]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("`sim.integrator.max_dt_s`") && e.contains("--max-steps"),
        "{e}"
    );

    let mut scenario = sim_runner::Scenario::paper();
    scenario.sim.t_end_s = 0.01;
    scenario.sim.dt_s = 1e-3;
    scenario.sim.integrator = closed_loop::IntegratorConfig::DormandPrince {
        rtol: 1e-12,
        atol: 1e-15,
        max_dt_s: 1e-3,
        min_dt_s: 1e-30,
    };
    let limits = sim_runner::Limits {
        max_steps: 50,
        max_trace_rows: None,
    };
    let p = scenario.prepare_with(&limits).unwrap();
    let start = Instant::now();
    let r = sim_runner::run_all(&scenario, &p, false);
    assert!(start.elapsed() < Duration::from_secs(5));
    for run in &r {
        match &run.summary.outcome {
            closed_loop::Outcome::Diverged { why, .. } => {
                assert!(
                    why.contains("steps tried") || why.contains("no longer advances"),
                    "{why}"
                )
            }
            other => assert!(run.summary.steps <= 50, "{other:?}"),
        }
    }
}

/// 3: a run that lasts has a progress line (here every 0.05 s).
#[test]
fn long_runs_report_progress() {
    let dir = crate::temp_dir("progress");
    let o = airship_sim(&[
        "run",
        s(&crate::root().join("scenarios/paper.ron")),
        "--out",
        s(&dir.join("out")),
        "--no-plots",
        "--progress-every-s",
        "0.05",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    let line = e
        .lines()
        .find(|l| l.starts_with("airship-sim: ") && l.contains("of 400 s simulated"))
        .unwrap_or_else(|| panic!("no progress line in: {e}"));
    assert!(line.contains("ntsmc ") && line.contains("left"), "{line}");
    let o = airship_sim(&[
        "run",
        s(&crate::root().join("scenarios/paper.ron")),
        "--out",
        s(&dir.join("out")),
        "--progress-every-s",
        "-1",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// 4: a device or a huge file is refused after reading a few MiB (it used
/// to read `/dev/zero` until memory ran out), and a huge token is not
/// echoed whole.
#[test]
fn unbounded_input_is_capped() {
    let start = Instant::now();
    let o = airship_sim(&["check", "/dev/zero"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("larger than 4 MiB"), "{e}");
    assert!(start.elapsed() < Duration::from_secs(10));

    let dir = crate::temp_dir("tokens");
    let big = "x".repeat(3 << 20);
    for (name, from, to) in [
        ("key", "name: \"paper\",", format!("name{big}: \"paper\",")),
        ("label", "label: \"ntsmc\"", format!("label: \"{big}\"")),
    ] {
        let f = paper_with(&dir, name, &[(from, &to)]);
        let o = airship_sim(&["check", s(&f)]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}");
        assert!(e.len() < 1000, "{name}: {} bytes of message", e.len());
        assert!(e.contains("bytes in all"), "{name}: {e}");
    }
    let f = dir.join("binary.ron");
    std::fs::write(&f, [0xff_u8, 0xfe, 0x28]).unwrap();
    let o = airship_sim(&["check", s(&f)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not UTF-8"), "{}", stderr(&o));
}

/// 8: `a: 5.0` for an integer names the field and says what is wrong
/// (it said only "Expected comma").
#[test]
fn a_float_for_an_integer_names_the_field() {
    let dir = crate::temp_dir("a-float");
    let f = paper_with(&dir, "a", &[("a: 5, b: 3", "a: 5.0, b: 3")]);
    let o = airship_sim(&["check", s(&f)]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("`controllers[0].law.a`"), "{e}");
    assert!(e.contains("whole number"), "{e}");
}

/// 5: one folder, one run at a time; and a swap killed half-way is
/// finished by the next claim, so the folder never stays a mix of two runs.
#[test]
fn claims_are_exclusive_and_a_killed_swap_is_finished() {
    use sim_runner::outdir::OutDir;
    let dir = crate::temp_dir("swap");
    let a = paper_with(&dir, "a", &[("t_end_s: 400.0", "t_end_s: 0.5")]);
    let b = paper_with(&dir, "b", &[("t_end_s: 400.0", "t_end_s: 1.0")]);
    let (out, b_alone) = (dir.join("out"), dir.join("b-alone"));
    for (f, o) in [(&a, &out), (&b, &b_alone)] {
        let r = airship_sim(&["run", s(f), "--out", s(o), "--no-plots"]);
        assert!(r.status.success(), "{}", stderr(&r));
    }
    let hash_b = sim_runner::Scenario::load(&b).unwrap().hash();

    // A second claim while one is held is refused, and leaves nothing.
    let held = OutDir::claim(&out, &hash_b, true).unwrap();
    let e = OutDir::claim(&out, &hash_b, true).unwrap_err().to_string();
    assert!(e.contains("in use by another airship-sim run"), "{e}");
    drop(held);

    // Killed in each phase of the swap of b into a's folder.
    for phase in ["set aside", "moved in"] {
        let old = out.join(".old-77777777");
        let staging = out.join(".run-77777777");
        std::fs::create_dir_all(&old).unwrap();
        std::fs::create_dir_all(&staging).unwrap();
        copy_tree(&b_alone, &staging);
        // a's outputs half moved aside...
        std::fs::rename(out.join("summary.json"), old.join("summary.json")).unwrap();
        if phase == "moved in" {
            // ...then all of them, marked, and b's first files moved in.
            for n in ["ntsmc", "ts-ntsmc-20", "ts-ntsmc-30"] {
                std::fs::rename(out.join(n), old.join(n)).unwrap();
            }
            std::fs::write(old.join(".complete"), "").unwrap();
            std::fs::rename(staging.join("ntsmc"), out.join("ntsmc")).unwrap();
        }
        let claim = OutDir::claim(&out, &hash_b, false).unwrap();
        drop(claim);
        assert!(
            snapshot(&out) == snapshot(&b_alone),
            "{phase}: {:?}",
            tree(&out)
        );
        // Back to a's run for the next phase.
        let r = airship_sim(&["run", s(&a), "--out", s(&out), "--no-plots", "--replace"]);
        assert!(r.status.success(), "{}", stderr(&r));
    }

    // Files that appear during a run: nothing is replaced, the run's
    // outputs are kept and named.
    let claim = OutDir::claim(&out, &hash_b, true).unwrap();
    let staging = claim.staging().to_path_buf();
    copy_tree(&b_alone, &staging);
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let e = claim.commit().unwrap_err().to_string();
    assert!(e.contains("notes.txt") && e.contains(".run-"), "{e}");
    assert!(
        staging.join("summary.json").is_file(),
        "the run's outputs are kept"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
}

/// Copies the files of `from` into `to`, recursively.
fn copy_tree(from: &Path, to: &Path) {
    for f in tree(from) {
        let dest = to.join(&f);
        std::fs::create_dir_all(dest.parent().unwrap()).unwrap();
        std::fs::copy(from.join(&f), dest).unwrap();
    }
}
