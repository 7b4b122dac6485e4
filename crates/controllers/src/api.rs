//! The traits this crate defines: what a controller is, and what a
//! reference trajectory gives it.

use airship_model::{Kinematics, Real, State, Vec6};

/// The desired generalised trajectory at one time: `eta_d`, `eta_d_dot`,
/// `eta_d_ddot` (m, rad and their rates), in `eta` order.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefSample {
    /// `eta_d(t)`.
    pub eta_d: Vec6,
    /// `d eta_d / dt`.
    pub eta_d_dot: Vec6,
    /// `d² eta_d / dt²`.
    pub eta_d_ddot: Vec6,
}

/// A desired trajectory with analytic first and second derivatives.
///
/// Implementations live where they are composed (the simulation runner);
/// controllers only read [`RefSample`]s.
pub trait Reference {
    /// The reference at time `time_s` (seconds since the start of the run).
    fn sample(&self, time_s: f64) -> RefSample;
}

impl<F: Fn(f64) -> RefSample> Reference for F {
    fn sample(&self, time_s: f64) -> RefSample {
        self(time_s)
    }
}

/// What a control law returns: the earth-frame generalised force and the
/// telemetry a user wants to plot (per lane, for a law that runs one sample
/// per lane).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlOutput<T: Real = f64> {
    /// Earth-frame generalised force `u` (N, N·m); the plant receives
    /// `tau = J^T u`.
    pub u: Vec6<T>,
    /// The sliding variable `s`.
    pub s: Vec6<T>,
    /// The law's singularity guard dominated this evaluation (NTSMC: `||h||² < eps`).
    pub guard_active: T::Mask,
    /// The disturbance observer's estimate `d_hat` (body frame, N and
    /// N·m) already taken out of `u`; zero when the law flies without one.
    pub disturbance: Vec6<T>,
}

/// A tracking control law.
///
/// `control` is called at every integration stage with the true state and
/// kinematics evaluated once per stage (shared with the plant), or once per
/// control period under a zero-order hold, and always so for a sampled law
/// ([`Controller::is_sampled`]). A law with memory (the TS-NTSMC freezes
/// `zeta` on its first call) takes `&mut self`; [`Controller::reset`]
/// forgets it before a new run.
///
/// `T` is `f64` for one run. A law that also implements `Controller<F64x<N>>`
/// runs `N` samples in lock-step, one per lane, sharing the reference (time
/// is the same in every lane) and every instruction.
pub trait Controller<T: Real = f64> {
    /// The control at time `time_s` (s since the start of the run) for
    /// `state`, with `kin` evaluated at
    /// `state.eta`, tracking `reference`.
    fn control(
        &mut self,
        time_s: f64,
        state: &State<T>,
        kin: &Kinematics<T>,
        reference: &RefSample,
    ) -> ControlOutput<T>;

    /// Forgets anything learned during a run. The default does nothing.
    fn reset(&mut self) {}

    /// Whether each call is one discrete update (a PID's integrator step),
    /// so that the runner must call it once per control period, never at
    /// the trial states of RK4's stages. The default is `false`.
    fn is_sampled(&self) -> bool {
        false
    }
}

/// The tracking error `e = eta - eta_d` and `e_dot = J V - eta_d_dot` (SPEC 4).
///
/// Angles are not wrapped: the paper's errors stay far from ±pi, and
/// wrapping would make `e` discontinuous.
#[inline(always)]
pub fn tracking_error<T: Real>(
    state: &State<T>,
    kin: &Kinematics<T>,
    r: &RefSample,
) -> (Vec6<T>, Vec6<T>) {
    let eta_dot = kin.eta_dot(&state.nu);
    let e = airship_model::array_from_fn(|i| state.eta[i] - r.eta_d[i]);
    let e_dot = airship_model::array_from_fn(|i| eta_dot[i] - r.eta_d_dot[i]);
    (e, e_dot)
}
