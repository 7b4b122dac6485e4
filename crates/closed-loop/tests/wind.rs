//! Wind in the runner: still air flies the bits of no wind, in the
//! continuous and the sampled loop; a PID holds a damped airship against a
//! steady wind with exactly its drag and Munk moment; windy samples give
//! the same bits alone and in lock-step, each with its own gusts; the
//! adaptive integrator flies the same air; a plant that does not model
//! moving air is refused wind rather than flown in still air.

use std::path::Path;

use airship_model::{Airship, Vec6};
use closed_loop::{
    ClosedLoop, IntegratorConfig, Isa, Observer, Outcome, Refusal, Sample, StepView,
};
use controllers::ControllerConfig;
use disturbances::{DisturbanceModel, DisturbanceSet};
use sim_runner::Scenario;

use crate::lockstep::{Recorder, same_bits};
use crate::root;

/// The Cloudship of `scenarios/actuated.ron` (PX4's airship model, its
/// drag reduced to the diagonal form), held at a point by the sampled PID,
/// in the winds `winds`.
fn held(winds: &str) -> Scenario {
    let text = format!(
        r#"(
    name: "held-in-wind",
    airship: (
        m_kg: 7.315,
        m_u_kg: 0.341, m_v_kg: 6.896, m_w_kg: 6.896,
        i_x_kg_m2: 1.797, i_y_kg_m2: 4.958, i_z_kg_m2: 7.985,
        i_p_kg_m2: 0.039, i_q_kg_m2: 4.514, i_r_kg_m2: 4.514,
        x_c_m: -0.024, y_c_m: 0.0, z_c_m: -0.495,
        damping: (
            linear: (0.0, 7.4, 7.4, 3.0, 17.5, 17.5),
            quadratic: (0.2144, 0.357, 0.357, 0.0, 0.0, 0.0),
        ),
    ),
    initial: (
        pose: (x_m: 0.0, y_m: 0.0, z_m: 10.0, roll_rad: 0.0, pitch_rad: 0.0, yaw_rad: 0.0),
        velocity: (u_m_s: 0.0, v_m_s: 0.0, w_m_s: 0.0, p_rad_s: 0.0, q_rad_s: 0.0, r_rad_s: 0.0),
    ),
    reference: PerAxis(z: [Constant(10.0)]),
    disturbances: [{winds}],
    sim: (t_end_s: 200.0, dt_s: 0.005, integrator: ZohRk4(control_dt_s: 0.01), log_interval_s: 1.0),
    controllers: [
        (
            label: "pid",
            law: Pid(
                pos_p: (0.4, 0.4, 0.4, 1.0, 1.0, 1.0),
                vel_max: (2.0, 2.0, 1.0, 0.3, 0.3, 0.3),
                vel_p: (10.0, 10.0, 10.0, 100.0, 100.0, 100.0),
                vel_i: (5.0, 5.0, 5.0, 50.0, 50.0, 50.0),
                vel_d: (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                i_max: (20.0, 20.0, 20.0, 50.0, 50.0, 50.0),
                d_filter_hz: (5.0, 5.0, 5.0, 5.0, 5.0, 5.0),
                out_max: (20.0, 20.0, 20.0, 50.0, 50.0, 50.0),
            ),
        ),
    ],
)"#
    );
    Scenario::from_ron(&text, Path::new("held.ron")).unwrap()
}

/// The law's wrench at the last sample.
#[derive(Default)]
struct LastTau(Vec6);

impl Observer for LastTau {
    fn observe(&mut self, s: &StepView<'_>) {
        self.0 = *s.tau;
    }
}

#[test]
fn a_pid_holds_a_damped_airship_against_a_steady_wind_with_its_drag() {
    // A 2 m/s wind towards the north-east (45° off the nose): the relative
    // velocity is (-sqrt 2, -sqrt 2, 0) in the body frame, so the hull
    // needs each axis' drag (d_lin + d_quad |v_r|) v_r, the Munk moment
    // (m_v - m_u) u_r v_r that turns it broadside to the wind, and, as in
    // still air, the pitch moment of its buoyancy 2.4 cm behind the CG.
    let h = std::f64::consts::SQRT_2;
    let p = held(&format!("SteadyWind(velocity_m_s: ({h:?}, {h:?}, 0.0))"))
        .prepare()
        .unwrap();
    let law = p.controllers[0];
    let mut last = LastTau::default();
    let run = closed_loop::fly_one(&p.flight(), &law, &p.sample(), &mut last);
    assert_eq!(run.outcome, Outcome::Completed, "{run:?}");
    let drag = |lin: f64, quad: f64| -(lin + quad * h) * h;
    let buoyancy_n = 7.315 * airship_model::G0_M_S2;
    let expected = [
        drag(0.0, 0.2144),
        drag(7.4, 0.357),
        0.0,
        0.0,
        0.024 * buoyancy_n,
        (6.896 - 0.341) * 2.0,
    ];
    for i in 0..6 {
        assert!(
            (last.0[i] - expected[i]).abs() < 1e-3 * (1.0 + expected[i].abs()),
            "axis {i}: {:?} vs {expected:?}",
            last.0
        );
    }
    assert!(run.metrics.final_position_error_m < 1e-6, "{run:?}");
    // In still air the same hold needs the buoyancy's moment alone.
    let p = held("").prepare().unwrap();
    let law = p.controllers[0];
    let mut calm = LastTau::default();
    closed_loop::fly_one(&p.flight(), &law, &p.sample(), &mut calm);
    let still = [0.0, 0.0, 0.0, 0.0, expected[4], 0.0];
    for i in 0..6 {
        assert!((calm.0[i] - still[i]).abs() < 1e-6, "{:?}", calm.0);
    }
}

fn sampled(t_end_s: f64) -> Scenario {
    let mut s = Scenario::load(&root().join("scenarios/sampled.ron")).unwrap();
    s.sim.t_end_s = t_end_s;
    s.controllers.truncate(2);
    s
}

fn calm_winds() -> [DisturbanceModel; 2] {
    [
        DisturbanceModel::SteadyWind {
            velocity_m_s: [0.0; 3],
        },
        DisturbanceModel::DrydenWind(disturbances::Dryden {
            sigma_m_s: [0.0; 3],
            length_scale_m: [200.0, 200.0, 50.0],
            airspeed_m_s: 3.0,
            n_components: 16,
            seed: 4,
            force_per_m_s: None,
            azimuth_rad: 0.0,
        }),
    ]
}

#[test]
fn still_air_flies_the_bits_of_no_wind() {
    let paper = {
        let mut s = Scenario::paper();
        s.sim.t_end_s = 3.0;
        s
    };
    for base in [paper, sampled(3.0)] {
        let mut calm = base.clone();
        calm.disturbances.extend(calm_winds());
        let (a, b) = (base.prepare().unwrap(), calm.prepare().unwrap());
        assert!(!b.disturbances.has_wind());
        for (la, lb) in a.controllers.iter().zip(&b.controllers) {
            let (la, lb) = (*la, *lb);
            let (mut ra, mut rb) = (Recorder::default(), Recorder::default());
            let sa = closed_loop::fly_one(&a.flight(), &la, &a.sample(), &mut ra);
            let sb = closed_loop::fly_one(&b.flight(), &lb, &b.sample(), &mut rb);
            assert!(same_bits(&sa, &sb), "{} {sa:?}\n{sb:?}", base.name);
            assert_eq!(ra, rb);
        }
    }
    // A wind that moves air is another run.
    let mut windy = sampled(3.0);
    windy.disturbances.push(DisturbanceModel::SteadyWind {
        velocity_m_s: [1.0, 0.0, 0.0],
    });
    let (a, b) = (sampled(3.0).prepare().unwrap(), windy.prepare().unwrap());
    let law = a.controllers[0];
    let sa = closed_loop::fly_one(&a.flight(), &law, &a.sample(), &mut ());
    let law = b.controllers[0];
    let sb = closed_loop::fly_one(&b.flight(), &law, &b.sample(), &mut ());
    assert!(!same_bits(&sa, &sb));
}

/// `sampled.ron` on the damped hull in a steady wind with Dryden gusts.
fn gusty(t_end_s: f64) -> Scenario {
    let mut s = sampled(t_end_s);
    s.airship.damping = held("").airship.damping;
    s.disturbances.extend([
        DisturbanceModel::SteadyWind {
            velocity_m_s: [1.5, -1.0, 0.0],
        },
        DisturbanceModel::DrydenWind(disturbances::Dryden {
            sigma_m_s: [0.5, 0.5, 0.3],
            length_scale_m: [200.0, 200.0, 50.0],
            airspeed_m_s: 2.0,
            n_components: 32,
            seed: 9,
            force_per_m_s: None,
            azimuth_rad: 0.6,
        }),
    ]);
    s
}

#[test]
fn windy_samples_give_the_same_bits_alone_and_in_lock_step() {
    let scenario = gusty(3.0);
    let p = scenario.prepare().unwrap();
    let n = 6;
    let plants: Vec<Airship> = (0..n)
        .map(|k| {
            let params = scenario.dispersion.sample_params(&scenario.airship, 3, k);
            Airship::new(params.unwrap()).unwrap()
        })
        .collect();
    // Each sample's own gust seed.
    let models: Vec<Vec<DisturbanceModel>> = (0..n)
        .map(|k| {
            scenario
                .disturbances
                .iter()
                .map(|d| d.for_sample(k))
                .collect()
        })
        .collect();
    // The group flies tabulated winds, as a batch's samples do; alone,
    // each sample computes its knots on the fly.
    let plain: Vec<DisturbanceSet> = models
        .iter()
        .map(|m| DisturbanceSet::from_models(m).unwrap())
        .collect();
    let mut sets = plain.clone();
    for s in &mut sets {
        s.tabulate(scenario.sim.t_end_s);
    }
    use disturbances::Disturbance;
    let gust = |k: usize| sets[k].air(1.0).unwrap().velocity_m_s;
    assert_ne!(gust(0), gust(1), "each sample its own gusts");
    let samples: Vec<Sample<'_>> = (0..n as usize)
        .map(|k| Sample {
            plant: &plants[k],
            disturbances: &sets[k],
            models: &models[k],
            sensors: None,
        })
        .collect();
    for isa in [Isa::detect(), Isa::baseline()] {
        for law in &p.controllers {
            let flown =
                closed_loop::fly_samples(&p.flight(), law, &samples, isa, Recorder::default);
            for (k, (summary, rec)) in flown.iter().enumerate() {
                assert_eq!(summary.outcome, Outcome::Completed, "{summary:?}");
                let alone_law = *law;
                let mut alone_rec = Recorder::default();
                let s = &Sample {
                    disturbances: &plain[k],
                    ..samples[k]
                };
                let alone = closed_loop::fly_one(&p.flight(), &alone_law, s, &mut alone_rec);
                assert!(same_bits(&alone, summary), "{isa} sample {k}");
                assert_eq!(&alone_rec, rec, "{isa} sample {k}");
            }
            for k in 1..n as usize {
                assert_ne!(flown[0].0.metrics.iae, flown[k].0.metrics.iae);
            }
        }
    }
    // A group mixing wind and still air flies one by one, each in its own air.
    let still = DisturbanceSet::none();
    let mixed = [
        samples[0],
        Sample {
            disturbances: &still,
            models: &[],
            ..samples[1]
        },
    ];
    let law = &p.controllers[0];
    let flown =
        closed_loop::fly_samples(&p.flight(), law, &mixed, Isa::detect(), Recorder::default);
    for (k, (summary, _)) in flown.iter().enumerate() {
        let alone_law = *law;
        let alone = closed_loop::fly_one(&p.flight(), &alone_law, &mixed[k], &mut ());
        assert!(same_bits(&alone, summary), "mixed sample {k}");
    }
}

#[test]
fn dormand_prince_flies_the_same_air() {
    // The paper's continuous TS-NTSMC (with a boundary layer, which an
    // adaptive step can resolve) on the damped hull in a gusty wind: RK4
    // at 1 ms and Dormand-Prince agree.
    let mut s = Scenario::paper();
    s.sim.t_end_s = 2.0;
    s.controllers.truncate(2);
    s.controllers.remove(0);
    if let ControllerConfig::TsNtsmc(p) = &mut s.controllers[0].law {
        p.delta = 0.05;
    }
    s.airship.damping = held("").airship.damping;
    s.disturbances = gusty(1.0).disturbances;
    let rk4 = s.prepare().unwrap();
    s.sim.integrator = IntegratorConfig::DormandPrince {
        rtol: 1e-9,
        atol: 1e-10,
        max_dt_s: 0.01,
        min_dt_s: 1e-12,
    };
    let dp = s.prepare().unwrap();
    let fly = |p: &sim_runner::Prepared| {
        closed_loop::fly_one(&p.flight(), &p.controllers[0], &p.sample(), &mut ())
    };
    let (a, b) = (fly(&rk4), fly(&dp));
    assert_eq!(b.outcome, Outcome::Completed, "{b:?}");
    for i in 0..6 {
        let (x, y) = (a.final_state.eta[i], b.final_state.eta[i]);
        assert!(
            (x - y).abs() < 1e-7 * (1.0 + x.abs()),
            "eta[{i}]: {x} vs {y}"
        );
    }
    // And the wind changed the flight.
    s.disturbances.truncate(1);
    let calm = fly(&s.prepare().unwrap());
    assert!((calm.final_state.eta[0] - b.final_state.eta[0]).abs() > 1e-4);
}

#[test]
fn a_plant_that_does_not_model_air_is_refused_wind() {
    use crate::user_plant::DraggyAirship;
    let mut scenario = Scenario::paper();
    scenario.sim.t_end_s = 1.0;
    scenario.disturbances.push(DisturbanceModel::SteadyWind {
        velocity_m_s: [1.0, 0.0, 0.0],
    });
    let p = scenario.prepare().unwrap();
    let plant = DraggyAirship {
        hull: Airship::paper(),
        drag_n_s2_m2: [0.02, 0.05, 0.05],
    };
    let mut cl =
        ClosedLoop::new(plant, p.controllers[1], &p.reference).with_disturbance(&p.disturbances);
    let mut sim = p.sim;
    for integrator in [
        sim.integrator,
        IntegratorConfig::DormandPrince {
            rtol: 1e-8,
            atol: 1e-9,
            max_dt_s: 0.01,
            min_dt_s: 1e-9,
        },
    ] {
        sim.integrator = integrator;
        assert_eq!(
            cl.refusal(&p.initial, &sim),
            Some(Refusal::WindWithoutAir),
            "{integrator:?}"
        );
        let run = cl.run(p.initial, &sim, &mut ()).unwrap();
        match &run.outcome {
            Outcome::Diverged { why, time_s } => {
                assert!(why.contains("does not model moving air"), "{why}");
                assert_eq!(*time_s, 0.0);
            }
            other => panic!("{integrator:?}: {other:?}"),
        }
    }
}
