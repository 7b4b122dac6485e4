//! Parameter dispersions (SPEC 5): `p_true = p_nom (1 + d)` with `d` drawn
//! independently per listed parameter, or jointly with correlations (a
//! fit's covariance: [`Distribution::Gaussian`]).

use airship_model::{AirshipParams, ParamId, Perturbation};
use rand_distr::{Distribution as _, StandardNormal};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::DisturbanceError;
use crate::error::check;
use crate::seed::{sample_rng, unit_f64};

/// The law of the relative error `d` of one parameter.
///
/// In RON: `Uniform(half_width: 0.15)`, `TruncatedNormal(sigma: 0.05, bound: 0.15)`
/// or `Gaussian(sigma: [0.02, 0.05], correlation: [[1, -0.3], [-0.3, 1]], bound: 0.5)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub enum Distribution {
    /// `d` uniform on `[-half_width, half_width)`; `half_width` in `[0, 1)`.
    /// Drawn as `half_width (2 u - 1)` with `u` the top 53 bits of one `u64`.
    Uniform {
        /// Half-width of the interval (0.15 is the paper's ±15 %).
        half_width: f64,
    },
    /// `d` normal with mean 0 and standard deviation `sigma` (> 0),
    /// truncated to `[-bound, bound]` (`bound` in (0, 1)) by rejection.
    ///
    /// When `bound >= sigma` the proposal is `N(0, sigma²)` (acceptance
    /// probability at least 68 %); when `bound < sigma` it is uniform on
    /// `[-bound, bound]`, accepted with probability `exp(-d² / (2 sigma²))`
    /// (at least 61 %). Both give the exact truncated law.
    TruncatedNormal {
        /// Standard deviation of the untruncated normal.
        sigma: f64,
        /// Truncation bound.
        bound: f64,
    },
    /// The relative errors of the listed parameters drawn jointly, normal
    /// with standard deviations `sigma` (one per listed parameter, > 0)
    /// and correlation matrix `correlation` (symmetric, unit diagonal,
    /// positive definite), truncated to `|d_i| <= bound` (`bound` in
    /// (0, 1), at least twice every sigma, so that a redraw of the whole
    /// vector is rare): what `airship-sim identify` writes from a fit's
    /// covariance. Drawn as `d_i = sigma_i (L z)_i`, `L` the Cholesky
    /// factor of the correlation and `z` standard normals in the
    /// parameters' order.
    Gaussian {
        /// Standard deviation of each listed parameter's relative error.
        sigma: Vec<f64>,
        /// Correlation matrix, in the listed order.
        correlation: Vec<Vec<f64>>,
        /// Truncation bound of every relative error.
        bound: f64,
    },
}

/// The lower Cholesky factor of `a` (`None` if `a` is not positive
/// definite): at most 14 x 14 here, once per draw.
fn cholesky(a: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let n = a.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s = a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if s.is_nan() || s <= 0.0 {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    Some(l)
}

impl Default for Distribution {
    /// The paper's: uniform ±15 %.
    fn default() -> Self {
        Distribution::Uniform { half_width: 0.15 }
    }
}

impl Distribution {
    /// Checks the parameters, naming the field (`Uniform.half_width`).
    pub fn validate(&self) -> Result<(), DisturbanceError> {
        match *self {
            Distribution::Uniform { half_width } => check(
                half_width.is_finite() && (0.0..1.0).contains(&half_width),
                || "Uniform.half_width".to_owned(),
                half_width,
                "must be within [0, 1)",
            ),
            Distribution::TruncatedNormal { sigma, bound } => {
                check(
                    sigma.is_finite() && sigma > 0.0,
                    || "TruncatedNormal.sigma".to_owned(),
                    sigma,
                    "must be finite and > 0",
                )?;
                check(
                    bound.is_finite() && bound > 0.0 && bound < 1.0,
                    || "TruncatedNormal.bound".to_owned(),
                    bound,
                    "must be within (0, 1)",
                )
            }
            Distribution::Gaussian {
                ref sigma,
                ref correlation,
                bound,
            } => {
                for (i, &s) in sigma.iter().enumerate() {
                    check(
                        s.is_finite() && s > 0.0,
                        || format!("Gaussian.sigma[{i}]"),
                        s,
                        "must be finite and > 0",
                    )?;
                }
                check(
                    bound.is_finite() && bound > 0.0 && bound < 1.0,
                    || "Gaussian.bound".to_owned(),
                    bound,
                    "must be within (0, 1)",
                )?;
                let n = sigma.len();
                check(
                    correlation.len() == n,
                    || "Gaussian.correlation".to_owned(),
                    correlation.len() as f64,
                    "must have one row per sigma",
                )?;
                for (i, row) in correlation.iter().enumerate() {
                    check(
                        row.len() == n,
                        || format!("Gaussian.correlation[{i}]"),
                        row.len() as f64,
                        "must have one entry per sigma",
                    )?;
                }
                for (i, &s) in sigma.iter().enumerate() {
                    check(
                        bound >= 2.0 * s,
                        || format!("Gaussian.sigma[{i}]"),
                        s,
                        "must be at most half the bound (a truncation nearer would redraw without end)",
                    )?;
                }
                for (i, row) in correlation.iter().enumerate() {
                    for (j, &r) in row.iter().enumerate() {
                        let want = if i == j {
                            r == 1.0
                        } else {
                            r.is_finite() && r.abs() <= 1.0
                        };
                        check(
                            want,
                            || format!("Gaussian.correlation[{i}][{j}]"),
                            r,
                            if i == j {
                                "must be 1 on the diagonal"
                            } else {
                                "must be within [-1, 1]"
                            },
                        )?;
                        check(
                            r == correlation[j][i],
                            || format!("Gaussian.correlation[{i}][{j}]"),
                            r,
                            "must equal its transpose entry (symmetric)",
                        )?;
                    }
                }
                check(
                    cholesky(correlation).is_some(),
                    || "Gaussian.correlation".to_owned(),
                    f64::NAN,
                    "must be positive definite",
                )
            }
        }
    }

    /// The largest `|d|` this law can produce.
    pub fn max_abs(&self) -> f64 {
        match *self {
            Distribution::Uniform { half_width } => half_width,
            Distribution::TruncatedNormal { bound, .. } | Distribution::Gaussian { bound, .. } => {
                bound
            }
        }
    }

    /// The relative errors of `n` parameters, drawn in order from `rng`.
    /// The parameters must be valid (and a Gaussian's length `n`).
    pub fn draw_all(&self, n: usize, rng: &mut Pcg64Mcg) -> Vec<f64> {
        match self {
            Distribution::Gaussian {
                sigma,
                correlation,
                bound,
            } => {
                // The correlation's factor (what validation checked), scaled
                // row by row: d_i = sigma_i (L_R z)_i.
                let l = cholesky(correlation)
                    .expect("a valid Gaussian's correlation is positive definite");
                loop {
                    let z: Vec<f64> = (0..n).map(|_| StandardNormal.sample(rng)).collect();
                    let d: Vec<f64> = (0..n)
                        .map(|i| sigma[i] * (0..=i).map(|k| l[i][k] * z[k]).sum::<f64>())
                        .collect();
                    if d.iter().all(|x: &f64| x.abs() <= *bound) {
                        return d;
                    }
                }
            }
            _ => (0..n).map(|_| self.draw(rng)).collect(),
        }
    }

    /// One relative error `d`. The parameters must be valid, and not a
    /// [`Distribution::Gaussian`]'s (its errors are drawn together:
    /// [`Distribution::draw_all`]).
    pub fn draw(&self, rng: &mut Pcg64Mcg) -> f64 {
        match *self {
            Distribution::Uniform { half_width } => half_width * (2.0 * unit_f64(rng) - 1.0),
            Distribution::TruncatedNormal { sigma, bound } => {
                if bound >= sigma {
                    loop {
                        let z: f64 = StandardNormal.sample(rng);
                        let d = sigma * z;
                        if d.abs() <= bound {
                            return d;
                        }
                    }
                } else {
                    let k = -0.5 / (sigma * sigma);
                    loop {
                        let d = bound * (2.0 * unit_f64(rng) - 1.0);
                        if unit_f64(rng) < (k * d * d).exp() {
                            return d;
                        }
                    }
                }
            }
            Distribution::Gaussian { .. } => {
                panic!("a Gaussian dispersion's errors are drawn together: draw_all")
            }
        }
    }
}

fn table1() -> Vec<ParamId> {
    ParamId::TABLE1.to_vec()
}

/// Which parameters to perturb and how (SPEC 5). Only the plant is
/// perturbed; the controllers keep the nominal parameters.
///
/// In RON: `(distribution: Uniform(half_width: 0.15), params: [m_kg, i_z_kg_m2])`;
/// both fields are optional (defaults: uniform ±15 %, [`ParamId::TABLE1`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dispersion {
    /// The law of every listed parameter's relative error.
    #[serde(default)]
    pub distribution: Distribution,
    /// The perturbed parameters, drawn in this order (`buoyancy_ratio` may be
    /// listed); the rest keep factor 1.
    #[serde(default = "table1")]
    pub params: Vec<ParamId>,
}

impl Default for Dispersion {
    fn default() -> Self {
        Self::paper()
    }
}

impl Dispersion {
    /// The paper's: uniform ±15 % on every Table 1 parameter.
    pub fn paper() -> Self {
        Dispersion {
            distribution: Distribution::default(),
            params: table1(),
        }
    }

    /// Checks the law (`Dispersion.distribution.Uniform.half_width`) and
    /// that no parameter is listed twice (`Dispersion.params[3]`).
    pub fn validate(&self) -> Result<(), DisturbanceError> {
        self.distribution.validate().map_err(|e| match e {
            DisturbanceError::InvalidParam {
                field,
                value,
                reason,
            } => DisturbanceError::InvalidParam {
                field: format!("Dispersion.distribution.{field}"),
                value,
                reason,
            },
            other => other,
        })?;
        if let Distribution::Gaussian { sigma, .. } = &self.distribution
            && sigma.len() != self.params.len()
        {
            return Err(DisturbanceError::InvalidParam {
                field: "Dispersion.distribution.Gaussian.sigma".into(),
                value: sigma.len() as f64,
                reason: "must have one entry per listed parameter (Dispersion.params)",
            });
        }
        let mut seen = [false; ParamId::ALL.len()];
        for (i, p) in self.params.iter().enumerate() {
            if std::mem::replace(&mut seen[p.index()], true) {
                return Err(DisturbanceError::DuplicateParam {
                    field: format!("Dispersion.params[{i}]"),
                    param: p.name(),
                });
            }
        }
        Ok(())
    }

    /// One perturbation: factor `1 + d` for each listed parameter, drawn in
    /// the listed order from `rng`; factor 1 elsewhere. Zero nominal values
    /// stay zero when applied with [`AirshipParams::perturbed`]. `self` must
    /// be valid.
    pub fn sample(&self, rng: &mut Pcg64Mcg) -> Perturbation {
        let mut p = Perturbation::identity();
        let d = self.distribution.draw_all(self.params.len(), rng);
        for (&id, d) in self.params.iter().zip(d) {
            p.set(id, 1.0 + d);
        }
        p
    }

    /// The perturbation of Monte Carlo sample `sample_index`:
    /// `self.sample(&mut sample_rng(master_seed, sample_index))`, a pure
    /// function of `(master_seed, sample_index)`.
    pub fn sample_at(&self, master_seed: u64, sample_index: u64) -> Perturbation {
        self.sample(&mut sample_rng(master_seed, sample_index))
    }

    /// The true (plant) parameters of sample `sample_index`: validates
    /// `self`, samples, and applies the factors to `nominal`.
    pub fn sample_params(
        &self,
        nominal: &AirshipParams,
        master_seed: u64,
        sample_index: u64,
    ) -> Result<AirshipParams, DisturbanceError> {
        self.validate()?;
        Ok(nominal.perturbed(&self.sample_at(master_seed, sample_index))?)
    }
}
