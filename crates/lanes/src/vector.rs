//! `F64x<N>`: `N` lanes of `f64`, every operation lane by lane.
//!
//! Plain arrays with `#[inline(always)]` loops: the compiler turns them into
//! SIMD instructions of whatever width the target has (SSE2 on the baseline
//! x86-64, AVX2 or AVX-512 with `-C target-cpu=native`), with no `unsafe`.

use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

use crate::{Mask, Real, sin_cos};

/// `N` numbers operated on together. No alignment beyond `f64`'s: a
/// 64-byte alignment would pad `F64x<4>` to twice its size (measured: the
/// batch spent a tenth of its time in `memmove`), and unaligned vector
/// loads cost nothing extra on current x86-64.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F64x<const N: usize>(pub [f64; N]);

/// `N` lane-wise booleans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MaskX<const N: usize>(pub [bool; N]);

use crate::array_from_fn as per_lane;

/// `a.map(f)` by [`per_lane`].
#[inline(always)]
fn per_lane_map<T: Copy + Default, const N: usize>(a: [f64; N], f: impl Fn(f64) -> T) -> [T; N] {
    per_lane(|i| f(a[i]))
}

impl<const N: usize> Default for F64x<N> {
    #[inline(always)]
    fn default() -> Self {
        F64x([0.0; N])
    }
}

macro_rules! binary {
    ($tr:ident, $f:ident, $op:tt, $tra:ident, $fa:ident) => {
        impl<const N: usize> $tr for F64x<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                F64x(per_lane(|i| self.0[i] $op o.0[i]))
            }
        }
        impl<const N: usize> $tr<f64> for F64x<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: f64) -> Self {
                F64x(per_lane(|i| self.0[i] $op o))
            }
        }
        impl<const N: usize> $tra for F64x<N> {
            #[inline(always)]
            fn $fa(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}
binary!(Add, add, +, AddAssign, add_assign);
binary!(Sub, sub, -, SubAssign, sub_assign);
binary!(Mul, mul, *, MulAssign, mul_assign);

impl<const N: usize> Div for F64x<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        F64x(per_lane(|i| self.0[i] / o.0[i]))
    }
}

impl<const N: usize> Div<f64> for F64x<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: f64) -> Self {
        F64x(per_lane(|i| self.0[i] / o))
    }
}

impl<const N: usize> Neg for F64x<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F64x(per_lane(|i| -self.0[i]))
    }
}

impl<const N: usize> Default for MaskX<N> {
    #[inline(always)]
    fn default() -> Self {
        MaskX([false; N])
    }
}

impl<const N: usize> BitAnd for MaskX<N> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        MaskX(per_lane(|i| self.0[i] & o.0[i]))
    }
}

impl<const N: usize> BitOr for MaskX<N> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        MaskX(per_lane(|i| self.0[i] | o.0[i]))
    }
}

impl<const N: usize> Not for MaskX<N> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        MaskX(per_lane(|i| !self.0[i]))
    }
}

impl<const N: usize> Mask for MaskX<N> {
    #[inline(always)]
    fn all(self) -> bool {
        self.0.iter().fold(true, |a, &b| a & b)
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(false, |a, &b| a | b)
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        self.0[i]
    }
}

impl<const N: usize> Real for F64x<N> {
    type Mask = MaskX<N>;
    const LANES: usize = N;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        F64x([v; N])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        F64x(per_lane(f))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F64x(per_lane_map(self.0, f64::sqrt))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F64x(per_lane_map(self.0, f64::abs))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F64x(per_lane(|i| self.0[i].max(o.0[i])))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        F64x(per_lane(|i| self.0[i].min(o.0[i])))
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        F64x(per_lane(|i| self.0[i].copysign(sign.0[i])))
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = sin_cos(self.0);
        (F64x(s), F64x(c))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> MaskX<N> {
        MaskX(per_lane(|i| self.0[i] < o.0[i]))
    }
    #[inline(always)]
    fn le(self, o: Self) -> MaskX<N> {
        MaskX(per_lane(|i| self.0[i] <= o.0[i]))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> MaskX<N> {
        MaskX(per_lane(|i| self.0[i] > o.0[i]))
    }
    #[inline(always)]
    fn is_finite(self) -> MaskX<N> {
        MaskX(per_lane_map(self.0, f64::is_finite))
    }
    #[inline(always)]
    fn select(m: MaskX<N>, a: Self, b: Self) -> Self {
        F64x(per_lane(|i| if m.0[i] { a.0[i] } else { b.0[i] }))
    }
}
