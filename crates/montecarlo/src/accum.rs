//! The batch's statistics accumulated as its records stream past, in sample
//! order, so that a batch's memory does not grow with its sample count.
//!
//! - Counts (outcomes, convergence, divergences) are integers.
//! - A metric's values are kept exactly up to [`EXACT_UP_TO`] samples, where
//!   the statistics are those of all values ([`Stats::of`], as before); from
//!   there on they go into a DDSketch (`sketches-ddsketch`) of relative
//!   accuracy [`SKETCH_ALPHA`]: a quantile is within `SKETCH_ALPHA` of the
//!   value of the order statistic at rank `floor(q (n - 1))`, and the mean,
//!   standard deviation (Welford), minimum and maximum stay exact.
//! - The error envelope (one distribution per time bin and controller) the
//!   same way.
//! - The regression sensitivities from the rows themselves up to
//!   [`EXACT_UP_TO`] (faer's QR, as before), then from accumulated
//!   co-moments (Welford's update of the centred cross-products, which is
//!   the normal equations `X^T X`, `X^T y` of the z-scored data), solved by
//!   faer's Cholesky.
//!
//! Everything is fed in sample order, one pass, so the bytes do not depend
//! on `--jobs` or the shard layout: floating sums run in one order.

use serde::{Deserialize, Serialize};
use sketches_ddsketch::{Config, DDSketch};

use crate::sample::SampleRecord;
use crate::stats::{Regression, Stats, quantile_sorted, standardized_regression};

/// Samples up to which every statistic is computed from all the values
/// (exactly as a small batch always was); above it, from sketches.
pub const EXACT_UP_TO: u64 = 10_000;

/// Samples up to which the error envelope is exact (at most; never above
/// [`EXACT_UP_TO`]'s setting): its state is checkpointed with the journal,
/// and 1,000 exact envelopes of three laws are 2.4 MB.
pub const ENVELOPE_EXACT_UP_TO: u64 = 1_000;

/// Relative accuracy of a sketched quantile (1 %).
pub const SKETCH_ALPHA: f64 = 0.01;

/// Bins a sketch may grow to (each 8 bytes): at 1 % accuracy, 4096 bins
/// span 35 decades, so no data here collapses.
const SKETCH_BINS: u32 = 4096;

/// Points a sketched histogram is drawn from (each the quantile at the
/// middle of one of as many equal rank intervals).
const HISTOGRAM_RANKS: usize = 2000;

/// Points each sketch bin's weight is spread over in a histogram.
const SPREAD: usize = 16;

fn sketch() -> DDSketch {
    DDSketch::new(Config::new(SKETCH_ALPHA, SKETCH_BINS, 1e-12))
}

/// The quantile `q` of a sketch (it holds at least one value), within the
/// values' range: a bin's representative can lie just outside it (a
/// quantile of values that all sit near one bin's edge), and the true
/// quantile never does, so clamping only brings the answer closer.
fn sketch_q(s: &DDSketch, q: f64) -> f64 {
    let v = s.quantile(q).ok().flatten().unwrap_or(f64::NAN);
    match (s.min(), s.max()) {
        (Some(lo), Some(hi)) if lo <= hi => v.clamp(lo, hi),
        _ => v,
    }
}

/// One metric's finite values over the batch.
#[derive(Clone)]
pub struct Column {
    exact: Vec<f64>,
    sketch: Option<DDSketch>,
    limit: u64,
    n: u64,
    mean: f64,
    m2: f64,
    min: f64,
    max: f64,
}

impl Column {
    /// An empty column, exact up to `limit` values.
    pub fn new(limit: u64) -> Self {
        Column {
            exact: Vec::new(),
            sketch: None,
            limit,
            n: 0,
            mean: 0.0,
            m2: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        }
    }

    /// Adds `v` (a non-finite value is skipped, as [`Stats::of`] skips it).
    pub fn push(&mut self, v: f64) {
        if !v.is_finite() {
            return;
        }
        self.n += 1;
        let d = v - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (v - self.mean);
        self.min = self.min.min(v);
        self.max = self.max.max(v);
        match &mut self.sketch {
            Some(s) => s.add(v),
            None => {
                self.exact.push(v);
                if self.exact.len() as u64 > self.limit {
                    let mut s = sketch();
                    self.exact.iter().for_each(|x| s.add(*x));
                    self.exact = Vec::new();
                    self.sketch = Some(s);
                }
            }
        }
    }

    /// Values seen.
    pub fn len(&self) -> u64 {
        self.n
    }

    /// Whether no value was seen.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Whether the quantiles come from the sketch.
    pub fn sketched(&self) -> bool {
        self.sketch.is_some()
    }

    /// `{n, mean, std, min, p5, p50, p95, max}`; `None` without values.
    pub fn stats(&self) -> Option<Stats> {
        let Some(s) = &self.sketch else {
            return Stats::of(&self.exact);
        };
        Some(Stats {
            n: self.n as usize,
            mean: self.mean,
            std: (self.n > 1).then(|| (self.m2 / (self.n - 1) as f64).sqrt()),
            min: self.min,
            p5: sketch_q(s, 0.05),
            p50: sketch_q(s, 0.5),
            p95: sketch_q(s, 0.95),
            max: self.max,
        })
    }

    /// The quantile `q` (exact: interpolated as [`quantile_sorted`]).
    pub fn quantile(&self, q: f64) -> Option<f64> {
        if self.n == 0 {
            return None;
        }
        match &self.sketch {
            Some(s) => Some(sketch_q(s, q)),
            None => {
                let mut v = self.exact.clone();
                v.sort_by(f64::total_cmp);
                quantile_sorted(&v, q)
            }
        }
    }

    /// What a histogram of the column is drawn from: the values (weights
    /// empty: each counts once), or, from the sketch, its quantiles at
    /// [`HISTOGRAM_RANKS`] equal rank steps, each value's weight spread
    /// evenly over the sketch bin it stands for (a histogram finer than
    /// the sketch's 2 % bins would otherwise be a comb).
    pub fn histogram_points(&self) -> (Vec<f64>, Vec<f64>) {
        let Some(s) = &self.sketch else {
            return (self.exact.clone(), Vec::new());
        };
        // Each distinct representative with the weight of its ranks.
        let w = self.n as f64 / HISTOGRAM_RANKS as f64;
        let mut reps: Vec<(f64, f64)> = Vec::new();
        for i in 0..HISTOGRAM_RANKS {
            let q = (i as f64 + 0.5) / HISTOGRAM_RANKS as f64;
            let v = s.quantile(q).ok().flatten().unwrap_or(f64::NAN);
            match reps.last_mut() {
                Some((last, weight)) if last.to_bits() == v.to_bits() => *weight += w,
                _ => reps.push((v, w)),
            }
        }
        // A positive representative `v` stands for the bin
        // `[v (1 + g) / (2 g), v (1 + g) / 2)` (`g` the sketch's gamma),
        // cut to the values' range.
        let g = (1.0 + SKETCH_ALPHA) / (1.0 - SKETCH_ALPHA);
        let (mut values, mut weights) = (Vec::new(), Vec::new());
        for (v, weight) in reps {
            let (lo, hi) = if v > 0.0 {
                (v * (1.0 + g) / (2.0 * g), v * (1.0 + g) / 2.0)
            } else {
                (v, v)
            };
            let (lo, hi) = (lo.clamp(self.min, self.max), hi.clamp(self.min, self.max));
            for k in 0..SPREAD {
                values.push(lo + (hi - lo) * (k as f64 + 0.5) / SPREAD as f64);
                weights.push(weight / SPREAD as f64);
            }
        }
        (values, weights)
    }
}

/// One controller's error envelope: `||e_pos||` per time bin. Its state is
/// what a batch checkpoints beside its journal (serde).
#[derive(Clone, Serialize, Deserialize)]
pub struct Envelope {
    /// Per bin, exact (`f32`, as recorded) until the limit.
    exact: Vec<Vec<f32>>,
    sketches: Option<Vec<DDSketch>>,
    limit: u64,
    samples: u64,
    floor: f64,
}

impl Envelope {
    /// `bins` time bins, exact up to `limit` samples (at most
    /// [`ENVELOPE_EXACT_UP_TO`]); values below `floor_m` count as `floor_m`
    /// (the figure's log scale).
    pub fn new(bins: usize, limit: u64, floor_m: f64) -> Self {
        Envelope {
            exact: vec![Vec::new(); bins],
            sketches: None,
            limit: limit.min(ENVELOPE_EXACT_UP_TO),
            samples: 0,
            floor: floor_m,
        }
    }

    fn sketch_all(&mut self) {
        if self.sketches.is_some() {
            return;
        }
        let floor = self.floor;
        let s: Vec<DDSketch> = self
            .exact
            .iter()
            .map(|b| {
                let mut s = sketch();
                b.iter().for_each(|e| s.add(f64::from(*e).max(floor)));
                s
            })
            .collect();
        self.exact = vec![Vec::new(); s.len()];
        self.sketches = Some(s);
    }

    /// Whether `other` has the same bins, exact limit and floor (a state
    /// of the same batch).
    pub fn same_shape(&self, other: &Envelope) -> bool {
        self.exact.len() == other.exact.len()
            && self.limit == other.limit
            && self.floor.to_bits() == other.floor.to_bits()
    }

    /// Adds `other`'s runs (another shard's): the result is what adding its
    /// runs one by one gives, whatever the order (exact values are sorted
    /// before any quantile; sketch bins are counts). Refuses an envelope
    /// of another shape.
    pub fn merge(&mut self, mut other: Envelope) -> Result<(), String> {
        if !self.same_shape(&other) {
            return Err(format!(
                "an envelope of {} bins, exact up to {} samples, where {} bins up to {} were expected",
                other.exact.len(),
                other.limit,
                self.exact.len(),
                self.limit
            ));
        }
        self.samples += other.samples;
        if self.samples > self.limit {
            self.sketch_all();
            other.sketch_all();
        }
        match (&mut self.sketches, other.sketches) {
            (Some(a), Some(b)) => {
                for (x, y) in a.iter_mut().zip(&b) {
                    x.merge(y)
                        .map_err(|e| format!("sketches of another configuration: {e}"))?;
                }
            }
            _ => {
                for (x, y) in self.exact.iter_mut().zip(other.exact) {
                    x.extend(y);
                }
            }
        }
        Ok(())
    }

    /// Adds one run's envelope (shorter when it diverged: it drops out of
    /// the later bins).
    pub fn push(&mut self, envelope: &[f32]) {
        self.samples += 1;
        match &mut self.sketches {
            Some(s) => {
                for (b, e) in s.iter_mut().zip(envelope) {
                    b.add(f64::from(*e).max(self.floor));
                }
            }
            None => {
                for (b, e) in self.exact.iter_mut().zip(envelope) {
                    b.push(*e);
                }
                if self.samples > self.limit {
                    self.sketch_all();
                }
            }
        }
    }

    /// Whether the quantiles come from sketches.
    pub fn sketched(&self) -> bool {
        self.sketches.is_some()
    }

    /// `log10` of the quantiles `qs` of `||e_pos||` (floored) in each bin
    /// (`NaN` where no run reached the bin).
    pub fn log10_quantiles(&self, qs: &[f64]) -> Vec<Vec<f64>> {
        let bins = self.exact.len();
        (0..bins)
            .map(|j| match &self.sketches {
                Some(s) if s[j].count() > 0 => qs
                    .iter()
                    .map(|&q| sketch_q(&s[j], q).max(self.floor).log10())
                    .collect(),
                Some(_) => vec![f64::NAN; qs.len()],
                None => {
                    let mut column: Vec<f64> = self.exact[j]
                        .iter()
                        .map(|&e| f64::from(e).max(self.floor).log10())
                        .filter(|v| v.is_finite())
                        .collect();
                    column.sort_by(f64::total_cmp);
                    qs.iter()
                        .map(|&q| quantile_sorted(&column, q).unwrap_or(f64::NAN))
                        .collect()
                }
            })
            .collect()
    }
}

/// The rows of one regression (a metric on the factors), accumulated.
#[derive(Clone, Debug)]
pub struct RegressionAcc {
    p: usize,
    rows: Vec<f64>,
    limit: u64,
    n: u64,
    /// Running means of the regressors, then the response.
    mean: Vec<f64>,
    /// Centred co-moments `sum (z_i - mean_i)(z_j - mean_j)`, row-major
    /// `(p + 1) x (p + 1)`.
    co: Vec<f64>,
    /// Largest `|z_i|` seen (the scale of the constant-column test).
    scale: Vec<f64>,
    finite: bool,
}

impl RegressionAcc {
    /// `p` regressors, rows kept up to `limit`.
    pub fn new(p: usize, limit: u64) -> Self {
        RegressionAcc {
            p,
            rows: Vec::new(),
            limit,
            n: 0,
            mean: vec![0.0; p + 1],
            co: vec![0.0; (p + 1) * (p + 1)],
            scale: vec![0.0; p + 1],
            finite: true,
        }
    }

    /// Adds a row: the regressors `x` (`p` of them) and the response `y`.
    pub fn push(&mut self, x: impl Iterator<Item = f64>, y: f64) {
        let m = self.p + 1;
        let mut z: Vec<f64> = x.take(self.p).collect();
        z.push(y);
        if z.iter().any(|v| !v.is_finite()) {
            self.finite = false;
        }
        self.n += 1;
        if self.n <= self.limit {
            self.rows.extend_from_slice(&z);
        } else if !self.rows.is_empty() {
            self.rows = Vec::new();
        }
        let nf = self.n as f64;
        let delta: Vec<f64> = z.iter().zip(&self.mean).map(|(v, m)| v - m).collect();
        for i in 0..m {
            self.mean[i] += delta[i] / nf;
            self.scale[i] = self.scale[i].max(z[i].abs());
        }
        for i in 0..m {
            let after = z[i] - self.mean[i];
            for j in 0..m {
                self.co[i * m + j] += delta[j] * after;
            }
        }
    }

    /// Rows seen.
    pub fn len(&self) -> u64 {
        self.n
    }

    /// Whether no row was seen.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The standardised regression: from the rows while they are all kept
    /// ([`standardized_regression`], faer's QR), else from the co-moments.
    pub fn fit(&self) -> Option<Regression> {
        let (p, m) = (self.p, self.p + 1);
        let n = usize::try_from(self.n).ok()?;
        if self.n <= self.limit {
            let cols: Vec<Vec<f64>> = (0..p)
                .map(|j| (0..n).map(|i| self.rows[i * m + j]).collect())
                .collect();
            let y: Vec<f64> = (0..n).map(|i| self.rows[i * m + p]).collect();
            let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            return standardized_regression(&refs, &y);
        }
        self.fit_from_moments()
    }

    /// The standardised regression from the co-moments alone: the
    /// correlation system `R_xx b = r_xy` (regressors without variance left
    /// out), `R² = b · r_xy`.
    pub fn fit_from_moments(&self) -> Option<Regression> {
        let (p, m) = (self.p, self.p + 1);
        let n = usize::try_from(self.n).ok()?;
        if !self.finite || n < 2 {
            return None;
        }
        let var = |i: usize| self.co[i * m + i] / (n - 1) as f64;
        // The same constant-column test as the exact fit.
        let varies = |i: usize| {
            let s = var(i).max(0.0).sqrt();
            s.is_finite() && s > 1e-12 * self.scale[i].max(f64::MIN_POSITIVE)
        };
        if !varies(p) {
            return None;
        }
        let used: Vec<usize> = (0..p).filter(|&j| varies(j)).collect();
        let k = used.len();
        if n < k + 2 {
            return None;
        }
        let mut coefficients = vec![None; p];
        if k == 0 {
            return Some(Regression {
                coefficients,
                r2: 0.0,
                n,
            });
        }
        let corr = |i: usize, j: usize| {
            self.co[i * m + j] / (self.co[i * m + i] * self.co[j * m + j]).sqrt()
        };
        let a = faer::Mat::<f64>::from_fn(k, k, |r, c| corr(used[r], used[c]));
        let rhs = faer::Mat::<f64>::from_fn(k, 1, |r, _| corr(used[r], p));
        let llt = a.llt(faer::Side::Lower).ok()?;
        // Rank check on the Cholesky factor's diagonal. `L = R / sqrt(n -
        // 1)` for the QR of the z-scored design, but forming the Gram
        // matrix squares the conditioning: a dependent design leaves
        // `L_jj ~ sqrt(eps)`, not `eps`. So the test is on `L_jj²`, at the
        // QR's 1e-10 (designs conditioned worse than 1e5 are undetermined).
        let l = llt.L();
        let lmax = (0..k).map(|j| l[(j, j)].abs()).fold(0.0_f64, f64::max);
        if !(lmax.is_finite() && lmax > 0.0)
            || (0..k).any(|j| l[(j, j)].powi(2) <= 1e-10 * lmax * lmax)
        {
            return None;
        }
        use faer::linalg::solvers::Solve;
        let b = llt.solve(&rhs);
        let r2: f64 = (0..k).map(|r| b[(r, 0)] * rhs[(r, 0)]).sum();
        if (0..k).any(|r| !b[(r, 0)].is_finite()) {
            return None;
        }
        for (r, &j) in used.iter().enumerate() {
            coefficients[j] = Some(b[(r, 0)]);
        }
        Some(Regression {
            coefficients,
            r2,
            n,
        })
    }
}

/// A metric of record `rec`'s run `c` as the summary counts it
/// (`convergence_time_s`: converged runs; the others: completed runs).
pub(crate) fn metric_of(rec: &SampleRecord, c: usize, name: &str) -> Option<f64> {
    let r = &rec.runs[c];
    let v = match name {
        "convergence_time_s" => r.metrics.convergence_time_s?,
        "iae" if r.completed() => r.metrics.iae,
        "peak_force_n" if r.completed() => r.peak_force_n(),
        _ => return None,
    };
    v.is_finite().then_some(v)
}
