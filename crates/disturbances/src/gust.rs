//! Dryden turbulence (MIL-F-8785C) realised as a seeded spectral sum.
//!
//! Each gust axis `i` is `v_i(t) = sum_k a_i cos(omega_ik t + phi_ik)`: the
//! one-sided Dryden spectrum `Phi_i` is split into `N` bins of equal power
//! `sigma_i^2 / N`, component `k` sits at the frequency where the spectrum's
//! cumulative power is `(k + 1/2) / N`, and its amplitude is
//! `a_i = sqrt(2 sigma_i^2 / N)`, i.e. `sqrt(2 Phi(omega_k) d omega_k)` with the
//! bin integral done exactly. The phases are uniform on `[0, 2 pi)`, drawn
//! once from a seeded [`rand_pcg::Pcg64Mcg`]. The time-average variance of
//! the realisation is therefore exactly `sum a_i^2 / 2 = sigma_i^2`, and its
//! ensemble over seeds is (near) Gaussian with the Dryden spectrum.

use airship_model::Vec3;
use serde::{Deserialize, Serialize};

use crate::seed::{DOMAIN_GUST, derive_rng, unit_f64};

/// The three Dryden gust axes. The gust is written in "gust axes":
/// longitudinal along the azimuth of the mean wind, lateral horizontal to its
/// right, vertical down (for azimuth 0 these are north, east, down).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum DrydenAxis {
    /// Along the mean wind: `Phi_u`.
    Longitudinal,
    /// Horizontal, across the mean wind: `Phi_v`.
    Lateral,
    /// Vertical (down): `Phi_w`, the same form as the lateral one.
    Vertical,
}

impl DrydenAxis {
    /// The axes in array order (`sigma_m_s[0]` is longitudinal, ...).
    pub const ALL: [DrydenAxis; 3] = [
        DrydenAxis::Longitudinal,
        DrydenAxis::Lateral,
        DrydenAxis::Vertical,
    ];

    /// Position in [`DrydenAxis::ALL`] and in the gust's arrays.
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// The one-sided Dryden velocity spectrum (MIL-F-8785C) in temporal
/// frequency `omega` (rad/s, `omega >= 0`), in (m/s)² / (rad/s):
///
/// - longitudinal: `Phi_u = sigma² (2 L / (pi V)) / (1 + (L omega / V)²)`
/// - lateral and vertical:
///   `Phi = sigma² (L / (pi V)) (1 + 3 (L omega / V)²) / (1 + (L omega / V)²)²`
///
/// with intensity `sigma` (m/s), length scale `L` (m) and airspeed `V` (m/s).
/// Each integrates to `sigma²` over `[0, inf)`.
pub fn dryden_psd(
    axis: DrydenAxis,
    sigma_m_s: f64,
    length_scale_m: f64,
    airspeed_m_s: f64,
    omega_rad_s: f64,
) -> f64 {
    let x = length_scale_m * omega_rad_s / airspeed_m_s;
    let s2 = sigma_m_s * sigma_m_s;
    let base = length_scale_m / (std::f64::consts::PI * airspeed_m_s);
    match axis {
        DrydenAxis::Longitudinal => s2 * 2.0 * base / (1.0 + x * x),
        DrydenAxis::Lateral | DrydenAxis::Vertical => {
            let d = 1.0 + x * x;
            s2 * base * (1.0 + 3.0 * x * x) / (d * d)
        }
    }
}

/// The fraction of a Dryden spectrum's power below `omega`, as a function of
/// `theta = atan(L omega / V)`:
/// longitudinal `2 theta / pi`, lateral/vertical `(2 theta - sin(2 theta)/2) / pi`.
fn cdf_theta(axis: DrydenAxis, theta: f64) -> f64 {
    use std::f64::consts::PI;
    match axis {
        DrydenAxis::Longitudinal => 2.0 * theta / PI,
        DrydenAxis::Lateral | DrydenAxis::Vertical => {
            (2.0 * theta - 0.5 * (2.0 * theta).sin()) / PI
        }
    }
}

/// The frequency (rad/s) below which a fraction `p` in (0, 1) of the power
/// lies. Closed form for the longitudinal spectrum; bisection on
/// `theta in [0, pi/2]` (the CDF is strictly increasing there) otherwise.
fn quantile_omega(axis: DrydenAxis, length_scale_m: f64, airspeed_m_s: f64, p: f64) -> f64 {
    use std::f64::consts::FRAC_PI_2;
    let theta = match axis {
        DrydenAxis::Longitudinal => FRAC_PI_2 * p,
        DrydenAxis::Lateral | DrydenAxis::Vertical => {
            let (mut lo, mut hi) = (0.0_f64, FRAC_PI_2);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if cdf_theta(axis, mid) < p {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            0.5 * (lo + hi)
        }
    };
    airspeed_m_s / length_scale_m * theta.tan()
}

/// A built Dryden gust: the frequency and phase tables of the spectral sum,
/// and the force it exerts. Immutable after construction, so evaluating it
/// at any time, in any order, from any thread gives the same value.
#[derive(Clone, Debug, PartialEq)]
pub struct GustField {
    sigma_m_s: [f64; 3],
    length_scale_m: [f64; 3],
    airspeed_m_s: f64,
    n_components: usize,
    /// `sqrt(2 / N) sigma_i`, m/s.
    amplitude_m_s: [f64; 3],
    /// `omega_ik`, axis-major (`3 N` entries), rad/s.
    omega_rad_s: Vec<f64>,
    /// `phi_ik`, axis-major, rad.
    phase_rad: Vec<f64>,
    force_per_m_s: [f64; 3],
    /// `cos`, `sin` of the mean-wind azimuth.
    cos_az: f64,
    sin_az: f64,
}

impl GustField {
    /// Builds the tables. The arguments must already be validated (the
    /// [`crate::DisturbanceModel::build`] path does that).
    ///
    /// Phases are drawn axis by axis, `N` per axis, from the stream of
    /// `seed`, whatever the intensities: setting one `sigma` to zero switches
    /// that axis off without changing the other two realisations.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        sigma_m_s: [f64; 3],
        length_scale_m: [f64; 3],
        airspeed_m_s: f64,
        n_components: usize,
        seed: u64,
        force_per_m_s: [f64; 3],
        azimuth_rad: f64,
    ) -> Self {
        let n = n_components;
        let mut rng = derive_rng(seed, DOMAIN_GUST, 0);
        let mut omega_rad_s = Vec::with_capacity(3 * n);
        let mut phase_rad = Vec::with_capacity(3 * n);
        let mut amplitude_m_s = [0.0; 3];
        for axis in DrydenAxis::ALL {
            let i = axis.index();
            amplitude_m_s[i] = sigma_m_s[i] * (2.0 / n as f64).sqrt();
            for k in 0..n {
                let p = (k as f64 + 0.5) / n as f64;
                omega_rad_s.push(quantile_omega(axis, length_scale_m[i], airspeed_m_s, p));
                phase_rad.push(std::f64::consts::TAU * unit_f64(&mut rng));
            }
        }
        let (sin_az, cos_az) = azimuth_rad.sin_cos();
        GustField {
            sigma_m_s,
            length_scale_m,
            airspeed_m_s,
            n_components: n,
            amplitude_m_s,
            omega_rad_s,
            phase_rad,
            force_per_m_s,
            cos_az,
            sin_az,
        }
    }

    /// Number of sinusoids per axis.
    pub fn n_components(&self) -> usize {
        self.n_components
    }

    /// The component frequencies of one axis, ascending, rad/s.
    pub fn frequencies_rad_s(&self, axis: DrydenAxis) -> &[f64] {
        let i = axis.index() * self.n_components;
        &self.omega_rad_s[i..i + self.n_components]
    }

    /// The component phases of one axis, rad in `[0, 2 pi)`.
    pub fn phases_rad(&self, axis: DrydenAxis) -> &[f64] {
        let i = axis.index() * self.n_components;
        &self.phase_rad[i..i + self.n_components]
    }

    /// The (common) component amplitude of one axis, m/s.
    pub fn amplitude_m_s(&self, axis: DrydenAxis) -> f64 {
        self.amplitude_m_s[axis.index()]
    }

    /// The variance of the realisation per axis, `sum_k a_ik² / 2`, (m/s)²:
    /// `sigma_i²` up to rounding.
    pub fn variance_m2_s2(&self) -> [f64; 3] {
        let n = self.n_components as f64;
        self.amplitude_m_s.map(|a| 0.5 * a * a * n)
    }

    /// The target spectrum of one axis at `omega_rad_s` (see [`dryden_psd`]).
    pub fn psd(&self, axis: DrydenAxis, omega_rad_s: f64) -> f64 {
        let i = axis.index();
        dryden_psd(
            axis,
            self.sigma_m_s[i],
            self.length_scale_m[i],
            self.airspeed_m_s,
            omega_rad_s,
        )
    }

    /// Gust velocity in gust axes `[longitudinal, lateral, vertical]`, m/s.
    ///
    /// The cosines are the crate's own (`+` and `*` only, a few ulp from
    /// libm's), so evaluating the sum does not depend on the system libm.
    #[inline]
    pub fn velocity_m_s(&self, time_s: f64) -> [f64; 3] {
        let n = self.n_components;
        let mut v = [0.0; 3];
        for (i, vi) in v.iter_mut().enumerate() {
            let a = self.amplitude_m_s[i];
            if a == 0.0 {
                continue;
            }
            let om = &self.omega_rad_s[i * n..(i + 1) * n];
            let ph = &self.phase_rad[i * n..(i + 1) * n];
            *vi = a * cos_sum(om, ph, time_s);
        }
        v
    }

    /// The gust velocity in the earth (NED) frame, m/s: gust axes turned
    /// about the down axis by the azimuth (the wind of a `DrydenWind`).
    #[inline]
    pub fn velocity_earth_m_s(&self, time_s: f64) -> Vec3 {
        self.to_earth(self.velocity_m_s(time_s))
    }

    /// The time derivative of [`GustField::velocity_earth_m_s`], m/s²:
    /// `-a_i sum_k omega_ik sin(omega_ik t + phi_ik)` per gust axis, written
    /// `a_i sum_k omega_ik cos(omega_ik t + phi_ik + pi/2)` with the same
    /// portable cosine.
    #[inline]
    pub fn acceleration_earth_m_s2(&self, time_s: f64) -> Vec3 {
        let n = self.n_components;
        let mut a = [0.0; 3];
        for (i, ai) in a.iter_mut().enumerate() {
            let amp = self.amplitude_m_s[i];
            if amp == 0.0 {
                continue;
            }
            let om = &self.omega_rad_s[i * n..(i + 1) * n];
            let ph = &self.phase_rad[i * n..(i + 1) * n];
            let mut acc = 0.0;
            for (o, p) in om.iter().zip(ph) {
                acc += o * cos_portable(o * time_s + p + std::f64::consts::FRAC_PI_2);
            }
            *ai = amp * acc;
        }
        self.to_earth(a)
    }

    #[inline(always)]
    fn to_earth(&self, v: [f64; 3]) -> Vec3 {
        Vec3::new(
            self.cos_az * v[0] - self.sin_az * v[1],
            self.sin_az * v[0] + self.cos_az * v[1],
            v[2],
        )
    }

    /// The gust force in the earth (NED) frame, N: the gain times the gust
    /// velocity in gust axes, turned about the down axis by the azimuth.
    #[inline]
    pub fn force_earth_n(&self, time_s: f64) -> Vec3 {
        let v = self.velocity_m_s(time_s);
        let f = [
            self.force_per_m_s[0] * v[0],
            self.force_per_m_s[1] * v[1],
            self.force_per_m_s[2] * v[2],
        ];
        Vec3::new(
            self.cos_az * f[0] - self.sin_az * f[1],
            self.sin_az * f[0] + self.cos_az * f[1],
            f[2],
        )
    }
}

/// Dryden turbulence as a wind: the spectral sum of a [`GustField`]
/// sampled at knots `t_i = i h` (velocity and its derivative, exact) and
/// joined by cubic Hermite interpolation, so that its velocity is `C^1` and
/// its acceleration is the derivative of its velocity.
///
/// The knots are a pure function of their index, so a table of them
/// ([`WindField::tabulate`]) is a cache: a tabulated field gives the bits
/// of an untabulated one, at a cost per call independent of the number of
/// sinusoids (one cubic per call instead of `6 N` cosines; the run loop
/// asks at two new times per step). Every [`WindField::ANCHOR_KNOTS`]-th
/// knot is the spectral sum itself; the knots between advance each
/// sinusoid from its anchor by the rotation `e^{i omega h}` (6 flops
/// instead of a cosine: a table is built about 6x faster), which drifts
/// by a few ulp over the block. The spacing is `h = 0.25 / omega_max`
/// within `[1 ms, 0.1 s]`, where `omega_max` is the fastest component:
/// the interpolation error of a component is about `(omega h)^4 / 384`,
/// 1e-5 of its amplitude, up to `omega = 250 rad/s`. Faster components
/// (many sinusoids on a short length scale: Dryden's top power bin grows
/// with their number) are smoothed rather than tabulated at ever finer
/// steps, which bounds the table at 96 bytes per millisecond of horizon.
/// The Dryden spectra fall as `omega^-2`, so the wind's acceleration grows
/// with the number of sinusoids instead of converging: a few dozen is the
/// physical choice, as a hull averages out gusts shorter than itself.
#[derive(Clone, PartialEq)]
pub struct WindField {
    gust: GustField,
    knot_dt_s: f64,
    inv_knot_dt: f64,
    /// Per sinusoid (the gust's layout), `(cos, sin)` of `omega h`.
    rotation: Vec<(f64, f64)>,
    /// Intervals `[t_i, t_i+1]` for `i` in `0..len`: per axis the cubic's
    /// coefficients in `s = t / h - i` ([`WindField::cubic`]).
    table: Option<std::sync::Arc<[[f64; 12]]>>,
}

impl std::fmt::Debug for WindField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WindField")
            .field("gust", &self.gust)
            .field("knot_dt_s", &self.knot_dt_s)
            .field("tabulated_intervals", &self.tabulated_intervals())
            .finish()
    }
}

impl WindField {
    /// The wind of `gust`'s velocity (its force gains are not used).
    pub(crate) fn new(gust: GustField) -> Self {
        let omega_max = DrydenAxis::ALL
            .iter()
            .filter(|&&a| gust.amplitude_m_s(a) > 0.0)
            .flat_map(|&a| gust.frequencies_rad_s(a).iter().copied())
            .fold(0.0_f64, f64::max);
        let knot_dt_s = if omega_max > 0.0 {
            (0.25 / omega_max).clamp(1e-3, 0.1)
        } else {
            0.1
        };
        let rotation = gust
            .omega_rad_s
            .iter()
            .map(|o| {
                let (s, c) = sin_cos_portable(o * knot_dt_s);
                (c, s)
            })
            .collect();
        WindField {
            gust,
            knot_dt_s,
            inv_knot_dt: 1.0 / knot_dt_s,
            rotation,
            table: None,
        }
    }

    /// The spectral sum it samples.
    pub fn gust(&self) -> &GustField {
        &self.gust
    }

    /// The knot spacing `h`, s.
    pub fn knot_dt_s(&self) -> f64 {
        self.knot_dt_s
    }

    /// How many intervals [`WindField::tabulate`] kept (0 before).
    pub fn tabulated_intervals(&self) -> usize {
        self.table.as_ref().map_or(0, |t| t.len())
    }

    /// The most intervals a table keeps (96 MiB): a longer horizon
    /// computes the rest on the fly, with the same bits.
    pub const MAX_TABULATED_INTERVALS: usize = 1 << 20;

    /// Computes and keeps the intervals that cover `[0, t_end_s]` (one
    /// allocation, `96 t_end_s / h` bytes, at most
    /// [`WindField::MAX_TABULATED_INTERVALS`]); later calls beyond them
    /// compute theirs on the fly, with the same bits.
    pub fn tabulate(&mut self, t_end_s: f64) {
        let wanted = (t_end_s.max(0.0) * self.inv_knot_dt).ceil() + 1.0;
        let n = wanted.min(Self::MAX_TABULATED_INTERVALS as f64) as u64;
        // Every sinusoid's `(cos, sin)` at the current knot, advanced knot
        // by knot as `knot` advances them from their anchor.
        let mut phasors = vec![(1.0, 0.0); self.rotation.len()];
        self.anchor(0, &mut phasors);
        let mut right = self.knot_of(|k| phasors[k]);
        // Collected straight into the shared slice (no copy of the table).
        let table: std::sync::Arc<[[f64; 12]]> = (0..n)
            .map(|i| {
                let left = right;
                let next = i + 1;
                if next % Self::ANCHOR_KNOTS == 0 {
                    self.anchor(next, &mut phasors);
                } else {
                    for (z, r) in phasors.iter_mut().zip(&self.rotation) {
                        *z = rotate(*z, *r);
                    }
                }
                right = self.knot_of(|k| phasors[k]);
                self.cubic(&left, &right)
            })
            .collect();
        self.table = Some(table);
    }

    /// Knots between exact anchors: every `ANCHOR_KNOTS`-th knot is the
    /// spectral sum, the others its sinusoids rotated from there.
    pub const ANCHOR_KNOTS: u64 = 32;

    /// The sinusoids' `(cos, sin)` of their phase at knot `i`, exactly.
    fn anchor(&self, i: u64, phasors: &mut [(f64, f64)]) {
        let t = i as f64 * self.knot_dt_s;
        let g = &self.gust;
        for ((z, o), p) in phasors.iter_mut().zip(&g.omega_rad_s).zip(&g.phase_rad) {
            let (s, c) = sin_cos_portable(o * t + p);
            *z = (c, s);
        }
    }

    /// Knot `i` computed alone: each sinusoid from its anchor, rotated as
    /// [`WindField::tabulate`] rotates it (so the bits are the table's).
    fn knot(&self, i: u64) -> [f64; 6] {
        let anchor = i - i % Self::ANCHOR_KNOTS;
        let t = anchor as f64 * self.knot_dt_s;
        let g = &self.gust;
        self.knot_of(|k| {
            let (s, c) = sin_cos_portable(g.omega_rad_s[k] * t + g.phase_rad[k]);
            let mut z = (c, s);
            for _ in anchor..i {
                z = rotate(z, self.rotation[k]);
            }
            z
        })
    }

    /// The knot (earth-frame velocity and acceleration) of the sinusoids'
    /// `(cos, sin)` given by `phasor(k)`: per gust axis `a_i sum cos` and
    /// `-a_i sum omega sin`, summed in `cos_sum`'s order (so an anchor's
    /// velocity is the spectral sum's bits).
    #[inline]
    fn knot_of(&self, phasor: impl Fn(usize) -> (f64, f64)) -> [f64; 6] {
        let g = &self.gust;
        let n = g.n_components;
        let (mut v, mut a) = ([0.0; 3], [0.0; 3]);
        for i in 0..3 {
            let amp = g.amplitude_m_s[i];
            if amp == 0.0 {
                continue;
            }
            let (c, s) = pair_sum(n, |k| {
                let (c, s) = phasor(i * n + k);
                (c, -g.omega_rad_s[i * n + k] * s)
            });
            v[i] = amp * c;
            a[i] = amp * s;
        }
        let (v, a) = (g.to_earth(v), g.to_earth(a));
        [v.0[0], v.0[1], v.0[2], a.0[0], a.0[1], a.0[2]]
    }

    /// The Hermite cubic between two knots, per axis `[c0, c1, c2, c3]`
    /// with `v(s) = c0 + c1 s + c2 s² + c3 s³`:
    /// `c0 = v0`, `c1 = h a0`, `c2 = 3 (v1 - v0) - h (2 a0 + a1)`,
    /// `c3 = 2 (v0 - v1) + h (a0 + a1)`.
    #[inline]
    fn cubic(&self, k0: &[f64; 6], k1: &[f64; 6]) -> [f64; 12] {
        let h = self.knot_dt_s;
        let mut c = [0.0; 12];
        for j in 0..3 {
            let (v0, a0, v1, a1) = (k0[j], k0[3 + j], k1[j], k1[3 + j]);
            c[4 * j] = v0;
            c[4 * j + 1] = h * a0;
            c[4 * j + 2] = 3.0 * (v1 - v0) - h * (2.0 * a0 + a1);
            c[4 * j + 3] = 2.0 * (v0 - v1) + h * (a0 + a1);
        }
        c
    }

    /// Interval `i`'s cubic, from the table or computed.
    #[inline(always)]
    fn interval(&self, i: u64) -> [f64; 12] {
        match self.table.as_ref().and_then(|t| t.get(i as usize)) {
            Some(c) => *c,
            None => self.cubic(&self.knot(i), &self.knot(i + 1)),
        }
    }

    /// Wind velocity (m/s) and acceleration (m/s²) in the earth frame at
    /// `time_s >= 0`.
    #[inline]
    pub fn at(&self, time_s: f64) -> (Vec3, Vec3) {
        let x = time_s.max(0.0) * self.inv_knot_dt;
        // x >= 0, so truncation is the floor (and needs no libm call
        // where SSE4.1's round is not assumed).
        let i = x as u64;
        let s = x - i as f64;
        let c = self.interval(i);
        let mut v = [0.0; 3];
        let mut a = [0.0; 3];
        for j in 0..3 {
            let [c0, c1, c2, c3] = [c[4 * j], c[4 * j + 1], c[4 * j + 2], c[4 * j + 3]];
            v[j] = c0 + s * (c1 + s * (c2 + s * c3));
            a[j] = (c1 + s * (2.0 * c2 + s * (3.0 * c3))) * self.inv_knot_dt;
        }
        (Vec3(v), Vec3(a))
    }
}

/// `sum_k cos(omega_k t + phi_k)`, four independent partial sums (a fixed,
/// deterministic order that lets the compiler vectorise the cosines).
#[inline]
fn cos_sum(omega: &[f64], phase: &[f64], t: f64) -> f64 {
    let mut acc = [0.0; 4];
    let (oc, ot) = omega.split_at(omega.len() / 4 * 4);
    let (pc, pt) = phase.split_at(oc.len());
    for (o4, p4) in oc.chunks_exact(4).zip(pc.chunks_exact(4)) {
        for j in 0..4 {
            acc[j] += cos_portable(o4[j] * t + p4[j]);
        }
    }
    let mut tail = 0.0;
    for (o, p) in ot.iter().zip(pt) {
        tail += cos_portable(o * t + p);
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + tail
}

/// `z` turned by `r`, both `(cos, sin)`: the complex product.
#[inline(always)]
fn rotate((c, s): (f64, f64), (rc, rs): (f64, f64)) -> (f64, f64) {
    (c * rc - s * rs, s * rc + c * rs)
}

/// `(sum_k f(k).0, sum_k f(k).1)` for `k` in `0..n`, each in `cos_sum`'s
/// order (four partial sums over whole chunks of four, then the tail).
#[inline(always)]
fn pair_sum(n: usize, mut f: impl FnMut(usize) -> (f64, f64)) -> (f64, f64) {
    let (mut acc0, mut acc1) = ([0.0; 4], [0.0; 4]);
    let whole = n / 4 * 4;
    for k0 in (0..whole).step_by(4) {
        for j in 0..4 {
            let (x, y) = f(k0 + j);
            acc0[j] += x;
            acc1[j] += y;
        }
    }
    let (mut tail0, mut tail1) = (0.0, 0.0);
    for k in whole..n {
        let (x, y) = f(k);
        tail0 += x;
        tail1 += y;
    }
    (
        ((acc0[0] + acc0[1]) + (acc0[2] + acc0[3])) + tail0,
        ((acc1[0] + acc1[1]) + (acc1[2] + acc1[3])) + tail1,
    )
}

/// `cos(x)`: [`sin_cos_portable`]'s cosine.
#[inline(always)]
pub(crate) fn cos_portable(x: f64) -> f64 {
    sin_cos_portable(x).1
}

/// `(sin x, cos x)` from `+`, `*` and one float-to-integer trick only, so it gives
/// the same bits on every IEEE-754 platform and vectorises.
///
/// Cody-Waite reduction `x = q pi/2 + r` with `|r| <= pi/4` (three-part
/// `pi/2` from fdlibm), then fdlibm's minimax kernels for `sin r` and `cos r`
/// and a quadrant select. Error within a few ulp of the result for
/// `|x| <= 2^20 pi/2` (about 1.6e6 rad); beyond that the reduction's error
/// grows like `ulp(x)`, no worse than the rounding already in `x = omega t + phi`.
/// Not for `|x| >= 2^51` (never met: `x` is a phase of a gust component).
#[inline(always)]
pub(crate) fn sin_cos_portable(x: f64) -> (f64, f64) {
    const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
    // fdlibm's pio2_1, pio2_2, pio2_2t (33 + 33 + 53 bits of pi/2).
    const PIO2_1: f64 = 1.570_796_326_734_125_6;
    const PIO2_2: f64 = 6.077_100_506_303_966e-11;
    const PIO2_2T: f64 = 2.022_266_248_795_950_6e-21;
    // 1.5 * 2^52: adding it rounds to the nearest integer (ties to even).
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    const S: [f64; 6] = [
        -1.666_666_666_666_663_2e-1,
        8.333_333_333_322_49e-3,
        -1.984_126_982_985_795e-4,
        2.755_731_370_707_006_8e-6,
        -2.505_076_025_340_686_3e-8,
        1.589_690_995_211_55e-10,
    ];
    const C: [f64; 6] = [
        4.166_666_666_666_66e-2,
        -1.388_888_888_887_411e-3,
        2.480_158_728_947_673e-5,
        -2.755_731_435_139_066_3e-7,
        2.087_572_321_298_175e-9,
        -1.135_964_755_778_819_5e-11,
    ];
    let shifted = x * TWO_OVER_PI + SHIFTER;
    let quadrant = shifted.to_bits() & 3;
    let q = shifted - SHIFTER;
    let r = ((x - q * PIO2_1) - q * PIO2_2) - q * PIO2_2T;
    let z = r * r;
    let sin_r = r + r * z * (S[0] + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5])))));
    let cos_r = 1.0 - 0.5 * z
        + z * z * (C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5])))));
    // cos(q pi/2 + r) = cos r, -sin r, -cos r, sin r and
    // sin(q pi/2 + r) = sin r, cos r, -sin r, -cos r for q mod 4 = 0, 1, 2, 3:
    // bitwise selects and sign flips (branch-free, so it vectorises).
    let odd = (quadrant & 1).wrapping_neg();
    let c = (cos_r.to_bits() & !odd) | (sin_r.to_bits() & odd);
    let s = (sin_r.to_bits() & !odd) | (cos_r.to_bits() & odd);
    let flip_c = ((quadrant + 1) & 2) << 62;
    let flip_s = (quadrant & 2) << 62;
    (f64::from_bits(s ^ flip_s), f64::from_bits(c ^ flip_c))
}

#[cfg(test)]
mod tests {
    use super::{GustField, WindField, cos_portable, sin_cos_portable};

    #[test]
    fn sin_portable_matches_std() {
        let mut worst = 0.0_f64;
        let mut x = -2.0e6_f64;
        while x < 2.0e6 {
            let (s, c) = sin_cos_portable(x);
            worst = worst.max((s - x.sin()).abs());
            assert_eq!(c.to_bits(), cos_portable(x).to_bits());
            x += 0.618_033_988_7 * 3.7;
        }
        for k in -1000..1000 {
            let x = k as f64 * std::f64::consts::FRAC_PI_4;
            worst = worst.max((sin_cos_portable(x).0 - x.sin()).abs());
        }
        assert!(worst < 5e-16, "worst abs error {worst:e}");
    }

    #[test]
    fn rotated_knots_are_the_spectral_sum_to_rounding() {
        // Fast components (short length scale), where a rotation's error
        // would show first; over several anchor blocks and far in time.
        let gust = GustField::new([1.0, 0.8, 0.5], [5.0, 5.0, 2.0], 10.0, 48, 3, [0.0; 3], 0.4);
        let w = WindField::new(gust);
        let h = w.knot_dt_s();
        let omega_max = w.gust.omega_rad_s.iter().fold(0.0_f64, |m, &o| m.max(o));
        let blocks = 5 * WindField::ANCHOR_KNOTS;
        for i in (0..blocks).chain(3_000_000..3_000_000 + blocks) {
            let k = w.knot(i);
            let t = i as f64 * h;
            let (v, a) = (
                w.gust.velocity_earth_m_s(t),
                w.gust.acceleration_earth_m_s2(t),
            );
            // Far in time both sides carry the rounding of the phase
            // `omega t + phi` itself (an ulp of it per sinusoid).
            let phase_ulp = (omega_max * t).max(1.0) * f64::EPSILON;
            let tol = 1e-13 + 3.0 * 48.0 * phase_ulp;
            for j in 0..3 {
                assert!((k[j] - v.0[j]).abs() < tol, "knot {i}: {k:?} vs {v:?}");
                assert!(
                    (k[3 + j] - a.0[j]).abs() < tol * omega_max,
                    "knot {i}: {k:?} vs {a:?}"
                );
            }
        }
        // An anchor's velocity is the spectral sum's bits.
        let v = w.gust.velocity_earth_m_s(0.0);
        assert_eq!(w.knot(0)[..3], v.0[..]);
    }

    #[test]
    fn cos_portable_matches_std() {
        let mut worst = 0.0_f64;
        let mut x = -2.0e6_f64;
        while x < 2.0e6 {
            let e = (cos_portable(x) - x.cos()).abs();
            worst = worst.max(e);
            x += 0.618_033_988_7 * 3.7;
        }
        for k in -1000..1000 {
            let x = k as f64 * std::f64::consts::FRAC_PI_4;
            worst = worst.max((cos_portable(x) - x.cos()).abs());
        }
        assert!(worst < 5e-16, "worst abs error {worst:e}");
    }
}
