//! Integration tests of sim-runner (one binary, modules by theme).

mod actuators;
mod cli;
mod feasibility;
mod golden;
mod hardening;
mod lockstep;
mod metrics;
mod pid;
mod runner;
mod scenario_files;
mod sensors;
mod validation;
mod wind;

/// The example of a user-defined plant, run as a test.
#[allow(dead_code)]
#[path = "../examples/user_plant.rs"]
mod user_plant;

#[test]
fn a_user_defined_plant_flies_the_ts_ntsmc() {
    let s = user_plant::run();
    assert_eq!(s.outcome, sim_runner::Outcome::Completed);
    let t = s.metrics.convergence_time_s.expect("converges");
    assert!(t <= 20.0, "converged at {t} s, after t_s");
    // The user's plant is what flew: its drag changes the control energy
    // (it helps brake the initial 15 m/s surge: -0.05 %).
    let mut scenario = sim_runner::Scenario::paper();
    scenario.sim.t_end_s = 25.0;
    let p = scenario.prepare().unwrap();
    let mut law = p.controllers[1];
    let nominal = sim_runner::simulate_prepared(&p, &mut law, &p.plant, &p.disturbances, &mut ());
    let change = s.metrics.control_energy / nominal.metrics.control_energy - 1.0;
    assert!(
        change.abs() > 1e-4,
        "{} vs {}",
        s.metrics.control_energy,
        nominal.metrics.control_energy
    );
}

use std::path::PathBuf;

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh, empty temporary folder unique to this test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("airship-sim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
