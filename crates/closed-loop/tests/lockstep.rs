//! Lock-step runs give each sample the bits a single run gives it.

use airship_model::{Airship, State, Vec6};
use closed_loop::{Isa, Observer, RunSummary, Sample, StepView, fly_one, fly_samples};
use controllers::{AnyController, AnyLaw};
use sim_runner::{Prepared, Scenario};

use crate::root;

/// Keeps every logged step: time, state, u and the body wrench.
#[derive(Default, PartialEq, Debug)]
pub(crate) struct Recorder(Vec<(f64, State, Vec6, Vec6)>);

impl Observer for Recorder {
    fn observe(&mut self, s: &StepView<'_>) {
        if s.log {
            self.0.push((s.time_s, *s.state, s.control.u, *s.tau));
        }
    }
}

/// `law` alone on `plant` with `disturbances` and the scenario's flight
/// and sensors: what a batch flies for a lone sample.
pub(crate) fn alone(
    p: &Prepared,
    law: &AnyController,
    plant: &Airship,
    disturbances: &disturbances::DisturbanceSet,
    observer: &mut dyn Observer,
) -> RunSummary {
    let sample = Sample {
        plant,
        disturbances,
        models: &[],
        sensors: p.sensors.as_ref(),
    };
    fly_one(&p.flight(), law, &sample, observer)
}

/// Bit-level equality of two summaries (`PartialEq` would equate 0 and -0).
pub(crate) fn same_bits(a: &RunSummary, b: &RunSummary) -> bool {
    format!("{a:?}") == format!("{b:?}")
        && a.final_state
            .eta
            .iter()
            .chain(&a.final_state.nu)
            .map(|v| v.to_bits())
            .eq(b
                .final_state
                .eta
                .iter()
                .chain(&b.final_state.nu)
                .map(|v| v.to_bits()))
}

/// Flies samples `first..first + 4` of the paper's batch with the TS-NTSMC,
/// alone and in lock-step, `t_end_s` long, with `tweak` applied to the
/// scenario.
fn compare(first: u64, t_end_s: f64, tweak: impl Fn(&mut Scenario)) -> Vec<RunSummary> {
    compare_law(first, t_end_s, tweak, |c| {
        matches!(c.law(), AnyLaw::TsNtsmc(_))
    })
}

/// [`compare`] with the first law of the scenario that `pick` accepts.
/// Both sides go through the loop core's non-generic entry points
/// ([`fly_samples`] and [`fly_one`]), which are the loops a batch flies,
/// compiled once in the library: a generic call here would compile the
/// loop again for this binary (minutes of CI).
fn compare_law(
    first: u64,
    t_end_s: f64,
    tweak: impl Fn(&mut Scenario),
    pick: impl Fn(&AnyController) -> bool,
) -> Vec<RunSummary> {
    let mut scenario = Scenario::load(&root().join("scenarios/paper.ron")).unwrap();
    scenario.sim.t_end_s = t_end_s;
    tweak(&mut scenario);
    let prepared = scenario.prepare().unwrap();
    let law = *prepared
        .controllers
        .iter()
        .find(|c| pick(c))
        .expect("the law is in the scenario");
    let plants: Vec<Airship> = (first..first + 4)
        .map(|k| {
            Airship::new(
                scenario
                    .dispersion
                    .sample_params(&scenario.airship, 7, k)
                    .unwrap(),
            )
            .unwrap()
        })
        .collect();
    let alone: Vec<(RunSummary, Recorder)> = plants
        .iter()
        .map(|p| {
            let mut rec = Recorder::default();
            let s = alone(&prepared, &law, p, &prepared.disturbances, &mut rec);
            (s, rec)
        })
        .collect();
    let samples: Vec<Sample<'_>> = plants
        .iter()
        .map(|plant| Sample {
            plant,
            disturbances: &prepared.disturbances,
            models: &[],
            sensors: None,
        })
        .collect();
    let isa = Isa::detect();
    if isa.lanes() != 4 {
        eprintln!("no AVX2 here: fly_samples flies these one by one, not in lock-step");
    }
    let together = fly_samples(&prepared.flight(), &law, &samples, isa, Recorder::default);
    let mut summaries = Vec::new();
    for (l, (summary, rec)) in together.into_iter().enumerate() {
        assert!(
            same_bits(&alone[l].0, &summary),
            "sample {} ({isa}): alone {:?}\nlock-step {:?}",
            first + l as u64,
            alone[l].0,
            summary
        );
        assert_eq!(
            alone[l].1,
            rec,
            "sample {}: the observed samples",
            first + l as u64
        );
        summaries.push(summary);
    }
    summaries
}

#[test]
fn lockstep_runs_give_the_bits_of_single_runs() {
    let runs = compare(0, 25.0, |_| {});
    assert!(runs.iter().all(|r| r.outcome.name() == "completed"));
    assert!(runs.iter().all(|r| r.metrics.convergence_time_s.is_some()));
}

#[test]
fn lanes_that_diverge_retire_with_their_own_outcome() {
    // Tight rate bounds: each perturbed airship overshoots them at its own
    // time (or not at all), and the others go on flying.
    let runs = compare(8, 12.0, |s| s.sim.bounds.max_rate_rad_s = 0.002);
    let times: Vec<_> = runs
        .iter()
        .filter_map(|r| match &r.outcome {
            closed_loop::Outcome::Diverged { time_s: t_s, .. } => Some(*t_s),
            _ => None,
        })
        .collect();
    assert!(
        !times.is_empty() && times.len() < 4,
        "some lanes diverged and some flew on: {runs:?}"
    );
}

#[test]
fn the_ntsmc_in_lock_step_gives_the_bits_of_single_runs() {
    // Samples 0..8 over 8 s: the paper's NTSMC diverges on some perturbed
    // airships at 4-7 s (body rates run away) and flies on with others.
    let mut outcomes = Vec::new();
    for first in [0, 4] {
        let runs = compare_law(first, 8.0, |_| {}, |c| matches!(c.law(), AnyLaw::Ntsmc(_)));
        outcomes.extend(runs.iter().map(|r| r.outcome.name()));
    }
    assert!(
        outcomes.contains(&"completed") && outcomes.contains(&"diverged"),
        "both kinds of lane: {outcomes:?}"
    );
}

#[test]
fn the_linear_smc_in_lock_step_gives_the_bits_of_single_runs() {
    // The baseline law added to the paper's scenario, with and without a
    // boundary layer (phi = 0 is the pure sign, the other branch of sat).
    for phi in [0.05, 0.0] {
        let runs = compare_law(
            0,
            20.0,
            |s| {
                let mut law = controllers::LinearSmcParams::example();
                law.phi = [phi; 6];
                s.controllers.push(sim_runner::ControllerEntry {
                    label: "linear".into(),
                    display: None,
                    law: controllers::ControllerConfig::LinearSmc(law),
                    paper_convergence_s: None,
                    disturbance_observer: None,
                });
            },
            |c| matches!(c.law(), AnyLaw::LinearSmc(_)),
        );
        assert!(
            runs.iter().all(|r| r.outcome.name() == "completed"),
            "{runs:?}"
        );
    }
}

/// A Monte Carlo group through the runner's batch API gives each sample
/// what `fly_one` gives it alone, for every law of the helix scenario
/// (linear SMC included) and per-sample gusts (lanes with their own
/// disturbances), on both instruction sets.
#[test]
fn fly_samples_gives_each_sample_its_single_run() {
    let mut scenario = Scenario::load(&root().join("scenarios/helix_gusts.ron")).unwrap();
    scenario.sim.t_end_s = 5.0;
    let p = scenario.prepare().unwrap();
    let plants: Vec<Airship> = (0..5)
        .map(|k| {
            Airship::new(
                scenario
                    .dispersion
                    .sample_params(&scenario.airship, 3, k)
                    .unwrap(),
            )
            .unwrap()
        })
        .collect();
    let models: Vec<Vec<disturbances::DisturbanceModel>> = (0..5)
        .map(|k| {
            scenario
                .disturbances
                .iter()
                .map(|d| d.for_sample(k))
                .collect()
        })
        .collect();
    let dists: Vec<disturbances::DisturbanceSet> = models
        .iter()
        .map(|m| disturbances::DisturbanceSet::from_models(m).unwrap())
        .collect();
    let samples: Vec<Sample<'_>> = (0..5)
        .map(|k| Sample {
            plant: &plants[k],
            disturbances: &dists[k],
            models: &models[k],
            sensors: None,
        })
        .collect();
    for isa in [Isa::detect(), Isa::baseline()] {
        for law in &p.controllers {
            let flown = fly_samples(&p.flight(), law, &samples, isa, Recorder::default);
            assert_eq!(flown.len(), 5);
            for (k, (summary, rec)) in flown.iter().enumerate() {
                let mut alone_rec = Recorder::default();
                let alone = alone(&p, law, &plants[k], &dists[k], &mut alone_rec);
                assert!(same_bits(&alone, summary), "{isa} sample {k}");
                assert_eq!(&alone_rec, rec, "{isa} sample {k}");
            }
        }
    }
}

#[test]
fn the_pid_in_lock_step_gives_the_bits_of_single_runs() {
    // A sampled law with a state (integrator, filtered derivative) per
    // lane, on a 100 Hz hold.
    let runs = compare_law(
        0,
        20.0,
        |s| {
            s.sim.integrator = closed_loop::IntegratorConfig::ZohRk4 { control_dt_s: 0.01 };
            s.controllers = vec![sim_runner::ControllerEntry {
                label: "pid".into(),
                display: None,
                law: controllers::ControllerConfig::Pid(controllers::PidParams::example()),
                paper_convergence_s: None,
                disturbance_observer: None,
            }];
        },
        |c| matches!(c.law(), AnyLaw::Pid(_)),
    );
    assert!(
        runs.iter().all(|r| r.outcome.name() == "completed"),
        "{runs:?}"
    );
}

#[test]
fn super_twisting_in_lock_step_gives_the_bits_of_single_runs() {
    // A sampled law with an integrator per axis and lane, on both of its
    // manifolds (the time-specified one with a zeta frozen per lane), with
    // and without the observer, on a 100 Hz hold over the dispersion.
    let linear = controllers::SuperTwistingParams {
        surface: controllers::StSurface::Linear {
            lambda: [0.2, 0.2, 0.2, 0.5, 0.5, 0.5],
        },
        bound: [0.2, 0.2, 0.2, 0.05, 0.05, 0.05],
        k1: [2.0, 2.0, 2.0, 1.0, 1.0, 1.0],
        input_gain: (0.85, 1.15),
    };
    for (params, observed) in [
        (controllers::SuperTwistingParams::example(20.0), false),
        (linear, false),
        (linear, true),
    ] {
        let runs = compare_law(
            0,
            20.0,
            |s| {
                s.sim.integrator = closed_loop::IntegratorConfig::ZohRk4 { control_dt_s: 0.01 };
                s.controllers = vec![sim_runner::ControllerEntry {
                    label: "sta".into(),
                    display: None,
                    law: controllers::ControllerConfig::SuperTwisting(params),
                    paper_convergence_s: None,
                    disturbance_observer: observed.then_some(controllers::DobParams {
                        bandwidth_rad_s: 1.0,
                    }),
                }];
            },
            |c| matches!(c.law(), AnyLaw::SuperTwisting(_)),
        );
        assert!(
            runs.iter().all(|r| r.outcome.name() == "completed"),
            "{params:?}, observed {observed}: {runs:?}"
        );
    }
}

#[test]
fn the_mpc_in_lock_step_gives_the_bits_of_single_runs() {
    // A planning law: a QP per lane and plan, each lane warm-started from
    // its own last plan, planning at 20 Hz inside a 100 Hz hold, with and
    // without the observer, over the dispersion. Its weights are for a
    // box, so it flies realistic.ron's airship (the paper's with drag) in
    // realistic.ron's box, lag and all, from the paper's start.
    let realistic = Scenario::load(&root().join("scenarios/realistic.ron")).unwrap();
    for observed in [false, true] {
        let runs = compare_law(
            0,
            8.0,
            |s| {
                s.sim.integrator = closed_loop::IntegratorConfig::ZohRk4 { control_dt_s: 0.01 };
                s.airship = realistic.airship;
                s.actuators = realistic.actuators.clone();
                s.controllers = vec![sim_runner::ControllerEntry {
                    label: "mpc".into(),
                    display: None,
                    law: controllers::ControllerConfig::Mpc(controllers::MpcParams::example()),
                    paper_convergence_s: None,
                    disturbance_observer: observed.then_some(controllers::DobParams {
                        bandwidth_rad_s: 1.0,
                    }),
                }];
            },
            |c| matches!(c.law(), AnyLaw::Mpc(_)),
        );
        assert!(
            runs.iter().all(|r| r.outcome.name() == "completed"),
            "observed {observed}: {runs:?}"
        );
    }
}

#[test]
fn observed_laws_in_lock_step_give_the_bits_of_single_runs() {
    // The disturbance observer keeps an estimate per lane: the NTSMC and
    // the TS-NTSMC with one, in the paper's lateral disturbance over the
    // ±15 % dispersion, each on the hold it flies (compare_law checks the
    // bits and the records). The NTSMC completes on a 100 Hz hold; the
    // paper's TS-NTSMC chatters by ±3e5 N from step to step even on a
    // one-step hold, which no observer can measure through (its module
    // says why), so only its bits are checked.
    for (kind, hold_s) in [("Ntsmc", 0.01), ("TsNtsmc", 0.001)] {
        let runs = compare_law(
            0,
            20.0,
            |s| {
                s.sim.integrator = closed_loop::IntegratorConfig::ZohRk4 {
                    control_dt_s: hold_s,
                };
                for c in &mut s.controllers {
                    c.disturbance_observer = Some(controllers::DobParams {
                        bandwidth_rad_s: 2.0,
                    });
                }
            },
            |c| c.law().kind() == kind && c.observer().is_some(),
        );
        if kind == "Ntsmc" {
            assert!(
                runs.iter().all(|r| r.outcome.name() == "completed"),
                "{kind}: {runs:?}"
            );
        }
    }
}
