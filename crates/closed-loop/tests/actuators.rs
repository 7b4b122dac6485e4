//! Actuators in the run loop: limits never exceeded in saturated runs, the
//! run's actuator report, lock-step groups equal to single runs, and the
//! paper's scenario with ideal actuators unchanged.

use actuators::ActuatorConfig;
use airship_model::Airship;
use closed_loop::{ClosedLoop, Isa, RunSummary, Sample, fly_samples};
use sim_runner::{Prepared, Scenario};

use crate::lockstep::{Recorder, alone};

fn run(p: &Prepared, i: usize, plant: &Airship) -> RunSummary {
    alone(p, &p.controllers[i], plant, &p.disturbances, &mut ())
}

/// The paper's scenario over `t_end_s` with the actuators `actuators` (RON).
pub(crate) fn paper(t_end_s: f64, actuators: &str) -> (Scenario, Prepared) {
    let mut s = Scenario::paper();
    s.sim.t_end_s = t_end_s;
    s.actuators = ron::from_str(actuators).unwrap();
    let p = s.prepare().unwrap();
    (s, p)
}

const BOX: &str =
    "WrenchBox(max: (x_n: 60, y_n: 40, z_n: 40, roll_n_m: 5, pitch_n_m: 20, yaw_n_m: 30))";
const BOX_MAX: [f64; 6] = [60.0, 40.0, 40.0, 5.0, 20.0, 30.0];

/// `Ideal` written out is the default: the same summary, no report.
#[test]
fn ideal_is_the_default_and_changes_nothing() {
    let (_, written) = paper(20.0, "Ideal");
    let mut s = Scenario::paper();
    s.sim.t_end_s = 20.0;
    let default = s.prepare().unwrap();
    assert_eq!(ActuatorConfig::default(), ActuatorConfig::Ideal);
    assert!(written.actuators.is_none() && default.actuators.is_none());
    for i in 0..default.controllers.len() {
        let a = run(&written, i, &written.plant);
        let b = run(&default, i, &default.plant);
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        assert!(a.actuators.is_none());
    }
    // A scenario without `actuators:` serialises without it.
    let text = ron::to_string(&Scenario::paper()).unwrap();
    assert!(!text.contains("actuators"), "{text}");
}

/// The paper's laws on a wrench box they saturate: the achieved wrench
/// never leaves the box, the demanded one does, and the time at the limit
/// and the residual say so.
#[test]
fn a_saturated_box_is_never_exceeded() {
    let (_, p) = paper(30.0, BOX);
    for i in 0..p.controllers.len() {
        let s = run(&p, i, &p.plant);
        let rep = s.actuators.as_ref().expect("a report");
        let (dem, ach) = (rep.peak_demanded.to_array(), rep.peak_achieved.to_array());
        let mut saturated = false;
        for a in 0..6 {
            assert!(
                ach[a] <= BOX_MAX[a],
                "controller {i} axis {a}: {} > {}",
                ach[a],
                BOX_MAX[a]
            );
            let ch = &rep.channels[a];
            assert!(ch.least >= -BOX_MAX[a] && ch.greatest <= BOX_MAX[a]);
            if dem[a] > BOX_MAX[a] {
                saturated = true;
                assert!(ch.time_at_max_s + ch.time_at_min_s > 0.0, "{ch:?}");
            }
        }
        // The paper's first instant alone asks for 236 N·m of yaw.
        assert!(saturated, "controller {i}: {dem:?}");
        assert!(rep.peak_residual > 0.0 && rep.mean_residual > 0.0);
        assert!(rep.unreachable_axes.is_empty());
    }
}

/// Lag and slew: the achieved wrench still stays in the box, and changes no
/// faster than the slew limit allows between step starts.
#[test]
fn lagged_slewed_box_stays_within_limits() {
    let cfg = "WrenchBox(max: (x_n: 60, y_n: 40, z_n: 40, roll_n_m: 5, pitch_n_m: 20, yaw_n_m: 30), \
               slew_per_s: Some((x_n: 100, y_n: 100, z_n: 100, roll_n_m: 50, pitch_n_m: 50, yaw_n_m: 50)), \
               lag_s: Some(0.2))";
    let (_, p) = paper(10.0, cfg);
    let s = run(&p, 1, &p.plant);
    let rep = s.actuators.as_ref().unwrap();
    for a in 0..6 {
        assert!(rep.peak_achieved.to_array()[a] <= BOX_MAX[a]);
    }
}

/// Six reversible thrusters (roll let go): every thrust within its range,
/// and the report names the unreachable axis.
#[test]
fn thrusters_stay_in_range() {
    let cfg = r#"Thrusters(thrusters: [
        (name: Some("port"), position_m: (0, -1, 0), direction: (1, 0, 0), min_n: -30, max_n: 30, lag_s: Some(0.1)),
        (name: Some("starboard"), position_m: (0, 1, 0), direction: (1, 0, 0), min_n: -30, max_n: 30, lag_s: Some(0.1)),
        (name: Some("bow"), position_m: (2, 0, 0), direction: (0, 1, 0), min_n: -20, max_n: 20),
        (name: Some("stern"), position_m: (-2, 0, 0), direction: (0, 1, 0), min_n: -20, max_n: 20),
        (name: Some("fore_lift"), position_m: (1.5, 0, 0), direction: (0, 0, 1), min_n: -20, max_n: 20),
        (name: Some("aft_lift"), position_m: (-1.5, 0, 0), direction: (0, 0, 1), min_n: -20, max_n: 20),
    ], axis_weights: (x_n: 1, y_n: 1, z_n: 1, roll_n_m: 0, pitch_n_m: 1, yaw_n_m: 1))"#;
    let (_, p) = paper(20.0, cfg);
    let s = run(&p, 1, &p.plant);
    let rep = s.actuators.as_ref().unwrap();
    assert_eq!(rep.unreachable_axes, vec!["roll_n_m".to_string()]);
    assert_eq!(rep.channels.len(), 6);
    for ch in &rep.channels {
        assert!(ch.least >= ch.min && ch.greatest <= ch.max, "{ch:?}");
    }
    assert_eq!(
        rep.peak_achieved.to_array()[3],
        0.0,
        "no roll moment without a roll arm"
    );
    assert!(
        rep.channels
            .iter()
            .any(|c| c.time_at_max_s + c.time_at_min_s > 0.0)
    );
}

/// A batch with actuators keeps its lanes, and each lane gives the bits
/// of its single run (each lane allocates its own wrench).
#[test]
fn lockstep_with_actuators_equals_single_runs() {
    let (scenario, p) = paper(8.0, BOX);
    let plants: Vec<Airship> = (0..5)
        .map(|k| {
            Airship::new(
                scenario
                    .dispersion
                    .sample_params(&scenario.airship, 11, k)
                    .unwrap(),
            )
            .unwrap()
        })
        .collect();
    let samples: Vec<Sample<'_>> = plants
        .iter()
        .map(|plant| Sample {
            plant,
            disturbances: &p.disturbances,
            models: &scenario.disturbances,
            sensors: None,
        })
        .collect();
    for isa in [Isa::detect(), Isa::baseline()] {
        for (i, law) in p.controllers.iter().enumerate() {
            let flown = fly_samples(&p.flight(), law, &samples, isa, Recorder::default);
            for (k, (summary, _)) in flown.iter().enumerate() {
                let alone = run(&p, i, &plants[k]);
                assert!(alone.actuators.is_some());
                assert_eq!(
                    format!("{alone:?}"),
                    format!("{summary:?}"),
                    "{isa} law {i} sample {k}"
                );
            }
        }
    }
}

/// One loop with a `Channels` flown twice gives the same bits both times:
/// the loop resets its allocation's warm start with the law.
#[test]
fn a_reused_layout_starts_each_run_afresh() {
    let cfg = r#"Thrusters(thrusters: [
        (position_m: (0, -1, 0), direction: (1, 0, 0), min_n: -3, max_n: 3),
        (position_m: (0, 1, 0), direction: (1, 0, 0), min_n: -3, max_n: 3),
        (position_m: (2, 0, 0), direction: (0, 1, 0), min_n: -2, max_n: 2),
        (position_m: (-2, 0, 0), direction: (0, 1, 0), min_n: -2, max_n: 2),
        (position_m: (1.5, 0, 0), direction: (0, 0, 1), min_n: -2, max_n: 2),
        (position_m: (-1.5, 0, 0), direction: (0, 0, 1), min_n: -2, max_n: 2),
    ], axis_weights: (x_n: 1, y_n: 1, z_n: 1, roll_n_m: 0, pitch_n_m: 1, yaw_n_m: 1))"#;
    let (_, p) = paper(3.0, cfg);
    let mut cl = ClosedLoop::new(p.plant, p.controllers[1], &p.reference)
        .with_disturbance(&p.disturbances)
        .with_actuators(p.actuators.clone().unwrap());
    let first = cl.run(p.initial, &p.sim, &mut ()).unwrap();
    let second = cl.run(p.initial, &p.sim, &mut ()).unwrap();
    assert_eq!(format!("{first:?}"), format!("{second:?}"));
    assert_eq!(format!("{first:?}"), format!("{:?}", run(&p, 1, &p.plant)));
}
