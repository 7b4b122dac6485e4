//! The closed loop as a value: built from a plant, a law and a reference,
//! with actuators, sensors and disturbances added when wanted, and flown
//! with the integrator settings and observers.

use actuators::{Actuator, Ideal};
use airship_model::{F64x, Plant, Real, State};
use controllers::{Controller, Reference};
use sensors::{Sensing, SensorModel};

use crate::checks::explain;
use crate::disturbance::{Calm, LaneDisturbance, Same};
use crate::lockstep::Isa;
use crate::metrics::MetricsAcc;
use crate::observer::Observer;
use crate::outcome::{Refusal, RunSummary, diverged};
use crate::settings::{IntegratorConfig, SimSettings};
use crate::{LoopError, adaptive, fixed_step};

/// A plant flown by a law along a reference, with the actuators between
/// them, the sensors the law reads and the disturbances that act.
///
/// `T` of the parts is `f64` for one run ([`ClosedLoop::run`]) or a lane
/// vector [`F64x<N>`] for `N` samples in lock-step
/// ([`ClosedLoop::run_lanes`]): the plant's parameters, the law's memory and
/// the disturbances are per lane, the reference (a function of time only)
/// is shared. Both fly the same loop, so a sample gives the same bits alone
/// or in any lane of a group.
///
/// ```
/// use airship_model::{Airship, State};
/// use closed_loop::{ClosedLoop, PathReference, ReferenceConfig, SimSettings};
/// use controllers::TsNtsmcParams;
///
/// let reference = ReferenceConfig::paper().build(30.0)?;
/// let law = TsNtsmcParams::paper(20.0).build(Airship::paper())?;
/// let x0 = State {
///     eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
///     nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
/// };
/// let run = ClosedLoop::new(Airship::paper(), law, &reference)
///     .run(x0, &SimSettings::rk4(1e-3, 25_000), &mut ())?;
/// let t = run.metrics.convergence_time_s.expect("converges");
/// assert!(t > 19.0 && t <= 20.0, "{t}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct ClosedLoop<'r, P, C, R: ?Sized, A = Ideal, D = Calm> {
    /// The vehicle.
    pub(crate) plant: P,
    /// The control law (reset before every flight).
    pub(crate) law: C,
    /// The desired trajectory.
    pub(crate) reference: &'r R,
    /// Between the law and the plant (default [`Ideal`]).
    pub(crate) actuators: A,
    /// What acts on the plant besides the actuators (default [`Calm`]).
    pub(crate) disturbance: D,
    /// What the law sees, one per lane (empty: the true state).
    pub(crate) sensors: Vec<Sensing>,
}

impl<'r, P, C, R: ?Sized> ClosedLoop<'r, P, C, R> {
    /// `plant` flown by `law` along `reference`: ideal actuators, no
    /// disturbance, the law reading the true state (the paper's loop).
    pub fn new(plant: P, law: C, reference: &'r R) -> Self {
        ClosedLoop {
            plant,
            law,
            reference,
            actuators: Ideal,
            disturbance: Calm,
            sensors: Vec::new(),
        }
    }
}

impl<'r, P, C, R: ?Sized, A, D> ClosedLoop<'r, P, C, R, A, D> {
    /// The same loop with `actuators` between the law and the plant (their
    /// state is integrated with the plant's).
    pub fn with_actuators<A2>(self, actuators: A2) -> ClosedLoop<'r, P, C, R, A2, D> {
        ClosedLoop {
            plant: self.plant,
            law: self.law,
            reference: self.reference,
            actuators,
            disturbance: self.disturbance,
            sensors: self.sensors,
        }
    }

    /// The same loop disturbed by `disturbance`, the same in every lane.
    pub fn with_disturbance<'d, D2: ?Sized>(
        self,
        disturbance: &'d D2,
    ) -> ClosedLoop<'r, P, C, R, A, Same<'d, D2>> {
        self.with_lane_disturbance(Same(disturbance))
    }

    /// The same loop disturbed lane by lane ([`PerLane`](crate::PerLane)).
    pub fn with_lane_disturbance<D2>(self, disturbance: D2) -> ClosedLoop<'r, P, C, R, A, D2> {
        ClosedLoop {
            plant: self.plant,
            law: self.law,
            reference: self.reference,
            actuators: self.actuators,
            disturbance,
            sensors: self.sensors,
        }
    }

    /// The same loop with the law reading sensors of these models: one for
    /// a run (`Option<&SensorModel>` is such a list), one per lane for a
    /// group, none for the true state. Sensors are samples: the law is held
    /// between its updates, as a sampled law is.
    pub fn with_sensors<'m>(mut self, models: impl IntoIterator<Item = &'m SensorModel>) -> Self {
        self.sensors = models.into_iter().map(SensorModel::start).collect();
        self
    }

    /// The law.
    pub fn law(&self) -> &C {
        &self.law
    }

    /// Why this loop would be refused from `x0` with `sim`, checked before
    /// the first step by every integrator (`None`: it flies).
    pub fn refusal(&self, x0: &State, sim: &SimSettings) -> Option<Refusal>
    where
        P: Plant,
        C: Controller,
        R: Reference,
        A: Actuator<f64>,
        D: LaneDisturbance<f64>,
    {
        self.check_start::<f64>(x0, sim)
    }

    /// The one refusal path of every integrator and lane count.
    pub(crate) fn check_start<T: Real>(&self, x0: &State, sim: &SimSettings) -> Option<Refusal>
    where
        P: Plant<T>,
        C: Controller<T>,
        R: Reference,
        A: Actuator<T>,
        D: LaneDisturbance<T>,
    {
        if !sim.integrator.is_fixed_step() {
            // Trial steps are rejected and retried back in time: a
            // discrete update cannot be called so.
            if !self.sensors.is_empty() {
                return Some(Refusal::SensorsNeedFixedStep);
            }
            if self.law.is_sampled() {
                return Some(Refusal::SampledLawNeedsFixedStep);
            }
            if std::mem::size_of::<A::Lag>() > 0 {
                return Some(Refusal::ActuatorsNeedFixedStep);
            }
        }
        // Sensors built for another step would sample at another rate.
        if let Some(m) = self.sensors.first().map(Sensing::model) {
            let dt = sim.dt_s;
            if (m.period_steps() as f64 * dt - m.period_s()).abs() > 1e-9 * m.period_s() {
                return Some(Refusal::SensorsForAnotherStep {
                    period_steps: m.period_steps(),
                    built_for_dt_s: m.period_s() / m.period_steps() as f64,
                    dt_s: dt,
                });
            }
        }
        // Wind needs a plant that models moving air; a plant that does not
        // is refused rather than flown in still air.
        if !self.plant.models_air() && self.disturbance.air(0.0).is_some() {
            return Some(Refusal::WindWithoutAir);
        }
        explain(x0, &self.reference.sample(0.0), &sim.bounds).map(Refusal::InitialState)
    }

    /// `lanes` summaries of a refused start.
    fn refused(&self, why: &Refusal, lanes: usize, x0: State, sim: &SimSettings) -> Vec<RunSummary>
    where
        R: Reference,
    {
        let r = self.reference.sample(0.0);
        (0..lanes)
            .map(|_| {
                let acc = MetricsAcc::new(&sim.metrics);
                diverged(0.0, why.to_string(), acc, 0, x0, &r, 0.0)
            })
            .collect()
    }

    /// Flies one run from `x0` over the horizon of `sim`, with any
    /// integrator; `observer` sees every step, and the final state of a
    /// completed run. The law and the actuators are reset first. A run
    /// that diverges, or is refused at the start ([`ClosedLoop::refusal`]),
    /// is an outcome; the error is only for sensors given for more than
    /// one lane.
    pub fn run<O: Observer>(
        &mut self,
        x0: State,
        sim: &SimSettings,
        observer: &mut O,
    ) -> Result<RunSummary, LoopError>
    where
        P: Plant,
        C: Controller,
        R: Reference,
        A: Actuator<f64>,
        D: LaneDisturbance<f64>,
    {
        self.check_lanes(1, 1)?;
        if let Some(why) = self.check_start::<f64>(&x0, sim) {
            return Ok(self.refused(&why, 1, x0, sim).remove(0));
        }
        Ok(match sim.integrator {
            IntegratorConfig::DormandPrince {
                rtol,
                atol,
                max_dt_s,
                min_dt_s,
            } => {
                adaptive::dormand_prince(self, x0, sim, observer, [rtol, atol, max_dt_s, min_dt_s])
            }
            _ => fixed_step::fly::<f64, _, _, _, _, _, _>(
                self,
                x0,
                sim,
                std::slice::from_mut(observer),
            )
            .remove(0),
        })
    }

    /// Flies `N` samples in lock-step from the same `x0`, lane `l` on lane
    /// `l` of the plant, the law's memory and the disturbance, observed by
    /// `observers[l]`; compiled for AVX2 when `isa` says so. Fixed-step
    /// integrators only: an adaptive one's steps are each run's own
    /// ([`LoopError::NotFixedStep`]).
    pub fn run_lanes<const N: usize, O: Observer>(
        &mut self,
        isa: Isa,
        x0: State,
        sim: &SimSettings,
        observers: &mut [O],
    ) -> Result<Vec<RunSummary>, LoopError>
    where
        P: Plant<F64x<N>>,
        C: Controller<F64x<N>>,
        R: Reference,
        A: Actuator<F64x<N>>,
        D: LaneDisturbance<F64x<N>>,
    {
        match self.run_lanes_on_avx2(isa, x0, sim, observers)? {
            Some(summaries) => Ok(summaries),
            // The portable copy of the loop, compiled only for callers of
            // `run_lanes` (a batch flies samples alone without AVX2).
            None => Ok(crate::fixed_step::fly(self, x0, sim, observers)),
        }
    }

    /// [`run_lanes`](Self::run_lanes) on AVX2 only, for a batch's groups
    /// (`Ok(None)`: `isa` has no AVX2 and nothing flew; the batch flies the
    /// samples one by one), so that no portable group loop is compiled for
    /// the batch.
    pub(crate) fn run_lanes_on_avx2<const N: usize, O: Observer>(
        &mut self,
        isa: Isa,
        x0: State,
        sim: &SimSettings,
        observers: &mut [O],
    ) -> Result<Option<Vec<RunSummary>>, LoopError>
    where
        P: Plant<F64x<N>>,
        C: Controller<F64x<N>>,
        R: Reference,
        A: Actuator<F64x<N>>,
        D: LaneDisturbance<F64x<N>>,
    {
        if let Some(refused) = self.start_lanes::<N>(x0, sim, observers.len())? {
            return Ok(Some(refused));
        }
        Ok(crate::lockstep::fly_on_avx2(self, isa, x0, sim, observers))
    }

    /// The checks before a group's first step: the settings and the lanes
    /// (an error), then the refusals (`Some`: every lane's refused summary).
    fn start_lanes<const N: usize>(
        &self,
        x0: State,
        sim: &SimSettings,
        observers: usize,
    ) -> Result<Option<Vec<RunSummary>>, LoopError>
    where
        P: Plant<F64x<N>>,
        C: Controller<F64x<N>>,
        R: Reference,
        A: Actuator<F64x<N>>,
        D: LaneDisturbance<F64x<N>>,
    {
        if !sim.integrator.is_fixed_step() {
            return Err(LoopError::NotFixedStep {
                integrator: sim.integrator.name(),
            });
        }
        self.check_lanes(N, observers)?;
        Ok(self
            .check_start::<F64x<N>>(&x0, sim)
            .map(|why| self.refused(&why, N, x0, sim)))
    }

    /// Observers and sensors, one per lane (or no sensors), all sensors at
    /// one rate.
    fn check_lanes(&self, lanes: usize, observers: usize) -> Result<(), LoopError> {
        if observers != lanes {
            return Err(LoopError::LaneCount {
                lanes,
                given: observers,
                what: "observers",
            });
        }
        if !self.sensors.is_empty() && self.sensors.len() != lanes {
            return Err(LoopError::LaneCount {
                lanes,
                given: self.sensors.len(),
                what: "sensors",
            });
        }
        let period = |s: &Sensing| s.model().period_steps();
        if let Some(other) = self
            .sensors
            .iter()
            .map(period)
            .find(|&p| Some(p) != self.sensors.first().map(period))
        {
            return Err(LoopError::MixedSensorRates {
                first: period(&self.sensors[0]),
                other,
            });
        }
        Ok(())
    }
}
