//! Body-frame dynamics (SPEC 2): `M V_dot + C(V) V + D(V) V + g(eta) = tau`.

use lanes::Real;

use crate::linalg::{Vec3, Vec6, join, split};
use crate::{AirshipParams, Kinematics, ModelError};

/// Position and body velocity of the airship: `eta = [x, y, z, roll, pitch,
/// yaw]` (m, rad, NED earth frame) and `nu = V = [u, v, w, p, q, r]` (m/s,
/// rad/s, body frame). Its time derivative has the same shape.
/// With `T` a lane vector, one state per lane.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State<T = f64> {
    /// Generalised position `eta`.
    pub eta: Vec6<T>,
    /// Body velocity `V` (Fossen's `nu`).
    pub nu: Vec6<T>,
}

impl<T: Real> State<T> {
    /// `self + h * d`, the RK4 stage update.
    #[inline(always)]
    pub fn add_scaled(&self, h: f64, d: &State<T>) -> State<T> {
        let mut out = *self;
        for i in 0..6 {
            out.eta[i] += d.eta[i] * h;
            out.nu[i] += d.nu[i] * h;
        }
        out
    }

    /// Every lane `s`.
    #[inline(always)]
    pub fn splat(s: &State) -> Self {
        State {
            eta: s.eta.map(T::splat),
            nu: s.nu.map(T::splat),
        }
    }

    /// Lane `i`.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> State {
        State {
            eta: self.eta.map(|x| x.lane(i)),
            nu: self.nu.map(|x| x.lane(i)),
        }
    }

    /// Lane `i` replaced by `s`.
    #[inline]
    pub fn set_lane(&mut self, i: usize, s: &State) {
        for k in 0..6 {
            self.eta[k] = T::from_fn(|l| {
                if l == i {
                    s.eta[k]
                } else {
                    self.eta[k].lane(l)
                }
            });
            self.nu[k] = T::from_fn(|l| if l == i { s.nu[k] } else { self.nu[k].lane(l) });
        }
    }
}

impl State {
    /// Component names, `eta` then `nu`, for messages and file headers.
    pub const NAMES: [&'static str; 12] = [
        "x", "y", "z", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r",
    ];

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

/// The numbers the equations of motion read: mass blocks and their
/// inverses, weight, buoyancy, centre of buoyancy, damping. `T = f64` for one
/// airship; a lane vector holds one (perturbed) airship per lane, so a batch
/// integrates several samples with the same instructions. Every law of
/// motion is written once, here, generic over `T`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics<T = f64> {
    /// Translational mass diagonal `M1 = diag(m + m_u, m + m_v, m + m_w)`, kg.
    m1: Vec3<T>,
    /// Rotational inertia diagonal `M2 = diag(Ix + Ip, Iy + Iq, Iz + Ir)`, kg·m².
    m2: Vec3<T>,
    m1_inv: Vec3<T>,
    m2_inv: Vec3<T>,
    weight_n: T,
    buoyancy_n: T,
    r_b_m: Vec3<T>,
    d_lin: Vec6<T>,
    d_quad: Vec6<T>,
    /// Any damping coefficient is non-zero (in any lane).
    damped: bool,
    /// The rigid body alone (moving air needs it apart from the added
    /// mass): mass `m`, kg, and inertia diagonal `(Ix, Iy, Iz)`, kg·m².
    m_rb_kg: T,
    i_rb: Vec3<T>,
    /// Added mass `(m_u, m_v, m_w)`, kg, and inertia `(Ip, Iq, Ir)`, kg·m².
    m_a1: Vec3<T>,
    m_a2: Vec3<T>,
    /// Mass of the displaced air `B / g0`, kg (its Froude-Krylov force in
    /// accelerating air).
    displaced_kg: T,
}

/// The air around the airship, uniform over the hull: its velocity and
/// acceleration in the earth (NED) frame. The velocity is where the air
/// goes (a wind from the north is `[-v, 0, 0]`).
/// With `T` a lane vector, one sample's air per lane.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Air<T = f64> {
    /// Wind velocity `w`, m/s, earth frame.
    pub velocity_m_s: Vec3<T>,
    /// Its time derivative `w_dot`, m/s², earth frame.
    pub acceleration_m_s2: Vec3<T>,
}

impl<T: Real> Air<T> {
    /// The same air in every lane.
    #[inline(always)]
    pub fn splat(a: &Air) -> Self {
        Air {
            velocity_m_s: Vec3::splat(a.velocity_m_s),
            acceleration_m_s2: Vec3::splat(a.acceleration_m_s2),
        }
    }

    /// Lane `l` is `air[l]` (`air.len() == T::LANES`).
    #[inline(always)]
    pub fn from_lanes(air: &[Air]) -> Self {
        assert_eq!(air.len(), T::LANES, "one Air per lane");
        Air {
            velocity_m_s: Vec3(lanes::array_from_fn(|k| {
                T::from_fn(|l| air[l].velocity_m_s.0[k])
            })),
            acceleration_m_s2: Vec3(lanes::array_from_fn(|k| {
                T::from_fn(|l| air[l].acceleration_m_s2.0[k])
            })),
        }
    }
}

impl Dynamics {
    fn new(p: &AirshipParams) -> Self {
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
        Dynamics {
            m1,
            m2,
            m1_inv: inv(m1),
            m2_inv: inv(m2),
            weight_n,
            buoyancy_n: p.buoyancy_ratio * weight_n,
            r_b_m: Vec3::new(p.x_c_m, p.y_c_m, p.z_c_m),
            d_lin: p.damping.linear,
            d_quad: p.damping.quadratic,
            damped,
            m_rb_kg: p.m_kg,
            i_rb: Vec3::new(p.i_x_kg_m2, p.i_y_kg_m2, p.i_z_kg_m2),
            m_a1: Vec3::new(p.m_u_kg, p.m_v_kg, p.m_w_kg),
            m_a2: Vec3::new(p.i_p_kg_m2, p.i_q_kg_m2, p.i_r_kg_m2),
            displaced_kg: p.buoyancy_ratio * p.m_kg,
        }
    }
}

impl<T: Real> Dynamics<T> {
    /// Lane `i` is the dynamics of `airship(i)`, for `i < T::LANES`.
    pub fn from_lanes(airship: impl Fn(usize) -> Airship) -> Self {
        let lanes: Vec<Dynamics> = (0..T::LANES).map(|i| airship(i).dynamics).collect();
        let v3 = |f: &dyn Fn(&Dynamics) -> Vec3| {
            Vec3(lanes::array_from_fn(|k| T::from_fn(|i| f(&lanes[i]).0[k])))
        };
        let v6 = |f: &dyn Fn(&Dynamics) -> Vec6| {
            lanes::array_from_fn(|k| T::from_fn(|i| f(&lanes[i])[k]))
        };
        Dynamics {
            m1: v3(&|d| d.m1),
            m2: v3(&|d| d.m2),
            m1_inv: v3(&|d| d.m1_inv),
            m2_inv: v3(&|d| d.m2_inv),
            weight_n: T::from_fn(|i| lanes[i].weight_n),
            buoyancy_n: T::from_fn(|i| lanes[i].buoyancy_n),
            r_b_m: v3(&|d| d.r_b_m),
            d_lin: v6(&|d| d.d_lin),
            d_quad: v6(&|d| d.d_quad),
            damped: lanes.iter().any(|d| d.damped),
            m_rb_kg: T::from_fn(|i| lanes[i].m_rb_kg),
            i_rb: v3(&|d| d.i_rb),
            m_a1: v3(&|d| d.m_a1),
            m_a2: v3(&|d| d.m_a2),
            displaced_kg: T::from_fn(|i| lanes[i].displaced_kg),
        }
    }

    /// The same airship in every lane.
    pub fn splat(airship: &Airship) -> Self {
        Self::from_lanes(|_| *airship)
    }

    /// Diagonal of the mass matrix `M` (rigid body plus added mass).
    #[inline(always)]
    pub fn mass_diag(&self) -> Vec6<T> {
        join(self.m1, self.m2)
    }

    /// Translational and rotational mass blocks `(M1, M2)` as diagonals.
    #[inline(always)]
    pub fn mass_blocks(&self) -> (Vec3<T>, Vec3<T>) {
        (self.m1, self.m2)
    }

    /// Inverses of the mass blocks, as diagonals.
    #[inline(always)]
    pub fn inv_mass_blocks(&self) -> (Vec3<T>, Vec3<T>) {
        (self.m1_inv, self.m2_inv)
    }

    /// Coriolis and centripetal terms `C(V) V = [w x (M1 v) ; v x (M1 v) + w x (M2 w)]`,
    /// skew-symmetric by construction, so `V^T C(V) V = 0`.
    #[inline(always)]
    pub fn coriolis(&self, nu: &Vec6<T>) -> Vec6<T> {
        let (v, w) = split(nu);
        let m1v = self.m1.hadamard(v);
        let m2w = self.m2.hadamard(w);
        join(w.cross(m1v), v.cross(m1v) + w.cross(m2w))
    }

    /// Damping `D(V) V = (d_lin + d_quad |V|) ∘ V`, zero for the paper's airship.
    #[inline(always)]
    pub fn damping(&self, nu: &Vec6<T>) -> Vec6<T> {
        let mut out = [T::zero(); 6];
        if self.damped {
            for i in 0..6 {
                out[i] = (self.d_lin[i] + self.d_quad[i] * nu[i].abs()) * nu[i];
            }
        }
        out
    }

    /// Restoring forces and moments `g(eta)` of weight (at the CG) and
    /// buoyancy (at the centre of buoyancy), SPEC 2.
    #[inline(always)]
    pub fn restoring(&self, kin: &Kinematics<T>) -> Vec6<T> {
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
    pub fn body_acceleration(
        &self,
        state: &State<T>,
        kin: &Kinematics<T>,
        tau: &Vec6<T>,
    ) -> Vec6<T> {
        let c = self.coriolis(&state.nu);
        let d = self.damping(&state.nu);
        let g = self.restoring(kin);
        let minv = join(self.m1_inv, self.m2_inv);
        lanes::array_from_fn(|i| minv[i] * (tau[i] - c[i] - d[i] - g[i]))
    }

    /// Body acceleration in moving air (Fossen 2011, ch. 10, with the
    /// current's acceleration; Thomasson 2000 for the displaced fluid):
    ///
    /// `M_RB V_dot + C_RB(V) V + M_A V_r_dot + C_A(V_r) V_r + D(V_r) V_r + g(eta)
    ///  = tau + [f_FK ; r_b x f_FK]`, `f_FK = rho_vol R^T w_dot`,
    ///
    /// with the relative velocity `V_r = V - V_c`, `V_c = [R^T w ; 0]` (the
    /// air is uniform, so it does not turn the hull),
    /// `V_c_dot = [R^T w_dot - omega x R^T w ; 0]`, `C_RB(V) V = [m omega x v ;
    /// omega x I omega]`, `C_A` as [`Dynamics::coriolis`] with the added mass
    /// alone, and `rho_vol = B / g0` the displaced air's mass, whose
    /// pressure gradient pushes the hull along an accelerating wind at the
    /// centre of buoyancy `r_b` (so a pendulum hull pitches in a gust, as
    /// buoyancy itself acts there; the added mass is taken about the CG,
    /// as in still air). Damping
    /// and added mass see the air, the rigid body sees the ground. In a
    /// steady wind it is the still-air equation in `V_r`
    /// ([`Dynamics::body_acceleration`]) plus `-omega x v_c`, so the airship
    /// drifts with the air as it would fly in still air.
    #[inline(always)]
    pub fn body_acceleration_in_air(
        &self,
        state: &State<T>,
        kin: &Kinematics<T>,
        tau: &Vec6<T>,
        air: &Air<T>,
    ) -> Vec6<T> {
        let (v, w) = split(&state.nu);
        let v_c = kin.r.tr_mul_vec(air.velocity_m_s);
        let a_c = kin.r.tr_mul_vec(air.acceleration_m_s2);
        let v_r = v - v_c;
        // The air's acceleration seen from the turning body frame.
        let vc_dot = a_c - w.cross(v_c);
        let m_rb = self.m_rb_kg;
        let c_rb = join(w.cross(v * m_rb), w.cross(self.i_rb.hadamard(w)));
        let ma_vr = self.m_a1.hadamard(v_r);
        let c_a = join(
            w.cross(ma_vr),
            v_r.cross(ma_vr) + w.cross(self.m_a2.hadamard(w)),
        );
        let d = self.damping(&join(v_r, w));
        let g = self.restoring(kin);
        let f_fk = a_c * self.displaced_kg;
        let push = join(self.m_a1.hadamard(vc_dot) + f_fk, self.r_b_m.cross(f_fk));
        let minv = join(self.m1_inv, self.m2_inv);
        lanes::array_from_fn(|i| minv[i] * (tau[i] + push[i] - c_rb[i] - c_a[i] - d[i] - g[i]))
    }
}

/// A validated airship with the quantities every evaluation reuses.
///
/// Plain data: cheap to copy, no allocation. Build one per parameter set
/// (the nominal one for controllers, a perturbed one for the plant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Airship {
    params: AirshipParams,
    dynamics: Dynamics,
}

impl Airship {
    /// Validates `params` and precomputes the mass matrix and forces.
    pub fn new(params: AirshipParams) -> Result<Self, ModelError> {
        params.validate()?;
        Ok(Airship {
            dynamics: Dynamics::new(&params),
            params,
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

    /// Its equations of motion (what every method below delegates to).
    #[inline(always)]
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    /// Diagonal of the mass matrix `M` (rigid body plus added mass).
    pub fn mass_diag(&self) -> Vec6 {
        self.dynamics.mass_diag()
    }

    /// Translational and rotational mass blocks `(M1, M2)` as diagonals.
    pub fn mass_blocks(&self) -> (Vec3, Vec3) {
        self.dynamics.mass_blocks()
    }

    /// Inverses of the mass blocks, as diagonals.
    pub fn inv_mass_blocks(&self) -> (Vec3, Vec3) {
        self.dynamics.inv_mass_blocks()
    }

    /// Weight `W = m g0` and buoyancy `B = beta W`, N.
    pub fn weight_buoyancy_n(&self) -> (f64, f64) {
        (self.dynamics.weight_n, self.dynamics.buoyancy_n)
    }

    /// Coriolis and centripetal terms: [`Dynamics::coriolis`].
    #[inline(always)]
    pub fn coriolis(&self, nu: &Vec6) -> Vec6 {
        self.dynamics.coriolis(nu)
    }

    /// Damping `D(V) V`: [`Dynamics::damping`].
    #[inline(always)]
    pub fn damping(&self, nu: &Vec6) -> Vec6 {
        self.dynamics.damping(nu)
    }

    /// Whether any damping coefficient is non-zero.
    pub fn is_damped(&self) -> bool {
        self.dynamics.damped
    }

    /// Restoring forces and moments `g(eta)`: [`Dynamics::restoring`].
    #[inline(always)]
    pub fn restoring(&self, kin: &Kinematics) -> Vec6 {
        self.dynamics.restoring(kin)
    }

    /// Body acceleration: [`Dynamics::body_acceleration`].
    #[inline(always)]
    pub fn body_acceleration(&self, state: &State, kin: &Kinematics, tau: &Vec6) -> Vec6 {
        self.dynamics.body_acceleration(state, kin, tau)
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
        let d = &self.dynamics;
        let z_cb_offset = kin.r.row(2).dot(d.r_b_m);
        -d.weight_n * eta[2] + d.buoyancy_n * (eta[2] + z_cb_offset)
    }

    /// Total mechanical energy, J: conserved with no input and no damping.
    pub fn energy(&self, state: &State) -> Result<f64, ModelError> {
        let kin = Kinematics::new(&state.eta)?;
        Ok(self.kinetic_energy(&state.nu) + self.potential_energy(&state.eta, &kin))
    }
}
