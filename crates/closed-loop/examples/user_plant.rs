//! Fly the paper's TS-NTSMC on a vehicle model of your own.
//!
//! Anything that implements [`airship_model::Plant`] (one method: the state
//! derivative under a body wrench) flies in the loop, with every check,
//! metric and observer of a scenario's airship. Here the user's airship is
//! the Table 1 hull with a quadratic hull drag the controller does not
//! know of; the law still inverts the nominal model, as on a real airship.
//!
//! ```sh
//! cargo run --release -p closed-loop --example user_plant
//! ```

use airship_model::{Airship, Kinematics, Plant, State, Vec6};
use closed_loop::{ClosedLoop, ReferenceConfig, RunSummary, SimSettings};
use controllers::TsNtsmcParams;
use disturbances::DisturbanceSet;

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

/// The paper's initial state (SPEC 6).
pub fn paper_start() -> State {
    State {
        eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
        nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
    }
}

/// The paper's TS-NTSMC (t_s = 20 s) on `plant`, with the paper's lateral
/// disturbance, over 25 s.
pub fn fly<P: Plant>(plant: P) -> RunSummary {
    let reference = ReferenceConfig::paper()
        .build(25.0)
        .expect("the paper's reference");
    let law = TsNtsmcParams::paper(20.0)
        .build(Airship::paper())
        .expect("the paper's gains");
    let lateral = DisturbanceSet::paper();
    ClosedLoop::new(plant, law, &reference)
        .with_disturbance(&lateral)
        .run(paper_start(), &SimSettings::rk4(1e-3, 25_000), &mut ())
        .expect("no sensors, so nothing to refuse")
}

/// The TS-NTSMC on a [`DraggyAirship`].
pub fn run() -> RunSummary {
    fly(DraggyAirship {
        hull: Airship::paper(),
        drag_n_s2_m2: [0.02, 0.05, 0.05],
    })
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
