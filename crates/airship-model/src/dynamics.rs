//! Body-frame dynamics (SPEC 2): `M V_dot + C(V) V + D(V) V + g(eta) = tau`.

use lanes::Real;

use crate::aero::AeroLanes;
use crate::linalg::{Mat3, Mat6, Vec3, Vec6, join, mul6, spd_inverse6, split};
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
    /// The mass matrix couples translation and rotation (in any lane): the
    /// CG is off the origin or the inertia has products. Then `m_inv` is
    /// the whole inverse and the equations take the general path; else
    /// every field below is zero and the paper's diagonal path runs, bit
    /// for bit as before the option existed.
    coupled: bool,
    /// First moment of the rigid mass about the origin `m r_g`, kg·m.
    m_r_g: Vec3<T>,
    /// The weight's moment arm times the weight `W r_g`, N·m.
    w_r_g: Vec3<T>,
    /// Products of inertia `(I_xy, I_xz, I_yz)`, kg·m².
    i_products: Vec3<T>,
    /// The inverse of the whole mass matrix (a lane that is not coupled
    /// holds its diagonal inverse).
    m_inv: Mat6<T>,
    /// Quasi-steady aerodynamic loads, if the airship has them.
    aero: Option<AeroLanes<T>>,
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
            coupled: p.is_coupled(),
            m_r_g: Vec3::new(p.x_g_m, p.y_g_m, p.z_g_m) * p.m_kg,
            w_r_g: Vec3::new(p.x_g_m, p.y_g_m, p.z_g_m) * weight_n,
            i_products: Vec3::new(p.i_xy_kg_m2, p.i_xz_kg_m2, p.i_yz_kg_m2),
            m_inv: if p.is_coupled() {
                // validate() has checked it is positive definite.
                spd_inverse6(&p.mass_matrix()).unwrap_or_default()
            } else {
                let d = join(inv(m1), inv(m2));
                std::array::from_fn(|i| std::array::from_fn(|j| if i == j { d[i] } else { 0.0 }))
            },
            aero: p.aero.as_ref().map(AeroLanes::new),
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
            coupled: lanes.iter().any(|d| d.coupled),
            m_r_g: v3(&|d| d.m_r_g),
            w_r_g: v3(&|d| d.w_r_g),
            i_products: v3(&|d| d.i_products),
            m_inv: lanes::array_from_fn(|r| {
                lanes::array_from_fn(|c| T::from_fn(|i| lanes[i].m_inv[r][c]))
            }),
            aero: match lanes.iter().filter(|d| d.aero.is_some()).count() {
                0 => None,
                n if n == lanes.len() => Some(AeroLanes::from_lanes(
                    &lanes.iter().filter_map(|d| d.aero).collect::<Vec<_>>(),
                )),
                _ => panic!("the airships of a lane group must all have aerodynamic loads or none"),
            },
        }
    }

    /// The same airship in every lane.
    pub fn splat(airship: &Airship) -> Self {
        Self::from_lanes(|_| *airship)
    }

    /// Diagonal of the mass matrix `M` (rigid body plus added mass); a
    /// coupled airship has more ([`Dynamics::mul_mass`]).
    #[inline(always)]
    pub fn mass_diag(&self) -> Vec6<T> {
        join(self.m1, self.m2)
    }

    /// Translational and rotational mass blocks `(M1, M2)` as diagonals.
    #[inline(always)]
    pub fn mass_blocks(&self) -> (Vec3<T>, Vec3<T>) {
        (self.m1, self.m2)
    }

    /// Inverses of the mass blocks, as diagonals (`M^-1` itself unless the
    /// airship is coupled: [`Dynamics::m_inv_dense`]).
    #[inline(always)]
    pub fn inv_mass_blocks(&self) -> (Vec3<T>, Vec3<T>) {
        (self.m1_inv, self.m2_inv)
    }

    /// Coriolis and centripetal terms `C(V) V = [w x (M1 v) ; v x (M1 v) + w x (M2 w)]`,
    /// skew-symmetric by construction, so `V^T C(V) V = 0`.
    /// For a coupled airship it is Kirchhoff's form with the whole `M`:
    /// `[w x p1 ; w x p2 + v x p1]`, `(p1, p2) = M V`.
    #[inline(always)]
    pub fn coriolis(&self, nu: &Vec6<T>) -> Vec6<T> {
        if self.coupled {
            return self.coupled_coriolis(nu);
        }
        let (v, w) = split(nu);
        let m1v = self.m1.hadamard(v);
        let m2w = self.m2.hadamard(w);
        join(w.cross(m1v), v.cross(m1v) + w.cross(m2w))
    }

    /// Kirchhoff's `C(V) V` with the whole mass matrix. Out of line, as
    /// every path of the options is, so that the paper's diagonal
    /// equations stay as small as they were in the hot loop.
    #[inline(never)]
    fn coupled_coriolis(&self, nu: &Vec6<T>) -> Vec6<T> {
        let (v, w) = split(nu);
        let (p1, p2) = split(&self.mul_mass(nu));
        join(w.cross(p1), w.cross(p2) + v.cross(p1))
    }

    /// `M x` with the whole mass matrix (diagonal unless coupled).
    #[inline(always)]
    pub fn mul_mass(&self, x: &Vec6<T>) -> Vec6<T> {
        let m = self.mass_diag();
        let mut out: Vec6<T> = lanes::array_from_fn(|i| m[i] * x[i]);
        if self.coupled {
            let (a, b) = split(x);
            let (top, bottom) = self.coupling(a, b);
            for i in 0..3 {
                out[i] += top.0[i];
                out[i + 3] += bottom.0[i];
            }
        }
        out
    }

    /// The off-diagonal part of `M (a, b)`: `(-m r_g x b, m r_g x a -
    /// products(b))`.
    #[inline(always)]
    fn coupling(&self, a: Vec3<T>, b: Vec3<T>) -> (Vec3<T>, Vec3<T>) {
        let [xy, xz, yz] = self.i_products.0;
        let [p, q, r] = b.0;
        let products = Vec3::new(xy * q + xz * r, xy * p + yz * r, xz * p + yz * q);
        (-self.m_r_g.cross(b), self.m_r_g.cross(a) - products)
    }

    /// Whether the mass matrix couples translation and rotation.
    #[inline(always)]
    pub fn is_coupled(&self) -> bool {
        self.coupled
    }

    /// Whether the airship has aerodynamic loads.
    #[inline(always)]
    pub fn has_aero(&self) -> bool {
        self.aero.is_some()
    }

    /// The aerodynamic loads on the hull (body frame) at air-relative
    /// velocity `v_r` and rates `w`; zero without the option.
    #[inline(always)]
    pub fn aero_load(&self, v_r: Vec3<T>, w: Vec3<T>) -> Vec6<T> {
        match &self.aero {
            Some(a) => a.load(v_r, w),
            None => [T::zero(); 6],
        }
    }

    /// The whole inverse mass matrix, per lane (the diagonal inverse for an
    /// airship that is not coupled).
    pub fn m_inv_dense(&self) -> Mat6<T> {
        self.m_inv
    }

    /// The diagonal blocks `((M^-1)_11, (M^-1)_22)` of the whole inverse
    /// mass matrix.
    #[inline(always)]
    pub(crate) fn inv_diagonal_blocks(&self) -> (Mat3<T>, Mat3<T>) {
        (
            Mat3::block(&self.m_inv, 0, 0),
            Mat3::block(&self.m_inv, 1, 1),
        )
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
        let mut out = [
            wb * sp,
            -wb * cp * sr,
            -wb * cp * cr,
            yc * b * cp * cr - zc * b * cp * sr,
            -zc * b * sp - xc * b * cp * cr,
            xc * b * cp * sr + yc * b * sp,
        ];
        if self.coupled {
            self.add_weight_moment(&mut out, kin);
        }
        out
    }

    /// The weight's moment about an origin off the CG, added to `g(eta)`:
    /// `-(r_g x W R^T e3)`.
    #[inline(never)]
    fn add_weight_moment(&self, out: &mut Vec6<T>, kin: &Kinematics<T>) {
        let Kinematics { sr, cr, sp, cp, .. } = *kin;
        let [xg, yg, zg] = self.w_r_g.0;
        out[3] += zg * cp * sr - yg * cp * cr;
        out[4] += zg * sp + xg * cp * cr;
        out[5] -= xg * cp * sr + yg * sp;
    }

    /// Body acceleration `V_dot = M^-1 (tau - C(V)V - D(V)V - g(eta))`.
    #[inline(always)]
    pub fn body_acceleration(
        &self,
        state: &State<T>,
        kin: &Kinematics<T>,
        tau: &Vec6<T>,
    ) -> Vec6<T> {
        if self.coupled || self.aero.is_some() {
            return self.general_acceleration(state, kin, tau, None);
        }
        let c = self.coriolis(&state.nu);
        let d = self.damping(&state.nu);
        let g = self.restoring(kin);
        let minv = join(self.m1_inv, self.m2_inv);
        lanes::array_from_fn(|i| minv[i] * (tau[i] - c[i] - d[i] - g[i]))
    }

    /// The air's velocity in the body frame `v_c = R^T w` and what moving
    /// air pushes the hull with: its acceleration seen from the turning
    /// body frame (`R^T w_dot - omega x v_c`) on the added mass, and the
    /// displaced air's Froude-Krylov force `rho_vol R^T w_dot` at the
    /// centre of buoyancy.
    #[inline(always)]
    fn air_push(&self, kin: &Kinematics<T>, w: Vec3<T>, air: &Air<T>) -> (Vec3<T>, Vec6<T>) {
        let v_c = kin.r.tr_mul_vec(air.velocity_m_s);
        let a_c = kin.r.tr_mul_vec(air.acceleration_m_s2);
        let vc_dot = a_c - w.cross(v_c);
        let f_fk = a_c * self.displaced_kg;
        (
            v_c,
            join(self.m_a1.hadamard(vc_dot) + f_fk, self.r_b_m.cross(f_fk)),
        )
    }

    /// The equations of an airship whose mass matrix is coupled or which
    /// has aerodynamic loads, in still air (`air` none) or moving air: the
    /// rigid body's Kirchhoff terms on `V`, the added mass's on `V_r`, the
    /// damping and the loads on `V_r`, and the whole `M^-1`. With neither
    /// option it is the diagonal equations (written apart so that those
    /// keep their bits, and out of line so that they stay as small).
    #[inline(never)]
    fn general_acceleration(
        &self,
        state: &State<T>,
        kin: &Kinematics<T>,
        tau: &Vec6<T>,
        air: Option<&Air<T>>,
    ) -> Vec6<T> {
        let (v, w) = split(&state.nu);
        let (v_r, push) = match air {
            None => (v, [T::zero(); 6]),
            Some(air) => {
                let (v_c, push) = self.air_push(kin, w, air);
                (v - v_c, push)
            }
        };
        // Rigid body: (p1, p2) = M_RB V.
        let (k1, k2) = self.coupling(v, w);
        let p1 = v * self.m_rb_kg + k1;
        let p2 = self.i_rb.hadamard(w) + k2;
        let c_rb = join(w.cross(p1), w.cross(p2) + v.cross(p1));
        // Added mass on the relative velocity.
        let a1 = self.m_a1.hadamard(v_r);
        let a2 = self.m_a2.hadamard(w);
        let c_a = join(w.cross(a1), w.cross(a2) + v_r.cross(a1));
        let d = self.damping(&join(v_r, w));
        let g = self.restoring(kin);
        let f = self.aero_load(v_r, w);
        let rhs: Vec6<T> =
            lanes::array_from_fn(|i| tau[i] + push[i] + f[i] - c_rb[i] - c_a[i] - d[i] - g[i]);
        mul6(&self.m_inv, &rhs)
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
        if self.coupled || self.aero.is_some() {
            return self.general_acceleration(state, kin, tau, Some(air));
        }
        let (v, w) = split(&state.nu);
        let (v_c, push) = self.air_push(kin, w, air);
        let v_r = v - v_c;
        let m_rb = self.m_rb_kg;
        let c_rb = join(w.cross(v * m_rb), w.cross(self.i_rb.hadamard(w)));
        let ma_vr = self.m_a1.hadamard(v_r);
        let c_a = join(
            w.cross(ma_vr),
            v_r.cross(ma_vr) + w.cross(self.m_a2.hadamard(w)),
        );
        let d = self.damping(&join(v_r, w));
        let g = self.restoring(kin);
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
        if self.dynamics.coupled {
            let p = self.dynamics.mul_mass(nu);
            return 0.5 * (0..6).map(|i| p[i] * nu[i]).sum::<f64>();
        }
        let m = self.mass_diag();
        0.5 * (0..6).map(|i| m[i] * nu[i] * nu[i]).sum::<f64>()
    }

    /// Potential energy of weight and buoyancy, J, zero at `z = 0` with the
    /// centre of buoyancy level with the CG: `-W z + B (z + (R r_b)_z)`
    /// (NED: z grows downwards).
    pub fn potential_energy(&self, eta: &Vec6, kin: &Kinematics) -> f64 {
        let d = &self.dynamics;
        let z_cb_offset = kin.r.row(2).dot(d.r_b_m);
        if d.coupled {
            // The weight at the CG: -W (z + (R r_g)_z).
            let w_z_cg = kin.r.row(2).dot(d.w_r_g);
            return -d.weight_n * eta[2] - w_z_cg + d.buoyancy_n * (eta[2] + z_cb_offset);
        }
        -d.weight_n * eta[2] + d.buoyancy_n * (eta[2] + z_cb_offset)
    }

    /// Total mechanical energy, J: conserved with no input and no damping.
    pub fn energy(&self, state: &State) -> Result<f64, ModelError> {
        let kin = Kinematics::new(&state.eta)?;
        Ok(self.kinetic_energy(&state.nu) + self.potential_energy(&state.eta, &kin))
    }
}
