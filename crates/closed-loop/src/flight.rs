//! Samples flown as a batch asks: these samples, this law, in the groups
//! the instruction set flies best ([`fly_samples`]), or one alone
//! ([`fly_one`]).
//!
//! Generic only in this thin shell: the loops are compiled once, in this
//! crate, for observers behind `&mut dyn Observer` (one indirect call a
//! step), so that no crate above compiles a dozen copies of the loop for
//! its own observer type (minutes of build each).

use actuators::{Channels, Ideal};
use airship_model::{Airship, Dynamics, F64x, State};
use controllers::{AnyController, Controller, GROUP_LANES, Lanes, LawVisitor};
use disturbances::{DisturbanceModel, DisturbanceSet};
use sensors::SensorModel;

use crate::ClosedLoop;
use crate::disturbance::PerLane;
use crate::lockstep::Isa;
use crate::observer::Observer;
use crate::outcome::RunSummary;
use crate::reference::PathReference;
use crate::settings::SimSettings;

/// What every sample of a batch shares: the initial state, the reference,
/// the settings and the actuators (a scenario's, prepared).
#[derive(Clone, Copy, Debug)]
pub struct Flight<'a> {
    /// `x(0)`.
    pub initial: State,
    /// The desired trajectory.
    pub reference: &'a PathReference,
    /// Integration settings and metric tolerances.
    pub sim: SimSettings,
    /// The actuators between the law and the plant (`None`: ideal).
    pub actuators: Option<&'a Channels>,
}

/// One sample of a batch: the airship it is and what disturbs it.
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// Its (perturbed) airship.
    pub plant: &'a Airship,
    /// Its disturbances, built.
    pub disturbances: &'a DisturbanceSet,
    /// The models they were built from: samples with equal models share
    /// one evaluation of their time parts in a group.
    pub models: &'a [DisturbanceModel],
    /// Its sensors (`None`: the law sees the true state). Every sample of a
    /// batch has sensors or none does.
    pub sensors: Option<&'a SensorModel>,
}

/// Flies `law` on `sample` from the flight's initial state, with its
/// reference, settings and actuators: one run, any integrator.
pub fn fly_one(
    flight: &Flight<'_>,
    law: &AnyController,
    sample: &Sample<'_>,
    observer: &mut dyn Observer,
) -> RunSummary {
    law.visit(One {
        flight,
        sample,
        observer,
    })
}

/// [`fly_one`] with the law's type known.
struct One<'a, 'o> {
    flight: &'a Flight<'a>,
    sample: &'a Sample<'a>,
    observer: &'o mut dyn Observer,
}

impl LawVisitor for One<'_, '_> {
    type Output = RunSummary;

    fn visit<L: Lanes + Copy>(self, law: &L) -> RunSummary {
        let (f, s) = (self.flight, self.sample);
        let mut observer = self.observer;
        let cl = ClosedLoop::new(*s.plant, *law, f.reference)
            .with_disturbance(s.disturbances)
            .with_sensors(s.sensors);
        let run = match f.actuators {
            None => cl
                .with_actuators(Ideal)
                .run(f.initial, &f.sim, &mut observer),
            Some(ch) => cl
                .with_actuators(ch.clone())
                .run(f.initial, &f.sim, &mut observer),
        };
        run.expect("a sample has one set of sensors at most")
    }
}

/// Flies each of `samples` with `law` from the flight's initial state, on
/// its own airship and disturbances, and returns each sample's summary with
/// its observer (made by `observer`), in order.
///
/// Fixed-step runs on AVX2 go in lock-step groups of 4 consecutive samples
/// (the last padded with copies of its last sample, whose results are
/// dropped); Dormand-Prince runs, whose steps are their own, and every run
/// on a CPU without AVX2 (where 2 lanes gain little), one by one. Each
/// sample's summary is the bits [`fly_one`] gives it alone.
pub fn fly_samples<O: Observer>(
    flight: &Flight<'_>,
    law: &AnyController,
    samples: &[Sample<'_>],
    isa: Isa,
    observer: impl Fn() -> O,
) -> Vec<(RunSummary, O)> {
    let mut observers: Vec<O> = samples.iter().map(|_| observer()).collect();
    let mut dyns: Vec<&mut dyn Observer> = observers
        .iter_mut()
        .map(|o| o as &mut dyn Observer)
        .collect();
    let summaries = fly_observed(flight, law, samples, isa, &mut dyns);
    summaries.into_iter().zip(observers).collect()
}

/// [`fly_samples`] with one observer per sample, given.
fn fly_observed(
    flight: &Flight<'_>,
    law: &AnyController,
    samples: &[Sample<'_>],
    isa: Isa,
    observers: &mut [&mut dyn Observer],
) -> Vec<RunSummary> {
    let mut out = Vec::with_capacity(samples.len());
    let n = isa.lanes();
    for (group, obs) in samples.chunks(n).zip(observers.chunks_mut(n)) {
        let together = if flies_together(flight, group, isa) {
            law.visit(Group {
                flight,
                group,
                isa,
                observers: &mut *obs,
            })
        } else {
            None
        };
        match together {
            Some(v) => out.extend(v),
            None => out.extend(
                group
                    .iter()
                    .zip(obs.iter_mut())
                    .map(|(s, o)| fly_one(flight, law, s, *o)),
            ),
        }
    }
    out
}

/// Whether the samples of `group` fly in lock-step rather than one by one:
/// not without AVX2 (2 baseline lanes gain little), nor a lone sample
/// (faster alone), nor with an adaptive integrator (each run's steps are
/// its own), nor lanes that mix sensor rates (which no scenario makes) or
/// wind and still air (a lane in still air flies the still-air equation
/// alone, not the wind's with zero wind).
fn flies_together(flight: &Flight<'_>, group: &[Sample<'_>], isa: Isa) -> bool {
    let period = |s: &Sample<'_>| s.sensors.map(SensorModel::period_steps);
    let windy = |s: &Sample<'_>| s.disturbances.has_wind();
    isa.is_avx2()
        && group.len() >= 2
        && flight.sim.integrator.is_fixed_step()
        && group.iter().all(|s| period(s) == period(&group[0]))
        && group.iter().all(|s| windy(s) == windy(&group[0]))
}

/// A lock-step group of 2 to 4 samples ([`flies_together`] said it may),
/// observed by `observers`; the padding lanes are observed by nothing.
struct Group<'a, 'o, 'd> {
    flight: &'a Flight<'a>,
    group: &'a [Sample<'a>],
    isa: Isa,
    observers: &'o mut [&'d mut dyn Observer],
}

impl LawVisitor for Group<'_, '_, '_> {
    /// `None`: not flown together (no AVX2); the samples fly alone.
    type Output = Option<Vec<RunSummary>>;

    fn visit<L: Lanes + Copy>(self, law: &L) -> Self::Output {
        fly_group(
            self.flight,
            law.group(),
            self.group,
            self.isa,
            self.observers,
        )
    }
}

fn fly_group<C: Controller<F64x<GROUP_LANES>>>(
    flight: &Flight<'_>,
    law: C,
    group: &[Sample<'_>],
    isa: Isa,
    group_obs: &mut [&mut dyn Observer],
) -> Option<Vec<RunSummary>> {
    const N: usize = GROUP_LANES;
    let lane = |l: usize| &group[l.min(group.len() - 1)];
    let plant = Dynamics::<F64x<N>>::from_lanes(|l| *lane(l).plant);
    let mut pads = [(); N];
    let mut observers: Vec<&mut dyn Observer> = group_obs
        .iter_mut()
        .map(|o| &mut **o as &mut dyn Observer)
        .chain(pads.iter_mut().map(|p| p as &mut dyn Observer))
        .take(N)
        .collect();
    // The disturbances' time parts once for the group when every sample has
    // the same models (no per-sample gust seed), or the same but for their
    // winds (which have no time parts: each lane flies its own air); else
    // lane by lane.
    let shared = group.iter().all(|s| s.models == group[0].models);
    let wrench = |m: &&DisturbanceModel| !m.is_wind();
    let first = || group[0].models.iter().filter(wrench);
    let same_parts = !group[0].models.is_empty()
        && group
            .iter()
            .all(|s| s.models.iter().filter(wrench).eq(first()));
    let dists: [&DisturbanceSet; N] = std::array::from_fn(|l| lane(l).disturbances);
    let per_lane = if same_parts {
        PerLane::sharing_parts(group[0].disturbances, &dists)
    } else {
        PerLane::new(&dists)
    };
    let cl = ClosedLoop::new(plant, law, flight.reference)
        .with_sensors((0..N).filter_map(|l| lane(l).sensors));
    let (isa, x0, sim, obs) = (isa, flight.initial, &flight.sim, &mut observers[..]);
    let summaries = match flight.actuators {
        None if shared => cl
            .with_disturbance(group[0].disturbances)
            .run_lanes_on_avx2(isa, x0, sim, obs),
        None => cl
            .with_lane_disturbance(per_lane)
            .run_lanes_on_avx2(isa, x0, sim, obs),
        // Lane by lane even when shared (the same bits): one instantiation
        // of the loop fewer to compile.
        Some(ch) => cl
            .with_lane_disturbance(per_lane)
            .with_actuators(ch.clone())
            .run_lanes_on_avx2(isa, x0, sim, obs),
    };
    // A group's errors are the settings and lanes flies_together checked.
    let mut summaries = summaries
        .expect("a fixed step, one sensor rate, an observer per lane: flies_together checked")?;
    summaries.truncate(group.len());
    Some(summaries)
}
