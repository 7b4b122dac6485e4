//! Property tests of the control laws on the nominal model (issue 3):
//! Lyapunov decrease, the TS-NTSMC's specified-time convergence, the NTSMC
//! singularity guard, and parameter validation.

use airship_model::{Airship, Kinematics, Plant, State, Vec6};
use controllers::{
    ControlError, Controller, InitialAcceleration, LinearSmcParams, NtsmcParams, RefSample,
    Reference, TsNtsmcParams, tracking_error,
};
use proptest::prelude::*;

mod dob;
mod mpc;
mod pid;
mod super_twisting;

fn paper_reference(t: f64) -> RefSample {
    let (s1, c1) = (0.01 * t).sin_cos();
    let (s2, c2) = (0.02 * t).sin_cos();
    RefSample {
        eta_d: [180.0 * s1, 120.0 * s2, 10.0, 0.0, 0.0, 0.02],
        eta_d_dot: [1.8 * c1, 2.4 * c2, 0.0, 0.0, 0.0, 0.0],
        eta_d_ddot: [-0.018 * s1, -0.048 * s2, 0.0, 0.0, 0.0, 0.0],
    }
}

fn state_strategy() -> impl Strategy<Value = State> {
    (
        [-100.0..100.0f64, -100.0..100.0f64, -20.0..20.0f64],
        [-0.3..0.3f64, -0.3..0.3f64, -0.5..0.5f64],
        [-20.0..20.0f64, -10.0..10.0f64, -5.0..5.0f64],
        [-0.2..0.2f64, -0.2..0.2f64, -0.2..0.2f64],
    )
        .prop_map(|(p, a, v, w)| State {
            eta: [p[0], p[1], 10.0 + p[2], a[0], a[1], a[2]],
            nu: [v[0], v[1], v[2], w[0], w[1], w[2]],
        })
}

fn dot(a: &Vec6, b: &Vec6) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &Vec6) -> f64 {
    dot(a, a).sqrt()
}

fn mat_vec(m: &[[f64; 6]; 6], x: &Vec6) -> Vec6 {
    std::array::from_fn(|i| dot(&m[i], x))
}

/// The true closed-loop `e_ddot` when the plant is the nominal model.
fn closed_loop_e_ddot(a: &Airship, s: &State, kin: &Kinematics, u: &Vec6, r: &RefSample) -> Vec6 {
    let eta_ddot = a.earth_acceleration(s, kin, u);
    std::array::from_fn(|i| eta_ddot[i] - r.eta_d_ddot[i])
}

proptest! {
    /// NTSMC: `V_dot = s^T (e_dot + (a/b) c |e_dot|^(a/b-1) e_ddot)` along the
    /// nominal closed loop equals `-(a/b) kappa ||s|| ||Phi||_F ||h||² / (||h||² + eps)`,
    /// computed here independently from the dense matrices.
    #[test]
    fn ntsmc_lyapunov_function_decreases(state in state_strategy(), t in 0.0..400.0f64, kappa in 0.5..10.0f64) {
        let nominal = Airship::paper();
        let p = NtsmcParams::paper(kappa);
        let mut law = p.build(nominal).unwrap();
        let kin = Kinematics::new(&state.eta).unwrap();
        let r = paper_reference(t);
        let out = law.control(t, &state, &kin, &r);
        let (e, e_dot) = tracking_error(&state, &kin, &r);
        let ab = 5.0 / 3.0;
        let s: Vec6 = std::array::from_fn(|i| e[i] + 2.0 * e_dot[i].abs().powf(ab).copysign(e_dot[i]));
        prop_assert!(norm(&std::array::from_fn(|i| s[i] - out.s[i])) <= 1e-12 * norm(&s).max(1.0));
        let e_ddot = closed_loop_e_ddot(&nominal, &state, &kin, &out.u, &r);
        let s_dot: Vec6 = std::array::from_fn(|i| e_dot[i] + ab * 2.0 * e_dot[i].abs().powf(ab - 1.0) * e_ddot[i]);
        let v_dot = dot(&s, &s_dot);
        // Independent evaluation of the expected V_dot.
        let minv = nominal.earth_terms(&state, &kin).m_eta_inv_dense();
        let k: Vec6 = std::array::from_fn(|i| 2.0 * e_dot[i].abs().powf(ab - 1.0));
        let phi: Vec<Vec<f64>> = (0..6).map(|i| (0..6).map(|j| k[i] * minv[i][j]).collect()).collect();
        let phi_f = phi.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
        let h: Vec6 = std::array::from_fn(|j| (0..6).map(|i| phi[i][j] * s[i]).sum());
        let hh = dot(&h, &h);
        let expected = -ab * kappa * norm(&s) * phi_f * hh / (hh + 1e-12);
        let scale = norm(&s) * (norm(&e_dot) + norm(&e_ddot)) * 10.0;
        prop_assert!((v_dot - expected).abs() <= 1e-8 * scale.max(expected.abs()), "{v_dot} vs {expected}");
        prop_assert!(expected < 0.0);
    }

    /// TS-NTSMC: `V_dot = -gamma (lambda2 s)^T M_eta^-1 (lambda2 s) / ||lambda2 s||`
    /// (SPEC 4.2) at states off the manifold, after `zeta` was frozen elsewhere.
    #[test]
    fn ts_ntsmc_lyapunov_function_decreases(
        s0 in state_strategy(),
        state in state_strategy(),
        t in 0.0..40.0f64,
        t_s in 5.0..40.0f64,
        delta in prop_oneof![Just(0.0), 1e-4..1e-1f64],
    ) {
        let nominal = Airship::paper();
        let mut p = TsNtsmcParams::paper(t_s);
        p.delta = delta;
        let mut law = p.build(nominal).unwrap();
        law.control(0.0, &s0, &Kinematics::new(&s0.eta).unwrap(), &paper_reference(0.0));
        let kin = Kinematics::new(&state.eta).unwrap();
        let r = paper_reference(t);
        let out = law.control(t, &state, &kin, &r);
        let (e, e_dot) = tracking_error(&state, &kin, &r);
        let e_ddot = closed_loop_e_ddot(&nominal, &state, &kin, &out.u, &r);
        let z = law.zeta_at(t);
        let s: Vec6 = std::array::from_fn(|i| p.lambda1[i] * (e[i] - z.zeta[i]) + p.lambda2[i] * (e_dot[i] - z.zeta_dot[i]));
        prop_assert!(norm(&std::array::from_fn(|i| s[i] - out.s[i])) <= 1e-9 * norm(&s).max(1e-3));
        let s_dot: Vec6 = std::array::from_fn(|i| p.lambda1[i] * (e_dot[i] - z.zeta_dot[i]) + p.lambda2[i] * (e_ddot[i] - z.zeta_ddot[i]));
        let v_dot = dot(&s, &s_dot);
        let l2s: Vec6 = std::array::from_fn(|i| p.lambda2[i] * s[i]);
        let minv = nominal.earth_terms(&state, &kin).m_eta_inv_dense();
        let expected = -p.gamma * dot(&l2s, &mat_vec(&minv, &l2s)) / (norm(&l2s) + delta);
        let scale = norm(&s) * (p.lambda1.iter().cloned().fold(0.0, f64::max) * norm(&e_dot) + 0.01 * norm(&e_ddot));
        prop_assert!((v_dot - expected).abs() <= 1e-9 * scale.max(1e-12), "{v_dot} vs {expected}");
        prop_assert!(expected < 0.0);
    }

    /// Linear SMC: `s_i s_dot_i = -k_i s_i sat(s_i / phi_i) <= 0` on every axis.
    #[test]
    fn linear_smc_reaches_its_surface(state in state_strategy(), t in 0.0..400.0f64) {
        let nominal = Airship::paper();
        let p = LinearSmcParams::example();
        let mut law = p.build(nominal).unwrap();
        let kin = Kinematics::new(&state.eta).unwrap();
        let r = paper_reference(t);
        let out = law.control(t, &state, &kin, &r);
        let (_, e_dot) = tracking_error(&state, &kin, &r);
        let e_ddot = closed_loop_e_ddot(&nominal, &state, &kin, &out.u, &r);
        for i in 0..6 {
            let s_dot = p.lambda[i] * e_dot[i] + e_ddot[i];
            let sat = (out.s[i] / p.phi[i]).clamp(-1.0, 1.0);
            let expected = -p.k[i] * out.s[i] * sat;
            prop_assert!((out.s[i] * s_dot - expected).abs() <= 1e-8 * (out.s[i].abs() * (e_dot[i].abs() + 1.0)));
            prop_assert!(expected <= 0.0);
        }
    }
}

fn rk4_closed_loop<C: Controller, R: Reference>(
    plant: &Airship,
    law: &mut C,
    reference: &R,
    s0: State,
    dt: f64,
    steps: usize,
    mut visit: impl FnMut(f64, &State, &Vec6),
) {
    let mut x = s0;
    let f = |t: f64, x: &State, law: &mut C| {
        let kin = Kinematics::new(&x.eta).unwrap();
        let out = law.control(t, x, &kin, &reference.sample(t));
        (plant.derivative(x, &kin, &kin.tau_from_u(&out.u)), out.s)
    };
    for k in 0..steps {
        let t = k as f64 * dt;
        let (k1, s) = f(t, &x, law);
        visit(t, &x, &s);
        let (k2, _) = f(t + dt / 2.0, &x.add_scaled(dt / 2.0, &k1), law);
        let (k3, _) = f(t + dt / 2.0, &x.add_scaled(dt / 2.0, &k2), law);
        let (k4, _) = f(t + dt, &x.add_scaled(dt, &k3), law);
        for i in 0..6 {
            x.eta[i] += dt / 6.0 * (k1.eta[i] + 2.0 * k2.eta[i] + 2.0 * k3.eta[i] + k4.eta[i]);
            x.nu[i] += dt / 6.0 * (k1.nu[i] + 2.0 * k2.nu[i] + 2.0 * k3.nu[i] + k4.nu[i]);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(8))]

    /// On the nominal model the TS-NTSMC stays on its manifold (`||s|| < 1e-5`)
    /// and the position error is below 0.01 m by `t_s`, from random initial
    /// states within 100 m and 20 m/s of the reference.
    #[test]
    fn ts_ntsmc_converges_by_the_specified_time(
        dp in [-100.0..100.0f64, -100.0..100.0f64, -20.0..20.0f64],
        dv in [-20.0..20.0f64, -10.0..10.0f64, -5.0..5.0f64],
        att in [-0.1..0.1f64, -0.1..0.1f64, -0.2..0.2f64],
        t_s in 5.0..30.0f64,
    ) {
        let nominal = Airship::paper();
        let mut law = TsNtsmcParams::paper(t_s).build(nominal).unwrap();
        let r0 = paper_reference(0.0);
        let s0 = State {
            eta: [r0.eta_d[0] + dp[0], r0.eta_d[1] + dp[1], r0.eta_d[2] + dp[2], att[0], att[1], att[2]],
            nu: [dv[0], dv[1], dv[2], 0.001, 0.001, 0.0],
        };
        let dt = 1e-3;
        let steps = ((t_s + 2.0) / dt) as usize;
        let mut max_s: f64 = 0.0;
        let mut max_err_after: f64 = 0.0;
        let mut err_before: f64 = 0.0;
        rk4_closed_loop(&nominal, &mut law, &paper_reference, s0, dt, steps, |t, x, s| {
            max_s = max_s.max(norm(s));
            let r = paper_reference(t);
            let pos_err = (0..3).map(|i| (x.eta[i] - r.eta_d[i]).abs()).fold(0.0, f64::max);
            if t >= t_s {
                max_err_after = max_err_after.max(pos_err);
            } else if t <= 0.5 * t_s {
                err_before = err_before.max(pos_err);
            }
        });
        prop_assert!(max_s < 1e-5, "max ||s|| = {max_s}");
        prop_assert!(max_err_after < 0.01, "position error after t_s: {max_err_after} m");
        // Not trivially converged early: the error is still large at t_s/2.
        prop_assert!(err_before > 0.05 * dp.iter().map(|x| x.abs()).fold(0.0, f64::max));
    }
}

#[test]
fn ts_ntsmc_starts_on_its_manifold_and_resets() {
    let nominal = Airship::paper();
    let s0 = State {
        eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
        nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
    };
    let kin = Kinematics::new(&s0.eta).unwrap();
    let r = paper_reference(0.0);
    let mut law = TsNtsmcParams::paper(20.0).build(nominal).unwrap();
    assert!(law.zeta().is_none());
    let out = law.control(0.0, &s0, &kin, &r);
    assert!(norm(&out.s) < 1e-12, "s(0) = {:?}", out.s);
    // With e_ddot(0) = 0 the law commands e_ddot(0) = 0 (up to the switching term, 0 at s = 0).
    let e_ddot = closed_loop_e_ddot(&nominal, &s0, &kin, &out.u, &r);
    assert!(norm(&e_ddot) < 1e-9, "{e_ddot:?}");
    // A different state later does not re-freeze zeta; reset does.
    let z = *law.zeta().unwrap();
    let mut s1 = s0;
    s1.eta[0] += 5.0;
    law.control(
        1.0,
        &s1,
        &Kinematics::new(&s1.eta).unwrap(),
        &paper_reference(1.0),
    );
    assert_eq!(*law.zeta().unwrap(), z);
    law.reset();
    assert!(law.zeta().is_none());
}

#[test]
fn ts_ntsmc_unforced_initial_acceleration_gives_zero_initial_control() {
    let nominal = Airship::paper();
    let s0 = State {
        eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
        nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
    };
    let kin = Kinematics::new(&s0.eta).unwrap();
    let mut p = TsNtsmcParams::paper(20.0);
    p.initial_acceleration = InitialAcceleration::Unforced;
    let mut law = p.build(nominal).unwrap();
    let out = law.control(0.0, &s0, &kin, &paper_reference(0.0));
    assert!(norm(&out.u) < 1e-9, "u(0) = {:?}", out.u);
    assert!(norm(&out.s) < 1e-12);
}

#[test]
fn ntsmc_guard_keeps_the_singular_case_finite_and_reports_it() {
    // e_dot = 0 on every axis with s = e != 0: h = 0, the unguarded law divides by 0.
    let nominal = Airship::paper();
    let mut law = NtsmcParams::paper(2.79).build(nominal).unwrap();
    let r = paper_reference(0.0);
    let kin0 = Kinematics::new(&[0.0, 0.0, 10.0, 0.0, 0.0, 0.0]).unwrap();
    let nu = kin0.body_velocity(&r.eta_d_dot);
    let state = State {
        eta: [5.0, -3.0, 10.0, 0.0, 0.0, 0.0],
        nu,
    };
    let kin = Kinematics::new(&state.eta).unwrap();
    let (_, e_dot) = tracking_error(&state, &kin, &r);
    assert!(norm(&e_dot) < 1e-12);
    let out = law.control(0.0, &state, &kin, &r);
    assert!(out.guard_active);
    assert!(out.u.iter().all(|u| u.is_finite()), "{:?}", out.u);
    // Nearby, with a tiny e_dot on one axis, the guard bounds the reaching term.
    let mut s2 = state;
    s2.nu[0] += 1e-9;
    let out2 = law.control(0.0, &s2, &Kinematics::new(&s2.eta).unwrap(), &r);
    assert!(
        out2.u.iter().all(|u| u.is_finite() && u.abs() < 1e9),
        "{:?}",
        out2.u
    );
    // A regular state does not trip it.
    let mut s3 = state;
    s3.nu[0] += 1.0;
    let out3 = law.control(0.0, &s3, &Kinematics::new(&s3.eta).unwrap(), &r);
    assert!(!out3.guard_active);
}

#[test]
fn bad_gains_name_the_field() {
    let nominal = Airship::paper();
    let field_of = |e: ControlError| match e {
        ControlError::InvalidParam { field, .. } => field.to_string(),
        ControlError::Manifold { source, .. } => source.to_string(),
        other => other.to_string(),
    };
    let mut p = NtsmcParams::paper(2.79);
    p.kappa = -1.0;
    assert_eq!(field_of(p.build(nominal).unwrap_err()), "kappa");
    let mut p = NtsmcParams::paper(2.79);
    p.a = 7;
    p.b = 3;
    let msg = p.build(nominal).unwrap_err().to_string();
    assert!(msg.contains("a/b") && msg.contains("Ntsmc"), "{msg}");
    let mut p = NtsmcParams::paper(2.79);
    p.eps = f64::NAN;
    assert_eq!(field_of(p.build(nominal).unwrap_err()), "eps");
    let mut p = TsNtsmcParams::paper(0.0);
    let msg = p.build(nominal).unwrap_err().to_string();
    assert!(msg.contains("t_s") && msg.contains("TsNtsmc"), "{msg}");
    p.t_s = 20.0;
    p.gamma = 0.0;
    assert_eq!(field_of(p.build(nominal).unwrap_err()), "gamma");
    p.gamma = 10.0;
    p.delta = -1.0;
    assert!(p.build(nominal).unwrap_err().to_string().contains("delta"));
    p.delta = 0.0;
    p.lambda2[3] = f64::NAN;
    assert!(
        p.build(nominal)
            .unwrap_err()
            .to_string()
            .contains("lambda2[3]")
    );
    let mut l = LinearSmcParams::example();
    l.phi[2] = -0.1;
    assert_eq!(field_of(l.build(nominal).unwrap_err()), "phi[2]");
}

#[test]
fn controller_configs_read_from_ron() {
    use controllers::ControllerConfig;
    let text = "[Ntsmc(c: (2.0, 2.0, 2.0, 2.0, 2.0, 2.0), a: 5, b: 3, kappa: 2.79),
                 TsNtsmc(t_s: 20.0, gamma: 10.0, lambda1: (2.0, 2.0, 2.0, 5.0, 5.0, 5.0),
                         lambda2: (0.001, 0.002, 0.002, 0.01, 0.01, 0.01))]";
    // Scenario files read with RON's `unwrap_variant_newtypes`, so a law's
    // fields sit directly inside its variant.
    let opts = ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES);
    let cfgs: Vec<ControllerConfig> = opts.from_str(text).unwrap();
    assert_eq!(cfgs[0], ControllerConfig::Ntsmc(NtsmcParams::paper(2.79)));
    assert_eq!(
        cfgs[1],
        ControllerConfig::TsNtsmc(TsNtsmcParams::paper(20.0))
    );
    assert_eq!(cfgs[1].specified_time_s(), Some(20.0));
    let bad = text.replace("kappa: 2.79", "kappa: 2.79, kapa: 1.0");
    let err = opts
        .from_str::<Vec<ControllerConfig>>(&bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains("kapa"), "{err}");
}
