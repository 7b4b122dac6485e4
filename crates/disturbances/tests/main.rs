//! One integration-test binary for the crate (modules per topic).

use airship_model::{Kinematics, State, Vec3, Vec6};

fn state_at(roll: f64, pitch: f64, yaw: f64) -> (State, Kinematics) {
    let state = State {
        eta: [50.0, -50.0, 10.0, roll, pitch, yaw],
        nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
    };
    let kin = Kinematics::new(&state.eta).expect("valid attitude");
    (state, kin)
}

fn paper_state() -> (State, Kinematics) {
    state_at(0.01, 0.01, 0.01)
}

fn add6(a: Vec6, b: Vec6) -> Vec6 {
    std::array::from_fn(|i| a[i] + b[i])
}

fn gust_model(seed: u64) -> disturbances::DisturbanceModel {
    disturbances::DisturbanceModel::DrydenGust(disturbances::Dryden {
        sigma_m_s: [1.5, 1.5, 1.0],
        length_scale_m: [20.0, 20.0, 10.0],
        airspeed_m_s: 10.0,
        n_components: 64,
        seed,
        force_per_m_s: Some([0.3, 0.4, 0.5]),
        azimuth_rad: 0.0,
    })
}

mod sinusoid {
    use std::f64::consts::PI;

    use disturbances::{BodyAxis, Disturbance, DisturbanceModel, DisturbanceSet};
    use proptest::prelude::*;

    use super::*;

    proptest! {
        #[test]
        fn paper_lateral_is_exactly_the_papers_force(t in -1.0e4..1.0e4f64) {
            let (s, k) = paper_state();
            let built = DisturbanceModel::paper_lateral().build().unwrap();
            for w in [built.wrench(t, &s, &k), DisturbanceSet::paper().wrench(t, &s, &k)] {
                // `cos` is `lanes::sin_cos`'s, within 2 ulps of the library's.
                prop_assert!((w[1] - 0.2 * (PI / 100.0 * t).cos()).abs() <= 0.2 * 2.0 * f64::EPSILON);
                // The other rounding of the argument differs by a few ulp of it.
                let tol = 0.2 * 4.0 * f64::EPSILON * (1.0 + (PI * t / 100.0).abs());
                prop_assert!((w[1] - 0.2 * (PI * t / 100.0).cos()).abs() <= tol);
                for i in [0, 2, 3, 4, 5] {
                    prop_assert_eq!(w[i], 0.0);
                }
            }
        }

        #[test]
        fn sinusoid_on_each_axis(
            axis_i in 0usize..6, amp in -10.0..10.0f64, om in 0.0..5.0f64,
            ph in -PI..PI, t in 0.0..500.0f64,
        ) {
            let (s, k) = paper_state();
            let axis = BodyAxis::ALL[axis_i];
            let m = DisturbanceModel::BodySinusoid { axis, amplitude: amp, omega_rad_s: om, phase_rad: ph };
            let w = m.build().unwrap().wrench(t, &s, &k);
            for (i, wi) in w.iter().enumerate() {
                let want = if i == axis_i { amp * (om * t + ph).cos() } else { 0.0 };
                prop_assert!((*wi - want).abs() <= amp.abs() * 2.0 * f64::EPSILON, "{} vs {}", wi, want);
            }
        }
    }

    #[test]
    fn paper_values_at_known_times() {
        let (s, k) = paper_state();
        let set = DisturbanceSet::paper();
        assert_eq!(set.wrench(0.0, &s, &k)[1], 0.2);
        assert!((set.wrench(50.0, &s, &k)[1]).abs() < 1e-15);
        assert!((set.wrench(100.0, &s, &k)[1] + 0.2).abs() < 1e-15);
        assert!((set.wrench(200.0, &s, &k)[1] - 0.2).abs() < 1e-15);
    }
}

mod earth {
    use disturbances::{Disturbance, DisturbanceModel};
    use proptest::prelude::*;

    use super::*;

    proptest! {
        #[test]
        fn constant_earth_force_rotates_back_to_itself(
            roll in -3.1..3.1f64, pitch in -1.5..1.5f64, yaw in -3.1..3.1f64,
            f in proptest::array::uniform3(-100.0..100.0f64),
        ) {
            let (s, k) = state_at(roll, pitch, yaw);
            let w = DisturbanceModel::ConstantEarthForce { force_n: f }.build().unwrap().wrench(3.0, &s, &k);
            let back = k.r.mul_vec(Vec3([w[0], w[1], w[2]]));
            for i in 0..3 {
                prop_assert!((back.0[i] - f[i]).abs() <= 1e-12 * (1.0 + f[i].abs()));
            }
            prop_assert_eq!(&w[3..], &[0.0; 3]);
        }
    }

    #[test]
    fn north_force_on_an_east_heading_airship_pushes_it_left() {
        let (s, k) = state_at(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let w = DisturbanceModel::ConstantEarthForce {
            force_n: [1.0, 0.0, 0.0],
        }
        .build()
        .unwrap()
        .wrench(0.0, &s, &k);
        assert!(w[0].abs() < 1e-15 && (w[1] + 1.0).abs() < 1e-15 && w[2].abs() < 1e-15);
    }
}

mod set {
    use disturbances::{BodyAxis, Disturbance, DisturbanceError, DisturbanceModel, DisturbanceSet};
    use proptest::prelude::*;

    use super::*;

    fn models() -> Vec<DisturbanceModel> {
        vec![
            DisturbanceModel::paper_lateral(),
            DisturbanceModel::BodySinusoid {
                axis: BodyAxis::Yaw,
                amplitude: 0.05,
                omega_rad_s: 0.3,
                phase_rad: 1.0,
            },
            DisturbanceModel::ConstantBody {
                wrench: [0.1, -0.2, 0.3, -0.01, 0.02, -0.03],
            },
            DisturbanceModel::ConstantBody {
                wrench: [1.0, 0.0, 0.0, 0.0, 0.0, 0.5],
            },
            DisturbanceModel::ConstantEarthForce {
                force_n: [0.5, -0.25, 0.1],
            },
            DisturbanceModel::ConstantEarthForce {
                force_n: [-0.1, 0.2, 0.0],
            },
            gust_model(3),
        ]
    }

    #[test]
    fn empty_set_is_zero() {
        let (s, k) = paper_state();
        let none = DisturbanceSet::none();
        assert!(none.is_empty());
        for t in [0.0, 1.0, 123.4] {
            assert_eq!(none.wrench(t, &s, &k), [0.0; 6]);
        }
        assert_eq!(
            DisturbanceSet::from_models(&[])
                .unwrap()
                .wrench(5.0, &s, &k),
            [0.0; 6]
        );
    }

    proptest! {
        #[test]
        fn set_is_the_sum_of_its_members(
            t in 0.0..400.0f64, roll in -1.0..1.0f64, pitch in -1.0..1.0f64, yaw in -3.0..3.0f64,
        ) {
            let (s, k) = state_at(roll, pitch, yaw);
            let ms = models();
            let set = DisturbanceSet::from_models(&ms).unwrap();
            prop_assert_eq!(set.len(), ms.len());
            let want = ms.iter().fold([0.0; 6], |acc, m| add6(acc, m.build().unwrap().wrench(t, &s, &k)));
            let got = set.wrench(t, &s, &k);
            for i in 0..6 {
                prop_assert!((got[i] - want[i]).abs() <= 1e-12, "axis {}: {} vs {}", i, got[i], want[i]);
            }
        }
    }

    #[test]
    fn custom_members_add_in() {
        let (s, k) = paper_state();
        let extra =
            |t: f64, st: &State, _k: &Kinematics| -> Vec6 { [t, st.nu[0], 0.0, 0.0, 0.0, 1.0] };
        let set = DisturbanceSet::paper().with_custom(extra);
        assert_eq!(set.len(), 2);
        let w = set.wrench(100.0, &s, &k);
        let p = DisturbanceSet::paper().wrench(100.0, &s, &k);
        assert_eq!(w, add6(p, [100.0, 15.0, 0.0, 0.0, 0.0, 1.0]));
        // Clones share the custom member and agree.
        assert_eq!(set.clone().wrench(100.0, &s, &k), w);
    }

    #[test]
    fn set_is_send_and_sync() {
        fn assert_send_sync<T: Send + Sync + Clone + 'static>() {}
        assert_send_sync::<DisturbanceSet>();
        assert_send_sync::<DisturbanceModel>();
        // And it is usable from several threads at once.
        let set = DisturbanceSet::from_models(&models()).unwrap();
        let (s, k) = paper_state();
        let serial: Vec<Vec6> = (0..4).map(|i| set.wrench(i as f64, &s, &k)).collect();
        let parallel: Vec<Vec6> = std::thread::scope(|sc| {
            let hs: Vec<_> = (0..4)
                .map(|i| {
                    let set = &set;
                    sc.spawn(move || set.wrench(i as f64, &s, &k))
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(serial, parallel);
    }

    #[test]
    fn from_models_names_the_bad_member() {
        let mut ms = models();
        ms.insert(
            1,
            DisturbanceModel::ConstantBody {
                wrench: [0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0],
            },
        );
        match DisturbanceSet::from_models(&ms) {
            Err(DisturbanceError::InvalidParam { field, .. }) => {
                assert_eq!(field, "[1].ConstantBody.wrench[2]")
            }
            other => panic!("expected InvalidParam, got {other:?}"),
        }
    }
}

mod gust {
    use std::collections::HashSet;

    use disturbances::{
        BuiltDisturbance, Disturbance, DisturbanceModel, DrydenAxis, GustField, dryden_psd,
    };
    use proptest::prelude::*;

    use super::*;

    fn field(seed: u64) -> GustField {
        match gust_model(seed).build().unwrap() {
            BuiltDisturbance::DrydenGust(g) => g,
            other => panic!("not a gust: {other:?}"),
        }
    }

    const SIGMA: [f64; 3] = [1.5, 1.5, 1.0];
    const L: [f64; 3] = [20.0, 20.0, 10.0];
    const V: f64 = 10.0;

    #[test]
    fn deterministic_for_a_seed_different_for_another() {
        let (a, b, c) = (field(11), field(11), field(12));
        assert_eq!(a, b);
        let mut differs = 0;
        for i in 0..100 {
            let t = 0.37 * i as f64;
            assert_eq!(a.velocity_m_s(t), b.velocity_m_s(t));
            if a.velocity_m_s(t) != c.velocity_m_s(t) {
                differs += 1;
            }
        }
        assert_eq!(differs, 100);
        // Frequencies depend on the spectrum only; phases on the seed.
        assert_eq!(
            a.frequencies_rad_s(DrydenAxis::Lateral),
            c.frequencies_rad_s(DrydenAxis::Lateral)
        );
        assert_ne!(
            a.phases_rad(DrydenAxis::Lateral),
            c.phases_rad(DrydenAxis::Lateral)
        );
    }

    proptest! {
        /// The velocity is `a sum_k cos(omega_k t + phi_k)` (checked against
        /// the system libm's cosine; the crate's own cosine is portable).
        #[test]
        fn velocity_is_the_spectral_sum(t in -1.0e4..1.0e4f64, seed in 0u64..50) {
            let g = field(seed);
            let v = g.velocity_m_s(t);
            for axis in DrydenAxis::ALL {
                let a = g.amplitude_m_s(axis);
                let want: f64 = g
                    .frequencies_rad_s(axis)
                    .iter()
                    .zip(g.phases_rad(axis))
                    .map(|(w, p)| a * (w * t + p).cos())
                    .sum();
                prop_assert!((v[axis.index()] - want).abs() <= 1e-12, "{:?}", axis);
            }
        }
    }

    /// Golden values: the phase table comes from the named generator and the
    /// per-call cosine is the crate's portable one (the frequency table uses
    /// libm's `tan`, which could differ by an ulp on an exotic platform).
    #[test]
    fn gust_golden_values() {
        assert_eq!(
            field(1).velocity_m_s(10.0),
            [
                -1.2453341852287851,
                -2.092408492860739,
                0.006304626189891148
            ]
        );
    }

    #[test]
    fn realisation_variance_is_sigma_squared() {
        let g = field(5);
        for i in 0..3 {
            assert!((g.variance_m2_s2()[i] - SIGMA[i] * SIGMA[i]).abs() <= 1e-12);
        }
    }

    /// The component frequencies sit at the (k + 1/2)/N power quantiles:
    /// integrate the spectrum numerically (Simpson in theta = atan(L w / V),
    /// which maps [0, inf) to [0, pi/2)) up to each frequency.
    #[test]
    fn frequencies_are_the_spectrums_power_quantiles() {
        let g = field(5);
        let n = g.n_components();
        for axis in DrydenAxis::ALL {
            let i = axis.index();
            let freqs = g.frequencies_rad_s(axis);
            assert!(freqs.windows(2).all(|w| w[0] < w[1]), "ascending");
            for (k, &w) in freqs.iter().enumerate() {
                let theta_k = (L[i] * w / V).atan();
                let m = 2000;
                let h = theta_k / m as f64;
                let f = |th: f64| {
                    let om = V / L[i] * th.tan();
                    dryden_psd(axis, SIGMA[i], L[i], V, om) * V / L[i] / th.cos().powi(2)
                };
                let mut acc = f(0.0) + f(theta_k);
                for j in 1..m {
                    acc += f(j as f64 * h) * if j % 2 == 1 { 4.0 } else { 2.0 };
                }
                let power = acc * h / 3.0;
                let want = SIGMA[i] * SIGMA[i] * (k as f64 + 0.5) / n as f64;
                assert!(
                    (power - want).abs() < 1e-8,
                    "{axis:?} k={k}: {power} vs {want}"
                );
            }
        }
    }

    /// Sample mean and variance over a long window (10^6 samples, 10^5 s),
    /// against a rigorous bound on how far a finite window of a sum of
    /// sinusoids can be from its limit: `|1/n sum_m cos(x m dt + c)| <=
    /// 1 / (n |sin(x dt/2)|)` (Dirichlet kernel), summed over the self and
    /// cross terms of `v²`. The bound holds with aliasing too (sampling at
    /// dt = 0.1 s is below Nyquist for the top components), and the test
    /// checks it is tight enough (< 5 % of sigma²) to mean something.
    #[test]
    fn long_window_mean_and_variance_match() {
        let g = field(21);
        let (dt, n_samp) = (0.1_f64, 1_000_000usize);
        let n = n_samp as f64;
        let mut sum = [0.0_f64; 3];
        let mut sum2 = [0.0_f64; 3];
        for m in 0..n_samp {
            let v = g.velocity_m_s(m as f64 * dt);
            for i in 0..3 {
                sum[i] += v[i];
                sum2[i] += v[i] * v[i];
            }
        }
        let dk = |x: f64| 1.0 / (n * (0.5 * x * dt).sin().abs());
        for axis in DrydenAxis::ALL {
            let i = axis.index();
            let a = g.amplitude_m_s(axis);
            let w = g.frequencies_rad_s(axis);
            let mean_bound: f64 = w.iter().map(|&wk| a * dk(wk)).sum();
            let mut ms_bound = 0.0;
            for (j, &wj) in w.iter().enumerate() {
                ms_bound += 0.5 * a * a * dk(2.0 * wj);
                for &wk in &w[j + 1..] {
                    ms_bound += a * a * (dk(wk - wj) + dk(wk + wj));
                }
            }
            let mean = sum[i] / n;
            let var = sum2[i] / n - mean * mean;
            let s2 = SIGMA[i] * SIGMA[i];
            let var_bound = ms_bound + mean_bound * mean_bound;
            assert!(
                var_bound < 0.05 * s2,
                "{axis:?}: bound {var_bound} too loose to test"
            );
            assert!(
                mean.abs() <= mean_bound,
                "{axis:?}: mean {mean} > {mean_bound}"
            );
            assert!(
                (var - s2).abs() <= var_bound,
                "{axis:?}: var {var} vs {s2} (bound {var_bound})"
            );
        }
    }

    /// Over many seeds at one instant the gust is zero-mean with variance
    /// sigma²: n = 2000 draws, standard errors sigma/sqrt(n) for the mean and
    /// about sigma² sqrt(2/n) = 3.2 % for the variance; 4 standard errors allowed.
    #[test]
    fn ensemble_over_seeds_is_zero_mean_sigma_squared() {
        let n = 2000;
        let mut s1 = [0.0; 3];
        let mut s2 = [0.0; 3];
        for seed in 0..n {
            let v = field(seed).velocity_m_s(17.0);
            for i in 0..3 {
                s1[i] += v[i];
                s2[i] += v[i] * v[i];
            }
        }
        let nf = n as f64;
        for i in 0..3 {
            let mean = s1[i] / nf;
            let var = s2[i] / nf - mean * mean;
            let sig2 = SIGMA[i] * SIGMA[i];
            assert!(
                mean.abs() < 4.0 * SIGMA[i] / nf.sqrt(),
                "axis {i}: mean {mean}"
            );
            assert!(
                (var / sig2 - 1.0).abs() < 4.0 * (2.0 / nf).sqrt(),
                "axis {i}: var {var}"
            );
        }
    }

    proptest! {
        #[test]
        fn finite_bounded_and_lipschitz(t in -1.0e5..1.0e5f64, seed in any::<u64>()) {
            let g = field(seed);
            let v = g.velocity_m_s(t);
            let h = 1e-3;
            let v2 = g.velocity_m_s(t + h);
            for axis in DrydenAxis::ALL {
                let i = axis.index();
                let a = g.amplitude_m_s(axis);
                let n = g.n_components() as f64;
                prop_assert!(v[i].is_finite());
                prop_assert!(v[i].abs() <= a * n + 1e-9);
                let lip: f64 = g.frequencies_rad_s(axis).iter().map(|w| a * w).sum();
                prop_assert!((v2[i] - v[i]).abs() <= lip * h * (1.0 + 1e-9) + 1e-9);
            }
        }

        #[test]
        fn gust_wrench_is_the_rotated_earth_force(
            t in 0.0..400.0f64, roll in -1.0..1.0f64, pitch in -1.0..1.0f64, yaw in -3.0..3.0f64,
        ) {
            let (s, k) = state_at(roll, pitch, yaw);
            let built = gust_model(9).build().unwrap();
            let w = built.wrench(t, &s, &k);
            let g = field(9);
            let f = g.force_earth_n(t);
            let v = g.velocity_m_s(t);
            let gains = [0.3, 0.4, 0.5];
            for i in 0..3 {
                prop_assert!((f.0[i] - gains[i] * v[i]).abs() <= 1e-12);
            }
            let back = k.r.mul_vec(Vec3([w[0], w[1], w[2]]));
            for i in 0..3 {
                prop_assert!((back.0[i] - f.0[i]).abs() <= 1e-12);
            }
            prop_assert_eq!(&w[3..], &[0.0; 3]);
        }
    }

    #[test]
    fn azimuth_turns_the_longitudinal_gust() {
        let m = DisturbanceModel::DrydenGust(disturbances::Dryden {
            sigma_m_s: [1.0, 0.0, 0.0],
            length_scale_m: [50.0; 3],
            airspeed_m_s: 10.0,
            n_components: 16,
            seed: 1,
            force_per_m_s: Some([1.0; 3]),
            azimuth_rad: std::f64::consts::FRAC_PI_2,
        });
        let BuiltDisturbance::DrydenGust(g) = m.build().unwrap() else {
            panic!()
        };
        for t in [0.0, 3.0, 77.0] {
            let v = g.velocity_m_s(t);
            let f = g.force_earth_n(t);
            assert_eq!((v[1], v[2]), (0.0, 0.0));
            assert!(f.0[0].abs() < 1e-15 && (f.0[1] - v[0]).abs() < 1e-15 && f.0[2] == 0.0);
        }
    }

    #[test]
    fn zero_sigma_switches_one_axis_off_and_keeps_the_others() {
        let a = field(4);
        let mut m = gust_model(4);
        if let DisturbanceModel::DrydenGust(disturbances::Dryden { sigma_m_s, .. }) = &mut m {
            sigma_m_s[1] = 0.0;
        }
        let BuiltDisturbance::DrydenGust(b) = m.build().unwrap() else {
            panic!()
        };
        let (va, vb) = (a.velocity_m_s(12.0), b.velocity_m_s(12.0));
        assert_eq!((vb[0], vb[1], vb[2]), (va[0], 0.0, va[2]));
    }

    #[test]
    fn for_sample_reseeds_gusts_only() {
        let seeds: HashSet<u64> = (0..1000)
            .map(|k| match gust_model(77).for_sample(k) {
                DisturbanceModel::DrydenGust(disturbances::Dryden { seed, .. }) => seed,
                _ => unreachable!(),
            })
            .collect();
        assert_eq!(seeds.len(), 1000);
        assert_eq!(gust_model(77).for_sample(5), gust_model(77).for_sample(5));
        let p = DisturbanceModel::paper_lateral();
        assert_eq!(p.for_sample(3), p);
    }

    #[test]
    fn mil_f_8785c_low_altitude_scales() {
        let m = DisturbanceModel::dryden_low_altitude(30.48, 5.0, 12.0, 32, 0, [0.1; 3]).unwrap();
        let DisturbanceModel::DrydenGust(disturbances::Dryden {
            sigma_m_s,
            length_scale_m,
            ..
        }) = m
        else {
            panic!()
        };
        // h = 100 ft: 0.177 + 0.0823 = 0.2593.
        let k: f64 = 0.2593;
        assert!((sigma_m_s[2] - 0.5).abs() < 1e-12);
        assert!((sigma_m_s[0] - 0.5 / k.powf(0.4)).abs() < 1e-12);
        assert!((length_scale_m[2] - 30.48).abs() < 1e-12);
        assert!((length_scale_m[0] - 100.0 / k.powf(1.2) * 0.3048).abs() < 1e-9);
        assert!(DisturbanceModel::dryden_low_altitude(1.0, 5.0, 12.0, 32, 0, [0.1; 3]).is_err());
        assert!(
            DisturbanceModel::dryden_low_altitude(f64::NAN, 5.0, 12.0, 32, 0, [0.1; 3]).is_err()
        );
    }
}

mod dispersion {
    use std::collections::HashSet;

    use airship_model::{AirshipParams, ParamId};
    use disturbances::{Dispersion, Distribution, Pcg64Mcg, sample_rng};
    use proptest::prelude::*;
    use rand::Rng;

    fn first_u64s(mut r: Pcg64Mcg) -> [u64; 4] {
        std::array::from_fn(|_| r.next_u64())
    }

    /// Golden values: any change to the seeding or the generator changes
    /// every Monte Carlo result, so it must be deliberate.
    #[test]
    fn sample_rng_golden_values() {
        assert_eq!(
            first_u64s(sample_rng(42, 0)),
            [
                5319161194218538811,
                14815954913181906644,
                9973547978353066115,
                12407457584811191323
            ],
        );
        assert_eq!(
            first_u64s(sample_rng(42, 7)),
            [
                6100129946725181546,
                729340388716694543,
                12739142581369692425,
                11825979214480492256
            ],
        );
    }

    #[test]
    fn dispersion_golden_values() {
        let p = Dispersion::paper().sample_at(42, 0);
        let got: Vec<f64> = ParamId::TABLE1[..3].iter().map(|&id| p.get(id)).collect();
        assert_eq!(
            got,
            [0.9365056918385849, 1.0909523575647866, 1.0122001357827821]
        );
        let tn = Dispersion {
            distribution: Distribution::TruncatedNormal {
                sigma: 0.05,
                bound: 0.15,
            },
            params: vec![ParamId::M, ParamId::IZ],
        };
        let p = tn.sample_at(42, 0);
        assert_eq!(
            [p.get(ParamId::M), p.get(ParamId::IZ)],
            [0.9561142101554109, 1.028390152063795]
        );
    }

    #[test]
    fn streams_for_different_samples_differ() {
        let firsts: HashSet<u64> = (0..10_000)
            .map(|k| first_u64s(sample_rng(42, k))[0])
            .collect();
        assert_eq!(firsts.len(), 10_000);
        let other_master: HashSet<u64> = (0..10_000)
            .map(|k| first_u64s(sample_rng(43, k))[0])
            .collect();
        assert!(firsts.is_disjoint(&other_master));
        assert_ne!(first_u64s(sample_rng(0, 1)), first_u64s(sample_rng(1, 0)));
    }

    proptest! {
        #[test]
        fn samples_lie_within_bounds(seed in any::<u64>(), k in any::<u64>(), hw in 0.0..0.99f64) {
            let d = Dispersion { distribution: Distribution::Uniform { half_width: hw }, params: ParamId::TABLE1.to_vec() };
            d.validate().unwrap();
            let p = d.sample_at(seed, k);
            for id in ParamId::TABLE1 {
                let f = p.get(id);
                prop_assert!(f >= 1.0 - hw && f <= 1.0 + hw, "{:?} = {}", id, f);
            }
            prop_assert_eq!(p.get(ParamId::BuoyancyRatio), 1.0);
        }

        #[test]
        fn truncated_normal_within_bound(seed in any::<u64>(), sigma in 0.01..1.0f64, bound in 0.01..0.99f64) {
            let d = Dispersion { distribution: Distribution::TruncatedNormal { sigma, bound }, params: ParamId::ALL.to_vec() };
            d.validate().unwrap();
            let p = d.sample_at(seed, 0);
            for id in ParamId::ALL {
                prop_assert!((p.get(id) - 1.0).abs() <= bound);
            }
        }

        #[test]
        fn sampling_is_a_pure_function_of_seed_and_index(seed in any::<u64>(), k in 0u64..1_000_000) {
            let d = Dispersion::paper();
            let a = d.sample_at(seed, k);
            // Other samples drawn before, in between, or on other threads do not matter.
            let _ = d.sample_at(seed, k + 1);
            let b = std::thread::spawn(move || Dispersion::paper().sample_at(seed, k)).join().unwrap();
            prop_assert_eq!(a, b);
            prop_assert_eq!(a, d.sample(&mut sample_rng(seed, k)));
        }
    }

    #[test]
    fn unlisted_params_keep_factor_one() {
        let d = Dispersion {
            distribution: Distribution::Uniform { half_width: 0.3 },
            params: vec![ParamId::IZ, ParamId::BuoyancyRatio],
        };
        let p = d.sample_at(1, 2);
        for id in ParamId::ALL {
            let f = p.get(id);
            if matches!(id, ParamId::IZ | ParamId::BuoyancyRatio) {
                assert!(f != 1.0 && (f - 1.0).abs() <= 0.3);
            } else {
                assert_eq!(f, 1.0, "{id:?}");
            }
        }
    }

    /// n = 13 x 20000 draws: the mean's standard error is
    /// (h / sqrt 3) / sqrt n, the variance's is sigma² sqrt(4/5 / n) for a
    /// uniform law (kurtosis 9/5); 4 standard errors allowed.
    #[test]
    fn uniform_sample_mean_and_std() {
        let hw = 0.15;
        let d = Dispersion::paper();
        let mut xs = Vec::new();
        for k in 0..20_000 {
            let p = d.sample_at(2024, k);
            xs.extend(ParamId::TABLE1.iter().map(|&id| p.get(id) - 1.0));
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
        let sd = hw / 3f64.sqrt();
        assert!(mean.abs() < 4.0 * sd / n.sqrt(), "mean {mean}");
        assert!(
            (var / (sd * sd) - 1.0).abs() < 4.0 * (0.8 / n).sqrt(),
            "var {var} vs {}",
            sd * sd
        );
        // Independence across parameters: the correlation of neighbours is small.
        let m = ParamId::TABLE1.len();
        let cov: f64 = xs
            .chunks(m)
            .map(|c| (c[0] - mean) * (c[1] - mean))
            .sum::<f64>()
            / (n / m as f64);
        assert!((cov / var).abs() < 4.0 / (n / m as f64).sqrt());
    }

    /// Truncated normal: mean 0 and the variance of the truncated law, computed
    /// here by quadrature, within 4 standard errors; both rejection branches.
    #[test]
    fn truncated_normal_moments() {
        for (sigma, bound) in [(0.05, 0.15), (0.3, 0.1)] {
            let d = Dispersion {
                distribution: Distribution::TruncatedNormal { sigma, bound },
                params: ParamId::TABLE1.to_vec(),
            };
            let mut xs = Vec::new();
            for k in 0..10_000 {
                let p = d.sample_at(99, k);
                xs.extend(ParamId::TABLE1.iter().map(|&id| p.get(id) - 1.0));
            }
            let n = xs.len() as f64;
            let mean = xs.iter().sum::<f64>() / n;
            let var = xs.iter().map(|x| x * x).sum::<f64>() / n;
            let (m, h) = (4000, 2.0 * bound / 4000.0);
            let (mut z, mut z2, mut z4) = (0.0, 0.0, 0.0);
            for j in 0..=m {
                let x = -bound + j as f64 * h;
                let w = if j == 0 || j == m {
                    1.0
                } else if j % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let phi = (-0.5 * x * x / (sigma * sigma)).exp() * w;
                z += phi;
                z2 += phi * x * x;
                z4 += phi * x.powi(4);
            }
            let (v_true, m4) = (z2 / z, z4 / z);
            let se_var = ((m4 - v_true * v_true) / n).sqrt();
            assert!(mean.abs() < 4.0 * (v_true / n).sqrt(), "mean {mean}");
            assert!((var - v_true).abs() < 4.0 * se_var, "var {var} vs {v_true}");
        }
    }

    #[test]
    fn sample_params_keeps_zero_nominals_zero() {
        let nominal = AirshipParams::paper();
        let p = Dispersion::paper().sample_params(&nominal, 5, 5).unwrap();
        assert_eq!(p.i_p_kg_m2, 0.0);
        assert_eq!(p.x_c_m, 0.0);
        assert_ne!(p.m_kg, nominal.m_kg);
        assert!((p.m_kg / nominal.m_kg - 1.0).abs() <= 0.15);
        assert_eq!(p.buoyancy_ratio, 1.0);
    }
}

mod validation {
    use airship_model::ParamId;
    use disturbances::{BodyAxis, Dispersion, Distribution, DisturbanceError, DisturbanceModel};

    use super::gust_model;

    fn field_of(r: Result<(), DisturbanceError>) -> String {
        match r {
            Err(DisturbanceError::InvalidParam { field, .. }) => field,
            Err(DisturbanceError::DuplicateParam { field, .. }) => field,
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    fn uniform(h: f64) -> Result<(), DisturbanceError> {
        Dispersion {
            distribution: Distribution::Uniform { half_width: h },
            params: vec![],
        }
        .validate()
    }

    fn tn(sigma: f64, bound: f64) -> Result<(), DisturbanceError> {
        Distribution::TruncatedNormal { sigma, bound }.validate()
    }

    #[test]
    fn distribution_bounds() {
        assert!(uniform(0.0).is_ok() && uniform(0.15).is_ok() && uniform(0.999).is_ok());
        for h in [f64::NAN, 1.0, 1.5, -0.1, f64::INFINITY] {
            // Through the dispersion, the path names its `distribution` field.
            assert_eq!(
                field_of(uniform(h)),
                "Dispersion.distribution.Uniform.half_width",
                "{h}"
            );
        }
        assert!(tn(0.05, 0.15).is_ok());
        for s in [f64::NAN, -1.0, 0.0, f64::INFINITY] {
            assert_eq!(field_of(tn(s, 0.15)), "TruncatedNormal.sigma", "{s}");
        }
        for b in [f64::NAN, 0.0, 1.0, -0.2] {
            assert_eq!(field_of(tn(0.05, b)), "TruncatedNormal.bound", "{b}");
        }
    }

    #[test]
    fn duplicate_param() {
        let d = Dispersion {
            distribution: Distribution::default(),
            params: vec![ParamId::M, ParamId::IZ, ParamId::M],
        };
        match d.validate() {
            Err(DisturbanceError::DuplicateParam { field, param }) => {
                assert_eq!((field.as_str(), param), ("Dispersion.params[2]", "m_kg"));
            }
            other => panic!("{other:?}"),
        }
        assert!(Dispersion::paper().validate().is_ok());
    }

    #[test]
    fn model_fields() {
        let set = |f: &dyn Fn(&mut DisturbanceModel)| {
            let mut m = gust_model(1);
            f(&mut m);
            field_of(m.validate())
        };
        macro_rules! gust_field {
            ($name:ident, $val:expr) => {
                set(&|m| {
                    if let DisturbanceModel::DrydenGust(disturbances::Dryden { $name, .. }) = m {
                        *$name = $val;
                    }
                })
            };
        }
        assert!(gust_model(1).validate().is_ok());
        assert_eq!(
            gust_field!(length_scale_m, [20.0, 0.0, 10.0]),
            "DrydenGust.length_scale_m[1]"
        );
        assert_eq!(
            gust_field!(length_scale_m, [20.0, 20.0, -1.0]),
            "DrydenGust.length_scale_m[2]"
        );
        assert_eq!(
            gust_field!(sigma_m_s, [f64::NAN, 1.0, 1.0]),
            "DrydenGust.sigma_m_s[0]"
        );
        assert_eq!(
            gust_field!(sigma_m_s, [1.0, -1.0, 1.0]),
            "DrydenGust.sigma_m_s[1]"
        );
        assert_eq!(gust_field!(airspeed_m_s, 0.0), "DrydenGust.airspeed_m_s");
        assert_eq!(gust_field!(n_components, 0), "DrydenGust.n_components");
        assert_eq!(gust_field!(n_components, 5000), "DrydenGust.n_components");
        assert_eq!(
            gust_field!(force_per_m_s, Some([0.1, 0.1, f64::NAN])),
            "DrydenGust.force_per_m_s[2]"
        );
        assert_eq!(
            gust_field!(azimuth_rad, f64::INFINITY),
            "DrydenGust.azimuth_rad"
        );
        let bad = DisturbanceModel::BodySinusoid {
            axis: BodyAxis::Sway,
            amplitude: f64::NAN,
            omega_rad_s: 1.0,
            phase_rad: 0.0,
        };
        assert_eq!(field_of(bad.validate()), "BodySinusoid.amplitude");
        assert!(bad.build().is_err());
        let bad = DisturbanceModel::ConstantEarthForce {
            force_n: [0.0, f64::NEG_INFINITY, 0.0],
        };
        assert_eq!(field_of(bad.validate()), "ConstantEarthForce.force_n[1]");
        // The message carries field, value and reason.
        let msg = gust_model(1).for_sample(0);
        assert!(msg.validate().is_ok());
        let e = DisturbanceModel::ConstantBody {
            wrench: [f64::NAN; 6],
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("ConstantBody.wrench[0]"), "{e}");
    }
}

mod ron_files {
    use airship_model::ParamId;
    use disturbances::{BodyAxis, Dispersion, Distribution, DisturbanceModel, DisturbanceSet};

    #[test]
    fn models_as_a_user_writes_them() {
        // Scenario files enable both by default (the Dryden variants and
        // the laws are newtype variants of a struct; a gust's force gains
        // are an option, written bare).
        let text = r#"#![enable(unwrap_variant_newtypes, implicit_some)]
        [
            BodySinusoid(axis: Sway, amplitude: 0.2, omega_rad_s: 0.0314159, phase_rad: 0.0),
            ConstantBody(wrench: (0.0, 0.0, 0.0, 0.0, 0.0, 0.1)),
            ConstantEarthForce(force_n: (1.0, -0.5, 0.0)),
            DrydenGust(
                sigma_m_s: (1.0, 1.0, 0.5),
                length_scale_m: (100.0, 100.0, 10.0),
                airspeed_m_s: 15.0,
                n_components: 64,
                seed: 7,
                force_per_m_s: (0.2, 0.2, 0.2),
            ),
        ]"#;
        let ms: Vec<DisturbanceModel> = ron::from_str(text).unwrap();
        assert_eq!(ms.len(), 4);
        // A gust's force gains are required, and a wind has none: both
        // refused as they are read, where they are written.
        let gust = "#![enable(unwrap_variant_newtypes, implicit_some)]\nDrydenGust(sigma_m_s: (1, 1, 1), length_scale_m: (1, 1, 1), airspeed_m_s: 1, n_components: 4, seed: 1)";
        let e = ron::from_str::<DisturbanceModel>(gust).unwrap_err();
        assert!(e.to_string().contains("give its force_per_m_s"), "{e}");
        let wind = "#![enable(unwrap_variant_newtypes, implicit_some)]\nDrydenWind(sigma_m_s: (1, 1, 1), length_scale_m: (1, 1, 1), airspeed_m_s: 1, n_components: 4, seed: 1, force_per_m_s: (1, 1, 1))";
        let e = ron::from_str::<DisturbanceModel>(wind).unwrap_err();
        assert!(e.to_string().contains("takes no force_per_m_s"), "{e}");
        assert_eq!(e.span.start.line, 2, "{e}");
        assert_eq!(
            ms[0],
            DisturbanceModel::BodySinusoid {
                axis: BodyAxis::Sway,
                amplitude: 0.2,
                omega_rad_s: 0.0314159,
                phase_rad: 0.0
            }
        );
        assert_eq!(
            ms[1],
            DisturbanceModel::ConstantBody {
                wrench: [0.0, 0.0, 0.0, 0.0, 0.0, 0.1]
            }
        );
        assert_eq!(
            ms[2],
            DisturbanceModel::ConstantEarthForce {
                force_n: [1.0, -0.5, 0.0]
            }
        );
        assert!(matches!(
            ms[3],
            DisturbanceModel::DrydenGust(disturbances::Dryden {
                seed: 7,
                azimuth_rad: 0.0,
                ..
            })
        ));
        DisturbanceSet::from_models(&ms).unwrap();
        // Round trip.
        let back: Vec<DisturbanceModel> = ron::from_str(&ron::to_string(&ms).unwrap()).unwrap();
        assert_eq!(back, ms);
        let paper: DisturbanceModel =
            ron::from_str(&ron::to_string(&DisturbanceModel::paper_lateral()).unwrap()).unwrap();
        assert_eq!(paper, DisturbanceModel::paper_lateral());
    }

    #[test]
    fn unknown_fields_and_names_are_rejected() {
        for bad in [
            "[BodySinusoid(axis: Sway, amplitude: 0.2, omega_rad_s: 0.03, phase_rad: 0.0, offset: 1.0)]",
            "[BodySinusoid(axis: Sideways, amplitude: 0.2, omega_rad_s: 0.03, phase_rad: 0.0)]",
            "[BodySinusoid(axis: Sway, amplitude: 0.2, omega_rad_s: 0.03)]",
            "[ConstantEarthForce(force: (1.0, 0.0, 0.0))]",
            "[Gust(seed: 1)]",
        ] {
            assert!(
                ron::from_str::<Vec<DisturbanceModel>>(bad).is_err(),
                "{bad}"
            );
        }
        for bad in [
            "(distribution: Uniform(half_width: 0.1), params: [m_kg], spread: 2)",
            "(distribution: Uniform(half_width: 0.1, sigma: 0.1))",
            "(distribution: Gaussian(sigma: 0.1))",
            "(params: [mass])",
        ] {
            assert!(ron::from_str::<Dispersion>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn dispersion_as_a_user_writes_it() {
        let d: Dispersion = ron::from_str(
            "(distribution: TruncatedNormal(sigma: 0.05, bound: 0.15), params: [m_kg, i_z_kg_m2, buoyancy_ratio])",
        )
        .unwrap();
        assert_eq!(
            d.distribution,
            Distribution::TruncatedNormal {
                sigma: 0.05,
                bound: 0.15
            }
        );
        assert_eq!(d.params, [ParamId::M, ParamId::IZ, ParamId::BuoyancyRatio]);
        d.validate().unwrap();
        let defaulted: Dispersion =
            ron::from_str("(distribution: Uniform(half_width: 0.15))").unwrap();
        assert_eq!(defaulted, Dispersion::paper());
        let empty: Dispersion = ron::from_str("()").unwrap();
        assert_eq!(empty, Dispersion::paper());
        let back: Dispersion = ron::from_str(&ron::to_string(&d).unwrap()).unwrap();
        assert_eq!(back, d);
    }
}

mod time_parts {
    use disturbances::{Disturbance, DisturbanceModel, DisturbanceSet};
    use proptest::prelude::*;

    use super::*;

    proptest! {
        /// The time-only split reproduces the full wrench of every built-in
        /// model, so an integrator may cache it per stage time.
        #[test]
        fn time_parts_reproduce_the_wrench(
            t in 0.0..500.0f64,
            roll in -1.0..1.0f64, pitch in -1.2..1.2f64, yaw in -3.0..3.0f64,
            f in [-5.0..5.0f64, -5.0..5.0f64, -5.0..5.0f64],
        ) {
            let set = DisturbanceSet::from_models(&[
                DisturbanceModel::paper_lateral(),
                DisturbanceModel::ConstantBody { wrench: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6] },
                DisturbanceModel::ConstantEarthForce { force_n: f },
                gust_model(3),
            ]).unwrap();
            let (s, k) = state_at(roll, pitch, yaw);
            let parts = set.time_parts(t).expect("built-in models are time-only");
            let a = parts.apply(&k);
            let b = set.wrench(t, &s, &k);
            for i in 0..6 {
                prop_assert!((a[i] - b[i]).abs() <= 1e-12 * (1.0 + b[i].abs()), "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn a_state_dependent_custom_member_opts_out() {
        let set = DisturbanceSet::paper().with_custom(|_t: f64, s: &State, _k: &Kinematics| {
            let mut w = [0.0; 6];
            w[0] = -0.1 * s.nu[0];
            w
        });
        assert!(set.time_parts(1.0).is_none());
        assert!(DisturbanceSet::paper().time_parts(1.0).is_some());
    }
}

mod wind {
    use disturbances::{Disturbance, DisturbanceModel, DisturbanceSet};
    use proptest::prelude::*;

    use super::*;

    fn dryden_wind(seed: u64) -> DisturbanceModel {
        DisturbanceModel::DrydenWind(disturbances::Dryden {
            sigma_m_s: [1.5, 1.5, 1.0],
            length_scale_m: [20.0, 20.0, 10.0],
            airspeed_m_s: 10.0,
            n_components: 64,
            seed,
            force_per_m_s: None,
            azimuth_rad: 0.7,
        })
    }

    fn steady(w: [f64; 3]) -> DisturbanceModel {
        DisturbanceModel::SteadyWind { velocity_m_s: w }
    }

    #[test]
    fn winds_are_air_not_wrenches_and_add_up() {
        let set = DisturbanceSet::from_models(&[
            DisturbanceModel::paper_lateral(),
            steady([2.0, -1.0, 0.0]),
            steady([0.5, 0.5, 0.1]),
        ])
        .unwrap();
        let (s, k) = paper_state();
        // The wrench is the paper's force alone, in both forms.
        let paper = DisturbanceSet::paper();
        assert_eq!(set.wrench(3.0, &s, &k), paper.wrench(3.0, &s, &k));
        assert_eq!(set.time_parts(3.0), paper.time_parts(3.0));
        let air = set.air(3.0).expect("a wind");
        assert_eq!(air.velocity_m_s.0, [2.5, -0.5, 0.1]);
        assert_eq!(air.acceleration_m_s2.0, [0.0; 3]);
        assert!(set.has_wind() && !paper.has_wind() && paper.air(3.0).is_none());
    }

    #[test]
    fn still_winds_leave_the_air_still() {
        let mut calm = dryden_wind(3);
        if let DisturbanceModel::DrydenWind(disturbances::Dryden { sigma_m_s, .. }) = &mut calm {
            *sigma_m_s = [0.0; 3];
        }
        let set = DisturbanceSet::from_models(&[steady([0.0; 3]), calm]).unwrap();
        assert!(!set.has_wind());
        assert!(set.air(0.0).is_none());
        assert_eq!(set.len(), 2);
    }

    #[test]
    fn the_dryden_wind_is_the_gusts_velocity_turned_by_its_azimuth() {
        // The same spectrum and seed as a DrydenGust: the same realisation,
        // sampled at knots and interpolated.
        let gust = DisturbanceModel::DrydenGust(disturbances::Dryden {
            sigma_m_s: [1.5, 1.5, 1.0],
            length_scale_m: [20.0, 20.0, 10.0],
            airspeed_m_s: 10.0,
            n_components: 64,
            seed: 9,
            force_per_m_s: Some([1.0; 3]),
            azimuth_rad: 0.7,
        });
        let gust = DisturbanceSet::from_models(&[gust]).unwrap();
        let wind = DisturbanceSet::from_models(&[dryden_wind(9)]).unwrap();
        // Exactly at the first knot, to the interpolation's 1e-5 between.
        let at = |t: f64| {
            (
                gust.time_parts(t).unwrap().earth_force_n,
                wind.air(t).unwrap().velocity_m_s,
            )
        };
        let (f, v) = at(0.0);
        assert_eq!(f, v);
        for t in [1.25, 77.0, 399.9] {
            let (f, v) = at(t);
            for i in 0..3 {
                assert!(
                    (f.0[i] - v.0[i]).abs() < 1e-5 * 1.5,
                    "t = {t}: {f:?} vs {v:?}"
                );
            }
        }
    }

    proptest! {
        #[test]
        fn the_winds_acceleration_is_its_velocitys_derivative(t in 0.0..1.0e3f64, seed in 0u64..20) {
            let set = DisturbanceSet::from_models(&[dryden_wind(seed), steady([3.0, 1.0, 0.0])]).unwrap();
            let h = 1e-5;
            let (a, b) = (set.air(t - h).unwrap(), set.air(t + h).unwrap());
            let fd = (b.velocity_m_s - a.velocity_m_s) * (0.5 / h);
            let an = set.air(t).unwrap().acceleration_m_s2;
            // Central differences err by h² v''' / 6: about 2e-6 m/s² for
            // the fastest component here (80 rad/s, the vertical axis' top
            // power bin), and by rounding, 1e-16 |v| / h.
            for i in 0..3 {
                prop_assert!((fd.0[i] - an.0[i]).abs() < 1e-4 * (1.0 + an.0[i].abs()), "{fd:?} vs {an:?}");
            }
        }
    }

    #[test]
    fn each_sample_gets_its_own_dryden_wind() {
        let m = dryden_wind(5);
        let (a, b) = (m.for_sample(0), m.for_sample(1));
        assert_ne!(a, b);
        assert_eq!(a, m.for_sample(0));
        let air = |m: &DisturbanceModel| {
            DisturbanceSet::from_models(std::slice::from_ref(m))
                .unwrap()
                .air(10.0)
                .unwrap()
                .velocity_m_s
        };
        assert_ne!(air(&a), air(&b));
        // A steady wind is the same for every sample.
        assert_eq!(
            steady([1.0, 0.0, 0.0]).for_sample(4),
            steady([1.0, 0.0, 0.0])
        );
    }

    #[test]
    fn bad_winds_are_named() {
        let e = DisturbanceSet::from_models(&[
            DisturbanceModel::paper_lateral(),
            steady([1.0, f64::NAN, 0.0]),
        ])
        .unwrap_err()
        .to_string();
        assert!(e.contains("[1].SteadyWind.velocity_m_s[1]"), "{e}");
        let mut bad = dryden_wind(1);
        if let DisturbanceModel::DrydenWind(disturbances::Dryden { length_scale_m, .. }) = &mut bad
        {
            length_scale_m[2] = -1.0;
        }
        let e = DisturbanceSet::from_models(&[bad]).unwrap_err().to_string();
        assert!(e.contains("[0].DrydenWind.length_scale_m[2]"), "{e}");
        assert!(!e.contains("DrydenGust"), "{e}");
    }
}

mod wind_table {
    use disturbances::{BuiltDisturbance, Disturbance, DisturbanceModel, DisturbanceSet};
    use proptest::prelude::*;

    /// A Dryden wind at 2 m/s through the turbulence.
    fn spectrum(
        sigma_m_s: [f64; 3],
        length_scale_m: [f64; 3],
        n_components: usize,
        seed: u64,
        azimuth_rad: f64,
    ) -> DisturbanceModel {
        DisturbanceModel::DrydenWind(disturbances::Dryden {
            sigma_m_s,
            length_scale_m,
            airspeed_m_s: 2.0,
            n_components,
            seed,
            force_per_m_s: None,
            azimuth_rad,
        })
    }

    const SIGMA: [f64; 3] = [0.6, 0.6, 0.35];
    const L: [f64; 3] = [200.0, 200.0, 50.0];

    fn model(seed: u64) -> DisturbanceModel {
        spectrum(SIGMA, L, 64, seed, 0.3)
    }

    proptest! {
        // The table is a cache: the same bits before, inside and past it.
        #[test]
        fn a_tabulated_wind_gives_the_bits_of_an_untabulated_one(t in 0.0..150.0f64, seed in 0u64..8) {
            let plain = DisturbanceSet::from_models(&[model(seed)]).unwrap();
            let mut table = plain.clone();
            table.tabulate(100.0);
            let (a, b) = (plain.air(t).unwrap(), table.air(t).unwrap());
            for i in 0..3 {
                prop_assert_eq!(a.velocity_m_s.0[i].to_bits(), b.velocity_m_s.0[i].to_bits());
                prop_assert_eq!(a.acceleration_m_s2.0[i].to_bits(), b.acceleration_m_s2.0[i].to_bits());
            }
        }

        // Between its knots the wind is the spectral sum to 1e-5 of its
        // intensity, and so is its acceleration to the gust's own scale.
        #[test]
        fn the_wind_interpolates_the_spectral_sum(t in 0.0..400.0f64, seed in 0u64..8) {
            let built = model(seed).build().unwrap();
            let BuiltDisturbance::DrydenWind(w) = &built else { panic!("{built:?}") };
            let (v, a) = w.at(t);
            let v_exact = w.gust().velocity_earth_m_s(t);
            let a_exact = w.gust().acceleration_earth_m_s2(t);
            for i in 0..3 {
                prop_assert!((v.0[i] - v_exact.0[i]).abs() < 1e-5 * 0.6, "{v:?} vs {v_exact:?}");
                prop_assert!((a.0[i] - a_exact.0[i]).abs() < 1e-3 * 0.6, "{a:?} vs {a_exact:?}");
            }
        }
    }

    #[test]
    fn a_table_covers_the_horizon_within_its_cap() {
        let mut slow = spectrum(SIGMA, L, 1, 3, 0.0).build().unwrap();
        let BuiltDisturbance::DrydenWind(w) = &mut slow else {
            panic!("{slow:?}")
        };
        assert_eq!(w.tabulated_intervals(), 0);
        w.tabulate(400.0);
        let h = w.knot_dt_s();
        assert_eq!(w.tabulated_intervals(), (400.0 / h).ceil() as usize + 1);
        // A horizon of years asks for more than the cap: the cap is kept.
        w.tabulate(1e9);
        let cap = disturbances::WindField::MAX_TABULATED_INTERVALS;
        assert_eq!(w.tabulated_intervals(), cap);
        // Past the table the wind is computed, and continuous across.
        let t = cap as f64 * h;
        let (a, b) = (w.at(t - 1e-9).0, w.at(t + 1e-9).0);
        assert!((a - b).norm() < 1e-6, "{a:?} vs {b:?}");
    }

    #[test]
    fn knots_follow_the_fastest_component() {
        let built = model(1).build().unwrap();
        let BuiltDisturbance::DrydenWind(w) = &built else {
            panic!("{built:?}")
        };
        let omega_max = disturbances::DrydenAxis::ALL
            .iter()
            .flat_map(|&a| w.gust().frequencies_rad_s(a).to_vec())
            .fold(0.0, f64::max);
        assert!(
            0.25 / omega_max > 1e-3 && 0.25 / omega_max < 0.1,
            "{omega_max}"
        );
        assert_eq!(w.knot_dt_s(), 0.25 / omega_max);
        // A still axis does not count; a slow spectrum is capped at 0.1 s,
        // a fast one at 1 ms.
        let knot = |sigma: [f64; 3], l: [f64; 3], n: usize| match spectrum(sigma, l, n, 1, 0.0)
            .build()
            .unwrap()
        {
            BuiltDisturbance::DrydenWind(w) => w.knot_dt_s(),
            other => panic!("{other:?}"),
        };
        let vertical_off = knot([0.6, 0.6, 0.0], [200.0, 200.0, 50.0], 64);
        assert!(vertical_off > w.knot_dt_s(), "{vertical_off}");
        assert_eq!(knot([0.6; 3], [5000.0; 3], 4), 0.1);
        assert_eq!(knot([0.6; 3], [1.0; 3], 4096), 1e-3);
    }
}

/// A correlated Gaussian dispersion (what `airship-sim identify` writes):
/// its draws have the covariance asked for, stay within the bound, are a
/// pure function of `(seed, sample)`, and a malformed one is refused at
/// its field.
#[test]
fn gaussian_dispersion_draws_its_covariance() {
    use airship_model::ParamId;
    use disturbances::Dispersion;
    let d: Dispersion = ron::from_str(
        "(distribution: Gaussian(sigma: [0.02, 0.05, 0.01], correlation: [[1.0, -0.6, 0.2], [-0.6, 1.0, 0.0], [0.2, 0.0, 1.0]], bound: 0.3), params: [m_kg, i_z_kg_m2, buoyancy_ratio])",
    )
    .unwrap();
    d.validate().unwrap();
    let n = 20_000u64;
    let ids = [ParamId::M, ParamId::IZ, ParamId::BuoyancyRatio];
    let draws: Vec<[f64; 3]> = (0..n)
        .map(|k| {
            let p = d.sample_at(9, k);
            ids.map(|id| p.get(id) - 1.0)
        })
        .collect();
    let sigma = [0.02, 0.05, 0.01];
    let rho = [[1.0, -0.6, 0.2], [-0.6, 1.0, 0.0], [0.2, 0.0, 1.0]];
    for i in 0..3 {
        for j in 0..3 {
            let c = draws.iter().map(|x| x[i] * x[j]).sum::<f64>() / n as f64;
            let want = sigma[i] * sigma[j] * rho[i][j];
            // 4 standard errors of a sample covariance.
            let se = 4.0 * sigma[i] * sigma[j] * ((1.0 + rho[i][j] * rho[i][j]) / n as f64).sqrt();
            assert!((c - want).abs() < se, "cov[{i}][{j}] = {c} vs {want}");
        }
    }
    assert!(draws.iter().all(|x| x.iter().all(|v| v.abs() <= 0.3)));
    // A bound at 2 sigma of i_z truncates: every draw within it.
    let tight: Dispersion = ron::from_str(
        "(distribution: Gaussian(sigma: [0.02, 0.05], correlation: [[1.0, -0.6], [-0.6, 1.0]], bound: 0.1), params: [m_kg, i_z_kg_m2])",
    )
    .unwrap();
    tight.validate().unwrap();
    assert!((0..2000).all(|k| {
        let p = tight.sample_at(1, k);
        (p.get(ParamId::IZ) - 1.0).abs() <= 0.1 && (p.get(ParamId::M) - 1.0).abs() <= 0.1
    }));
    assert_eq!(
        d.sample_at(9, 17),
        d.sample(&mut disturbances::sample_rng(9, 17)),
        "a pure function of (seed, sample)"
    );
    // Refusals name the field.
    let refused = |text: &str| {
        let d: Dispersion = ron::from_str(text).unwrap();
        d.validate().unwrap_err().to_string()
    };
    let e = refused(
        "(distribution: Gaussian(sigma: [0.02], correlation: [[1.0]], bound: 0.1), params: [m_kg, i_z_kg_m2])",
    );
    assert!(
        e.contains("Gaussian.sigma") && e.contains("one entry per listed parameter"),
        "{e}"
    );
    let e = refused(
        "(distribution: Gaussian(sigma: [0.02, 0.01], correlation: [[1.0, 0.5], [0.4, 1.0]], bound: 0.1), params: [m_kg, i_z_kg_m2])",
    );
    assert!(
        e.contains("Gaussian.correlation[0][1]") && e.contains("symmetric"),
        "{e}"
    );
    let e = refused(
        "(distribution: Gaussian(sigma: [0.02, 0.01], correlation: [[1.0, 1.0], [1.0, 1.0]], bound: 0.1), params: [m_kg, i_z_kg_m2])",
    );
    assert!(e.contains("positive definite"), "{e}");
    let e = refused(
        "(distribution: Gaussian(sigma: [0.02, -0.01], correlation: [[1.0, 0.0], [0.0, 1.0]], bound: 0.1), params: [m_kg, i_z_kg_m2])",
    );
    assert!(e.contains("Gaussian.sigma[1]"), "{e}");
    let e = refused(
        "(distribution: Gaussian(sigma: [0.02, 0.01], correlation: [[1.0, 0.0], [0.0, 1.0]], bound: 1.5), params: [m_kg, i_z_kg_m2])",
    );
    assert!(e.contains("Gaussian.bound"), "{e}");
}
