//! Property tests of the airship model (issue 2): kinematics, the
//! skew-symmetry of C, energy conservation, earth/body agreement, `J_dot V`
//! against finite differences, `M_eta` structure, and parameter errors.

use airship_model::{
    Airship, AirshipParams, Damping, Kinematics, ModelError, ParamId, Perturbation, Plant,
    Regressor, State, THETA_LEN, THETA_NAMES, Vec6, theta, theta_box,
};
use proptest::prelude::*;

fn angles() -> impl Strategy<Value = [f64; 3]> {
    [-3.0..3.0f64, -1.45..1.45f64, -3.2..3.2f64]
}

fn state_strategy() -> impl Strategy<Value = State> {
    (
        [-200.0..200.0f64, -200.0..200.0f64, -50.0..50.0f64],
        angles(),
        [-20.0..20.0f64, -10.0..10.0f64, -10.0..10.0f64],
        [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64],
    )
        .prop_map(|(p, a, v, w)| State {
            eta: [p[0], p[1], p[2], a[0], a[1], a[2]],
            nu: [v[0], v[1], v[2], w[0], w[1], w[2]],
        })
}

/// Table 1 with every parameter scaled by an independent factor in
/// [0.5, 1.5], an off-centre centre of buoyancy and a buoyancy ratio near 1.
fn params_strategy() -> impl Strategy<Value = AirshipParams> {
    (
        proptest::collection::vec(0.5..1.5f64, 14),
        [-0.1..0.1f64, -0.1..0.1f64],
    )
        .prop_map(|(f, cb)| {
            let mut p = AirshipParams::paper();
            p.x_c_m = cb[0];
            p.y_c_m = cb[1];
            let mut pert = Perturbation::identity();
            for (id, fi) in ParamId::ALL.iter().zip(&f) {
                pert.set(*id, *fi);
            }
            p.perturbed(&pert)
                .expect("factors in [0.5, 1.5] keep Table 1 valid")
        })
}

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

fn rk4(airship: &Airship, s: &State, h: f64) -> State {
    let zero = [0.0; 6];
    rk4_of(
        |x| airship.derivative(x, &Kinematics::new(&x.eta).unwrap(), &zero),
        s,
        h,
    )
}

/// One classical RK4 step of `d/dt x = f(x)`.
fn rk4_of(f: impl Fn(&State) -> State, s: &State, h: f64) -> State {
    let k1 = f(s);
    let k2 = f(&s.add_scaled(h / 2.0, &k1));
    let k3 = f(&s.add_scaled(h / 2.0, &k2));
    let k4 = f(&s.add_scaled(h, &k3));
    let mut out = *s;
    for i in 0..6 {
        out.eta[i] += h / 6.0 * (k1.eta[i] + 2.0 * k2.eta[i] + 2.0 * k3.eta[i] + k4.eta[i]);
        out.nu[i] += h / 6.0 * (k1.nu[i] + 2.0 * k2.nu[i] + 2.0 * k3.nu[i] + k4.nu[i]);
    }
    out
}

fn matmul6(a: &[[f64; 6]; 6], b: &[[f64; 6]; 6]) -> [[f64; 6]; 6] {
    let mut out = [[0.0; 6]; 6];
    for i in 0..6 {
        for j in 0..6 {
            out[i][j] = (0..6).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

fn rel_err(a: &Vec6, b: &Vec6) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let den: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    num / den.max(1.0)
}

proptest! {
    #[test]
    fn rotation_is_orthonormal_with_unit_determinant(a in angles()) {
        let kin = Kinematics::new(&[0.0, 0.0, 0.0, a[0], a[1], a[2]]).unwrap();
        let rrt = kin.r.mul_mat(&kin.r.transpose());
        for i in 0..3 {
            for j in 0..3 {
                let expect = if i == j { 1.0 } else { 0.0 };
                prop_assert!((rrt.0[i][j] - expect).abs() < 1e-14);
            }
        }
        prop_assert!((kin.r.det() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn t_times_t_inverse_is_identity(a in angles()) {
        let kin = Kinematics::new(&[0.0, 0.0, 0.0, a[0], a[1], a[2]]).unwrap();
        let p = kin.t.mul_mat(&kin.t_inv);
        let q = kin.t_inv.mul_mat(&kin.t);
        // T grows like 1/cos(pitch): scale the tolerance with it.
        let tol = 1e-14 / (kin.cp * kin.cp);
        for i in 0..3 {
            for j in 0..3 {
                let expect = if i == j { 1.0 } else { 0.0 };
                prop_assert!((p.0[i][j] - expect).abs() < tol);
                prop_assert!((q.0[i][j] - expect).abs() < tol);
            }
        }
    }

    #[test]
    fn j_inverse_and_j_transpose_round_trip(s in state_strategy(), u in vec6(10.0)) {
        let kin = Kinematics::new(&s.eta).unwrap();
        let back = kin.body_velocity(&kin.eta_dot(&s.nu));
        prop_assert!(rel_err(&back, &s.nu) < 1e-12);
        let u_back = kin.u_from_tau(&kin.tau_from_u(&u));
        prop_assert!(rel_err(&u_back, &u) < 1e-12);
    }

    #[test]
    fn coriolis_does_no_work(p in params_strategy(), s in state_strategy()) {
        let a = Airship::new(p).unwrap();
        let c = a.coriolis(&s.nu);
        let work: f64 = c.iter().zip(&s.nu).map(|(x, y)| x * y).sum();
        let scale: f64 = c.iter().map(|x| x.abs()).sum::<f64>()
            * s.nu.iter().map(|x| x.abs()).sum::<f64>();
        prop_assert!(work.abs() <= 1e-14 * scale.max(1e-300), "V^T C V = {work}");
    }

    #[test]
    fn earth_and_body_forms_agree(p in params_strategy(), s in state_strategy(), u in vec6(50.0)) {
        let a = Airship::new(p).unwrap();
        let kin = Kinematics::new(&s.eta).unwrap();
        // eta_ddot from the body model under tau = J^T u ...
        let eta_ddot = a.earth_acceleration(&s, &kin, &u);
        // ... satisfies M_eta eta_ddot + N_eta eta_dot + G_eta = u.
        let e = a.earth_terms(&s, &kin);
        let lhs = e.mul_m_eta(&eta_ddot);
        let bias = e.bias();
        let mut sum = [0.0; 6];
        for i in 0..6 {
            sum[i] = lhs[i] + bias[i];
        }
        prop_assert!(rel_err(&sum, &u) < 1e-9, "{sum:?} vs {u:?}");
        // The fused inverse dynamics gives the same u.
        let u2 = a.earth_inverse_dynamics(&s, &kin, &eta_ddot);
        prop_assert!(rel_err(&u2, &u) < 1e-9);
    }

    #[test]
    fn earth_mass_matrix_is_spd_and_inverted(p in params_strategy(), s in state_strategy()) {
        let a = Airship::new(p).unwrap();
        let kin = Kinematics::new(&s.eta).unwrap();
        let e = a.earth_terms(&s, &kin);
        let m = e.m_eta_dense();
        let mi = e.m_eta_inv_dense();
        for i in 0..6 {
            for j in 0..6 {
                prop_assert!((m[i][j] - m[j][i]).abs() <= 1e-12 * m[i][i].abs().max(m[j][j].abs()));
            }
        }
        // Positive definite: leading principal minors of each 3x3 block > 0.
        for b in [&e.m_eta_pos, &e.m_eta_att] {
            let m2 = b.0[0][0] * b.0[1][1] - b.0[0][1] * b.0[1][0];
            prop_assert!(b.0[0][0] > 0.0 && m2 > 0.0 && b.det() > 0.0);
        }
        let prod = matmul6(&m, &mi);
        let tol = 1e-12 / (kin.cp * kin.cp);
        for i in 0..6 {
            for j in 0..6 {
                let expect = if i == j { 1.0 } else { 0.0 };
                prop_assert!((prod[i][j] - expect).abs() < tol, "({i},{j}) = {}", prod[i][j]);
            }
        }
    }

    #[test]
    fn jdot_v_matches_finite_difference(s in state_strategy()) {
        // Along eta(t) with eta_dot = J V, d/dt (J(eta(t)) V) at fixed V is J_dot V.
        let kin = Kinematics::new(&s.eta).unwrap();
        let eta_dot = kin.eta_dot(&s.nu);
        let h = 1e-5;
        let at = |dt: f64| {
            let mut eta = s.eta;
            for i in 0..6 {
                eta[i] += dt * eta_dot[i];
            }
            Kinematics::new(&eta).unwrap().eta_dot(&s.nu)
        };
        let plus = at(h);
        let minus = at(-h);
        let mut fd = [0.0; 6];
        for i in 0..6 {
            fd[i] = (plus[i] - minus[i]) / (2.0 * h);
        }
        let jd = kin.jdot_nu(&s.nu);
        prop_assert!(rel_err(&jd, &fd) < 1e-6, "{jd:?} vs {fd:?}");
    }

    #[test]
    fn restoring_force_is_the_gradient_of_the_potential(p in params_strategy(), s in state_strategy()) {
        // g(eta) . V = dU/dt along eta_dot = J V.
        let a = Airship::new(p).unwrap();
        let kin = Kinematics::new(&s.eta).unwrap();
        let g = a.restoring(&kin);
        let power: f64 = g.iter().zip(&s.nu).map(|(x, y)| x * y).sum();
        let eta_dot = kin.eta_dot(&s.nu);
        let h = 1e-6;
        let u_at = |dt: f64| {
            let mut eta = s.eta;
            for i in 0..6 {
                eta[i] += dt * eta_dot[i];
            }
            a.potential_energy(&eta, &Kinematics::new(&eta).unwrap())
        };
        let du_dt = (u_at(h) - u_at(-h)) / (2.0 * h);
        let scale = a.weight_buoyancy_n().0 * s.nu.iter().map(|x| x.abs()).sum::<f64>();
        prop_assert!((power - du_dt).abs() < 1e-6 * scale.max(1.0), "{power} vs {du_dt}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn energy_is_conserved_without_input_or_damping(
        p in params_strategy(),
        s in state_strategy(),
        beta in 0.98..1.02f64,
        zc in -0.2..-0.01f64,
    ) {
        let mut p = p;
        p.buoyancy_ratio = beta;
        p.z_c_m = zc;
        // The centre of buoyancy mostly above the CG (a tilted equilibrium
        // within about 11 degrees), so the swing stays far from gimbal lock.
        p.x_c_m = p.x_c_m.clamp(-0.2 * zc.abs(), 0.2 * zc.abs());
        p.y_c_m = p.y_c_m.clamp(-0.2 * zc.abs(), 0.2 * zc.abs());
        let a = Airship::new(p).unwrap();
        // Keep the attitude well clear of the pitch singularity over 10 s
        // (start within 1 rad of level, centre of buoyancy above the CG, so
        // the airship swings but does not tumble through gimbal lock, where
        // Euler-angle rates, not the model, would limit RK4's accuracy),
        // and the speed at 1 m/s or less, B within 2 % of W: the Munk
        // moment destabilises a free airship in pitch and yaw once it moves
        // at a few m/s (it then tumbles through gimbal lock), and that would
        // measure RK4 on Euler angles rather than the model.
        let mut s0 = s;
        s0.eta[3] *= 0.3;
        s0.eta[4] *= 0.3;
        for v in &mut s0.nu[..3] {
            *v *= 0.05;
        }
        for w in &mut s0.nu[3..] {
            *w *= 0.05;
        }
        let e0 = a.energy(&s0).unwrap();
        // Relative to the largest energy in play during the run: with
        // B != W the airship falls or rises and kinetic energy grows from
        // almost nothing, so the initial value alone is no scale.
        let size = |x: &State| {
            a.kinetic_energy(&x.nu) + a.potential_energy(&x.eta, &Kinematics::new(&x.eta).unwrap()).abs()
        };
        let mut scale = size(&s0);
        let mut x = s0;
        let mut max_drift: f64 = 0.0;
        for _ in 0..10_000 {
            x = rk4(&a, &x, 1e-3);
            max_drift = max_drift.max((a.energy(&x).unwrap() - e0).abs());
            scale = scale.max(size(&x));
        }
        prop_assert!(max_drift / scale < 1e-6, "relative drift {}", max_drift / scale);
    }
}

#[test]
fn damping_dissipates_energy() {
    let mut p = AirshipParams::paper();
    p.damping = Damping {
        linear: [1.0, 2.0, 2.0, 0.5, 0.5, 0.5],
        quadratic: [0.1; 6],
    };
    let a = Airship::new(p).unwrap();
    let s = State {
        eta: [0.0, 0.0, 0.0, 0.1, 0.1, 0.1],
        nu: [5.0, 1.0, -1.0, 0.1, 0.05, -0.05],
    };
    let d = a.damping(&s.nu);
    let power: f64 = d.iter().zip(&s.nu).map(|(x, y)| x * y).sum();
    assert!(power > 0.0);
    let mut x = s;
    let e0 = a.energy(&s).unwrap();
    for _ in 0..1000 {
        x = rk4(&a, &x, 1e-3);
    }
    assert!(a.energy(&x).unwrap() < e0);
}

#[test]
fn negative_mass_is_named() {
    let mut p = AirshipParams::paper();
    p.m_kg = -1.0;
    match Airship::new(p) {
        Err(ModelError::InvalidParam { field, value, .. }) => {
            assert_eq!(field, "m_kg");
            assert_eq!(value, -1.0);
        }
        other => panic!("expected InvalidParam, got {other:?}"),
    }
    let msg = Airship::new(p).unwrap_err().to_string();
    assert!(msg.contains("m_kg") && msg.contains("-1"), "{msg}");
}

#[test]
fn nan_parameters_are_named() {
    for id in ParamId::ALL {
        let mut p = AirshipParams::paper();
        p.set(id, f64::NAN);
        match p.validate() {
            Err(ModelError::InvalidParam { field, .. }) => assert_eq!(field, id.name()),
            other => panic!("{id:?}: expected InvalidParam, got {other:?}"),
        }
    }
    let mut p = AirshipParams::paper();
    p.damping.quadratic[4] = f64::NAN;
    assert!(matches!(
        p.validate(),
        Err(ModelError::InvalidParam {
            field: "damping.quadratic[4]",
            ..
        })
    ));
    let mut p = AirshipParams::paper();
    p.i_y_kg_m2 = 0.0;
    assert!(matches!(
        p.validate(),
        Err(ModelError::InvalidParam {
            field: "i_y_kg_m2",
            ..
        })
    ));
}

#[test]
fn pitch_at_ninety_degrees_is_an_error() {
    use std::f64::consts::FRAC_PI_2;
    for pitch in [FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2 + 5e-7, 3.0 * FRAC_PI_2] {
        let eta = [0.0, 0.0, 0.0, 0.0, pitch, 0.0];
        assert!(
            matches!(Kinematics::new(&eta), Err(ModelError::PitchSingular { .. })),
            "pitch {pitch}"
        );
    }
    // 2e-6 rad away is still usable.
    assert!(Kinematics::new(&[0.0, 0.0, 0.0, 0.0, FRAC_PI_2 - 2e-6, 0.0]).is_ok());
    let msg = Kinematics::new(&[0.0, 0.0, 0.0, 0.0, FRAC_PI_2, 0.0])
        .unwrap_err()
        .to_string();
    assert!(msg.contains("pitch"), "{msg}");
    assert!(matches!(
        Kinematics::new(&[0.0, 0.0, 0.0, f64::NAN, 0.0, 0.0]),
        Err(ModelError::NonFiniteState { name: "roll", .. })
    ));
}

#[test]
fn perturbation_scales_and_keeps_zeros() {
    let nominal = AirshipParams::paper();
    let mut pert = Perturbation::identity();
    for id in ParamId::ALL {
        pert.set(id, 1.15);
    }
    let p = nominal.perturbed(&pert).unwrap();
    assert_eq!(p.i_p_kg_m2, 0.0);
    assert_eq!(p.x_c_m, 0.0);
    assert!((p.m_kg - 9.5 * 1.15).abs() < 1e-12);
    assert!((p.z_c_m - (-0.05 * 1.15)).abs() < 1e-12);
    assert_eq!(nominal, AirshipParams::paper(), "nominal set is untouched");
    pert.set(ParamId::MV, -0.5);
    assert!(matches!(
        nominal.perturbed(&pert),
        Err(ModelError::InvalidParam {
            field: "m_v_kg",
            ..
        })
    ));
}

#[test]
fn params_deserialise_from_ron_and_reject_unknown_fields() {
    let text = "(m_kg: 9.5, m_u_kg: 1.2, m_v_kg: 7.5, m_w_kg: 7.5, i_x_kg_m2: 2.2, \
                i_y_kg_m2: 19.0, i_z_kg_m2: 19.2, i_p_kg_m2: 0.0, i_q_kg_m2: 9.1, \
                i_r_kg_m2: 9.1, x_c_m: 0.0, y_c_m: 0.0, z_c_m: -0.05)";
    let p: AirshipParams = ron::from_str(text).unwrap();
    assert_eq!(p, AirshipParams::paper());
    let bad = text.replace("z_c_m: -0.05", "z_c_m: -0.05, zz: 1.0");
    let err = ron::from_str::<AirshipParams>(&bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains("zz"), "{err}");
}

#[test]
fn paper_airship_hovers_with_equal_weight_and_buoyancy() {
    // Neutral buoyancy with the CB above the CG: level attitude is an equilibrium.
    let a = Airship::paper();
    let s = State {
        eta: [1.0, 2.0, 10.0, 0.0, 0.0, 0.3],
        nu: [0.0; 6],
    };
    let kin = Kinematics::new(&s.eta).unwrap();
    let d = a.derivative(&s, &kin, &[0.0; 6]);
    assert!(d.nu.iter().all(|x| x.abs() < 1e-15));
    // A roll offset produces a restoring (negative) roll acceleration.
    let s = State {
        eta: [0.0, 0.0, 0.0, 0.1, 0.0, 0.0],
        nu: [0.0; 6],
    };
    let d = a.derivative(&s, &Kinematics::new(&s.eta).unwrap(), &[0.0; 6]);
    assert!(d.nu[3] < 0.0, "roll restoring acceleration {}", d.nu[3]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// Kirchhoff's equations: with neutral buoyancy and the CB at the CG, no
    /// external force or moment acts, so the earth-frame linear impulse
    /// `P = R M1 v` and angular impulse `H = R M2 w + p x P` are constant.
    /// Energy alone cannot tell the sign of either block of `C(V) V`; this can.
    #[test]
    fn impulse_is_conserved_in_free_motion(p in params_strategy(), s in state_strategy()) {
        use airship_model::{Vec3, linalg::split};
        let mut p = p;
        p.buoyancy_ratio = 1.0;
        (p.x_c_m, p.y_c_m, p.z_c_m) = (0.0, 0.0, 0.0);
        let a = Airship::new(p).unwrap();
        let (m1, m2) = a.mass_blocks();
        let mut x = s;
        x.eta[4] *= 0.3;
        // Slow enough that the Munk moment (an ideal-fluid airship is unstable
        // and tumbles) keeps the rates moderate over 2 s, so RK4 stays accurate.
        for v in &mut x.nu[..3] {
            *v *= 0.1;
        }
        for w in &mut x.nu[3..] {
            *w *= 0.05;
        }
        // Angular impulse about the start point, so `p x P` starts at 0.
        let origin = Vec3::new(x.eta[0], x.eta[1], x.eta[2]);
        let impulse = |x: &State| {
            let kin = Kinematics::new(&x.eta).unwrap();
            let (v, w) = split(&x.nu);
            let big_p = kin.r.mul_vec(m1.hadamard(v));
            let pos = Vec3::new(x.eta[0], x.eta[1], x.eta[2]) - origin;
            let spin = kin.r.mul_vec(m2.hadamard(w));
            (big_p, spin + pos.cross(big_p), pos.norm() * big_p.norm() + spin.norm())
        };
        let (p0, h0, _) = impulse(&x);
        // 2 s at dt = 2.5e-4 keeps the RK4 truncation error far below the
        // tolerance; a sign error in either block of C moves H by O(0.1).
        for _ in 0..8000 {
            x = rk4(&a, &x, 2.5e-4);
        }
        let (p1, h1, h_scale) = impulse(&x);
        prop_assert!((p1 - p0).norm() <= 1e-8 * p0.norm().max(1.0), "P {p0:?} -> {p1:?}");
        // H is a difference of terms as large as |p - p0| |P|: the error scales with them.
        prop_assert!((h1 - h0).norm() <= 1e-8 * h_scale.max(1.0), "H {h0:?} -> {h1:?} (scale {h_scale})");
    }
}

/// `params_strategy` with random linear and quadratic damping.
fn damped_params() -> impl Strategy<Value = AirshipParams> {
    (params_strategy(), vec6(2.0), vec6(0.5)).prop_map(|(mut p, lin, quad)| {
        p.damping = Damping {
            linear: lin.map(f64::abs),
            quadratic: quad.map(f64::abs),
        };
        p
    })
}

proptest! {
    // SPEC 9.2: the inverse dynamics are linear in theta.
    #[test]
    fn regressor_times_theta_is_the_inverse_dynamics(
        p in damped_params(),
        s in state_strategy(),
        nu_dot in vec6(3.0),
    ) {
        let airship = Airship::new(p).unwrap();
        let kin = Kinematics::new(&s.eta).unwrap();
        let y = Regressor::new(p.g0_m_s2, &kin, &s.nu, &nu_dot);
        let tau = y.apply(&theta(&p));
        let (c, d, g, m) = (
            airship.coriolis(&s.nu),
            airship.damping(&s.nu),
            airship.restoring(&kin),
            airship.mass_diag(),
        );
        for i in 0..6 {
            let want = m[i] * nu_dot[i] + c[i] + d[i] + g[i];
            prop_assert!((tau[i] - want).abs() <= 1e-9 * (1.0 + want.abs()), "axis {i}: {} vs {want}", tau[i]);
        }
        // And the forward model, given that wrench, accelerates as asked.
        let back = airship.derivative(&s, &kin, &tau).nu;
        for i in 0..6 {
            prop_assert!((back[i] - nu_dot[i]).abs() <= 1e-9 * (1.0 + nu_dot[i].abs()));
        }
    }

    // The box of theta holds every airship of the parameter box, and its
    // range is attained by a corner of the theta box (exact, not padded).
    #[test]
    fn regressor_range_holds_every_dispersed_airship_and_is_attained(
        p in params_strategy(),
        s in state_strategy(),
        nu_dot in vec6(3.0),
        rel in 0.0..0.3f64,
        d in proptest::collection::vec(-1.0..1.0f64, 14),
    ) {
        let kin = Kinematics::new(&s.eta).unwrap();
        let y = Regressor::new(p.g0_m_s2, &kin, &s.nu, &nu_dot);
        let bx = theta_box(&p, |_| rel);
        let range = y.range(&bx);
        let mut pert = Perturbation::identity();
        for (id, di) in ParamId::ALL.iter().zip(&d) {
            pert.set(*id, 1.0 + rel * di);
        }
        let truth = p.perturbed(&pert).unwrap();
        let tau = y.apply(&theta(&truth));
        for i in 0..6 {
            let slack = 1e-9 * (1.0 + range[i].max_abs());
            prop_assert!(tau[i] >= range[i].lo - slack && tau[i] <= range[i].hi + slack,
                "axis {i}: {} outside [{}, {}]", tau[i], range[i].lo, range[i].hi);
            let corner: [f64; THETA_LEN] =
                std::array::from_fn(|j| if y.0[i][j] >= 0.0 { bx[j].hi } else { bx[j].lo });
            let top = y.apply(&corner)[i];
            prop_assert!((top - range[i].hi).abs() <= slack, "axis {i}: corner {top} vs {}", range[i].hi);
        }
    }
}

#[test]
fn theta_names_the_parameters_of_table1() {
    let t = theta(&AirshipParams::paper());
    assert_eq!(THETA_NAMES.len(), THETA_LEN);
    assert_eq!(t[0], 9.5);
    assert_eq!(t[2], 7.5);
    // Neutrally buoyant: no net heaviness; the CB 5 cm above the CG.
    assert_eq!(t[10], 0.0);
    assert!((t[13] - 9.5 * -0.05).abs() < 1e-15);
    assert!(t[14..].iter().all(|&x| x == 0.0));
}

/// A wind in the earth frame, m/s.
fn wind() -> impl Strategy<Value = [f64; 3]> {
    [-8.0..8.0f64, -8.0..8.0f64, -2.0..2.0f64]
}

proptest! {
    // Fossen's current model: in a steady wind the body acceleration is the
    // still-air one at the relative velocity V_r = V - [R^T w; 0], less
    // omega x v_c (the wind turning in the body frame), and the position
    // moves with the ground velocity.
    #[test]
    fn a_steady_wind_is_still_air_in_the_relative_velocity(
        p in damped_params(), s in state_strategy(), w in wind(), tau in vec6(30.0),
    ) {
        let a = Airship::new(p).unwrap();
        let kin = Kinematics::new(&s.eta).unwrap();
        let air = airship_model::Air {
            velocity_m_s: airship_model::Vec3(w),
            acceleration_m_s2: airship_model::Vec3::ZERO,
        };
        let in_air = a.derivative_in_air(&s, &kin, &tau, &air);
        let v_c = kin.r.tr_mul_vec(air.velocity_m_s);
        let mut rel = s;
        for i in 0..3 {
            rel.nu[i] -= v_c.0[i];
        }
        let still = a.derivative(&rel, &kin, &tau);
        let omega = airship_model::Vec3::new(s.nu[3], s.nu[4], s.nu[5]);
        let turn = omega.cross(v_c);
        let mut expected = still.nu;
        for i in 0..3 {
            expected[i] -= turn.0[i];
        }
        prop_assert!(rel_err(&in_air.nu, &expected) < 1e-12, "{:?} vs {:?}", in_air.nu, expected);
        let mut ground = still.eta;
        for i in 0..3 {
            ground[i] += w[i];
        }
        prop_assert!(rel_err(&in_air.eta, &ground) < 1e-12);
        // And still air through the same equations is the still-air model.
        let calm = a.derivative_in_air(&s, &kin, &tau, &airship_model::Air::default());
        prop_assert!(rel_err(&calm.nu, &a.derivative(&s, &kin, &tau).nu) < 1e-12);
    }

    // A neutrally buoyant hull at rest in the air, not turning, is a parcel
    // of that air: it accelerates with it, whatever the gust (the added
    // mass and the displaced air's pressure gradient push it along).
    #[test]
    fn a_neutrally_buoyant_hull_rides_accelerating_air(
        p in params_strategy(), a_angles in angles(), w in wind(), w_dot in wind(),
    ) {
        let mut p = p;
        p.buoyancy_ratio = 1.0;
        let a = Airship::new(p).unwrap();
        let eta = [0.0, 0.0, 0.0, a_angles[0], a_angles[1], a_angles[2]];
        let kin = Kinematics::new(&eta).unwrap();
        let air = airship_model::Air {
            velocity_m_s: airship_model::Vec3(w),
            acceleration_m_s2: airship_model::Vec3(w_dot),
        };
        let v_c = kin.r.tr_mul_vec(air.velocity_m_s);
        let s = State { eta, nu: [v_c.0[0], v_c.0[1], v_c.0[2], 0.0, 0.0, 0.0] };
        let d = a.derivative_in_air(&s, &kin, &[0.0; 6], &air);
        let a_c = kin.r.tr_mul_vec(air.acceleration_m_s2);
        for i in 0..3 {
            prop_assert!((d.nu[i] - a_c.0[i]).abs() < 1e-12 * (1.0 + a_c.0[i].abs()), "axis {i}: {} vs {}", d.nu[i], a_c.0[i]);
        }
    }
}

/// The displaced air's push acts at the centre of buoyancy: a pendulum hull
/// (buoyancy above the CG), level and at rest in the air, pitches nose down
/// when the air accelerates forward (the hull's top is pushed ahead of its
/// gondola), with the moment `z_c rho_vol a` over `I_y + I_q`; with the
/// buoyancy at the CG it does not turn.
#[test]
fn accelerating_air_pitches_a_pendulum_hull_about_its_centre_of_buoyancy() {
    let a_m_s2 = 0.4;
    let air = airship_model::Air {
        velocity_m_s: airship_model::Vec3::ZERO,
        acceleration_m_s2: airship_model::Vec3::new(a_m_s2, 0.0, 0.0),
    };
    let s = State {
        eta: [0.0; 6],
        nu: [0.0; 6],
    };
    let kin = Kinematics::new(&s.eta).unwrap();
    let p = AirshipParams::paper();
    let d = Airship::new(p)
        .unwrap()
        .derivative_in_air(&s, &kin, &[0.0; 6], &air);
    let expected = p.z_c_m * p.m_kg * a_m_s2 / (p.i_y_kg_m2 + p.i_q_kg_m2);
    assert!(p.z_c_m < 0.0 && d.nu[4] < 0.0, "{:?}", d.nu);
    assert!(
        (d.nu[4] - expected).abs() < 1e-15,
        "{} vs {expected}",
        d.nu[4]
    );
    assert!((d.nu[0] - a_m_s2).abs() < 1e-15, "{:?}", d.nu);
    let mut centred = p;
    centred.z_c_m = 0.0;
    let d = Airship::new(centred)
        .unwrap()
        .derivative_in_air(&s, &kin, &[0.0; 6], &air);
    assert!(d.nu[3..].iter().all(|w| *w == 0.0), "{:?}", d.nu);
}

/// The drag of a steady wind on a hull held still, level, nose into the
/// wind: `(d_lin + d_quad |w|) w` on surge, nothing else, and the
/// acceleration it gives is that force over `m + m_u`.
#[test]
fn a_steady_wind_pushes_a_held_hull_with_its_drag() {
    let mut p = AirshipParams::paper();
    p.damping = Damping {
        linear: [0.3, 0.5, 0.5, 0.02, 0.05, 0.05],
        quadratic: [0.9, 3.6, 2.8, 0.0, 0.0, 0.0],
    };
    let a = Airship::new(p).unwrap();
    let s = State {
        eta: [0.0; 6],
        nu: [0.0; 6],
    };
    let kin = Kinematics::new(&s.eta).unwrap();
    let w = 3.0; // m/s, towards the north, along the body's x
    let air = airship_model::Air {
        velocity_m_s: airship_model::Vec3::new(w, 0.0, 0.0),
        acceleration_m_s2: airship_model::Vec3::ZERO,
    };
    let d = a.derivative_in_air(&s, &kin, &[0.0; 6], &air);
    let drag_n = (0.3 + 0.9 * w) * w;
    assert!((d.nu[0] - drag_n / (9.5 + 1.2)).abs() < 1e-14, "{:?}", d.nu);
    assert!(d.nu[1..].iter().all(|x| x.abs() < 1e-14), "{:?}", d.nu);
    // The wrench that holds it is minus the drag: zero acceleration.
    let hold = a.derivative_in_air(&s, &kin, &[-drag_n, 0.0, 0.0, 0.0, 0.0, 0.0], &air);
    assert!(hold.nu.iter().all(|x| x.abs() < 1e-14), "{:?}", hold.nu);
    // Turned 90° in yaw the wind is a sway drag, felt with m + m_v.
    let eta = [0.0, 0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2];
    let kin = Kinematics::new(&eta).unwrap();
    let d = a.derivative_in_air(&State { eta, nu: [0.0; 6] }, &kin, &[0.0; 6], &air);
    let sway_n = (0.5 + 3.6 * w) * w;
    assert!((d.nu[1] + sway_n / (9.5 + 7.5)).abs() < 1e-12, "{:?}", d.nu);
    // The undamped paper hull feels no force at all: it only drifts.
    let paper = Airship::paper();
    let kin0 = Kinematics::new(&[0.0; 6]).unwrap();
    let d = paper.derivative_in_air(&s, &kin0, &[0.0; 6], &air);
    assert!(d.nu.iter().all(|x| *x == 0.0), "{:?}", d.nu);
}

/// Galilean invariance, integrated: an unforced, damped airship in a
/// steady wind flies the still-air trajectory of its relative velocity,
/// carried along by the wind (position offset by `w t`).
#[test]
fn in_a_steady_wind_an_airship_flies_its_still_air_flight_carried_by_the_wind() {
    let mut p = AirshipParams::paper();
    p.damping = Damping {
        linear: [0.3, 0.5, 0.5, 0.02, 0.05, 0.05],
        quadratic: [0.9, 3.6, 2.8, 0.0, 0.0, 0.0],
    };
    let a = Airship::new(p).unwrap();
    let w = [2.0, -1.5, 0.3];
    let air = airship_model::Air {
        velocity_m_s: airship_model::Vec3(w),
        acceleration_m_s2: airship_model::Vec3::ZERO,
    };
    let step = |x: &State, h: f64, windy: bool| -> State {
        let f = |x: &State| {
            let kin = Kinematics::new(&x.eta).unwrap();
            if windy {
                a.derivative_in_air(x, &kin, &[0.0; 6], &air)
            } else {
                a.derivative(x, &kin, &[0.0; 6])
            }
        };
        rk4_of(f, x, h)
    };
    let still0 = State {
        eta: [0.0, 0.0, 0.0, 0.05, -0.1, 0.4],
        nu: [1.5, -0.4, 0.2, 0.05, -0.03, 0.2],
    };
    // The same relative velocity, plus the wind in the body frame.
    let kin = Kinematics::new(&still0.eta).unwrap();
    let v_c = kin.r.tr_mul_vec(air.velocity_m_s);
    let mut windy = still0;
    for i in 0..3 {
        windy.nu[i] += v_c.0[i];
    }
    let (h, n) = (0.01, 2000);
    let (mut xs, mut xw) = (still0, windy);
    for _ in 0..n {
        xs = step(&xs, h, false);
        xw = step(&xw, h, true);
    }
    let t = h * n as f64;
    for i in 0..3 {
        let carried = xs.eta[i] + w[i] * t;
        assert!(
            (xw.eta[i] - carried).abs() < 1e-6,
            "axis {i}: {} vs {carried}",
            xw.eta[i]
        );
    }
    for i in 3..6 {
        assert!((xw.eta[i] - xs.eta[i]).abs() < 1e-8, "angle {i}");
    }
    // The drag slowed the still-air flight: the test is not of a coast.
    assert!(xs.nu[0].abs() < 0.5 * still0.nu[0].abs(), "{:?}", xs.nu);
}
