//! Fly the paper's TS-NTSMC on a vehicle model of your own.
//!
//! Anything that implements [`airship_model::Plant`] (one method: the state
//! derivative under a body wrench) flies in the runner's loop, with every
//! check, metric and observer of a scenario's airship. Here the user's
//! airship is the Table 1 hull with a quadratic hull drag the controller
//! does not know of; the law still inverts the nominal model, as on a real
//! airship.
//!
//! ```sh
//! cargo run --release -p sim-runner --example user_plant
//! ```

use airship_model::{Airship, Kinematics, Plant, State, Vec6};
use controllers::AnyController;
use sim_runner::{RunSummary, Scenario, simulate};

/// The Table 1 airship with a quadratic drag on the body velocity,
/// `-c_i v_i |v_i|` (N), that the controllers' model lacks.
pub struct DraggyAirship {
    /// The rigid body and added mass (Table 1).
    pub hull: Airship,
    /// Drag coefficients along surge, sway and heave, N s²/m².
    pub drag_n_s2_m2: [f64; 3],
}

impl Plant for DraggyAirship {
    fn derivative(&self, x: &State, kin: &Kinematics, tau: &Vec6) -> State {
        let mut total = *tau;
        for i in 0..3 {
            total[i] -= self.drag_n_s2_m2[i] * x.nu[i] * x.nu[i].abs();
        }
        self.hull.derivative(x, kin, &total)
    }
}

/// The paper's TS-NTSMC (t_s = 20 s) on a [`DraggyAirship`], over 25 s.
pub fn run() -> RunSummary {
    let mut scenario = Scenario::paper();
    scenario.sim.t_end_s = 25.0;
    let prepared = scenario.prepare().expect("the paper scenario is valid");
    let mut law = match prepared.controllers[1] {
        ts @ AnyController::TsNtsmc(_) => ts,
        _ => unreachable!("the paper's second controller is the TS-NTSMC, t_s = 20 s"),
    };
    let plant = DraggyAirship {
        hull: Airship::paper(),
        drag_n_s2_m2: [0.02, 0.05, 0.05],
    };
    simulate(
        &plant,
        &mut law,
        &prepared.reference,
        &prepared.disturbances,
        prepared.initial,
        &prepared.sim,
        &prepared.metrics,
        &mut (),
    )
}

fn main() {
    let s = run();
    println!(
        "TS-NTSMC (t_s = 20 s) on an airship with unmodelled hull drag: {}, position error below 0.01 m from {}",
        s.outcome.name(),
        s.metrics
            .convergence_time_s
            .map_or("never".into(), |t| format!("{t:.3} s"))
    );
}
