//! Identification: the smoother against SciPy's coefficients, logs
//! simulated from a known airship with the sensors crate's noise
//! identified back within their intervals (coverage over seeds), an
//! unexcited parameter reported undetermined, the output error's
//! independence of the thread count, and the parameter names refused.

use airship_model::{Airship, AirshipParams, State, Vec6};
use identification::equation_error::{self, EquationErrorConfig, Rows};
use identification::estimate::Z95;
use identification::fit_params::resolve;
use identification::output_error::{Flight, Optimiser, OutputErrorConfig, Problem, minimise};
use identification::smoother::SavitzkyGolay;
use identification::{FlightLog, IdentifyConfig, IdentifyError, Inputs, identify};
use proptest::prelude::*;

mod common;
use common::{multisine_log, paper, specs, truth};
use sensors::{Channel3, NoisySensors};
use sim_runner::Scenario;

/// The smoother's weights on evenly spaced rows are SciPy's
/// `savgol_coeffs(7, 2)` and `savgol_coeffs(7, 2, deriv=1)`.
#[test]
fn savitzky_golay_matches_scipy_coefficients() {
    let sg = SavitzkyGolay {
        half_window: 3,
        order: 2,
    };
    let t: Vec<f64> = (0..7).map(|k| k as f64).collect();
    let smooth = [-2.0, 3.0, 6.0, 7.0, 6.0, 3.0, -2.0].map(|w| w / 21.0);
    let slope = [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0].map(|w| w / 28.0);
    for j in 0..7 {
        let y: Vec<[f64; 1]> = (0..7).map(|k| [if k == j { 1.0 } else { 0.0 }]).collect();
        let (v, d) = sg.smooth(&t, &y);
        assert!(
            (v[3][0] - smooth[j]).abs() < 1e-14,
            "row {j}: {} vs {}",
            v[3][0],
            smooth[j]
        );
        assert!(
            (d[3][0] - slope[j]).abs() < 1e-14,
            "row {j}: {} vs {}",
            d[3][0],
            slope[j]
        );
    }
}

proptest! {
    /// A polynomial of the filter's degree is reproduced exactly, value and
    /// slope, on uneven times and at the segment's ends.
    #[test]
    fn savitzky_golay_is_exact_on_its_polynomials(
        c in prop::array::uniform4(-2.0f64..2.0),
        steps in prop::collection::vec(0.01f64..0.05, 12..40),
        order in 1usize..=3,
    ) {
        let sg = SavitzkyGolay { half_window: 4, order };
        let mut t = vec![0.0];
        for s in &steps { t.push(t.last().unwrap() + s); }
        let f = |x: f64| (0..=order).map(|d| c[d] * x.powi(d as i32)).sum::<f64>();
        let df = |x: f64| (1..=order).map(|d| d as f64 * c[d] * x.powi(d as i32 - 1)).sum::<f64>();
        let y: Vec<[f64; 1]> = t.iter().map(|&x| [f(x)]).collect();
        let (v, d) = sg.smooth(&t, &y);
        for (k, &x) in t.iter().enumerate() {
            prop_assert!((v[k][0] - f(x)).abs() < 1e-8, "value at {k}");
            prop_assert!((d[k][0] - df(x)).abs() < 1e-6, "slope at {k}: {} vs {}", d[k][0], df(x));
        }
    }
}

/// A 30 s log of `airship` under a multisine wrench on every axis whose
/// gains are `gain` (zero leaves an axis unexcited), at 50 Hz, measured by
/// the sensors crate's noise (seed `seed`).
fn simulated_log(airship: &Airship, gain: Vec6, seed: u64) -> FlightLog {
    let dt = 0.02;
    let n = 1500;
    let sensors = NoisySensors {
        rate_hz: 1.0 / dt,
        position_m: Channel3 {
            noise: [0.002; 3],
            ..Channel3::default()
        },
        attitude_rad: Channel3 {
            noise: [0.001; 3],
            ..Channel3::default()
        },
        velocity_m_s: Channel3 {
            noise: [0.0005; 3],
            ..Channel3::default()
        },
        rate_rad_s: Channel3 {
            noise: [0.00025; 3],
            ..Channel3::default()
        },
        seed,
        ..NoisySensors::default()
    }
    .build(dt)
    .expect("valid sensors");
    let mut sensing = sensors.start();
    let freq = [0.055, 0.085, 0.115, 0.145, 0.185, 0.215];
    // A smooth wrench, applied continuously and logged at each row (as a
    // logged thrust is the thrust at that instant).
    let tau = |t: f64| -> Vec6 {
        std::array::from_fn(|i| {
            gain[i]
                * ((std::f64::consts::TAU * freq[i] * t).sin()
                    + 0.5 * (std::f64::consts::TAU * 1.7 * freq[i] * t + i as f64).sin())
        })
    };
    let mut x = State {
        eta: [0.0, 0.0, -20.0, 0.0, 0.0, 0.0],
        nu: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    };
    let (mut times, mut eta, mut nu, mut inputs) = (vec![], vec![], vec![], vec![]);
    for k in 0..n {
        sensing.measure(&x);
        let seen = sensing.seen();
        times.push(k as f64 * dt);
        eta.push(seen.eta);
        nu.push(seen.nu);
        inputs.push(tau(k as f64 * dt));
        // RK4 at 1/20 of the log's step, the wrench at each substep's
        // middle (second order in the substep, as the wrench is smooth).
        for j in 0..20 {
            let t = (k as f64 + (j as f64 + 0.5) / 20.0) * dt;
            x = closed_loop::rk4_step(airship, &x, &tau(t), dt / 20.0)
                .expect("stays in the envelope");
        }
    }
    FlightLog::from_columns(
        format!("synthetic-{seed}.csv").as_ref(),
        times,
        eta,
        Some(nu),
        Inputs::Wrench(inputs),
    )
    .expect("a valid log")
}

const FITTED: [&str; 12] = [
    "m_u_kg",
    "m_v_kg",
    "m_w_kg",
    "i_x_kg_m2",
    "i_y_kg_m2",
    "i_z_kg_m2",
    "damping.linear[0]",
    "damping.linear[1]",
    "damping.linear[2]",
    "damping.linear[3]",
    "damping.linear[4]",
    "damping.linear[5]",
];

/// Over many seeds, every determinable parameter falls inside its 95 %
/// interval about 95 % of the time, and the intervals are narrow enough to
/// mean something. The fit starts from a base 20 % off the truth. (With
/// four times the velocity noise and twice the rate noise the
/// differentiated velocities bias the added masses by two standard
/// deviations: errors in the regressors, which is why the output error
/// follows.)
#[test]
fn equation_error_intervals_cover_the_truth() {
    let truth = truth();
    let airship = Airship::new(truth).unwrap();
    let mut base = truth;
    base.m_u_kg *= 1.2;
    base.m_v_kg *= 0.8;
    base.m_w_kg *= 1.2;
    base.i_x_kg_m2 *= 0.8;
    base.i_y_kg_m2 *= 1.2;
    base.i_z_kg_m2 *= 0.8;
    base.damping.linear = base.damping.linear.map(|d| d * 1.2);
    let fit = resolve(&specs(&FITTED), &base).unwrap();
    let cfg = EquationErrorConfig::default();
    let gain = [20.0, 20.0, 20.0, 6.0, 30.0, 30.0];
    let seeds = 40;
    let (mut inside, mut total) = (0usize, 0usize);
    let mut rel_half_widths = Vec::new();
    for seed in 0..seeds {
        let log = simulated_log(&airship, gain, 1000 + seed);
        let Inputs::Wrench(tau) = &log.inputs else {
            unreachable!()
        };
        let rows = Rows::new(&[(&log, tau.as_slice(), &Vec::new())], &cfg);
        let r = equation_error::fit(&base, &fit, &rows, &cfg);
        assert!(
            r.undetermined.is_empty(),
            "seed {seed}: {:?}",
            r.undetermined
        );
        for (i, f) in fit.iter().enumerate() {
            let t = f.get(&truth);
            let half = Z95 * r.spread.std[i];
            total += 1;
            if (r.values[i] - t).abs() <= half {
                inside += 1;
            }
            rel_half_widths.push(half / t.abs());
        }
    }
    let coverage = inside as f64 / total as f64;
    rel_half_widths.sort_by(f64::total_cmp);
    let median = rel_half_widths[rel_half_widths.len() / 2];
    eprintln!("coverage {coverage:.3} of {total}, median relative half-width {median:.5}");
    assert!(
        (0.88..=0.995).contains(&coverage),
        "coverage {coverage:.3} of {total} (median relative half-width {median:.4})"
    );
    assert!(
        median < 0.001,
        "the intervals say little: median relative half-width {median}"
    );
}

/// An axis the logs never excite leaves its inertia undetermined: reported
/// so by the whole identification, and kept at its base value rather than
/// guessed. (The equation error alone would pin it near zero with a
/// confident interval: its regressor is the differentiated noise of a rate
/// that never moved, an error in the variables; the replays see that the
/// inertia changes nothing.)
#[test]
fn an_unexcited_parameter_is_undetermined_not_guessed() {
    let truth = truth();
    let airship = Airship::new(truth).unwrap();
    // Surge only: no sway, no moment, so no rotation (not even Munk's).
    let log = simulated_log(&airship, [20.0, 0.0, 0.0, 0.0, 0.0, 0.0], 7);
    let mut scenario = Scenario::load(&paper()).unwrap();
    scenario.airship = truth;
    scenario.airship.m_u_kg *= 1.2;
    scenario.airship.i_z_kg_m2 = 25.0;
    let mut cfg = IdentifyConfig::new(specs(&["m_u_kg", "i_z_kg_m2"]));
    cfg.output_error = Some(OutputErrorConfig {
        stages_s: vec![3.0],
        stride: 5,
        max_iterations: 6,
        ..OutputErrorConfig::default()
    });
    let id = identify(&scenario, &paper(), &[log], &[], &cfg).unwrap();
    let iz = &id.parameters[1];
    assert!(iz.undetermined.is_some(), "{iz:?}");
    assert_eq!(iz.value, 25.0, "kept at its base value");
    assert!(iz.std.is_none() && iz.ci95.is_none(), "{iz:?}");
    let mu = &id.parameters[0];
    assert!(mu.undetermined.is_none(), "{mu:?}");
    // The replays hold each logged wrench over its row (as a log of
    // thrusts does) and this log's wrench is smooth: near the truth, not
    // within the output error's interval.
    assert!(
        (mu.value - truth.m_u_kg).abs() < 0.1 * truth.m_u_kg,
        "{mu:?}"
    );
    assert_eq!(id.correlations.names, ["m_u_kg"]);
    // Asked for alone, it is still set aside: nothing is fitted, the
    // base comes back, and no dispersion is made up.
    let mut alone = cfg.clone();
    alone.fit = specs(&["i_z_kg_m2"]);
    let log = simulated_log(&airship, [20.0, 0.0, 0.0, 0.0, 0.0, 0.0], 7);
    let id = identify(&scenario, &paper(), &[log], &[], &alone).unwrap();
    assert!(
        id.parameters[0].undetermined.is_some(),
        "{:?}",
        id.parameters
    );
    assert_eq!(id.scenario.airship, scenario.airship);
    assert!(id.dispersion.is_none() && id.correlations.names.is_empty());
}

/// The output error's normal equations, and a few steps of either
/// optimiser from a wrong start, are bit-identical on one thread and on
/// four, and bring the parameters back toward the truth.
#[test]
fn output_error_is_deterministic_and_converges() {
    for optimiser in [Optimiser::LevenbergMarquardt, Optimiser::TrustRegion] {
        deterministic_and_converges(optimiser);
    }
}

fn deterministic_and_converges(optimiser: Optimiser) {
    let truth = truth();
    let airship = Airship::new(truth).unwrap();
    let log = simulated_log(&airship, [20.0, 20.0, 20.0, 6.0, 30.0, 30.0], 3);
    let Inputs::Wrench(tau) = &log.inputs else {
        unreachable!()
    };
    let flights = [Flight::new(&log, tau)];
    let mut base = truth;
    base.m_u_kg *= 1.3;
    base.i_z_kg_m2 *= 0.7;
    let fit = resolve(&specs(&["m_u_kg", "i_z_kg_m2"]), &base).unwrap();
    let cfg = OutputErrorConfig {
        stride: 2,
        ..OutputErrorConfig::default()
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let problem = Problem::new(base, &fit, &flights, 3.0, &cfg);
                let p0 = [base.m_u_kg, base.i_z_kg_m2];
                let nrm = problem.evaluate(&p0, true).unwrap();
                let (p, stage) = minimise(&problem, &p0, optimiser, 8, 3.0);
                (nrm, p, stage)
            })
    };
    let (a, b) = (run(1), run(4));
    assert_eq!(a.0, b.0);
    assert_eq!(
        a.1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        b.1.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    let (p, stage) = (a.1, a.2);
    assert!(
        stage.rms_end_m < 0.5 * stage.rms_start_m,
        "{optimiser:?}: {stage:?}"
    );
    assert!(
        (p[0] - truth.m_u_kg).abs() < 0.25 * (base.m_u_kg - truth.m_u_kg).abs(),
        "{p:?}"
    );
    assert!(
        (p[1] - truth.i_z_kg_m2).abs() < 0.1 * (base.i_z_kg_m2 - truth.i_z_kg_m2).abs(),
        "{p:?}"
    );
}

/// Levenberg-Marquardt, hand-written on clarabel's bounded steps, is
/// tested against argmin's trust region: on a noise-free log both end at
/// the truth. A bound below the truth holds it at that bound exactly, and
/// a parameter started at its lower bound with the truth above leaves it.
#[test]
fn levenberg_marquardt_agrees_with_argmin_and_keeps_its_bounds() {
    let truth = truth();
    let airship = Airship::new(truth).unwrap();
    let log = multisine_log(
        &airship,
        "synthetic-clean",
        [8.0, 15.0, 4.0, 1.0, 2.0, 15.0],
        0.0,
    );
    let Inputs::Wrench(tau) = &log.inputs else {
        unreachable!()
    };
    let flights = [Flight::new(&log, tau)];
    let mut base = truth;
    base.m_u_kg *= 1.3;
    base.i_z_kg_m2 *= 0.7;
    let cfg = OutputErrorConfig {
        stride: 2,
        ..OutputErrorConfig::default()
    };
    let fit = resolve(&specs(&["m_u_kg", "i_z_kg_m2"]), &base).unwrap();
    let problem = Problem::new(base, &fit, &flights, 3.0, &cfg);
    let p0 = [base.m_u_kg, base.i_z_kg_m2];
    let (lm, lm_stage) = minimise(&problem, &p0, Optimiser::LevenbergMarquardt, 40, 3.0);
    let (tr, tr_stage) = minimise(&problem, &p0, Optimiser::TrustRegion, 40, 3.0);
    let want = [truth.m_u_kg, truth.i_z_kg_m2];
    for (p, stage) in [(&lm, &lm_stage), (&tr, &tr_stage)] {
        for (got, want) in p.iter().zip(want) {
            assert!(
                (got - want).abs() < 1e-4 * want,
                "{p:?} vs truth: {stage:?}"
            );
        }
    }
    // The mass held below the truth by its bound: it ends on the bound,
    // and the inertia still at the truth's neighbourhood.
    let cap = 0.9 * truth.m_u_kg;
    let fit = resolve(
        &specs(&[&format!("m_u_kg=0..{cap}"), "i_z_kg_m2"]),
        &AirshipParams {
            m_u_kg: 0.8 * truth.m_u_kg,
            ..base
        },
    )
    .unwrap();
    let problem = Problem::new(base, &fit, &flights, 3.0, &cfg);
    let (p, _) = minimise(
        &problem,
        &[0.8 * truth.m_u_kg, base.i_z_kg_m2],
        Optimiser::LevenbergMarquardt,
        40,
        3.0,
    );
    assert_eq!(p[0], cap, "{p:?}");
    assert!(
        (p[1] - truth.i_z_kg_m2).abs() < 0.1 * truth.i_z_kg_m2,
        "{p:?}"
    );
    // Started on its lower bound, with the truth above: it moves in.
    let lo = 0.8 * truth.m_u_kg;
    let fit = resolve(
        &specs(&[&format!("m_u_kg={lo}..1e6"), "i_z_kg_m2"]),
        &AirshipParams { m_u_kg: lo, ..base },
    )
    .unwrap();
    let problem = Problem::new(base, &fit, &flights, 3.0, &cfg);
    let (p, _) = minimise(
        &problem,
        &[lo, base.i_z_kg_m2],
        Optimiser::LevenbergMarquardt,
        40,
        3.0,
    );
    assert!((p[0] - truth.m_u_kg).abs() < 1e-4 * truth.m_u_kg, "{p:?}");
}

/// Names, groups and bounds: the unknown, the doubled, the malformed and
/// the impossible are refused with the argument and what is wrong.
#[test]
fn fit_names_are_checked() {
    let base = truth();
    let err = |s: &str| match resolve(&[s.to_string()], &base) {
        Err(IdentifyError::InvalidArgument { arg, reason, .. }) => {
            assert_eq!(arg, "--fit");
            reason
        }
        other => panic!("{s}: {other:?}"),
    };
    assert!(err("m_kgg").contains("`m_kgg` is not a parameter"));
    assert!(err("m_kg,masses").contains("named twice"));
    assert!(err("m_kg=1").contains("lo..hi"));
    assert!(err("m_kg=a..2").contains("not a number"));
    assert!(err("m_kg=20..30").contains("outside its bounds"));
    assert!(err("aero").contains("no aerodynamic loads"));
    assert!(err("aero.drag[0]").contains("no aerodynamic loads"));
    assert!(err("m_u_kg=..-1").contains("physically"));
    let ok = resolve(&["added_masses,i_z_kg_m2=10..30".to_string()], &base).unwrap();
    assert_eq!(ok.len(), 7);
    assert_eq!((ok[6].lo, ok[6].hi), (10.0, 30.0));
    assert_eq!(ok[0].lo, 0.0, "an added mass is >= 0");
    // Magnitudes (set aside when their interval reaches zero) against
    // signed quantities (kept, poorly determined).
    let kinds = resolve(
        &["m_kg,m_u_kg,i_x_kg_m2,i_xy_kg_m2,x_g_m,z_c_m,damping.linear[0],buoyancy_ratio".into()],
        &base,
    )
    .unwrap();
    assert_eq!(
        kinds.iter().map(|f| f.is_magnitude()).collect::<Vec<_>>(),
        [true, true, true, false, false, false, true, true]
    );
    let damping = resolve(&["damping".to_string()], &base).unwrap();
    assert_eq!(damping.len(), 12);
    assert_eq!(damping[0].name, "damping.linear[0]");
    assert_eq!(damping[11].name, "damping.quadratic[5]");
}
