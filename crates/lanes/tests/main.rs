//! The lane type computes what `f64` computes, bit for bit, and `sin_cos`
//! is within an ulp or two of the library.

use lanes::{F64x, Mask, Real, SIN_COS_FAST_RANGE, sin_cos};
use proptest::prelude::*;

/// Distance in units in the last place.
fn ulps(a: f64, b: f64) -> u64 {
    let key = |x: f64| {
        let b = x.to_bits() as i64;
        if b < 0 { i64::MIN - b } else { b }
    };
    key(a).abs_diff(key(b))
}

/// The worst error in ulps against the library over a dense sweep, and where.
fn worst(from: f64, to: f64, n: usize) -> (u64, f64) {
    let mut worst = (0, 0.0);
    for j in 0..n {
        let x = from + (to - from) * j as f64 / n as f64;
        let (s, c) = sin_cos([x]);
        let (ls, lc) = x.sin_cos();
        let e = ulps(s[0], ls).max(ulps(c[0], lc));
        if e > worst.0 {
            worst = (e, x);
        }
    }
    worst
}

#[test]
fn sin_cos_within_an_ulp_of_the_library() {
    // Far from 0 the reduction loses a few bits next to the zeros of sin
    // and cos (r ~ 1e-11 at x ~ 1e5): 2 ulps there.
    for (from, to, max) in [
        (-0.8, 0.8, 1),
        (-1e-3, 1e-3, 1),
        (-100.0, 100.0, 1),
        (-1e5, 1e5, 2),
    ] {
        let (e, x) = worst(from, to, 400_000);
        assert!(e <= max, "{e} ulps at x = {x:e} (sweep {from}..{to})");
    }
}

#[test]
fn sin_cos_special_values() {
    let (s, c) = sin_cos([0.0, -0.0, f64::NAN, f64::INFINITY, 1e300, -2e5]);
    assert_eq!((s[0], c[0]), (0.0, 1.0));
    assert_eq!((s[1], c[1]), (0.0, 1.0));
    assert!(s[2].is_nan() && c[2].is_nan());
    assert!(s[3].is_nan() && c[3].is_nan());
    assert_eq!(
        (s[4], c[4]),
        1e300f64.sin_cos(),
        "beyond the fast range: the library"
    );
    assert_eq!((s[5], c[5]), (-2e5f64).sin_cos());
    const { assert!(2e5 > SIN_COS_FAST_RANGE) };
}

#[test]
fn quadrants_have_the_right_signs() {
    use std::f64::consts::FRAC_PI_2;
    for q in -8..8 {
        let x = q as f64 * FRAC_PI_2 + 0.3;
        let (s, c) = sin_cos([x]);
        assert!(
            (s[0] - x.sin()).abs() < 1e-15 && (c[0] - x.cos()).abs() < 1e-15,
            "quadrant {q}"
        );
    }
}

fn lane_ops<T: Real>(a: T, b: T) -> [T; 9] {
    let (s, c) = (a * 0.37 - b).sin_cos();
    let m = a.gt(b);
    [
        a + b * 3.0,
        (a - b) / (b.abs() + 1.0),
        (a * a + b * b).sqrt(),
        a.max(b) - a.min(b),
        s * c,
        T::select(m, a, b),
        T::select(a.is_finite() & b.le(a), a, -b),
        (-a).map(f64::exp),
        a.copysign(b - a),
    ]
}

proptest! {
    #[test]
    fn lanes_compute_what_f64_computes(
        a in prop::array::uniform4(-1e4f64..1e4),
        b in prop::array::uniform4(-1e4f64..1e4),
    ) {
        let v = lane_ops(F64x(a), F64x(b));
        for l in 0..4 {
            let s = lane_ops(a[l], b[l]);
            for k in 0..9 {
                prop_assert_eq!(v[k].lane(l).to_bits(), s[k].to_bits(), "op {} lane {}", k, l);
            }
        }
        let m = F64x(a).gt(F64x(b));
        prop_assert_eq!(m.any(), (0..4).any(|l| a[l] > b[l]));
        prop_assert_eq!(m.all(), (0..4).all(|l| a[l] > b[l]));
        prop_assert_eq!(F64x(a).lt(F64x(b)).any(), (0..4).any(|l| a[l] < b[l]));
    }
}

proptest! {
    #[test]
    fn a_value_gets_the_same_bits_whatever_its_neighbours(
        x in -1.0f64..1.0,
        others in prop::array::uniform3(-50.0f64..50.0),
    ) {
        // All within pi/4 takes the direct kernel, one beyond takes the
        // reduction: the same bits for x either way.
        let (s1, c1) = sin_cos([x]);
        let (s4, c4) = sin_cos([others[0], x, others[1], others[2]]);
        prop_assert_eq!((s1[0].to_bits(), c1[0].to_bits()), (s4[1].to_bits(), c4[1].to_bits()));
        let (s3, c3) = f64::sin_cos3([others[0], x, 0.1]);
        prop_assert_eq!((s3[1].to_bits(), c3[1].to_bits()), (s1[0].to_bits(), c1[0].to_bits()));
    }
}

#[test]
fn nan_lanes_stay_in_their_lane() {
    let a = F64x([1.0, f64::NAN, 3.0, f64::INFINITY]);
    let b = (a * 2.0 + 1.0).sqrt();
    assert_eq!(b.lane(0), 3f64.sqrt());
    assert!(b.lane(1).is_nan());
    assert_eq!(b.lane(2), 7f64.sqrt());
    assert_eq!(a.is_finite().0, [true, false, true, false]);
    assert_eq!(
        a.max(F64x::splat(2.0)).0[1],
        2.0,
        "max ignores a NaN like f64::max"
    );
}
