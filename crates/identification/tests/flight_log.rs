//! The flight-log format: what it accepts, what it refuses (naming the
//! file, row and column), how it splits at gaps, and a replay of a log
//! simulated from a known airship.

use std::path::{Path, PathBuf};

use airship_model::{Airship, AirshipParams, State, Vec6};
use closed_loop::rk4_step;
use identification::drift::{DriftConfig, flight_drift, velocities};
use identification::{FlightLog, IdentifyError, Inputs, Model};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("identification-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = temp(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A 20 s flight of the paper's airship under a slowly varying wrench,
/// logged at 10 Hz (the truth integrated at 100 Hz).
fn simulated(airship: &Airship) -> (Vec<f64>, Vec<State>, Vec<Vec6>) {
    let mut x = State {
        eta: [0.0, 0.0, 10.0, 0.0, 0.0, 0.2],
        nu: [2.0, 0.1, 0.0, 0.0, 0.0, 0.01],
    };
    let (mut t, mut s, mut tau) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..=200 {
        let time = k as f64 * 0.1;
        let u: Vec6 = [
            5.0 * (0.3 * time).sin(),
            2.0 * (0.2 * time).cos(),
            0.5,
            0.0,
            1.0 * (0.1 * time).sin(),
            3.0 * (0.25 * time).sin(),
        ];
        t.push(time);
        s.push(x);
        tau.push(u);
        for _ in 0..10 {
            x = rk4_step(airship, &x, &u, 0.01).unwrap();
        }
    }
    (t, s, tau)
}

fn log_of(path: &Path, t: &[f64], s: &[State], tau: &[Vec6], with_nu: bool) -> FlightLog {
    FlightLog::from_columns(
        path,
        t.to_vec(),
        s.iter().map(|x| x.eta).collect(),
        with_nu.then(|| s.iter().map(|x| x.nu).collect()),
        Inputs::Wrench(tau.to_vec()),
    )
    .unwrap()
}

#[test]
fn a_log_round_trips_through_its_csv_bit_for_bit() {
    let a = Airship::paper();
    let (t, s, tau) = simulated(&a);
    let p = temp("round.csv");
    let log = log_of(&p, &t, &s, &tau, true);
    std::fs::write(&p, log.to_csv()).unwrap();
    let back = FlightLog::read(&p).unwrap();
    assert_eq!(back, log);
    assert_eq!(back.segments, vec![0..201]);
    assert_eq!(back.name, "round");
}

#[test]
fn the_true_airship_replays_its_own_log_and_a_wrong_one_drifts() {
    let truth = Airship::paper();
    let (t, s, tau) = simulated(&truth);
    let log = log_of(Path::new("sim.csv"), &t, &s, &tau, true);
    let cfg = DriftConfig {
        substeps: 10,
        ..DriftConfig::default()
    };
    let d = flight_drift(&truth, &log, &tau, &cfg);
    // The truth's RK4 steps (to the rounding of 0.1 s / 10).
    assert!(
        d.from_start.final_position_m < 1e-9,
        "{}",
        d.from_start.final_position_m
    );
    assert_eq!(
        d.from_start.at.iter().map(|a| a.count).collect::<Vec<_>>(),
        [1, 1, 1]
    );
    assert_eq!(d.prediction[2].count, 11, "restarts at 0..10 s reach 10 s");
    let heavy = Airship::new(AirshipParams {
        m_kg: 9.5 * 1.2,
        ..AirshipParams::paper()
    })
    .unwrap();
    let w = flight_drift(&heavy, &log, &tau, &cfg);
    assert!(
        w.from_start.final_position_m > 0.5,
        "{}",
        w.from_start.final_position_m
    );
    // Errors grow with the horizon.
    let p: Vec<f64> = w.prediction.iter().map(|a| a.position_m.unwrap()).collect();
    assert!(p[0] < p[1] && p[1] < p[2], "{p:?}");
}

#[test]
fn a_missing_velocity_is_estimated_from_the_pose() {
    let a = Airship::paper();
    let (t, s, tau) = simulated(&a);
    let log = log_of(Path::new("pose-only.csv"), &t, &s, &tau, false);
    let nu = velocities(&log);
    // Central differences at 10 Hz: second order in the step inside, first
    // at the ends.
    let (mut worst, mut sum) = (0.0f64, 0.0);
    for k in 1..t.len() - 1 {
        for i in 0..6 {
            let err = (nu[k][i] - s[k].nu[i]).abs();
            worst = worst.max(err);
            sum += err;
        }
    }
    let mean = sum / (6 * (t.len() - 2)) as f64;
    assert!(worst < 1e-2 && mean < 1e-3, "worst {worst}, mean {mean}");
}

#[test]
fn a_gap_splits_the_log_and_a_lone_row_is_dropped() {
    let mut text = String::from(
        "t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,tau_x_n,tau_y_n,tau_z_n,tau_k_n_m,tau_m_n_m,tau_n_n_m\n",
    );
    for t in [0.0, 0.1, 0.2, 0.3, 1.0, 1.1, 1.2, 2.5] {
        text.push_str(&format!("{t},0,0,10,0,0,0,0,0,0,0,0,0\n"));
    }
    let log = FlightLog::read(&write("gap.csv", &text)).unwrap();
    assert_eq!(log.segments, vec![0..4, 4..7]);
}

fn refused(name: &str, text: &str) -> (Option<usize>, Option<String>, String) {
    let path = write(name, text);
    match FlightLog::read(&path) {
        Err(IdentifyError::Log {
            path: p,
            row,
            column,
            reason,
        }) => {
            assert_eq!(p, path);
            let msg = IdentifyError::Log {
                path: p,
                row,
                column: column.clone(),
                reason: reason.clone(),
            }
            .to_string();
            assert!(msg.contains(name), "{msg}");
            (row, column, reason)
        }
        other => panic!("{name}: {other:?}"),
    }
}

const HEADER: &str = "t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,thrust_left_n,thrust_right_n\n";

#[test]
fn bad_logs_are_refused_with_their_row_and_column() {
    let ok_row = |t: f64| format!("{t},0,0,-1,0,0,0,0.01,0.02\n");
    let rows = |ts: &[f64]| ts.iter().map(|&t| ok_row(t)).collect::<String>();
    let (row, col, why) = refused("repeat.csv", &format!("{HEADER}{}", rows(&[0.0, 0.1, 0.1])));
    assert_eq!((row, col.as_deref()), (Some(4), Some("t_s")));
    assert!(why.contains("strictly increase"), "{why}");
    let (row, _, _) = refused("back.csv", &format!("{HEADER}{}", rows(&[0.0, 0.2, 0.1])));
    assert_eq!(row, Some(4));
    let nan = format!(
        "{HEADER}{}0.2,0,NaN,-1,0,0,0,0.01,0.02\n",
        rows(&[0.0, 0.1])
    );
    let (row, col, _) = refused("nan.csv", &nan);
    assert_eq!((row, col.as_deref()), (Some(4), Some("y_m")));
    let text = format!("{HEADER}{}0.2,0,0,-1,0,0,0,abc,0.02\n", rows(&[0.0, 0.1]));
    let (row, col, why) = refused("text.csv", &text);
    assert_eq!((row, col.as_deref()), (Some(4), Some("thrust_left_n")));
    assert!(why.contains("`abc`"), "{why}");
    let no_pitch = HEADER.replace("pitch_rad,", "");
    let body = rows(&[0.0, 0.1]).replace("0,0,-1,0,0,0,", "0,0,-1,0,0,");
    let (row, col, why) = refused("missing.csv", &format!("{no_pitch}{body}"));
    assert_eq!((row, col.as_deref()), (Some(1), Some("pitch_rad")));
    assert!(why.contains("missing"), "{why}");
    let typo = HEADER.replace("thrust_right_n", "thrust_right");
    let (_, col, why) = refused("typo.csv", &format!("{typo}{}", rows(&[0.0, 0.1])));
    assert_eq!(col.as_deref(), Some("thrust_right"));
    assert!(why.contains("not a column"), "{why}");
    let partial = HEADER.replace("thrust_left_n,thrust_right_n", "u_m_s,thrust_right_n");
    let (_, col, why) = refused("partial.csv", &format!("{partial}{}", rows(&[0.0, 0.1])));
    assert_eq!(col.as_deref(), Some("v_m_s"));
    assert!(why.contains("all together"), "{why}");
    let none = "t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad\n0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0\n";
    let (_, _, why) = refused("noinput.csv", none);
    assert!(why.contains("no inputs"), "{why}");
    let (row, _, why) = refused(
        "short.csv",
        &format!("{HEADER}0,0,0,-1,0,0,0,0.01\n0.1,0,0,-1,0,0,0,0,0\n"),
    );
    assert_eq!(row, Some(2));
    assert!(why.contains("fields"), "{why}");
    let (_, _, why) = refused("one.csv", &format!("{HEADER}{}", rows(&[0.0])));
    assert!(why.contains("at least two"), "{why}");
    let twice = HEADER.replace("y_m", "x_m");
    let (row, col, _) = refused("twice.csv", &format!("{twice}{}", rows(&[0.0, 0.1])));
    assert_eq!((row, col.as_deref()), (Some(1), Some("x_m")));
    // A file that is not there.
    assert!(matches!(
        FlightLog::read(&temp("absent.csv")),
        Err(IdentifyError::Io { .. })
    ));
}

#[test]
fn thrusts_must_match_the_scenario_layout() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let model = Model::from_scenario(&root.join("scenarios/rgblimp.ron")).unwrap();
    let rows = "0,0,0,-1,0,0,0,0.01,0.02\n0.1,0,0,-1,0,0,0,0.01,0.02\n";
    let ok = FlightLog::read(&write("layout.csv", &format!("{HEADER}{rows}"))).unwrap();
    let tau = model.wrenches(&ok).unwrap();
    // The RGBlimp's propellers: surge Fl + Fr, pitch (Fl + Fr) rb_z, yaw (Fl - Fr) d.
    let expect = [0.03, 0.0, 0.0, 0.0, 0.03 * 0.238, (0.01 - 0.02) * 0.15];
    for i in 0..6 {
        assert!(
            (tau[0][i] - expect[i]).abs() < 1e-15,
            "axis {i}: {:?}",
            tau[0]
        );
    }
    let other = HEADER.replace("thrust_right_n", "thrust_tail_n");
    let log = FlightLog::read(&write("tail.csv", &format!("{other}{rows}"))).unwrap();
    let e = model.wrenches(&log).unwrap_err().to_string();
    assert!(
        e.contains("thrust_tail_n") && e.contains("left, right"),
        "{e}"
    );
    let one = "t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,thrust_left_n\n0,0,0,-1,0,0,0,0.01\n0.1,0,0,-1,0,0,0,0.01\n";
    let log = FlightLog::read(&write("left-only.csv", one)).unwrap();
    let e = model.wrenches(&log).unwrap_err().to_string();
    assert!(e.contains("thrust_right_n"), "{e}");
    // The paper's scenario has no layout to map thrusts.
    let paper = Model::from_scenario(&root.join("scenarios/paper.ron")).unwrap();
    let e = paper.wrenches(&ok).unwrap_err().to_string();
    assert!(e.contains("no Thrusters layout"), "{e}");
}

/// A Parquet file of double columns.
fn write_parquet(path: &Path, header: &[&str], rows: &[Vec<f64>]) {
    use parquet::basic::{Repetition, Type as Physical};
    use parquet::data_type::DoubleType;
    use parquet::file::properties::WriterProperties;
    use parquet::file::writer::SerializedFileWriter;
    use parquet::schema::types::Type;
    use std::sync::Arc;
    let fields = header
        .iter()
        .map(|h| {
            Arc::new(
                Type::primitive_type_builder(h, Physical::DOUBLE)
                    .with_repetition(Repetition::REQUIRED)
                    .build()
                    .unwrap(),
            )
        })
        .collect();
    let schema = Arc::new(
        Type::group_type_builder("log")
            .with_fields(fields)
            .build()
            .unwrap(),
    );
    let file = std::fs::File::create(path).unwrap();
    let props = Arc::new(WriterProperties::builder().build());
    let mut w = SerializedFileWriter::new(file, schema, props).unwrap();
    let mut group = w.next_row_group().unwrap();
    let mut j = 0;
    while let Some(mut col) = group.next_column().unwrap() {
        let values: Vec<f64> = rows.iter().map(|r| r[j]).collect();
        col.typed::<DoubleType>()
            .write_batch(&values, None, None)
            .unwrap();
        col.close().unwrap();
        j += 1;
    }
    group.close().unwrap();
    w.close().unwrap();
}

#[test]
fn a_parquet_log_reads_as_its_csv() {
    let a = Airship::paper();
    let (t, s, tau) = simulated(&a);
    let csv_path = temp("pq.csv");
    let log = log_of(&csv_path, &t, &s, &tau, true);
    std::fs::write(&csv_path, log.to_csv()).unwrap();
    let text = log.to_csv();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let pq = temp("pq.parquet");
    write_parquet(&pq, &header, &rows);
    let from_pq = FlightLog::read(&pq).unwrap();
    let from_csv = FlightLog::read(&csv_path).unwrap();
    assert_eq!(from_pq.eta, from_csv.eta);
    assert_eq!(from_pq.nu, from_csv.nu);
    assert_eq!(from_pq.inputs, from_csv.inputs);
    assert_eq!(from_pq.t_s, from_csv.t_s);
    assert_eq!(from_pq.name, "pq");
    // A NaN in record 3 is row 4, as in the CSV form.
    let mut bad = rows.clone();
    bad[2][2] = f64::NAN;
    let pq_bad = temp("pq-bad.parquet");
    write_parquet(&pq_bad, &header, &bad);
    match FlightLog::read(&pq_bad) {
        Err(IdentifyError::Log { row, column, .. }) => {
            assert_eq!((row, column.as_deref()), (Some(4), Some("y_m")));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_replay_that_leaves_the_envelope_stops_and_says_why() {
    let a = Airship::paper();
    let x0 = State {
        eta: [0.0, 0.0, 10.0, 0.0, 0.0, 0.0],
        nu: [0.0; 6],
    };
    let t: Vec<f64> = (0..10).map(|k| k as f64 * 0.1).collect();
    // A wrench no airship survives: the state overflows within a step.
    let tau = vec![[1e306, 0.0, 0.0, 0.0, 1e306, 0.0]; 10];
    let r = closed_loop::replay(&a, &x0, &t, &tau, 1);
    assert!(r.stopped.is_some(), "{:?}", r.states.last());
    assert!(r.states.iter().all(|s| s.first_non_finite().is_none()));
    assert!(r.states.len() < t.len());
    let log = log_of(Path::new("wild.csv"), &t, &vec![x0; 10], &tau, true);
    let d = flight_drift(&a, &log, &tau, &DriftConfig::default());
    let why = d.stopped.expect("the drift reports the stop");
    assert!(why.contains("at t = "), "{why}");
}
