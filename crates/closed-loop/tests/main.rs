//! Integration tests of the loop core (one binary, modules by theme). The
//! loops are set up from scenarios (`sim-runner`, a dev-dependency) where
//! that is the shortest way to a realistic loop.

mod actuators;
mod lockstep;
mod metrics;
mod pid;
mod sensors;
mod wind;

/// The example of a user-defined plant, run as a test.
#[allow(dead_code)]
#[path = "../examples/user_plant.rs"]
mod user_plant;

#[test]
fn a_user_defined_plant_flies_the_ts_ntsmc() {
    let s = user_plant::run();
    assert_eq!(s.outcome, closed_loop::Outcome::Completed);
    let t = s.metrics.convergence_time_s.expect("converges");
    assert!(t <= 20.0, "converged at {t} s, after t_s");
    // The user's plant is what flew: its drag changes the control energy
    // (it helps brake the initial 15 m/s surge: -0.05 %).
    let nominal = user_plant::fly(airship_model::Airship::paper());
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
