//! Earth-frame form of the dynamics (paper (2), SPEC 2), for controllers:
//! `M_eta eta_ddot + N_eta eta_dot + G_eta = u`.
//!
//! `J = blockdiag(R, T)` and `M` is diagonal, so `M_eta = J^-T M J^-1` is
//! block-diagonal: `blockdiag(R M1 R^T, T^-T M2 T^-1)`, and its inverse is
//! `blockdiag(R M1^-1 R^T, T M2^-1 T^T)`. Nothing here inverts a 6x6 matrix.

use lanes::Real;

use crate::linalg::{Mat3, Vec6, block_diag, join, split};
use crate::{Airship, Dynamics, Kinematics, State};

/// The earth-frame terms at one state. `N_eta` is only ever needed applied
/// to `eta_dot`, so only that vector is kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EarthTerms {
    /// Translational block of `M_eta`: `R M1 R^T`.
    pub m_eta_pos: Mat3,
    /// Rotational block of `M_eta`: `T^-T M2 T^-1`.
    pub m_eta_att: Mat3,
    /// Translational block of `M_eta^-1`: `R M1^-1 R^T`.
    pub m_eta_inv_pos: Mat3,
    /// Rotational block of `M_eta^-1`: `T M2^-1 T^T`.
    pub m_eta_inv_att: Mat3,
    /// `N_eta eta_dot = J^-T (C(V) V + D(V) V - M J^-1 J_dot V)`.
    pub n_eta_dot: Vec6,
    /// `G_eta = J^-T g(eta)`.
    pub g_eta: Vec6,
}

impl EarthTerms {
    /// `M_eta x`.
    #[inline(always)]
    pub fn mul_m_eta(&self, x: &Vec6) -> Vec6 {
        let (a, b) = split(x);
        join(self.m_eta_pos.mul_vec(a), self.m_eta_att.mul_vec(b))
    }

    /// `M_eta^-1 x`.
    #[inline(always)]
    pub fn mul_m_eta_inv(&self, x: &Vec6) -> Vec6 {
        let (a, b) = split(x);
        join(self.m_eta_inv_pos.mul_vec(a), self.m_eta_inv_att.mul_vec(b))
    }

    /// `M_eta` as a dense 6x6 matrix (tests and reports only).
    pub fn m_eta_dense(&self) -> [[f64; 6]; 6] {
        block_diag(&self.m_eta_pos, &self.m_eta_att)
    }

    /// `M_eta^-1` as a dense 6x6 matrix (tests and reports only).
    pub fn m_eta_inv_dense(&self) -> [[f64; 6]; 6] {
        block_diag(&self.m_eta_inv_pos, &self.m_eta_inv_att)
    }

    /// `N_eta eta_dot + G_eta`: what `u` must cancel besides inertia.
    #[inline(always)]
    pub fn bias(&self) -> Vec6 {
        let mut out = self.n_eta_dot;
        for (o, g) in out.iter_mut().zip(&self.g_eta) {
            *o += g;
        }
        out
    }
}

impl Airship {
    /// The earth-frame terms at `state` (with `kin` evaluated at `state.eta`).
    #[inline]
    pub fn earth_terms(&self, state: &State, kin: &Kinematics) -> EarthTerms {
        let (m1, m2) = self.mass_blocks();
        let (m1_inv, m2_inv) = self.inv_mass_blocks();
        let t_inv_t = kin.t_inv.transpose();
        EarthTerms {
            m_eta_pos: Mat3::congruence_diag(&kin.r, m1),
            m_eta_att: Mat3::congruence_diag(&t_inv_t, m2),
            m_eta_inv_pos: Mat3::congruence_diag(&kin.r, m1_inv),
            m_eta_inv_att: Mat3::congruence_diag(&kin.t, m2_inv),
            n_eta_dot: self.n_eta_dot(state, kin),
            g_eta: kin.u_from_tau(&self.restoring(kin)),
        }
    }

    /// The blocks of `M_eta^-1`, `(R M1^-1 R^T, T M2^-1 T^T)`, alone: what a
    /// law needs when it inverts the dynamics with
    /// [`Airship::earth_inverse_dynamics`] but also shapes a term by `M_eta^-1`.
    #[inline]
    pub fn m_eta_inv_blocks(&self, kin: &Kinematics) -> (Mat3, Mat3) {
        self.dynamics().m_eta_inv_blocks(kin)
    }

    /// `N_eta eta_dot = J^-T (C(V) V + D(V) V - M J^-1 J_dot V)`.
    #[inline]
    pub fn n_eta_dot(&self, state: &State, kin: &Kinematics) -> Vec6 {
        let a = kin.body_velocity(&kin.jdot_nu(&state.nu));
        let c = self.coriolis(&state.nu);
        let d = self.damping(&state.nu);
        let m = self.mass_diag();
        let mut inner = [0.0; 6];
        for i in 0..6 {
            inner[i] = c[i] + d[i] - m[i] * a[i];
        }
        kin.u_from_tau(&inner)
    }

    /// Inverse dynamics in the earth frame: the `u` that gives
    /// `eta_ddot`, i.e. `M_eta eta_ddot + N_eta eta_dot + G_eta`, computed as
    /// `J^-T (M J^-1 (eta_ddot - J_dot V) + C(V) V + D(V) V + g(eta))` without
    /// forming any earth-frame matrix.
    #[inline]
    pub fn earth_inverse_dynamics(&self, state: &State, kin: &Kinematics, eta_ddot: &Vec6) -> Vec6 {
        self.dynamics().earth_inverse_dynamics(state, kin, eta_ddot)
    }

    /// Forward dynamics in the earth frame: `eta_ddot = J V_dot + J_dot V`
    /// under `tau = J^T u`, from the body-frame model.
    pub fn earth_acceleration(&self, state: &State, kin: &Kinematics, u: &Vec6) -> Vec6 {
        let tau = kin.tau_from_u(u);
        let nu_dot = self.body_acceleration(state, kin, &tau);
        let a = kin.eta_dot(&nu_dot);
        let jd = kin.jdot_nu(&state.nu);
        let mut out = [0.0; 6];
        for i in 0..6 {
            out[i] = a[i] + jd[i];
        }
        out
    }
}

impl<T: Real> Dynamics<T> {
    /// The blocks of `M_eta^-1`: [`Airship::m_eta_inv_blocks`].
    #[inline(always)]
    pub fn m_eta_inv_blocks(&self, kin: &Kinematics<T>) -> (Mat3<T>, Mat3<T>) {
        let (m1_inv, m2_inv) = self.inv_mass_blocks();
        (
            Mat3::congruence_diag(&kin.r, m1_inv),
            Mat3::congruence_diag(&kin.t, m2_inv),
        )
    }

    /// Inverse dynamics in the earth frame: [`Airship::earth_inverse_dynamics`].
    #[inline(always)]
    pub fn earth_inverse_dynamics(
        &self,
        state: &State<T>,
        kin: &Kinematics<T>,
        eta_ddot: &Vec6<T>,
    ) -> Vec6<T> {
        // V_dot = J^-1 (eta_ddot - J_dot V), block by block without forming
        // J_dot V's top block: R^T (p_ddot - R (w x v)) = R^T p_ddot - w x v.
        let (v, w) = split(&state.nu);
        let (p_ddot, angles_ddot) = split(eta_ddot);
        let v_dot = kin.r.tr_mul_vec(p_ddot) - w.cross(v);
        let w_dot = kin.t_inv.mul_vec(angles_ddot - kin.tdot_w(w));
        let a = join(v_dot, w_dot);
        let c = self.coriolis(&state.nu);
        let d = self.damping(&state.nu);
        let g = self.restoring(kin);
        let m = self.mass_diag();
        let tau: Vec6<T> = lanes::array_from_fn(|i| m[i] * a[i] + c[i] + d[i] + g[i]);
        kin.u_from_tau(&tau)
    }
}
