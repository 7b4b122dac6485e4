//! How sure a least-squares fit is, and what it cannot determine.
//!
//! Both fits (equation error, output error) end with the Gauss-Newton
//! normal matrix `H = J^T J` of their weighted residuals and, per cluster
//! of residuals (a second of an equation-error log, a window of an
//! output-error replay), the cluster's gradient `g_b = J_b^T r_b`. The
//! residuals are correlated within a cluster (a smoothed derivative, a
//! replay's growing error) and not independent as ordinary least squares
//! assumes, so the covariance is the cluster-robust sandwich
//! `H^-1 (B / (B - 1) sum_b g_b g_b^T) H^-1` (Liang and Zeger 1986): it
//! reduces to `sigma² H^-1` for independent errors and stays honest when
//! they are not.
//!
//! A parameter is **undetermined** by the logs when its column is zero (the
//! logs do not excite it), when it lies in the null space of `H` (only a
//! combination with others is determined), or, for a magnitude (a mass,
//! an inertia), when its 95 % interval reaches zero (the data do not bound
//! its size; the output error only). The fits then keep it at its base
//! value and fit the rest again ([`weakest`]). A signed parameter whose
//! interval holds zero is determined, poorly: it keeps its estimate and
//! the report says so. (Its uncertainty still widens the intervals of the
//! magnitudes it is correlated with, so a magnitude can be set aside
//! beside a signed parameter worse determined than it.)

use faer::{Mat, Side};

/// The normal equations of a weighted least-squares problem at a point.
#[derive(Clone, Debug, PartialEq)]
pub struct Normal {
    /// `J^T J`, `n x n`, row-major.
    pub h: Vec<f64>,
    /// `J^T r`.
    pub g: Vec<f64>,
    /// `r^T r`.
    pub cost: f64,
    /// Per cluster, `J_b^T r_b`.
    pub clusters: Vec<Vec<f64>>,
    /// The number of residuals.
    pub residuals: usize,
}

impl Normal {
    /// Zeros for `n` parameters.
    pub fn zeros(n: usize) -> Self {
        Normal {
            h: vec![0.0; n * n],
            g: vec![0.0; n],
            cost: 0.0,
            clusters: Vec::new(),
            residuals: 0,
        }
    }

    /// The root mean square of the residuals.
    pub fn rms(&self) -> f64 {
        (self.cost / self.residuals.max(1) as f64).sqrt()
    }

    /// The number of parameters.
    pub fn len(&self) -> usize {
        self.g.len()
    }

    /// Whether it has no parameter.
    pub fn is_empty(&self) -> bool {
        self.g.is_empty()
    }

    /// Adds one cluster's residuals `r` (length `m`) and Jacobian `jac`
    /// (`m x n`, row-major).
    pub fn add_cluster(&mut self, r: &[f64], jac: &[f64]) {
        let n = self.len();
        debug_assert_eq!(jac.len(), r.len() * n);
        let mut gb = vec![0.0; n];
        for (k, rk) in r.iter().enumerate() {
            let row = &jac[k * n..(k + 1) * n];
            for i in 0..n {
                gb[i] += row[i] * rk;
                for j in 0..n {
                    self.h[i * n + j] += row[i] * row[j];
                }
            }
            self.cost += rk * rk;
        }
        for (g, b) in self.g.iter_mut().zip(&gb) {
            *g += b;
        }
        self.clusters.push(gb);
        self.residuals += r.len();
    }

    /// Adds another problem's sums (the same parameters).
    pub fn merge(&mut self, other: Normal) {
        for (a, b) in self.h.iter_mut().zip(&other.h) {
            *a += b;
        }
        for (a, b) in self.g.iter_mut().zip(&other.g) {
            *a += b;
        }
        self.cost += other.cost;
        self.clusters.extend(other.clusters);
        self.residuals += other.residuals;
    }
}

/// The spread of the estimates.
#[derive(Clone, Debug, PartialEq)]
pub struct Spread {
    /// Standard deviation of each parameter (`inf` where undetermined).
    pub std: Vec<f64>,
    /// Correlation matrix (`NaN` rows where undetermined).
    pub correlation: Vec<Vec<f64>>,
    /// Covariance matrix.
    pub covariance: Vec<Vec<f64>>,
    /// Condition number of the column-normalised Jacobian
    /// (`sqrt(lambda_max / lambda_min)` of the normalised `H`).
    pub condition: f64,
    /// Parameters not excited at all (zero columns).
    pub unexcited: Vec<usize>,
    /// Parameters in the numerical null space of `H`, each with the
    /// weight of its column in the null vector.
    pub confounded: Vec<(usize, f64)>,
}

/// Eigenvalues below this fraction of the largest are the null space.
const NULL_TOL: f64 = 1e-12;

/// The sandwich covariance of the estimates (see the module docs).
pub fn spread(normal: &Normal) -> Spread {
    let n = normal.len();
    if n == 0 {
        return Spread {
            std: Vec::new(),
            correlation: Vec::new(),
            covariance: Vec::new(),
            condition: f64::NAN,
            unexcited: Vec::new(),
            confounded: Vec::new(),
        };
    }
    let diag: Vec<f64> = (0..n).map(|i| normal.h[i * n + i]).collect();
    let unexcited: Vec<usize> = (0..n)
        .filter(|&i| diag[i].is_nan() || diag[i] <= 0.0)
        .collect();
    let scale: Vec<f64> = diag
        .iter()
        .map(|&d| if d > 0.0 { 1.0 / d.sqrt() } else { 0.0 })
        .collect();
    let hn = Mat::<f64>::from_fn(n, n, |i, j| normal.h[i * n + j] * scale[i] * scale[j]);
    let eig = hn
        .self_adjoint_eigen(Side::Lower)
        .expect("the eigenvalues of a symmetric matrix converge");
    let (lam, u) = (eig.S().column_vector(), eig.U());
    let lam_max = (0..n).map(|k| lam[k]).fold(0.0, f64::max);
    let kept: Vec<usize> = (0..n)
        .filter(|&k| lam[k] > NULL_TOL * lam_max && lam_max > 0.0)
        .collect();
    let lam_min = kept.iter().map(|&k| lam[k]).fold(f64::INFINITY, f64::min);
    let mut confounded: Vec<(usize, f64)> = Vec::new();
    for k in (0..n).filter(|k| !kept.contains(k)) {
        for i in 0..n {
            let w = u[(i, k)].abs();
            if w > 0.1 && !unexcited.contains(&i) {
                match confounded.iter_mut().find(|c| c.0 == i) {
                    Some(c) => c.1 = c.1.max(w),
                    None => confounded.push((i, w)),
                }
            }
        }
    }
    // H^+ = D^-1/2 (sum over kept of v v^T / lambda) D^-1/2.
    let pinv = Mat::<f64>::from_fn(n, n, |i, j| {
        kept.iter()
            .map(|&k| u[(i, k)] * u[(j, k)] / lam[k])
            .sum::<f64>()
            * scale[i]
            * scale[j]
    });
    let b = normal.clusters.len() as f64;
    let small = if b > 1.0 { b / (b - 1.0) } else { 1.0 };
    let meat = Mat::<f64>::from_fn(n, n, |i, j| {
        small * normal.clusters.iter().map(|g| g[i] * g[j]).sum::<f64>()
    });
    let cov = &pinv * &meat * &pinv;
    let null = |i: usize| unexcited.contains(&i) || confounded.iter().any(|c| c.0 == i);
    let std: Vec<f64> = (0..n)
        .map(|i| {
            if null(i) {
                f64::INFINITY
            } else {
                cov[(i, i)].max(0.0).sqrt()
            }
        })
        .collect();
    let correlation = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if null(i) || null(j) {
                        f64::NAN
                    } else if i == j {
                        1.0
                    } else {
                        cov[(i, j)] / (std[i] * std[j])
                    }
                })
                .collect()
        })
        .collect();
    Spread {
        std,
        correlation,
        covariance: (0..n)
            .map(|i| (0..n).map(|j| cov[(i, j)]).collect())
            .collect(),
        condition: if kept.len() == n {
            (lam_max / lam_min).sqrt()
        } else {
            f64::INFINITY
        },
        unexcited,
        confounded,
    }
}

/// Why a parameter is undetermined.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Undetermined {
    /// The logs do not excite it: its column is zero, or (output error)
    /// taking it from its magnitude to zero would move the replays by less
    /// than a twentieth of their error.
    NotExcited,
    /// Only its combination with the named parameters is determined.
    Confounded {
        /// The others in the same null direction.
        with: Vec<String>,
    },
    /// A magnitude (a mass, an inertia, a damping) whose 95 % interval
    /// reaches zero: the data do not bound its size.
    TooUncertain {
        /// The interval's half-width over the estimate's magnitude.
        half_width_over_magnitude: f64,
    },
}

/// The relative effect below which a parameter is not excited: see
/// [`effects`].
pub const EXCITED: f64 = 0.05;

/// Per parameter, how far the residuals would move if it went from its
/// magnitude `max(|value|, |base|)` to zero, linearised, as a fraction of
/// their norm: `sqrt(H_jj) magnitude / sqrt(r^T r)`.
pub fn effects(nrm: &Normal, values: &[f64], base: &[f64]) -> Vec<f64> {
    let n = nrm.len();
    let norm = nrm.cost.sqrt();
    (0..n)
        .map(|j| nrm.h[j * n + j].max(0.0).sqrt() * values[j].abs().max(base[j].abs()) / norm)
        .collect()
}

/// Half-width of a two-sided 95 % normal interval, in standard deviations.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The one parameter to drop first, if any: an unexcited one, then the
/// most confounded, then, among the `magnitude`s not held at a bound (one
/// held there is determined by it: the data push it there), the one whose
/// 95 % interval is widest against its value when that interval reaches
/// zero (the data do not bound its size). A signed parameter whose
/// interval holds zero is not dropped: the data determine it, but not its
/// sign, and its estimate is still the best one (the report flags it
/// `poorly_determined`). `names` names the others in a confounded reason.
pub fn weakest(
    s: &Spread,
    values: &[f64],
    magnitude: &[bool],
    at_bound: &[bool],
    names: &[String],
) -> Option<(usize, Undetermined)> {
    if let Some(&i) = s.unexcited.first() {
        return Some((i, Undetermined::NotExcited));
    }
    if let Some(&(i, _)) = s
        .confounded
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
    {
        let with = s
            .confounded
            .iter()
            .filter(|c| c.0 != i)
            .map(|c| names[c.0].clone())
            .collect();
        return Some((i, Undetermined::Confounded { with }));
    }
    let mut worst: Option<(usize, f64)> = None;
    for i in (0..values.len()).filter(|&i| magnitude[i] && !at_bound[i]) {
        let ratio = Z95 * s.std[i] / values[i].abs();
        let ratio = if ratio.is_nan() { f64::INFINITY } else { ratio };
        if ratio > 1.0 && worst.is_none_or(|w| ratio > w.1) {
            worst = Some((i, ratio));
        }
    }
    worst.map(|(i, r)| {
        (
            i,
            Undetermined::TooUncertain {
                half_width_over_magnitude: r,
            },
        )
    })
}
