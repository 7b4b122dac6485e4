//! Euler-angle kinematics (SPEC 1, paper (1)): `eta_dot = J(eta) V` with
//! `J = blockdiag(R, T)`.
//!
//! [`Kinematics`] evaluates the trigonometry of the three angles once; the
//! plant, the controllers and the earth-frame terms all read it, so one
//! integration stage computes `sin`/`cos` once.

use crate::ModelError;
use crate::linalg::{Mat3, Vec3, Vec6, join, split};

/// How close (rad) pitch may come to ±90° before `T` counts as singular.
pub const PITCH_SINGULAR_TOL_RAD: f64 = 1e-6;

/// `R`, `T` and `T^-1` at one attitude, with the trig they came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics {
    /// `sin(roll)`, `cos(roll)`.
    pub sr: f64,
    /// `cos(roll)`.
    pub cr: f64,
    /// `sin(pitch)`.
    pub sp: f64,
    /// `cos(pitch)` (never within 1e-6 of zero).
    pub cp: f64,
    /// `tan(pitch)`.
    pub tp: f64,
    /// `1 / cos(pitch)`.
    pub inv_cp: f64,
    /// Body-to-earth rotation `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub r: Mat3,
    /// Euler-rate matrix `T`: `[roll, pitch, yaw]_dot = T [p, q, r]`.
    pub t: Mat3,
    /// `T^-1`, in closed form.
    pub t_inv: Mat3,
}

impl Kinematics {
    /// Evaluates the kinematics at `eta = [x, y, z, roll, pitch, yaw]`.
    ///
    /// Fails with [`ModelError::PitchSingular`] within
    /// [`PITCH_SINGULAR_TOL_RAD`] of ±90° (any odd multiple of 90°), and with
    /// [`ModelError::NonFiniteState`] on a NaN or infinite angle.
    #[inline]
    pub fn new(eta: &Vec6) -> Result<Self, ModelError> {
        const NAMES: [&str; 3] = ["roll", "pitch", "yaw"];
        for (i, name) in NAMES.iter().enumerate() {
            if !eta[3 + i].is_finite() {
                return Err(ModelError::NonFiniteState {
                    name,
                    value: eta[3 + i],
                });
            }
        }
        let (sr, cr) = eta[3].sin_cos();
        let (sp, cp) = eta[4].sin_cos();
        let (sy, cy) = eta[5].sin_cos();
        // |cos(pitch)| = |sin(distance to the nearest ±90°)|.
        if cp.abs() <= PITCH_SINGULAR_TOL_RAD.sin() {
            return Err(ModelError::PitchSingular { pitch_rad: eta[4] });
        }
        let inv_cp = 1.0 / cp;
        let tp = sp * inv_cp;
        let r = Mat3([
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]);
        let t = Mat3([
            [1.0, sr * tp, cr * tp],
            [0.0, cr, -sr],
            [0.0, sr * inv_cp, cr * inv_cp],
        ]);
        let t_inv = Mat3([[1.0, 0.0, -sp], [0.0, cr, sr * cp], [0.0, -sr, cr * cp]]);
        Ok(Kinematics {
            sr,
            cr,
            sp,
            cp,
            tp,
            inv_cp,
            r,
            t,
            t_inv,
        })
    }

    /// `eta_dot = J V`.
    #[inline(always)]
    pub fn eta_dot(&self, nu: &Vec6) -> Vec6 {
        let (v, w) = split(nu);
        join(self.r.mul_vec(v), self.t.mul_vec(w))
    }

    /// `V = J^-1 eta_dot`.
    #[inline(always)]
    pub fn body_velocity(&self, eta_dot: &Vec6) -> Vec6 {
        let (pd, ad) = split(eta_dot);
        join(self.r.tr_mul_vec(pd), self.t_inv.mul_vec(ad))
    }

    /// `J^T u`: the body wrench `tau` that an earth-frame generalised force
    /// `u` stands for (paper (2)).
    #[inline(always)]
    pub fn tau_from_u(&self, u: &Vec6) -> Vec6 {
        let (f, m) = split(u);
        join(self.r.tr_mul_vec(f), self.t.tr_mul_vec(m))
    }

    /// `J^-T tau`: the earth-frame generalised force of a body wrench.
    #[inline(always)]
    pub fn u_from_tau(&self, tau: &Vec6) -> Vec6 {
        let (f, m) = split(tau);
        join(self.r.mul_vec(f), self.t_inv.tr_mul_vec(m))
    }

    /// `J_dot V = [R S(w) v ; T_dot w]` (SPEC 2).
    ///
    /// `R_dot = R S(w)`, so the first block is `R (w x v)`; `T_dot` is the
    /// analytic time derivative of `T` along the Euler rates `T w`.
    #[inline]
    pub fn jdot_nu(&self, nu: &Vec6) -> Vec6 {
        let (v, w) = split(nu);
        let top = self.r.mul_vec(w.cross(v));
        let Kinematics {
            sr, cr, tp, inv_cp, ..
        } = *self;
        let [p, q, r] = w.0;
        let roll_dot = p + (sr * q + cr * r) * tp;
        let pitch_dot = cr * q - sr * r;
        let sec2 = inv_cp * inv_cp;
        // Row by row, d/dt of T's entries, applied to w (T_dot's first column is zero).
        let t01 = cr * roll_dot * tp + sr * pitch_dot * sec2;
        let t02 = -sr * roll_dot * tp + cr * pitch_dot * sec2;
        let t11 = -sr * roll_dot;
        let t12 = -cr * roll_dot;
        let t21 = (cr * roll_dot + sr * tp * pitch_dot) * inv_cp;
        let t22 = (-sr * roll_dot + cr * tp * pitch_dot) * inv_cp;
        let bottom = Vec3([t01 * q + t02 * r, t11 * q + t12 * r, t21 * q + t22 * r]);
        join(top, bottom)
    }
}
