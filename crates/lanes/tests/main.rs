//! The lane type computes what `f64` computes, bit for bit.

use lanes::{F64x, Mask, Real};
use proptest::prelude::*;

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
