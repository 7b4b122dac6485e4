//! Property tests of the sliding manifolds: the odd-root powers and their
//! cbrt fast path, `∂s/∂e_dot` against finite differences, the quintic
//! `zeta` (boundary conditions, derivatives, the paper's printed formula),
//! `s(0) = 0`, switching functions, parameter errors and the RON form.

use proptest::prelude::*;
use sliding_manifolds::{
    FractionalPower, LinearManifold, LinearParams, ManifoldError, NtsmManifold, NtsmParams,
    QuinticZeta, Switching, TimeSpecifiedManifold, TsParams, Vec6, ZetaSample, norm, sat,
    signed_pow,
};

/// Every valid `(a, b)` with `b <= 11`, plus a non-reduced 5/3.
const VALID: [(u32, u32); 12] = [
    (5, 3),
    (15, 9),
    (7, 5),
    (9, 5),
    (9, 7),
    (11, 7),
    (13, 7),
    (11, 9),
    (13, 9),
    (17, 9),
    (13, 11),
    (21, 11),
];

fn vec6(range: f64) -> impl Strategy<Value = Vec6> {
    [
        -range..range,
        -range..range,
        -range..range,
        -range..range,
        -range..range,
        -range..range,
    ]
}

/// `±10^k` for `k` uniform in `[lo, hi]`: many orders of magnitude.
fn signed_mag(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (any::<bool>(), lo..hi).prop_map(|(neg, k)| if neg { -(10f64.powf(k)) } else { 10f64.powf(k) })
}

fn power() -> impl Strategy<Value = FractionalPower> {
    prop::sample::select(VALID.to_vec()).prop_map(|(a, b)| FractionalPower::new(a, b).unwrap())
}

fn rel_close(x: f64, y: f64, tol: f64) -> bool {
    (x - y).abs() <= tol * x.abs().max(y.abs())
}

/// The `field` of an `InvalidParam`, or a panic naming what came instead.
fn invalid_field<T: std::fmt::Debug>(r: Result<T, ManifoldError>) -> &'static str {
    match r {
        Err(ManifoldError::InvalidParam { field, .. }) => field,
        other => panic!("expected InvalidParam, got {other:?}"),
    }
}

mod powers {
    use super::*;

    proptest! {
        #[test]
        fn signed_pow_is_odd_and_zero_at_zero(x in signed_mag(-30.0, 30.0), p in -2.0..3.0f64) {
            prop_assert_eq!(signed_pow(-x, p), -signed_pow(x, p));
            prop_assert_eq!(signed_pow(x, p).signum(), x.signum());
            prop_assert!(rel_close(signed_pow(x, p).abs(), x.abs().powf(p), 1e-15));
            prop_assert_eq!(signed_pow(0.0, p), 0.0);
            prop_assert_eq!(signed_pow(-0.0, p), 0.0);
        }

        #[test]
        fn fractional_powers_are_odd_odd_even(pw in power(), x in signed_mag(-300.0, 300.0)) {
            prop_assert_eq!(pw.pow(-x), -pw.pow(x));
            prop_assert_eq!(pw.pow_two_minus(-x), -pw.pow_two_minus(x));
            prop_assert_eq!(pw.pow_minus_one(-x), pw.pow_minus_one(x));
            prop_assert!(pw.pow_minus_one(x) > 0.0);
            prop_assert_eq!(pw.pow(x).signum(), x.signum());
            prop_assert_eq!(pw.pow_two_minus(x).signum(), x.signum());
        }

        /// The odd-root reading, checked with integer powers only:
        /// `(x^(a/b))^b = x^a`, `(x^(2-a/b))^b = x^(2b-a)`, `(|x|^(a/b-1))^b = x^(a-b)`.
        #[test]
        fn powers_are_the_real_odd_roots(pw in power(), x in signed_mag(-3.0, 3.0)) {
            let (a, b) = (pw.a() as i32, pw.b() as i32);
            prop_assert!(rel_close(pw.pow(x).powi(b), x.powi(a), 1e-12));
            prop_assert!(rel_close(pw.pow_two_minus(x).powi(b), x.powi(2 * b - a), 1e-12));
            prop_assert!(rel_close(pw.pow_minus_one(x).powi(b), x.powi(a - b), 1e-12));
        }

        #[test]
        fn powers_agree_with_single_calls_and_identities(pw in power(), x in signed_mag(-150.0, 150.0)) {
            // The exponents a/b, a/b - 1, 2 - a/b are each rounded to f64, so
            // readings through different exponents differ by ~eps |ln x|.
            let tol = 4e-16 * (4.0 + x.abs().ln().abs());
            let all = pw.powers(x);
            prop_assert!(rel_close(all.pow, pw.pow(x), tol));
            prop_assert!(rel_close(all.pow_minus_one, pw.pow_minus_one(x), tol));
            prop_assert!(rel_close(all.pow_two_minus, pw.pow_two_minus(x), tol));
            // sign(x)|x|^p = x |x|^(p-1)
            prop_assert!(rel_close(pw.pow(x), x * pw.pow_minus_one(x), tol));
            // x^p x^(2-p) = x²
            prop_assert!(rel_close(pw.pow(x) * pw.pow_two_minus(x), x * x, tol));
        }

        #[test]
        fn cbrt_path_matches_powf_reading(x in signed_mag(-100.0, 100.0)) {
            for (a, b) in [(5, 3), (15, 9)] {
                let pw = FractionalPower::new(a, b).unwrap();
                prop_assert!(pw.uses_cbrt());
                prop_assert!(rel_close(pw.pow(x), signed_pow(x, 5.0 / 3.0), 1e-12));
                prop_assert!(rel_close(pw.pow_minus_one(x), x.abs().powf(2.0 / 3.0), 1e-12));
                prop_assert!(rel_close(pw.pow_two_minus(x), signed_pow(x, 1.0 / 3.0), 1e-12));
            }
        }

        /// The division-free cube root against libm's `cbrt`, on every kind
        /// of bit pattern: normal, subnormal, zero, infinite, NaN.
        #[test]
        fn fast_cube_root_matches_libm(bits in any::<u64>(), normal in signed_mag(-307.0, 308.0)) {
            let pw = FractionalPower::paper();
            for x in [f64::from_bits(bits), normal] {
                let r = x.cbrt();
                // Relative, or within two subnormal steps where a product
                // underflows.
                let same = |got: f64, want: f64, tol: f64| {
                    (got.is_nan() && want.is_nan())
                        || got == want
                        || rel_close(got, want, tol)
                        || (got - want).abs() <= 2.0 * f64::from_bits(1)
                };
                let eps = f64::EPSILON;
                prop_assert!(same(pw.pow_two_minus(x), r, 3.0 * eps), "x^(1/3) at {:e}", x);
                prop_assert!(same(pw.pow_minus_one(x), r * r, 4.0 * eps), "|x|^(2/3) at {:e}", x);
                prop_assert!(same(pw.pow(x), x * (r * r), 5.0 * eps), "x^(5/3) at {:e}", x);
                let all = pw.powers(x);
                prop_assert!(same(all.pow, pw.pow(x), 0.0));
                prop_assert!(same(all.pow_minus_one, pw.pow_minus_one(x), 0.0));
                prop_assert!(same(all.pow_two_minus, pw.pow_two_minus(x), 0.0));
            }
        }

        #[test]
        fn general_path_matches_powf_reading(pw in power(), x in signed_mag(-100.0, 100.0)) {
            let p = f64::from(pw.a()) / f64::from(pw.b());
            prop_assert_eq!(pw.ratio(), p);
            // An independent reading through exp/ln.
            let r = |q: f64| (q * x.abs().ln()).exp();
            prop_assert!(rel_close(pw.pow(x), x.signum() * r(p), 1e-12));
            prop_assert!(rel_close(pw.pow_minus_one(x), r(p - 1.0), 1e-12));
            prop_assert!(rel_close(pw.pow_two_minus(x), x.signum() * r(2.0 - p), 1e-12));
        }
    }

    #[test]
    fn fast_path_only_for_five_thirds() {
        for (a, b) in VALID {
            let pw = FractionalPower::new(a, b).unwrap();
            assert_eq!(pw.uses_cbrt(), a * 3 == b * 5, "{a}/{b}");
            assert_eq!((pw.a(), pw.b()), (a, b));
        }
    }

    #[test]
    fn fast_cube_root_special_values() {
        let pw = FractionalPower::paper();
        let tiny = f64::from_bits(1);
        for x in [
            tiny,
            -tiny,
            f64::MIN_POSITIVE / 3.0,
            f64::MIN_POSITIVE,
            f64::MAX,
            -f64::MAX,
            1.0,
            -1.0,
        ] {
            let r = x.cbrt();
            assert!(
                rel_close(pw.pow_two_minus(x), r, 3.0 * f64::EPSILON),
                "{x:e}"
            );
            assert!(
                rel_close(pw.pow_minus_one(x), r * r, 4.0 * f64::EPSILON),
                "{x:e}"
            );
        }
        assert_eq!(pw.pow(f64::INFINITY), f64::INFINITY);
        assert_eq!(pw.pow(f64::NEG_INFINITY), f64::NEG_INFINITY);
        assert_eq!(pw.pow_two_minus(f64::NEG_INFINITY), f64::NEG_INFINITY);
        assert_eq!(pw.pow_minus_one(f64::NEG_INFINITY), f64::INFINITY);
        assert!(pw.pow(f64::NAN).is_nan() && pw.pow_minus_one(f64::NAN).is_nan());
        assert!(pw.pow_two_minus(f64::NAN).is_nan());
    }

    #[test]
    fn continuous_at_zero() {
        for (a, b) in VALID {
            let pw = FractionalPower::new(a, b).unwrap();
            for z in [0.0, -0.0] {
                assert_eq!(pw.pow(z), 0.0);
                assert_eq!(pw.pow_minus_one(z), 0.0);
                assert_eq!(pw.pow_two_minus(z), 0.0);
                let all = pw.powers(z);
                assert_eq!(
                    (all.pow, all.pow_minus_one, all.pow_two_minus),
                    (0.0, 0.0, 0.0)
                );
            }
            // Monotone decrease to 0 along x = ±10^-k, down to below 1e-15.
            let mut prev = [f64::INFINITY; 3];
            for k in 0..=300 {
                for sgn in [1.0, -1.0] {
                    let x = sgn * 10f64.powi(-k);
                    let v = [
                        pw.pow(x).abs(),
                        pw.pow_minus_one(x),
                        pw.pow_two_minus(x).abs(),
                    ];
                    for (vi, pi) in v.iter().zip(&prev) {
                        assert!(vi <= pi, "{a}/{b} not monotone at {x}");
                    }
                    if sgn < 0.0 {
                        prev = v;
                    }
                }
            }
            assert!(prev.iter().all(|v| *v < 1e-15), "{a}/{b}: {prev:?}");
        }
    }
}

mod ntsm {
    use super::*;

    fn manifold() -> impl Strategy<Value = NtsmManifold> {
        (
            prop::sample::select(VALID.to_vec()),
            [
                0.1..5.0f64,
                0.1..5.0,
                0.1..5.0,
                0.1..5.0,
                0.1..5.0,
                0.1..5.0,
            ],
        )
            .prop_map(|((a, b), c)| NtsmManifold::new(c, a, b).unwrap())
    }

    /// Rates with `0.05 <= |e_dot_i| <= 20`, away from the kink at 0.
    fn rate() -> impl Strategy<Value = f64> {
        signed_mag(-1.3, 1.3)
    }

    proptest! {
        #[test]
        fn s_is_e_plus_c_signed_power(m in manifold(), e in vec6(100.0), e_dot in vec6(20.0)) {
            let s = m.s(&e, &e_dot);
            let p = m.power().ratio();
            for i in 0..6 {
                let want = e[i] + m.c()[i] * signed_pow(e_dot[i], p);
                prop_assert!((s[i] - want).abs() <= 1e-12 * (e[i].abs() + want.abs() + 1.0));
            }
            prop_assert_eq!(m.s(&e, &[0.0; 6]), e);
        }

        #[test]
        fn ds_de_dot_matches_central_difference(
            m in manifold(),
            e in vec6(1.0),
            e_dot in [rate(), rate(), rate(), rate(), rate(), rate()],
        ) {
            let d = m.ds_de_dot(&e_dot);
            for i in 0..6 {
                let h = 1e-5 * e_dot[i].abs();
                let (mut up, mut dn) = (e_dot, e_dot);
                up[i] += h;
                dn[i] -= h;
                let (su, sd) = (m.s(&e, &up), m.s(&e, &dn));
                let fd = (su[i] - sd[i]) / (up[i] - dn[i]);
                prop_assert!(rel_close(d[i], fd, 1e-6), "axis {}: {} vs fd {}", i, d[i], fd);
                prop_assert!(d[i] > 0.0);
                // Diagonal: no other component moves.
                for j in (0..6).filter(|&j| j != i) {
                    prop_assert_eq!(su[j], sd[j]);
                }
            }
        }

        #[test]
        fn evaluate_agrees_with_separate_calls(m in manifold(), e in vec6(100.0), e_dot in vec6(20.0)) {
            let all = m.evaluate(&e, &e_dot);
            let s = m.s(&e, &e_dot);
            let d = m.ds_de_dot(&e_dot);
            for i in 0..6 {
                prop_assert!((all.s[i] - s[i]).abs() <= 1e-13 * (1.0 + s[i].abs() + e[i].abs()));
                prop_assert!(rel_close(all.ds_de_dot[i], d[i], 1e-13));
                prop_assert!(rel_close(all.e_dot_two_minus[i], m.power().pow_two_minus(e_dot[i]), 1e-13));
            }
        }
    }

    proptest! {
        /// The six-wide path (taken when every rate is zero or normal) and
        /// the per-axis fallback (a subnormal, infinite or NaN rate) both
        /// agree with the scalar powers, axis by axis.
        #[test]
        fn vector_paths_match_scalar_powers(
            m in manifold(),
            e in vec6(100.0),
            mut e_dot in vec6(20.0),
            i in 0usize..6,
            special in prop::sample::select(vec![
                0.0, -0.0, 1.0, f64::from_bits(1), -f64::MIN_POSITIVE / 7.0, f64::INFINITY, f64::NAN,
            ]),
        ) {
            e_dot[i] = special;
            let pw = m.power();
            let all = m.evaluate(&e, &e_dot);
            let (s, d) = (m.s(&e, &e_dot), m.ds_de_dot(&e_dot));
            for j in 0..6 {
                let p = pw.powers(e_dot[j]);
                let want_s = e[j] + m.c()[j] * p.pow;
                let want_d = pw.ratio() * m.c()[j] * p.pow_minus_one;
                for (got, want) in [
                    (s[j], want_s),
                    (all.s[j], want_s),
                    (d[j], want_d),
                    (all.ds_de_dot[j], want_d),
                    (all.e_dot_two_minus[j], p.pow_two_minus),
                ] {
                    prop_assert!(got == want || (got.is_nan() && want.is_nan()), "axis {}: {} vs {}", j, got, want);
                }
            }
            if special == 0.0 {
                prop_assert_eq!(s[i], e[i]);
                prop_assert_eq!(d[i], 0.0);
            }
        }
    }

    #[test]
    fn paper_gains_and_params_round_trip() {
        let p = NtsmParams::paper();
        assert_eq!(
            p,
            NtsmParams {
                c: [2.0; 6],
                a: 5,
                b: 3
            }
        );
        let m = p.build().unwrap();
        assert_eq!(m, NtsmManifold::paper());
        assert_eq!(m.params(), p);
        assert!(m.power().uses_cbrt());
        // d s/d e_dot at e_dot = 1 is (5/3) c.
        assert!((m.ds_de_dot(&[1.0; 6])[0] - 10.0 / 3.0).abs() < 1e-15);
        // 2 * (-27)^(5/3) = 2 * (-243): the odd root.
        assert!((m.s(&[0.0; 6], &[-27.0; 6])[3] + 486.0).abs() < 1e-12);
    }
}

mod zeta {
    use super::*;

    fn inputs() -> impl Strategy<Value = (Vec6, Vec6, Vec6, f64)> {
        (
            vec6(100.0),
            vec6(20.0),
            vec6(5.0),
            signed_mag(-1.0, 2.0).prop_map(f64::abs),
        )
    }

    /// The scale `|e0| + |de0| t_s + |dde0| t_s²` of axis `i`.
    fn scale(e0: &Vec6, de0: &Vec6, dde0: &Vec6, ts: f64, i: usize) -> f64 {
        e0[i].abs() + de0[i].abs() * ts + dde0[i].abs() * ts * ts
    }

    proptest! {
        #[test]
        fn boundary_conditions((e0, de0, dde0, ts) in inputs()) {
            let z = QuinticZeta::new(&e0, &de0, &dde0, ts).unwrap();
            prop_assert_eq!(z.t_s(), ts);
            let s0 = z.eval(0.0);
            prop_assert_eq!(s0.zeta, e0);
            prop_assert_eq!(s0.zeta_dot, de0);
            prop_assert_eq!(s0.zeta_ddot, dde0);
            let end = z.eval(ts);
            for i in 0..6 {
                let sc = scale(&e0, &de0, &dde0, ts, i);
                prop_assert!(end.zeta[i].abs() <= 1e-9 * sc, "zeta({}) = {}", ts, end.zeta[i]);
                prop_assert!(end.zeta_dot[i].abs() * ts <= 1e-9 * sc);
                prop_assert!(end.zeta_ddot[i].abs() * ts * ts <= 1e-9 * sc);
            }
            prop_assert_eq!(z.eval(ts.next_up()), ZetaSample::ZERO);
            prop_assert_eq!(z.eval(ts * 1.5 + 1.0), ZetaSample::ZERO);
            prop_assert_eq!(z.eval(f64::INFINITY), ZetaSample::ZERO);
        }

        #[test]
        fn derivatives_match_central_differences((e0, de0, dde0, ts) in inputs(), frac in 0.01..0.99f64) {
            let z = QuinticZeta::new(&e0, &de0, &dde0, ts).unwrap();
            let t = frac * ts;
            let h = 1e-5 * ts;
            let (up, dn, mid) = (z.eval(t + h), z.eval(t - h), z.eval(t));
            for i in 0..6 {
                let sc = scale(&e0, &de0, &dde0, ts, i);
                let fd1 = (up.zeta[i] - dn.zeta[i]) / (2.0 * h);
                let fd2 = (up.zeta_dot[i] - dn.zeta_dot[i]) / (2.0 * h);
                prop_assert!((mid.zeta_dot[i] - fd1).abs() * ts <= 1e-7 * sc,
                    "axis {}: zeta_dot {} vs fd {}", i, mid.zeta_dot[i], fd1);
                prop_assert!((mid.zeta_ddot[i] - fd2).abs() * ts * ts <= 1e-7 * sc,
                    "axis {}: zeta_ddot {} vs fd {}", i, mid.zeta_ddot[i], fd2);
            }
        }

        /// The paper's (19) as printed, in powers of t: a second, literal reading.
        #[test]
        fn matches_the_printed_formula((e0, de0, dde0, ts) in inputs(), frac in 0.0..1.0f64) {
            let z = QuinticZeta::new(&e0, &de0, &dde0, ts).unwrap();
            let t = frac * ts;
            let got = z.eval(t).zeta;
            for i in 0..6 {
                let (e, d, dd) = (e0[i], de0[i], dde0[i]);
                let want = e + d * t + dd * t * t / 2.0
                    - (10.0 * e / ts.powi(3) + 6.0 * d / ts.powi(2) + 1.5 * dd / ts) * t.powi(3)
                    + (15.0 * e / ts.powi(4) + 8.0 * d / ts.powi(3) + 1.5 * dd / ts.powi(2)) * t.powi(4)
                    - (6.0 * e / ts.powi(5) + 3.0 * d / ts.powi(4) + 0.5 * dd / ts.powi(3)) * t.powi(5);
                prop_assert!((got[i] - want).abs() <= 1e-10 * scale(&e0, &de0, &dde0, ts, i));
            }
        }

        #[test]
        fn time_specified_s_is_zero_at_start_and_plain_after_ts(
            (e0, de0, dde0, ts) in inputs(),
            l1 in [0.1..10.0f64, 0.1..10.0, 0.1..10.0, 0.1..10.0, 0.1..10.0, 0.1..10.0],
            l2 in [1e-3..1.0f64, 1e-3..1.0, 1e-3..1.0, 1e-3..1.0, 1e-3..1.0, 1e-3..1.0],
        ) {
            let m = TimeSpecifiedManifold::new(l1, l2).unwrap();
            let z = QuinticZeta::new(&e0, &de0, &dde0, ts).unwrap();
            prop_assert_eq!(m.s(&e0, &de0, &z.eval(0.0)), [0.0; 6]);
            let after = m.s(&e0, &de0, &z.eval(2.0 * ts));
            for i in 0..6 {
                prop_assert_eq!(after[i], l1[i] * e0[i] + l2[i] * de0[i]);
            }
            prop_assert_eq!(m.lambda1(), &l1);
            prop_assert_eq!(m.lambda2(), &l2);
        }
    }

    #[test]
    fn paper_params_give_zero_s_at_start() {
        let ts = TsParams::paper(20.0);
        ts.validate().unwrap();
        assert_eq!(ts.lambda1, [2.0, 2.0, 2.0, 5.0, 5.0, 5.0]);
        assert_eq!(ts.lambda2, [0.001, 0.002, 0.002, 0.01, 0.01, 0.01]);
        let e = [50.0, -50.0, 10.0, 0.01, 0.01, 0.01];
        let e_dot = [15.0, 2.5, 0.0, 0.001, 0.001, 0.0];
        let z = ts.zeta(&e, &e_dot, &[0.0; 6]).unwrap();
        assert_eq!(z.t_s(), 20.0);
        assert_eq!(ts.build().unwrap().s(&e, &e_dot, &z.eval(0.0)), [0.0; 6]);
    }

    #[test]
    fn non_finite_or_overflowing_inputs_are_errors() {
        let mut e0 = [1.0; 6];
        e0[4] = f64::NAN;
        assert!(matches!(
            QuinticZeta::new(&e0, &[0.0; 6], &[0.0; 6], 10.0),
            Err(ManifoldError::NonFiniteInput { name: "e0[4]", .. })
        ));
        let mut dde0 = [0.0; 6];
        dde0[1] = f64::NEG_INFINITY;
        assert!(matches!(
            QuinticZeta::new(&[0.0; 6], &[0.0; 6], &dde0, 10.0),
            Err(ManifoldError::NonFiniteInput {
                name: "dde0[1]",
                ..
            })
        ));
        // t_s² overflows (or underflows to 0): coefficients are not finite.
        for ts in [1e200, 1e-170] {
            assert_eq!(
                invalid_field(QuinticZeta::new(&[1.0; 6], &[1.0; 6], &[1.0; 6], ts)),
                "t_s"
            );
        }
    }
}

mod errors {
    use super::*;

    fn bad_positive() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(0.0),
            Just(-0.0),
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            -1e6..0.0f64,
        ]
    }

    #[test]
    fn bad_exponents_name_their_field() {
        for (a, b, field) in [
            (4, 3, "a"),
            (0, 3, "a"),
            (6, 5, "a"),
            (5, 0, "b"),
            (5, 4, "b"),
            (0, 0, "a"),
            (7, 3, "a/b"),
            (11, 5, "a/b"),
            (3, 3, "a/b"),
            (3, 5, "a/b"),
            (1, 1, "a/b"),
            (9, 3, "a/b"),
        ] {
            assert_eq!(invalid_field(FractionalPower::new(a, b)), field, "{a}/{b}");
            assert_eq!(
                invalid_field(NtsmManifold::new([2.0; 6], a, b)),
                field,
                "{a}/{b}"
            );
            assert_eq!(
                invalid_field(NtsmParams { c: [2.0; 6], a, b }.build()),
                field
            );
        }
        let msg = FractionalPower::new(11, 5).unwrap_err().to_string();
        assert!(
            msg.contains("`a/b` = 2.2: must satisfy 1 < a/b < 2"),
            "{msg}"
        );
        for (a, b) in VALID {
            FractionalPower::new(a, b).unwrap();
        }
    }

    proptest! {
        #[test]
        fn bad_gains_name_their_component(i in 0usize..6, bad in bad_positive()) {
            let mut v = [1.0; 6];
            v[i] = bad;
            let idx = |name: &str| format!("{name}[{i}]");
            prop_assert_eq!(invalid_field(NtsmManifold::new(v, 5, 3)), idx("c"));
            prop_assert_eq!(invalid_field(TimeSpecifiedManifold::new(v, [1.0; 6])), idx("lambda1"));
            prop_assert_eq!(invalid_field(TimeSpecifiedManifold::new([1.0; 6], v)), idx("lambda2"));
            prop_assert_eq!(invalid_field(LinearManifold::new(v)), idx("lambda"));
            prop_assert_eq!(invalid_field(LinearParams { lambda: v }.build()), idx("lambda"));
            let mut ts = TsParams::paper(20.0);
            ts.lambda2 = v;
            prop_assert_eq!(invalid_field(ts.validate()), idx("lambda2"));
            prop_assert_eq!(invalid_field(ts.build()), idx("lambda2"));
            // t_s.
            prop_assert_eq!(invalid_field(QuinticZeta::new(&[1.0; 6], &[0.0; 6], &[0.0; 6], bad)), "t_s");
            prop_assert_eq!(invalid_field(TsParams::paper(bad).validate()), "t_s");
            prop_assert_eq!(invalid_field(TsParams::paper(bad).zeta(&[1.0; 6], &[0.0; 6], &[0.0; 6])), "t_s");
        }

        #[test]
        fn bad_delta_is_rejected(bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), -1e6..-1e-300f64]) {
            prop_assert_eq!(invalid_field(Switching::BoundaryLayer { delta: bad }.validate()), "delta");
        }
    }

    #[test]
    fn good_switching_validates() {
        Switching::UnitVector.validate().unwrap();
        Switching::BoundaryLayer { delta: 0.0 }.validate().unwrap();
        Switching::BoundaryLayer { delta: 0.1 }.validate().unwrap();
    }
}

mod switching {
    use super::*;

    /// A vector of magnitude around `10^k`, `k` in `[-300, 300]`, with at
    /// least one component far from 0.
    fn any_scale_vec() -> impl Strategy<Value = Vec6> {
        (vec6(1.0), 0usize..6, -300.0..300.0f64).prop_map(|(mut v, j, k)| {
            v[j] = if v[j] < 0.0 { -1.0 } else { 1.0 };
            v.map(|x| x * 10f64.powf(k))
        })
    }

    /// An independent norm: scaled by the largest component, in f64.
    fn ref_norm(x: &Vec6) -> f64 {
        let m = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if m == 0.0 {
            return 0.0;
        }
        m * x.iter().map(|v| (v / m).powi(2)).sum::<f64>().sqrt()
    }

    proptest! {
        #[test]
        fn norm_matches_reference_at_any_scale(x in any_scale_vec()) {
            prop_assert!(rel_close(norm(&x), ref_norm(&x), 1e-14));
        }

        #[test]
        fn unit_vector_has_norm_one_and_keeps_direction(x in any_scale_vec()) {
            let u = Switching::UnitVector.apply(&x);
            prop_assert!((ref_norm(&u) - 1.0).abs() < 1e-14, "norm {}", ref_norm(&u));
            let n = ref_norm(&x);
            for i in 0..6 {
                prop_assert!((u[i] - x[i] / n).abs() < 1e-14);
            }
        }

        #[test]
        fn boundary_layer_is_shorter_and_tends_to_unit_vector(x in any_scale_vec(), d in 1e-3..10.0f64) {
            let n = ref_norm(&x);
            let u = Switching::UnitVector.apply(&x);
            let b = Switching::BoundaryLayer { delta: d * n }.apply(&x);
            let nb = ref_norm(&b);
            prop_assert!(nb < 1.0);
            prop_assert!(rel_close(nb, 1.0 / (1.0 + d), 1e-13));
            // ||BL(delta) - UV|| = delta / (||x|| + delta), decreasing to 0.
            let mut prev = f64::INFINITY;
            for k in 0..20 {
                let delta = d * n * 10f64.powi(-k);
                let b = Switching::BoundaryLayer { delta }.apply(&x);
                let diff: Vec6 = std::array::from_fn(|i| b[i] - u[i]);
                let dist = ref_norm(&diff);
                prop_assert!(dist <= prev + 1e-15); // up to rounding near 0
                prop_assert!((dist - delta / (n + delta)).abs() < 1e-14);
                prev = dist;
            }
            prop_assert!(prev < 2e-15);
            prop_assert_eq!(Switching::BoundaryLayer { delta: 0.0 }.apply(&x), u);
        }

        #[test]
        fn sat_is_a_clamped_ramp(x in signed_mag(-10.0, 10.0), w in 1e-6..1e3f64) {
            let y = sat(x, w);
            prop_assert!((-1.0..=1.0).contains(&y));
            if x.abs() <= w {
                prop_assert_eq!(y, x / w);
            } else {
                prop_assert_eq!(y, x.signum());
            }
            prop_assert_eq!(sat(x, 0.0), x.signum());
            prop_assert_eq!(sat(-x, w), -y);
        }
    }

    #[test]
    fn zero_maps_to_zero() {
        for sw in [
            Switching::UnitVector,
            Switching::BoundaryLayer { delta: 0.0 },
            Switching::BoundaryLayer { delta: 0.5 },
        ] {
            assert_eq!(sw.apply(&[0.0; 6]), [0.0; 6]);
        }
        assert_eq!(sat(0.0, 0.0), 0.0);
        assert_eq!(sat(0.0, 1.0), 0.0);
        assert_eq!(Switching::default(), Switching::UnitVector);
    }
}

mod linear {
    use super::*;

    proptest! {
        #[test]
        fn s_is_lambda_e_plus_e_dot(
            l in [0.1..10.0f64, 0.1..10.0, 0.1..10.0, 0.1..10.0, 0.1..10.0, 0.1..10.0],
            e in vec6(100.0),
            e_dot in vec6(20.0),
        ) {
            let m = LinearManifold::new(l).unwrap();
            let s = m.s(&e, &e_dot);
            for i in 0..6 {
                prop_assert_eq!(s[i], l[i] * e[i] + e_dot[i]);
            }
            prop_assert_eq!(m.lambda(), &l);
        }
    }
}

mod ron_form {
    use super::*;

    #[test]
    fn switching_reads_as_scenario_files_write_it() {
        let b: Switching = ron::from_str("BoundaryLayer(delta: 0.1)").unwrap();
        assert_eq!(b, Switching::BoundaryLayer { delta: 0.1 });
        let u: Switching = ron::from_str("UnitVector").unwrap();
        assert_eq!(u, Switching::UnitVector);
        let bad: Switching = ron::from_str("BoundaryLayer(delta: -1.0)").unwrap();
        assert_eq!(invalid_field(bad.validate()), "delta");
        assert!(ron::from_str::<Switching>("Sign").is_err());
    }

    #[test]
    fn params_round_trip_and_reject_unknown_fields() {
        let n: NtsmParams =
            ron::from_str("(c: (2.0, 2.0, 2.0, 2.0, 2.0, 2.0), a: 5, b: 3)").unwrap();
        assert_eq!(n, NtsmParams::paper());
        assert!(
            ron::from_str::<NtsmParams>("(c: (2.0, 2.0, 2.0, 2.0, 2.0, 2.0), a: 5, b: 3, k: 1)")
                .is_err()
        );

        let ts = TsParams::paper(30.0);
        let text = ron::to_string(&ts).unwrap();
        assert!(text.contains("t_s"), "{text}");
        assert_eq!(ron::from_str::<TsParams>(&text).unwrap(), ts);
        let extra = text.replacen('(', "(gamma: 10.0, ", 1);
        assert!(ron::from_str::<TsParams>(&extra).is_err(), "{extra}");

        let l: LinearParams = ron::from_str("(lambda: (1.0, 1.0, 1.0, 2.0, 2.0, 2.0))").unwrap();
        assert_eq!(*l.build().unwrap().lambda(), [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]);
    }
}
