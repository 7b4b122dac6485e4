//! Criterion benches of one MPC plan on the paper's airship 70 m from its
//! reference in `scenarios/realistic.ron`'s wrench box (20 steps of
//! 0.05 s): the linearisation, the condensing, and the QP by projected
//! Newton (cold, and warm from the previous plan) against clarabel.

use std::hint::black_box;

use airship_model::{Airship, Kinematics, State};
use controllers::box_qp::solve_box_qp;
use controllers::{Controller, InputLimits, LawParams, MAX_INPUTS, MpcParams, RefSample, condense};
use criterion::{Criterion, criterion_group, criterion_main};

#[path = "../tests/mpc/clarabel_qp.rs"]
mod clarabel_qp;

fn bench_mpc(c: &mut Criterion) {
    let nominal = Airship::paper();
    let max = [50.0, 50.0, 50.0, 20.0, 20.0, 100.0];
    let lo: Vec<f64> = max.iter().map(|m| -m).collect();
    let mut map = [[0.0; MAX_INPUTS]; 6];
    for a in 0..6 {
        map[a][a] = 1.0;
    }
    let limits = InputLimits::channels(&map, &lo, &max).unwrap();
    let mut law = MpcParams::example()
        .build_limited(nominal, &limits)
        .unwrap();
    let state = State {
        eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
        nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
    };
    let kin = Kinematics::new(&state.eta).unwrap();
    let r = RefSample {
        eta_d: [1.8, 2.4, 10.0, 0.0, 0.0, 0.02],
        eta_d_dot: [1.8, 2.4, 0.0, 0.0, 0.0, 0.0],
        eta_d_ddot: [-0.0018, -0.0096, 0.0, 0.0, 0.0, 0.0],
    };
    let pb = law.problem(&state, &r);
    let (h, q) = condense(&pb);
    let n = q.len();
    let (lo_v, hi_v): (Vec<f64>, Vec<f64>) = (0..n).map(|i| (lo[i % 6], max[i % 6])).unzip();
    let mut g = c.benchmark_group("mpc_plan");
    g.bench_function("linearise", |b| {
        b.iter(|| law.problem(black_box(&state), black_box(&r)))
    });
    g.bench_function("condense", |b| b.iter(|| condense(black_box(&pb))));
    let mut work = Vec::new();
    g.bench_function("qp_projected_newton_cold", |b| {
        b.iter(|| {
            let mut x = vec![0.0; n];
            solve_box_qp(&h, &q, &lo_v, &hi_v, &mut x, &mut work);
            x
        })
    });
    // Warm: the plan of a state 1 cm and 1 mm/s away.
    let mut warm = vec![0.0; n];
    solve_box_qp(&h, &q, &lo_v, &hi_v, &mut warm, &mut work);
    let mut near = state;
    near.eta[0] += 0.01;
    near.nu[0] += 0.001;
    let (h2, q2) = condense(&law.problem(&near, &r));
    g.bench_function("qp_projected_newton_warm", |b| {
        b.iter(|| {
            let mut x = warm.clone();
            solve_box_qp(&h2, &q2, &lo_v, &hi_v, &mut x, &mut work);
            x
        })
    });
    g.bench_function("qp_clarabel", |b| {
        b.iter(|| clarabel_qp::clarabel_solve(&h2, &q2, &lo_v, &hi_v))
    });
    g.bench_function("whole_plan", |b| {
        b.iter(|| {
            law.reset();
            law.control(
                black_box(0.0),
                black_box(&state),
                black_box(&kin),
                black_box(&r),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench_mpc);
criterion_main!(benches);
