//! The laws of the toolkit, listed once. Each line names a law's variant
//! and its parameters; the macro makes the scenario form
//! ([`ControllerConfig`]), the built form ([`AnyController`]) and their
//! dispatch (static, through a `match`: no `dyn` on the hot path). A new
//! law is one file (its parameters with [`LawParams`], its law with
//! [`Controller`] and [`Lanes`]) and one line here.

use airship_model::{Airship, Kinematics, State};
use serde::{Deserialize, Serialize};

use crate::{
    ControlError, ControlOutput, Controller, InputLimits, LawParams, LawVisitor, LinearSmcParams,
    MpcParams, NtsmcParams, Observed, PdParams, PidParams, RefSample, SuperTwistingParams,
    TsNtsmcParams,
};

macro_rules! laws {
    ($($(#[$doc:meta])* $name:ident($params:ty),)*) => {
        /// A controller as written in a scenario file, e.g. `TsNtsmc(t_s: 20.0, ...)`.
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        #[allow(clippy::large_enum_variant)]
        #[non_exhaustive]
        pub enum ControllerConfig {
            $($(#[$doc])* $name($params),)*
        }

        /// Any of the toolkit's laws, built.
        #[derive(Clone, Copy, Debug, PartialEq)]
        #[allow(clippy::large_enum_variant)]
        #[non_exhaustive]
        pub enum AnyLaw {
            $($(#[$doc])* $name(<$params as LawParams>::Law),)*
        }

        impl ControllerConfig {
            /// The law's name as it appears in outputs (the variant's:
            /// `Ntsmc`, `TsNtsmc`, ...).
            pub fn kind(&self) -> &'static str {
                match self {
                    $(ControllerConfig::$name(_) => stringify!($name),)*
                }
            }

            /// The specified convergence time, for laws that have one.
            pub fn specified_time_s(&self) -> Option<f64> {
                match self {
                    $(ControllerConfig::$name(p) => p.specified_time_s(),)*
                }
            }

            /// Validates and builds the law on the nominal model (with
            /// no disturbance observer: [`AnyController::with_observer`]),
            /// for ideal actuators.
            pub fn build(&self, nominal: Airship) -> Result<AnyController, ControlError> {
                self.build_limited(nominal, &InputLimits::unlimited())
            }

            /// [`ControllerConfig::build`] for actuators with the channels
            /// and ranges `limits`, which a law that plans within them
            /// (the MPC) respects.
            pub fn build_limited(
                &self,
                nominal: Airship,
                limits: &InputLimits,
            ) -> Result<AnyController, ControlError> {
                Ok(Observed::from(match self {
                    $(ControllerConfig::$name(p) => {
                        AnyLaw::$name(LawParams::build_limited(p, nominal, limits)?)
                    })*
                }))
            }

            /// How far ahead the law plans, s, for a law that does.
            pub fn horizon_s(&self) -> Option<f64> {
                match self {
                    $(ControllerConfig::$name(p) => p.horizon_s(),)*
                }
            }

            /// The names of the gains a tuning may set ([`crate::Gain`]).
            pub fn gain_names(&self) -> Vec<&'static str> {
                match self {
                    $(ControllerConfig::$name(_) => {
                        <$params as LawParams>::GAINS.iter().map(|g| g.name()).collect()
                    })*
                }
            }

            /// The gain `name`'s value (for a `_pos`/`_att` group, its first
            /// entry); `None` if the law has no such gain.
            pub fn gain(&self, name: &str) -> Option<f64> {
                match self {
                    $(ControllerConfig::$name(p) => <$params as LawParams>::GAINS
                        .iter()
                        .find(|g| g.name() == name)
                        .map(|g| g.get(p)),)*
                }
            }

            /// Sets the gain `name` to `x`; `false` (and nothing changed) if
            /// the law has no such gain.
            pub fn set_gain(&mut self, name: &str, x: f64) -> bool {
                match self {
                    $(ControllerConfig::$name(p) => match <$params as LawParams>::GAINS
                        .iter()
                        .find(|g| g.name() == name)
                    {
                        Some(g) => {
                            g.set(p, x);
                            true
                        }
                        None => false,
                    },)*
                }
            }
        }

        impl AnyLaw {
            /// The law's name (the variant's: `Ntsmc`, `TsNtsmc`, ...).
            pub fn kind(&self) -> &'static str {
                match self {
                    $(AnyLaw::$name(_) => stringify!($name),)*
                }
            }
        }

        impl AnyController {
            /// Does `visitor` with the law itself, its type known and its
            /// observer (if any) around it: one instantiation of the
            /// visitor per law.
            pub fn visit<V: LawVisitor>(&self, visitor: V) -> V::Output {
                match self.law() {
                    $(AnyLaw::$name(l) => visitor.visit(&Observed::new(*l, self.observer().copied())),)*
                }
            }
        }

        impl Controller for AnyLaw {
            #[inline]
            fn control(
                &mut self,
                time_s: f64,
                state: &State,
                kin: &Kinematics,
                r: &RefSample,
            ) -> ControlOutput {
                match self {
                    $(AnyLaw::$name(c) => c.control(time_s, state, kin, r),)*
                }
            }

            fn reset(&mut self) {
                match self {
                    $(AnyLaw::$name(c) => c.reset(),)*
                }
            }

            fn is_sampled(&self) -> bool {
                match self {
                    $(AnyLaw::$name(c) => c.is_sampled(),)*
                }
            }
        }
    };
}

laws! {
    /// The NTSMC (SPEC 4.1).
    Ntsmc(NtsmcParams),
    /// The time-specified NTSMC (SPEC 4.2).
    TsNtsmc(TsNtsmcParams),
    /// Linear-surface SMC baseline.
    LinearSmc(LinearSmcParams),
    /// The cascaded PID of blimp autopilots (a sampled law).
    Pid(PidParams),
    /// A PD with model feed-forward (computed torque).
    Pd(PdParams),
    /// Super-twisting sliding mode on the linear or the time-specified
    /// manifold (a sampled law).
    SuperTwisting(SuperTwistingParams),
    /// Linear time-varying MPC within the actuators' limits (a sampled
    /// law).
    Mpc(MpcParams),
}

/// A built law and the disturbance observer it flies with, if any
/// ([`crate::dob`]): what a scenario's controller entry builds.
pub type AnyController = Observed<AnyLaw>;
