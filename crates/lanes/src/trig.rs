//! `sin`/`cos` of `N` values at once, without branches per lane.
//!
//! fdlibm's minimax kernels for `sin r` and `cos r` on `|r| <= pi/4` (the
//! `cos` kernel with its compensated `1 - r²/2`), evaluated by Estrin's
//! scheme for a short dependency chain. When every value is within
//! `pi/4` (the Euler angles of a run that tracks, nearly always) the
//! kernels apply directly; otherwise the reduction `x = k pi/2 + r` uses
//! fdlibm's three-part Cody-Waite constants (exact products for
//! `|k| < 2^20`) and the quadrant's swap and signs by bit operations. For
//! `|x| <= pi/4` both paths give the same bits (`k = 0`, `r = x`), so a
//! value's result never depends on its neighbours. Values beyond
//! [`SIN_COS_FAST_RANGE`], NaN and infinities take the library's `sin_cos`.

// The constants are fdlibm's, digit for digit as published; they round to
// the same f64s as their shortest forms.
#![allow(clippy::excessive_precision)]

/// `|x|` up to which the polynomial is used, rad; beyond it (never in a run
/// that stays within its bounds) the library's.
pub const SIN_COS_FAST_RANGE: f64 = 1.0e5;

const FRAC_PI_4: f64 = std::f64::consts::FRAC_PI_4;
const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
/// `1.5 * 2^52`: adding and subtracting it rounds to the nearest integer,
/// and leaves that integer in the low mantissa bits.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;
// pi/2 = PIO2_1 + PIO2_2 + PIO2_3 + ..., each with 33 significant bits (fdlibm).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin r, cos r)` for `|r| <= pi/4`.
#[inline(always)]
fn kernel(r: f64) -> (f64, f64) {
    let z = r * r;
    let z2 = z * z;
    let z4 = z2 * z2;
    let sp = (S1 + z * S2) + z2 * (S3 + z * S4) + z4 * (S5 + z * S6);
    let sin = r + (z * r) * sp;
    let cp = (C1 + z * C2) + z2 * (C3 + z * C4) + z4 * (C5 + z * C6);
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let cos = w + (((1.0 - w) - hz) + z2 * cp);
    (sin, cos)
}

/// `(sin x, cos x)` through the reduction to `|r| <= pi/4`.
#[inline(always)]
fn reduced(x: f64) -> (f64, f64) {
    let shifted = x * FRAC_2_PI + ROUND_MAGIC;
    let q = shifted.to_bits();
    let k = shifted - ROUND_MAGIC;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let (sin, cos) = kernel(r);
    // Odd quadrants swap sin and cos; quadrants 2 and 3 negate sin, 1 and 2 cos.
    let swap = 0u64.wrapping_sub(q & 1);
    let (sb, cb) = (sin.to_bits(), cos.to_bits());
    let s = (sb & !swap) | (cb & swap);
    let c = (cb & !swap) | (sb & swap);
    let s_sign = (q & 2) << 62;
    let c_sign = (q.wrapping_add(1) & 2) << 62;
    (f64::from_bits(s ^ s_sign), f64::from_bits(c ^ c_sign))
}

/// `(sin x, cos x)` lane by lane, within an ulp of the correctly rounded
/// values for `|x| <= 100` (2 ulps next to the zeros of `sin` and `cos` up
/// to [`SIN_COS_FAST_RANGE`]); the library's beyond.
///
/// ```
/// let (s, c) = lanes::sin_cos([0.5, -3.0]);
/// assert!((s[0] - 0.5f64.sin()).abs() <= f64::EPSILON * 0.5);
/// assert!((c[1] - (-3.0f64).cos()).abs() <= f64::EPSILON);
/// ```
#[inline(always)]
pub fn sin_cos<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    let mut s = [0.0; N];
    let mut c = [0.0; N];
    let mut small = true;
    for xi in x {
        small &= xi.abs() <= FRAC_PI_4;
    }
    if small {
        for i in 0..N {
            (s[i], c[i]) = kernel(x[i]);
        }
        return (s, c);
    }
    sin_cos_reduced(x)
}

/// [`sin_cos`] for values beyond `pi/4`: out of line, so the common path
/// stays short in the loops it is inlined into.
#[inline(never)]
fn sin_cos_reduced<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    let mut s = [0.0; N];
    let mut c = [0.0; N];
    for i in 0..N {
        (s[i], c[i]) = reduced(x[i]);
    }
    let mut slow = false;
    for xi in x {
        slow |= !in_fast_range(xi);
    }
    if slow {
        library_lanes(&x, &mut s, &mut c);
    }
    (s, c)
}

/// Within the polynomial's range (false for NaN and infinities).
#[inline(always)]
fn in_fast_range(x: f64) -> bool {
    x.abs() <= SIN_COS_FAST_RANGE
}

#[cold]
#[inline(never)]
fn library_lanes(x: &[f64], s: &mut [f64], c: &mut [f64]) {
    for i in 0..x.len() {
        if !in_fast_range(x[i]) {
            (s[i], c[i]) = x[i].sin_cos();
        }
    }
}
