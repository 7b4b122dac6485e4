//! The cascaded PID, loop by loop, against the equations of its module
//! documentation worked by hand, and its lanes against single runs.

use airship_model::{F64x, Kinematics, Real, State};
use controllers::{ControlError, Controller, Pid, PidParams, RefSample};

/// One axis' gains; the other axes off (zero gains, huge limits).
fn on_x(f: impl FnOnce(&mut PidParams)) -> Pid {
    let mut p = PidParams {
        pos_p: [0.0; 6],
        vel_max: [1e9; 6],
        vel_p: [0.0; 6],
        vel_i: [0.0; 6],
        vel_d: [0.0; 6],
        i_max: [1e9; 6],
        d_filter_hz: [1e9; 6],
        out_max: [1e9; 6],
    };
    f(&mut p);
    p.build().unwrap()
}

/// Level attitude, so that `eta_dot = nu` and the axes are the body's.
fn at(x_m: f64, u_m_s: f64) -> State {
    State {
        eta: [x_m, 0.0, 10.0, 0.0, 0.0, 0.0],
        nu: [u_m_s, 0.0, 0.0, 0.0, 0.0, 0.0],
    }
}

fn u_x(law: &mut Pid, t: f64, s: &State, r: &RefSample) -> f64 {
    let kin = Kinematics::new(&s.eta).unwrap();
    law.control(t, s, &kin, r).u[0]
}

fn still(x_d: f64, v_d: f64) -> RefSample {
    RefSample {
        eta_d: [x_d, 0.0, 10.0, 0.0, 0.0, 0.0],
        eta_d_dot: [v_d, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..Default::default()
    }
}

#[test]
fn the_position_loop_asks_for_a_limited_velocity_plus_the_reference_s() {
    let mut law = on_x(|p| {
        p.pos_p[0] = 0.5;
        p.vel_max[0] = 1.0;
        p.vel_p[0] = 2.0;
    });
    // 1 m short of the target: 0.5 m/s asked for, u = 2 * 0.5.
    assert_eq!(u_x(&mut law, 0.0, &at(9.0, 0.0), &still(10.0, 0.0)), 1.0);
    // 10 m short: the velocity is limited to 1 m/s.
    assert_eq!(u_x(&mut law, 0.0, &at(0.0, 0.0), &still(10.0, 0.0)), 2.0);
    // On the target, the reference velocity fed forward, flying 0.2 m/s:
    // err = 0.3 - 0.2.
    let u = u_x(&mut law, 0.0, &at(10.0, 0.2), &still(10.0, 0.3));
    assert!((u - 2.0 * (0.3 - 0.2)).abs() < 1e-15, "{u}");
    // Past the target, flying away: both push back.
    assert!(u_x(&mut law, 0.0, &at(11.0, 0.5), &still(10.0, 0.0)) < -1.0);
}

#[test]
fn the_integrator_accumulates_per_update_and_stops_at_its_limit() {
    let mut law = on_x(|p| {
        p.vel_i[0] = 2.0;
        p.i_max[0] = 0.35;
    });
    // err = 0.5 m/s held: the first update has no dt, then +2 * 0.5 * 0.1.
    let (s, r) = (at(10.0, 0.0), still(10.0, 0.5));
    let got: Vec<f64> = (0..6)
        .map(|k| u_x(&mut law, 0.1 * k as f64, &s, &r))
        .collect();
    let want = [0.0, 0.1, 0.2, 0.3, 0.35, 0.35];
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < 1e-12, "{got:?}");
    }
    assert!((law.state().integrator[0] - 0.35).abs() < 1e-15);
    // reset() forgets it.
    law.reset();
    assert_eq!(u_x(&mut law, 0.0, &s, &r), 0.0);
}

#[test]
fn the_derivative_is_low_pass_filtered() {
    // tau = 1 / (2 pi f) = 1 s; a step of the error from 0 to 1 m/s over
    // one 0.1 s update: raw = vel_d * 10, alpha = 0.1 / 1.1.
    let mut law = on_x(|p| {
        p.vel_d[0] = 1.0;
        p.d_filter_hz[0] = 1.0 / (2.0 * std::f64::consts::PI);
    });
    let s = at(10.0, 0.0);
    assert_eq!(u_x(&mut law, 0.0, &s, &still(10.0, 0.0)), 0.0);
    let u1 = u_x(&mut law, 0.1, &s, &still(10.0, 1.0));
    let alpha = 0.1 / 1.1;
    assert!((u1 - alpha * 10.0).abs() < 1e-12, "{u1}");
    // The error holds: the raw derivative is 0, the filter decays.
    let u2 = u_x(&mut law, 0.2, &s, &still(10.0, 1.0));
    assert!((u2 - (1.0 - alpha) * alpha * 10.0).abs() < 1e-12, "{u2}");
}

/// While the output saturates, the integrator does not grow (AC_PID's
/// limit); once it does not, it integrates again.
#[test]
fn the_integrator_does_not_wind_up_while_the_output_saturates() {
    let mut law = on_x(|p| {
        p.vel_p[0] = 100.0;
        p.vel_i[0] = 1.0;
        p.out_max[0] = 7.0;
    });
    let s = at(10.0, 0.0);
    for k in 0..5 {
        assert_eq!(u_x(&mut law, 0.1 * k as f64, &s, &still(10.0, 1.0)), 7.0);
        assert_eq!(law.state().integrator[0], 0.0, "update {k}");
    }
    // err = 0.01 m/s: out = 1 N, within the limit.
    u_x(&mut law, 0.5, &s, &still(10.0, 0.01));
    assert!((law.state().integrator[0] - 0.01 * 0.1).abs() < 1e-15);
}

/// `d_filter_hz = 0` is no filter, as AC_PID's `FLTD = 0`; `s` is minus
/// the velocity error, as the sliding variables' sign.
#[test]
fn an_unfiltered_derivative_and_the_sign_of_s() {
    let mut law = on_x(|p| {
        p.vel_d[0] = 1.0;
        p.d_filter_hz[0] = 0.0;
    });
    let s = at(10.0, 0.0);
    u_x(&mut law, 0.0, &s, &still(10.0, 0.0));
    assert!((u_x(&mut law, 0.1, &s, &still(10.0, 1.0)) - 10.0).abs() < 1e-12);
    let kin = Kinematics::new(&s.eta).unwrap();
    let out = law.control(0.2, &s, &kin, &still(10.0, 0.5));
    assert_eq!(out.s[0], -0.5);
}

#[test]
fn the_output_is_limited() {
    let mut law = on_x(|p| {
        p.vel_p[0] = 100.0;
        p.out_max[0] = 7.0;
    });
    assert_eq!(u_x(&mut law, 0.0, &at(10.0, 0.0), &still(10.0, 1.0)), 7.0);
    assert_eq!(u_x(&mut law, 0.0, &at(10.0, 0.0), &still(10.0, -1.0)), -7.0);
}

#[test]
fn bad_gains_are_refused_by_name() {
    type Spoil = fn(&mut PidParams);
    let cases: [(Spoil, &str); 5] = [
        (|p| p.pos_p[2] = -1.0, "pos_p[2]"),
        (|p| p.vel_max[0] = 0.0, "vel_max[0]"),
        (|p| p.vel_i[5] = f64::NAN, "vel_i[5]"),
        (|p| p.d_filter_hz[3] = -1.0, "d_filter_hz[3]"),
        (|p| p.out_max[1] = f64::INFINITY, "out_max[1]"),
    ];
    for (spoil, field) in cases {
        let mut p = PidParams::example();
        spoil(&mut p);
        match p.build() {
            Err(ControlError::InvalidParam { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

/// Four lanes in lock-step give each lane the bits one law gives it.
#[test]
fn lanes_give_the_bits_of_single_laws() {
    // The derivative on and a tight output limit, so that every branch
    // (filter, saturation, the frozen integrator) is taken in some lane.
    let mut p = PidParams::example();
    p.vel_d = [2.0; 6];
    p.d_filter_hz = [3.0, 0.0, 3.0, 3.0, 0.0, 3.0];
    p.out_max = [5.0; 6];
    let law = p.build().unwrap();
    let mut lanes = Pid::<F64x<4>>::lanes(&law);
    let mut single: Vec<Pid> = (0..4).map(|_| law).collect();
    for k in 0..50 {
        let t = 0.01 * k as f64;
        let r = RefSample {
            eta_d: [0.3 * t, 0.0, 10.0, 0.0, 0.0, 0.02],
            eta_d_dot: [0.3, 0.0, 0.0, 0.0, 0.0, 0.0],
            ..Default::default()
        };
        let states: Vec<State> = (0..4)
            .map(|l| State {
                eta: [
                    l as f64,
                    -(l as f64),
                    10.0 + 0.1 * t,
                    0.01 * l as f64,
                    0.0,
                    0.1,
                ],
                nu: [0.5 * l as f64, 0.2, 0.0, 0.0, 0.01 * t, 0.0],
            })
            .collect();
        let mut x = State::<F64x<4>>::splat(&states[0]);
        for (l, s) in states.iter().enumerate() {
            x.set_lane(l, s);
        }
        let kin = Kinematics::evaluate(&x.eta);
        let out = lanes.control(t, &x, &kin, &r);
        for (l, law) in single.iter_mut().enumerate() {
            let kin = Kinematics::new(&states[l].eta).unwrap();
            let one = law.control(t, &states[l], &kin, &r);
            for i in 0..6 {
                assert_eq!(
                    out.u[i].lane(l).to_bits(),
                    one.u[i].to_bits(),
                    "step {k} lane {l} axis {i}"
                );
                assert_eq!(out.s[i].lane(l).to_bits(), one.s[i].to_bits());
            }
        }
    }
}

/// The loop holds a sampled law over RK4's stages and refuses to fly it
/// with Dormand-Prince: the PID must say it is one in every form it flies
/// in (alone, in lanes, and behind `AnyController`).
#[test]
fn the_pid_is_a_sampled_law_in_every_form() {
    let law = PidParams::example().build().unwrap();
    assert!(Controller::<f64>::is_sampled(&law));
    assert!(Controller::<F64x<4>>::is_sampled(&Pid::<F64x<4>>::lanes(
        &law
    )));
    assert!(controllers::AnyController::from(controllers::AnyLaw::Pid(law)).is_sampled());
}
