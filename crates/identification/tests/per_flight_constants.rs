//! Per-flight constants beside a log (`<name>.constants.csv`): read and
//! refused with their row and column, applied where the flight is replayed
//! and fitted (the thruster layout too), and never confused with what is
//! fitted. Two flights of one airship whose CG was moved between them are
//! identified back only when the move is given.

use std::path::{Path, PathBuf};

use airship_model::{Airship, AirshipParams, Vec6};
use identification::equation_error::{self, EquationErrorConfig, Rows};
use identification::fit_params::{named, resolve};
use identification::flight_log::{constants_path, read_constants};
use identification::output_error::{Flight, OutputErrorConfig, Problem};
use identification::{FlightLog, IdentifyConfig, IdentifyError, Inputs, Model, identify};
use sim_runner::Scenario;

mod common;
use common::{multisine_log, root, specs, truth};

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("identification-constants-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A noise-free multisine log of `airship`.
fn flown(airship: &Airship, name: &str, phase: f64) -> FlightLog {
    multisine_log(airship, name, [8.0, 15.0, 4.0, 1.0, 2.0, 15.0], phase)
}

/// Written to `dir`, with `constants` beside it, and read back as a user's
/// log would be.
fn on_disk(log: &FlightLog, name: &str, constants: Option<&str>) -> FlightLog {
    let path = dir().join(format!("{name}.csv"));
    std::fs::write(&path, log.to_csv()).unwrap();
    let side = constants_path(&path);
    match constants {
        Some(text) => std::fs::write(&side, text).unwrap(),
        None => {
            let _ = std::fs::remove_file(&side);
        }
    }
    FlightLog::read(&path).unwrap()
}

const FITTED: [&str; 9] = [
    "m_u_kg",
    "m_v_kg",
    "m_w_kg",
    "i_x_kg_m2",
    "i_y_kg_m2",
    "i_z_kg_m2",
    "damping.linear[0]",
    "damping.linear[3]",
    "damping.linear[4]",
];

/// The CG of the second flight was 0.3 m lower (a gondola let down). Given
/// beside its log, the equation error finds every fitted parameter within
/// 5 % of the truth and the truth replays both flights exactly; left out,
/// the same fit loses an added mass and an inertia, and the truth no
/// longer replays the second flight.
#[test]
fn a_moved_cg_given_beside_its_log_is_identified_through() {
    let truth = truth();
    let mut lowered = truth;
    lowered.z_g_m = 0.3;
    let a = flown(&Airship::new(truth).unwrap(), "level", 0.0);
    let b = flown(&Airship::new(lowered).unwrap(), "lowered", 0.7);
    let a = on_disk(&a, "level", None);
    let given = on_disk(&b, "lowered", Some("name,value\nz_g_m,0.3\n"));
    assert_eq!(given.constants.len(), 1);
    assert_eq!(
        (
            given.constants[0].name.as_str(),
            given.constants[0].value,
            given.constants[0].row
        ),
        ("z_g_m", 0.3, 2)
    );
    let silent = on_disk(&b, "lowered-silent", None);
    assert!(silent.constants.is_empty());

    let mut scenario = Scenario::load(&root().join("scenarios/paper.ron")).unwrap();
    scenario.airship = truth;
    let model = Model::new(&scenario, &root().join("scenarios/paper.ron")).unwrap();
    let (flight_model, consts) = model.for_log(&given).unwrap();
    assert_eq!(flight_model.airship().params().z_g_m, 0.3);
    assert_eq!(consts.len(), 1);
    let (same, none) = model.for_log(&a).unwrap();
    assert!(none.is_empty() && same.airship().params() == model.airship().params());

    // A base 20 % off the truth in every fitted parameter.
    let mut base = truth;
    for f in resolve(&specs(&FITTED), &truth).unwrap() {
        let v = f.get(&base);
        f.set(&mut base, 1.2 * v);
    }
    let fit = resolve(&specs(&FITTED), &base).unwrap();
    let cfg = EquationErrorConfig::default();
    let wrench = |l: &FlightLog| match &l.inputs {
        Inputs::Wrench(w) => w.clone(),
        _ => unreachable!(),
    };
    let (ta, tb) = (wrench(&a), wrench(&b));
    let worst = |logs: [(&FlightLog, &[Vec6], &identification::AirshipConstants); 2]| {
        let r = equation_error::fit(&base, &fit, &Rows::new(&logs, &cfg), &cfg);
        assert!(r.undetermined.is_empty(), "{:?}", r.undetermined);
        fit.iter()
            .enumerate()
            .map(|(i, f)| (r.values[i] - f.get(&truth)).abs() / f.get(&truth).abs())
            .fold(0.0, f64::max)
    };
    let empty = Vec::new();
    let with = worst([(&a, &ta, &empty), (&given, &tb, &consts)]);
    let without = worst([(&a, &ta, &empty), (&silent, &tb, &empty)]);
    // (Noise-free logs: what error is left is the smoother's, 3.4 % at
    // worst on these gentle moments.)
    assert!(
        with <= 0.05,
        "given: the worst relative error is {with:.2e}"
    );
    assert!(
        without > 0.5,
        "left out: the worst relative error is only {without:.2e}"
    );

    // The output error replays each flight with its constants: the truth
    // replays both exactly only when the second one's move is given.
    let oe = OutputErrorConfig::default();
    let truth_values: Vec<f64> = fit.iter().map(|f| f.get(&truth)).collect();
    let cost = |flights: &[Flight]| {
        Problem::new(base, &fit, flights, 3.0, &oe)
            .evaluate(&truth_values, false)
            .unwrap()
            .rms()
    };
    let with = cost(&[
        Flight::new(&a, &ta),
        Flight::new(&given, &tb).with_constants(&consts),
    ]);
    let without = cost(&[Flight::new(&a, &ta), Flight::new(&silent, &tb)]);
    assert!(with < 1e-9, "{with}");
    assert!(without > 1e-3, "{without}");
}

/// The identification refuses a fitted parameter given as a per-flight
/// constant, at the constants file's row; it reports each log's constants;
/// the validation replays a held-out flight with its own.
#[test]
fn identify_reports_and_respects_the_constants() {
    let truth = truth();
    let mut lowered = truth;
    lowered.z_g_m = 0.3;
    let a = on_disk(
        &flown(&Airship::new(truth).unwrap(), "id-a", 0.0),
        "id-a",
        None,
    );
    let b = flown(&Airship::new(lowered).unwrap(), "id-b", 0.7);
    let b = on_disk(&b, "id-b", Some("name,value\nm_u_kg,0.01\nz_g_m,0.3\n"));
    let paper = root().join("scenarios/paper.ron");
    let mut scenario = Scenario::load(&paper).unwrap();
    scenario.airship = truth;
    let mut cfg = IdentifyConfig::new(specs(&["m_u_kg"]));
    cfg.output_error = None;
    let e = identify(
        &scenario,
        &paper,
        std::slice::from_ref(&a),
        std::slice::from_ref(&b),
        &cfg,
    )
    .unwrap_err();
    match &e {
        IdentifyError::Log {
            path,
            row,
            column,
            reason,
        } => {
            assert_eq!(*path, constants_path(&b.path));
            assert_eq!((*row, column.as_deref()), (Some(2), Some("name")));
            assert!(reason.contains("fitted"), "{e}");
        }
        other => panic!("{other}"),
    }
    // Fitting something else: the report names the constants, and the
    // held-out flight, replayed with its CG where it was, matches its log.
    let b = on_disk(
        &flown(&Airship::new(lowered).unwrap(), "id-b", 0.7),
        "id-b",
        Some("name,value\nz_g_m,0.3\n"),
    );
    let id = identify(
        &scenario,
        &paper,
        std::slice::from_ref(&a),
        std::slice::from_ref(&b),
        &cfg,
    )
    .unwrap();
    let json = serde_json::to_value(&id).unwrap();
    assert_eq!(
        json["constants"][b.path.display().to_string()]["z_g_m"],
        0.3
    );
    let base_drift = &id.validation[0].flights[0];
    assert!(
        base_drift.from_start.mean_position_m < 1e-6,
        "{:?}",
        base_drift.from_start
    );
    // Without constants anywhere the report has no `constants` key.
    let plain = identify(
        &scenario,
        &paper,
        std::slice::from_ref(&a),
        std::slice::from_ref(&a),
        &cfg,
    )
    .unwrap();
    assert!(
        serde_json::to_value(&plain)
            .unwrap()
            .get("constants")
            .is_none()
    );
}

/// A thruster moved on one flight: its wrenches follow the constant.
#[test]
fn a_thruster_position_is_a_constant_of_the_layout() {
    let model = Model::from_scenario(&root().join("scenarios/rgblimp.ron")).unwrap();
    let header = "t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,thrust_left_n,thrust_right_n\n";
    let rows = "0,0,0,-1,0,0,0,0.01,0.02\n0.1,0,0,-1,0,0,0,0.01,0.02\n";
    let path = dir().join("lowered-gondola.csv");
    std::fs::write(&path, format!("{header}{rows}")).unwrap();
    std::fs::write(
        constants_path(&path),
        "name,value\nthrusters.left.position_m[2],0.3\nthrusters.right.position_m[2],0.3\n",
    )
    .unwrap();
    let log = FlightLog::read(&path).unwrap();
    let (m, airship) = model.for_log(&log).unwrap();
    assert!(airship.is_empty(), "a thruster is not the airship's");
    let tau = m.wrenches(&log).unwrap();
    // Pitch moment (Fl + Fr) times the propellers' new depth.
    assert!((tau[0][4] - 0.03 * 0.3).abs() < 1e-15, "{:?}", tau[0]);
    assert!((model.wrenches(&log).unwrap()[0][4] - 0.03 * 0.238).abs() < 1e-15);
}

fn refused(log: &Path, text: &str) -> (Option<usize>, Option<String>, String) {
    std::fs::write(constants_path(log), text).unwrap();
    let e = FlightLog::read(log)
        .and_then(|l| {
            let model = Model::from_scenario(&root().join("scenarios/rgblimp.ron"))?;
            model.for_log(&l).map(|_| ())
        })
        .unwrap_err();
    match e {
        IdentifyError::Log {
            path,
            row,
            column,
            reason,
        } => {
            assert_eq!(path, constants_path(log));
            (row, column, reason)
        }
        other => panic!("not a located error: {other}"),
    }
}

/// A bad constants file is refused with its row and column; a name the
/// scenario does not have, a group, an unknown thruster and an airship the
/// constants make invalid are refused at the constant's row.
#[test]
fn bad_constants_are_refused_where_they_are() {
    let header = "t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,thrust_left_n,thrust_right_n\n";
    let rows = "0,0,0,-1,0,0,0,0.01,0.02\n0.1,0,0,-1,0,0,0,0.01,0.02\n";
    let log = dir().join("bad-constants.csv");
    std::fs::write(&log, format!("{header}{rows}")).unwrap();
    let cases: [(&str, Option<usize>, Option<&str>, &str); 9] = [
        ("parameter,value\nm_kg,1\n", Some(1), None, "name,value"),
        ("name,value\nm_kg,nan\n", Some(2), Some("value"), "finite"),
        ("name,value\nm_kg,1e400\n", Some(2), Some("value"), "finite"),
        (
            "name,value\nm_kg,0.2\nm_kg,0.3\n",
            Some(3),
            Some("name"),
            "twice",
        ),
        ("name,value\n,0.2\n", Some(2), Some("name"), "empty"),
        (
            "name,value\nz_g_m,0.1\nmass_kg,0.2\n",
            Some(3),
            Some("name"),
            "not a parameter",
        ),
        ("name,value\ninertias,0.2\n", Some(2), Some("name"), "group"),
        (
            "name,value\nthrusters.tail.position_m[0],0.2\n",
            Some(2),
            Some("name"),
            "left, right",
        ),
        (
            "name,value\nthrusters.left.position_m[3],0.2\n",
            Some(2),
            Some("name"),
            "position_m[i]",
        ),
    ];
    for (text, row, column, says) in cases {
        let (r, c, reason) = refused(&log, text);
        assert_eq!((r, c.as_deref()), (row, column), "{text}: {reason}");
        assert!(reason.contains(says), "{text}: {reason}");
    }
    // A valid name whose value breaks the airship: the file is named.
    let (_, _, reason) = refused(&log, "name,value\nm_kg,-1\n");
    assert!(reason.contains("with these constants"), "{reason}");
    // No file, no constants; the name rule is the fit's.
    std::fs::remove_file(constants_path(&log)).unwrap();
    assert!(read_constants(&log).unwrap().is_empty());
    assert!(named("aero.drag[0]", &AirshipParams::paper()).is_err());
    assert_eq!(
        constants_path(Path::new("logs/data_4.csv.gz")),
        Path::new("logs/data_4.constants.csv")
    );
}
