//! `airship-sim validate`: logged flights replayed on scenarios' airships,
//! run as a user runs it.

use crate::common::{airship_sim, root, s, stderr, temp_dir, tree};

fn flight(n: u32) -> String {
    root()
        .join(format!("data/rgblimp/data_{n}.csv.gz"))
        .display()
        .to_string()
}

#[test]
fn validate_replays_flights_on_two_scenarios_side_by_side() {
    let dir = temp_dir("validate");
    // A second model: the RGBlimp 10 % heavier.
    let text = std::fs::read_to_string(root().join("scenarios/rgblimp.ron")).unwrap();
    let heavy = dir.join("heavy.ron");
    std::fs::write(
        &heavy,
        text.replacen("m_kg: 0.15889", "m_kg: 0.174779", 1)
            .replacen("name: \"rgblimp\"", "name: \"heavy\"", 1),
    )
    .unwrap();
    let out = dir.join("out");
    let o = airship_sim(&[
        "validate",
        "scenarios/rgblimp.ron",
        s(&heavy),
        "--logs",
        &flight(24),
        &flight(124),
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("rgblimp") && stdout.contains("heavy"),
        "{stdout}"
    );
    assert_eq!(
        tree(&out),
        [
            "validate-growth.png",
            "validate-growth.svg",
            "validate-tracks.png",
            "validate-tracks.svg",
            "validate.csv",
            "validate.json",
        ]
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("validate.json")).unwrap()).unwrap();
    assert_eq!(json["flights"], serde_json::json!(["data_24", "data_124"]));
    assert_eq!(json["models"].as_array().unwrap().len(), 2);
    let summary = &json["models"][0]["summary"];
    assert_eq!(summary["flights"], 2);
    // data_124 lasts 8 s: nothing at 10 s from its start.
    assert!(json["models"][0]["flights"][1]["from_start"]["at"][2]["position_m"].is_null());
    let mut csv = csv::Reader::from_path(out.join("validate.csv")).unwrap();
    let header: Vec<String> = csv.headers().unwrap().iter().map(str::to_string).collect();
    assert_eq!(header, identification_columns());
    let rows: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    let keys: Vec<(String, String)> = rows
        .iter()
        .map(|r| (r[0].to_string(), r[1].to_string()))
        .collect();
    let want: Vec<(String, String)> = ["rgblimp", "heavy"]
        .iter()
        .flat_map(|m| ["data_24", "data_124", "all"].map(|f| (m.to_string(), f.to_string())))
        .collect();
    assert_eq!(keys, want);
    // The CSV's averages are the JSON's.
    let mean: f64 = rows[2][3].parse().unwrap();
    assert_eq!(mean, summary["mean_position_m"].as_f64().unwrap());
}

fn identification_columns() -> Vec<String> {
    [
        "model",
        "flight",
        "duration_s",
        "mean_position_m",
        "final_position_m",
        "position_at_1s_m",
        "position_at_5s_m",
        "position_at_10s_m",
        "prediction_1s_m",
        "prediction_5s_m",
        "prediction_10s_m",
        "mean_attitude_rad",
        "final_attitude_rad",
        "prediction_1s_rad",
        "prediction_5s_rad",
        "prediction_10s_rad",
    ]
    .map(str::to_string)
    .to_vec()
}

#[test]
fn a_bad_log_is_refused_with_its_row_and_column_and_nothing_is_written() {
    let dir = temp_dir("validate-bad");
    let log = dir.join("bad.csv");
    std::fs::write(
        &log,
        "t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,thrust_left_n,thrust_right_n\n\
         0,0,0,-1,0,0,0,0.01,0.02\n\
         0.1,0,0,-1,0,0,0,0.01,0.02\n\
         0.1,0,0,-1,0,0,0,0.01,0.02\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = airship_sim(&[
        "validate",
        "scenarios/rgblimp.ron",
        "--logs",
        s(&log),
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("bad.csv, row 4, column `t_s`"), "{e}");
    assert!(!out.exists());
    // A thrust log on a scenario without thrusters.
    let o = airship_sim(&[
        "validate",
        "scenarios/paper.ron",
        "--logs",
        &flight(4),
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no Thrusters layout"), "{}", stderr(&o));
    assert!(!out.exists());
    // A bad argument.
    let o = airship_sim(&[
        "validate",
        "scenarios/rgblimp.ron",
        "--logs",
        &flight(4),
        "--out",
        s(&out),
        "--restart-every-s",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--restart-every"), "{}", stderr(&o));
}

/// `airship-sim identify` as a user runs it: two training flights, one
/// held out, a few parameters; every output written, the identified
/// scenario flown by its law, and a bad `--fit` refused with nothing
/// written.
#[test]
fn identify_fits_writes_and_the_identified_scenario_flies() {
    let dir = temp_dir("identify");
    let out = dir.join("out");
    let o = airship_sim(&[
        "identify",
        "scenarios/rgblimp.ron",
        "--train",
        &flight(21),
        &flight(22),
        "--test",
        &flight(24),
        "--fit",
        "buoyancy_ratio=0.9..1.0,aero.drag[0],aero.lift[0],aero.rate_moment_n_m_s[2]",
        "--windows-s",
        "3",
        "--max-iterations",
        "4",
        "--out",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("buoyancy_ratio") && stdout.contains("rgblimp-identified"),
        "{stdout}"
    );
    assert_eq!(
        tree(&out),
        [
            "identified.ron",
            "identify.csv",
            "identify.json",
            "validate-growth.png",
            "validate-growth.svg",
            "validate-tracks.png",
            "validate-tracks.svg",
            "validate.csv",
            "validate.json",
        ]
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("identify.json")).unwrap()).unwrap();
    let params = json["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 4);
    assert_eq!(params[0]["name"], "buoyancy_ratio");
    assert_eq!(params[0]["bounds"], serde_json::json!([0.9, 1.0]));
    assert_eq!(json["validation"].as_array().unwrap().len(), 2);
    assert!(!json["output_error"].as_array().unwrap().is_empty());
    // identified.ron carries the identified values, and flies.
    let ron_text = std::fs::read_to_string(out.join("identified.ron")).unwrap();
    let beta = params[0]["value"].as_f64().unwrap();
    assert!(
        ron_text.contains(&format!("buoyancy_ratio: {beta}")),
        "{ron_text}"
    );
    let run = dir.join("run");
    let o = airship_sim(&[
        "run",
        s(&out.join("identified.ron")),
        "--out",
        s(&run),
        "--no-plots",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(run.join("summary.json").exists(), "{:?}", tree(&run));
    // A parameter that does not exist: exit 2, the argument named, nothing
    // written.
    let bad = dir.join("bad");
    let o = airship_sim(&[
        "identify",
        "scenarios/rgblimp.ron",
        "--train",
        &flight(21),
        "--fit",
        "m_kgg",
        "--out",
        s(&bad),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--fit m_kgg") && stderr(&o).contains("not a parameter"),
        "{}",
        stderr(&o)
    );
    assert!(!bad.exists());
}
