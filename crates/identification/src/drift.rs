//! How far a model drifts from logged flights (SPEC 10.4): each flight
//! replayed from its logged state with its logged inputs.
//!
//! - **From the start**: one replay from a segment's first row; the
//!   position error `||p_sim - p_log||` (m) and the attitude error (the
//!   angle of `R_sim^T R_log`, rad) at every row, reported as the mean over
//!   the segment, the final value, and the values at the horizons
//!   [`HORIZONS_S`].
//! - **Multi-step prediction**: a replay restarted from the logged state
//!   every [`DriftConfig::restart_every_s`] along the flight; the mean over
//!   restarts of the error at each horizon (a restart counts at a horizon
//!   only if the segment lasts that long after it).
//!
//! A flight of several segments (a log with gaps) averages its segments'
//! values; a flight set averages its flights' (and pools the restarts).

use airship_model::{Kinematics, Plant, State, Vec6};
use closed_loop::replay;
use serde::Serialize;

use crate::FlightLog;

/// The horizons at which errors are reported, s.
pub const HORIZONS_S: [f64; 3] = [1.0, 5.0, 10.0];

/// How to replay and measure.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DriftConfig {
    /// RK4 steps between two logged rows (1: the log's own step).
    pub substeps: u32,
    /// Time between two restarts of the multi-step prediction, s.
    pub restart_every_s: f64,
    /// Step of the error-growth curve, s (up to the longest horizon).
    pub curve_step_s: f64,
}

impl Default for DriftConfig {
    fn default() -> Self {
        DriftConfig {
            substeps: 1,
            restart_every_s: 1.0,
            curve_step_s: 0.1,
        }
    }
}

/// The errors at one horizon.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AtHorizon {
    /// The horizon, s.
    pub horizon_s: f64,
    /// Position error, m (`None`: nothing lasted that long).
    pub position_m: Option<f64>,
    /// Attitude error, rad.
    pub attitude_rad: Option<f64>,
    /// How many replays reached it (segments from the start, restarts for
    /// a prediction).
    pub count: usize,
}

/// The drift of one replay from the start.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FromStart {
    /// Mean position error over the rows, m.
    pub mean_position_m: f64,
    /// Position error at the last row, m.
    pub final_position_m: f64,
    /// Mean attitude error, rad.
    pub mean_attitude_rad: f64,
    /// Attitude error at the last row, rad.
    pub final_attitude_rad: f64,
    /// At [`HORIZONS_S`].
    pub at: Vec<AtHorizon>,
}

/// One flight replayed by one model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FlightDrift {
    /// The flight's name.
    pub flight: String,
    /// Its duration, s (the segments' spans added).
    pub duration_s: f64,
    /// Its number of segments.
    pub segments: usize,
    /// The drift from the start.
    pub from_start: FromStart,
    /// The multi-step prediction at [`HORIZONS_S`].
    pub prediction: Vec<AtHorizon>,
    /// Why a replay from the start stopped early, if one did (its errors
    /// then count up to where it stopped).
    pub stopped: Option<String>,
    /// The replay from the start, for figures: `(t_s, x_m, y_m, z_m)` of
    /// the model at every row.
    #[serde(skip)]
    pub track: Vec<[f64; 4]>,
    /// The error-growth curve: the mean position error over restarts at
    /// `k * curve_step_s`, `(horizon_s, error_m, restarts)`.
    #[serde(skip)]
    pub curve: Vec<(f64, f64, usize)>,
}

/// A set of flights replayed by one model: the flights' averages.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DriftSummary {
    /// Number of flights.
    pub flights: usize,
    /// Mean over flights of their mean position error, m.
    pub mean_position_m: f64,
    /// Mean over flights of their final position error, m.
    pub final_position_m: f64,
    /// Mean over flights of their mean attitude error, rad.
    pub mean_attitude_rad: f64,
    /// Mean over flights of their final attitude error, rad.
    pub final_attitude_rad: f64,
    /// From the start, at [`HORIZONS_S`]: the mean over the flights that
    /// last that long.
    pub at: Vec<AtHorizon>,
    /// Multi-step prediction at [`HORIZONS_S`], pooled over every restart
    /// of every flight.
    pub prediction: Vec<AtHorizon>,
}

/// The logged velocity, or one estimated from the pose by central
/// differences (one-sided at the ends, angles unwrapped): `V = J^-1
/// eta_dot` (SPEC 10.1).
pub fn velocities(log: &FlightLog) -> Vec<Vec6> {
    if let Some(nu) = &log.nu {
        return nu.clone();
    }
    let n = log.len();
    let mut eta = log.eta.clone();
    for k in 1..n {
        for i in 3..6 {
            let d = eta[k][i] - eta[k - 1][i];
            eta[k][i] -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
        }
    }
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            let dt = log.t_s[b] - log.t_s[a];
            let eta_dot: Vec6 = std::array::from_fn(|i| (eta[b][i] - eta[a][i]) / dt);
            match Kinematics::new(&log.eta[k]) {
                Ok(kin) => kin.body_velocity(&eta_dot),
                Err(_) => [f64::NAN; 6],
            }
        })
        .collect()
}

/// The attitude error between two poses: the angle of `R_a^T R_b`, rad.
pub fn attitude_error_rad(a: &Vec6, b: &Vec6) -> f64 {
    let (Ok(ka), Ok(kb)) = (Kinematics::new(a), Kinematics::new(b)) else {
        return f64::NAN;
    };
    let rel = ka.r.transpose().mul_mat(&kb.r).0;
    let cos = 0.5 * (rel[0][0] + rel[1][1] + rel[2][2] - 1.0);
    let sin = 0.5
        * ((rel[2][1] - rel[1][2]).powi(2)
            + (rel[0][2] - rel[2][0]).powi(2)
            + (rel[1][0] - rel[0][1]).powi(2))
        .sqrt();
    sin.atan2(cos)
}

fn position_error_m(a: &Vec6, b: &Vec6) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The first row of `seg` at or after time `t`, if the segment reaches it.
fn row_at(log: &FlightLog, seg: &std::ops::Range<usize>, t: f64) -> Option<usize> {
    let rows = &log.t_s[seg.clone()];
    let i = rows.partition_point(|&x| x < t - 1e-9);
    (i < rows.len()).then_some(seg.start + i)
}

fn mean(x: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = x.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Replays `log` on `plant` with its body wrenches `inputs` (one per row)
/// and measures the drift. `cfg`'s intervals must be positive
/// ([`crate::validate`] checks them and says which is not).
pub fn flight_drift<P: Plant>(
    plant: &P,
    log: &FlightLog,
    inputs: &[Vec6],
    cfg: &DriftConfig,
) -> FlightDrift {
    assert!(
        cfg.restart_every_s > 0.0 && cfg.curve_step_s > 0.0,
        "DriftConfig's intervals must be positive: {cfg:?}"
    );
    assert_eq!(inputs.len(), log.len(), "one input per logged row");
    let nu = velocities(log);
    let state_at = |k: usize| State {
        eta: log.eta[k],
        nu: nu[k],
    };
    let max_h = HORIZONS_S[HORIZONS_S.len() - 1];
    let curve_len = (max_h / cfg.curve_step_s).round() as usize + 1;
    let mut curve_sum = vec![(0.0, 0usize); curve_len];
    let mut starts = Vec::new();
    let mut pred: Vec<Vec<(f64, f64)>> = vec![Vec::new(); HORIZONS_S.len()];
    let mut track = Vec::new();
    let mut stopped = None;
    let mut duration_s = 0.0;
    for seg in &log.segments {
        let t0 = log.t_s[seg.start];
        duration_s += log.t_s[seg.end - 1] - t0;
        // From the start.
        let r = replay(
            plant,
            &state_at(seg.start),
            &log.t_s[seg.clone()],
            &inputs[seg.clone()],
            cfg.substeps,
        );
        if let Some(e) = &r.stopped {
            stopped.get_or_insert_with(|| {
                format!(
                    "{e} at t = {:.3} s",
                    log.t_s[seg.start + r.states.len() - 1]
                )
            });
        }
        let errs: Vec<(f64, f64)> = r
            .states
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let k = seg.start + i;
                track.push([log.t_s[k], s.eta[0], s.eta[1], s.eta[2]]);
                (
                    position_error_m(&s.eta, &log.eta[k]),
                    attitude_error_rad(&s.eta, &log.eta[k]),
                )
            })
            .collect();
        let at: Vec<Option<(f64, f64)>> = HORIZONS_S
            .iter()
            .map(|h| row_at(log, seg, t0 + h).and_then(|k| errs.get(k - seg.start).copied()))
            .collect();
        starts.push((errs.clone(), at));
        // Multi-step prediction.
        let mut t_restart = t0;
        while let Some(k0) = row_at(log, seg, t_restart) {
            let end = row_at(log, seg, log.t_s[k0] + max_h).map_or(seg.end, |k| k + 1);
            if end - k0 < 2 {
                break;
            }
            let r = replay(
                plant,
                &state_at(k0),
                &log.t_s[k0..end],
                &inputs[k0..end],
                cfg.substeps,
            );
            let err_at = |t: f64| {
                row_at(log, seg, t).and_then(|k| {
                    r.states.get(k - k0).map(|s| {
                        (
                            position_error_m(&s.eta, &log.eta[k]),
                            attitude_error_rad(&s.eta, &log.eta[k]),
                        )
                    })
                })
            };
            for (j, h) in HORIZONS_S.iter().enumerate() {
                if let Some(e) = err_at(log.t_s[k0] + h) {
                    pred[j].push(e);
                }
            }
            for (i, c) in curve_sum.iter_mut().enumerate() {
                if let Some((p, _)) = err_at(log.t_s[k0] + i as f64 * cfg.curve_step_s) {
                    c.0 += p;
                    c.1 += 1;
                }
            }
            t_restart += cfg.restart_every_s;
        }
    }
    let all = || starts.iter().flat_map(|(e, _)| e.iter());
    let from_start = FromStart {
        mean_position_m: mean(all().map(|e| e.0)).unwrap_or(f64::NAN),
        final_position_m: mean(starts.iter().filter_map(|(e, _)| e.last().map(|x| x.0)))
            .unwrap_or(f64::NAN),
        mean_attitude_rad: mean(all().map(|e| e.1)).unwrap_or(f64::NAN),
        final_attitude_rad: mean(starts.iter().filter_map(|(e, _)| e.last().map(|x| x.1)))
            .unwrap_or(f64::NAN),
        at: HORIZONS_S
            .iter()
            .enumerate()
            .map(|(j, &h)| {
                let vals: Vec<(f64, f64)> = starts.iter().filter_map(|(_, at)| at[j]).collect();
                AtHorizon {
                    horizon_s: h,
                    position_m: mean(vals.iter().map(|v| v.0)),
                    attitude_rad: mean(vals.iter().map(|v| v.1)),
                    count: vals.len(),
                }
            })
            .collect(),
    };
    FlightDrift {
        flight: log.name.clone(),
        duration_s,
        segments: log.segments.len(),
        from_start,
        prediction: horizons(&pred),
        stopped,
        track,
        curve: curve_sum
            .iter()
            .enumerate()
            .filter(|(_, c)| c.1 > 0)
            .map(|(i, c)| (i as f64 * cfg.curve_step_s, c.0 / c.1 as f64, c.1))
            .collect(),
    }
}

fn horizons(pred: &[Vec<(f64, f64)>]) -> Vec<AtHorizon> {
    HORIZONS_S
        .iter()
        .zip(pred)
        .map(|(&h, v)| AtHorizon {
            horizon_s: h,
            position_m: mean(v.iter().map(|e| e.0)),
            attitude_rad: mean(v.iter().map(|e| e.1)),
            count: v.len(),
        })
        .collect()
}

/// The averages of a set of flights (see [`DriftSummary`]).
pub fn summarise(flights: &[FlightDrift]) -> DriftSummary {
    let f = |g: &dyn Fn(&FlightDrift) -> f64| mean(flights.iter().map(g)).unwrap_or(f64::NAN);
    let pooled = |j: usize, pick: &dyn Fn(&AtHorizon) -> Option<f64>| {
        let (s, n) = flights.iter().fold((0.0, 0usize), |(s, n), fl| {
            let a = &fl.prediction[j];
            match pick(a) {
                Some(v) => (s + v * a.count as f64, n + a.count),
                None => (s, n),
            }
        });
        ((n > 0).then(|| s / n as f64), n)
    };
    DriftSummary {
        flights: flights.len(),
        mean_position_m: f(&|d| d.from_start.mean_position_m),
        final_position_m: f(&|d| d.from_start.final_position_m),
        mean_attitude_rad: f(&|d| d.from_start.mean_attitude_rad),
        final_attitude_rad: f(&|d| d.from_start.final_attitude_rad),
        at: HORIZONS_S
            .iter()
            .enumerate()
            .map(|(j, &h)| {
                let reach: Vec<&AtHorizon> = flights
                    .iter()
                    .map(|d| &d.from_start.at[j])
                    .filter(|a| a.position_m.is_some())
                    .collect();
                AtHorizon {
                    horizon_s: h,
                    position_m: mean(reach.iter().filter_map(|a| a.position_m)),
                    attitude_rad: mean(reach.iter().filter_map(|a| a.attitude_rad)),
                    count: reach.len(),
                }
            })
            .collect(),
        prediction: HORIZONS_S
            .iter()
            .enumerate()
            .map(|(j, &h)| {
                let (p, n) = pooled(j, &|a| a.position_m);
                let (q, _) = pooled(j, &|a| a.attitude_rad);
                AtHorizon {
                    horizon_s: h,
                    position_m: p,
                    attitude_rad: q,
                    count: n,
                }
            })
            .collect(),
    }
}
