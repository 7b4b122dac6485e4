//! Lock-step groups: `N` samples of one law flown together, one per lane
//! of [`F64x<N>`], for Monte Carlo batches.
//!
//! Every sample of a batch runs the same instructions (same law, same
//! reference, same step); only the plant's parameters, the state and maybe
//! the disturbance differ. So the time-only work (the reference, a shared
//! disturbance's time parts) is done once for `N` samples, and the plant
//! and the law run on lane vectors that the compiler maps to SIMD
//! registers. The loop is [`fly`](crate::engine::fly), the one every run
//! goes through: a sample gives the same bits alone or in a group.
//!
//! [`fly_samples`] is what a batch asks for: these samples, this law, in
//! the groups the instruction set ([`Isa`]) flies best; the runner composes
//! each closed loop.

use actuators::{Actuator, Ideal};
use airship_model::{Airship, Dynamics, F64x, Plant, State};
use controllers::{AnyController, Controller, LinearSmc, Ntsmc, Pid, Reference, TsNtsmc};
use disturbances::{DisturbanceModel, DisturbanceSet};
use sensors::{Sensing, SensorModel};

use crate::engine::{LaneDisturbance, PerLane, Same, fly};
use crate::{MetricsConfig, Observer, Prepared, RunSummary, SimSettings, simulate_sample};

/// Set to `baseline` to keep lock-step groups off AVX2 ([`Isa::detect`]):
/// to compare the two copies of the loop, which must agree bit for bit.
pub const ISA_ENV: &str = "AIRSHIP_SMC_ISA";

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum IsaKind {
    Avx2,
    Baseline,
}

/// The instruction set lock-step groups run with: AVX2 (groups of 4, one
/// register per lane vector) or the target's baseline (groups of 2: 4
/// lanes in two SSE2 registers spill and run a third slower, measured).
///
/// A value is only made by [`Isa::detect`] (AVX2 when the CPU has it) or
/// [`Isa::baseline`], so an `Isa` that says AVX2 is one the CPU runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Isa(IsaKind);

impl Isa {
    /// AVX2 if this CPU has it and [`ISA_ENV`] is not `baseline`; the
    /// baseline otherwise. Read once, at the entry point of a batch, and
    /// passed down.
    pub fn detect() -> Isa {
        if std::env::var(ISA_ENV).is_ok_and(|v| v == "baseline") {
            return Isa::baseline();
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Isa(IsaKind::Avx2);
        }
        Isa::baseline()
    }

    /// The target's baseline instruction set (SSE2 on x86-64).
    pub fn baseline() -> Isa {
        Isa(IsaKind::Baseline)
    }

    /// `"avx2"` or `"baseline"`, for records.
    pub fn name(self) -> &'static str {
        match self.0 {
            IsaKind::Avx2 => "avx2",
            IsaKind::Baseline => "baseline",
        }
    }

    /// Samples per lock-step group: 4 with AVX2, 2 otherwise.
    pub fn lanes(self) -> usize {
        match self.0 {
            IsaKind::Avx2 => 4,
            IsaKind::Baseline => 2,
        }
    }
}

impl std::fmt::Display for Isa {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Flies `N` samples of one law from the same initial state `x0`: lane `l`
/// on lane `l` of `plant` and `dist`, observed by `observers[l]`; what
/// [`fly`] does, compiled for AVX2 when `isa` says so, with ideal
/// actuators. `None` for an integrator other than fixed-step RK4 (with or
/// without a hold).
#[allow(clippy::too_many_arguments)]
pub fn simulate_lockstep<const N: usize, P, C, R, D, O>(
    isa: Isa,
    plant: &P,
    law: &mut C,
    reference: &R,
    dist: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observers: &mut [O],
) -> Option<Vec<RunSummary>>
where
    P: Plant<F64x<N>>,
    C: Controller<F64x<N>>,
    R: Reference,
    D: LaneDisturbance<F64x<N>>,
    O: Observer,
{
    simulate_lockstep_actuated(
        isa, plant, law, &mut Ideal, reference, dist, x0, sim, metrics, observers,
    )
}

/// [`simulate_lockstep`] with the actuators `act` (each lane allocates
/// its own wrench).
#[allow(clippy::too_many_arguments)]
pub fn simulate_lockstep_actuated<const N: usize, P, C, A, R, D, O>(
    isa: Isa,
    plant: &P,
    law: &mut C,
    act: &mut A,
    reference: &R,
    dist: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observers: &mut [O],
) -> Option<Vec<RunSummary>>
where
    P: Plant<F64x<N>>,
    C: Controller<F64x<N>>,
    A: Actuator<F64x<N>>,
    R: Reference,
    D: LaneDisturbance<F64x<N>>,
    O: Observer,
{
    #[cfg(target_arch = "x86_64")]
    if isa.0 == IsaKind::Avx2 {
        return fly_avx2(
            isa,
            plant,
            law,
            act,
            &mut [],
            reference,
            dist,
            x0,
            sim,
            metrics,
            observers,
        );
    }
    let _ = isa;
    fly(
        plant,
        law,
        act,
        &mut [],
        reference,
        dist,
        x0,
        sim,
        metrics,
        observers,
    )
}

/// [`fly`] compiled for AVX2, for an `isa` that says AVX2 (panics
/// otherwise).
#[cfg(target_arch = "x86_64")]
#[allow(clippy::too_many_arguments)]
fn fly_avx2<const N: usize, P, C, A, R, D, O>(
    isa: Isa,
    plant: &P,
    law: &mut C,
    act: &mut A,
    sensors: &mut [Sensing],
    reference: &R,
    dist: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observers: &mut [O],
) -> Option<Vec<RunSummary>>
where
    P: Plant<F64x<N>>,
    C: Controller<F64x<N>>,
    A: Actuator<F64x<N>>,
    R: Reference,
    D: LaneDisturbance<F64x<N>>,
    O: Observer,
{
    assert_eq!(isa.0, IsaKind::Avx2, "an AVX2 group on a CPU without AVX2");
    // The one `unsafe` of the workspace (xtask's tidy test keeps it so).
    // SAFETY: `lockstep_avx2` only enables AVX2, and an `Isa` says AVX2
    // only when `Isa::detect` found it on this CPU (asserted above).
    #[allow(unsafe_code)]
    unsafe {
        lockstep_avx2(
            plant, law, act, sensors, reference, dist, x0, sim, metrics, observers,
        )
    }
}

/// [`fly`] compiled for AVX2: the same IEEE operations (Rust never fuses a
/// multiply and an add), in registers of 4 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn lockstep_avx2<const N: usize, P, C, A, R, D, O>(
    plant: &P,
    law: &mut C,
    act: &mut A,
    sensors: &mut [Sensing],
    reference: &R,
    dist: &D,
    x0: State,
    sim: &SimSettings,
    metrics: &MetricsConfig,
    observers: &mut [O],
) -> Option<Vec<RunSummary>>
where
    P: Plant<F64x<N>>,
    C: Controller<F64x<N>>,
    A: Actuator<F64x<N>>,
    R: Reference,
    D: LaneDisturbance<F64x<N>>,
    O: Observer,
{
    fly(
        plant, law, act, sensors, reference, dist, x0, sim, metrics, observers,
    )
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
    /// Its sensors (`None`: the law sees the true state), the scenario's
    /// for this sample ([`SensorModel::for_sample`]). Every sample of a
    /// batch has sensors or none does.
    pub sensors: Option<&'a SensorModel>,
}

/// Flies each of `samples` with `law` from the scenario's initial state,
/// on its own airship and disturbances, with the scenario's reference,
/// integrator and metrics, and returns each sample's summary with its
/// observer (made by `observer`), in order.
///
/// Fixed-step runs on AVX2 go in lock-step groups of 4 consecutive samples
/// (the last padded with copies of its last sample, whose results are dropped);
/// Dormand-Prince runs, whose steps are their own, and every run on a CPU
/// without AVX2 (where 2 lanes gain little), one by one. Each sample's
/// summary is the bits [`simulate_any`] gives it alone.
///
/// Generic only in this thin shell: the loops are compiled once, in this
/// crate, for observers behind `&mut dyn Observer`, so that a caller's
/// crate does not compile a dozen copies of the loop for its observer
/// type (minutes of build each).
pub fn fly_samples<O: Observer>(
    prepared: &Prepared,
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
    let summaries = fly_observed(prepared, law, samples, isa, &mut dyns);
    summaries.into_iter().zip(observers).collect()
}

/// [`fly_samples`] with one observer per sample, given.
fn fly_observed(
    prepared: &Prepared,
    law: &AnyController,
    samples: &[Sample<'_>],
    isa: Isa,
    observers: &mut [&mut dyn Observer],
) -> Vec<RunSummary> {
    let mut out = Vec::with_capacity(samples.len());
    let n = isa.lanes();
    for (group, obs) in samples.chunks(n).zip(observers.chunks_mut(n)) {
        let flown = match law {
            _ if n != 4 => None,
            AnyController::TsNtsmc(l) => {
                group_of(prepared, &mut TsNtsmc::lanes(l), group, isa, obs)
            }
            AnyController::Ntsmc(l) => group_of(prepared, &mut Ntsmc::lanes(l), group, isa, obs),
            AnyController::LinearSmc(l) => {
                group_of(prepared, &mut LinearSmc::lanes(l), group, isa, obs)
            }
            AnyController::Pid(l) => group_of(prepared, &mut Pid::lanes(l), group, isa, obs),
            _ => None,
        };
        match flown {
            Some(v) => out.extend(v),
            None => out.extend(group.iter().zip(obs.iter_mut()).map(|(s, o)| {
                let mut law = *law;
                simulate_sample(prepared, &mut law, s, *o)
            })),
        }
    }
    out
}

/// One AVX2 lock-step group of up to 4 samples, observed by `group_obs`
/// (`None`: not a fixed-step integrator, a lone sample, which flies faster
/// alone, or not x86-64). The padding lanes are observed by nothing.
fn group_of<C: Controller<F64x<4>>>(
    prepared: &Prepared,
    law: &mut C,
    group: &[Sample<'_>],
    isa: Isa,
    group_obs: &mut [&mut dyn Observer],
) -> Option<Vec<RunSummary>> {
    if group.len() < 2 || !prepared.sim.integrator.is_fixed_step() {
        return None;
    }
    // Lanes read sensors at one rate, or none do: a group that mixes them
    // (which no scenario makes) flies one by one.
    let period = |s: &Sample<'_>| s.sensors.map(SensorModel::period_steps);
    if group.iter().any(|s| period(s) != period(&group[0])) {
        return None;
    }
    // So too a group that mixes wind and still air: a lane in still air
    // flies the still-air equation alone, not the wind's with zero wind.
    let windy = |s: &Sample<'_>| s.disturbances.has_wind();
    if group.iter().any(|s| windy(s) != windy(&group[0])) {
        return None;
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (prepared, law, isa, group_obs);
        return None;
    }
    #[cfg(target_arch = "x86_64")]
    {
        const N: usize = 4;
        let lane = |l: usize| &group[l.min(group.len() - 1)];
        let plant = Dynamics::<F64x<N>>::from_lanes(|l| *lane(l).plant);
        let mut pads = [(); N];
        let mut observers: Vec<&mut dyn Observer> = group_obs
            .iter_mut()
            .map(|o| &mut **o as &mut dyn Observer)
            .chain(pads.iter_mut().map(|p| p as &mut dyn Observer))
            .take(N)
            .collect();
        // The disturbances' time parts once for the group when every sample
        // has the same models (no per-sample gust seed), or the same but for
        // their winds (which have no time parts: each lane flies its own
        // air); else lane by lane.
        let shared = group.iter().all(|s| s.models == group[0].models);
        let wrench = |m: &&DisturbanceModel| {
            !matches!(
                m,
                DisturbanceModel::SteadyWind { .. } | DisturbanceModel::DrydenWind { .. }
            )
        };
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
        let (r, x0, sim, m) = (
            &prepared.reference,
            prepared.initial,
            &prepared.sim,
            &prepared.metrics,
        );
        let obs = &mut observers[..];
        let mut sensing: Vec<Sensing> = match group[0].sensors {
            Some(_) => (0..N)
                .map(|l| {
                    lane(l)
                        .sensors
                        .expect("every lane has sensors (checked above)")
                        .start()
                })
                .collect(),
            None => Vec::new(),
        };
        let sn = &mut sensing[..];
        let mut summaries = match &prepared.actuators {
            None if shared => {
                let d = &Same(group[0].disturbances);
                fly_avx2(isa, &plant, law, &mut Ideal, sn, r, d, x0, sim, m, obs)?
            }
            None => {
                let d = &per_lane;
                fly_avx2(isa, &plant, law, &mut Ideal, sn, r, d, x0, sim, m, obs)?
            }
            // Lane by lane even when shared (the same bits): one
            // instantiation of the loop fewer to compile.
            Some(ch) => {
                let d = &per_lane;
                let act = &mut ch.clone();
                fly_avx2(isa, &plant, law, act, sn, r, d, x0, sim, m, obs)?
            }
        };
        summaries.truncate(group.len());
        Some(summaries)
    }
}
