//! The allocation against a reference solver, the configurations' checks,
//! and the channels' dynamics.

use actuators::{Actuator, ActuatorConfig, ActuatorError, BoxLsq, MAX_CHANNELS, ThrusterConfig};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use proptest::prelude::*;

/// The dense `H` and `g` of a layout's QP, rebuilt from its definition
/// (`H = B^T W^2 B + mu I`, `g = B^T W^2 tau`), independent of `BoxLsq`.
fn qp(
    b: &[[f64; MAX_CHANNELS]; 6],
    n: usize,
    w: &[f64; 6],
    mu: f64,
    tau: &[f64; 6],
) -> (Vec<Vec<f64>>, Vec<f64>) {
    let h = (0..n)
        .map(|j| {
            (0..n)
                .map(|k| {
                    (0..6).map(|a| b[a][j] * w[a] * w[a] * b[a][k]).sum::<f64>()
                        + if j == k { mu } else { 0.0 }
                })
                .collect()
        })
        .collect();
    let g = (0..n)
        .map(|j| (0..6).map(|a| b[a][j] * w[a] * w[a] * tau[a]).sum())
        .collect();
    (h, g)
}

fn objective(h: &[Vec<f64>], g: &[f64], f: &[f64]) -> f64 {
    let n = g.len();
    let mut v = 0.0;
    for j in 0..n {
        let hf: f64 = (0..n).map(|k| h[j][k] * f[k]).sum();
        v += 0.5 * f[j] * hf - g[j] * f[j];
    }
    v
}

/// The same QP solved by clarabel (an interior-point conic solver).
fn clarabel_solve(h: &[Vec<f64>], g: &[f64], lo: &[f64], hi: &[f64]) -> Vec<f64> {
    let n = g.len();
    // P: the upper triangle of H, by column.
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for k in 0..n {
        for (j, row) in h.iter().enumerate().take(k + 1) {
            rowval.push(j);
            nzval.push(row[k]);
        }
        colptr.push(rowval.len());
    }
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    let q: Vec<f64> = g.iter().map(|v| -v).collect();
    // A = [I; -I], b = [hi; -lo]: A f + s = b, s >= 0.
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for k in 0..n {
        rowval.extend([k, n + k]);
        nzval.extend([1.0, -1.0]);
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(2 * n, n, colptr, rowval, nzval);
    let b: Vec<f64> = hi.iter().copied().chain(lo.iter().map(|v| -v)).collect();
    let cones = [NonnegativeConeT(2 * n)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .max_iter(200)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    assert!(
        matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ),
        "clarabel: {:?}",
        solver.solution.status
    );
    solver.solution.x.clone()
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

/// A random layout: positions within 1.5 m, directions anywhere, ranges
/// one-sided or reversible.
fn layout() -> impl Strategy<Value = Vec<ThrusterConfig>> {
    prop::collection::vec(
        (
            prop::array::uniform3(-1.5f64..1.5),
            prop::array::uniform3(-1.0f64..1.0),
            -5.0f64..0.0,
            0.2f64..8.0,
            any::<bool>(),
        ),
        2..=10,
    )
    .prop_filter("directions away from zero", |v| {
        v.iter()
            .all(|(_, d, ..)| d.iter().map(|x| x * x).sum::<f64>() > 0.01)
    })
    .prop_map(|v| {
        v.into_iter()
            .map(|(r, d, lo, span, one_sided)| {
                let lo = if one_sided { 0.0 } else { lo };
                ThrusterConfig {
                    name: None,
                    position_m: r,
                    direction: unit(d),
                    min_n: lo,
                    max_n: lo + span,
                    lag_s: None,
                    slew_n_per_s: None,
                }
            })
            .collect()
    })
}

fn map_of(ts: &[ThrusterConfig]) -> [[f64; MAX_CHANNELS]; 6] {
    let mut b = [[0.0; MAX_CHANNELS]; 6];
    for (j, t) in ts.iter().enumerate() {
        let (r, d) = (t.position_m, t.direction);
        let m = [
            r[1] * d[2] - r[2] * d[1],
            r[2] * d[0] - r[0] * d[2],
            r[0] * d[1] - r[1] * d[0],
        ];
        for a in 0..3 {
            b[a][j] = d[a];
            b[3 + a][j] = m[a];
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// The active-set allocation is optimal: feasible, and its objective is
    /// never worse than the interior-point reference's (which stops at a
    /// tolerance, so ours may be slightly better), from a cold or a random
    /// warm start. Each case also asks for a wrench the thrusters give from
    /// inside their ranges (`B f0`), which the fast path answers.
    #[test]
    fn allocation_is_optimal_against_clarabel(
        ts in layout(),
        tau in prop::array::uniform6(-30.0f64..30.0),
        w in prop::array::uniform6(0.1f64..3.0),
        log_mu in -6.0f64..-1.0,
        warm in prop::collection::vec(-10.0f64..10.0, MAX_CHANNELS),
        frac in prop::collection::vec(0.3f64..0.7, MAX_CHANNELS),
    ) {
        let n = ts.len();
        let mu = 10f64.powf(log_mu);
        let b = map_of(&ts);
        let lo: Vec<f64> = ts.iter().map(|t| t.min_n).collect();
        let hi: Vec<f64> = ts.iter().map(|t| t.max_n).collect();
        let lsq = BoxLsq::new(&b, n, &w, mu, &lo, &hi);
        let f0: Vec<f64> = (0..n).map(|j| lo[j] + frac[j] * (hi[j] - lo[j])).collect();
        let tau_in: [f64; 6] = std::array::from_fn(|a| (0..n).map(|j| b[a][j] * f0[j]).sum());
        for tau in [tau, tau_in] {
            let (h, g) = qp(&b, n, &w, mu, &tau);
            let reference = clarabel_solve(&h, &g, &lo, &hi);
            let obj_ref = objective(&h, &g, &reference);
            for start in [vec![0.0; n], warm[..n].to_vec()] {
                let (f, iters) = lsq.solve(&tau, &start);
                prop_assert!(iters < 64, "no convergence in {iters} active-set changes");
                for j in 0..n {
                    prop_assert!(f[j] >= lo[j] && f[j] <= hi[j], "f[{j}] = {} outside [{}, {}]", f[j], lo[j], hi[j]);
                }
                let obj = objective(&h, &g, &f[..n]);
                let scale = 1.0 + obj_ref.abs();
                prop_assert!(obj <= obj_ref + 1e-7 * scale, "ours {obj} vs clarabel {obj_ref}");
                prop_assert!((lsq.objective(&f[..n], &tau) - obj).abs() <= 1e-9 * scale);
                // Strictly convex: with a regularisation not too small the
                // minimiser itself is well determined and both find it.
                if mu >= 1e-3 {
                    for j in 0..n {
                        prop_assert!((f[j] - reference[j]).abs() <= 1e-4 * (1.0 + hi[j] - lo[j]),
                            "f[{j}] = {} vs clarabel {}", f[j], reference[j]);
                    }
                }
            }
        }
    }

    /// A wrench box saturates each axis and nothing else; its outputs never
    /// leave the box, whatever the demand.
    #[test]
    fn wrench_box_saturates_per_axis(tau in prop::array::uniform6(-1e3f64..1e3)) {
        let cfg: ActuatorConfig = ron::from_str(
            "WrenchBox(max: (x_n: 5, y_n: 4, z_n: 3, roll_n_m: 1, pitch_n_m: 2, yaw_n_m: 6))",
        ).unwrap();
        let mut ch = cfg.build(1e-3).unwrap().unwrap();
        let cmd = Actuator::<f64>::command(&mut ch, &tau);
        let lag = Actuator::<f64>::settle(&ch, &cmd);
        let (tau_a, _) = Actuator::<f64>::respond(&ch, &cmd, &lag);
        let max = [5.0, 4.0, 3.0, 1.0, 2.0, 6.0];
        for a in 0..6 {
            prop_assert_eq!(tau_a[a], tau[a].clamp(-max[a], max[a]));
        }
    }
}

/// A layout that can produce the demand exactly allocates it (to the
/// regularisation), and `B f` is the achieved wrench.
#[test]
fn reachable_demand_is_met() {
    // Six reversible thrusters: a pair along each body axis, offset so
    // that each pair also makes a moment.
    let cfg: ActuatorConfig = ron::from_str(
        r#"Thrusters(thrusters: [
            (position_m: (0, 0.5, 0), direction: (1, 0, 0), min_n: -5, max_n: 5),
            (position_m: (0, -0.5, 0), direction: (1, 0, 0), min_n: -5, max_n: 5),
            (position_m: (0.5, 0, 0), direction: (0, 1, 0), min_n: -5, max_n: 5),
            (position_m: (-0.5, 0, 0), direction: (0, 1, 0), min_n: -5, max_n: 5),
            (position_m: (0, 0.5, 0), direction: (0, 0, 1), min_n: -5, max_n: 5),
            (position_m: (0, -0.5, 0), direction: (0, 0, 1), min_n: -5, max_n: 5),
        ], axis_weights: (x_n: 1, y_n: 1, z_n: 1, roll_n_m: 1, pitch_n_m: 0, yaw_n_m: 1))"#,
    )
    .unwrap();
    let mut ch = cfg.build(1e-3).unwrap().unwrap();
    assert_eq!(
        ch.unreachable_axes(),
        vec![4],
        "pitch: no thruster has an arm for it"
    );
    let tau = [2.0, -1.0, 3.0, 0.5, 0.0, -0.8];
    let f = ch.setpoints(&tau, 0);
    let tau_a = ch.wrench_of(&f[..6]);
    for a in 0..6 {
        assert!(
            (tau_a[a] - tau[a]).abs() < 1e-4,
            "axis {a}: {} vs {}",
            tau_a[a],
            tau[a]
        );
    }
}

/// Lag: the derivative points at the setpoint, is slew-limited, and an
/// integrated output is clamped to its range.
#[test]
fn lag_and_slew() {
    let cfg: ActuatorConfig = ron::from_str(
        "WrenchBox(max: (x_n: 5, y_n: 5, z_n: 5, roll_n_m: 1, pitch_n_m: 1, yaw_n_m: 1), \
         slew_per_s: Some((x_n: 10, y_n: 10, z_n: 10, roll_n_m: 1, pitch_n_m: 1, yaw_n_m: 1)), \
         lag_s: Some(0.5))",
    )
    .unwrap();
    let mut ch = cfg.build(1e-3).unwrap().unwrap();
    let cmd = Actuator::<f64>::command(&mut ch, &[4.0, -4.0, 100.0, 0.1, 0.0, 0.0]);
    let lag = actuators::Lags([0.0; MAX_CHANNELS]);
    let (tau_a, d) = Actuator::<f64>::respond(&ch, &cmd, &lag);
    assert_eq!(tau_a, [0.0; 6], "outputs start where the state is");
    // (4 - 0) / 0.5 = 8 N/s, under the 10 N/s slew; z: 5 / 0.5 = 10, at it.
    assert_eq!(&d.0[..6], &[8.0, -8.0, 10.0, 0.2, 0.0, 0.0]);
    let out_of_range = actuators::Lags([9.0; MAX_CHANNELS]);
    let (tau_a, _) = Actuator::<f64>::respond(&ch, &cmd, &out_of_range);
    assert_eq!(tau_a, [5.0, 5.0, 5.0, 1.0, 1.0, 1.0]);
}

fn err(ron_text: &str) -> String {
    let cfg: ActuatorConfig = ron::from_str(ron_text).unwrap();
    match cfg.build(1e-3) {
        Err(e @ ActuatorError::Invalid { .. }) => e.to_string(),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("accepted {ron_text}"),
    }
}

const T0: &str = "(position_m: (1, 0, 0), direction: (0, 1, 0), min_n: 0, max_n: 2)";

#[test]
fn bad_input_is_refused_with_its_field() {
    let box_ = |max: &str| format!("WrenchBox(max: ({max}))");
    let e = err(&box_(
        "x_n: 5, y_n: 0, z_n: 5, roll_n_m: 1, pitch_n_m: 1, yaw_n_m: 1",
    ));
    assert!(e.contains("WrenchBox.max.y_n") && e.contains("> 0"), "{e}");
    let e = err(&box_(
        "x_n: 5, y_n: 5, z_n: -5, roll_n_m: 1, pitch_n_m: 1, yaw_n_m: 1",
    ));
    assert!(e.contains("WrenchBox.max.z_n"), "{e}");
    let e = err(&box_(
        "x_n: 5, y_n: 5, z_n: 5, roll_n_m: NaN, pitch_n_m: 1, yaw_n_m: 1",
    ));
    assert!(e.contains("WrenchBox.max.roll_n_m"), "{e}");
    let e = err(
        "WrenchBox(max: (x_n: 5, y_n: 5, z_n: 5, roll_n_m: 1, pitch_n_m: 1, yaw_n_m: 1), lag_s: Some(0))",
    );
    assert!(e.contains("WrenchBox.lag_s"), "{e}");
    let e = err("Thrusters(thrusters: [])");
    assert!(
        e.contains("Thrusters.thrusters") && e.contains("at least one"),
        "{e}"
    );
    let w0 = "axis_weights: (x_n: 0, y_n: 1, z_n: 0, roll_n_m: 0, pitch_n_m: 0, yaw_n_m: 1)";
    let e = err(&format!(
        "Thrusters(thrusters: [{T0}, (position_m: (0, 0, 0), direction: (0, 0.9, 0), min_n: 0, max_n: 1)], {w0})"
    ));
    assert!(
        e.contains("thrusters[1].direction") && e.contains("unit"),
        "{e}"
    );
    let e = err(&format!(
        "Thrusters(thrusters: [(position_m: (0, 0, 0), direction: (0, 1, 0), min_n: 2, max_n: 2)], {w0})"
    ));
    assert!(e.contains("thrusters[0].max_n"), "{e}");
    let e = err(&format!(
        "Thrusters(thrusters: [(position_m: (NaN, 0, 0), direction: (0, 1, 0), min_n: 0, max_n: 2)], {w0})"
    ));
    assert!(e.contains("thrusters[0].position_m"), "{e}");
    let e = err(&format!(
        "Thrusters(thrusters: [{T0}], regularisation: 0, {w0})"
    ));
    assert!(e.contains("Thrusters.regularisation"), "{e}");
    // One thruster along y at x = 1 m: only sway and yaw are reachable;
    // the default weights demand every axis.
    let e = err(&format!("Thrusters(thrusters: [{T0}])"));
    assert!(
        e.contains("axis_weights.x_n") && e.contains("cannot produce"),
        "{e}"
    );
    let e = err(&format!(
        "Thrusters(thrusters: [(name: Some(\"a\"), {}), (name: Some(\"a\"), {})], {w0})",
        &T0[1..T0.len() - 1],
        &T0[1..T0.len() - 1]
    ));
    assert!(
        e.contains("thrusters[1].name") && e.contains("twice"),
        "{e}"
    );
    // And the same thruster with the unreachable axes let go is accepted.
    let cfg: ActuatorConfig =
        ron::from_str(&format!("Thrusters(thrusters: [{T0}], {w0})")).unwrap();
    let ch = cfg.build(1e-3).unwrap().unwrap();
    assert_eq!(ch.unreachable_axes(), vec![0, 2, 3, 4]);
}

/// Lanes: a group's command is each lane's own allocation.
#[test]
fn lanes_allocate_each_lane() {
    use airship_model::{F64x, Real};
    let cfg: ActuatorConfig = ron::from_str(&format!(
        "Thrusters(thrusters: [{T0}, (position_m: (-1, 0, 0), direction: (0, 1, 0), min_n: -1, max_n: 2)], \
         axis_weights: (x_n: 0, y_n: 1, z_n: 0, roll_n_m: 0, pitch_n_m: 0, yaw_n_m: 1))"
    ))
    .unwrap();
    let ch = cfg.build(1e-3).unwrap().unwrap();
    let taus = [
        [0.0, 3.0, 0.0, 0.0, 0.0, 1.0],
        [0.0, -2.0, 0.0, 0.0, 0.0, 5.0],
    ];
    let mut group = ch.clone();
    let tau4: [F64x<2>; 6] = std::array::from_fn(|a| F64x::from_fn(|l| taus[l][a]));
    let cmd = Actuator::<F64x<2>>::command(&mut group, &tau4);
    for (l, tau) in taus.iter().enumerate() {
        let mut single = ch.clone();
        let c = Actuator::<f64>::command(&mut single, tau);
        for j in 0..2 {
            assert_eq!(cmd.0[j].lane(l).to_bits(), c.0[j].to_bits());
        }
    }
}

/// The weighted residual the allocation leaves for `tau`.
fn residual(ch: &mut actuators::Channels, tau: &[f64; 6]) -> f64 {
    let f = ch.setpoints(tau, 0);
    let got = ch.wrench_of(&f[..ch.len()]);
    let w = ch.weights();
    (0..6)
        .map(|a| (w[a] * (got[a] - tau[a])).powi(2))
        .sum::<f64>()
        .sqrt()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    // SPEC 9.2: the zonotope check agrees with allocating every corner of
    // the box: well inside (utilisation < 1) every corner is met exactly,
    // well outside (> 1) some corner is not.
    #[test]
    fn reach_agrees_with_allocating_the_corners(
        ts in layout(),
        mid in prop::array::uniform6(-3.0f64..3.0),
        half in prop::array::uniform6(0.0f64..1.5),
    ) {
        let cfg = ActuatorConfig::Thrusters {
            thrusters: ts,
            axis_weights: actuators::Wrench::from_array([1.0; 6]),
            regularisation: 1e-12,
        };
        let Ok(Some(mut ch)) = cfg.build(0.001) else {
            // A layout with an unreachable axis needs that axis weighted 0.
            return Ok(());
        };
        let need = ch.reach().need(&mid, &half);
        let worst = (0..64u32)
            .map(|c| {
                let tau: [f64; 6] = std::array::from_fn(|a| {
                    if c >> a & 1 == 1 { mid[a] + half[a] } else { mid[a] - half[a] }
                });
                residual(&mut ch, &tau)
            })
            .fold(0.0, f64::max);
        if need.utilisation < 0.999 {
            prop_assert!(worst < 1e-6, "utilisation {} but a corner misses by {worst}", need.utilisation);
        }
        if need.utilisation > 1.01 {
            prop_assert!(worst > 1e-9, "utilisation {} but every corner is met ({worst})", need.utilisation);
        }
    }
}

#[test]
fn reach_of_a_wrench_box_is_the_ratio_to_its_limits() {
    let cfg: ActuatorConfig = ron::from_str(
        "WrenchBox(max: (x_n: 2.0, y_n: 1.0, z_n: 1.0, roll_n_m: 0.5, pitch_n_m: 0.5, yaw_n_m: 4.0))",
    )
    .unwrap();
    let ch = cfg.build(0.001).unwrap().unwrap();
    let need = ch.reach().need(
        &[1.0, 0.2, 0.0, 0.0, 0.1, -2.5],
        &[0.0, 0.0, 0.0, 0.0, 0.0, 0.5],
    );
    // yaw: (2.5 + 0.5) / 4 = 0.75 beats x: 1 / 2.
    assert!((need.utilisation - 0.75).abs() < 1e-12, "{need:?}");
    assert_eq!(need.axis, 5);
}
