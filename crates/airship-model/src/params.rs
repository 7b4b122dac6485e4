//! The airship's physical parameters (paper Table 1, SPEC 2) and their
//! multiplicative perturbation (SPEC 5).

use serde::{Deserialize, Serialize};

use crate::linalg::Vec6;
use crate::{AeroLoads, ModelError};

/// Standard gravity used by the paper's model, m/s².
pub const G0_M_S2: f64 = 9.81;

/// Diagonal aerodynamic damping `D(V) V = (d_lin + d_quad |V|) ∘ V`.
///
/// Table 1 gives none, so the default is zero (the paper's scenario).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Damping {
    /// Linear coefficients per body axis `[u, v, w, p, q, r]`
    /// (N·s/m for the first three, N·m·s for the last three).
    pub linear: Vec6,
    /// Quadratic coefficients per body axis (N·s²/m², N·m·s²).
    pub quadratic: Vec6,
}

/// The airship's parameters, named as in the paper's Table 1 with units.
///
/// Build it from a scenario file or start from [`AirshipParams::paper`], then
/// call [`AirshipParams::validate`] (the model constructors do).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AirshipParams {
    /// Mass `m`, kg (hull, gas and payload; must be positive).
    pub m_kg: f64,
    /// Added mass in surge `m_u`, kg.
    pub m_u_kg: f64,
    /// Added mass in sway `m_v`, kg.
    pub m_v_kg: f64,
    /// Added mass in heave `m_w`, kg.
    pub m_w_kg: f64,
    /// Roll inertia about the body origin `I_x`, kg·m² (the origin is the
    /// CG unless [`AirshipParams::x_g_m`] and its kin say otherwise).
    pub i_x_kg_m2: f64,
    /// Pitch inertia about the body origin `I_y`, kg·m².
    pub i_y_kg_m2: f64,
    /// Yaw inertia about the body origin `I_z`, kg·m².
    pub i_z_kg_m2: f64,
    /// Product of inertia `I_xy = ∫ x y dm` about the origin, kg·m²: the
    /// inertia tensor is `[[I_x, -I_xy, -I_xz], [-I_xy, I_y, -I_yz],
    /// [-I_xz, -I_yz, I_z]]` (default 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub i_xy_kg_m2: f64,
    /// Product of inertia `I_xz`, kg·m² (a gondola below and ahead of the
    /// origin gives `m_b x_b z_b`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub i_xz_kg_m2: f64,
    /// Product of inertia `I_yz`, kg·m².
    #[serde(default, skip_serializing_if = "is_zero")]
    pub i_yz_kg_m2: f64,
    /// Added roll inertia `I_p`, kg·m².
    pub i_p_kg_m2: f64,
    /// Added pitch inertia `I_q`, kg·m².
    pub i_q_kg_m2: f64,
    /// Added yaw inertia `I_r`, kg·m².
    pub i_r_kg_m2: f64,
    /// Centre of buoyancy relative to the body origin, body x (forward), m.
    pub x_c_m: f64,
    /// Centre of buoyancy relative to the body origin, body y (right), m.
    pub y_c_m: f64,
    /// Centre of buoyancy relative to the body origin, body z (down), m;
    /// above the CG (negative with the origin at the CG) gives the pendulum
    /// stability of an airship.
    pub z_c_m: f64,
    /// The CG relative to the body origin, body x, m (default 0: the origin
    /// is the CG, as in the paper). An origin elsewhere (at the centre of
    /// volume, where added mass and the aerodynamic loads are taken)
    /// couples translation and rotation in the mass matrix.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub x_g_m: f64,
    /// The CG relative to the body origin, body y, m.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub y_g_m: f64,
    /// The CG relative to the body origin, body z (down), m.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub z_g_m: f64,
    /// Buoyancy over weight `B / W` (1 = neutrally buoyant, the default).
    #[serde(default = "one")]
    pub buoyancy_ratio: f64,
    /// Gravity, m/s².
    #[serde(default = "g0")]
    pub g0_m_s2: f64,
    /// Aerodynamic damping (default none).
    #[serde(default)]
    pub damping: Damping,
    /// Quasi-steady aerodynamic loads on the relative airspeed (default
    /// none: the paper's idealisation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aero: Option<AeroLoads>,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn one() -> f64 {
    1.0
}

fn g0() -> f64 {
    G0_M_S2
}

impl Default for AirshipParams {
    fn default() -> Self {
        Self::paper()
    }
}

/// A parameter that a Monte Carlo dispersion can perturb, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[allow(missing_docs)]
pub enum ParamId {
    #[serde(rename = "m_kg")]
    M,
    #[serde(rename = "m_u_kg")]
    MU,
    #[serde(rename = "m_v_kg")]
    MV,
    #[serde(rename = "m_w_kg")]
    MW,
    #[serde(rename = "i_x_kg_m2")]
    IX,
    #[serde(rename = "i_y_kg_m2")]
    IY,
    #[serde(rename = "i_z_kg_m2")]
    IZ,
    #[serde(rename = "i_p_kg_m2")]
    IP,
    #[serde(rename = "i_q_kg_m2")]
    IQ,
    #[serde(rename = "i_r_kg_m2")]
    IR,
    #[serde(rename = "x_c_m")]
    XC,
    #[serde(rename = "y_c_m")]
    YC,
    #[serde(rename = "z_c_m")]
    ZC,
    #[serde(rename = "buoyancy_ratio")]
    BuoyancyRatio,
}

impl ParamId {
    /// Every perturbable parameter, in a fixed order (the column order of
    /// Monte Carlo outputs).
    pub const ALL: [ParamId; 14] = [
        ParamId::M,
        ParamId::MU,
        ParamId::MV,
        ParamId::MW,
        ParamId::IX,
        ParamId::IY,
        ParamId::IZ,
        ParamId::IP,
        ParamId::IQ,
        ParamId::IR,
        ParamId::XC,
        ParamId::YC,
        ParamId::ZC,
        ParamId::BuoyancyRatio,
    ];

    /// The paper's Table 1: every parameter but the buoyancy ratio. This is
    /// the default set a dispersion perturbs.
    pub const TABLE1: [ParamId; 13] = [
        ParamId::M,
        ParamId::MU,
        ParamId::MV,
        ParamId::MW,
        ParamId::IX,
        ParamId::IY,
        ParamId::IZ,
        ParamId::IP,
        ParamId::IQ,
        ParamId::IR,
        ParamId::XC,
        ParamId::YC,
        ParamId::ZC,
    ];

    /// The field name used in scenario files and output columns.
    pub const fn name(self) -> &'static str {
        match self {
            ParamId::M => "m_kg",
            ParamId::MU => "m_u_kg",
            ParamId::MV => "m_v_kg",
            ParamId::MW => "m_w_kg",
            ParamId::IX => "i_x_kg_m2",
            ParamId::IY => "i_y_kg_m2",
            ParamId::IZ => "i_z_kg_m2",
            ParamId::IP => "i_p_kg_m2",
            ParamId::IQ => "i_q_kg_m2",
            ParamId::IR => "i_r_kg_m2",
            ParamId::XC => "x_c_m",
            ParamId::YC => "y_c_m",
            ParamId::ZC => "z_c_m",
            ParamId::BuoyancyRatio => "buoyancy_ratio",
        }
    }

    /// Position in [`ParamId::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Multiplicative factors, one per [`ParamId`]: `p_true = p_nom * factor`.
///
/// The identity is all ones. SPEC 5 writes `p_true = p_nom (1 + d)`; the
/// factor is `1 + d`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Perturbation {
    /// Factors indexed by [`ParamId::index`].
    pub factors: [f64; ParamId::ALL.len()],
}

impl Default for Perturbation {
    fn default() -> Self {
        Self::identity()
    }
}

impl Perturbation {
    /// No perturbation: every factor is one.
    pub const fn identity() -> Self {
        Perturbation {
            factors: [1.0; ParamId::ALL.len()],
        }
    }

    /// The factor of one parameter.
    pub fn get(&self, id: ParamId) -> f64 {
        self.factors[id.index()]
    }

    /// Sets the factor of one parameter.
    pub fn set(&mut self, id: ParamId, factor: f64) {
        self.factors[id.index()] = factor;
    }
}

impl AirshipParams {
    /// The paper's Table 1 values, neutrally buoyant, no damping.
    pub const fn paper() -> Self {
        AirshipParams {
            m_kg: 9.5,
            m_u_kg: 1.2,
            m_v_kg: 7.5,
            m_w_kg: 7.5,
            i_x_kg_m2: 2.2,
            i_y_kg_m2: 19.0,
            i_z_kg_m2: 19.2,
            i_p_kg_m2: 0.0,
            i_q_kg_m2: 9.1,
            i_r_kg_m2: 9.1,
            x_c_m: 0.0,
            y_c_m: 0.0,
            z_c_m: -0.05,
            x_g_m: 0.0,
            y_g_m: 0.0,
            z_g_m: 0.0,
            i_xy_kg_m2: 0.0,
            i_xz_kg_m2: 0.0,
            i_yz_kg_m2: 0.0,
            buoyancy_ratio: 1.0,
            g0_m_s2: G0_M_S2,
            damping: Damping {
                linear: [0.0; 6],
                quadratic: [0.0; 6],
            },
            aero: None,
        }
    }

    /// Whether the mass matrix couples translation and rotation: the CG is
    /// off the body origin or the inertia has products.
    pub fn is_coupled(&self) -> bool {
        [
            self.x_g_m,
            self.y_g_m,
            self.z_g_m,
            self.i_xy_kg_m2,
            self.i_xz_kg_m2,
            self.i_yz_kg_m2,
        ]
        .iter()
        .any(|&x| x != 0.0)
    }

    /// The rigid body's inertia tensor about the body origin, kg·m².
    pub fn inertia_tensor(&self) -> [[f64; 3]; 3] {
        let (xy, xz, yz) = (self.i_xy_kg_m2, self.i_xz_kg_m2, self.i_yz_kg_m2);
        [
            [self.i_x_kg_m2, -xy, -xz],
            [-xy, self.i_y_kg_m2, -yz],
            [-xz, -yz, self.i_z_kg_m2],
        ]
    }

    /// The whole 6x6 mass matrix about the body origin, rigid body plus the
    /// (diagonal) added mass: `[[m I + M_A1, -m S(r_g)], [m S(r_g), I_o +
    /// M_A2]]`, `S(a) b = a x b`.
    pub fn mass_matrix(&self) -> [[f64; 6]; 6] {
        let m = self.m_kg;
        let (x, y, z) = (m * self.x_g_m, m * self.y_g_m, m * self.z_g_m);
        // m S(r_g)
        let s = [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]];
        let i = self.inertia_tensor();
        let added = [
            self.m_u_kg,
            self.m_v_kg,
            self.m_w_kg,
            self.i_p_kg_m2,
            self.i_q_kg_m2,
            self.i_r_kg_m2,
        ];
        let mut out = [[0.0; 6]; 6];
        for r in 0..3 {
            for c in 0..3 {
                out[r][c + 3] = -s[r][c];
                out[r + 3][c] = s[r][c];
                out[r + 3][c + 3] = i[r][c];
            }
            out[r][r] = m;
        }
        for k in 0..6 {
            out[k][k] += added[k];
        }
        out
    }

    /// The value of one perturbable parameter.
    pub fn get(&self, id: ParamId) -> f64 {
        match id {
            ParamId::M => self.m_kg,
            ParamId::MU => self.m_u_kg,
            ParamId::MV => self.m_v_kg,
            ParamId::MW => self.m_w_kg,
            ParamId::IX => self.i_x_kg_m2,
            ParamId::IY => self.i_y_kg_m2,
            ParamId::IZ => self.i_z_kg_m2,
            ParamId::IP => self.i_p_kg_m2,
            ParamId::IQ => self.i_q_kg_m2,
            ParamId::IR => self.i_r_kg_m2,
            ParamId::XC => self.x_c_m,
            ParamId::YC => self.y_c_m,
            ParamId::ZC => self.z_c_m,
            ParamId::BuoyancyRatio => self.buoyancy_ratio,
        }
    }

    fn slot(&mut self, id: ParamId) -> &mut f64 {
        match id {
            ParamId::M => &mut self.m_kg,
            ParamId::MU => &mut self.m_u_kg,
            ParamId::MV => &mut self.m_v_kg,
            ParamId::MW => &mut self.m_w_kg,
            ParamId::IX => &mut self.i_x_kg_m2,
            ParamId::IY => &mut self.i_y_kg_m2,
            ParamId::IZ => &mut self.i_z_kg_m2,
            ParamId::IP => &mut self.i_p_kg_m2,
            ParamId::IQ => &mut self.i_q_kg_m2,
            ParamId::IR => &mut self.i_r_kg_m2,
            ParamId::XC => &mut self.x_c_m,
            ParamId::YC => &mut self.y_c_m,
            ParamId::ZC => &mut self.z_c_m,
            ParamId::BuoyancyRatio => &mut self.buoyancy_ratio,
        }
    }

    /// Sets one perturbable parameter (not validated: call
    /// [`AirshipParams::validate`] after editing).
    pub fn set(&mut self, id: ParamId, value: f64) {
        *self.slot(id) = value;
    }

    /// The true parameters of a perturbed airship: every parameter times
    /// its factor (SPEC 5). A zero nominal value stays zero. Pure: `self` is
    /// the nominal set and is not changed. The result is validated, so a
    /// factor that makes a mass negative is an error naming that mass.
    pub fn perturbed(&self, p: &Perturbation) -> Result<AirshipParams, ModelError> {
        let mut out = *self;
        for id in ParamId::ALL {
            let f = p.get(id);
            if !f.is_finite() {
                return Err(ModelError::InvalidParam {
                    field: id.name(),
                    value: f,
                    reason: "perturbation factor must be finite",
                });
            }
            *out.slot(id) = self.get(id) * f;
        }
        out.validate()?;
        Ok(out)
    }

    /// Checks every field, naming the first that is out of range. Written as
    /// positive containment (`x.is_finite() && x > 0`) so NaN never passes.
    pub fn validate(&self) -> Result<(), ModelError> {
        fn positive(field: &'static str, value: f64) -> Result<(), ModelError> {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(ModelError::InvalidParam {
                    field,
                    value,
                    reason: "must be finite and > 0",
                })
            }
        }
        fn non_negative(field: &'static str, value: f64) -> Result<(), ModelError> {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(ModelError::InvalidParam {
                    field,
                    value,
                    reason: "must be finite and >= 0",
                })
            }
        }
        fn finite(field: &'static str, value: f64) -> Result<(), ModelError> {
            if value.is_finite() {
                Ok(())
            } else {
                Err(ModelError::InvalidParam {
                    field,
                    value,
                    reason: "must be finite",
                })
            }
        }
        positive("m_kg", self.m_kg)?;
        non_negative("m_u_kg", self.m_u_kg)?;
        non_negative("m_v_kg", self.m_v_kg)?;
        non_negative("m_w_kg", self.m_w_kg)?;
        positive("i_x_kg_m2", self.i_x_kg_m2)?;
        positive("i_y_kg_m2", self.i_y_kg_m2)?;
        positive("i_z_kg_m2", self.i_z_kg_m2)?;
        non_negative("i_p_kg_m2", self.i_p_kg_m2)?;
        non_negative("i_q_kg_m2", self.i_q_kg_m2)?;
        non_negative("i_r_kg_m2", self.i_r_kg_m2)?;
        finite("x_c_m", self.x_c_m)?;
        finite("y_c_m", self.y_c_m)?;
        finite("z_c_m", self.z_c_m)?;
        finite("x_g_m", self.x_g_m)?;
        finite("y_g_m", self.y_g_m)?;
        finite("z_g_m", self.z_g_m)?;
        finite("i_xy_kg_m2", self.i_xy_kg_m2)?;
        finite("i_xz_kg_m2", self.i_xz_kg_m2)?;
        finite("i_yz_kg_m2", self.i_yz_kg_m2)?;
        non_negative("buoyancy_ratio", self.buoyancy_ratio)?;
        positive("g0_m_s2", self.g0_m_s2)?;
        const LIN: [&str; 6] = [
            "damping.linear[0]",
            "damping.linear[1]",
            "damping.linear[2]",
            "damping.linear[3]",
            "damping.linear[4]",
            "damping.linear[5]",
        ];
        const QUAD: [&str; 6] = [
            "damping.quadratic[0]",
            "damping.quadratic[1]",
            "damping.quadratic[2]",
            "damping.quadratic[3]",
            "damping.quadratic[4]",
            "damping.quadratic[5]",
        ];
        for i in 0..6 {
            non_negative(LIN[i], self.damping.linear[i])?;
            non_negative(QUAD[i], self.damping.quadratic[i])?;
        }
        if let Some(aero) = &self.aero {
            aero.validate()?;
        }
        if self.is_coupled() && crate::linalg::cholesky6(&self.mass_matrix()).is_none() {
            return Err(ModelError::InvalidParam {
                field: "i_xz_kg_m2",
                value: self.i_xz_kg_m2,
                reason: "the mass matrix about the origin (inertia with its products, \
                         the CG offset x_g_m..z_g_m and the added mass) must be positive definite",
            });
        }
        Ok(())
    }
}
