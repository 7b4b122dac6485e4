//! # lanes
//!
//! The number type the per-step physics is written against. [`Real`] is
//! implemented by `f64` (one run) and by [`F64x<N>`] (`N` runs in lock-step,
//! one per lane: a Monte Carlo batch runs `N` samples with every instruction
//! shared). The plant, the control laws and the manifolds are written once,
//! generic over `T: Real`; nothing is duplicated per width.
//!
//! ## Why the results are bit-identical across widths
//! Every operation of [`F64x<N>`] is the IEEE operation of `f64` applied lane
//! by lane, in the same order; Rust never fuses a multiply and an add on its
//! own. `sin`/`cos` are this crate's [`sin_cos`] for both: a branch-free
//! polynomial (fdlibm's kernels, within an ulp of the library) that
//! vectorises, where a library call per lane does not. Used for the three
//! Euler angles of a single run too, as one 4-wide evaluation, it halves
//! their cost there (9 ns against glibc's 20 ns for three). A sample
//! flown alone and the same sample flown in lane 3 of a batch therefore
//! give the same bits. Rare branches (a subnormal norm, a zero switching
//! vector) fall back lane by lane to the scalar code through [`Real::map`],
//! so they agree too.
//!
//! ## Example
//! ```
//! use lanes::{F64x, Real};
//!
//! fn energy<T: Real>(m: T, v: T) -> T {
//!     m * v * v * 0.5
//! }
//! let one = energy(2.0, 3.0);
//! let four = energy(F64x([2.0; 4]), F64x([3.0, 1.0, 0.0, -3.0]));
//! assert_eq!(four.lane(0), one);
//! assert_eq!(four.lane(3), one);
//! ```

mod trig;
mod vector;

/// `[f(0), ..., f(N-1)]` by a plain loop: what the per-step code uses in
/// place of `std::array::from_fn`, whose machinery LLVM stops inlining once
/// the caller is a whole RK4 loop. There, a call per element, compiled
/// outside the loop's AVX2, cost a batch an eighth of its instructions
/// (callgrind).
#[inline(always)]
pub fn array_from_fn<T: Copy + Default, const N: usize>(mut f: impl FnMut(usize) -> T) -> [T; N] {
    let mut out = [T::default(); N];
    for (i, o) in out.iter_mut().enumerate() {
        *o = f(i);
    }
    out
}

pub use trig::{SIN_COS_FAST_RANGE, sin_cos};
pub use vector::{F64x, MaskX};

use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// A lane-wise boolean: `bool` for `f64`, [`MaskX<N>`] for [`F64x<N>`].
pub trait Mask:
    Copy
    + Debug
    + Default
    + PartialEq
    + BitAnd<Output = Self>
    + BitOr<Output = Self>
    + Not<Output = Self>
{
    /// Every lane is true.
    fn all(self) -> bool;
    /// Some lane is true.
    fn any(self) -> bool;
    /// Lane `i`.
    fn lane(self, i: usize) -> bool;
}

/// A real number, or `LANES` of them operated on together.
///
/// Arithmetic with a plain `f64` on the right (`x * 2.0`) applies it to every
/// lane. Write constants on the right: `2.0 * x` does not compile for a
/// generic `T` (the product is the same, IEEE multiplication commutes).
pub trait Real:
    Copy
    + Debug
    + Default
    + PartialEq
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// The lane-wise boolean of comparisons.
    type Mask: Mask;
    /// How many numbers one value holds.
    const LANES: usize;

    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Lane `i` (`i < LANES`).
    fn lane(self, i: usize) -> f64;
    /// A value from its lanes.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Maps every lane through a scalar function: the fallback of rare
    /// branches, so a lane computes what `f64` computes.
    #[inline(always)]
    fn map(self, mut f: impl FnMut(f64) -> f64) -> Self {
        Self::from_fn(|i| f(self.lane(i)))
    }

    /// `sqrt`, lane-wise.
    fn sqrt(self) -> Self;
    /// `|x|`, lane-wise.
    fn abs(self) -> Self;
    /// `f64::max` lane-wise (a NaN lane takes the other operand).
    fn max(self, o: Self) -> Self;
    /// `f64::min` lane-wise.
    fn min(self, o: Self) -> Self;
    /// `f64::copysign` lane-wise: the magnitude of `self`, the sign of `sign`.
    fn copysign(self, sign: Self) -> Self;
    /// `(sin x, cos x)` by [`sin_cos`], lane-wise.
    fn sin_cos(self) -> (Self, Self);
    /// [`Real::sin_cos`] of three values (the Euler angles).
    #[inline(always)]
    fn sin_cos3(x: [Self; 3]) -> ([Self; 3], [Self; 3]) {
        let (s0, c0) = x[0].sin_cos();
        let (s1, c1) = x[1].sin_cos();
        let (s2, c2) = x[2].sin_cos();
        ([s0, s1, s2], [c0, c1, c2])
    }

    /// `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self <= o`.
    fn le(self, o: Self) -> Self::Mask;
    /// `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// Finite (not NaN, not infinite).
    fn is_finite(self) -> Self::Mask;
    /// `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;

    /// `0`.
    #[inline(always)]
    fn zero() -> Self {
        Self::splat(0.0)
    }
}

impl Mask for bool {
    #[inline(always)]
    fn all(self) -> bool {
        self
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn lane(self, _: usize) -> bool {
        self
    }
}

impl Real for f64 {
    type Mask = bool;
    const LANES: usize = 1;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        f64::min(self, o)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = sin_cos([self]);
        (s[0], c[0])
    }
    /// The three angles share one 4-wide evaluation: the bits of three
    /// calls, with the latency of one.
    #[inline(always)]
    fn sin_cos3(x: [Self; 3]) -> ([Self; 3], [Self; 3]) {
        let (s, c) = sin_cos([x[0], x[1], x[2], 0.0]);
        ([s[0], s[1], s[2]], [c[0], c[1], c[2]])
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
}
