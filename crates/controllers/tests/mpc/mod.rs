//! The MPC: its QP solver agrees with clarabel, it never commands outside
//! its limits, with the limits far away it is the finite-horizon LQR of the
//! same problem (a Riccati recursion, computed apart), it tracks the
//! nominal airship within a tight box, lanes give the single law's bits,
//! and bad parameters are refused by name.

use airship_model::{Airship, Kinematics, State, Vec6};
use controllers::box_qp::{objective, solve_box_qp};
use controllers::{
    ControlError, Controller, InputLimits, LawParams, LtvProblem, MAX_INPUTS, Mpc, MpcParams,
    RefSample,
};
use proptest::prelude::*;

use crate::dob::{fly_lanes_against_single_laws, hover, step};

// Shared with `benches/mpc.rs`, which times both solvers on one plan.
mod clarabel_qp;
use clarabel_qp::clarabel_solve;

/// The body wrench within `±max` per axis (a wrench box's channels).
fn wrench_box(max: &Vec6) -> InputLimits {
    let mut map = [[0.0; MAX_INPUTS]; 6];
    for a in 0..6 {
        map[a][a] = 1.0;
    }
    let lo: Vec<f64> = max.iter().map(|m| -m).collect();
    InputLimits::channels(&map, &lo, max).unwrap()
}

/// `H`, `c`, `lo`, `hi` and a start.
type BoxQp = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

fn qp_strategy() -> impl Strategy<Value = BoxQp> {
    (1usize..=24).prop_flat_map(|n| {
        (
            prop::collection::vec(-1.0..1.0f64, n * n),
            prop::collection::vec(-10.0..10.0f64, n),
            prop::collection::vec((-2.0..0.5f64, 0.0..2.0f64, 0u8..4), n),
            prop::collection::vec(-3.0..3.0f64, n),
        )
            .prop_map(move |(l, c, b, warm)| {
                // H = L L^T + 0.05 I: positive definite, often badly scaled.
                let mut h = vec![0.0; n * n];
                for i in 0..n {
                    for j in 0..n {
                        h[i * n + j] = (0..n).map(|k| l[i * n + k] * l[j * n + k]).sum::<f64>();
                    }
                    h[i * n + i] += 0.05;
                }
                let lo = b
                    .iter()
                    .map(|&(lo, _, f)| if f == 0 { f64::NEG_INFINITY } else { lo })
                    .collect();
                let hi = b
                    .iter()
                    .map(|&(lo, w, f)| if f == 1 { f64::INFINITY } else { lo + w })
                    .collect();
                (h, c, lo, hi, warm)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// Projected Newton ends inside the box at clarabel's optimum, from any
    /// start.
    #[test]
    fn projected_newton_finds_clarabels_optimum((h, c, lo, hi, warm) in qp_strategy()) {
        let mut x = warm;
        let mut work = Vec::new();
        let report = solve_box_qp(&h, &c, &lo, &hi, &mut x, &mut work);
        prop_assert!(report.converged, "{report:?}");
        for i in 0..c.len() {
            prop_assert!(x[i] >= lo[i] && x[i] <= hi[i], "x[{i}] = {} outside [{}, {}]", x[i], lo[i], hi[i]);
        }
        let reference = clarabel_solve(&h, &c, &lo, &hi);
        let (ours, theirs) = (objective(&h, &c, &x), objective(&h, &c, &reference));
        prop_assert!(ours <= theirs + 1e-8 * (1.0 + theirs.abs()), "{ours} against clarabel's {theirs}");
    }

    /// Whatever the state, the box or the layout, every planned channel is
    /// within its range, and so is the wrench applied.
    #[test]
    fn the_plan_never_leaves_the_limits(
        offset in prop::array::uniform6(-5.0..5.0f64),
        vel in prop::array::uniform6(-1.0..1.0f64),
        width in prop::array::uniform6(0.01..3.0f64),
        thrusters in prop::option::of((3usize..=8, prop::collection::vec(-1.0..1.0f64, 6 * 8))),
        horizon in 1usize..12,
    ) {
        let limits = match thrusters {
            None => wrench_box(&width),
            Some((n, b)) => {
                let mut map = [[0.0; MAX_INPUTS]; 6];
                for a in 0..6 {
                    for j in 0..n {
                        map[a][j] = b[a * 8 + j];
                    }
                }
                let lo = vec![0.0; n];
                let hi: Vec<f64> = (0..n).map(|j| width[j % 6]).collect();
                InputLimits::channels(&map, &lo, &hi).unwrap()
            }
        };
        let p = MpcParams { horizon, ..MpcParams::example() };
        let mut law = p.build_limited(Airship::paper(), &limits).unwrap();
        let state = State {
            eta: [offset[0], offset[1], 10.0 + offset[2], 0.05 * offset[3], 0.05 * offset[4], 0.1 * offset[5]],
            nu: vel,
        };
        let kin = Kinematics::new(&state.eta).unwrap();
        let out = law.control(0.0, &state, &kin, &hover());
        let plan = law.plan();
        for (i, w) in plan.iter().enumerate() {
            let (lo, hi) = limits.range(i % limits.len());
            prop_assert!(*w >= lo && *w <= hi, "plan[{i}] = {w} outside [{lo}, {hi}]");
        }
        let tau = kin.tau_from_u(&out.u);
        let applied = limits.wrench(&plan[..limits.len()]);
        for a in 0..6 {
            prop_assert!((tau[a] - applied[a]).abs() <= 1e-9 * (1.0 + applied[a].abs()));
        }
    }
}

/// `a x = b` by Gaussian elimination with partial pivoting (dense, small).
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for col in 0..n {
        let p = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap();
        a.swap(col, p);
        b.swap(col, p);
        for r in col + 1..n {
            let f = a[r][col] / a[col][col];
            for k in col..n {
                a[r][k] -= f * a[col][k];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// The first input of the finite-horizon LQR of `pb`, by the backward
/// Riccati recursion with affine terms (no condensing, no QP):
/// `V_k(x) = x^T P_k x + 2 p_k^T x`, `P_N = Q_N`, `p_N = 0`.
fn riccati_first_input(pb: &LtvProblem) -> Vec<f64> {
    let n = pb.a.len();
    let m = pb.m;
    let a = |k: usize, i: usize, j: usize| pb.a[k][i * 12 + j];
    let b = |k: usize, i: usize, j: usize| pb.b[k][i * m + j];
    let mut pm: Vec<Vec<f64>> = (0..12)
        .map(|i| {
            (0..12)
                .map(|j| if i == j { pb.q[n][i] } else { 0.0 })
                .collect()
        })
        .collect();
    let mut pv = vec![0.0; 12];
    for k in (0..n).rev() {
        // S = R + B^T P B, M = B^T P A, v = B^T (P d + p) - rt.
        let pb_: Vec<Vec<f64>> = (0..12)
            .map(|i| {
                (0..m)
                    .map(|j| (0..12).map(|l| pm[i][l] * b(k, l, j)).sum())
                    .collect()
            })
            .collect();
        let pa: Vec<Vec<f64>> = (0..12)
            .map(|i| {
                (0..12)
                    .map(|j| (0..12).map(|l| pm[i][l] * a(k, l, j)).sum())
                    .collect()
            })
            .collect();
        let s: Vec<Vec<f64>> = (0..m)
            .map(|i| {
                (0..m)
                    .map(|j| pb.r[i * m + j] + (0..12).map(|l| b(k, l, i) * pb_[l][j]).sum::<f64>())
                    .collect()
            })
            .collect();
        let mm: Vec<Vec<f64>> = (0..m)
            .map(|i| {
                (0..12)
                    .map(|j| (0..12).map(|l| b(k, l, i) * pa[l][j]).sum())
                    .collect()
            })
            .collect();
        let pd_p: Vec<f64> = (0..12)
            .map(|i| (0..12).map(|l| pm[i][l] * pb.d[k][l]).sum::<f64>() + pv[i])
            .collect();
        let v: Vec<f64> = (0..m)
            .map(|i| (0..12).map(|l| b(k, l, i) * pd_p[l]).sum::<f64>() - pb.rt[k][i])
            .collect();
        if k == 0 {
            let rhs: Vec<f64> = (0..m)
                .map(|i| -(v[i] + (0..12).map(|j| mm[i][j] * pb.dx0[j]).sum::<f64>()))
                .collect();
            return solve(s, rhs);
        }
        // S^-1 M and S^-1 v, column by column.
        let sinv_m: Vec<Vec<f64>> = {
            let cols: Vec<Vec<f64>> = (0..12)
                .map(|j| solve(s.clone(), (0..m).map(|i| mm[i][j]).collect()))
                .collect();
            (0..m)
                .map(|i| (0..12).map(|j| cols[j][i]).collect())
                .collect()
        };
        let sinv_v = solve(s.clone(), v.clone());
        let mut np = vec![vec![0.0; 12]; 12];
        let mut nv = vec![0.0; 12];
        for i in 0..12 {
            for j in 0..12 {
                let apa: f64 = (0..12).map(|l| a(k, l, i) * pa[l][j]).sum();
                let msm: f64 = (0..m).map(|l| mm[l][i] * sinv_m[l][j]).sum();
                np[i][j] = if i == j { pb.q[k][i] } else { 0.0 } + apa - msm;
            }
            nv[i] = (0..12).map(|l| a(k, l, i) * pd_p[l]).sum::<f64>()
                - (0..m).map(|l| mm[l][i] * sinv_v[l]).sum::<f64>();
        }
        pm = np;
        pv = nv;
    }
    unreachable!()
}

/// A reference that climbs and turns, with every derivative non-zero.
fn turning() -> RefSample {
    RefSample {
        eta_d: [5.0, -3.0, 12.0, 0.0, 0.0, 0.4],
        eta_d_dot: [2.0, 0.5, -0.2, 0.0, 0.0, 0.05],
        eta_d_ddot: [-0.02, 0.03, 0.0, 0.0, 0.0, 0.001],
    }
}

#[test]
fn with_the_limits_far_away_it_is_the_finite_horizon_lqr() {
    let p = MpcParams {
        horizon: 15,
        ..MpcParams::example()
    };
    let mut law = p.build(Airship::paper()).unwrap();
    for (eta, nu) in [
        (
            [6.0, -2.5, 11.0, 0.02, -0.03, 0.5],
            [1.5, 0.3, 0.1, 0.0, 0.01, 0.02],
        ),
        (
            [-1.0, 4.0, 9.0, -0.1, 0.05, 0.1],
            [3.0, -0.5, 0.2, 0.05, -0.02, 0.1],
        ),
    ] {
        let state = State { eta, nu };
        // From no plan: the linearisation the first plan uses.
        law.reset();
        let pb = law.problem(&state, &turning());
        let lqr = riccati_first_input(&pb);
        let kin = Kinematics::new(&state.eta).unwrap();
        let out = law.control(0.0, &state, &kin, &turning());
        let tau = kin.tau_from_u(&out.u);
        for a in 0..6 {
            assert!(
                (tau[a] - lqr[a]).abs() <= 1e-7 * (1.0 + lqr[a].abs()),
                "axis {a}: MPC {} against Riccati {}",
                tau[a],
                lqr[a]
            );
        }
        // Something to compare: the first input is not trivially zero.
        assert!(lqr.iter().map(|v| v.abs()).sum::<f64>() > 1.0, "{lqr:?}");
        assert!(law.last_report().converged);
    }
}

/// A box a fifth of what the unconstrained law asks at first: the law
/// rides its limits, never beyond them, and still brings the airship to
/// the point. (With a box ten times tighter, 2 N and 0.5 N·m, this 1 s
/// horizon is too short to see the braking the box needs, and yaw
/// overshoots without end: a horizon must span the limited manoeuvre.)
#[test]
fn it_rides_a_tight_box_to_the_reference() {
    let plant = Airship::paper();
    let max: Vec6 = [20.0, 20.0, 20.0, 5.0, 5.0, 5.0];
    let limits = wrench_box(&max);
    let mut law = MpcParams::example().build_limited(plant, &limits).unwrap();
    let mut x = State {
        eta: [3.0, -2.0, 11.0, 0.0, 0.0, 0.2],
        nu: [0.0; 6],
    };
    let h = 0.01;
    let mut at_limit = 0;
    for k in 0..6000 {
        let kin = Kinematics::new(&x.eta).unwrap();
        let out = law.control(k as f64 * h, &x, &kin, &hover());
        let tau = kin.tau_from_u(&out.u);
        for a in 0..6 {
            assert!(
                tau[a].abs() <= max[a] * (1.0 + 1e-9),
                "step {k}, axis {a}: {}",
                tau[a]
            );
            at_limit += usize::from(tau[a].abs() >= max[a] * (1.0 - 1e-9));
        }
        x = step(&plant, &x, &tau, &[0.0; 6], h);
    }
    let pos = (x.eta[0].powi(2) + x.eta[1].powi(2) + (x.eta[2] - 10.0).powi(2)).sqrt();
    assert!(pos < 0.01, "{pos} m off after 60 s: {:?}", x.eta);
    assert!(x.eta[5].abs() < 1e-3, "yaw {}", x.eta[5]);
    assert!(at_limit > 100, "the box never bound ({at_limit})");
    let (plans, unconverged) = law.plan_counts();
    assert_eq!(plans, 1200, "a plan every 0.05 s");
    assert_eq!(unconverged, 0);
}

#[test]
fn lanes_give_the_single_laws_bits() {
    let plant = Airship::paper();
    let law = MpcParams {
        horizon: 8,
        ..MpcParams::example()
    }
    .build(plant)
    .unwrap();
    fly_lanes_against_single_laws(&plant, law, 60, |_, _, _| {});
}

#[test]
fn reset_replays_the_same_bits() {
    let plant = Airship::paper();
    let mut law = MpcParams::example().build(plant).unwrap();
    let x = State {
        eta: [1.0, 2.0, 9.0, 0.0, 0.0, 0.1],
        nu: [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    };
    let kin = Kinematics::new(&x.eta).unwrap();
    let run = |law: &mut Mpc| {
        (0..10)
            .map(|k| law.control(k as f64 * 0.05, &x, &kin, &hover()).u)
            .collect::<Vec<_>>()
    };
    let first = run(&mut law);
    law.reset();
    assert_eq!(first, run(&mut law));
}

#[test]
fn bad_parameters_are_refused_by_name() {
    let ok = MpcParams::example();
    let cases: Vec<(MpcParams, &str)> = vec![
        (MpcParams { horizon: 0, ..ok }, "horizon"),
        (MpcParams { horizon: 81, ..ok }, "horizon"),
        (MpcParams { step_s: 0.0, ..ok }, "step_s"),
        (
            MpcParams {
                step_s: f64::NAN,
                ..ok
            },
            "step_s",
        ),
        (
            MpcParams {
                q_eta: [1.0, f64::NAN, 1.0, 1.0, 1.0, 1.0],
                ..ok
            },
            "q_eta[1]",
        ),
        (
            MpcParams {
                q_velocity: [1.0, 1.0, 1.0, 1.0, 1.0, -1.0],
                ..ok
            },
            "q_velocity[5]",
        ),
        (
            MpcParams {
                r_wrench: [0.0, 1.0, 1.0, 1.0, 1.0, 1.0],
                ..ok
            },
            "r_wrench[0]",
        ),
        (
            MpcParams {
                r_wrench: [1.0, 1.0, 1.0, f64::INFINITY, 1.0, 1.0],
                ..ok
            },
            "r_wrench[3]",
        ),
        (
            MpcParams {
                terminal: f64::NAN,
                ..ok
            },
            "terminal",
        ),
        (
            MpcParams {
                terminal: -1.0,
                ..ok
            },
            "terminal",
        ),
    ];
    for (p, name) in cases {
        match p.build(Airship::paper()) {
            Err(ControlError::InvalidParam { field, .. }) => assert_eq!(field, name, "{p:?}"),
            other => panic!("{name}: {other:?}"),
        }
    }
    // A horizon that fits six channels may not fit sixteen.
    let map = [[1.0; MAX_INPUTS]; 6];
    let sixteen = InputLimits::channels(&map, &[0.0; 16], &[1.0; 16]).unwrap();
    assert!(matches!(
        MpcParams { horizon: 40, ..ok }.build_limited(Airship::paper(), &sixteen),
        Err(ControlError::InvalidParam {
            field: "horizon",
            ..
        })
    ));
    assert!(InputLimits::channels(&map, &[1.0], &[0.0]).is_err());
    assert!(InputLimits::channels(&map, &[f64::NAN], &[0.0]).is_err());
    assert!(ron::from_str::<MpcParams>("(horizon: 20, step_s: 0.05, q_eta: (1.0,1.0,1.0,1.0,1.0,1.0), q_velocity: (1.0,1.0,1.0,1.0,1.0,1.0), r_wrench: (1.0,1.0,1.0,1.0,1.0,1.0), horizn: 3)").is_err());
    assert!(ron::from_str::<MpcParams>("(horizon: -1, step_s: 0.05, q_eta: (1.0,1.0,1.0,1.0,1.0,1.0), q_velocity: (1.0,1.0,1.0,1.0,1.0,1.0), r_wrench: (1.0,1.0,1.0,1.0,1.0,1.0))").is_err());
    let parsed: MpcParams = ron::from_str("(horizon: 20, step_s: 0.05, q_eta: (1.0,1.0,1.0,1.0,1.0,1.0), q_velocity: (1.0,1.0,1.0,1.0,1.0,1.0), r_wrench: (1.0,1.0,1.0,1.0,1.0,1.0))").unwrap();
    assert_eq!(parsed.terminal, 10.0);
    // Tunable by name, as a tuning sets it.
    let mut config = controllers::ControllerConfig::Mpc(ok);
    assert!(config.set_gain("q_eta_att", 500.0));
    assert!(config.set_gain("terminal", 3.0));
    assert!(!config.set_gain("k1_pos", 1.0));
    assert_eq!(config.gain("q_eta_att"), Some(500.0));
    match config {
        controllers::ControllerConfig::Mpc(p) => {
            assert_eq!(p.q_eta, [100.0, 100.0, 100.0, 500.0, 500.0, 500.0]);
            assert_eq!(p.terminal, 3.0);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(config.horizon_s(), Some(1.0));
}

/// `scenarios/realistic.ron`'s airship (Table 1 with the Cloudship's drag)
/// in its wrench box, from its start 70 m away and 13 m/s faster than its
/// reference. At that speed the Munk moment (236 N·m) is beyond the yaw
/// limit (100 N·m), so no plan holds the heading at first. Linearised on
/// its own prediction the law brakes, yaws 2.4 rad at worst and is on the
/// path by 30 s (to 1 mm); linearised along the reference it misses most of
/// the Munk moment, spins the hull more than a turn and is 36 m off.
#[test]
fn linearised_on_its_prediction_it_is_on_the_path_the_reference_spins() {
    let params: airship_model::AirshipParams = ron::from_str(
        "(m_kg: 9.5, m_u_kg: 1.2, m_v_kg: 7.5, m_w_kg: 7.5,
          i_x_kg_m2: 2.2, i_y_kg_m2: 19.0, i_z_kg_m2: 19.2,
          i_p_kg_m2: 0.0, i_q_kg_m2: 9.1, i_r_kg_m2: 9.1,
          x_c_m: 0.0, y_c_m: 0.0, z_c_m: -0.05, buoyancy_ratio: 1.0,
          damping: (linear: (0.0, 7.4, 7.4, 3.0, 17.5, 17.5),
                    quadratic: (0.2144, 0.357, 0.357, 0.0, 0.0, 0.0)))",
    )
    .unwrap();
    let plant = Airship::new(params).unwrap();
    let max: Vec6 = [50.0, 50.0, 50.0, 20.0, 20.0, 100.0];
    let limits = wrench_box(&max);
    // The paper's reference (tests/main.rs), as realistic.ron flies it.
    let reference = crate::paper_reference;
    let fly = |linearise| {
        let p = MpcParams {
            linearise,
            ..MpcParams::example()
        };
        let mut law = p.build_limited(plant, &limits).unwrap();
        let mut x = State {
            eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
            nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
        };
        let (h, mut worst_yaw, mut e) = (0.01, 0.0f64, 0.0);
        for k in 0..3000 {
            let t = k as f64 * h;
            let kin = Kinematics::new(&x.eta).unwrap();
            let r = reference(t);
            let tau = kin.tau_from_u(&law.control(t, &x, &kin, &r).u);
            for a in 0..6 {
                assert!(
                    tau[a].abs() <= max[a] * (1.0 + 1e-9),
                    "{linearise:?}, {t} s: {tau:?}"
                );
            }
            x = step(&plant, &x, &tau, &[0.0; 6], h);
            worst_yaw = worst_yaw.max((x.eta[5] - 0.02).abs());
            let r = reference(t + h);
            e = (0..3)
                .map(|i| (x.eta[i] - r.eta_d[i]).powi(2))
                .sum::<f64>()
                .sqrt();
        }
        (worst_yaw, e)
    };
    let (yaw_p, e_p) = fly(controllers::Linearise::Prediction);
    let (yaw_r, e_r) = fly(controllers::Linearise::Reference);
    assert!(e_p < 0.01, "prediction: {e_p} m off at 30 s");
    assert!(
        yaw_p < std::f64::consts::PI,
        "prediction: yaw {yaw_p} rad off"
    );
    assert!(e_r > 10.0, "reference: {e_r} m off at 30 s");
    assert!(
        yaw_r > std::f64::consts::TAU,
        "reference: yaw {yaw_r} rad off"
    );
}

/// A plan on non-finite data is no panic: its wrench is non-finite, which
/// the runner reports as the run's divergence, at its time.
#[test]
fn a_plan_on_non_finite_data_gives_a_non_finite_wrench() {
    let mut law = MpcParams::example().build(Airship::paper()).unwrap();
    let x = State {
        eta: [0.0, f64::NAN, 10.0, 0.0, 0.0, 0.0],
        nu: [0.0; 6],
    };
    let kin = Kinematics::evaluate(&x.eta);
    let out = law.control(0.0, &x, &kin, &hover());
    assert!(out.u.iter().any(|v| !v.is_finite()), "{:?}", out.u);
    assert!(!law.last_report().converged);
    // The next plan starts afresh rather than from the non-finite one.
    let x = State {
        eta: [0.0, 0.0, 10.0, 0.0, 0.0, 0.0],
        nu: [0.0; 6],
    };
    let kin = Kinematics::new(&x.eta).unwrap();
    let out = law.control(0.05, &x, &kin, &hover());
    assert!(out.u.iter().all(|v| v.is_finite()), "{:?}", out.u);
}
