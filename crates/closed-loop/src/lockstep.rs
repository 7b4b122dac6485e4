//! Lock-step groups: `N` samples of one law flown together, one per lane
//! of [`F64x<N>`], and the instruction set they fly with.
//!
//! Every sample of a batch runs the same instructions (same law, same
//! reference, same step); only the plant's parameters, the state and maybe
//! the disturbance differ. So the time-only work (the reference, a shared
//! disturbance's time parts) is done once for `N` samples, and the plant
//! and the law run on lane vectors that the compiler maps to SIMD
//! registers. The loop is the one every run goes through
//! ([`fixed_step`](crate::fixed_step)): a sample gives the same bits alone
//! or in a group.

use actuators::Actuator;
use airship_model::{F64x, Plant, State};
use controllers::{Controller, GROUP_LANES, Reference};

use crate::disturbance::LaneDisturbance;
use crate::observer::Observer;
use crate::outcome::RunSummary;
use crate::settings::SimSettings;
use crate::{ClosedLoop, fixed_step};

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

    /// Samples per lock-step group: 4 with AVX2 (a law's
    /// [`GROUP_LANES`]), 2 otherwise (flown one by one).
    pub fn lanes(self) -> usize {
        match self.0 {
            IsaKind::Avx2 => GROUP_LANES,
            IsaKind::Baseline => 2,
        }
    }

    /// Whether groups fly in AVX2 registers.
    pub fn is_avx2(self) -> bool {
        self.0 == IsaKind::Avx2
    }
}

impl std::fmt::Display for Isa {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The fixed-step loop for a group compiled for AVX2, when `isa` says so
/// (`None`: it does not, and nothing flew). A batch flies its groups only
/// so, and samples one by one without AVX2: its instantiations compile no
/// portable copy of the group loop (a dozen copies, minutes of build);
/// [`ClosedLoop::run_lanes`] falls back to that copy.
pub(crate) fn fly_on_avx2<const N: usize, P, C, R, A, D, O>(
    cl: &mut ClosedLoop<'_, P, C, R, A, D>,
    isa: Isa,
    x0: State,
    sim: &SimSettings,
    observers: &mut [O],
) -> Option<Vec<RunSummary>>
where
    P: Plant<F64x<N>>,
    C: Controller<F64x<N>>,
    R: Reference + ?Sized,
    A: Actuator<F64x<N>>,
    D: LaneDisturbance<F64x<N>>,
    O: Observer,
{
    #[cfg(target_arch = "x86_64")]
    if isa.is_avx2() {
        // The one `unsafe` of the workspace (xtask's tidy test keeps it so).
        // SAFETY: `fly_avx2` only enables AVX2, and an `Isa` says AVX2
        // only when `Isa::detect` found it on this CPU (its variants are
        // private: no other constructor says AVX2).
        #[allow(unsafe_code)]
        return Some(unsafe { fly_avx2(cl, x0, sim, observers) });
    }
    let _ = (cl, isa, x0, sim, observers);
    None
}

/// The fixed-step loop compiled for AVX2: the same IEEE operations (Rust
/// never fuses a multiply and an add), in registers of 4 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn fly_avx2<const N: usize, P, C, R, A, D, O>(
    cl: &mut ClosedLoop<'_, P, C, R, A, D>,
    x0: State,
    sim: &SimSettings,
    observers: &mut [O],
) -> Vec<RunSummary>
where
    P: Plant<F64x<N>>,
    C: Controller<F64x<N>>,
    R: Reference + ?Sized,
    A: Actuator<F64x<N>>,
    D: LaneDisturbance<F64x<N>>,
    O: Observer,
{
    fixed_step::fly(cl, x0, sim, observers)
}
