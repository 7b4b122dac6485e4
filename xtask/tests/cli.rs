//! `cargo xtask` run as a user runs it: a batch killed with SIGKILL and
//! rerun, the kappa bisection that gives the shipped NTSMC gain, and the
//! exit codes and messages of bad input (issue 11).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn xtask() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    c.current_dir(root());
    c
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("xtask-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The paper's scenario with a shorter horizon, in `dir`.
fn paper_for(dir: &Path, t_end_s: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/paper.ron")).unwrap();
    let short = text.replace("t_end_s: 400.0", &format!("t_end_s: {t_end_s}"));
    assert_ne!(short, text);
    let p = dir.join("paper-short.ron");
    std::fs::write(&p, short).unwrap();
    p
}

fn batch_args<'a>(scenario: &'a str, out: &'a str, samples: &'a str) -> Vec<&'a str> {
    vec![
        "montecarlo",
        "--scenario",
        scenario,
        "--samples",
        samples,
        "--out",
        out,
        "--jobs",
        "2",
    ]
}

/// Complete records in the journal of `dir` (a torn end is not one).
fn journal_lines(dir: &Path) -> usize {
    montecarlo::journal::read_journal(dir, u64::MAX, montecarlo::Shard::WHOLE, |_| {})
        .map_or(0, |s| s.done as usize)
}

/// A batch killed by SIGKILL mid-batch (a real process, mid-journal) and
/// rerun writes the bytes of an uninterrupted batch.
#[test]
fn a_batch_killed_with_sigkill_resumes_to_the_same_bytes() {
    let dir = temp_dir("kill");
    let scenario = paper_for(&dir, "100.0");
    let sc = scenario.display().to_string();
    let n = 64;
    let (killed, straight) = (dir.join("killed"), dir.join("straight"));
    let (k, st) = (killed.display().to_string(), straight.display().to_string());
    let ns = n.to_string();

    let mut child = xtask()
        .args(batch_args(&sc, &k, &ns))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while journal_lines(&killed) < 4 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the batch ended before it could be killed"
        );
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let at_kill = journal_lines(&killed);
    assert!(
        at_kill < n && !killed.join("summary.json").exists(),
        "killed after the batch finished ({at_kill} of {n})"
    );

    let o = xtask().args(batch_args(&sc, &k, &ns)).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("from the journal"),
        "the rerun resumed: {}",
        text(&o)
    );
    let o = xtask().args(batch_args(&sc, &st, &ns)).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    for f in [
        "samples.csv",
        "summary.json",
        "error_envelope.svg",
        "convergence_histogram.png",
        "sensitivity_scatter.svg",
    ] {
        let a = std::fs::read(killed.join(f)).unwrap();
        let b = std::fs::read(straight.join(f)).unwrap();
        assert!(a == b, "{f} differs after the kill and resume");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `cargo xtask kappa` bisects to the NTSMC gain the paper scenario ships
/// (SPEC 4.1): the constant is what the command finds, not a guess.
#[test]
fn kappa_bisects_to_the_shipped_gain() {
    let o = xtask().args(["kappa", "--tol-s", "0.05"]).output().unwrap();
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    let last = out
        .lines()
        .find(|l| l.contains(" gives ") && l.contains("target 338.12 s"))
        .unwrap_or_else(|| panic!("no result line in {out}"));
    let kappa: f64 = last
        .strip_prefix("kappa = ")
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("unreadable: {last}"));
    let t: f64 = last
        .split(" gives ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("unreadable: {last}"));
    assert!((t - 338.12).abs() <= 0.05, "{last}");
    assert!(
        (kappa - sim_runner::scenario::PAPER_NTSMC_KAPPA).abs() <= 1e-4,
        "bisected {kappa}, shipped {}",
        sim_runner::scenario::PAPER_NTSMC_KAPPA
    );
}

/// Bad input exits with 2, as `airship-sim` does, with the message alone:
/// no backtrace even with RUST_BACKTRACE set (it printed one, and exited 1).
#[test]
fn bad_input_exits_2_without_a_backtrace() {
    let dir = temp_dir("bad");
    let bad = dir.join("bad.ron");
    let text_ok = std::fs::read_to_string(root().join("scenarios/paper.ron")).unwrap();
    std::fs::write(&bad, text_ok.replace("dt_s: 0.001", "dt_s: -0.001")).unwrap();
    let b = bad.display().to_string();
    let out = dir.join("out").display().to_string();
    for args in [
        batch_args(&b, &out, "4"),
        vec!["paper", "--scenario", &b, "--out", &out],
        vec!["kappa", "--scenario", &b],
        batch_args("scenarios/paper.ron", &out, "0"),
        vec!["montecarlo", "--jobs", "100000", "--out", &out],
        vec!["montecarlo", "--shard", "3/2", "--out", &out],
        vec!["montecarlo", "--samples", "2", "--out", "/dev/null"],
        vec!["kappa", "--scenario", "scenarios/helix_gusts.ron"],
    ] {
        let o = xtask()
            .args(&args)
            .env("RUST_BACKTRACE", "1")
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.starts_with("error: "), "{args:?}: {e}");
        assert!(
            !e.contains("backtrace") && !e.contains("Stack"),
            "{args:?}: {e}"
        );
        assert_eq!(e.lines().count(), 1, "{args:?}: one line: {e}");
        assert!(!Path::new(&out).exists(), "{args:?} wrote {out}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `tune` and `verify` refuse bad arguments with exit code 2, the argument
/// named, and nothing written; a small tuning runs through the CLI and
/// prints both sides.
#[test]
fn tune_and_verify_check_their_arguments_before_writing() {
    let dir = temp_dir("tune-verify");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    // `tune --controller ntsmc ARGS --out OUT`.
    let tune = |args: &[&'static str]| -> Vec<&str> {
        let mut v = vec!["tune", "--controller", "ntsmc"];
        v.extend_from_slice(args);
        v.extend(["--out", o]);
        v
    };
    for (args, want) in [
        (tune(&["--param", "kappa=3:1"]), "--param kappa=3:1"),
        (tune(&["--param", "gamma=1:2"]), "Ntsmc has no such gain"),
        (
            tune(&["--param", "kappa=1:3", "--objective", "p95:chattering"]),
            "--objective",
        ),
        (
            tune(&["--param", "kappa=1:3", "--max-diverged", "1.5"]),
            "--max-diverged",
        ),
        (
            tune(&["--param", "kappa=1:3", "--t-end-s", "0"]),
            "--t-end-s",
        ),
        (
            tune(&["--param", "kappa=1:3", "--limit", "p99:peak_force_n"]),
            "--limit",
        ),
        (
            tune(&["--param", "kappa=1:3", "--optimiser", "pso"]),
            "--optimiser",
        ),
        (
            vec!["tune", "--param", "kappa=1:3", "--out", o],
            "--controller",
        ),
        (vec!["verify", "--eps", "2", "--out", o], "--eps"),
        (vec!["verify", "--t-s", "0", "--out", o], "--t-s"),
    ] {
        let r = xtask().args(&args).output().unwrap();
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", text(&r));
        assert!(text(&r).contains(want), "{args:?}: {}", text(&r));
        assert!(!text(&r).contains("backtrace"), "{}", text(&r));
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    let scenario = paper_for(&dir, "2.0");
    let r = xtask()
        .args([
            "tune",
            "--scenario",
            scenario.to_str().unwrap(),
            "--controller",
            "ntsmc",
            "--param",
            "kappa=2:4",
            "--objective",
            "p50:iae",
            "--samples",
            "3",
            "--holdout-samples",
            "3",
            "--max-evals",
            "3",
            "--jobs",
            "2",
            "--out",
            o,
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", text(&r));
    let t = text(&r);
    assert!(
        t.contains("own gains, held out") && t.contains("tuned, held out"),
        "{t}"
    );
    assert!(out.join("tune.json").is_file() && out.join("tuned.ron").is_file());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("tune.json")).unwrap()).unwrap();
    assert_eq!(report["candidates"].as_array().unwrap().len(), 3);
    // The same tuning kept in the scenario's `tuning:` section, with a
    // swarm and a limit: no flags needed; a wrong value there names its
    // line and column.
    let sectioned = |name: &str, params: &str| {
        let text = std::fs::read_to_string(&scenario).unwrap().replacen(
            "    name: \"paper\",",
            &format!(
                "    tuning: (\n        controller: \"ntsmc\",\n        params: [{params}],\n        objective: \"p50:iae\",\n        limits: [\"p50:peak_force_n<=100000\"],\n        optimiser: \"particle-swarm:3\",\n        samples: 3, holdout_samples: 3, max_evals: 6,\n    ),\n    name: \"paper\","
            ),
            1,
        );
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let bad = sectioned("bad-section.ron", "\"kappa=2:4\", \"lambda1_pos=1:2\"");
    let out2 = dir.join("out2");
    let r = xtask()
        .args([
            "tune",
            "--scenario",
            bad.to_str().unwrap(),
            "--out",
            out2.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2), "{}", text(&r));
    let line = std::fs::read_to_string(&bad)
        .unwrap()
        .lines()
        .position(|l| l.contains("lambda1_pos"))
        .unwrap()
        + 1;
    assert!(
        text(&r).contains(&format!("bad-section.ron:{line}:"))
            && text(&r).contains("`tuning.params[1]`"),
        "{}",
        text(&r)
    );
    assert!(!out2.exists());
    let good = sectioned("section.ron", "\"kappa=2:4\"");
    let r = xtask()
        .args([
            "tune",
            "--scenario",
            good.to_str().unwrap(),
            "--out",
            out2.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", text(&r));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out2.join("tune.json")).unwrap()).unwrap();
    assert_eq!(report["candidates"].as_array().unwrap().len(), 6);
    assert_eq!(
        report["spec"]["optimiser"]["particle_swarm"]["particles"],
        3
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--table parquet` writes the Parquet table alone and says so;
/// `cargo xtask journal` prints the binary journal as JSON lines a user
/// can read with jq, in sample order; a bad `--table` exits with 2.
#[test]
fn the_table_flag_and_the_journal_printer() {
    let dir = temp_dir("table");
    let scenario = paper_for(&dir, "1.0");
    let sc = scenario.display().to_string();
    let out = dir.join("out");
    let o = out.display().to_string();
    let mut args = batch_args(&sc, &o, "3");
    args.extend(["--table", "parquet"]);
    let run = xtask().args(&args).output().unwrap();
    assert!(run.status.success(), "{}", text(&run));
    assert!(
        text(&run).contains("samples.parquet, summary.json"),
        "{}",
        text(&run)
    );
    assert!(out.join("samples.parquet").exists() && !out.join("samples.csv").exists());
    let j = xtask().args(["journal", &o]).output().unwrap();
    assert!(j.status.success(), "{}", text(&j));
    let lines: Vec<serde_json::Value> = String::from_utf8(j.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    for (k, l) in lines.iter().enumerate() {
        assert_eq!(l["sample"], k as u64);
        assert_eq!(l["runs"].as_array().unwrap().len(), 3);
        let iae: f64 = l["runs"][0]["metrics"]["iae"]
            .as_str()
            .unwrap()
            .parse()
            .unwrap();
        assert!(iae > 0.0);
    }
    let none = xtask()
        .args(["journal", &dir.display().to_string()])
        .output()
        .unwrap();
    assert!(!none.status.success());
    assert!(text(&none).contains("holds no batch"), "{}", text(&none));
    let mut bad = batch_args(&sc, &o, "3");
    bad.extend(["--table", "xlsx"]);
    let b = xtask().args(&bad).output().unwrap();
    assert_eq!(b.status.code(), Some(2), "{}", text(&b));
    assert!(
        text(&b).contains("auto, csv, parquet or both"),
        "{}",
        text(&b)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
