//! Scenarios through the loop: determinism, integrators, divergence as an
//! outcome, references, metrics.

use closed_loop::{AxisHeading, IntegratorConfig, Outcome, ReferenceConfig, Term};
use controllers::{ControllerConfig, LinearSmcParams, Reference, TsNtsmcParams};
use proptest::prelude::*;
use sim_runner::{Scenario, run_all};

fn short_paper(t_end_s: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.sim.t_end_s = t_end_s;
    s
}

#[test]
fn runs_are_bit_identical() {
    let s = short_paper(5.0);
    let p = s.prepare().unwrap();
    let a = run_all(&s, &p, true);
    let b = run_all(&s, &p, true);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.summary, y.summary);
        assert_eq!(x.trace, y.trace);
    }
}

#[test]
fn time_is_k_times_dt() {
    let s = short_paper(10.0);
    let p = s.prepare().unwrap();
    let r = &run_all(&s, &p, true)[1];
    let rows = &r.trace.as_ref().unwrap().rows;
    // Every 50th step start, then the final state at t_end.
    assert_eq!(rows.len(), 201);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row.time_s, (i as u64 * 50) as f64 * 1e-3);
    }
    assert_eq!(rows[200].time_s, 10.0);
    assert_eq!(rows[200].eta, r.summary.final_state.eta);
}

#[test]
fn zero_order_hold_and_dormand_prince_also_converge_by_t_s() {
    // TS-NTSMC with a boundary layer (continuous law) for the adaptive
    // integrator; the unit-vector law for the sampled controller. Sampled,
    // the law's velocity loop (lambda1/lambda2 = 2000 1/s) needs a control
    // period below 1 ms: at 2 kHz it converges, at 500 Hz it diverges.
    for (integrator, dt) in [
        (IntegratorConfig::ZohRk4 { control_dt_s: 5e-4 }, 2.5e-4),
        (
            IntegratorConfig::DormandPrince {
                rtol: 1e-8,
                atol: 1e-9,
                max_dt_s: 0.01,
                min_dt_s: 1e-9,
            },
            1e-3,
        ),
    ] {
        let mut s = short_paper(22.0);
        s.sim.integrator = integrator;
        s.sim.dt_s = dt;
        s.sim.log_interval_s = 0.5;
        s.controllers.truncate(2);
        s.controllers.remove(0);
        if let IntegratorConfig::DormandPrince { .. } = integrator
            && let ControllerConfig::TsNtsmc(p) = &mut s.controllers[0].law
        {
            p.delta = 1e-3;
        }
        let p = s.prepare().unwrap();
        let r = &run_all(&s, &p, true)[0];
        assert_eq!(r.summary.outcome, Outcome::Completed, "{integrator:?}");
        let t = r.summary.metrics.convergence_time_s.expect("converges");
        assert!(t <= 20.05, "{integrator:?}: {t}");
        let rows = &r.trace.as_ref().unwrap().rows;
        // Log rows land on the log grid whatever the integrator, and the
        // last is the final state at t_end.
        assert_eq!(rows.len(), 45, "{integrator:?}");
        assert_eq!(rows[44].time_s, 22.0, "{integrator:?}");
        assert_eq!(rows[44].eta, r.summary.final_state.eta, "{integrator:?}");
        assert!(
            (rows[10].time_s - 5.0).abs() < 1e-9,
            "{integrator:?}: {}",
            rows[10].time_s
        );
    }
}

#[test]
fn a_slow_sampled_ts_ntsmc_diverges_as_an_outcome() {
    let mut s = short_paper(5.0);
    s.sim.integrator = IntegratorConfig::ZohRk4 {
        control_dt_s: 0.002,
    };
    s.controllers.truncate(2);
    s.controllers.remove(0);
    let p = s.prepare().unwrap();
    let r = &run_all(&s, &p, false)[0];
    assert!(
        matches!(r.summary.outcome, Outcome::Diverged { .. }),
        "{:?}",
        r.summary.outcome
    );
}

#[test]
fn dormand_prince_agrees_with_rk4_on_a_smooth_law() {
    let mut s = short_paper(30.0);
    s.controllers = vec![sim_runner::ControllerEntry {
        label: "lin".into(),
        display: None,
        law: ControllerConfig::LinearSmc(LinearSmcParams::example()),
        paper_convergence_s: None,
        disturbance_observer: None,
    }];
    let p = s.prepare().unwrap();
    let rk = run_all(&s, &p, false)[0].summary.final_state;
    s.sim.integrator = IntegratorConfig::DormandPrince {
        rtol: 1e-10,
        atol: 1e-10,
        max_dt_s: 0.05,
        min_dt_s: 1e-9,
    };
    let p = s.prepare().unwrap();
    let r = &run_all(&s, &p, false)[0];
    assert!(
        r.summary.steps < 30_000 / 4,
        "adaptive steps: {}",
        r.summary.steps
    );
    let dp = r.summary.final_state;
    for i in 0..6 {
        assert!(
            (rk.eta[i] - dp.eta[i]).abs() < 1e-6,
            "eta[{i}]: {} vs {}",
            rk.eta[i],
            dp.eta[i]
        );
    }
}

#[test]
fn a_divergence_is_an_outcome_with_a_reason() {
    // A linear SMC with a huge gain on an airship whose model is badly
    // wrong spins up until a bound trips: reported, not a panic.
    let mut s = short_paper(50.0);
    s.plant = sim_runner::PlantConfig::Factors(
        [(airship_model::ParamId::IX, 0.05)].into_iter().collect(),
    );
    s.sim.dt_s = 0.01;
    s.sim.log_interval_s = 0.1;
    s.controllers = vec![sim_runner::ControllerEntry {
        label: "ts".into(),
        display: None,
        law: ControllerConfig::TsNtsmc(TsNtsmcParams::paper(20.0)),
        paper_convergence_s: None,
        disturbance_observer: None,
    }];
    let p = s.prepare().unwrap();
    let r = &run_all(&s, &p, true)[0];
    match &r.summary.outcome {
        Outcome::Diverged { time_s: t_s, why } => {
            assert!(*t_s > 0.0 && *t_s < 50.0);
            assert!(!why.is_empty());
            assert_eq!(r.record.outcome, "diverged");
            // A diverged run never converged, whatever its error did before.
            assert_eq!(r.summary.metrics.convergence_time_s, None);
            assert_eq!(r.summary.metrics.axis_convergence_s, [None; 6]);
            assert!(r.summary.final_state.first_non_finite().is_none());
        }
        other => panic!(
            "expected a divergence at dt = 0.01 s (RK4 unstable above 1.4e-3 s), got {other:?}"
        ),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Analytic reference derivatives match central differences.
    #[test]
    fn reference_derivatives_match_finite_differences(
        amp in -200.0..200.0f64, w in 0.001..0.5f64, ph in -3.0..3.0f64, c in -10.0..10.0f64,
        rate in -2.0..2.0f64, t in 0.0..400.0f64, radius in 1.0..100.0f64, hw in -0.2..0.2f64,
    ) {
        prop_assume!(hw.abs() > 1e-3 && 0.5 * radius * hw.abs() > 2.0 * closed_loop::MIN_TANGENT_SPEED_M_S);
        let refs = [
            ReferenceConfig::PerAxis {
                x: vec![Term::Sine { amplitude: amp, omega_rad_s: w, phase_rad: ph }, Term::Constant(c)],
                y: vec![Term::Ramp { rate }],
                z: vec![Term::Constant(c)],
                roll: vec![],
                pitch: vec![Term::Sine { amplitude: 0.1, omega_rad_s: 2.0 * w, phase_rad: 0.0 }],
                yaw: vec![Term::Ramp { rate: 0.01 }],
                heading: AxisHeading::Terms,
            }
            .build(400.0)
            .unwrap(),
            ReferenceConfig::Helix(closed_loop::reference::Helix {
                centre_m: [c, -c],
                radius_m: radius,
                omega_rad_s: hw,
                z0_m: 10.0,
                z_rate_m_s: rate,
                heading: Default::default(),
            })
            .build(400.0)
            .unwrap(),
            // An ellipse with its nose along the path: the yaw's second
            // derivative comes from the third derivatives of x and y.
            ReferenceConfig::PerAxis {
                x: vec![Term::Sine { amplitude: radius, omega_rad_s: hw, phase_rad: ph + std::f64::consts::FRAC_PI_2 }],
                y: vec![Term::Sine { amplitude: 0.5 * radius, omega_rad_s: hw, phase_rad: ph }, Term::Constant(c)],
                z: vec![Term::Constant(c)],
                roll: vec![],
                pitch: vec![],
                yaw: vec![],
                heading: AxisHeading::Tangent,
            }
            .build(400.0)
            .unwrap(),
        ];
        let h = 1e-4;
        for r in &refs {
            let (m, z, p) = (r.sample(t - h), r.sample(t), r.sample(t + h));
            for i in 0..6 {
                let d = (p.eta_d[i] - m.eta_d[i]) / (2.0 * h);
                let dd = (p.eta_d_dot[i] - m.eta_d_dot[i]) / (2.0 * h);
                prop_assert!((d - z.eta_d_dot[i]).abs() <= 1e-6 * (1.0 + z.eta_d_dot[i].abs()));
                prop_assert!((dd - z.eta_d_ddot[i]).abs() <= 1e-6 * (1.0 + z.eta_d_ddot[i].abs()));
            }
        }
        // The helix heading and the tangent heading follow the horizontal
        // velocity.
        for r in &refs[1..] {
            let s = r.sample(t);
            let heading = s.eta_d_dot[1].atan2(s.eta_d_dot[0]);
            let diff = (s.eta_d[5] - heading).rem_euclid(std::f64::consts::TAU);
            prop_assert!(diff < 1e-9 || (std::f64::consts::TAU - diff) < 1e-9);
        }
    }
}

#[test]
fn convergence_time_is_checked_at_every_step_not_only_logged_ones() {
    // Log only every 10 s: the metrics must still see every step.
    let mut s = short_paper(25.0);
    s.sim.log_interval_s = 10.0;
    let p = s.prepare().unwrap();
    let coarse = run_all(&s, &p, true);
    s.sim.log_interval_s = 0.001;
    let p = s.prepare().unwrap();
    let fine = run_all(&s, &p, true);
    for (c, f) in coarse.iter().zip(&fine) {
        assert_eq!(c.summary.metrics, f.summary.metrics);
    }
    // And the time is on the step grid, after the last step out of tolerance.
    let rows = &fine[1].trace.as_ref().unwrap().rows;
    let t_c = fine[1].summary.metrics.convergence_time_s.unwrap();
    let last_bad = rows
        .iter()
        .filter(|r| (0..3).any(|i| (r.eta[i] - r.eta_d[i]).abs() > 0.01))
        .map(|r| r.time_s)
        .fold(f64::NAN, f64::max);
    assert!(
        (t_c - (last_bad + 0.001)).abs() < 1e-9,
        "{t_c} vs {last_bad}"
    );
}

/// A circle written per axis with `heading: Tangent` is the helix's tangent
/// heading, unwrapped over several turns in both directions, and continuous
/// at every wrap of `atan2`.
#[test]
fn tangent_heading_unwraps_like_the_helix() {
    for w in [0.05, -0.05] {
        let helix = ReferenceConfig::Helix(closed_loop::reference::Helix {
            centre_m: [3.0, -4.0],
            radius_m: 20.0,
            omega_rad_s: w,
            z0_m: 10.0,
            z_rate_m_s: 0.0,
            heading: Default::default(),
        })
        .build(400.0)
        .unwrap();
        let circle = ReferenceConfig::PerAxis {
            x: vec![
                Term::Sine {
                    amplitude: 20.0,
                    omega_rad_s: w,
                    phase_rad: std::f64::consts::FRAC_PI_2,
                },
                Term::Constant(3.0),
            ],
            y: vec![
                Term::Sine {
                    amplitude: 20.0,
                    omega_rad_s: w,
                    phase_rad: 0.0,
                },
                Term::Constant(-4.0),
            ],
            z: vec![Term::Constant(10.0)],
            roll: vec![],
            pitch: vec![],
            yaw: vec![],
            heading: AxisHeading::Tangent,
        }
        .build(400.0)
        .unwrap();
        let mut prev = circle.sample(0.0).eta_d[5];
        // 400 s at 0.05 rad/s is 3.2 turns; step across every table entry.
        for k in 0..=40_000 {
            let t = k as f64 * 0.01 + 0.003;
            let (h, c) = (helix.sample(t), circle.sample(t));
            for i in 0..6 {
                assert!(
                    (h.eta_d[i] - c.eta_d[i]).abs() < 1e-9,
                    "eta_d[{i}] at t = {t}: {} vs {}",
                    h.eta_d[i],
                    c.eta_d[i]
                );
                assert!(
                    (h.eta_d_dot[i] - c.eta_d_dot[i]).abs() < 1e-9,
                    "eta_d_dot[{i}] at t = {t}"
                );
                assert!(
                    (h.eta_d_ddot[i] - c.eta_d_ddot[i]).abs() < 1e-9,
                    "eta_d_ddot[{i}] at t = {t}"
                );
            }
            assert!(
                (c.eta_d[5] - prev).abs() < 0.01,
                "a jump of {} at t = {t}",
                c.eta_d[5] - prev
            );
            prev = c.eta_d[5];
        }
        assert!(
            prev.abs() > 3.0 * std::f64::consts::TAU,
            "three turns unwrapped: {prev}"
        );
    }
}

/// A path that stops has no tangent: refused at build time with the field,
/// the instant and the speed; and yaw terms beside `Tangent` are refused.
#[test]
fn tangent_heading_refuses_a_path_that_stops_and_yaw_terms() {
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper.ron"
    ))
    .unwrap();
    // x = 180 sin(0.01 t) alone stops at t = 50 pi s; its speed 1.8 cos(0.01 t)
    // falls below 0.05 m/s at t = 100 acos(0.05 / 1.8) = 154.3 s.
    let stops = src
        .replace("y: [Sine(amplitude: 120.0, omega_rad_s: 0.02)],", "")
        .replace("yaw: [Constant(0.02)],", "heading: Tangent,");
    let load = |text: &str| {
        Scenario::from_ron(text, std::path::Path::new("tangent.ron"))
            .and_then(|s| s.prepare().map(|_| s))
    };
    let err = load(&stops).unwrap_err();
    assert_eq!(err.field(), Some("reference.PerAxis.heading"), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("t = 154.3") && msg.contains("m/s"), "{msg}");
    let both = src.replace(
        "yaw: [Constant(0.02)],",
        "yaw: [Constant(0.02)], heading: Tangent,",
    );
    let err = load(&both).unwrap_err();
    assert_eq!(err.field(), Some("reference.PerAxis.heading"), "{err}");
    assert!(err.to_string().contains("leave out the yaw terms"), "{err}");
    // A circle of 0.5 m at 50 rad/s turns faster than a heading can follow
    // (and than the unwrap table resolves): refused, not wrapped wrongly.
    let spins = src
        .replace(
            "x: [Sine(amplitude: 180.0, omega_rad_s: 0.01)],",
            "x: [Sine(amplitude: 0.5, omega_rad_s: 50.0, phase_rad: 1.5707963267948966)],",
        )
        .replace(
            "y: [Sine(amplitude: 120.0, omega_rad_s: 0.02)],",
            "y: [Sine(amplitude: 0.5, omega_rad_s: 50.0)],",
        )
        .replace("yaw: [Constant(0.02)],", "heading: Tangent,");
    let err = load(&spins).unwrap_err();
    assert_eq!(err.field(), Some("reference.PerAxis.heading"), "{err}");
    assert!(err.to_string().contains("turns at 5.000e1 rad/s"), "{err}");
    // The paper's path itself has a tangent everywhere (at least 0.8 m/s).
    let paper = src.replace("yaw: [Constant(0.02)],", "heading: Tangent,");
    load(&paper).unwrap();
}
