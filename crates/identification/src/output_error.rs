//! Output error (SPEC 10.3): the parameters that make the replayed flights
//! match the logged ones, since the equation error is biased by noisy
//! derivatives.
//!
//! Each stage cuts every segment of every log into windows of a given
//! length (the last stage usually whole segments), replays each window
//! from its logged state with its logged wrenches (RK4, as validation
//! does), and minimises the squared position error plus the attitude error
//! (the vector part of `R_logged^T R_replayed`, weighted in metres per
//! radian) at every `stride`-th row, on the Gauss-Newton model (`J` by
//! forward differences of the replays, windows in parallel and summed in a
//! fixed order, so the result does not depend on the thread count).
//!
//! Two optimisers ([`Optimiser`]): Levenberg-Marquardt whose every step is
//! the bounded least-squares problem clarabel solves (the default: a
//! parameter at a bound leaves it when the gradient says so), and argmin's
//! trust region with Steihaug's step, the bounds kept by clamping (a
//! clamped parameter has no gradient, so it stays there). The first is
//! written here because argmin has no bounded least-squares method; it is
//! tested against the second, and on the RGBlimp it ends lower in as many
//! iterations (docs/identification.md).

use std::sync::Mutex;

use airship_model::{Airship, AirshipParams, Kinematics, State, Vec6};
use argmin::core::{CostFunction, Error, Executor, Gradient, Hessian};
use argmin::solver::trustregion::{Steihaug, TrustRegion};
use closed_loop::{InSteadyAir, replay};
use rayon::prelude::*;

use crate::estimate::Normal;
use crate::fit_params::{FitParam, wind_of, with_constants, with_values};
use crate::{AirshipConstants, FlightLog, drift};

/// How the output error is set up.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct OutputErrorConfig {
    /// The window length of each stage, s (`inf`: whole segments).
    pub stages_s: Vec<f64>,
    /// Every how many logged rows a window's error is sampled.
    pub stride: usize,
    /// How many metres of position error one radian of attitude error
    /// counts as.
    pub attitude_weight_m_per_rad: f64,
    /// RK4 steps between two logged rows.
    pub substeps: u32,
    /// Iterations at most, per stage.
    pub max_iterations: u64,
    /// The method that minimises each stage.
    pub optimiser: Optimiser,
}

/// How a stage is minimised.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Optimiser {
    /// Levenberg-Marquardt, each step a bounded least-squares problem
    /// solved by clarabel ([`levenberg_marquardt`]).
    #[default]
    LevenbergMarquardt,
    /// argmin's trust region with Steihaug's conjugate-gradient step, the
    /// bounds kept by clamping ([`trust_region`]).
    TrustRegion,
}

impl std::str::FromStr for Optimiser {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "levenberg-marquardt" => Ok(Optimiser::LevenbergMarquardt),
            "trust-region" => Ok(Optimiser::TrustRegion),
            _ => Err(format!(
                "`{s}` is not an optimiser (levenberg-marquardt, trust-region)"
            )),
        }
    }
}

impl Default for OutputErrorConfig {
    /// 3 s windows then whole segments, sampled at 10 Hz of a 60 Hz log,
    /// 0.3 m per radian (a metre-long blimp's ends; not SPEC 10.3's 1 m:
    /// at 1 m the attitude noise of a log's starting states excites what
    /// the flight never moved, and an unexcited inertia passes for
    /// determined), 20 Levenberg-Marquardt iterations a stage.
    fn default() -> Self {
        OutputErrorConfig {
            stages_s: vec![3.0, f64::INFINITY],
            stride: 6,
            attitude_weight_m_per_rad: 0.3,
            substeps: 1,
            max_iterations: 20,
            optimiser: Optimiser::LevenbergMarquardt,
        }
    }
}

/// The length of a cluster of residuals for the covariance, s.
pub const CLUSTER_S: f64 = 3.0;

/// The error a sample counts, per component, when the replay stopped
/// before it (left the envelope): a metre.
const STOPPED: f64 = 1.0;

/// One flight ready for replay.
pub struct Flight<'a> {
    log: &'a FlightLog,
    nu: Vec<Vec6>,
    tau: &'a [Vec6],
    constants: AirshipConstants,
}

impl<'a> Flight<'a> {
    /// A log and its body wrenches.
    pub fn new(log: &'a FlightLog, tau: &'a [Vec6]) -> Self {
        Flight {
            nu: drift::velocities(log),
            log,
            tau,
            constants: Vec::new(),
        }
    }

    /// The flight with its per-flight constants on the airship
    /// ([`crate::Model::for_log`]): replayed with them over the fit's values.
    pub fn with_constants(mut self, constants: &AirshipConstants) -> Self {
        self.constants = constants.clone();
        self
    }
}

/// The airship of each flight at `p` (one shared by every flight without
/// constants), or `None` when one is not a valid airship.
pub(crate) fn airships(
    base: &AirshipParams,
    fit: &[FitParam],
    p: &[f64],
    flights: &[Flight],
) -> Option<Vec<Airship>> {
    let shared = with_values(base, fit, p);
    let plain = Airship::new(shared).ok()?;
    flights
        .iter()
        .map(|f| {
            if f.constants.is_empty() {
                Some(plain)
            } else {
                Airship::new(with_constants(&shared, &f.constants)).ok()
            }
        })
        .collect()
}

/// A window: rows `start..=end` of flight `flight`.
#[derive(Clone, Copy, Debug)]
struct Window {
    flight: usize,
    start: usize,
    end: usize,
}

fn windows(flights: &[Flight], length_s: f64, stride: usize) -> Vec<Window> {
    let mut out = Vec::new();
    for (f, fl) in flights.iter().enumerate() {
        let t = &fl.log.t_s;
        for seg in &fl.log.segments {
            let mut start = seg.start;
            while start + stride < seg.end {
                let end = if length_s.is_finite() {
                    let stop = t[start] + length_s;
                    let k = t[start..seg.end].partition_point(|&x| x < stop - 1e-9);
                    // At least one row on: a window shorter than a row
                    // still moves.
                    (start + k).clamp(start + 1, seg.end - 1)
                } else {
                    seg.end - 1
                };
                if end >= start + stride {
                    out.push(Window {
                        flight: f,
                        start,
                        end,
                    });
                }
                start = end;
            }
        }
    }
    out
}

/// The residuals of one window on `airship` in the steady wind `wind_m_s`.
fn residuals(
    airship: &Airship,
    wind_m_s: [f64; 3],
    fl: &Flight,
    w: &Window,
    cfg: &OutputErrorConfig,
    out: &mut Vec<f64>,
) {
    out.clear();
    let x0 = State {
        eta: fl.log.eta[w.start],
        nu: fl.nu[w.start],
    };
    let plant = InSteadyAir {
        plant: airship,
        wind_m_s,
    };
    let r = replay(
        &plant,
        &x0,
        &fl.log.t_s[w.start..=w.end],
        &fl.tau[w.start..=w.end],
        cfg.substeps,
    );
    let mut k = cfg.stride;
    while w.start + k <= w.end {
        let logged = &fl.log.eta[w.start + k];
        match r.states.get(k) {
            Some(s) => {
                for i in 0..3 {
                    out.push(s.eta[i] - logged[i]);
                }
                let a = attitude_vee(logged, &s.eta);
                out.extend(a.map(|x| x * cfg.attitude_weight_m_per_rad));
            }
            None => out.extend([STOPPED; 6]),
        }
        k += cfg.stride;
    }
}

/// The vector part of `R_a^T R_b` (the rotation from `a` to `b`, small
/// angles: its axis times the sine of its angle), rad.
fn attitude_vee(a: &Vec6, b: &Vec6) -> [f64; 3] {
    let (Ok(ka), Ok(kb)) = (Kinematics::new(a), Kinematics::new(b)) else {
        return [STOPPED; 3];
    };
    let m = ka.r.transpose().mul_mat(&kb.r).0;
    [
        0.5 * (m[2][1] - m[1][2]),
        0.5 * (m[0][2] - m[2][0]),
        0.5 * (m[1][0] - m[0][1]),
    ]
}

/// The replays of every window at a parameter point.
pub struct Problem<'a> {
    base: AirshipParams,
    wind_m_s: [f64; 3],
    fit: &'a [FitParam],
    flights: &'a [Flight<'a>],
    windows: Vec<Window>,
    cfg: &'a OutputErrorConfig,
}

impl<'a> Problem<'a> {
    /// The windows of length `length_s` over `flights`.
    pub fn new(
        base: AirshipParams,
        fit: &'a [FitParam],
        flights: &'a [Flight<'a>],
        length_s: f64,
        cfg: &'a OutputErrorConfig,
    ) -> Self {
        Problem {
            windows: windows(flights, length_s, cfg.stride.max(1)),
            base,
            wind_m_s: [0.0; 3],
            fit,
            flights,
            cfg,
        }
    }

    /// The same windows replayed in the steady wind `wind_m_s` (m/s,
    /// earth frame; the base value of any wind component fitted).
    pub fn in_wind(mut self, wind_m_s: [f64; 3]) -> Self {
        self.wind_m_s = wind_m_s;
        self
    }

    /// The number of windows.
    pub fn windows(&self) -> usize {
        self.windows.len()
    }

    /// The squared error and, with `jacobian`, the normal equations (one
    /// cluster per window) at `p`. `None` when `p` is not a valid airship.
    pub fn evaluate(&self, p: &[f64], jacobian: bool) -> Option<Normal> {
        let airship = airships(&self.base, self.fit, p, self.flights)?;
        let wind = wind_of(self.wind_m_s, self.fit, p);
        let n = self.fit.len();
        // The perturbed airships: forward differences, backward at an
        // upper bound; a step that is not a valid airship gives no column.
        // Per parameter: the flights' airships and the wind a step away,
        // and the step.
        type Perturbed = Option<(Vec<Airship>, [f64; 3], f64)>;
        let perturbed: Vec<Perturbed> = if jacobian {
            (0..n)
                .map(|j| {
                    let f = &self.fit[j];
                    // A wind's scale: a centimetre a second at least.
                    let mag = match f.wind_axis() {
                        Some(_) => p[j].abs().max(1e-2),
                        None => p[j].abs().max(f.get(&self.base).abs()),
                    };
                    let mut h = if mag > 0.0 { 1e-6 * mag } else { 1e-9 };
                    if p[j] + h > f.hi {
                        h = -h;
                    }
                    let mut q = p.to_vec();
                    q[j] += h;
                    airships(&self.base, self.fit, &q, self.flights)
                        .map(|a| (a, wind_of(self.wind_m_s, self.fit, &q), h))
                })
                .collect()
        } else {
            Vec::new()
        };
        let parts: Vec<Normal> = self
            .windows
            .par_iter()
            .map(|w| {
                let fl = &self.flights[w.flight];
                let mut r0 = Vec::new();
                residuals(&airship[w.flight], wind, fl, w, self.cfg, &mut r0);
                let m = r0.len();
                let mut out = Normal::zeros(if jacobian { n } else { 0 });
                if !jacobian {
                    out.cost = r0.iter().map(|x| x * x).sum();
                    out.residuals = m;
                    return out;
                }
                let mut jac = vec![0.0; m * n];
                let mut rj = Vec::new();
                for (j, pert) in perturbed.iter().enumerate() {
                    let Some((a, wj, h)) = pert else { continue };
                    residuals(&a[w.flight], *wj, fl, w, self.cfg, &mut rj);
                    for k in 0..m {
                        jac[k * n + j] = (rj[k] - r0[k]) / h;
                    }
                }
                // One cluster per CLUSTER_S of the window (a window's
                // error is correlated along it; a whole flight is many
                // clusters, so that the sandwich has enough of them).
                let t = &fl.log.t_s;
                let mut first = 0;
                while first < m {
                    let sample = |i: usize| w.start + (i / 6 + 1) * self.cfg.stride;
                    let t0 = t[sample(first)];
                    let mut last = first;
                    while last < m && t[sample(last)] < t0 + CLUSTER_S - 1e-9 {
                        last += 6;
                    }
                    out.add_cluster(&r0[first..last], &jac[first * n..last * n]);
                    first = last;
                }
                out
            })
            .collect();
        let mut total = Normal::zeros(if jacobian { n } else { 0 });
        for part in parts {
            total.merge(part);
        }
        Some(total)
    }
}

/// The argmin problem: the parameters as `p = clamp(p0 + scale z)`.
struct Scaled<'a, 'b> {
    problem: &'b Problem<'a>,
    p0: Vec<f64>,
    scale: Vec<f64>,
    cache: Mutex<Option<(Vec<u64>, Option<Normal>)>>,
}

/// The cost of a point that is not a valid airship.
const INVALID: f64 = 1e30;

impl Scaled<'_, '_> {
    fn point(&self, z: &[f64]) -> (Vec<f64>, Vec<bool>) {
        let mut free = Vec::with_capacity(z.len());
        let p = self
            .p0
            .iter()
            .zip(&self.scale)
            .zip(z)
            .zip(self.problem.fit)
            .map(|(((p0, s), z), f)| {
                let v = p0 + s * z;
                free.push(v >= f.lo && v <= f.hi);
                f.clamp(v)
            })
            .collect();
        (p, free)
    }

    fn with_jacobian(&self, z: &[f64]) -> Option<Normal> {
        let key: Vec<u64> = z.iter().map(|x| x.to_bits()).collect();
        let mut cache = self.cache.lock().expect("the cache is not poisoned");
        if let Some((k, v)) = cache.as_ref()
            && *k == key
        {
            return v.clone();
        }
        let (p, _) = self.point(z);
        let v = self.problem.evaluate(&p, true);
        *cache = Some((key, v.clone()));
        v
    }
}

impl CostFunction for Scaled<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, z: &Self::Param) -> Result<f64, Error> {
        let key: Vec<u64> = z.iter().map(|x| x.to_bits()).collect();
        if let Some((k, v)) = self.cache.lock().expect("not poisoned").as_ref()
            && *k == key
        {
            return Ok(v.as_ref().map_or(INVALID, |n| n.cost));
        }
        let (p, _) = self.point(z);
        Ok(self.problem.evaluate(&p, false).map_or(INVALID, |n| n.cost))
    }
}

impl Gradient for Scaled<'_, '_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    fn gradient(&self, z: &Self::Param) -> Result<Vec<f64>, Error> {
        let (_, free) = self.point(z);
        let n = z.len();
        Ok(match self.with_jacobian(z) {
            Some(nrm) => (0..n)
                .map(|i| {
                    if free[i] {
                        2.0 * self.scale[i] * nrm.g[i]
                    } else {
                        0.0
                    }
                })
                .collect(),
            None => vec![0.0; n],
        })
    }
}

impl Hessian for Scaled<'_, '_> {
    type Param = Vec<f64>;
    type Hessian = Vec<Vec<f64>>;

    fn hessian(&self, z: &Self::Param) -> Result<Vec<Vec<f64>>, Error> {
        let (_, free) = self.point(z);
        let n = z.len();
        let nrm = self.with_jacobian(z);
        Ok((0..n)
            .map(|i| {
                (0..n)
                    .map(|j| match &nrm {
                        Some(nrm) if free[i] && free[j] => {
                            2.0 * self.scale[i] * self.scale[j] * nrm.h[i * n + j]
                        }
                        _ => 0.0,
                    })
                    .collect()
            })
            .collect())
    }
}

/// One stage's outcome.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Stage {
    /// Its window length, s (`null` in JSON: whole segments).
    pub window_s: Option<f64>,
    /// The windows.
    pub windows: usize,
    /// The RMS sampled error at the start, m.
    pub rms_start_m: f64,
    /// The RMS at the end, m.
    pub rms_end_m: f64,
    /// Iterations (steps tried, rejected ones included).
    pub iterations: u64,
    /// Whether it started from the first stage's start rather than the
    /// previous stage's end, which replayed its windows worse (for the
    /// rerun after parameters are set aside: from the base rather than
    /// the estimates).
    pub restarted: bool,
}

impl Stage {
    /// A stage of `problem`'s windows of `window_s`, not yet moved from
    /// its start's RMS.
    fn new(problem: &Problem, window_s: f64, rms_start_m: f64) -> Self {
        Stage {
            window_s: window_s.is_finite().then_some(window_s),
            windows: problem.windows(),
            rms_start_m,
            rms_end_m: rms_start_m,
            iterations: 0,
            restarted: false,
        }
    }
}

/// Minimises the output error of `problem` from `p0` by `optimiser`;
/// returns the best point and the stage's account.
pub fn minimise(
    problem: &Problem,
    p0: &[f64],
    optimiser: Optimiser,
    max_iterations: u64,
    window_s: f64,
) -> (Vec<f64>, Stage) {
    match optimiser {
        Optimiser::LevenbergMarquardt => levenberg_marquardt(problem, p0, max_iterations, window_s),
        Optimiser::TrustRegion => trust_region(problem, p0, max_iterations, window_s),
    }
}

/// Minimises the output error of `problem` from `p0` by argmin's trust
/// region (Steihaug's step) in scaled coordinates, the bounds kept by
/// clamping; returns `p0` if it ends worse.
pub fn trust_region(
    problem: &Problem,
    p0: &[f64],
    max_iterations: u64,
    window_s: f64,
) -> (Vec<f64>, Stage) {
    let n = p0.len();
    let start = problem.evaluate(p0, true);
    let rms = |nrm: &Option<Normal>| nrm.as_ref().map_or(f64::INFINITY, Normal::rms);
    let mut stage = Stage::new(problem, window_s, rms(&start));
    let Some(nrm) = start else {
        return (p0.to_vec(), stage);
    };
    // z in units where a unit step changes the residual by about its norm.
    let scale: Vec<f64> = (0..n)
        .map(|i| {
            let h = nrm.h[i * n + i];
            if h > 0.0 {
                nrm.cost.sqrt() / h.sqrt()
            } else {
                0.0
            }
        })
        .collect();
    let scaled = Scaled {
        problem,
        p0: p0.to_vec(),
        scale,
        cache: Mutex::new(None),
    };
    *scaled.cache.lock().expect("fresh") = Some((vec![0.0f64.to_bits(); n], Some(nrm)));
    // Conjugate gradients end in n steps in exact arithmetic; a flat
    // direction (a clamped parameter) must not keep them going.
    let solver = TrustRegion::new(Steihaug::new().with_max_iters(2 * n as u64))
        .with_radius(0.1)
        .and_then(|t| t.with_max_radius(10.0))
        .expect("the radii are positive");
    let result = Executor::new(scaled, solver)
        .configure(|st| st.param(vec![0.0; n]).max_iters(max_iterations))
        .run();
    let Ok(mut result) = result else {
        return (p0.to_vec(), stage);
    };
    let z = result
        .state
        .take_best_param()
        .unwrap_or_else(|| vec![0.0; n]);
    stage.iterations = result.state.iter;
    let scaled = result.problem.problem.expect("the problem is returned");
    let (p, _) = scaled.point(&z);
    stage.rms_end_m = rms(&problem.evaluate(&p, false));
    if stage.rms_end_m > stage.rms_start_m {
        stage.rms_end_m = stage.rms_start_m;
        return (p0.to_vec(), stage);
    }
    (p, stage)
}

/// Minimises the output error of `problem` from `p0` by Levenberg-Marquardt
/// within the bounds: each step is the bounded least-squares problem
/// `min |J d + r|^2 + lambda |D d|^2, lo <= p + d <= hi` (`D^2` the
/// diagonal of `J^T J`, Marquardt's scaling) solved by clarabel, so that a
/// parameter at a bound still moves back in when its gradient says so
/// (where clamping a trust-region step freezes it). A step that does not
/// lower the cost raises `lambda`; one that does lowers it.
pub fn levenberg_marquardt(
    problem: &Problem,
    p0: &[f64],
    max_iterations: u64,
    window_s: f64,
) -> (Vec<f64>, Stage) {
    let n = p0.len();
    let Some(mut nrm) = problem.evaluate(p0, true) else {
        return (p0.to_vec(), Stage::new(problem, window_s, f64::INFINITY));
    };
    let mut stage = Stage::new(problem, window_s, nrm.rms());
    let mut p = p0.to_vec();
    let mut lambda = 1e-3;
    while stage.iterations < max_iterations && lambda < 1e10 {
        stage.iterations += 1;
        let mut damped = nrm.clone();
        for i in 0..n {
            damped.h[i * n + i] *= 1.0 + lambda;
        }
        // An unfinished QP is a step that failed: more damping
        // conditions the next one better.
        let Some(d) = crate::equation_error::bounded_step(&damped, &p, problem.fit) else {
            lambda *= 10.0;
            continue;
        };
        let q: Vec<f64> = problem
            .fit
            .iter()
            .enumerate()
            .map(|(i, f)| f.clamp(p[i] + d[i]))
            .collect();
        if q == p {
            break;
        }
        let cost = problem
            .evaluate(&q, false)
            .map_or(f64::INFINITY, |c| c.cost);
        if cost < nrm.cost {
            let Some(next) = problem.evaluate(&q, true) else {
                lambda *= 10.0;
                continue;
            };
            let gain = (nrm.cost - cost) / nrm.cost;
            p = q;
            nrm = next;
            // A small gain under heavy damping is the damping's, not
            // convergence: only a nearly Gauss-Newton step may end it.
            if gain < 1e-7 && lambda <= 1e-3 {
                break;
            }
            lambda = (lambda / 3.0).max(1e-9);
        } else {
            lambda *= 10.0;
        }
    }
    stage.rms_end_m = nrm.rms();
    (p, stage)
}
