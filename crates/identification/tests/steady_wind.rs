//! The steady wind the flights were flown in: replayed from the
//! scenario's `SteadyWind`s, and fitted (`--fit wind`) by the output error.
//! A log flown in a known wind replays exactly in it, drifts without it,
//! and gives the wind back when it is fitted.

use airship_model::Airship;
use closed_loop::InSteadyAir;
use disturbances::DisturbanceModel;
use identification::output_error::OutputErrorConfig;
use identification::{
    DriftConfig, FlightLog, IdentifyConfig, Model, Validation, identify, validate, with_steady_wind,
};
use sim_runner::Scenario;

mod common;
use common::{multisine_log, paper, truth};

const WIND_M_S: [f64; 3] = [0.5, -0.3, 0.0];

/// A noise-free multisine log of `airship` in the steady wind `WIND_M_S`
/// (moments gentle enough to stay clear of the Euler singularity).
fn flown_in_wind(airship: &Airship, name: &str, phase: f64) -> FlightLog {
    let plant = InSteadyAir {
        plant: airship,
        wind_m_s: WIND_M_S,
    };
    multisine_log(&plant, name, [10.0, 10.0, 10.0, 0.5, 2.0, 8.0], phase)
}

fn scenario(wind_m_s: [f64; 3]) -> Scenario {
    let mut s = Scenario::load(&paper()).unwrap();
    s.airship = truth();
    with_steady_wind(&s, wind_m_s)
}

fn mean_drift(s: &Scenario, log: &FlightLog) -> f64 {
    let model = Model::new(s, &paper()).unwrap();
    validate(&Validation {
        models: vec![model],
        flights: vec![log.clone()],
        config: DriftConfig::default(),
    })
    .unwrap()[0]
        .summary
        .mean_position_m
}

/// The scenario's steady wind is the air a log is replayed in: the truth
/// in that wind replays its log exactly, in still air it drifts by metres.
/// The paper's force disturbance is not replayed.
#[test]
fn a_log_replays_in_the_scenarios_steady_wind() {
    let log = flown_in_wind(&Airship::new(truth()).unwrap(), "windy", 0.0);
    let windy = scenario(WIND_M_S);
    let m = Model::new(&windy, &paper()).unwrap();
    assert_eq!(m.wind_m_s(), WIND_M_S);
    assert!(
        windy
            .disturbances
            .iter()
            .any(|d| !matches!(d, DisturbanceModel::SteadyWind { .. })),
        "the paper's lateral force is kept in the scenario"
    );
    let d = mean_drift(&windy, &log);
    assert!(d < 1e-6, "{d}");
    assert!(mean_drift(&scenario([0.0; 3]), &log) > 1.0);
    // Two steady winds add up.
    let mut split = scenario([0.25, -0.3, 0.0]);
    split.disturbances.push(DisturbanceModel::SteadyWind {
        velocity_m_s: [0.25, 0.0, 0.0],
    });
    assert_eq!(Model::new(&split, &paper()).unwrap().wind_m_s(), WIND_M_S);
}

/// Fitted from still air with a surge added mass 30 % off, the output
/// error finds the wind and the added mass; the identified scenario
/// carries the wind as one `SteadyWind`, and replays a held-out flight in
/// it. The equation error alone cannot fit a wind, and a constant cannot
/// set one.
#[test]
fn the_output_error_finds_the_wind() {
    let airship = Airship::new(truth()).unwrap();
    let train = flown_in_wind(&airship, "train", 0.0);
    let test = flown_in_wind(&airship, "test", 0.9);
    let mut still = scenario([0.0; 3]);
    still.airship.m_u_kg *= 1.3;
    let mut cfg = IdentifyConfig::new(vec!["m_u_kg,wind".into()]);
    cfg.output_error = Some(OutputErrorConfig {
        stages_s: vec![3.0],
        stride: 5,
        max_iterations: 40,
        ..OutputErrorConfig::default()
    });
    let id = identify(&still, &paper(), &[train], &[test], &cfg).unwrap();
    let names: Vec<&str> = id.parameters.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["m_u_kg", "wind_m_s[0]", "wind_m_s[1]"]);
    let [mu, north, east] = [0, 1, 2].map(|i| &id.parameters[i]);
    assert!((north.value - WIND_M_S[0]).abs() < 1e-4, "{north:?}");
    assert!((east.value - WIND_M_S[1]).abs() < 1e-4, "{east:?}");
    assert!(
        (mu.value - truth().m_u_kg).abs() < 1e-3 * truth().m_u_kg,
        "{mu:?}"
    );
    // The wind is the output error's alone.
    assert!(north.equation_error.is_none() && north.undetermined.is_none());
    let winds: Vec<[f64; 3]> = id
        .scenario
        .disturbances
        .iter()
        .filter_map(|d| match d {
            DisturbanceModel::SteadyWind { velocity_m_s } => Some(*velocity_m_s),
            _ => None,
        })
        .collect();
    assert_eq!(winds, [[north.value, east.value, 0.0]]);
    let (base, identified) = (&id.validation[0].summary, &id.validation[1].summary);
    assert!(identified.mean_position_m < 1e-3, "{identified:?}");
    assert!(base.mean_position_m > 1.0, "{base:?}");

    let mut ee_only = cfg.clone();
    ee_only.output_error = None;
    let log = flown_in_wind(&airship, "ee", 0.0);
    let e = identify(&still, &paper(), &[log], &[], &ee_only)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("wind_m_s[0]") && e.contains("output error"),
        "{e}"
    );
    let e = identification::fit_params::resolve(&["wind_m_s[3]".into()], &truth())
        .unwrap_err()
        .to_string();
    assert!(e.contains("wind_m_s[2]"), "the names are listed: {e}");
    let e = identification::fit_params::named("wind_m_s[0]", &truth()).unwrap_err();
    assert!(e.contains("SteadyWind") || e.contains("steady wind"), "{e}");
}
