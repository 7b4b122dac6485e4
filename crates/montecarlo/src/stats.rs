//! Descriptive statistics and standardised regression coefficients.
//!
//! Everything here is a deterministic function of its input order: sums run
//! in the order given (the engine passes samples sorted by `k`), and the
//! least-squares solve runs sequentially ([`faer::Par::Seq`]).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::qr::no_pivoting::{factor, solve};
use faer::{Conj, Mat, Par};
use serde::Serialize;

/// The quantile of sorted data at probability `p` in `[0, 1]`: linear
/// interpolation between order statistics (Hyndman-Fan type 7, the default
/// of numpy, R and MATLAB's `quantile` for large n):
/// `h = (n - 1) p`, `q = x[floor h] + (h - floor h) (x[floor h + 1] - x[floor h])`.
/// `None` for empty data.
pub fn quantile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 || !(0.0..=1.0).contains(&p) {
        return None;
    }
    let h = (n - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// `{n, mean, std, min, p5, p50, p95, max}` of a set of values, as in
/// `summary.json`. `std` is the sample standard deviation (divisor `n - 1`;
/// `None` for one value); quantiles as [`quantile_sorted`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (divisor `n - 1`), `None` when `n = 1`.
    pub std: Option<f64>,
    /// Smallest value.
    pub min: f64,
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

impl Stats {
    /// The statistics of the finite values of `values` (others are
    /// skipped); `None` if there are none.
    pub fn of(values: &[f64]) -> Option<Stats> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let std = (n > 1)
            .then(|| (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
        v.sort_by(f64::total_cmp);
        let q = |p| quantile_sorted(&v, p).unwrap_or(f64::NAN);
        Some(Stats {
            n,
            mean,
            std,
            min: v[0],
            p5: q(0.05),
            p50: q(0.5),
            p95: q(0.95),
            max: v[n - 1],
        })
    }
}

/// Mean and sample standard deviation (divisor `n - 1`).
fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// A least-squares fit of a z-scored response on z-scored regressors.
#[derive(Clone, Debug, PartialEq)]
pub struct Regression {
    /// One standardised regression coefficient per regressor, in order;
    /// `None` for a regressor without variance (left out of the fit).
    pub coefficients: Vec<Option<f64>>,
    /// Coefficient of determination `1 - SSR / SST` of the fit.
    pub r2: f64,
    /// Number of observations.
    pub n: usize,
}

/// Standardised regression coefficients (SRC) of `y` on the regressors
/// `columns` (each as long as `y`).
///
/// Each regressor and the response are z-scored (mean 0, sample standard
/// deviation 1) and `z_y = sum_j b_j z_j + r` is fitted by least squares,
/// with a Householder QR of the `n x p` design matrix and a triangular solve
/// (faer, sequential). `b_j` is the change of `y`, in standard deviations,
/// per standard deviation of regressor `j`; for independent regressors
/// `b_j²` approximates the share of the variance of `y` that `j` explains,
/// and `sum b_j² ≈ R²`.
///
/// `None` when the fit is not determined: fewer than `p + 2` observations,
/// a response without variance, a non-finite value, or a rank-deficient
/// design. A regressor without variance is left out and gets `None`.
pub fn standardized_regression(columns: &[&[f64]], y: &[f64]) -> Option<Regression> {
    let n = y.len();
    if columns.iter().any(|c| c.len() != n)
        || y.iter()
            .chain(columns.iter().flat_map(|c| c.iter()))
            .any(|v| !v.is_finite())
    {
        return None;
    }
    let zscore = |x: &[f64]| -> Option<Vec<f64>> {
        if n < 2 {
            return None;
        }
        let (m, s) = mean_std(x);
        // Relative to the scale of the data, so a constant column made of
        // rounding noise counts as constant.
        let scale = x.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        (s.is_finite() && s > 1e-12 * scale.max(f64::MIN_POSITIVE))
            .then(|| x.iter().map(|v| (v - m) / s).collect())
    };
    let zy = zscore(y)?;
    let z: Vec<Option<Vec<f64>>> = columns.iter().map(|c| zscore(c)).collect();
    let used: Vec<usize> = (0..z.len()).filter(|&j| z[j].is_some()).collect();
    let p = used.len();
    if n < p + 2 {
        return None;
    }
    let mut coefficients = vec![None; columns.len()];
    if p == 0 {
        return Some(Regression {
            coefficients,
            r2: 0.0,
            n,
        });
    }
    let a = Mat::<f64>::from_fn(n, p, |i, j| z[used[j]].as_ref().map_or(0.0, |c| c[i]));
    let mut qr = a.clone();
    let par = Par::Seq;
    let block = factor::recommended_block_size::<f64>(n, p);
    let mut q_coeff = Mat::<f64>::zeros(block, p);
    let scratch = factor::qr_in_place_scratch::<f64>(n, p, block, par, Default::default()).or(
        solve::solve_lstsq_in_place_scratch::<f64>(n, p, block, 1, par),
    );
    let mut mem = MemBuffer::new(scratch);
    factor::qr_in_place(
        qr.as_mut(),
        q_coeff.as_mut(),
        par,
        MemStack::new(&mut mem),
        Default::default(),
    );
    // Rank check on the diagonal of R.
    let rmax = (0..p).map(|j| qr[(j, j)].abs()).fold(0.0_f64, f64::max);
    if !(rmax.is_finite() && rmax > 0.0) || (0..p).any(|j| qr[(j, j)].abs() <= 1e-10 * rmax) {
        return None;
    }
    // As faer's `Qr` stores them: the Householder basis (unit lower
    // trapezoidal) and R (upper triangular), each with the other part zeroed.
    let basis = Mat::<f64>::from_fn(n, p, |i, j| match i.cmp(&j) {
        std::cmp::Ordering::Less => 0.0,
        std::cmp::Ordering::Equal => 1.0,
        std::cmp::Ordering::Greater => qr[(i, j)],
    });
    let r = Mat::<f64>::from_fn(p, p, |i, j| if i <= j { qr[(i, j)] } else { 0.0 });
    let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| zy[i]);
    solve::solve_lstsq_in_place_with_conj(
        basis.as_ref(),
        q_coeff.as_ref(),
        r.as_ref(),
        Conj::No,
        rhs.as_mut(),
        par,
        MemStack::new(&mut mem),
    );
    let b: Vec<f64> = (0..p).map(|j| rhs[(j, 0)]).collect();
    if b.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let ssr: f64 = (0..n)
        .map(|i| {
            let fit: f64 = (0..p).map(|j| a[(i, j)] * b[j]).sum();
            (zy[i] - fit).powi(2)
        })
        .sum();
    let sst: f64 = zy.iter().map(|v| v * v).sum();
    for (j, &col) in used.iter().enumerate() {
        coefficients[col] = Some(b[j]);
    }
    Some(Regression {
        coefficients,
        r2: 1.0 - ssr / sst,
        n,
    })
}

/// The Clopper-Pearson interval of a proportion at `confidence` (0.95 for
/// 95 %): `k` successes of `n` trials give `[B(a/2; k, n-k+1),
/// B(1-a/2; k+1, n-k)]` with `B(q; x, y)` the `q` quantile of the Beta
/// distribution and `a = 1 - confidence`; 0 and 1 at the ends. Exact
/// (never below its confidence), so a lower bound `>= 1 - eps` is a claim
/// that holds. `n = 0` gives `(0, 1)`.
///
/// # Panics
/// If `k > n`, or `confidence` is not in `(0, 1)`: both are the caller's
/// arithmetic, never user input.
pub fn clopper_pearson(k: u64, n: u64, confidence: f64) -> (f64, f64) {
    use statrs::distribution::{Beta, ContinuousCDF};
    assert!(k <= n, "k = {k} successes of n = {n}");
    assert!(
        confidence > 0.0 && confidence < 1.0,
        "confidence {confidence}"
    );
    if n == 0 {
        return (0.0, 1.0);
    }
    let a = 1.0 - confidence;
    let (kf, nf) = (k as f64, n as f64);
    let quantile = |q: f64, x: f64, y: f64| {
        Beta::new(x, y)
            .expect("shapes > 0 for 0 < k < n")
            .inverse_cdf(q)
    };
    let lo = if k == 0 {
        0.0
    } else {
        quantile(a / 2.0, kf, nf - kf + 1.0)
    };
    let hi = if k == n {
        1.0
    } else {
        quantile(1.0 - a / 2.0, kf + 1.0, nf - kf)
    };
    (lo, hi)
}
