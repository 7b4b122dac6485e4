//! Criterion benches: ns per control evaluation of each law.

use std::hint::black_box;

use airship_model::{Airship, Kinematics, State};
use controllers::{Controller, LinearSmcParams, NtsmcParams, RefSample, TsNtsmcParams};
use criterion::{Criterion, criterion_group, criterion_main};

fn bench_laws(c: &mut Criterion) {
    let nominal = Airship::paper();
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
    let mut g = c.benchmark_group("control_law");
    let mut ntsmc = NtsmcParams::paper(2.79).build(nominal).unwrap();
    g.bench_function("ntsmc", |b| {
        b.iter(|| {
            ntsmc.control(
                black_box(1.0),
                black_box(&state),
                black_box(&kin),
                black_box(&r),
            )
        })
    });
    let mut ts = TsNtsmcParams::paper(20.0).build(nominal).unwrap();
    ts.control(0.0, &state, &kin, &r);
    g.bench_function("ts_ntsmc", |b| {
        b.iter(|| {
            ts.control(
                black_box(1.0),
                black_box(&state),
                black_box(&kin),
                black_box(&r),
            )
        })
    });
    let mut lin = LinearSmcParams::example().build(nominal).unwrap();
    g.bench_function("linear_smc", |b| {
        b.iter(|| {
            lin.control(
                black_box(1.0),
                black_box(&state),
                black_box(&kin),
                black_box(&r),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench_laws);
criterion_main!(benches);
