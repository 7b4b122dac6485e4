//! Feasibility of t_s a priori (SPEC 9.2): the plan's wrench against a
//! simulated nominal run, the first instant, a wrench box that binds on
//! yaw, an initial state out of reach, bad input, and the CLI.

use feasibility::{FeasibilityOptions, feasibility};
use sim_runner::{Prepared, Scenario};

/// The paper's scenario over `t_end_s` with the actuators `actuators` (RON).
fn paper(t_end_s: f64, actuators: &str) -> (Scenario, Prepared) {
    let mut s = Scenario::paper();
    s.sim.t_end_s = t_end_s;
    s.actuators = ron::from_str(actuators).unwrap();
    let p = s.prepare().unwrap();
    (s, p)
}

fn opts(t_s: Vec<f64>) -> FeasibilityOptions {
    FeasibilityOptions {
        t_s,
        step_s: 0.01,
        controller: None,
    }
}

/// The plan's wrench is what the TS-NTSMC asks of the nominal airship:
/// its peaks match a simulated run's on every axis the plan dominates.
/// (The run adds the switching term and answers the 0.2 N disturbance; its
/// chattering also drives the feedback term, so on axes the plan barely
/// uses, roll here, the run's peak passes the margin: 16 N·m against 10.)
#[test]
fn plan_wrench_matches_a_simulated_nominal_run() {
    let (s, p) = paper(25.0, "Ideal");
    let f = feasibility(&s, &p, &opts(vec![20.0])).unwrap();
    let c = &f.cases[0];
    let law = p.controllers[1];
    let run = closed_loop::fly_one(&p.flight(), &law, &p.sample(), &mut ());
    let sim = run.metrics.peak_tau;
    // The figure: 403 N·m of yaw at t_s = 20 s.
    assert!(
        (c.peak_nominal[5] - 403.0).abs() < 2.0,
        "{}",
        c.peak_nominal[5]
    );
    for a in 0..6 {
        let (plan, margin) = (c.peak_nominal[a], c.margin[a]);
        if plan > 5.0 * margin {
            assert!(
                (sim[a] - plan).abs() <= margin + 0.01 * plan,
                "axis {a}: simulated {} vs plan {plan}",
                sim[a]
            );
        }
    }
    // The worst case holds the nominal and is wider where mass enters.
    assert!(
        c.peak_worst
            .iter()
            .zip(&c.peak_nominal)
            .all(|(w, n)| w >= n)
    );
    assert!(c.peak_worst[5] > 1.1 * c.peak_nominal[5]);
}

/// At t = 0 the plan is the initial state: the Munk moment of the 15 m/s
/// surge with 2.5 m/s sway, whatever t_s.
#[test]
fn the_first_instant_is_the_munk_moment() {
    let (s, p) = paper(30.0, "Ideal");
    let a = feasibility(&s, &p, &opts(vec![10.0])).unwrap();
    let b = feasibility(&s, &p, &opts(vec![25.0])).unwrap();
    // (m_v - m_u) u v = (7.5 - 1.2) 15 2.5.
    // (the initial angles and rates add a little.)
    assert!(
        (a.initial.wrench_nominal[5] - 6.3 * 15.0 * 2.5).abs() < 0.5,
        "{:?}",
        a.initial
    );
    assert_eq!(a.initial, b.initial);
    assert!(a.verdict.starts_with("ideal actuators"));
}

/// A box with 350 N·m of yaw: t_s = 20 s asks 403 (+ margin), t_s = 30 s
/// 259 nominal and 313 worst case: the smallest feasible t_s lies between,
/// and yaw binds.
#[test]
fn a_wrench_box_binds_on_yaw_between_20_and_30_s() {
    let (s, p) = paper(
        60.0,
        "WrenchBox(max: (x_n: 500, y_n: 500, z_n: 500, roll_n_m: 500, pitch_n_m: 500, yaw_n_m: 350))",
    );
    let grid = FeasibilityOptions::grid(10.0, 40.0, 31);
    let f = feasibility(&s, &p, &opts(grid)).unwrap();
    let worst = f.smallest_feasible_worst_s.expect("some t_s is feasible");
    let nominal = f.smallest_feasible_nominal_s.expect("some t_s is feasible");
    assert!(nominal <= worst, "{nominal} {worst}");
    assert!((20.0..=30.0).contains(&worst), "{worst}");
    let at20 = f.cases.iter().find(|c| c.t_s == 20.0).unwrap();
    assert!(!at20.feasible_nominal && !at20.feasible_worst);
    assert_eq!(at20.binding.as_ref().unwrap().axis, "yaw_n_m");
    // Utilisation is the yaw peak over the limit (yaw binds everywhere here).
    let u = at20.utilisation_worst.unwrap();
    // (the margin grows by 2e-3 N·m with pitch, at another instant.)
    assert!(
        (u - (at20.peak_worst[5] + at20.margin[5]) / 350.0).abs() < 1e-4,
        "{u}"
    );
    assert!(f.verdict.contains(&format!("{worst}")), "{}", f.verdict);
    assert_eq!(f.limits.unwrap()[5], 350.0);
}

/// 200 N·m of yaw cannot hold the first instant's 236 N·m: no t_s helps,
/// and the answer says it is the initial state.
#[test]
fn an_initial_state_out_of_reach_is_named() {
    let (s, p) = paper(
        30.0,
        "WrenchBox(max: (x_n: 500, y_n: 500, z_n: 500, roll_n_m: 500, pitch_n_m: 500, yaw_n_m: 200))",
    );
    let f = feasibility(&s, &p, &opts(FeasibilityOptions::grid(5.0, 30.0, 6))).unwrap();
    assert!(f.initial.out_of_reach);
    assert_eq!(f.smallest_feasible_worst_s, None);
    assert_eq!(f.smallest_feasible_nominal_s, None);
    assert!(f.verdict.contains("initial state"), "{}", f.verdict);
}

#[test]
fn bad_feasibility_input_names_the_field() {
    let (s, p) = paper(10.0, "Ideal");
    for (t_s, step, field) in [
        (vec![0.0], 0.01, "t_s"),
        (vec![f64::NAN], 0.01, "t_s"),
        (vec![], 0.01, "t_s"),
        (vec![5.0], 0.0, "step_s"),
    ] {
        let e = feasibility(
            &s,
            &p,
            &FeasibilityOptions {
                t_s,
                step_s: step,
                controller: None,
            },
        )
        .unwrap_err();
        assert_eq!(e.field(), Some(field), "{e}");
    }
    let e = feasibility(
        &s,
        &p,
        &FeasibilityOptions {
            t_s: vec![5.0],
            step_s: 0.01,
            controller: Some("ntsmc".into()),
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("TsNtsmc"), "{e}");
}

/// The shipped limited scenario is the paper's with a wrench box, and its
/// answer is the one its comment gives: the start is out of reach.
#[test]
fn the_shipped_limited_paper_scenario_cannot_be_flown() {
    let path = crate::root().join("scenarios/paper-limited.ron");
    let s = Scenario::load(&path).unwrap();
    let mut paper = Scenario::paper();
    paper.name = s.name.clone();
    paper.description = s.description.clone();
    paper.actuators = s.actuators.clone();
    assert_eq!(s, paper, "only the name and the actuators differ");
    let p = s.prepare().unwrap();
    let f = feasibility(&s, &p, &opts(vec![20.0, 60.0])).unwrap();
    assert!(f.initial.out_of_reach);
    assert!((f.initial.utilisation_worst.unwrap() - 2.952).abs() < 1e-3);
    assert_eq!(f.smallest_feasible_worst_s, None);
}

/// The shipped Cloudship-class scenario: the a-priori answer (t_s >= 13 s
/// for every airship of the box, sway binding below) is what its runs do:
/// t_s = 10 s never converges, t_s = 15 s converges by t_s.
#[test]
fn the_shipped_actuated_scenario_says_which_t_s_it_can_fly_and_the_runs_agree() {
    let s = Scenario::load(&crate::root().join("scenarios/actuated.ron")).unwrap();
    let p = s.prepare().unwrap();
    let grid: Vec<f64> = (1..=40).map(f64::from).collect();
    let f = feasibility(&s, &p, &opts(grid)).unwrap();
    assert_eq!(f.smallest_feasible_worst_s, Some(13.0), "{}", f.verdict);
    assert_eq!(f.windows_worst_s, vec![[13.0, 40.0]]);
    let at10 = f.cases.iter().find(|c| c.t_s == 10.0).unwrap();
    assert_eq!(at10.binding.as_ref().unwrap().axis, "y_n");
    assert!(f.verdict.starts_with("t_s >= 13 s"), "{}", f.verdict);
    for (i, c) in p.controllers.iter().enumerate() {
        let law = *c;
        let run = closed_loop::fly_one(&p.flight(), &law, &p.sample(), &mut ());
        let t_s = [10.0, 15.0][i];
        let converged = run.metrics.convergence_time_s.is_some_and(|t| t <= t_s);
        assert_eq!(
            converged,
            t_s >= 13.0,
            "t_s = {t_s}: {:?}",
            run.metrics.convergence_time_s
        );
        let sway = &run.actuators.as_ref().unwrap().channels[1];
        if t_s == 10.0 {
            // The tail rotor's sway sits at its limit, and the run never converges.
            assert!(sway.time_at_max_s + sway.time_at_min_s > 1.0, "{sway:?}");
            assert_eq!(run.metrics.convergence_time_s, None);
        } else {
            let t = run.metrics.convergence_time_s.unwrap();
            assert!((t - 14.093).abs() < 1e-3, "{t}");
        }
    }
}

/// The same airship with its own thruster layout: the mains act at one
/// point, so their pitch moment is tied to their force, and the verdict
/// names the direction no thrust can give.
#[test]
fn the_shipped_thruster_layout_names_the_direction_it_cannot_act_in() {
    let s = Scenario::load(&crate::root().join("scenarios/actuated-thrusters.ron")).unwrap();
    let p = s.prepare().unwrap();
    let f = feasibility(&s, &p, &opts(vec![15.0, 30.0])).unwrap();
    assert!(f.initial.out_of_reach);
    assert_eq!(f.smallest_feasible_worst_s, None);
    assert_eq!(f.unreachable_directions.len(), 1);
    let d = f.unreachable_directions[0];
    // w.(B_j) = 0 for every channel: w = (-0.355, 0, 0.316, 0, 1, 0) (the
    // mains' M = 0.355 X - 0.316 Z), normalised; the sign is free.
    let n = (0.355f64 * 0.355 + 0.316 * 0.316 + 1.0).sqrt();
    let want = [-0.355 / n, 0.0, 0.316 / n, 0.0, 1.0 / n, 0.0];
    let sign = d[4].signum();
    for a in 0..6 {
        assert!(
            (d[a] * sign - want[a]).abs() < 1e-3,
            "{d:?} against {want:?}"
        );
    }
    assert!(
        f.verdict.contains("cannot produce any wrench along") && f.verdict.contains("pitch_n_m"),
        "{}",
        f.verdict
    );
}

/// The paper's comparison on the shipped Cloudship-class actuators says
/// plainly why it cannot be flown as the paper flies it: the first instant
/// needs the 236 N·m Munk moment against 11.6 N·m of yaw, and the paper's
/// switching gain alone (gamma = 10) is 62.5 times the 0.16 N·m of roll.
#[test]
fn the_paper_on_the_shipped_actuators_cannot_be_flown_and_says_why() {
    let shipped = Scenario::load(&crate::root().join("scenarios/actuated.ron")).unwrap();
    let mut s = Scenario::paper();
    s.actuators = shipped.actuators.clone();
    let p = s.prepare().unwrap();
    let f = feasibility(&s, &p, &opts(vec![20.0, 30.0, 100.0])).unwrap();
    assert!(f.initial.out_of_reach);
    assert!((f.initial.wrench_nominal[5] - 236.25).abs() < 0.01);
    let roll = f.reference_binding.as_ref().unwrap();
    assert_eq!(roll.axis, "roll_n_m");
    assert!(
        (roll.utilisation - 10.0 / 0.16).abs() < 1e-6,
        "{}",
        roll.utilisation
    );
    assert!((f.initial.utilisation_worst.unwrap() - 62.885).abs() < 1e-3);
    assert!(
        f.verdict
            .starts_with("no t_s can be flown: the initial state itself"),
        "{}",
        f.verdict
    );
}
