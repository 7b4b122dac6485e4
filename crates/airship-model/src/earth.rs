//! Earth-frame form of the dynamics (paper (2), SPEC 2), for controllers:
//! `M_eta eta_ddot + N_eta eta_dot + G_eta = u`.
//!
//! `J = blockdiag(R, T)` and `M` is diagonal, so `M_eta = J^-T M J^-1` is
//! block-diagonal: `blockdiag(R M1 R^T, T^-T M2 T^-1)`, and its inverse is
//! `blockdiag(R M1^-1 R^T, T M2^-1 T^T)`. Nothing here inverts a 6x6 matrix.
//! An airship whose origin is not its CG (or whose inertia has products)
//! has off-diagonal blocks too, kept apart (`m_eta_cross`) so that the
//! diagonal airship's arithmetic is unchanged.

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
    /// For a coupled airship, the upper-right blocks of `M_eta`
    /// (`R M_12 T^-1`) and of `M_eta^-1` (`R (M^-1)_12 T^T`); the lower-left
    /// ones are their transposes. `None` when `M` is diagonal.
    pub m_eta_cross: Option<(Mat3, Mat3)>,
}

impl EarthTerms {
    /// `M_eta x`.
    #[inline(always)]
    pub fn mul_m_eta(&self, x: &Vec6) -> Vec6 {
        let (a, b) = split(x);
        let (mut top, mut bottom) = (self.m_eta_pos.mul_vec(a), self.m_eta_att.mul_vec(b));
        if let Some((cross, _)) = &self.m_eta_cross {
            top += cross.mul_vec(b);
            bottom += cross.tr_mul_vec(a);
        }
        join(top, bottom)
    }

    /// `M_eta^-1 x`.
    #[inline(always)]
    pub fn mul_m_eta_inv(&self, x: &Vec6) -> Vec6 {
        let (a, b) = split(x);
        let (mut top, mut bottom) = (self.m_eta_inv_pos.mul_vec(a), self.m_eta_inv_att.mul_vec(b));
        if let Some((_, cross)) = &self.m_eta_cross {
            top += cross.mul_vec(b);
            bottom += cross.tr_mul_vec(a);
        }
        join(top, bottom)
    }

    /// `M_eta` as a dense 6x6 matrix (tests and reports only).
    pub fn m_eta_dense(&self) -> [[f64; 6]; 6] {
        let mut out = block_diag(&self.m_eta_pos, &self.m_eta_att);
        if let Some((cross, _)) = &self.m_eta_cross {
            put_cross(&mut out, cross);
        }
        out
    }

    /// `M_eta^-1` as a dense 6x6 matrix (tests and reports only).
    pub fn m_eta_inv_dense(&self) -> [[f64; 6]; 6] {
        let mut out = block_diag(&self.m_eta_inv_pos, &self.m_eta_inv_att);
        if let Some((_, cross)) = &self.m_eta_cross {
            put_cross(&mut out, cross);
        }
        out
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

/// Writes `cross` as the upper-right block of `m` and its transpose as the
/// lower-left one.
fn put_cross(m: &mut [[f64; 6]; 6], cross: &Mat3) {
    for i in 0..3 {
        for j in 0..3 {
            m[i][j + 3] = cross.0[i][j];
            m[j + 3][i] = cross.0[i][j];
        }
    }
}

impl Airship {
    /// The earth-frame terms at `state` (with `kin` evaluated at `state.eta`).
    #[inline]
    pub fn earth_terms(&self, state: &State, kin: &Kinematics) -> EarthTerms {
        let d = self.dynamics();
        if d.is_coupled() {
            let m = self.params().mass_matrix();
            let m_inv = d.m_inv_dense();
            let t_inv_t = kin.t_inv.transpose();
            let blk = |a: &Mat3, b: Mat3, c: &Mat3| a.mul_mat(&b).mul_mat(c);
            return EarthTerms {
                m_eta_pos: Mat3::congruence(&kin.r, &Mat3::block(&m, 0, 0)),
                m_eta_att: Mat3::congruence(&t_inv_t, &Mat3::block(&m, 1, 1)),
                m_eta_inv_pos: Mat3::congruence(&kin.r, &Mat3::block(&m_inv, 0, 0)),
                m_eta_inv_att: Mat3::congruence(&kin.t, &Mat3::block(&m_inv, 1, 1)),
                n_eta_dot: self.n_eta_dot(state, kin),
                g_eta: kin.u_from_tau(&self.restoring(kin)),
                m_eta_cross: Some((
                    blk(&kin.r, Mat3::block(&m, 0, 1), &kin.t_inv),
                    blk(&kin.r, Mat3::block(&m_inv, 0, 1), &kin.t.transpose()),
                )),
            };
        }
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
            m_eta_cross: None,
        }
    }

    /// The blocks of `M_eta^-1`, `(R M1^-1 R^T, T M2^-1 T^T)`, alone: what a
    /// law needs when it inverts the dynamics with
    /// [`Airship::earth_inverse_dynamics`] but also shapes a term by `M_eta^-1`.
    #[inline]
    pub fn m_eta_inv_blocks(&self, kin: &Kinematics) -> (Mat3, Mat3) {
        self.dynamics().m_eta_inv_blocks(kin)
    }

    /// `N_eta eta_dot = J^-T (C(V) V + D(V) V - f_aero(V) - M J^-1 J_dot V)`
    /// (the loads of the aerodynamic option are velocity terms too).
    #[inline]
    pub fn n_eta_dot(&self, state: &State, kin: &Kinematics) -> Vec6 {
        let a = kin.body_velocity(&kin.jdot_nu(&state.nu));
        let c = self.coriolis(&state.nu);
        let d = self.damping(&state.nu);
        let dy = self.dynamics();
        if dy.is_coupled() || dy.has_aero() {
            let (v, w) = split(&state.nu);
            let f = dy.aero_load(v, w);
            let ma = dy.mul_mass(&a);
            let inner: Vec6 = std::array::from_fn(|i| c[i] + d[i] - f[i] - ma[i]);
            return kin.u_from_tau(&inner);
        }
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
        if self.is_coupled() {
            return self.coupled_m_eta_inv_blocks(kin);
        }
        let (m1_inv, m2_inv) = self.inv_mass_blocks();
        (
            Mat3::congruence_diag(&kin.r, m1_inv),
            Mat3::congruence_diag(&kin.t, m2_inv),
        )
    }

    /// The diagonal blocks of `J M^-1 J^T` for a coupled airship.
    #[inline(never)]
    fn coupled_m_eta_inv_blocks(&self, kin: &Kinematics<T>) -> (Mat3<T>, Mat3<T>) {
        let (a, b) = self.inv_diagonal_blocks();
        (Mat3::congruence(&kin.r, &a), Mat3::congruence(&kin.t, &b))
    }

    /// The body wrench `M a + C V + D V + g - f_aero` of the options.
    #[inline(never)]
    fn general_inverse_dynamics(
        &self,
        state: &State<T>,
        kin: &Kinematics<T>,
        a: &Vec6<T>,
    ) -> Vec6<T> {
        let (v, w) = split(&state.nu);
        let c = self.coriolis(&state.nu);
        let d = self.damping(&state.nu);
        let g = self.restoring(kin);
        let ma = self.mul_mass(a);
        let f = self.aero_load(v, w);
        lanes::array_from_fn(|i| ma[i] + c[i] + d[i] + g[i] - f[i])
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
        if self.is_coupled() || self.has_aero() {
            let tau = self.general_inverse_dynamics(state, kin, &a);
            return kin.u_from_tau(&tau);
        }
        let c = self.coriolis(&state.nu);
        let d = self.damping(&state.nu);
        let g = self.restoring(kin);
        let m = self.mass_diag();
        let tau: Vec6<T> = lanes::array_from_fn(|i| m[i] * a[i] + c[i] + d[i] + g[i]);
        kin.u_from_tau(&tau)
    }
}
