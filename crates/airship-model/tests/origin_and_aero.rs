//! The two plant options of SPEC 10: a body origin off the CG (with
//! products of inertia), whose mass matrix couples translation and
//! rotation, and the quasi-steady aerodynamic loads. The physics the
//! diagonal model is tested for holds with them (no work by `C`, energy and
//! impulse conserved, earth and body forms agree, `g` the gradient of the
//! potential), lanes give the bits of single runs, and with neither option
//! nothing changes.

use airship_model::{
    AeroLoads, Air, Airship, AirshipParams, Dynamics, F64x, Kinematics, LoadAxis, ModelError,
    Plant, Poly, RateAxis, RateTerm, RateTerms, Regressor, State, Term, Vec3, Vec6, linalg::split,
    theta,
};
use proptest::prelude::*;

fn state_strategy() -> impl Strategy<Value = State> {
    (
        [-50.0..50.0f64, -50.0..50.0f64, -20.0..20.0f64],
        [-1.0..1.0f64, -1.0..1.0f64, -3.0..3.0f64],
        [-3.0..3.0f64, -2.0..2.0f64, -2.0..2.0f64],
        [-0.5..0.5f64, -0.5..0.5f64, -0.5..0.5f64],
    )
        .prop_map(|(p, a, v, w)| State {
            eta: [p[0], p[1], p[2], a[0], a[1], a[2]],
            nu: [v[0], v[1], v[2], w[0], w[1], w[2]],
        })
}

/// Table 1 with the CG off the origin and products of inertia small enough
/// to keep the mass matrix positive definite.
fn coupled_params() -> impl Strategy<Value = AirshipParams> {
    (
        [-0.3..0.3f64, -0.1..0.1f64, -0.4..0.4f64],
        [-0.2..0.2f64, -1.0..1.0f64, -0.2..0.2f64],
        [-0.1..0.1f64, -0.1..0.1f64, -0.3..0.0f64],
        0.97..1.03f64,
    )
        .prop_map(|(g, prod, cb, beta)| AirshipParams {
            x_g_m: g[0],
            y_g_m: g[1],
            z_g_m: g[2],
            i_xy_kg_m2: prod[0],
            i_xz_kg_m2: prod[1],
            i_yz_kg_m2: prod[2],
            x_c_m: cb[0],
            y_c_m: cb[1],
            z_c_m: cb[2],
            buoyancy_ratio: beta,
            ..AirshipParams::paper()
        })
}

fn poly(terms: &[(f64, u8, u8)]) -> Poly {
    Poly::new(
        &terms
            .iter()
            .map(|&(c, alpha, beta)| Term { c, alpha, beta })
            .collect::<Vec<_>>(),
    )
    .unwrap()
}

/// The RGBlimp's published loads (data/rgblimp/parameters.py).
fn rgblimp_loads() -> AeroLoads {
    AeroLoads {
        air_density_kg_m3: 1.2187,
        area_m2: 0.25,
        length_m: 1.0,
        drag: poly(&[(0.2425, 0, 0), (4.4195, 2, 0), (7.5080, 0, 2)]),
        side: poly(&[(0.0083, 0, 0), (-0.0744, 2, 0), (-2.1140, 0, 1)]),
        lift: poly(&[(0.1594, 0, 0), (2.9375, 1, 0), (4.5537, 0, 2)]),
        roll: poly(&[(0.0131, 0, 0), (-0.0301, 1, 0), (-0.5256, 0, 1)]),
        pitch: poly(&[(0.0568, 0, 0), (0.0933, 1, 0), (5.2357, 0, 4)]),
        yaw: poly(&[(0.0006, 0, 0), (-0.0012, 1, 0), (-0.0936, 0, 1)]),
        rate_moment_n_m_s: [-0.0503, -0.0264, -0.0137],
        rate_terms: RateTerms::default(),
    }
}

/// [`rgblimp_loads`] with rate derivatives on every load, at a reference
/// length of 0.8 m (so the force and moment scales differ).
fn loads_with_rates() -> AeroLoads {
    use LoadAxis::*;
    use RateAxis::*;
    let terms = [
        (Y, R, 0.3),
        (Z, Q, -1.1),
        (X, P, 0.05),
        (Roll, R, 0.12),
        (Roll, P, -0.4),
        (Pitch, Q, -0.7),
        (Yaw, P, -0.06),
        (Yaw, R, -0.25),
    ]
    .map(|(load, rate, c)| RateTerm { load, rate, c });
    AeroLoads {
        length_m: 0.8,
        rate_terms: RateTerms::new(&terms).unwrap(),
        ..rgblimp_loads()
    }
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

fn rk4(airship: &Airship, s: &State, h: f64) -> State {
    let f = |x: &State| airship.derivative(x, &Kinematics::new(&x.eta).unwrap(), &[0.0; 6]);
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

proptest! {
    #[test]
    fn the_mass_matrix_is_inverted(p in coupled_params()) {
        let a = Airship::new(p).unwrap();
        let m = p.mass_matrix();
        let mi = a.dynamics().m_inv_dense();
        for i in 0..6 {
            for j in 0..6 {
                let s: f64 = (0..6).map(|k| m[i][k] * mi[k][j]).sum();
                let expect = if i == j { 1.0 } else { 0.0 };
                prop_assert!((s - expect).abs() < 1e-12, "({i},{j}) {s}");
            }
        }
    }

    #[test]
    fn coriolis_does_no_work_off_the_cg(p in coupled_params(), s in state_strategy()) {
        let a = Airship::new(p).unwrap();
        let c = a.coriolis(&s.nu);
        let work: f64 = c.iter().zip(&s.nu).map(|(x, y)| x * y).sum();
        let scale: f64 = c.iter().map(|x| x.abs()).sum::<f64>()
            * s.nu.iter().map(|x| x.abs()).sum::<f64>();
        prop_assert!(work.abs() <= 1e-13 * scale.max(1e-300), "V^T C V = {work}");
    }

    #[test]
    fn earth_and_body_forms_agree_off_the_cg_and_with_loads(
        p in coupled_params(), s in state_strategy(), u in [-20.0..20.0f64, -20.0..20.0, -20.0..20.0, -20.0..20.0, -20.0..20.0, -20.0..20.0],
        loads in any::<bool>(),
    ) {
        let mut p = p;
        if loads {
            p.aero = Some(rgblimp_loads());
        }
        let a = Airship::new(p).unwrap();
        let kin = Kinematics::new(&s.eta).unwrap();
        let eta_ddot = a.earth_acceleration(&s, &kin, &u);
        let e = a.earth_terms(&s, &kin);
        let lhs = e.mul_m_eta(&eta_ddot);
        let bias = e.bias();
        let sum: Vec6 = std::array::from_fn(|i| lhs[i] + bias[i]);
        prop_assert!(rel_err(&sum, &u) < 1e-9, "{sum:?} vs {u:?}");
        prop_assert!(rel_err(&a.earth_inverse_dynamics(&s, &kin, &eta_ddot), &u) < 1e-9);
        // M_eta^-1 (u - bias) is the acceleration too.
        let back = e.mul_m_eta_inv(&std::array::from_fn(|i| u[i] - bias[i]));
        prop_assert!(rel_err(&back, &eta_ddot) < 1e-9, "{back:?} vs {eta_ddot:?}");
    }

    #[test]
    fn restoring_is_the_gradient_of_the_potential_off_the_cg(p in coupled_params(), s in state_strategy()) {
        let a = Airship::new(p).unwrap();
        let kin = Kinematics::new(&s.eta).unwrap();
        let g = a.restoring(&kin);
        let power: f64 = g.iter().zip(&s.nu).map(|(x, y)| x * y).sum();
        let eta_dot = kin.eta_dot(&s.nu);
        let h = 1e-6;
        let u_at = |dt: f64| {
            let eta: Vec6 = std::array::from_fn(|i| s.eta[i] + dt * eta_dot[i]);
            a.potential_energy(&eta, &Kinematics::new(&eta).unwrap())
        };
        let du_dt = (u_at(h) - u_at(-h)) / (2.0 * h);
        let scale = a.weight_buoyancy_n().0 * s.nu.iter().map(|x| x.abs()).sum::<f64>();
        prop_assert!((power - du_dt).abs() < 1e-6 * scale.max(1.0), "{power} vs {du_dt}");
    }

    /// The regressor covers both options: `Y theta` plus the loads'
    /// columns times their coefficients is the wrench that gave the
    /// acceleration.
    #[test]
    fn the_regressor_covers_the_origin_and_the_loads(
        p in coupled_params(), s in state_strategy(), tau in [-5.0..5.0f64, -5.0..5.0, -5.0..5.0, -5.0..5.0, -5.0..5.0, -5.0..5.0],
        damping in [0.0..2.0f64, 0.0..2.0, 0.0..2.0, 0.0..1.0, 0.0..1.0, 0.0..1.0],
    ) {
        let mut p = p;
        p.aero = Some(loads_with_rates());
        p.damping.linear = damping;
        p.damping.quadratic = damping.map(|d| 0.3 * d);
        let a = Airship::new(p).unwrap();
        let kin = Kinematics::new(&s.eta).unwrap();
        let nu_dot = a.derivative(&s, &kin, &tau).nu;
        let y = Regressor::new(p.g0_m_s2, &kin, &s.nu, &nu_dot);
        let mut back = y.apply(&theta(&p));
        let (v, w) = split(&s.nu);
        let loads = p.aero.unwrap();
        for (col, c) in Regressor::aero(&loads, v, w).iter().zip(loads.coefficients()) {
            for i in 0..6 {
                back[i] += col[i] * c;
            }
        }
        prop_assert!(rel_err(&back, &tau) < 1e-10, "{back:?} vs {tau:?}");
        // And the loads' basis sums to the load.
        let f = loads.load(v, w);
        let mut sum = [0.0; 6];
        for (col, c) in loads.basis(v, w).iter().zip(loads.coefficients()) {
            for i in 0..6 {
                sum[i] += col[i] * c;
            }
        }
        prop_assert!(rel_err(&sum, &f) < 1e-14);
    }

    /// Lanes of a coupled airship with loads give the bits of one airship.
    #[test]
    fn lanes_give_the_bits_of_single_airships(
        p in coupled_params(), s in state_strategy(), tau in [-5.0..5.0f64, -5.0..5.0, -5.0..5.0, -5.0..5.0, -5.0..5.0, -5.0..5.0],
        wind in [-3.0..3.0f64, -3.0..3.0, -1.0..1.0],
    ) {
        let mut ships = Vec::new();
        for l in 0..4 {
            let mut q = p;
            q.m_kg *= 1.0 + 0.05 * l as f64;
            let mut loads = loads_with_rates();
            for c in loads.drag.coefficients_mut() {
                *c *= 1.0 + 0.1 * l as f64;
            }
            // A rate derivative differs per lane too.
            let mut c = loads.coefficients();
            *c.last_mut().unwrap() *= 1.0 - 0.2 * l as f64;
            loads.set_coefficients(&c);
            q.aero = Some(loads);
            ships.push(Airship::new(q).unwrap());
        }
        let lanes = Dynamics::<F64x<4>>::from_lanes(|l| ships[l]);
        let sx = State::<F64x<4>>::splat(&s);
        let kin = Kinematics::<F64x<4>>::evaluate(&sx.eta);
        let tx = tau.map(<F64x<4> as airship_model::Real>::splat);
        let air = Air { velocity_m_s: Vec3(wind), acceleration_m_s2: Vec3([0.1, -0.2, 0.05]) };
        let d = lanes.derivative_in_air(&sx, &kin, &tx, &Air::splat(&air));
        let k1 = Kinematics::new(&s.eta).unwrap();
        for (l, ship) in ships.iter().enumerate() {
            let one = ship.derivative_in_air(&s, &k1, &tau, &air);
            prop_assert_eq!(d.lane(l), one);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn energy_is_conserved_off_the_cg(p in coupled_params(), s in state_strategy()) {
        // Free and slow, no damping or loads: the CG 10-40 cm below the
        // origin and at most 3 cm off its vertical, the buoyancy's centre
        // on it, keep the airship within 60 degrees of upright (a lean
        // toward a CG 30 cm aft swung it through the Euler angles'
        // singularity at 90 degrees of pitch, where RK4 on them is not
        // accurate: a drift of 2e-4 that is the angles', not the physics').
        let mut p = p;
        p.z_g_m = 0.1 + p.z_g_m.abs() * 0.75;
        p.x_g_m *= 0.1;
        p.y_g_m *= 0.1;
        (p.x_c_m, p.y_c_m) = (0.0, 0.0);
        let a = Airship::new(p).unwrap();
        let mut x = s;
        x.eta[3] *= 0.3;
        x.eta[4] *= 0.3;
        for v in &mut x.nu {
            *v *= 0.1;
        }
        let e0 = a.energy(&x).unwrap();
        let size = |x: &State| {
            a.kinetic_energy(&x.nu) + a.potential_energy(&x.eta, &Kinematics::new(&x.eta).unwrap()).abs()
        };
        let mut scale = size(&x);
        let mut drift: f64 = 0.0;
        let mut lean: f64 = 0.0;
        for _ in 0..5_000 {
            x = rk4(&a, &x, 1e-3);
            drift = drift.max((a.energy(&x).unwrap() - e0).abs());
            scale = scale.max(size(&x));
            lean = lean.max(x.eta[3].abs()).max(x.eta[4].abs());
        }
        prop_assert!(lean < 60f64.to_radians(), "leaned {lean} rad");
        prop_assert!(drift / scale < 1e-6, "relative drift {}", drift / scale);
    }

    /// Kirchhoff's equations about an origin off the CG: with the weight
    /// and buoyancy equal and at the same point, nothing external acts, so
    /// the earth-frame impulse `P = R p1` and its moment `H = R p2 + x P`
    /// about a fixed point are constant (`(p1, p2) = M V`). This tells the
    /// signs of the coupling terms apart, which energy cannot.
    #[test]
    fn impulse_is_conserved_off_the_cg(p in coupled_params(), s in state_strategy()) {
        let mut p = p;
        p.buoyancy_ratio = 1.0;
        (p.x_c_m, p.y_c_m, p.z_c_m) = (p.x_g_m, p.y_g_m, p.z_g_m);
        let a = Airship::new(p).unwrap();
        let mut x = s;
        x.eta[4] *= 0.3;
        for v in &mut x.nu {
            *v *= 0.05;
        }
        let origin = Vec3::new(x.eta[0], x.eta[1], x.eta[2]);
        let impulse = |x: &State| {
            let kin = Kinematics::new(&x.eta).unwrap();
            let (p1, p2) = split(&a.dynamics().mul_mass(&x.nu));
            let big_p = kin.r.mul_vec(p1);
            let pos = Vec3::new(x.eta[0], x.eta[1], x.eta[2]) - origin;
            let spin = kin.r.mul_vec(p2);
            (big_p, spin + pos.cross(big_p), pos.norm() * big_p.norm() + spin.norm())
        };
        let (p0, h0, _) = impulse(&x);
        for _ in 0..8000 {
            x = rk4(&a, &x, 2.5e-4);
        }
        let (p1, h1, h_scale) = impulse(&x);
        prop_assert!((p1 - p0).norm() <= 1e-8 * p0.norm().max(1.0), "P {p0:?} -> {p1:?}");
        prop_assert!((h1 - h0).norm() <= 1e-8 * h_scale.max(1.0), "H {h0:?} -> {h1:?}");
    }
}

#[test]
fn head_on_the_loads_are_drag_side_force_and_lift_in_body_axes() {
    let loads = rgblimp_loads();
    let q_a = 0.5 * 1.2187 * 2.0 * 2.0 * 0.25;
    let f = loads.load(Vec3::new(2.0, 0.0, 0.0), Vec3::ZERO);
    // alpha = beta = 0: drag back, side force right, lift up (-z).
    let expect = [
        -q_a * 0.2425,
        q_a * 0.0083,
        -q_a * 0.1594,
        q_a * 0.0131,
        q_a * 0.0568,
        q_a * 0.0006,
    ];
    for i in 0..6 {
        assert!(
            (f[i] - expect[i]).abs() < 1e-15,
            "axis {i}: {} vs {}",
            f[i],
            expect[i]
        );
    }
    // At rest only the rate moment acts, in body axes.
    let f = loads.load(Vec3::ZERO, Vec3::new(0.1, 0.2, 0.3));
    assert_eq!(f, [0.0, 0.0, 0.0, -0.00503, -0.00528, -0.00411]);
}

#[test]
fn a_rate_term_is_its_coefficient_on_the_nondimensional_rate() {
    // Head-on at 2 m/s, the rolling moment of a yaw rate and the side
    // force of a yaw rate, alone: q A l c (r l / |V|) and q A c (r l / |V|).
    let l = 0.8;
    let mut loads = AeroLoads {
        length_m: l,
        ..rgblimp_loads()
    };
    for p in loads.polys_mut() {
        *p = Poly::default();
    }
    loads.rate_moment_n_m_s = [0.0; 3];
    let (v, r) = (2.0, 0.3);
    let w = Vec3::new(0.0, 0.0, r);
    let q_a = 0.5 * 1.2187 * v * v * 0.25;
    for (load, c, scale) in [(LoadAxis::Roll, 0.12, q_a * l), (LoadAxis::Y, -0.4, q_a)] {
        loads.rate_terms = RateTerms::new(&[RateTerm {
            load,
            rate: RateAxis::R,
            c,
        }])
        .unwrap();
        let f = loads.load(Vec3::new(v, 0.0, 0.0), w);
        let mut expect = [0.0; 6];
        expect[load.index()] = scale * c * (r * l / v);
        for i in 0..6 {
            assert!(
                (f[i] - expect[i]).abs() < 1e-15,
                "{load:?} axis {i}: {f:?} vs {expect:?}"
            );
        }
        // At rest in still air the rate terms vanish with the airspeed.
        assert_eq!(loads.load(Vec3::ZERO, w), [0.0; 6]);
    }
}

#[test]
fn rate_terms_are_read_from_a_scenario_and_refused_when_malformed() {
    let read =
        |terms: &str| ron::from_str::<AeroLoads>(&format!("(area_m2: 0.25, rate_terms: {terms})"));
    let a = read("[(load: Roll, rate: R, c: 0.1), (load: Y, rate: P, c: -2.0)]").unwrap();
    assert_eq!(
        a.coefficient_names()[3..],
        ["aero.rate_terms[0]", "aero.rate_terms[1]"]
    );
    assert_eq!(a.coefficients()[3..], [0.1, -2.0]);
    // Written back, it reads the same; without rate terms the field is
    // not written (an existing scenario's RON keeps its bytes).
    assert_eq!(read(&ron::to_string(&a.rate_terms).unwrap()).unwrap(), a);
    assert!(
        !ron::to_string(&rgblimp_loads())
            .unwrap()
            .contains("rate_terms")
    );
    let twice = read("[(load: Roll, rate: R, c: 0.1), (load: Roll, rate: R, c: 0.2)]");
    assert!(format!("{}", twice.unwrap_err()).contains("listed twice"));
    let stray = read("[(load: Roll, rate: R, c: 0.1, k: 2.0)]");
    assert!(format!("{}", stray.unwrap_err()).contains("`k`"));
    let axis = read("[(load: Rol, rate: R, c: 0.1)]");
    assert!(format!("{}", axis.unwrap_err()).contains("Rol"));
    let many: Vec<String> = (0..19)
        .map(|_| "(load: X, rate: P, c: 0.0)".into())
        .collect();
    assert!(
        format!("{}", read(&format!("[{}]", many.join(","))).unwrap_err()).contains("at most 18")
    );
    // A coefficient that is not finite is refused by name.
    let mut p = AirshipParams::paper();
    let mut bad = a;
    let mut c = a.coefficients();
    c[4] = f64::NAN;
    bad.set_coefficients(&c);
    p.aero = Some(bad);
    match Airship::new(p) {
        Err(ModelError::InvalidParam { field, .. }) => assert_eq!(field, "aero.rate_terms"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_loads_are_linear_in_their_coefficients() {
    let v = Vec3::new(0.8, 0.15, 0.1);
    let w = Vec3::new(0.05, -0.1, 0.4);
    let base = loads_with_rates();
    let mut doubled = base;
    doubled.set_coefficients(
        &base
            .coefficients()
            .iter()
            .map(|c| 2.0 * c)
            .collect::<Vec<_>>(),
    );
    let (a, b) = (base.load(v, w), doubled.load(v, w));
    for i in 0..6 {
        assert!((b[i] - 2.0 * a[i]).abs() < 1e-15, "axis {i}");
    }
    // And the drag acts against the airspeed: at alpha = beta = 0 alone.
    let mut drag_only = base;
    for p in drag_only.polys_mut().into_iter().skip(1) {
        *p = Poly::default();
    }
    drag_only.rate_moment_n_m_s = [0.0; 3];
    drag_only.rate_terms = RateTerms::default();
    let f = drag_only.load(v, w);
    let along = f[0] * v.0[0] + f[1] * v.0[1] + f[2] * v.0[2];
    let fv = (f[0].powi(2) + f[1].powi(2) + f[2].powi(2)).sqrt() * v.norm();
    assert!((along + fv).abs() < 1e-15, "drag along -V_r");
}

#[test]
fn an_airship_carried_by_the_wind_feels_no_loads() {
    let mut p = AirshipParams::paper();
    p.aero = Some(rgblimp_loads());
    let a = Airship::new(p).unwrap();
    let s = State {
        eta: [0.0, 0.0, 10.0, 0.0, 0.0, 0.3],
        nu: [0.0; 6],
    };
    let kin = Kinematics::new(&s.eta).unwrap();
    // Moving with a steady wind: V_r = 0, so only the still-air terms.
    let wind = kin.r.mul_vec(Vec3::new(1.5, -0.5, 0.0));
    let moving = State {
        nu: [1.5, -0.5, 0.0, 0.0, 0.0, 0.0],
        ..s
    };
    let air = Air {
        velocity_m_s: wind,
        acceleration_m_s2: Vec3::ZERO,
    };
    let d = a.derivative_in_air(&moving, &kin, &[0.0; 6], &air);
    let mut still = AirshipParams::paper();
    still.aero = None;
    let d0 = Airship::new(still).unwrap().derivative(&s, &kin, &[0.0; 6]);
    assert!(rel_err(&d.nu, &d0.nu) < 1e-14, "{:?} vs {:?}", d.nu, d0.nu);
}

#[test]
fn a_mass_matrix_that_is_not_positive_definite_is_refused() {
    let p = AirshipParams {
        i_xz_kg_m2: 30.0,
        ..AirshipParams::paper()
    };
    match Airship::new(p) {
        Err(ModelError::InvalidParam { field, .. }) => assert_eq!(field, "i_xz_kg_m2"),
        other => panic!("{other:?}"),
    }
    let mut p = AirshipParams::paper();
    p.aero = Some(AeroLoads {
        area_m2: -1.0,
        ..rgblimp_loads()
    });
    match Airship::new(p) {
        Err(ModelError::InvalidParam { field, .. }) => assert_eq!(field, "aero.area_m2"),
        other => panic!("{other:?}"),
    }
    assert!(
        Poly::new(&[Term {
            c: 1.0,
            alpha: 9,
            beta: 0
        }])
        .is_err()
    );
    assert!(Poly::new(&[Term::default(); 7]).is_err());
}

#[test]
fn without_the_options_nothing_is_written_and_nothing_changes() {
    let text = ron::to_string(&AirshipParams::paper()).unwrap();
    for field in ["x_g_m", "i_xz_kg_m2", "aero"] {
        assert!(!text.contains(field), "{field} in {text}");
    }
    let a = Airship::paper();
    assert!(!a.dynamics().is_coupled() && !a.dynamics().has_aero());
    // With the options, RON round-trips them.
    let mut p = AirshipParams {
        z_g_m: 0.1,
        i_xz_kg_m2: 0.5,
        ..AirshipParams::paper()
    };
    p.aero = Some(rgblimp_loads());
    let back: AirshipParams = ron::from_str(&ron::to_string(&p).unwrap()).unwrap();
    assert_eq!(back, p);
}
