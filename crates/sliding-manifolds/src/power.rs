//! Signed fractional powers with the odd-root reading of SPEC 1.

use lanes::{Mask, Real};

use crate::ManifoldError;

/// `sign(x) |x|^p`, with `sign(0) = 0` so the result is 0 at 0 for every `p`.
///
/// This is the odd-root reading of `x^p` for a negative `x` (SPEC 1): with
/// `p = a/b` and `a`, `b` odd, the real `b`-th root of `x^a` is negative when
/// `x` is. NaN propagates. It is the plain `powf` reading; [`FractionalPower`]
/// is the fast, validated form used on the hot path.
#[inline]
pub fn signed_pow(x: f64, p: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x.abs().powf(p).copysign(x)
    }
}

/// The three powers of one number that the NTSMC law needs, from one root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Powers {
    /// `sign(x) |x|^(a/b)` (the manifold term).
    pub pow: f64,
    /// `|x|^(a/b - 1)` (the Jacobian `∂s/∂e_dot`, even reading, `>= 0`).
    pub pow_minus_one: f64,
    /// `sign(x) |x|^(2 - a/b)` (the equivalent-control term).
    pub pow_two_minus: f64,
}

/// The exponent `a/b` of the NTSM manifold (paper (4)): `a`, `b` positive
/// odd integers with `1 < a/b < 2`.
///
/// `1 < a/b` makes the manifold terminal (finite-time); `a/b < 2` keeps
/// `e_dot^(2 - a/b)` and `|e_dot|^(a/b - 1)` bounded, which is what makes the
/// law nonsingular; odd `a`, `b` give a real odd root of a negative number.
///
/// When `a/b` reduces to denominator 3 (the paper's 5/3 is the only such
/// ratio in `(1, 2)`), every power comes from one cube root (see
/// [`FractionalPower::uses_cbrt`]), about 3x faster than `powf`; otherwise
/// `powf` is used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FractionalPower {
    a: u32,
    b: u32,
    /// `a/b`.
    p: f64,
    /// `(a - b)/b`, exact to rounding (not `p - 1`).
    p_minus_one: f64,
    /// `(2b - a)/b`.
    two_minus_p: f64,
    /// `a/b` reduces to `5/3`: use the cube root.
    cbrt_path: bool,
}

/// Bit pattern of the smallest positive normal `f64`.
const MIN_NORMAL_BITS: u64 = 0x0010_0000_0000_0000;
/// Bit pattern of `+inf`.
const INF_BITS: u64 = 0x7ff0_0000_0000_0000;
/// `bits(a^(-1/3)) ~ 1364·2^52 - bits(a)/3` (the exponent field divided by
/// -3, re-biased); the offset `0.0662·2^52` minimises the guess's largest
/// relative error, 3.4 %.
const INV_CBRT_MAGIC: u64 = 0x553e_f0d8_44d0_13aa;

/// Whether [`fast_parts`] handles `|x|` (bits `bits`): zero or normal.
#[inline(always)]
fn fast_ok(bits: u64) -> bool {
    bits == 0 || bits.wrapping_sub(MIN_NORMAL_BITS) < INF_BITS - MIN_NORMAL_BITS
}

/// `(a^(2/3), a^(1/3))` for `a = |x|` zero or normal, without `cbrt` or
/// division.
///
/// It refines a bit-level guess of `w = a^(-1/3)` with two steps of
/// `w <- w (1 - r)^(-1/3)`, `r = 1 - a w³`, the binomial series cut after
/// `r³` (each step takes the error `e` to about `0.14 (3e)⁴`:
/// 3.4 % -> 2e-5 -> 1e-18), then `a^(2/3) = a w` and `a^(1/3) = a w²`
/// (`a = 0` refines `w` for 1 instead and gives exact zeros). Relative error
/// against libm's `cbrt` below `3·2^-52` (tested); about 3.5 ns per value
/// in the six-wide loop against about 11 ns for libm's `cbrt` or `powf`,
/// with no division and no branch.
#[inline(always)]
fn fast_parts(a: f64) -> (f64, f64) {
    let seed = if a == 0.0 { 1.0 } else { a };
    let mut w = f64::from_bits(INV_CBRT_MAGIC - seed.to_bits() / 3);
    for _ in 0..2 {
        let r = 1.0 - seed * (w * w * w);
        w += w * (r * (1.0 / 3.0 + r * (2.0 / 9.0 + r * (14.0 / 81.0))));
    }
    let a23 = a * w;
    (a23, a23 * w)
}

/// `(|x|^(2/3), |x|^(1/3))`: [`fast_parts`], or libm for subnormals,
/// infinities and NaN.
/// [`fast_ok`] lane by lane, by comparisons: `a` (`= |x|`) is zero or a
/// finite normal number.
#[inline(always)]
fn fast_ok_lanes<T: Real>(a: T) -> T::Mask {
    a.le(T::zero()) | (!a.lt(T::splat(f64::MIN_POSITIVE)) & a.le(T::splat(f64::MAX)))
}

/// [`fast_parts`] lane by lane: the bit-level first guess per lane, then the
/// same two Newton steps on every lane at once.
#[inline(always)]
fn fast_parts_lanes<T: Real>(a: T) -> (T, T) {
    let seed = T::select(a.le(T::zero()), T::splat(1.0), a);
    let mut w = seed.map(|s| f64::from_bits(INV_CBRT_MAGIC - s.to_bits() / 3));
    for _ in 0..2 {
        let r = T::splat(1.0) - seed * (w * w * w);
        let p = r * (14.0 / 81.0) + 2.0 / 9.0;
        let p = r * p + 1.0 / 3.0;
        w += w * (r * p);
    }
    let a23 = a * w;
    (a23, a23 * w)
}

#[inline(always)]
fn cube_root_parts(x: f64) -> (f64, f64) {
    let a = x.abs();
    if fast_ok(a.to_bits()) {
        fast_parts(a)
    } else {
        cube_root_parts_libm(a)
    }
}

#[cold]
#[inline(never)]
fn cube_root_parts_libm(a: f64) -> (f64, f64) {
    let r = a.cbrt();
    (r * r, r)
}

/// Six signed powers at once, as three vectors `[pow, pow_minus_one,
/// pow_two_minus]`: see [`FractionalPower::powers`].
pub(crate) type Powers6<T = f64> = [[T; 6]; 3];

fn gcd(mut x: u32, mut y: u32) -> u32 {
    while y != 0 {
        (x, y) = (y, x % y);
    }
    x
}

impl FractionalPower {
    /// Validates `a`, `b` (positive, odd, `1 < a/b < 2`); an error names
    /// `a`, `b` or `a/b`.
    pub fn new(a: u32, b: u32) -> Result<Self, ManifoldError> {
        let odd = |field, v: u32| {
            if v % 2 == 1 {
                Ok(())
            } else {
                Err(ManifoldError::InvalidParam {
                    field,
                    value: f64::from(v),
                    reason: "must be a positive odd integer",
                })
            }
        };
        odd("a", a)?;
        odd("b", b)?;
        // Integer comparison of b < a < 2b: exact, no rounding at the edges.
        if !(b < a && u64::from(a) < 2 * u64::from(b)) {
            return Err(ManifoldError::InvalidParam {
                field: "a/b",
                value: f64::from(a) / f64::from(b),
                reason: "must satisfy 1 < a/b < 2",
            });
        }
        let (af, bf) = (f64::from(a), f64::from(b));
        Ok(Self {
            a,
            b,
            p: af / bf,
            p_minus_one: f64::from(a - b) / bf,
            two_minus_p: (2.0 * bf - af) / bf,
            cbrt_path: b / gcd(a, b) == 3,
        })
    }

    /// The paper's `a/b = 5/3` (SPEC 4.1).
    pub fn paper() -> Self {
        Self::new(5, 3).expect("5/3 is valid")
    }

    /// Numerator `a` as given.
    #[inline]
    pub fn a(&self) -> u32 {
        self.a
    }

    /// Denominator `b` as given.
    #[inline]
    pub fn b(&self) -> u32 {
        self.b
    }

    /// `a/b`.
    #[inline]
    pub fn ratio(&self) -> f64 {
        self.p
    }

    /// Whether the cube-root fast path is used (`a/b` reduces to `5/3`):
    /// `|x|^(2/3)` and `|x|^(1/3)` from one division-free inverse cube root
    /// instead of `powf` (libm's `cbrt` is no faster than `powf` here).
    #[inline]
    pub fn uses_cbrt(&self) -> bool {
        self.cbrt_path
    }

    /// `sign(x) |x|^(a/b)`: the manifold term `e_dot^(a/b)`.
    #[inline]
    pub fn pow(&self, x: f64) -> f64 {
        if self.cbrt_path {
            x * cube_root_parts(x).0
        } else {
            x.abs().powf(self.p).copysign(x)
        }
    }

    /// `|x|^(a/b - 1)` (even numerator `a - b`, so `>= 0`): the diagonal of
    /// `∂s/∂e_dot` up to `(a/b) c`.
    #[inline]
    pub fn pow_minus_one(&self, x: f64) -> f64 {
        if self.cbrt_path {
            cube_root_parts(x).0
        } else {
            x.abs().powf(self.p_minus_one)
        }
    }

    /// `sign(x) |x|^(2 - a/b)` (odd numerator `2b - a`): the equivalent-control
    /// term `e_dot^(2 - a/b)` of the NTSMC law.
    #[inline]
    pub fn pow_two_minus(&self, x: f64) -> f64 {
        if self.cbrt_path {
            cube_root_parts(x).1.copysign(x)
        } else {
            x.abs().powf(self.two_minus_p).copysign(x)
        }
    }

    /// All three powers from one root (the cube root, or one `powf` of
    /// `|x|^(a/b-1)`), for a law that needs all of them. For finite `x` they
    /// agree with the single-power methods to a few ulp.
    #[inline]
    pub fn powers(&self, x: f64) -> Powers {
        if self.cbrt_path {
            let (a23, a13) = cube_root_parts(x);
            Powers {
                pow: x * a23,
                pow_minus_one: a23,
                pow_two_minus: a13.copysign(x),
            }
        } else {
            // |x|^(a/b) = |x| m and |x|^(2-a/b) = |x| / m with m = |x|^(a/b-1);
            // m > 0 whenever x != 0 (a/b - 1 < 1, so no underflow to 0).
            let m = x.abs().powf(self.p_minus_one);
            Powers {
                pow: x * m,
                pow_minus_one: m,
                pow_two_minus: if x == 0.0 { x } else { x / m },
            }
        }
    }

    /// [`FractionalPower::powers`] of six values. The cube-root path checks
    /// once that all six are zero or normal and then runs without branches
    /// (about twice as fast as six scalar calls); unused outputs are
    /// optimised away after inlining.
    #[inline(always)]
    pub(crate) fn powers6<T: Real>(&self, x: &[T; 6]) -> Powers6<T> {
        let mut out = [[T::zero(); 6]; 3];
        if self.cbrt_path
            && x.iter()
                .fold(true, |ok, v| ok & fast_ok_lanes(v.abs()).all())
        {
            for (i, &xi) in x.iter().enumerate() {
                let (a23, a13) = fast_parts_lanes(xi.abs());
                out[0][i] = xi * a23;
                out[1][i] = a23;
                out[2][i] = a13.copysign(xi);
            }
        } else {
            // Lane by lane through the scalar code (which takes the fast
            // path per value where it can, exactly as above).
            for (i, &xi) in x.iter().enumerate() {
                out[0][i] = xi.map(|v| self.powers(v).pow);
                out[1][i] = xi.map(|v| self.powers(v).pow_minus_one);
                out[2][i] = xi.map(|v| self.powers(v).pow_two_minus);
            }
        }
        out
    }
}
