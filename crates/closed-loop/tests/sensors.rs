//! Sensors in the runner: measurements that are exact at the law's rate
//! fly the bits of perfect ones; the law sees each measurement
//! `latency_samples` late; noisy samples give the same bits alone and in
//! lock-step; noise shows in the metrics; a scenario that would read
//! sensors at RK4's trial states is refused (see `validation.rs`), and the
//! direct API flies no sensors with Dormand-Prince.

use airship_model::{Airship, Kinematics, State};
use closed_loop::{ClosedLoop, Isa, Observer, Outcome, RunSummary, Sample, StepView};
use controllers::{AnyController, ControlOutput, Controller, RefSample};
use sensors::{Channel3, NoisySensors, SensorConfig};
use sim_runner::{Prepared, Scenario};

use crate::lockstep::{Recorder, same_bits};
use crate::root;

fn sampled(t_end_s: f64, sensors: SensorConfig) -> Scenario {
    let mut s = Scenario::load(&root().join("scenarios/sampled.ron")).unwrap();
    s.sim.t_end_s = t_end_s;
    s.sensors = sensors;
    // The PID and the linear SMC (the TS-NTSMC diverges at a 10 ms hold).
    s.controllers.truncate(2);
    s
}

fn exact(rate_hz: f64, latency_samples: u32) -> SensorConfig {
    SensorConfig::Noisy(NoisySensors {
        rate_hz,
        latency_samples,
        seed: 5,
        ..NoisySensors::default()
    })
}

fn noisy(dispersion: f64) -> SensorConfig {
    SensorConfig::Noisy(NoisySensors {
        rate_hz: 100.0,
        latency_samples: 1,
        position_m: Channel3 {
            noise: [0.05, 0.05, 0.1],
            bias: [0.2, 0.2, 0.3],
            bias_tau_s: [60.0; 3],
        },
        attitude_rad: Channel3 {
            noise: [2e-3; 3],
            ..Channel3::default()
        },
        velocity_m_s: Channel3 {
            noise: [0.05; 3],
            ..Channel3::default()
        },
        rate_rad_s: Channel3 {
            noise: [2e-3; 3],
            bias: [1e-3; 3],
            bias_tau_s: [300.0; 3],
        },
        seed: 11,
        dispersion,
        estimator: sensors::EstimatorConfig::Raw,
    })
}

fn alone(p: &Prepared) -> Vec<(RunSummary, Recorder)> {
    p.controllers
        .iter()
        .map(|law| {
            let mut rec = Recorder::default();
            let s = closed_loop::fly_one(&p.flight(), law, &p.sample(), &mut rec);
            (s, rec)
        })
        .collect()
}

#[test]
fn exact_measurements_at_the_laws_rate_fly_the_bits_of_perfect_ones() {
    let perfect = alone(&sampled(5.0, SensorConfig::Perfect).prepare().unwrap());
    // At the law's rate, and ten times faster (the latest measurement at
    // each update is of that update's state).
    for rate in [100.0, 1000.0] {
        let sensed = alone(&sampled(5.0, exact(rate, 0)).prepare().unwrap());
        for ((a, ra), (b, rb)) in perfect.iter().zip(&sensed) {
            assert!(same_bits(a, b), "{rate} Hz: {a:?}\n{b:?}");
            assert_eq!(ra, rb, "{rate} Hz: the observed samples");
        }
    }
    // Late or slower measurements are another run.
    for cfg in [exact(100.0, 1), exact(50.0, 0)] {
        let late = alone(&sampled(5.0, cfg).prepare().unwrap());
        assert!(!same_bits(&perfect[0].0, &late[0].0), "{cfg:?}");
    }
}

/// Records the state the law is given at each update.
struct Seen(AnyController, Vec<(f64, State)>);

impl Controller for Seen {
    fn control(&mut self, t: f64, x: &State, kin: &Kinematics, r: &RefSample) -> ControlOutput {
        self.1.push((t, *x));
        self.0.control(t, x, kin, r)
    }

    fn reset(&mut self) {
        self.0.reset();
        self.1.clear();
    }

    fn is_sampled(&self) -> bool {
        self.0.is_sampled()
    }
}

/// Keeps the true state at every step.
#[derive(Default)]
struct Truth(Vec<(f64, State)>);

impl Observer for Truth {
    fn observe(&mut self, s: &StepView<'_>) {
        self.0.push((s.time_s, *s.state));
    }
}

fn fly_seen(p: &Prepared, law: AnyController) -> (RunSummary, Vec<(f64, State)>, Truth) {
    let mut truth = Truth::default();
    let mut cl = ClosedLoop::new(p.plant, Seen(law, Vec::new()), &p.reference)
        .with_disturbance(&p.disturbances)
        .with_sensors(p.sensors.as_ref());
    let s = cl.run(p.initial, &p.sim, &mut truth).unwrap();
    (s, cl.law().1.clone(), truth)
}

#[test]
fn the_law_sees_each_measurement_latency_samples_late() {
    // Measurements at 50 Hz, two samples late; the law at 100 Hz.
    let p = sampled(1.0, exact(50.0, 2)).prepare().unwrap();
    let (run, seen, truth) = fly_seen(&p, p.controllers[1]);
    assert_eq!(run.outcome, Outcome::Completed);
    // One update per 10 ms, at 0, 0.01, ..., 1.0 s (the last at the end).
    assert_eq!(seen.len(), 101);
    // The truth at every step, and the final state last.
    assert_eq!(truth.0.len(), 1001);
    for (j, (t, x)) in seen.iter().enumerate() {
        assert_eq!(*t, j as f64 * 0.01);
        // Update j (step 10 j) follows measurement floor(j / 2) (taken at
        // step 20 floor(j / 2)); the law is given the one two before it,
        // or the first.
        let given = 20 * (j / 2).saturating_sub(2);
        assert_eq!(x, &truth.0[given].1, "update {j} at {t} s");
    }
}

#[test]
fn no_sensors_fly_with_dormand_prince() {
    let mut p = sampled(1.0, exact(100.0, 0)).prepare().unwrap();
    p.sim.integrator = closed_loop::IntegratorConfig::DormandPrince {
        rtol: 1e-8,
        atol: 1e-9,
        max_dt_s: 0.01,
        min_dt_s: 1e-9,
    };
    let (run, seen, _) = fly_seen(&p, p.controllers[1]);
    assert!(
        matches!(&run.outcome, Outcome::Diverged { why, .. } if why.contains("sensors are sampled")),
        "{:?}",
        run.outcome
    );
    assert!(seen.is_empty());
}

#[test]
fn noisy_samples_give_the_same_bits_alone_and_in_lock_step() {
    noisy_lanes(noisy(0.2));
    // And behind the Kalman filter, whose state is each lane's own.
    let SensorConfig::Noisy(mut kit) = noisy(0.2) else {
        unreachable!()
    };
    kit.estimator = sensors::EstimatorConfig::Kalman(sensors::KalmanConfig {
        accel_psd: [0.5, 0.5, 0.5, 0.05, 0.05, 0.05],
        use_velocity: true,
    });
    noisy_lanes(SensorConfig::Noisy(kit));
}

/// Six samples with the sensors `cfg`, alone and through `fly_samples`.
fn noisy_lanes(cfg: SensorConfig) {
    let scenario = sampled(3.0, cfg);
    let p = scenario.prepare().unwrap();
    let model = p.sensors.as_ref().unwrap();
    let plants: Vec<Airship> = (0..6)
        .map(|k| {
            let params = scenario.dispersion.sample_params(&scenario.airship, 3, k);
            Airship::new(params.unwrap()).unwrap()
        })
        .collect();
    let models: Vec<_> = (0..6).map(|k| model.for_sample(k)).collect();
    let samples: Vec<Sample<'_>> = (0..6)
        .map(|k| Sample {
            plant: &plants[k],
            disturbances: &p.disturbances,
            models: &[],
            sensors: Some(&models[k]),
        })
        .collect();
    // Six samples: a group of four and a padded group of two (the pads
    // copy the last sample's sensors), against single runs.
    if Isa::detect().lanes() != 4 {
        eprintln!("no AVX2 here: the samples fly one by one, not in lock-step");
    }
    for isa in [Isa::detect(), Isa::baseline()] {
        for law in &p.controllers {
            let flown =
                closed_loop::fly_samples(&p.flight(), law, &samples, isa, Recorder::default);
            for (k, (summary, rec)) in flown.iter().enumerate() {
                let alone_law = *law;
                let mut alone_rec = Recorder::default();
                let s = &samples[k];
                let alone = closed_loop::fly_one(&p.flight(), &alone_law, s, &mut alone_rec);
                assert!(same_bits(&alone, summary), "{isa} sample {k}");
                assert_eq!(&alone_rec, rec, "{isa} sample {k}");
            }
            // Each sample has its own noise: no two runs alike.
            for k in 1..6 {
                assert_ne!(flown[0].0.metrics.iae, flown[k].0.metrics.iae);
            }
        }
    }
}

#[test]
fn noise_shows_in_the_chattering() {
    let perfect = alone(&sampled(20.0, SensorConfig::Perfect).prepare().unwrap());
    let sensed = alone(&sampled(20.0, noisy(0.0)).prepare().unwrap());
    for ((a, _), (b, _)) in perfect.iter().zip(&sensed) {
        assert_eq!(b.outcome, Outcome::Completed, "{b:?}");
        assert!(
            b.metrics.chattering > 3.0 * a.metrics.chattering,
            "chattering {} with noise, {} without",
            b.metrics.chattering,
            a.metrics.chattering
        );
    }
}

#[test]
fn a_kalman_filter_gives_the_laws_a_rate_their_sensors_do_not_measure_cleanly() {
    // A good position fix and a velocity so noisy (1 m/s, 0.05 rad/s) that
    // the laws are better off differentiating the position: the filter's
    // runs chatter less and end closer than the raw ones, law by law.
    let kit = |estimator| {
        SensorConfig::Noisy(NoisySensors {
            rate_hz: 100.0,
            position_m: Channel3 {
                noise: [0.02; 3],
                ..Channel3::default()
            },
            attitude_rad: Channel3 {
                noise: [2e-3; 3],
                ..Channel3::default()
            },
            velocity_m_s: Channel3 {
                noise: [1.0; 3],
                ..Channel3::default()
            },
            rate_rad_s: Channel3 {
                noise: [0.05; 3],
                ..Channel3::default()
            },
            seed: 4,
            estimator,
            ..NoisySensors::default()
        })
    };
    let filter = sensors::EstimatorConfig::Kalman(sensors::KalmanConfig {
        accel_psd: [0.5, 0.5, 0.5, 0.05, 0.05, 0.05],
        use_velocity: false,
    });
    let raw = alone(
        &sampled(60.0, kit(sensors::EstimatorConfig::Raw))
            .prepare()
            .unwrap(),
    );
    let filtered = alone(&sampled(60.0, kit(filter)).prepare().unwrap());
    for ((r, _), (f, _)) in raw.iter().zip(&filtered) {
        assert_eq!(r.outcome, Outcome::Completed, "{r:?}");
        assert_eq!(f.outcome, Outcome::Completed, "{f:?}");
        assert!(
            f.metrics.chattering < 0.5 * r.metrics.chattering,
            "chattering {} filtered, {} raw",
            f.metrics.chattering,
            r.metrics.chattering
        );
        assert!(
            f.metrics.final_position_error_m < r.metrics.final_position_error_m,
            "final error {} filtered, {} raw",
            f.metrics.final_position_error_m,
            r.metrics.final_position_error_m
        );
    }
}

#[test]
fn sensors_built_for_another_step_and_mixed_groups_are_handled() {
    // Built at dt = 1 ms, flown at 0.5 ms: an outcome, not another rate.
    let p = sampled(1.0, exact(100.0, 0)).prepare().unwrap();
    let mut q = sampled(1.0, SensorConfig::Perfect);
    q.sim.dt_s = 5e-4;
    q.sim.integrator = closed_loop::IntegratorConfig::ZohRk4 { control_dt_s: 0.01 };
    let q = q.prepare().unwrap();
    let law = q.controllers[1];
    let sample = Sample {
        plant: &q.plant,
        disturbances: &q.disturbances,
        models: &[],
        sensors: p.sensors.as_ref(),
    };
    let run = closed_loop::fly_one(&q.flight(), &law, &sample, &mut ());
    assert!(
        matches!(&run.outcome, Outcome::Diverged { why, .. } if why.contains("built for 10 steps")),
        "{:?}",
        run.outcome
    );
    // A group mixing samples with and without sensors (no scenario makes
    // one) flies one by one: each sample gets its own single run.
    let model = p.sensors.as_ref().unwrap();
    let mixed: Vec<Sample<'_>> = (0..4)
        .map(|k| Sample {
            plant: &p.plant,
            disturbances: &p.disturbances,
            models: &[],
            sensors: (k % 2 == 0).then_some(model),
        })
        .collect();
    let flown =
        closed_loop::fly_samples(&p.flight(), &p.controllers[1], &mixed, Isa::detect(), || ());
    for (s, (summary, _)) in mixed.iter().zip(&flown) {
        let law = p.controllers[1];
        let alone = closed_loop::fly_one(&p.flight(), &law, s, &mut ());
        assert!(same_bits(&alone, summary));
    }
}
