//! The nonsingular terminal sliding mode controller (paper (4)-(5), SPEC 4.1).

use airship_model::linalg::join;
use airship_model::{Airship, Dynamics, Kinematics, Real, State, Vec3, Vec6};
use serde::{Deserialize, Serialize};
use sliding_manifolds::{NtsmManifold, norm};

use crate::error::positive;
use crate::{ControlError, ControlOutput, Controller, RefSample, tracking_error};

/// The default singularity guard `eps` of the NTSMC reaching term.
pub const DEFAULT_EPS: f64 = 1e-12;

fn default_eps() -> f64 {
    DEFAULT_EPS
}

/// Scenario-file form of the NTSMC, e.g.
/// `Ntsmc(c: (2.0, 2.0, 2.0, 2.0, 2.0, 2.0), a: 5, b: 3, kappa: 2.79)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NtsmcParams {
    /// Manifold gains `c_i > 0`, `eta` order.
    pub c: Vec6,
    /// Exponent numerator (positive odd).
    pub a: u32,
    /// Exponent denominator (positive odd, `1 < a/b < 2`).
    pub b: u32,
    /// Reaching gain `kappa > 0` (the paper does not give it; SPEC 4.1).
    pub kappa: f64,
    /// Singularity guard added to `||h||²` (default 1e-12, `> 0`).
    #[serde(default = "default_eps")]
    pub eps: f64,
}

impl NtsmcParams {
    /// The paper's manifold (`c = 2`, `a/b = 5/3`) with the given `kappa`.
    pub fn paper(kappa: f64) -> Self {
        NtsmcParams {
            c: [2.0; 6],
            a: 5,
            b: 3,
            kappa,
            eps: DEFAULT_EPS,
        }
    }

    /// Validates the gains and builds the law on the nominal model.
    pub fn build(&self, nominal: Airship) -> Result<Ntsmc, ControlError> {
        let manifold =
            NtsmManifold::new(self.c, self.a, self.b).map_err(|source| ControlError::Manifold {
                controller: "Ntsmc",
                source,
            })?;
        positive("Ntsmc", "kappa", self.kappa)?;
        positive("Ntsmc", "eps", self.eps)?;
        Ok(Ntsmc {
            manifold,
            kappa: self.kappa,
            eps: self.eps,
            b_over_a: f64::from(self.b) / f64::from(self.a),
            nominal,
            nominal_dynamics: *nominal.dynamics(),
        })
    }
}

/// The NTSMC law of SPEC 4.1 (the paper's (5) with `b/a`):
///
/// ```text
/// s   = e + c e_dot^(a/b)
/// Phi = c diag(|e_dot|^(a/b-1)) M_eta^-1,   h = Phi^T s
/// u   = M_eta eta_d_ddot + N_eta eta_dot + G_eta - (b/a) M_eta c^-1 e_dot^(2-a/b)
///       - kappa ||s|| ||Phi||_F h / (||h||² + eps)
/// ```
///
/// On the nominal model `V = s^T s/2` has
/// `V_dot = -(a/b) kappa ||s|| ||Phi||_F ||h||² / (||h||² + eps) <= 0`.
///
/// **The singular case.** `h = M_eta^-1 (k ∘ s)` with `k_i = c_i |e_dot_i|^(a/b-1)`
/// vanishes when every axis with `s_i != 0` has `e_dot_i = 0`, while `s`
/// and `Phi` need not. Without the guard the reaching term would grow like
/// `1/||h||`; with it, the term is capped near `||h|| = sqrt(eps)` and goes
/// to 0 at `h = 0`, so `u` stays finite. Such an evaluation reports
/// `guard_active` (`||h||² < eps`), and the runner counts those steps. Far
/// more common is the slow version of the same thing: with a small `kappa`
/// the error parks where `e_dot = 0` and the reaching term is too weak to
/// leave (SPEC 4.1).
///
/// `Ntsmc<F64x<N>>` ([`Ntsmc::lanes`]) flies `N` samples at once and gives
/// each the bits `Ntsmc` gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ntsmc<T: Real = f64> {
    manifold: NtsmManifold,
    kappa: f64,
    eps: f64,
    b_over_a: f64,
    nominal: Airship,
    /// The nominal model in every lane.
    nominal_dynamics: Dynamics<T>,
}

impl<T: Real> Ntsmc<T> {
    /// The same law for `T::LANES` samples at once.
    pub fn lanes(law: &Ntsmc) -> Self {
        Ntsmc {
            manifold: law.manifold,
            kappa: law.kappa,
            eps: law.eps,
            b_over_a: law.b_over_a,
            nominal: law.nominal,
            nominal_dynamics: Dynamics::splat(&law.nominal),
        }
    }

    /// The manifold.
    pub fn manifold(&self) -> &NtsmManifold {
        &self.manifold
    }

    /// The reaching gain.
    pub fn kappa(&self) -> f64 {
        self.kappa
    }

    /// The nominal model the law inverts.
    pub fn nominal(&self) -> &Airship {
        &self.nominal
    }
}

impl<T: Real> Controller<T> for Ntsmc<T> {
    #[inline(always)]
    fn control(
        &mut self,
        _time_s: f64,
        state: &State<T>,
        kin: &Kinematics<T>,
        r: &RefSample,
    ) -> ControlOutput<T> {
        let (e, e_dot) = tracking_error(state, kin, r);
        let ns = self.manifold.evaluate(&e, &e_dot);
        let (mi_pos, mi_att) = self.nominal_dynamics.m_eta_inv_blocks(kin);
        let c = self.manifold.c();
        // k_i = c_i |e_dot_i|^(a/b - 1): Phi = diag(k) M_eta^-1.
        let k: Vec6<T> = airship_model::array_from_fn(|i| ns.ds_de_dot[i] * self.b_over_a);
        let ks = Vec3::new(k[0] * ns.s[0], k[1] * ns.s[1], k[2] * ns.s[2]);
        let ks_att = Vec3::new(k[3] * ns.s[3], k[4] * ns.s[4], k[5] * ns.s[5]);
        // M_eta^-1 is symmetric, so h = Phi^T s = M_eta^-1 (k ∘ s).
        let h = join(mi_pos.mul_vec(ks), mi_att.mul_vec(ks_att));
        let mut phi_f2 = T::zero();
        for i in 0..3 {
            phi_f2 += k[i] * k[i] * mi_pos.row(i).dot(mi_pos.row(i));
            phi_f2 += k[i + 3] * k[i + 3] * mi_att.row(i).dot(mi_att.row(i));
        }
        let mut hh = T::zero();
        for x in &h {
            hh += *x * *x;
        }
        let gain = norm(&ns.s) * self.kappa * phi_f2.sqrt() / (hh + self.eps);
        // M_eta a_des + N_eta eta_dot + G_eta, without forming M_eta.
        let a_des: Vec6<T> = airship_model::array_from_fn(|i| {
            T::splat(r.eta_d_ddot[i]) - ns.e_dot_two_minus[i] * (self.b_over_a / c[i])
        });
        let m_a = self
            .nominal_dynamics
            .earth_inverse_dynamics(state, kin, &a_des);
        let u = airship_model::array_from_fn(|i| m_a[i] - h[i] * gain);
        ControlOutput {
            u,
            s: ns.s,
            guard_active: hh.lt(T::splat(self.eps)),
            disturbance: [T::zero(); 6],
        }
    }
}

impl crate::LawParams for NtsmcParams {
    type Law = Ntsmc;
    const GAINS: &'static [crate::Gain<Self>] = &[
        crate::Gain::scalar("kappa", |p| &mut p.kappa),
        crate::Gain::position("c_pos", |p| &mut p.c),
        crate::Gain::attitude("c_att", |p| &mut p.c),
    ];

    fn build(&self, nominal: Airship) -> Result<Ntsmc, ControlError> {
        NtsmcParams::build(self, nominal)
    }
}

impl crate::Lanes for Ntsmc {
    type Group = Ntsmc<airship_model::F64x<{ crate::GROUP_LANES }>>;

    fn group(&self) -> Self::Group {
        Ntsmc::lanes(self)
    }
}
