//! What a law tells the rest of the toolkit, written beside the law: its
//! scenario form and how it is built ([`LawParams`]), its lock-step form
//! ([`Lanes`]) and its tunable gains ([`Gain`]). `laws.rs` lists the laws
//! once; every crate above dispatches through that list ([`LawVisitor`]),
//! so a new law is one file and one line there.

use std::fmt::Debug;

use airship_model::{Airship, F64x, Vec6};

use crate::{ControlError, Controller, InputLimits};

/// Samples a lock-step group flies at once: four `f64` lanes, one AVX2
/// register per lane vector.
pub const GROUP_LANES: usize = 4;

/// A law's lock-step form: the same law for [`GROUP_LANES`] samples at
/// once, one per lane of [`F64x`], each lane with the bits the law gives
/// alone.
pub trait Lanes: Controller {
    /// The law on lane vectors.
    type Group: Controller<F64x<GROUP_LANES>>;

    /// This law for a group, not yet started.
    fn group(&self) -> Self::Group;
}

/// A law's parameters as a scenario writes them: what builds the law and
/// what a tuning may change. Implemented by each law's parameter type; the
/// variant of [`ControllerConfig`](crate::ControllerConfig) that holds it
/// is its one line in `laws.rs`.
pub trait LawParams: Copy + PartialEq + Debug + 'static {
    /// The law these parameters build.
    type Law: Lanes + Copy + PartialEq + Debug;

    /// The gains a tuning may set, by name.
    const GAINS: &'static [Gain<Self>];

    /// Validates the parameters and builds the law on the nominal model
    /// (a law that needs no model ignores it).
    fn build(&self, nominal: Airship) -> Result<Self::Law, ControlError>;

    /// Builds the law for actuators with the channels and ranges `limits`
    /// (a scenario's `actuators`). Only a law that plans within them (the
    /// MPC) reads them; the default is [`LawParams::build`].
    fn build_limited(
        &self,
        nominal: Airship,
        limits: &InputLimits,
    ) -> Result<Self::Law, ControlError> {
        let _ = limits;
        self.build(nominal)
    }

    /// How far ahead the law plans, s, for a law that does (a scenario
    /// refuses a horizon longer than its run).
    fn horizon_s(&self) -> Option<f64> {
        None
    }

    /// The specified convergence time, s, for a law that has one.
    fn specified_time_s(&self) -> Option<f64> {
        None
    }
}

/// Which entries a gain sets.
#[derive(Clone, Copy, Debug)]
enum Field<P> {
    /// One scalar.
    Scalar(fn(&mut P) -> &mut f64),
    /// The three position entries (`x, y, z`) of a diagonal gain.
    Position(fn(&mut P) -> &mut Vec6),
    /// The three attitude entries (`roll, pitch, yaw`) of a diagonal gain.
    Attitude(fn(&mut P) -> &mut Vec6),
}

/// A tunable gain of the law with parameters `P`: a scalar, or the three
/// position (`_pos`) or attitude (`_att`) entries of a diagonal gain.
#[derive(Clone, Copy, Debug)]
pub struct Gain<P> {
    name: &'static str,
    field: Field<P>,
}

impl<P: Copy> Gain<P> {
    /// The scalar gain `name`, at `field`.
    pub const fn scalar(name: &'static str, field: fn(&mut P) -> &mut f64) -> Self {
        Gain {
            name,
            field: Field::Scalar(field),
        }
    }

    /// The position entries of the diagonal gain at `field`, as one gain.
    pub const fn position(name: &'static str, field: fn(&mut P) -> &mut Vec6) -> Self {
        Gain {
            name,
            field: Field::Position(field),
        }
    }

    /// The attitude entries of the diagonal gain at `field`, as one gain.
    pub const fn attitude(name: &'static str, field: fn(&mut P) -> &mut Vec6) -> Self {
        Gain {
            name,
            field: Field::Attitude(field),
        }
    }

    /// Its name (`kappa`, `lambda1_pos`).
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Its value in `p` (for a group, the group's first entry).
    pub fn get(&self, p: &P) -> f64 {
        let mut q = *p;
        match self.field {
            Field::Scalar(f) => *f(&mut q),
            Field::Position(f) => f(&mut q)[0],
            Field::Attitude(f) => f(&mut q)[3],
        }
    }

    /// Sets it to `x` in `p` (every entry of a group).
    pub fn set(&self, p: &mut P, x: f64) {
        match self.field {
            Field::Scalar(f) => *f(p) = x,
            Field::Position(f) => f(p)[0..3].iter_mut().for_each(|e| *e = x),
            Field::Attitude(f) => f(p)[3..6].iter_mut().for_each(|e| *e = x),
        }
    }
}

/// Something done with a built law whose type is known: how a crate above
/// flies whichever law a scenario names without a match of its own
/// ([`AnyController::visit`](crate::AnyController::visit)).
pub trait LawVisitor {
    /// What it gives.
    type Output;

    /// Does it with `law`.
    fn visit<L: Lanes + Copy>(self, law: &L) -> Self::Output;
}
