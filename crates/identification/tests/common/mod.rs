//! What the identification tests share: the airship their logs fly, a
//! noise-free log of it, and where the shipped scenarios are.

// Each test binary uses its own part of this module.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use airship_model::{AirshipParams, Plant, State, Vec6};
use identification::{FlightLog, Inputs};

/// The paper's airship with damping, so that every fitted parameter (and
/// the air, through the damping) matters.
pub fn truth() -> AirshipParams {
    let mut p = AirshipParams::paper();
    p.damping.linear = [2.0, 4.0, 4.0, 3.0, 12.0, 12.0];
    p.damping.quadratic = [1.0, 2.0, 2.0, 0.0, 0.0, 0.0];
    p
}

/// A noise-free 30 s log at 50 Hz of `plant` under the multisine wrench
/// `gain[i] sin(2 pi f_i t + phase i)` held over each row, integrated as a
/// replay integrates it (RK4 at the row's step): the plant that flew it
/// replays it exactly, so it is the output error's minimum. It stays clear
/// of the Euler singularity (roll and pitch within 1.2 rad), near which a
/// replay's error jumps with the parameters.
pub fn multisine_log<P: Plant>(plant: &P, name: &str, gain: Vec6, phase: f64) -> FlightLog {
    let (dt, n) = (0.02, 1500);
    let freq = [0.055, 0.085, 0.115, 0.145, 0.185, 0.215];
    let tau = |t: f64| -> Vec6 {
        std::array::from_fn(|i| {
            gain[i] * (std::f64::consts::TAU * freq[i] * t + phase * i as f64).sin()
        })
    };
    let mut x = State {
        eta: [0.0, 0.0, -20.0, 0.0, 0.0, 0.0],
        nu: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    };
    let (mut times, mut eta, mut nu, mut inputs) = (vec![], vec![], vec![], vec![]);
    for k in 0..n {
        let t = k as f64 * dt;
        times.push(t);
        eta.push(x.eta);
        nu.push(x.nu);
        inputs.push(tau(t));
        x = closed_loop::rk4_step(plant, &x, &tau(t), dt).expect("stays in the envelope");
        assert!(
            x.eta[3].abs() < 1.2 && x.eta[4].abs() < 1.2,
            "{t} s: {:?}",
            x.eta
        );
    }
    FlightLog::from_columns(
        format!("{name}.csv").as_ref(),
        times,
        eta,
        Some(nu),
        Inputs::Wrench(inputs),
    )
    .expect("a valid log")
}

/// The workspace's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `scenarios/paper.ron`.
pub fn paper() -> PathBuf {
    root().join("scenarios/paper.ron")
}

/// Fit names as `--fit` takes them.
pub fn specs(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}
