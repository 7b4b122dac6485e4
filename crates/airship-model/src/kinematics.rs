//! Euler-angle kinematics (SPEC 1, paper (1)): `eta_dot = J(eta) V` with
//! `J = blockdiag(R, T)`.
//!
//! [`Kinematics`] evaluates the trigonometry of the three angles once; the
//! plant, the controllers and the earth-frame terms all read it, so one
//! integration stage computes `sin`/`cos` once.

use lanes::{Mask, Real};

use crate::ModelError;
use crate::linalg::{Mat3, Vec3, Vec6, join, split};

/// How close (rad) pitch may come to ±90° before `T` counts as singular.
pub const PITCH_SINGULAR_TOL_RAD: f64 = 1e-6;

/// `R`, `T` and `T^-1` at one attitude, with the trig they came from
/// (`T` a lane vector: one attitude per lane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics<T = f64> {
    /// `sin(roll)`, `cos(roll)`.
    pub sr: T,
    /// `cos(roll)`.
    pub cr: T,
    /// `sin(pitch)`.
    pub sp: T,
    /// `cos(pitch)` (never within 1e-6 of zero).
    pub cp: T,
    /// `tan(pitch)`.
    pub tp: T,
    /// `1 / cos(pitch)`.
    pub inv_cp: T,
    /// Body-to-earth rotation `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub r: Mat3<T>,
    /// Euler-rate matrix `T`: `[roll, pitch, yaw]_dot = T [p, q, r]`.
    pub t: Mat3<T>,
    /// `T^-1`, in closed form.
    pub t_inv: Mat3<T>,
}

impl Kinematics {
    /// Evaluates the kinematics at `eta = [x, y, z, roll, pitch, yaw]`.
    ///
    /// Fails with [`ModelError::PitchSingular`] within
    /// [`PITCH_SINGULAR_TOL_RAD`] of ±90° (any odd multiple of 90°), and with
    /// [`ModelError::NonFiniteState`] on a NaN or infinite angle.
    #[inline(always)]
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
        let kin = Kinematics::evaluate(eta);
        if kin.pitch_singular() {
            return Err(ModelError::PitchSingular { pitch_rad: eta[4] });
        }
        Ok(kin)
    }
}

impl<T: Real> Kinematics<T> {
    /// The kinematics at `eta`, unchecked: the lane form of
    /// [`Kinematics::new`], whose caller tests [`Kinematics::admissible`]
    /// and handles the failing lanes.
    #[inline(always)]
    pub fn evaluate(eta: &Vec6<T>) -> Self {
        let ([sr, sp, sy], [cr, cp, cy]) = T::sin_cos3([eta[3], eta[4], eta[5]]);
        let inv_cp = T::splat(1.0) / cp;
        let tp = sp * inv_cp;
        let r = Mat3([
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]);
        let (one, zero) = (T::splat(1.0), T::zero());
        let t = Mat3([
            [one, sr * tp, cr * tp],
            [zero, cr, -sr],
            [zero, sr * inv_cp, cr * inv_cp],
        ]);
        let t_inv = Mat3([[one, zero, -sp], [zero, cr, sr * cp], [zero, -sr, cr * cp]]);
        Kinematics {
            sr,
            cr,
            sp,
            cp,
            tp,
            inv_cp,
            r,
            t,
            t_inv,
        }
    }

    /// Pitch within [`PITCH_SINGULAR_TOL_RAD`] of an odd multiple of 90°:
    /// `|cos(pitch)| = |sin(distance to the nearest ±90°)|`.
    #[inline(always)]
    fn pitch_singular_mask(&self) -> T::Mask {
        self.cp.abs().le(T::splat(PITCH_SINGULAR_TOL_RAD.sin()))
    }

    /// Per lane, whether [`Kinematics::new`] would accept `eta` (the angles
    /// finite and pitch away from ±90°): a lane that is not is diverged.
    #[inline(always)]
    pub fn admissible(&self, eta: &Vec6<T>) -> T::Mask {
        let finite = eta[3].is_finite() & eta[4].is_finite() & eta[5].is_finite();
        finite & !self.pitch_singular_mask()
    }

    /// Lane `l`.
    pub fn lane(&self, l: usize) -> Kinematics {
        let v = |x: T| x.lane(l);
        let m = |m: &Mat3<T>| Mat3(m.0.map(|r| r.map(v)));
        Kinematics {
            sr: v(self.sr),
            cr: v(self.cr),
            sp: v(self.sp),
            cp: v(self.cp),
            tp: v(self.tp),
            inv_cp: v(self.inv_cp),
            r: m(&self.r),
            t: m(&self.t),
            t_inv: m(&self.t_inv),
        }
    }

    /// Whether some lane has its pitch at ±90°.
    #[inline(always)]
    pub fn pitch_singular(&self) -> bool {
        self.pitch_singular_mask().any()
    }

    /// `eta_dot = J V`.
    #[inline(always)]
    pub fn eta_dot(&self, nu: &Vec6<T>) -> Vec6<T> {
        let (v, w) = split(nu);
        join(self.r.mul_vec(v), self.t.mul_vec(w))
    }

    /// `V = J^-1 eta_dot`.
    #[inline(always)]
    pub fn body_velocity(&self, eta_dot: &Vec6<T>) -> Vec6<T> {
        let (pd, ad) = split(eta_dot);
        join(self.r.tr_mul_vec(pd), self.t_inv.mul_vec(ad))
    }

    /// `J^T u`: the body wrench `tau` that an earth-frame generalised force
    /// `u` stands for (paper (2)).
    #[inline(always)]
    pub fn tau_from_u(&self, u: &Vec6<T>) -> Vec6<T> {
        let (f, m) = split(u);
        join(self.r.tr_mul_vec(f), self.t.tr_mul_vec(m))
    }

    /// `J^-T tau`: the earth-frame generalised force of a body wrench.
    #[inline(always)]
    pub fn u_from_tau(&self, tau: &Vec6<T>) -> Vec6<T> {
        let (f, m) = split(tau);
        join(self.r.mul_vec(f), self.t_inv.tr_mul_vec(m))
    }

    /// `J_dot V = [R S(w) v ; T_dot w]` (SPEC 2).
    ///
    /// `R_dot = R S(w)`, so the first block is `R (w x v)`; `T_dot` is the
    /// analytic time derivative of `T` along the Euler rates `T w`.
    #[inline(always)]
    pub fn jdot_nu(&self, nu: &Vec6<T>) -> Vec6<T> {
        let (v, w) = split(nu);
        join(self.r.mul_vec(w.cross(v)), self.tdot_w(w))
    }

    /// `T_dot w`, the rotational block of [`Kinematics::jdot_nu`]: the
    /// analytic time derivative of `T` along the Euler rates `T w`.
    #[inline(always)]
    pub fn tdot_w(&self, w: Vec3<T>) -> Vec3<T> {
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
        Vec3([t01 * q + t02 * r, t11 * q + t12 * r, t21 * q + t22 * r])
    }
}
