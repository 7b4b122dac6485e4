//! Parameter dispersions (SPEC 5): `p_true = p_nom (1 + d)` with `d` drawn
//! independently per listed parameter.

use airship_model::{AirshipParams, ParamId, Perturbation};
use rand_distr::{Distribution as _, StandardNormal};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::DisturbanceError;
use crate::error::check;
use crate::seed::{sample_rng, unit_f64};

/// The law of the relative error `d` of one parameter.
///
/// In RON: `Uniform(half_width: 0.15)` or `TruncatedNormal(sigma: 0.05, bound: 0.15)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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
        }
    }

    /// The largest `|d|` this law can produce.
    pub fn max_abs(&self) -> f64 {
        match *self {
            Distribution::Uniform { half_width } => half_width,
            Distribution::TruncatedNormal { bound, .. } => bound,
        }
    }

    /// One relative error `d`. The parameters must be valid.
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
        for &id in &self.params {
            p.set(id, 1.0 + self.distribution.draw(rng));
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
