//! The cascaded PID baseline in the runner: it is updated once per control
//! period, flies the paper's airship to within a centimetre, and a
//! scenario that would call it at every RK4 stage, or gives it a bad gain,
//! is refused with the field and its place in the file.

use std::path::Path;

use airship_model::{Kinematics, State};
use closed_loop::{ClosedLoop, IntegratorConfig, Outcome};
use controllers::{ControlOutput, Controller, ControllerConfig, PidParams, RefSample};
use sim_runner::{ControllerEntry, Scenario, ScenarioError};

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn paper_with_pid(t_end_s: f64, control_dt_s: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.sim.t_end_s = t_end_s;
    s.sim.integrator = IntegratorConfig::ZohRk4 { control_dt_s };
    s.controllers = vec![ControllerEntry {
        label: "pid".into(),
        display: None,
        law: ControllerConfig::Pid(PidParams::example()),
        paper_convergence_s: None,
        disturbance_observer: None,
    }];
    s
}

/// Records the times the law is called.
struct Times<C>(C, Vec<f64>);

impl<C: Controller> Controller for Times<C> {
    fn control(&mut self, t: f64, x: &State, kin: &Kinematics, r: &RefSample) -> ControlOutput {
        self.1.push(t);
        self.0.control(t, x, kin, r)
    }

    fn reset(&mut self) {
        self.0.reset();
    }

    fn is_sampled(&self) -> bool {
        self.0.is_sampled()
    }
}

/// Flies `law` in the scenario's loop and returns the times it was called.
fn fly<C: Controller>(p: &sim_runner::Prepared, law: C) -> Vec<f64> {
    let mut cl = ClosedLoop::new(p.plant, Times(law, Vec::new()), &p.reference)
        .with_disturbance(&p.disturbances);
    cl.run(p.initial, &p.sim, &mut ()).unwrap();
    cl.law().1.clone()
}

/// With a hold, the law is called once per control period (a hold of one
/// step included: it used to mean the law at every stage), and the PID
/// flies the paper's airship from its 70 m initial error to within 2 cm.
#[test]
fn the_pid_is_called_once_per_period_and_tracks_the_paper_reference() {
    for (dt_ctl, every) in [(0.001, 1), (0.01, 10)] {
        let p = paper_with_pid(0.05, dt_ctl).prepare().unwrap();
        let times = fly(&p, p.controllers[0]);
        let want: Vec<f64> = (0..=50)
            .step_by(every)
            .map(|k| k as f64 * p.sim.dt_s)
            .collect();
        assert_eq!(times, want, "control period {dt_ctl} s");
    }
    // Flown directly with Rk4 (which scenarios refuse), it is still
    // called once per step, never at RK4's trial states.
    let mut direct = paper_with_pid(0.05, 0.001).prepare().unwrap();
    direct.sim.integrator = IntegratorConfig::Rk4;
    assert_eq!(fly(&direct, direct.controllers[0]).len(), 51);
    // With Dormand-Prince it does not fly: an outcome, not a panic.
    direct.sim.integrator = IntegratorConfig::DormandPrince {
        rtol: 1e-8,
        atol: 1e-9,
        max_dt_s: 0.01,
        min_dt_s: 1e-9,
    };
    let pid = direct.controllers[0];
    let run = closed_loop::fly_one(&direct.flight(), &pid, &direct.sample(), &mut ());
    assert!(
        matches!(&run.outcome, Outcome::Diverged { why, .. } if why.contains("sampled law")),
        "{:?}",
        run.outcome
    );
    let p = paper_with_pid(150.0, 0.01).prepare().unwrap();
    let run = closed_loop::fly_one(&p.flight(), &p.controllers[0], &p.sample(), &mut ());
    assert!(
        matches!(run.outcome, Outcome::Completed),
        "{:?}",
        run.outcome
    );
    assert!(
        run.metrics.final_position_error_m < 0.02,
        "final error {} m",
        run.metrics.final_position_error_m
    );
}

/// The field, line and column of `text`'s error.
fn invalid(text: &str) -> (String, usize, String) {
    match Scenario::from_ron(text, Path::new("pid.ron")) {
        Err(ScenarioError::Invalid {
            field,
            location: Some((line, _)),
            ..
        }) => {
            let text_of_line = text.lines().nth(line - 1).unwrap().to_string();
            (field, line, text_of_line)
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_pid_outside_a_hold_or_with_a_bad_gain_is_refused_where_written() {
    let paper = std::fs::read_to_string(root().join("scenarios/paper.ron")).unwrap();
    let ntsmc = "law: Ntsmc(c: (2.0, 2.0, 2.0, 2.0, 2.0, 2.0), a: 5, b: 3, kappa: 2.7876),";
    assert!(paper.contains(ntsmc));
    let pid = |vel_max: &str| {
        format!(
            "law: Pid(\n                pos_p: (0.4, 0.4, 0.4, 1.0, 1.0, 1.0),\n                vel_max: {vel_max},\n                vel_p: (10.0, 10.0, 10.0, 100.0, 100.0, 100.0),\n                vel_i: (5.0, 5.0, 5.0, 50.0, 50.0, 50.0),\n                vel_d: (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),\n                i_max: (20.0, 20.0, 20.0, 50.0, 50.0, 50.0),\n                d_filter_hz: (5.0, 5.0, 5.0, 5.0, 5.0, 5.0),\n                out_max: (20.0, 20.0, 20.0, 50.0, 50.0, 50.0),\n            ),"
        )
    };
    let good = pid("(2.0, 2.0, 1.0, 0.3, 0.3, 0.3)");
    // Rk4 would call the law at every stage, Dormand-Prince at trial steps
    // back in time: refused at the law.
    let adaptive = paper.replace(
        "integrator: Rk4",
        "integrator: DormandPrince(rtol: 1e-8, atol: 1e-9, max_dt_s: 0.01, min_dt_s: 1e-9)",
    );
    for text in [&paper, &adaptive] {
        let (field, _, line) = invalid(&text.replace(ntsmc, &good));
        assert_eq!(field, "controllers[0].law");
        assert!(line.contains("law: Pid("), "{line}");
    }
    // With a hold it is accepted; a bad gain is named at its line.
    let held = paper.replace("integrator: Rk4", "integrator: ZohRk4(control_dt_s: 0.01)");
    Scenario::from_ron(&held.replace(ntsmc, &good), Path::new("pid.ron")).unwrap();
    let bad = held.replace(ntsmc, &pid("(2.0, 0.0, 1.0, 0.3, 0.3, 0.3)"));
    let (field, _, line) = invalid(&bad);
    assert_eq!(field, "controllers[0].law.vel_max[1]");
    assert!(line.contains("vel_max: (2.0, 0.0"), "{line}");
}
