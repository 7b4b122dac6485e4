//! The `airship-sim` binary run as a user would: the paper comparison and
//! its files, `check`, and bad scenario files.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

fn airship_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_airship-sim"))
        .args(args)
        .current_dir(crate::root())
        .output()
        .expect("airship-sim runs")
}

fn paper_scenario() -> String {
    crate::root()
        .join("scenarios/paper.ron")
        .display()
        .to_string()
}

/// SPEC 8: the numbers of the paper, from the files a user gets.
#[test]
fn run_reproduces_the_paper_and_writes_its_files() {
    let out = crate::temp_dir("paper");
    let o = airship_sim(&["run", &paper_scenario(), "--out", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The printed table compares with the paper.
    assert!(
        stdout.contains("NTSMC") && stdout.contains("338.12"),
        "{stdout}"
    );

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scenario"], "paper");
    let runs = summary["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    for key in [
        "label",
        "controller",
        "outcome",
        "convergence_time_s",
        "axis_convergence_s",
        "iae",
        "ise",
        "peak_tau",
        "control_energy",
        "chattering",
        "guard_activations",
        "steps",
        "wall_s",
    ] {
        assert!(runs.iter().all(|r| r.get(key).is_some()), "missing {key}");
    }
    let by_label = |l: &str| runs.iter().find(|r| r["label"] == l).unwrap();
    // The README's figures, pinned to the digits it prints: TS-NTSMC
    // 19.625 s and 29.489 s (within 0.005 s), NTSMC 338.11 s (within 0.1 s;
    // a kappa off by 2e-4 moves it by 0.1 s).
    for (label, t_s, readme) in [("ts-ntsmc-20", 20.0, 19.625), ("ts-ntsmc-30", 30.0, 29.489)] {
        let r = by_label(label);
        assert_eq!(r["outcome"], "completed");
        let t = r["convergence_time_s"].as_f64().unwrap();
        assert!(
            (t - readme).abs() <= 0.005,
            "{label}: converged at {t} s, the README says {readme} s"
        );
        assert!(t <= t_s, "{label}: converged at {t} s, after t_s = {t_s} s");
        assert_eq!(r["steps"], 400_000);
    }
    let t = by_label("ntsmc")["convergence_time_s"].as_f64().unwrap();
    assert!(
        (t - 338.11).abs() <= 0.1,
        "NTSMC converged at {t} s, the README says 338.11 s"
    );
    assert_eq!(summary["code_version"], sim_runner::CODE_VERSION);
    assert_eq!(
        summary["scenario_hash"],
        sim_runner::Scenario::paper().hash()
    );

    // trace.csv: the documented header, one row per 0.05 s.
    for label in ["ntsmc", "ts-ntsmc-20", "ts-ntsmc-30"] {
        let text = std::fs::read_to_string(out.join(label).join("trace.csv")).unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        assert!(
            header.starts_with(
                "t_s,x,y,z,roll,pitch,yaw,x_d,y_d,z_d,roll_d,pitch_d,yaw_d,e_x,e_y,e_z,"
            )
        );
        assert!(header.ends_with("s6,u1,u2,u3,u4,u5,u6,tau1,tau2,tau3,tau4,tau5,tau6"));
        let rows: Vec<&str> = lines.collect();
        // Every 0.05 s from 0, and the final state at 400 s.
        assert_eq!(rows.len(), 8001, "{label}");
        assert!(rows.iter().all(|r| r.split(',').count() == 37));
        let first: Vec<f64> = rows[0].split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(&first[..7], &[0.0, 50.0, -50.0, 10.0, 0.01, 0.01, 0.01]);
        let last: Vec<f64> = rows[8000].split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(last[0], 400.0, "{label}");
    }
    for fig in [
        "trajectory_xy",
        "tracking_errors",
        "tracking_errors_70s",
        "sliding_s1_s3",
        "sliding_s4_s6",
    ] {
        for ext in ["svg", "png"] {
            let p = out.join(format!("{fig}.{ext}"));
            assert!(
                std::fs::metadata(&p)
                    .map(|m| m.len() > 1000)
                    .unwrap_or(false),
                "{}",
                p.display()
            );
        }
    }
    // No temporary files are left behind.
    let leftovers: Vec<_> = walk(&out)
        .into_iter()
        .filter(|p| p.to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

#[test]
fn check_accepts_every_shipped_scenario() {
    for e in std::fs::read_dir(crate::root().join("scenarios")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "ron") {
            let o = airship_sim(&["check", p.to_str().unwrap()]);
            assert!(
                o.status.success(),
                "{}: {}",
                p.display(),
                String::from_utf8_lossy(&o.stderr)
            );
            assert!(String::from_utf8_lossy(&o.stdout).contains("ok"));
        }
    }
}

/// A bad file: exit code 2, a message with the file position and the field,
/// no panic, nothing written to the output folder.
fn assert_rejected(
    name: &str,
    edit: impl Fn(&str) -> String,
    expect: &[&str],
    line: Option<usize>,
) {
    let dir = crate::temp_dir(&format!("bad-{name}"));
    let text = std::fs::read_to_string(crate::root().join("scenarios/paper.ron")).unwrap();
    let bad = edit(&text);
    assert_ne!(bad, text, "{name}: the edit changed nothing");
    let file = dir.join(format!("{name}.ron"));
    std::fs::write(&file, &bad).unwrap();
    let out = dir.join("out");
    for args in [
        vec![
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        vec!["check", file.to_str().unwrap()],
    ] {
        let o = airship_sim(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(
            stderr.contains(&format!("{name}.ron:")),
            "{name}: no file position in: {stderr}"
        );
        for e in expect {
            assert!(stderr.contains(e), "{name}: `{e}` not in: {stderr}");
        }
        if let Some(l) = line {
            assert!(
                stderr.contains(&format!("{name}.ron:{l}:")),
                "{name}: expected line {l} in: {stderr}"
            );
        }
    }
    assert!(!out.exists(), "{name}: the output folder was created");
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).expect(needle) + 1
}

#[test]
fn bad_scenarios_are_rejected_with_position_and_field() {
    let text = std::fs::read_to_string(crate::root().join("scenarios/paper.ron")).unwrap();
    assert_rejected(
        "unknown_field",
        |t| t.replace("t_end_s: 400.0,", "t_end_s: 400.0, dt_ms: 1.0,"),
        &["dt_ms"],
        Some(line_of(&text, "t_end_s: 400.0")),
    );
    assert_rejected(
        "missing_field",
        |t| t.replace("t_end_s: 400.0, ", ""),
        &["t_end_s"],
        None,
    );
    assert_rejected(
        "negative_dt",
        |t| t.replace("dt_s: 0.001", "dt_s: -0.001"),
        &["sim.dt_s", "-0.001"],
        Some(line_of(&text, "dt_s: 0.001")),
    );
    assert_rejected(
        "zero_t_s",
        |t| t.replacen("t_s: 30.0", "t_s: 0.0", 1),
        &["controllers[2].law.t_s", "> 0"],
        Some(line_of(&text, "t_s: 30.0")),
    );
    assert_rejected(
        "a_over_b",
        |t| t.replace("a: 5, b: 3", "a: 7, b: 3"),
        &["controllers[0].law.a/b"],
        Some(line_of(&text, "a: 5, b: 3")),
    );
    assert_rejected(
        "nan_mass",
        |t| t.replace("m_kg: 9.5", "m_kg: NaN"),
        &["airship.m_kg", "NaN"],
        Some(line_of(&text, "m_kg: 9.5")),
    );
    assert_rejected(
        "negative_added_mass",
        |t| t.replace("m_v_kg: 7.5", "m_v_kg: -7.5"),
        &["airship.m_v_kg"],
        Some(line_of(&text, "m_v_kg: 7.5")),
    );
    assert_rejected(
        "file_label",
        |t| t.replace("label: \"ts-ntsmc-30\"", "label: \"summary.json\""),
        &["controllers[2].label", "output folder"],
        Some(line_of(&text, "label: \"ts-ntsmc-30\"")),
    );
    assert_rejected(
        "syntax",
        |t| t.replace("kappa: 2.7876)", "kappa: 2.7876"),
        &[],
        None,
    );
    assert_rejected(
        "nan_lambda",
        |t| t.replacen("lambda2: (0.001,", "lambda2: (NaN,", 1),
        &["controllers[1].law.lambda2[0]"],
        None,
    );
}

#[test]
fn a_failed_run_keeps_earlier_results() {
    // A good run, then a bad file into the same folder: the old files stay intact.
    let dir = crate::temp_dir("keep");
    let text = std::fs::read_to_string(crate::root().join("scenarios/paper.ron"))
        .unwrap()
        .replace("t_end_s: 400.0", "t_end_s: 1.0");
    let good = dir.join("short.ron");
    std::fs::write(&good, &text).unwrap();
    let out = dir.join("out");
    let o = airship_sim(&[
        "run",
        good.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
    ]);
    assert!(o.status.success());
    let before = std::fs::read(out.join("summary.json")).unwrap();
    let bad = dir.join("bad.ron");
    std::fs::write(&bad, text.replace("dt_s: 0.001", "dt_s: 0.0")).unwrap();
    let o = airship_sim(&["run", bad.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
}

/// The paper's scenario on a thruster layout written as the README shows
/// it (implicit `Some`): the run says, per controller, that the demand
/// was not met, and `summary.json` carries the actuators' record.
#[test]
fn run_with_thrusters_reports_what_the_actuators_did() {
    let dir = crate::temp_dir("thrusters");
    let text = std::fs::read_to_string(paper_scenario())
        .unwrap()
        .replace("t_end_s: 400.0", "t_end_s: 5.0")
        .replace(
            "    sim: (t_end_s",
            r#"    actuators: Thrusters(
        thrusters: [
            (name: "port", position_m: (0.0, -1.0, 0.0), direction: (1.0, 0.0, 0.0), min_n: 0.0, max_n: 4.0, lag_s: 0.1),
            (name: "starboard", position_m: (0.0, 1.0, 0.0), direction: (1.0, 0.0, 0.0), min_n: 0.0, max_n: 4.0, lag_s: 0.1),
            (name: "bow", position_m: (2.0, 0.0, 0.0), direction: (0.0, 1.0, 0.0), min_n: -2.0, max_n: 2.0),
            (name: "stern", position_m: (-2.0, 0.0, 0.0), direction: (0.0, 1.0, 0.0), min_n: -2.0, max_n: 2.0),
            (name: "fore_lift", position_m: (1.5, 0.0, 0.0), direction: (0.0, 0.0, 1.0), min_n: -2.0, max_n: 2.0),
            (name: "aft_lift", position_m: (-1.5, 0.0, 0.0), direction: (0.0, 0.0, 1.0), min_n: -2.0, max_n: 2.0),
        ],
        axis_weights: (x_n: 1.0, y_n: 1.0, z_n: 1.0, roll_n_m: 0.0, pitch_n_m: 1.0, yaw_n_m: 1.0),
    ),
    sim: (t_end_s"#,
        );
    let scenario = dir.join("thrusters.ron");
    std::fs::write(&scenario, text).unwrap();
    let out = dir.join("out");
    let o = airship_sim(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("short of the demand"), "{stdout}");
    assert!(
        stdout.contains("the layout cannot act on: roll_n_m"),
        "{stdout}"
    );
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for run in summary["runs"].as_array().unwrap() {
        let a = &run["actuators"];
        let channels = a["channels"].as_array().unwrap();
        assert_eq!(channels.len(), 6, "{a}");
        for c in channels {
            let (lo, hi) = (c["min"].as_f64().unwrap(), c["max"].as_f64().unwrap());
            assert!(
                c["least"].as_f64().unwrap() >= lo && c["greatest"].as_f64().unwrap() <= hi,
                "{c}"
            );
        }
        assert!(
            a["peak_demanded"]["yaw_n_m"].as_f64().unwrap()
                > a["peak_achieved"]["yaw_n_m"].as_f64().unwrap()
        );
        // trace.csv gains the achieved wrench and each thrust, and they
        // agree: tau_a = B y row by row (interval means of a linear map),
        // every thrust within its range; the figure of the thrusts is there.
        let label = run["label"].as_str().unwrap();
        let dir = out.join(label);
        let mut rdr = csv::Reader::from_path(dir.join("trace.csv")).unwrap();
        let header: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
        let names = ["port", "starboard", "bow", "stern", "fore_lift", "aft_lift"];
        let want: Vec<String> = (1..=6)
            .map(|i| format!("tau_a{i}"))
            .chain(names.iter().map(|n| format!("thrust_{n}")))
            .collect();
        assert_eq!(header[37..], want[..], "{header:?}");
        let ranges = [
            (0.0, 4.0),
            (0.0, 4.0),
            (-2.0, 2.0),
            (-2.0, 2.0),
            (-2.0, 2.0),
            (-2.0, 2.0),
        ];
        let (mut rows, mut busiest) = (0, 0.0f64);
        for rec in rdr.records() {
            let v: Vec<f64> = rec.unwrap().iter().map(|x| x.parse().unwrap()).collect();
            let (tau_a, f) = (&v[37..43], &v[43..49]);
            for (j, (lo, hi)) in ranges.iter().enumerate() {
                assert!(
                    f[j] >= lo - 1e-12 && f[j] <= hi + 1e-12,
                    "{} = {}",
                    names[j],
                    f[j]
                );
            }
            // x: port + starboard; y: bow + stern; z: the lifts; pitch:
            // -1.5 fore + 1.5 aft (M = z F_x - x F_z); yaw: -1 * port
            // (y = -1 m) ... N = x F_y - y F_x.
            let b = [
                f[0] + f[1],
                f[2] + f[3],
                f[4] + f[5],
                0.0,
                -1.5 * f[4] + 1.5 * f[5],
                f[0] - f[1] + 2.0 * f[2] - 2.0 * f[3],
            ];
            for i in 0..6 {
                assert!(
                    (tau_a[i] - b[i]).abs() < 1e-9 * (1.0 + b[i].abs()),
                    "axis {i}: {} vs {}",
                    tau_a[i],
                    b[i]
                );
            }
            rows += 1;
            busiest = f.iter().fold(busiest, |m, x| m.max(x.abs()));
        }
        assert!(rows > 50, "{rows} rows");
        // The saturated paper run drives some thruster to its limit.
        assert!(busiest > 1.9, "the thrusts were recorded: {busiest}");
        assert!(dir.join("actuators.svg").is_file() && dir.join("actuators.png").is_file());
    }
    // Ideal actuators add no columns and no figure (the paper's traces).
    let ideal = dir.join("ideal");
    let short = dir.join("short.ron");
    std::fs::write(
        &short,
        std::fs::read_to_string(paper_scenario())
            .unwrap()
            .replace("t_end_s: 400.0", "t_end_s: 1.0"),
    )
    .unwrap();
    let o = airship_sim(&[
        "run",
        short.to_str().unwrap(),
        "--out",
        ideal.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let mut rdr = csv::Reader::from_path(ideal.join("ntsmc").join("trace.csv")).unwrap();
    assert_eq!(rdr.headers().unwrap().len(), 37);
    assert!(
        ideal.join("trajectory_xy.svg").is_file(),
        "the figures were drawn"
    );
    assert!(!ideal.join("ntsmc").join("actuators.svg").exists());
}
