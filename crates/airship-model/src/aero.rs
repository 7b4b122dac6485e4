//! Quasi-steady aerodynamic loads (SPEC 10.5), a plant option off by
//! default: forces and moments `1/2 rho |V_r|^2 A C(alpha, beta)` on the
//! relative airspeed, so a wind acts through them.
//!
//! With `V_r = (u_r, v_r, w_r)` the air-relative velocity of the body
//! origin, `alpha = atan2(w_r, u_r)`, `beta = asin(v_r / |V_r|)` and
//! `q = 1/2 rho |V_r|^2`, the loads in wind axes are drag `D = q A C_D`
//! along `-x_w`, side force `S = q A C_S` along `+y_w`, lift `L = q A C_L`
//! along `-z_w` (up at zero angles), and moments `q A l (C_l, C_m, C_n)`
//! plus `K ∘ omega`, all rotated into the body frame by
//! `R_bw(alpha, beta)` (whose first column is `V_r / |V_r|`). This is the
//! form of the RGBlimp's published first-principles model (Zhu, Cheng and
//! Zhang, RA-L 2024), including its rate moment `K ∘ omega` taken in wind
//! axes; each `C` is a polynomial in `alpha` and `beta` whose coefficients
//! enter the loads linearly (so they can join a regression).
//!
//! Optional rate derivatives ([`RateTerm`]) add the body-axis loads of the
//! body rates in the aircraft form, a coefficient times the nondimensional
//! rate `omega l / |V_r|`: a force `q A c (omega_j l / |V_r|) =
//! 1/2 rho A l |V_r| omega_j c` and a moment `1/2 rho A l^2 |V_r| omega_j c`
//! (for example the rolling moment of a yaw rate, `C_l_r`, that a turning
//! hull feels). They are off unless listed, and linear in their
//! coefficients too.

use lanes::Real;
use serde::{Deserialize, Serialize};

use crate::ModelError;
use crate::linalg::{Vec3, Vec6, join};

/// Most terms a coefficient polynomial may have.
pub const MAX_TERMS: usize = 6;

/// Highest power of `alpha` or `beta` a term may have.
pub const MAX_POWER: u8 = 8;

/// One term `c alpha^alpha beta^beta` of a coefficient polynomial
/// (angles in rad).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TermRepr")]
pub struct Term {
    /// The coefficient (dimensionless).
    pub c: f64,
    /// Power of the angle of attack.
    #[serde(default)]
    pub alpha: u8,
    /// Power of the sideslip angle.
    #[serde(default)]
    pub beta: u8,
}

/// [`Term`] as written, checked as it is read (so an error points at the
/// term).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TermRepr {
    c: f64,
    #[serde(default)]
    alpha: u8,
    #[serde(default)]
    beta: u8,
}

impl TryFrom<TermRepr> for Term {
    type Error = String;
    fn try_from(t: TermRepr) -> Result<Self, String> {
        if t.alpha > MAX_POWER || t.beta > MAX_POWER {
            return Err(format!(
                "power alpha^{} beta^{}: powers are at most {MAX_POWER}",
                t.alpha, t.beta
            ));
        }
        Ok(Term {
            c: t.c,
            alpha: t.alpha,
            beta: t.beta,
        })
    }
}

/// A polynomial in `(alpha, beta)`: at most [`MAX_TERMS`] terms, written in
/// a scenario as a list, `[(c: 0.24), (c: 4.4, alpha: 2)]`. Plain data (no
/// allocation) so an airship stays `Copy`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<Term>", into = "Vec<Term>")]
pub struct Poly {
    terms: [Term; MAX_TERMS],
    len: u8,
}

impl TryFrom<Vec<Term>> for Poly {
    type Error = String;
    fn try_from(v: Vec<Term>) -> Result<Self, String> {
        Poly::new(&v)
    }
}

impl From<Poly> for Vec<Term> {
    fn from(p: Poly) -> Self {
        p.terms().to_vec()
    }
}

impl Poly {
    /// A polynomial of these terms (at most [`MAX_TERMS`], powers at most
    /// [`MAX_POWER`]).
    pub fn new(terms: &[Term]) -> Result<Self, String> {
        if terms.len() > MAX_TERMS {
            return Err(format!(
                "{} terms: a coefficient polynomial has at most {MAX_TERMS}",
                terms.len()
            ));
        }
        if let Some(t) = terms
            .iter()
            .find(|t| t.alpha > MAX_POWER || t.beta > MAX_POWER)
        {
            return Err(format!(
                "power alpha^{} beta^{}: powers are at most {MAX_POWER}",
                t.alpha, t.beta
            ));
        }
        let mut out = Poly::default();
        out.terms[..terms.len()].copy_from_slice(terms);
        out.len = terms.len() as u8;
        Ok(out)
    }

    /// Its terms.
    pub fn terms(&self) -> &[Term] {
        &self.terms[..self.len as usize]
    }

    /// Its terms, to edit the coefficients (the powers are its structure).
    pub fn coefficients_mut(&mut self) -> impl Iterator<Item = &mut f64> {
        self.terms[..self.len as usize].iter_mut().map(|t| &mut t.c)
    }
}

/// Most rate derivatives a load model may list (six loads times three
/// rates).
pub const MAX_RATE_TERMS: usize = 18;

/// A body-axis load component: force along `X`, `Y`, `Z`, moment about
/// the body's roll, pitch and yaw axes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LoadAxis {
    /// Force along body x, N.
    #[default]
    X,
    /// Force along body y, N.
    Y,
    /// Force along body z, N.
    Z,
    /// Moment about body x, N·m.
    Roll,
    /// Moment about body y, N·m.
    Pitch,
    /// Moment about body z, N·m.
    Yaw,
}

impl LoadAxis {
    /// Its index in a body wrench `(X, Y, Z, K, M, N)`.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// A body rate: `P` (roll), `Q` (pitch), `R` (yaw).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RateAxis {
    /// Roll rate `p`.
    #[default]
    P,
    /// Pitch rate `q`.
    Q,
    /// Yaw rate `r`.
    R,
}

impl RateAxis {
    /// Its index in the body rates `(p, q, r)`.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One rate derivative: the body load `load` gains `s |V_r| omega_rate c`
/// with `s = 1/2 rho A l` for a force and `1/2 rho A l^2` for a moment
/// (`c` dimensionless, on the nondimensional rate `omega l / |V_r|`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RateTermRepr")]
pub struct RateTerm {
    /// The load it adds to.
    pub load: LoadAxis,
    /// The rate it multiplies.
    pub rate: RateAxis,
    /// The coefficient (dimensionless).
    pub c: f64,
}

/// [`RateTerm`] as written (unknown fields refused at the term).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RateTermRepr {
    load: LoadAxis,
    rate: RateAxis,
    c: f64,
}

impl From<RateTermRepr> for RateTerm {
    fn from(t: RateTermRepr) -> Self {
        RateTerm {
            load: t.load,
            rate: t.rate,
            c: t.c,
        }
    }
}

/// The rate derivatives of a load model: at most [`MAX_RATE_TERMS`], each
/// `(load, rate)` pair once; written as a list,
/// `[(load: Roll, rate: R, c: 0.1)]`. Plain data so an airship stays
/// `Copy`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<RateTerm>", into = "Vec<RateTerm>")]
pub struct RateTerms {
    terms: [RateTerm; MAX_RATE_TERMS],
    len: u8,
}

impl TryFrom<Vec<RateTerm>> for RateTerms {
    type Error = String;
    fn try_from(v: Vec<RateTerm>) -> Result<Self, String> {
        RateTerms::new(&v)
    }
}

impl From<RateTerms> for Vec<RateTerm> {
    fn from(r: RateTerms) -> Self {
        r.terms().to_vec()
    }
}

impl RateTerms {
    /// These rate derivatives (at most [`MAX_RATE_TERMS`], no `(load,
    /// rate)` pair twice).
    pub fn new(terms: &[RateTerm]) -> Result<Self, String> {
        if terms.len() > MAX_RATE_TERMS {
            return Err(format!(
                "{} rate terms: there are at most {MAX_RATE_TERMS} (six loads times three rates)",
                terms.len()
            ));
        }
        for (i, t) in terms.iter().enumerate() {
            if terms[..i]
                .iter()
                .any(|u| u.load == t.load && u.rate == t.rate)
            {
                return Err(format!(
                    "the rate term ({:?}, {:?}) is listed twice",
                    t.load, t.rate
                ));
            }
        }
        let mut out = RateTerms::default();
        out.terms[..terms.len()].copy_from_slice(terms);
        out.len = terms.len() as u8;
        Ok(out)
    }

    /// Its terms.
    pub fn terms(&self) -> &[RateTerm] {
        &self.terms[..self.len as usize]
    }

    /// Whether it lists none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn coefficients_mut(&mut self) -> impl Iterator<Item = &mut f64> {
        self.terms[..self.len as usize].iter_mut().map(|t| &mut t.c)
    }
}

/// `x^n` by repeated multiplication (the same bits in every lane type).
#[inline(always)]
fn powi<T: Real>(x: T, n: u8) -> T {
    let mut out = T::splat(1.0);
    for _ in 0..n {
        out *= x;
    }
    out
}

/// The six load coefficients' polynomials and the reference quantities.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroLoads {
    /// Air density `rho`, kg/m³.
    #[serde(default = "sea_level")]
    pub air_density_kg_m3: f64,
    /// Reference area `A`, m².
    pub area_m2: f64,
    /// Reference length `l` of the moments, m (the RGBlimp's model has
    /// none: 1).
    #[serde(default = "one_m")]
    pub length_m: f64,
    /// Drag `C_D` (along `-x_w`).
    #[serde(default)]
    pub drag: Poly,
    /// Side force `C_S` (along `+y_w`).
    #[serde(default)]
    pub side: Poly,
    /// Lift `C_L` (along `-z_w`).
    #[serde(default)]
    pub lift: Poly,
    /// Rolling moment `C_l` (about `x_w`).
    #[serde(default)]
    pub roll: Poly,
    /// Pitching moment `C_m` (about `y_w`).
    #[serde(default)]
    pub pitch: Poly,
    /// Yawing moment `C_n` (about `z_w`).
    #[serde(default)]
    pub yaw: Poly,
    /// Rate moment `K`, N·m·s: `K ∘ (p, q, r)` joins the wind-axis moment
    /// (negative damps; the RGBlimp's `K1`-`K3`).
    #[serde(default)]
    pub rate_moment_n_m_s: [f64; 3],
    /// Rate derivatives in body axes (none by default; [`RateTerm`]).
    #[serde(default, skip_serializing_if = "RateTerms::is_empty")]
    pub rate_terms: RateTerms,
}

fn sea_level() -> f64 {
    1.225
}

fn one_m() -> f64 {
    1.0
}

impl AeroLoads {
    /// The six polynomials in load order (drag, side, lift, roll, pitch,
    /// yaw), with their fields' paths in an airship (`aero.drag`).
    pub fn polys(&self) -> [(&'static str, &Poly); 6] {
        [
            ("aero.drag", &self.drag),
            ("aero.side", &self.side),
            ("aero.lift", &self.lift),
            ("aero.roll", &self.roll),
            ("aero.pitch", &self.pitch),
            ("aero.yaw", &self.yaw),
        ]
    }

    /// The six polynomials, to edit their coefficients.
    pub fn polys_mut(&mut self) -> [&mut Poly; 6] {
        [
            &mut self.drag,
            &mut self.side,
            &mut self.lift,
            &mut self.roll,
            &mut self.pitch,
            &mut self.yaw,
        ]
    }

    /// Checks the reference quantities and every coefficient.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |field, value, reason| {
            Err(ModelError::InvalidParam {
                field,
                value,
                reason,
            })
        };
        for (field, v) in [
            ("aero.air_density_kg_m3", self.air_density_kg_m3),
            ("aero.area_m2", self.area_m2),
            ("aero.length_m", self.length_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "must be finite and > 0");
            }
        }
        for (field, p) in self.polys() {
            if let Some(t) = p.terms().iter().find(|t| !t.c.is_finite()) {
                return bad(field, t.c, "coefficients must be finite");
            }
        }
        if let Some(&k) = self.rate_moment_n_m_s.iter().find(|k| !k.is_finite()) {
            return bad("aero.rate_moment_n_m_s", k, "must be finite");
        }
        if let Some(t) = self.rate_terms.terms().iter().find(|t| !t.c.is_finite()) {
            return bad("aero.rate_terms", t.c, "coefficients must be finite");
        }
        Ok(())
    }

    /// The loads (force and moment on the hull, body frame, N and N·m) at
    /// the air-relative velocity `v_r` and body rates `w`: what
    /// [`crate::Dynamics`] adds to the applied wrench.
    pub fn load(&self, v_r: Vec3, w: Vec3) -> Vec6 {
        AeroLanes::new(self).load(v_r, w)
    }

    /// The loads' coefficients in regression order: every term of drag,
    /// side, lift, roll, pitch and yaw, then the three rate moments, then
    /// the rate terms.
    pub fn coefficients(&self) -> Vec<f64> {
        let mut out: Vec<f64> = self
            .polys()
            .iter()
            .flat_map(|(_, p)| p.terms().iter().map(|t| t.c))
            .collect();
        out.extend(self.rate_moment_n_m_s);
        out.extend(self.rate_terms.terms().iter().map(|t| t.c));
        out
    }

    /// Sets the coefficients from a slice in [`AeroLoads::coefficients`]'
    /// order (its length must match).
    pub fn set_coefficients(&mut self, c: &[f64]) {
        let mut it = c.iter().copied();
        for p in self.polys_mut() {
            for x in p.coefficients_mut() {
                *x = it.next().expect("one value per coefficient");
            }
        }
        for k in self
            .rate_moment_n_m_s
            .iter_mut()
            .chain(self.rate_terms.coefficients_mut())
        {
            *k = it.next().expect("one value per coefficient");
        }
    }

    /// The coefficients' names, as a scenario writes them:
    /// `aero.drag[1]` is the second term of the drag polynomial,
    /// `aero.rate_terms[0]` the first rate term.
    pub fn coefficient_names(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .polys()
            .iter()
            .flat_map(|(name, p)| (0..p.terms().len()).map(move |j| format!("{name}[{j}]")))
            .collect();
        out.extend((0..3).map(|k| format!("aero.rate_moment_n_m_s[{k}]")));
        out.extend((0..self.rate_terms.terms().len()).map(|k| format!("aero.rate_terms[{k}]")));
        out
    }

    /// The load of each coefficient alone at one unit (the loads' columns
    /// in a regression: `load = sum_j basis[j] c_j`), in
    /// [`AeroLoads::coefficients`]' order.
    pub fn basis(&self, v_r: Vec3, w: Vec3) -> Vec<Vec6> {
        let WindAxes {
            alpha,
            beta,
            v2,
            speed,
            axes,
        } = WindAxes::of(v_r);
        let half_rho_a = 0.5 * self.air_density_kg_m3 * self.area_m2;
        let qa = half_rho_a * v2;
        let qal = half_rho_a * self.length_m * v2;
        // Wind-axis direction and scale of each load: drag -x, side +y,
        // lift -z, then the moments about x, y, z.
        let dirs: [(usize, f64, usize); 6] = [
            (0, -qa, 0),
            (1, qa, 0),
            (2, -qa, 0),
            (0, qal, 3),
            (1, qal, 3),
            (2, qal, 3),
        ];
        let mut out = Vec::new();
        for ((_, p), (axis, scale, at)) in self.polys().iter().zip(dirs) {
            for t in p.terms() {
                let mag = scale * powi(alpha, t.alpha) * powi(beta, t.beta);
                let mut col = [0.0; 6];
                for i in 0..3 {
                    col[at + i] = axes[axis].0[i] * mag;
                }
                out.push(col);
            }
        }
        for k in 0..3 {
            let mut col = [0.0; 6];
            for i in 0..3 {
                col[3 + i] = axes[k].0[i] * w.0[k];
            }
            out.push(col);
        }
        let l = self.length_m;
        for t in self.rate_terms.terms() {
            let at = t.load.index();
            let scale = if at < 3 {
                half_rho_a * l
            } else {
                half_rho_a * l * l
            };
            let mut col = [0.0; 6];
            col[at] = scale * speed * w.0[t.rate.index()];
            out.push(col);
        }
        out
    }
}

/// The angles of attack and sideslip of an air-relative velocity, its
/// square and norm, and the wind axes `(x_w, y_w, z_w)` in body
/// coordinates (the columns of `R_bw`; the body axes at rest).
struct WindAxes<T> {
    alpha: T,
    beta: T,
    v2: T,
    speed: T,
    axes: [Vec3<T>; 3],
}

impl<T: Real> WindAxes<T> {
    #[inline(always)]
    fn of(v_r: Vec3<T>) -> Self {
        let [u, v, wz] = v_r.0;
        let uw2 = u * u + wz * wz;
        let v2 = uw2 + v * v;
        // Angles per lane with the scalar functions (so every lane type
        // gives the same bits).
        let alpha = T::from_fn(|l| wz.lane(l).atan2(u.lane(l)));
        let beta = T::from_fn(|l| {
            let speed = v2.lane(l).sqrt();
            if speed > 0.0 {
                (v.lane(l) / speed).clamp(-1.0, 1.0).asin()
            } else {
                0.0
            }
        });
        let speed = v2.sqrt();
        let uw = uw2.sqrt();
        let one = T::splat(1.0);
        let zero = T::zero();
        let moving = zero.lt(speed);
        let inv_speed = T::select(moving, one / speed, zero);
        // x_w = V_r / |V_r| (body x at rest); z_w = (-sin a, 0, cos a).
        let x_w = Vec3::new(
            T::select(moving, u * inv_speed, one),
            v * inv_speed,
            wz * inv_speed,
        );
        let off_axis = zero.lt(uw);
        let inv_uw = T::select(off_axis, one / uw, zero);
        let z_w = Vec3::new(-(wz * inv_uw), zero, T::select(off_axis, u * inv_uw, one));
        WindAxes {
            alpha,
            beta,
            v2,
            speed,
            axes: [x_w, z_w.cross(x_w), z_w],
        }
    }
}

/// [`AeroLoads`] laid out for evaluation, one airship per lane. The powers
/// are the loads' structure and are shared by every lane; the
/// coefficients may differ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AeroLanes<T> {
    /// `1/2 rho A`, kg/m.
    half_rho_a: T,
    /// `1/2 rho A l`, kg.
    half_rho_al: T,
    coeff: [[T; MAX_TERMS]; 6],
    powers: [[(u8, u8); MAX_TERMS]; 6],
    len: [u8; 6],
    rate: Vec3<T>,
    /// Per rate term, `1/2 rho A l` (force) or `1/2 rho A l^2` (moment)
    /// times its coefficient, kg/m · m or kg · m.
    rate_c: [T; MAX_RATE_TERMS],
    /// Per rate term, its load's and its rate's index (structure).
    rate_at: [(u8, u8); MAX_RATE_TERMS],
    rate_len: u8,
}

impl AeroLanes<f64> {
    pub(crate) fn new(a: &AeroLoads) -> Self {
        let mut coeff = [[0.0; MAX_TERMS]; 6];
        let mut powers = [[(0, 0); MAX_TERMS]; 6];
        let mut len = [0; 6];
        for (k, (_, p)) in a.polys().into_iter().enumerate() {
            for (j, t) in p.terms().iter().enumerate() {
                coeff[k][j] = t.c;
                powers[k][j] = (t.alpha, t.beta);
            }
            len[k] = p.len;
        }
        let half_rho_a = 0.5 * a.air_density_kg_m3 * a.area_m2;
        let l = a.length_m;
        let mut rate_c = [0.0; MAX_RATE_TERMS];
        let mut rate_at = [(0, 0); MAX_RATE_TERMS];
        for (j, t) in a.rate_terms.terms().iter().enumerate() {
            let at = t.load.index();
            let scale = if at < 3 {
                half_rho_a * l
            } else {
                half_rho_a * l * l
            };
            rate_c[j] = scale * t.c;
            rate_at[j] = (at as u8, t.rate.index() as u8);
        }
        AeroLanes {
            half_rho_a,
            half_rho_al: half_rho_a * l,
            coeff,
            powers,
            len,
            rate: Vec3(a.rate_moment_n_m_s),
            rate_c,
            rate_at,
            rate_len: a.rate_terms.len,
        }
    }
}

impl<T: Real> AeroLanes<T> {
    /// Lane `i` is `lanes[i]`. Every lane must have the same powers (a
    /// dispersion scales coefficients, never the structure).
    pub(crate) fn from_lanes(lanes: &[AeroLanes<f64>]) -> Self {
        let first = &lanes[0];
        assert!(
            lanes.iter().all(|l| l.powers == first.powers
                && l.len == first.len
                && l.rate_at == first.rate_at
                && l.rate_len == first.rate_len),
            "the airships of a lane group must share their aerodynamic loads' structure"
        );
        let s = |f: &dyn Fn(&AeroLanes<f64>) -> f64| T::from_fn(|i| f(&lanes[i]));
        AeroLanes {
            half_rho_a: s(&|l| l.half_rho_a),
            half_rho_al: s(&|l| l.half_rho_al),
            coeff: lanes::array_from_fn(|k| {
                lanes::array_from_fn(|j| T::from_fn(|i| lanes[i].coeff[k][j]))
            }),
            powers: first.powers,
            len: first.len,
            rate: Vec3(lanes::array_from_fn(|k| T::from_fn(|i| lanes[i].rate.0[k]))),
            rate_c: lanes::array_from_fn(|j| T::from_fn(|i| lanes[i].rate_c[j])),
            rate_at: first.rate_at,
            rate_len: first.rate_len,
        }
    }

    /// The loads at air-relative velocity `v_r` and body rates `w`.
    #[inline]
    pub(crate) fn load(&self, v_r: Vec3<T>, w: Vec3<T>) -> Vec6<T> {
        let WindAxes {
            alpha,
            beta,
            v2,
            speed,
            axes: [x_w, y_w, z_w],
        } = WindAxes::of(v_r);
        let zero = T::zero();
        let mut c = [zero; 6];
        for (k, ck) in c.iter_mut().enumerate() {
            for j in 0..self.len[k] as usize {
                let (pa, pb) = self.powers[k][j];
                *ck += self.coeff[k][j] * powi(alpha, pa) * powi(beta, pb);
            }
        }
        let qa = self.half_rho_a * v2;
        let qal = self.half_rho_al * v2;
        let f_w = Vec3::new(-(qa * c[0]), qa * c[1], -(qa * c[2]));
        let m_w = Vec3::new(qal * c[3], qal * c[4], qal * c[5]) + self.rate.hadamard(w);
        let to_body = |a: Vec3<T>| x_w * a.0[0] + y_w * a.0[1] + z_w * a.0[2];
        let mut out = join(to_body(f_w), to_body(m_w));
        for j in 0..self.rate_len as usize {
            let (at, rate) = self.rate_at[j];
            out[at as usize] += self.rate_c[j] * speed * w.0[rate as usize];
        }
        out
    }
}
