//! Body-frame dynamics (SPEC 2): `M V_dot + C(V) V + D(V) V + g(eta) = tau`.

use crate::linalg::{Vec3, Vec6, join, split};
use crate::{AirshipParams, Kinematics, ModelError};

/// Position and body velocity of the airship: `eta = [x, y, z, roll, pitch,
/// yaw]` (m, rad, NED earth frame) and `nu = V = [u, v, w, p, q, r]` (m/s,
/// rad/s, body frame). Its time derivative has the same shape.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// Generalised position `eta`.
    pub eta: Vec6,
    /// Body velocity `V` (Fossen's `nu`).
    pub nu: Vec6,
}

impl State {
    /// Component names, `eta` then `nu`, for messages and file headers.
    pub const NAMES: [&'static str; 12] = [
        "x", "y", "z", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r",
    ];

    /// `self + h * d`, the RK4 stage update.
    #[inline(always)]
    pub fn add_scaled(&self, h: f64, d: &State) -> State {
        let mut out = *self;
        for i in 0..6 {
            out.eta[i] += h * d.eta[i];
            out.nu[i] += h * d.nu[i];
        }
        out
    }

    /// The first non-finite component, if any.
    pub fn first_non_finite(&self) -> Option<(&'static str, f64)> {
        self.eta
            .iter()
            .chain(self.nu.iter())
            .zip(Self::NAMES)
            .find(|(x, _)| !x.is_finite())
            .map(|(x, n)| (n, *x))
    }
}

/// A validated airship with the quantities every evaluation reuses.
///
/// Plain data: cheap to copy, no allocation. Build one per parameter set
/// (the nominal one for controllers, a perturbed one for the plant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Airship {
    params: AirshipParams,
    /// Translational mass diagonal `M1 = diag(m + m_u, m + m_v, m + m_w)`, kg.
    m1: Vec3,
    /// Rotational inertia diagonal `M2 = diag(Ix + Ip, Iy + Iq, Iz + Ir)`, kg·m².
    m2: Vec3,
    m1_inv: Vec3,
    m2_inv: Vec3,
    weight_n: f64,
    buoyancy_n: f64,
    r_b_m: Vec3,
    damped: bool,
}

impl Airship {
    /// Validates `params` and precomputes the mass matrix and forces.
    pub fn new(params: AirshipParams) -> Result<Self, ModelError> {
        params.validate()?;
        let p = &params;
        let m1 = Vec3::new(p.m_kg + p.m_u_kg, p.m_kg + p.m_v_kg, p.m_kg + p.m_w_kg);
        let m2 = Vec3::new(
            p.i_x_kg_m2 + p.i_p_kg_m2,
            p.i_y_kg_m2 + p.i_q_kg_m2,
            p.i_z_kg_m2 + p.i_r_kg_m2,
        );
        let inv = |d: Vec3| Vec3::new(1.0 / d.0[0], 1.0 / d.0[1], 1.0 / d.0[2]);
        let weight_n = p.m_kg * p.g0_m_s2;
        let damped = p
            .damping
            .linear
            .iter()
            .chain(&p.damping.quadratic)
            .any(|&d| d != 0.0);
        Ok(Airship {
            params,
            m1,
            m2,
            m1_inv: inv(m1),
            m2_inv: inv(m2),
            weight_n,
            buoyancy_n: p.buoyancy_ratio * weight_n,
            r_b_m: Vec3::new(p.x_c_m, p.y_c_m, p.z_c_m),
            damped,
        })
    }

    /// The paper's nominal airship (Table 1).
    pub fn paper() -> Self {
        Self::new(AirshipParams::paper()).expect("Table 1 is valid")
    }

    /// The parameters this airship was built from.
    pub fn params(&self) -> &AirshipParams {
        &self.params
    }

    /// Diagonal of the mass matrix `M` (rigid body plus added mass).
    pub fn mass_diag(&self) -> Vec6 {
        join(self.m1, self.m2)
    }

    /// Translational and rotational mass blocks `(M1, M2)` as diagonals.
    pub fn mass_blocks(&self) -> (Vec3, Vec3) {
        (self.m1, self.m2)
    }

    /// Inverses of the mass blocks, as diagonals.
    pub fn inv_mass_blocks(&self) -> (Vec3, Vec3) {
        (self.m1_inv, self.m2_inv)
    }

    /// Weight `W = m g0` and buoyancy `B = beta W`, N.
    pub fn weight_buoyancy_n(&self) -> (f64, f64) {
        (self.weight_n, self.buoyancy_n)
    }

    /// Coriolis and centripetal terms `C(V) V = [w x (M1 v) ; v x (M1 v) + w x (M2 w)]`,
    /// skew-symmetric by construction, so `V^T C(V) V = 0`.
    #[inline(always)]
    pub fn coriolis(&self, nu: &Vec6) -> Vec6 {
        let (v, w) = split(nu);
        let m1v = self.m1.hadamard(v);
        let m2w = self.m2.hadamard(w);
        join(w.cross(m1v), v.cross(m1v) + w.cross(m2w))
    }

    /// Damping `D(V) V = (d_lin + d_quad |V|) ∘ V`, zero for the paper's airship.
    #[inline(always)]
    pub fn damping(&self, nu: &Vec6) -> Vec6 {
        let mut out = [0.0; 6];
        if self.damped {
            let d = &self.params.damping;
            for i in 0..6 {
                out[i] = (d.linear[i] + d.quadratic[i] * nu[i].abs()) * nu[i];
            }
        }
        out
    }

    /// Whether any damping coefficient is non-zero.
    pub fn is_damped(&self) -> bool {
        self.damped
    }

    /// Restoring forces and moments `g(eta)` of weight (at the CG) and
    /// buoyancy (at the centre of buoyancy), SPEC 2.
    #[inline(always)]
    pub fn restoring(&self, kin: &Kinematics) -> Vec6 {
        let (w, b) = (self.weight_n, self.buoyancy_n);
        let Kinematics { sr, cr, sp, cp, .. } = *kin;
        let [xc, yc, zc] = self.r_b_m.0;
        let wb = w - b;
        [
            wb * sp,
            -wb * cp * sr,
            -wb * cp * cr,
            yc * b * cp * cr - zc * b * cp * sr,
            -zc * b * sp - xc * b * cp * cr,
            xc * b * cp * sr + yc * b * sp,
        ]
    }

    /// Body acceleration `V_dot = M^-1 (tau - C(V)V - D(V)V - g(eta))`.
    #[inline(always)]
    pub fn body_acceleration(&self, state: &State, kin: &Kinematics, tau: &Vec6) -> Vec6 {
        let c = self.coriolis(&state.nu);
        let d = self.damping(&state.nu);
        let g = self.restoring(kin);
        let minv = join(self.m1_inv, self.m2_inv);
        let mut out = [0.0; 6];
        for i in 0..6 {
            out[i] = minv[i] * (tau[i] - c[i] - d[i] - g[i]);
        }
        out
    }

    /// Kinetic energy `V^T M V / 2`, J.
    pub fn kinetic_energy(&self, nu: &Vec6) -> f64 {
        let m = self.mass_diag();
        0.5 * (0..6).map(|i| m[i] * nu[i] * nu[i]).sum::<f64>()
    }

    /// Potential energy of weight and buoyancy, J, zero at `z = 0` with the
    /// centre of buoyancy level with the CG: `-W z + B (z + (R r_b)_z)`
    /// (NED: z grows downwards).
    pub fn potential_energy(&self, eta: &Vec6, kin: &Kinematics) -> f64 {
        let z_cb_offset = kin.r.row(2).dot(self.r_b_m);
        -self.weight_n * eta[2] + self.buoyancy_n * (eta[2] + z_cb_offset)
    }

    /// Total mechanical energy, J: conserved with no input and no damping.
    pub fn energy(&self, state: &State) -> Result<f64, ModelError> {
        let kin = Kinematics::new(&state.eta)?;
        Ok(self.kinetic_energy(&state.nu) + self.potential_energy(&state.eta, &kin))
    }
}
