//! One evaluation of the closed loop at an integration stage, every lane:
//! the one place where the law, the actuators, the disturbance and the
//! plant meet. Every integrator calls it.

use actuators::{Actuator, Ideal};
use airship_model::{Air, Kinematics, Plant, Real, State, Vec6};
use controllers::{ControlOutput, Controller, RefSample};
use disturbances::TimeParts;

use crate::ClosedLoop;
use crate::disturbance::LaneDisturbance;

/// What a stage's time fixes before any state is known: the reference, and
/// the disturbance's time-only parts and air (computed once per distinct
/// stage time for every lane).
#[derive(Clone, Copy)]
pub(crate) struct At<'a, T: Real> {
    pub(crate) time_s: f64,
    pub(crate) reference: &'a RefSample,
    /// The disturbance's time-only split, when it has one.
    pub(crate) parts: Option<&'a TimeParts<T>>,
    /// The wind (`None`: still air).
    pub(crate) air: Option<&'a Air<T>>,
}

/// Where a stage's command comes from.
#[derive(Clone, Copy)]
pub(crate) enum Command<'a, T: Real, A: Actuator<T>> {
    /// The law is called, on the measured state when there are sensors
    /// (`seen`), else on the true state.
    Law { seen: Option<&'a State<T>> },
    /// The law's output, body wrench and actuator command of an earlier
    /// stage are applied (zero-order hold).
    Held(&'a Stage<T, A>),
}

/// One evaluation of the closed loop at a stage, every lane.
pub(crate) struct Stage<T: Real, A: Actuator<T> = Ideal> {
    pub(crate) xdot: State<T>,
    pub(crate) out: ControlOutput<T>,
    /// The law's demanded wrench `tau_c`.
    pub(crate) tau: Vec6<T>,
    /// The actuators' command for it (held with the law's output).
    pub(crate) cmd: A::Command,
    /// The achieved wrench `tau_a`, which the plant receives.
    pub(crate) tau_a: Vec6<T>,
    /// The actuator state this stage used, and its derivative.
    pub(crate) lag: A::Lag,
    pub(crate) lag_dot: A::Lag,
    /// Per lane, the kinematics were admissible ([`Kinematics::new`] would
    /// accept them): a lane that is not is diverged, whatever the rest.
    pub(crate) ok: T::Mask,
}

impl<T: Real, A: Actuator<T>> Clone for Stage<T, A> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T: Real, A: Actuator<T>> Copy for Stage<T, A> {}

impl<P, C, R: ?Sized, A, D> ClosedLoop<'_, P, C, R, A, D> {
    /// The stage at `at`, `x`: kinematics once, shared by the law, the
    /// disturbance and the plant. The actuators turn the law's wrench into
    /// the achieved one from their state `lag` (`None`: settled on this
    /// stage's command, the start of a run).
    #[inline(always)]
    pub(crate) fn stage<T>(
        &mut self,
        at: &At<'_, T>,
        x: &State<T>,
        command: Command<'_, T, A>,
        lag: Option<&A::Lag>,
    ) -> Stage<T, A>
    where
        T: Real,
        P: Plant<T>,
        C: Controller<T>,
        A: Actuator<T>,
        D: LaneDisturbance<T>,
    {
        let kin = Kinematics::evaluate(&x.eta);
        let ok = kin.admissible(&x.eta);
        let (out, tau, cmd) = match command {
            Command::Held(h) => (h.out, h.tau, h.cmd),
            Command::Law { seen } => {
                // The law sees the measured state when there are sensors, and
                // turns its earth-frame `u` into a body wrench with the
                // attitude it measured (one call of the law either way).
                let measured;
                let (xl, kl) = match seen {
                    Some(m) => {
                        measured = Kinematics::evaluate(&m.eta);
                        (m, &measured)
                    }
                    None => (x, &kin),
                };
                let out = self.law.control(at.time_s, xl, kl, at.reference);
                let tau = kl.tau_from_u(&out.u);
                (out, tau, self.actuators.command(&tau))
            }
        };
        let lag = match lag {
            Some(l) => *l,
            None => self.actuators.settle(&cmd),
        };
        let (tau_a, lag_dot) = self.actuators.respond(&cmd, &lag);
        let d = match at.parts {
            Some(p) => p.apply(&kin),
            None => self.disturbance.wrench(at.time_s, x, &kin),
        };
        let total: Vec6<T> = airship_model::array_from_fn(|i| tau_a[i] + d[i]);
        Stage {
            xdot: match at.air {
                Some(a) => self.plant.derivative_in_air(x, &kin, &total, a),
                None => self.plant.derivative(x, &kin, &total),
            },
            out,
            tau,
            cmd,
            tau_a,
            lag,
            lag_dot,
            ok,
        }
    }

    /// [`ClosedLoop::stage`], not inlined: for the final sample of a run,
    /// so that the loop holds one inlined copy of the stage fewer.
    /// (Compiled without the AVX2 of a lock-step group's loop: the same
    /// IEEE operations, the same bits.)
    #[inline(never)]
    pub(crate) fn stage_out_of_line<T>(
        &mut self,
        at: &At<'_, T>,
        x: &State<T>,
        command: Command<'_, T, A>,
        lag: Option<&A::Lag>,
    ) -> Stage<T, A>
    where
        T: Real,
        P: Plant<T>,
        C: Controller<T>,
        A: Actuator<T>,
        D: LaneDisturbance<T>,
    {
        self.stage(at, x, command, lag)
    }
}
