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
use controllers::{AnyController, Controller, LinearSmc, Ntsmc, Reference, TsNtsmc};
use disturbances::{DisturbanceModel, DisturbanceSet};

use crate::engine::{LaneDisturbance, PerLane, Same, fly};
use crate::{MetricsConfig, Observer, Prepared, RunSummary, SimSettings, simulate_any_actuated};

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
        // The one `unsafe` of the workspace (xtask's tidy test keeps it so).
        // SAFETY: `lockstep_avx2` only enables AVX2, and an `Isa` says AVX2
        // only when `Isa::detect` found it on this CPU.
        #[allow(unsafe_code)]
        return unsafe {
            lockstep_avx2(
                plant, law, act, reference, dist, x0, sim, metrics, observers,
            )
        };
    }
    let _ = isa;
    fly(
        plant, law, act, reference, dist, x0, sim, metrics, observers,
    )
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
        plant, law, act, reference, dist, x0, sim, metrics, observers,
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
}

/// Flies each of `samples` with `law` from the scenario's initial state,
/// on its own airship and disturbances, with the scenario's reference,
/// integrator and metrics, and returns each sample's summary with its
/// observer (made by `observer`), in order.
///
/// Fixed-step runs go in lock-step groups of `isa.lanes()` consecutive
/// samples (the last padded with copies of its first, whose results are
/// dropped); Dormand-Prince runs, whose steps are their own, one by one.
/// Each sample's summary is the bits [`simulate_any`] gives it alone.
pub fn fly_samples<O: Observer>(
    prepared: &Prepared,
    law: &AnyController,
    samples: &[Sample<'_>],
    isa: Isa,
    observer: impl Fn() -> O,
) -> Vec<(RunSummary, O)> {
    let mut out = Vec::with_capacity(samples.len());
    for group in samples.chunks(isa.lanes()) {
        let flown = match (law, isa.lanes()) {
            (AnyController::TsNtsmc(l), 4) => {
                group_of::<4, _, _>(prepared, &mut TsNtsmc::lanes(l), group, isa, &observer)
            }
            (AnyController::TsNtsmc(l), _) => {
                group_of::<2, _, _>(prepared, &mut TsNtsmc::lanes(l), group, isa, &observer)
            }
            (AnyController::Ntsmc(l), 4) => {
                group_of::<4, _, _>(prepared, &mut Ntsmc::lanes(l), group, isa, &observer)
            }
            (AnyController::Ntsmc(l), _) => {
                group_of::<2, _, _>(prepared, &mut Ntsmc::lanes(l), group, isa, &observer)
            }
            (AnyController::LinearSmc(l), 4) => {
                group_of::<4, _, _>(prepared, &mut LinearSmc::lanes(l), group, isa, &observer)
            }
            (AnyController::LinearSmc(l), _) => {
                group_of::<2, _, _>(prepared, &mut LinearSmc::lanes(l), group, isa, &observer)
            }
            _ => None,
        };
        match flown {
            Some(v) => out.extend(v),
            None => out.extend(group.iter().map(|s| {
                let mut law = *law;
                let mut obs = observer();
                let summary = simulate_any_actuated(
                    s.plant,
                    &mut law,
                    prepared.actuators.as_ref(),
                    &prepared.reference,
                    s.disturbances,
                    prepared.initial,
                    &prepared.sim,
                    &prepared.metrics,
                    &mut obs,
                );
                (summary, obs)
            })),
        }
    }
    out
}

/// One lock-step group of up to `N` samples (`None`: not a fixed-step
/// integrator, or a lone sample, which flies faster alone).
fn group_of<const N: usize, C: Controller<F64x<N>>, O: Observer>(
    prepared: &Prepared,
    law: &mut C,
    group: &[Sample<'_>],
    isa: Isa,
    observer: &impl Fn() -> O,
) -> Option<Vec<(RunSummary, O)>> {
    if group.len() < 2 || !prepared.sim.integrator.is_fixed_step() {
        return None;
    }
    let lane = |l: usize| &group[l.min(group.len() - 1)];
    let plant = Dynamics::<F64x<N>>::from_lanes(|l| *lane(l).plant);
    let mut observers: Vec<O> = (0..N).map(|_| observer()).collect();
    // The disturbances' time parts once for the group when every sample
    // has the same models (no per-sample gust seed), else lane by lane.
    let shared = group.iter().all(|s| s.models == group[0].models);
    let dists: [&DisturbanceSet; N] = std::array::from_fn(|l| lane(l).disturbances);
    let (r, x0, sim, m) = (
        &prepared.reference,
        prepared.initial,
        &prepared.sim,
        &prepared.metrics,
    );
    let obs = &mut observers;
    let summaries = match &prepared.actuators {
        None if shared => {
            let d = &Same(group[0].disturbances);
            simulate_lockstep_actuated(isa, &plant, law, &mut Ideal, r, d, x0, sim, m, obs)?
        }
        None => {
            let d = &PerLane(&dists);
            simulate_lockstep_actuated(isa, &plant, law, &mut Ideal, r, d, x0, sim, m, obs)?
        }
        // Lane by lane even when shared (the same bits): one instantiation
        // of the loop fewer to compile.
        Some(ch) => {
            let d = &PerLane(&dists);
            let act = &mut ch.clone();
            simulate_lockstep_actuated(isa, &plant, law, act, r, d, x0, sim, m, obs)?
        }
    };
    Some(
        summaries
            .into_iter()
            .zip(observers)
            .take(group.len())
            .collect(),
    )
}
