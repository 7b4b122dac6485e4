//! The regressor form of the body-frame inverse dynamics (SPEC 9.2):
//! `tau = M V_dot + C(V) V + D(V) V + g(eta) = Y(eta, V, V_dot) theta`,
//! linear in the inertial, buoyancy and damping parameters `theta`.
//!
//! Because `tau` is linear in `theta`, the largest `|tau_i|` over a box of
//! parameters is a sum of per-column extremes ([`Regressor::range`]): exact
//! over a box in `theta`, and a bound over a box in the airship's own
//! parameters where one of them enters two columns (the mass `m` is in
//! `m`, `(1 - beta) m` and `beta m r_b`).

use crate::linalg::{Vec3, Vec6};
use crate::{AirshipParams, Kinematics, ParamId};

/// Number of parameters in `theta`.
pub const THETA_LEN: usize = 32;

/// The entries of `theta`, in order, with their units:
/// masses (kg), inertias (kg·m²), the net heaviness `(1 - beta) m` (kg),
/// the buoyancy moments `beta m r_b` (kg·m), linear and quadratic damping
/// per body axis, then the rigid body's first moment `m r_g` about the
/// origin (kg·m) and its products of inertia (kg·m²), zero when the origin
/// is the CG. The aerodynamic loads' coefficients are columns of their own
/// ([`Regressor::aero`]), as many as the loads have terms.
pub const THETA_NAMES: [&str; THETA_LEN] = [
    "m_kg",
    "m_u_kg",
    "m_v_kg",
    "m_w_kg",
    "i_x_kg_m2",
    "i_y_kg_m2",
    "i_z_kg_m2",
    "i_p_kg_m2",
    "i_q_kg_m2",
    "i_r_kg_m2",
    "heaviness_kg",
    "buoyancy_moment_x_kg_m",
    "buoyancy_moment_y_kg_m",
    "buoyancy_moment_z_kg_m",
    "damping_linear_u",
    "damping_linear_v",
    "damping_linear_w",
    "damping_linear_p",
    "damping_linear_q",
    "damping_linear_r",
    "damping_quadratic_u",
    "damping_quadratic_v",
    "damping_quadratic_w",
    "damping_quadratic_p",
    "damping_quadratic_q",
    "damping_quadratic_r",
    "first_moment_x_kg_m",
    "first_moment_y_kg_m",
    "first_moment_z_kg_m",
    "i_xy_kg_m2",
    "i_xz_kg_m2",
    "i_yz_kg_m2",
];

const HEAVY: usize = 10;
const MOMENT: usize = 11;
const D_LIN: usize = 14;
const D_QUAD: usize = 20;
const FIRST: usize = 26;
const PROD: usize = 29;

/// `theta` of an airship: what [`Regressor::apply`] multiplies.
pub fn theta(p: &AirshipParams) -> [f64; THETA_LEN] {
    let b = p.buoyancy_ratio * p.m_kg;
    let mut t = [0.0; THETA_LEN];
    t[..10].copy_from_slice(&[
        p.m_kg,
        p.m_u_kg,
        p.m_v_kg,
        p.m_w_kg,
        p.i_x_kg_m2,
        p.i_y_kg_m2,
        p.i_z_kg_m2,
        p.i_p_kg_m2,
        p.i_q_kg_m2,
        p.i_r_kg_m2,
    ]);
    t[HEAVY] = (1.0 - p.buoyancy_ratio) * p.m_kg;
    t[MOMENT] = b * p.x_c_m;
    t[MOMENT + 1] = b * p.y_c_m;
    t[MOMENT + 2] = b * p.z_c_m;
    t[D_LIN..D_LIN + 6].copy_from_slice(&p.damping.linear);
    t[D_QUAD..D_QUAD + 6].copy_from_slice(&p.damping.quadratic);
    t[FIRST] = p.m_kg * p.x_g_m;
    t[FIRST + 1] = p.m_kg * p.y_g_m;
    t[FIRST + 2] = p.m_kg * p.z_g_m;
    t[PROD] = p.i_xy_kg_m2;
    t[PROD + 1] = p.i_xz_kg_m2;
    t[PROD + 2] = p.i_yz_kg_m2;
    t
}

/// A closed interval `[lo, hi]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// `[x, x]`.
    pub fn point(x: f64) -> Self {
        Interval { lo: x, hi: x }
    }

    /// `x (1 + d)` for every `|d| <= rel`: the range of a parameter
    /// perturbed multiplicatively (SPEC 5).
    pub fn relative(x: f64, rel: f64) -> Self {
        let (a, b) = (x * (1.0 - rel), x * (1.0 + rel));
        Interval {
            lo: a.min(b),
            hi: a.max(b),
        }
    }

    /// The range of `a b` for `a`, `b` anywhere in their intervals.
    pub fn times(self, o: Interval) -> Self {
        let c = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        Interval {
            lo: c.iter().copied().fold(f64::INFINITY, f64::min),
            hi: c.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// `1 - self`.
    fn one_minus(self) -> Self {
        Interval {
            lo: 1.0 - self.hi,
            hi: 1.0 - self.lo,
        }
    }

    /// The larger magnitude of its ends: `max |x|` over the interval.
    pub fn max_abs(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }
}

/// The box of `theta` that an airship's parameters span when each
/// parameter `id` is `p_nom (1 + d)` with `|d| <= rel(id)` (SPEC 5; zero
/// for a parameter not dispersed). Products of parameters get the range
/// of the product. Gravity and damping are not dispersed.
pub fn theta_box(nominal: &AirshipParams, rel: impl Fn(ParamId) -> f64) -> [Interval; THETA_LEN] {
    let iv = |id: ParamId| Interval::relative(nominal.get(id), rel(id));
    let nom = theta(nominal);
    let mut out = nom.map(Interval::point);
    // Table 1's masses and inertias are theta's first ten entries.
    let direct = &ParamId::TABLE1[..10];
    for (o, &id) in out.iter_mut().zip(direct) {
        *o = iv(id);
    }
    let (m, beta) = (iv(ParamId::M), iv(ParamId::BuoyancyRatio));
    out[HEAVY] = beta.one_minus().times(m);
    let bm = beta.times(m);
    for (k, id) in [ParamId::XC, ParamId::YC, ParamId::ZC]
        .into_iter()
        .enumerate()
    {
        out[MOMENT + k] = bm.times(iv(id));
    }
    // The first moment moves with the mass (r_g is not dispersed).
    for (k, r) in [nominal.x_g_m, nominal.y_g_m, nominal.z_g_m]
        .into_iter()
        .enumerate()
    {
        out[FIRST + k] = m.times(Interval::point(r));
    }
    out
}

/// `Y(eta, V, V_dot)`: row `i` gives body axis `i` of the wrench
/// (`[X, Y, Z, K, M, N]`, N and N·m) as a linear form in `theta`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Regressor(pub [[f64; THETA_LEN]; 6]);

impl Regressor {
    /// The regressor at attitude `kin`, body velocity `nu` and body
    /// acceleration `nu_dot`, with gravity `g0_m_s2`.
    pub fn new(g0_m_s2: f64, kin: &Kinematics, nu: &Vec6, nu_dot: &Vec6) -> Self {
        let mut y = [[0.0; THETA_LEN]; 6];
        let [u, v, w, p, q, r] = *nu;
        // M V_dot: the rigid mass in all three force rows, the added mass
        // and the inertias on their own axis.
        for i in 0..3 {
            y[i][0] += nu_dot[i];
            y[i][1 + i] += nu_dot[i];
            y[3 + i][4 + i] += nu_dot[3 + i];
            y[3 + i][7 + i] += nu_dot[3 + i];
        }
        // w x (M1 v), with M1 v = (m1x u, m1y v, m1z w).
        let (mu, mv, mw) = (1, 2, 3);
        y[0][0] += q * w - r * v;
        y[0][mw] += q * w;
        y[0][mv] -= r * v;
        y[1][0] += r * u - p * w;
        y[1][mu] += r * u;
        y[1][mw] -= p * w;
        y[2][0] += p * v - q * u;
        y[2][mv] += p * v;
        y[2][mu] -= q * u;
        // v x (M1 v): the rigid mass cancels, the added masses give the
        // Munk moments.
        y[3][mw] += v * w;
        y[3][mv] -= v * w;
        y[4][mu] += u * w;
        y[4][mw] -= u * w;
        y[5][mv] += u * v;
        y[5][mu] -= u * v;
        // w x (M2 w), with M2 = (Ix + Ip, Iy + Iq, Iz + Ir).
        for (row, a, b, val) in [(3, 6, 5, q * r), (4, 4, 6, p * r), (5, 5, 4, p * q)] {
            // + val (I_a + I_a') - val (I_b + I_b')
            y[row][a] += val;
            y[row][a + 3] += val;
            y[row][b] -= val;
            y[row][b + 3] -= val;
        }
        // Damping.
        for i in 0..6 {
            y[i][D_LIN + i] += nu[i];
            y[i][D_QUAD + i] += nu[i].abs() * nu[i];
        }
        // g(eta): W - B = g0 (1 - beta) m at the CG, B at r_b.
        let Kinematics { sr, cr, sp, cp, .. } = *kin;
        let g = g0_m_s2;
        y[0][HEAVY] += g * sp;
        y[1][HEAVY] -= g * cp * sr;
        y[2][HEAVY] -= g * cp * cr;
        let (bx, by, bz) = (MOMENT, MOMENT + 1, MOMENT + 2);
        y[3][by] += g * cp * cr;
        y[3][bz] -= g * cp * sr;
        y[4][bz] -= g * sp;
        y[4][bx] -= g * cp * cr;
        y[5][bx] += g * cp * sr;
        y[5][by] += g * sp;
        // The first moment c = m r_g (origin off the CG), a unit at a time:
        // M V_dot gives (-c x w_dot, c x v_dot); Kirchhoff's terms with
        // (p1, p2) = (-c x w, c x v) give [w x p1 ; w x p2 + v x p1]; the
        // weight at r_g gives -g c x R^T e3.
        let (vv, ww) = (Vec3::new(u, v, w), Vec3::new(p, q, r));
        let (vd, wd) = (
            Vec3::new(nu_dot[0], nu_dot[1], nu_dot[2]),
            Vec3::new(nu_dot[3], nu_dot[4], nu_dot[5]),
        );
        let down = Vec3::new(-sp, cp * sr, cp * cr);
        for k in 0..3 {
            let mut c = Vec3::new(0.0, 0.0, 0.0);
            c.0[k] = 1.0;
            let p1 = -c.cross(ww);
            let p2 = c.cross(vv);
            let top = -c.cross(wd) + ww.cross(p1);
            let bottom = c.cross(vd) + ww.cross(p2) + vv.cross(p1) - c.cross(down) * g;
            for i in 0..3 {
                y[i][FIRST + k] += top.0[i];
                y[3 + i][FIRST + k] += bottom.0[i];
            }
        }
        // The products of inertia: I_o w has -(xy q + xz r, xy p + yz r,
        // xz p + yz q) off its diagonal.
        let off = |b: Vec3, k: usize| -> Vec3 {
            let [bp, bq, br] = b.0;
            match k {
                0 => Vec3::new(-bq, -bp, 0.0),
                1 => Vec3::new(-br, 0.0, -bp),
                _ => Vec3::new(0.0, -br, -bq),
            }
        };
        for k in 0..3 {
            let bottom = off(wd, k) + ww.cross(off(ww, k));
            for i in 0..3 {
                y[3 + i][PROD + k] += bottom.0[i];
            }
        }
        Regressor(y)
    }

    /// The columns of the aerodynamic loads' coefficients (in
    /// [`crate::AeroLoads::coefficients`]' order) at the air-relative
    /// velocity `v_r` and rates `w`: `tau = Y theta + sum_j aero[j] c_j`,
    /// each column the load of its coefficient at one unit, with the sign
    /// of the inverse dynamics (a load the airship feels is a wrench it
    /// does not need).
    pub fn aero(loads: &crate::AeroLoads, v_r: Vec3, w: Vec3) -> Vec<Vec6> {
        loads
            .basis(v_r, w)
            .into_iter()
            .map(|c| c.map(|x| -x))
            .collect()
    }

    /// `Y theta`: the wrench of the airship `theta`.
    pub fn apply(&self, theta: &[f64; THETA_LEN]) -> Vec6 {
        std::array::from_fn(|i| self.0[i].iter().zip(theta).map(|(a, b)| a * b).sum::<f64>())
    }

    /// Per axis, the range of `Y theta` over the box `theta_box`: each
    /// column contributes its own extreme, so the range is exact over the
    /// box.
    pub fn range(&self, theta_box: &[Interval; THETA_LEN]) -> [Interval; 6] {
        std::array::from_fn(|i| {
            let mut out = Interval::point(0.0);
            for (a, t) in self.0[i].iter().zip(theta_box) {
                let (x, z) = (a * t.lo, a * t.hi);
                out.lo += x.min(z);
                out.hi += x.max(z);
            }
            out
        })
    }
}
