//! The decimated time series of one run, as written to `trace.csv`.

use airship_model::Vec6;
use closed_loop::{Observer, StepView};

/// One logged row: the state and reference at a step start, the sliding
/// variable, and the control averaged over the log interval that ends at
/// this row (so the step-rate chattering of a unit-vector law does not alias
/// into the log; SPEC 4.2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TraceRow {
    /// Time, s (the `t_s` column of `trace.csv`).
    pub time_s: f64,
    /// `eta`: x, y, z (m), roll, pitch, yaw (rad).
    pub eta: Vec6,
    /// `eta_d`, same units.
    pub eta_d: Vec6,
    /// Sliding variable `s`.
    pub s: Vec6,
    /// Earth-frame generalised force `u` (N, N·m), interval mean.
    pub u: Vec6,
    /// Body wrench `tau = J^T u` (N, N·m), interval mean.
    pub tau: Vec6,
}

impl TraceRow {
    /// Tracking error `e = eta - eta_d`.
    pub fn e(&self) -> Vec6 {
        std::array::from_fn(|i| self.eta[i] - self.eta_d[i])
    }

    /// The row's values in [`TRACE_HEADER`] order.
    pub fn fields(&self) -> [f64; 37] {
        let e = self.e();
        let mut out = [0.0; 37];
        out[0] = self.time_s;
        for (k, block) in [self.eta, self.eta_d, e, self.s, self.u, self.tau]
            .iter()
            .enumerate()
        {
            out[1 + 6 * k..7 + 6 * k].copy_from_slice(block);
        }
        out
    }
}

/// The CSV header of `trace.csv`, matching [`TraceRow::fields`].
pub const TRACE_HEADER: [&str; 37] = [
    "t_s", "x", "y", "z", "roll", "pitch", "yaw", "x_d", "y_d", "z_d", "roll_d", "pitch_d",
    "yaw_d", "e_x", "e_y", "e_z", "e_roll", "e_pitch", "e_yaw", "s1", "s2", "s3", "s4", "s5", "s6",
    "u1", "u2", "u3", "u4", "u5", "u6", "tau1", "tau2", "tau3", "tau4", "tau5", "tau6",
];

/// A run's logged rows, in time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// The rows.
    pub rows: Vec<TraceRow>,
    /// What the actuators did at each row (`None` with ideal actuators).
    pub actuators: Option<ActuatorTrace>,
    /// The disturbance observer's estimate `d_hat` at each row, body
    /// frame, N and N·m (`None` when the law flies without one).
    pub disturbance: Option<Vec<Vec6>>,
}

/// The actuators' side of a trace, row for row with [`Trace::rows`]; each
/// value is the mean over the log interval that ends at its row, like
/// `u` and `tau`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ActuatorTrace {
    /// Whether the channels are thrusters (else the six axes of a box).
    pub thrusters: bool,
    /// Each channel's name (`Channels::name`).
    pub names: Vec<String>,
    /// Each channel's range `(min, max)`, N (or the axis' unit).
    pub ranges: Vec<(f64, f64)>,
    /// The achieved wrench `tau_a` per row, N and N·m.
    pub tau_a: Vec<Vec6>,
    /// Each channel's output per row, `names.len()` values a row.
    pub outputs: Vec<f64>,
}

impl ActuatorTrace {
    /// For the channels of a run.
    pub fn for_channels(ch: &actuators::Channels) -> Self {
        ActuatorTrace {
            thrusters: ch.is_thrusters(),
            names: (0..ch.len()).map(|j| ch.name(j).to_string()).collect(),
            ranges: (0..ch.len()).map(|j| ch.range(j)).collect(),
            tau_a: Vec::new(),
            outputs: Vec::new(),
        }
    }

    /// Channel `j`'s outputs, row by row.
    pub fn channel(&self, j: usize) -> impl Iterator<Item = f64> + '_ {
        self.outputs
            .iter()
            .skip(j)
            .step_by(self.names.len().max(1))
            .copied()
    }
}

/// An [`Observer`] that keeps every logged row of a run, with `u` and `tau`
/// averaged over each log interval.
#[derive(Clone, Debug, Default)]
pub struct TraceRecorder {
    /// The rows so far.
    pub trace: Trace,
    sum_u: Vec6,
    sum_tau: Vec6,
    sum_tau_a: Vec6,
    sum_y: Vec<f64>,
    n: u32,
}

impl TraceRecorder {
    /// A recorder with room for `rows` rows.
    pub fn with_capacity(rows: usize) -> Self {
        TraceRecorder {
            trace: Trace {
                rows: Vec::with_capacity(rows),
                actuators: None,
                disturbance: None,
            },
            ..Self::default()
        }
    }

    /// Also records what `channels` do ([`Trace::actuators`]).
    pub fn with_actuators(mut self, channels: Option<&actuators::Channels>) -> Self {
        if let Some(ch) = channels {
            let mut a = ActuatorTrace::for_channels(ch);
            a.tau_a.reserve(self.trace.rows.capacity());
            a.outputs.reserve(self.trace.rows.capacity() * ch.len());
            self.sum_y = vec![0.0; ch.len()];
            self.trace.actuators = Some(a);
        }
        self
    }

    /// Also records the disturbance observer's estimate
    /// ([`Trace::disturbance`]), when `observed`.
    pub fn with_disturbance_estimate(mut self, observed: bool) -> Self {
        if observed {
            self.trace.disturbance = Some(Vec::with_capacity(self.trace.rows.capacity()));
        }
        self
    }
}

impl Observer for TraceRecorder {
    #[inline]
    fn observe(&mut self, step: &StepView<'_>) {
        if let (Some(a), Some(_)) = (step.actuators, self.trace.actuators.as_ref()) {
            for i in 0..6 {
                self.sum_tau_a[i] += a.tau_a[i];
            }
            for (s, y) in self.sum_y.iter_mut().zip(a.outputs) {
                *s += y;
            }
        }
        for i in 0..6 {
            self.sum_u[i] += step.control.u[i];
            self.sum_tau[i] += step.tau[i];
        }
        self.n += 1;
        if step.log {
            let k = 1.0 / f64::from(self.n);
            self.trace.rows.push(TraceRow {
                time_s: step.time_s,
                eta: step.state.eta,
                eta_d: step.reference.eta_d,
                s: step.control.s,
                u: self.sum_u.map(|v| v * k),
                tau: self.sum_tau.map(|v| v * k),
            });
            if let Some(d) = self.trace.disturbance.as_mut() {
                d.push(step.control.disturbance);
            }
            if let Some(a) = self.trace.actuators.as_mut() {
                a.tau_a.push(self.sum_tau_a.map(|v| v * k));
                a.outputs.extend(self.sum_y.iter().map(|v| v * k));
                self.sum_tau_a = [0.0; 6];
                self.sum_y.iter_mut().for_each(|v| *v = 0.0);
            }
            self.sum_u = [0.0; 6];
            self.sum_tau = [0.0; 6];
            self.n = 0;
        }
    }
}
