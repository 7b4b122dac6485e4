//! What a run shows of itself as it flies: one [`StepView`] per step.

use airship_model::{State, Vec6};
use controllers::{ControlOutput, RefSample};

/// A run at one step start (fixed step) or accepted step (adaptive): the
/// true state, the reference, the law's output and the body wrench it
/// demanded, and what the actuators achieved.
#[derive(Clone, Copy, Debug)]
pub struct StepView<'a> {
    /// Time since the start of the run, s.
    pub time_s: f64,
    /// The true state (the law may have seen a measurement of it).
    pub state: &'a State,
    /// The reference at `time_s`.
    pub reference: &'a RefSample,
    /// The law's output (`u`, `s`, its guard).
    pub control: &'a ControlOutput,
    /// The demanded body wrench `tau_c = J^T u`, N and N·m.
    pub tau: &'a Vec6,
    /// What the actuators did, when they are not `Ideal`.
    pub actuators: Option<ActuatorView<'a>>,
    /// Whether this step belongs in a trace (every `log_every`-th step, and
    /// the final sample whenever the run logs at all).
    pub log: bool,
}

/// What the actuators achieved at a step.
#[derive(Clone, Copy, Debug)]
pub struct ActuatorView<'a> {
    /// The achieved wrench `tau_a`, N and N·m.
    pub tau_a: &'a Vec6,
    /// Each channel's output (N for a thruster, the axis' unit for a wrench
    /// box), in channel order.
    pub outputs: &'a [f64],
}

/// Sees every step of a run: every step start (fixed step) or accepted
/// step (adaptive), and, when a run completes, once more at the horizon
/// with the final state and the law evaluated there (an evaluation that
/// enters no metric), so a trace ends at the horizon. One required method:
/// a wrapper forwards one call.
pub trait Observer {
    /// One step.
    fn observe(&mut self, step: &StepView<'_>);
}

/// An observer lent to the loop (or behind `&mut dyn Observer`, as a
/// caller may pass them) observes as itself.
impl<O: Observer + ?Sized> Observer for &mut O {
    #[inline(always)]
    fn observe(&mut self, step: &StepView<'_>) {
        (**self).observe(step)
    }
}

/// Observes nothing.
impl Observer for () {
    #[inline(always)]
    fn observe(&mut self, _: &StepView<'_>) {}
}

/// A closure as an observer: `ObserveWith(|step| ...)`.
pub struct ObserveWith<F>(pub F);

impl<F: FnMut(&StepView<'_>)> Observer for ObserveWith<F> {
    #[inline(always)]
    fn observe(&mut self, step: &StepView<'_>) {
        (self.0)(step)
    }
}
