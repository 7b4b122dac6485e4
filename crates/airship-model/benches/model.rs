//! Criterion benches: one state derivative and one set of earth-frame terms.

use std::hint::black_box;

use airship_model::{Airship, Kinematics, Plant, State};
use criterion::{Criterion, criterion_group, criterion_main};

fn state() -> State {
    State {
        eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
        nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
    }
}

fn bench_model(c: &mut Criterion) {
    let airship = Airship::paper();
    let s = state();
    let tau = [1.0, -2.0, 0.5, 0.1, -0.2, 0.3];
    let mut g = c.benchmark_group("airship_model");
    g.bench_function("kinematics", |b| {
        b.iter(|| Kinematics::new(black_box(&s.eta)).unwrap())
    });
    g.bench_function("derivative_with_kinematics", |b| {
        b.iter(|| {
            let s = black_box(&s);
            let kin = Kinematics::new(&s.eta).unwrap();
            airship.derivative(s, &kin, black_box(&tau))
        })
    });
    let kin = Kinematics::new(&s.eta).unwrap();
    g.bench_function("derivative", |b| {
        b.iter(|| airship.derivative(black_box(&s), black_box(&kin), black_box(&tau)))
    });
    g.bench_function("earth_terms", |b| {
        b.iter(|| airship.earth_terms(black_box(&s), black_box(&kin)))
    });
    g.bench_function("earth_inverse_dynamics", |b| {
        b.iter(|| airship.earth_inverse_dynamics(black_box(&s), black_box(&kin), black_box(&tau)))
    });
    g.finish();
}

criterion_group!(benches, bench_model);
criterion_main!(benches);
