//! Criterion benches: the paper's disturbance set, a 64-component Dryden
//! gust, and one dispersion sample.

use std::hint::black_box;

use airship_model::{Kinematics, State};
use criterion::{Criterion, criterion_group, criterion_main};
use disturbances::{Dispersion, Disturbance, DisturbanceModel, DisturbanceSet, sample_rng};

fn state() -> State {
    State {
        eta: [50.0, -50.0, 10.0, 0.01, 0.01, 0.01],
        nu: [15.0, 2.5, 0.0, 0.001, 0.001, 0.0],
    }
}

fn bench_wrench(c: &mut Criterion) {
    let s = state();
    let kin = Kinematics::new(&s.eta).unwrap();
    let paper = DisturbanceSet::paper();
    let gust = DisturbanceSet::from_models(&[DisturbanceModel::DrydenGust(disturbances::Dryden {
        sigma_m_s: [1.0, 1.0, 0.5],
        length_scale_m: [100.0, 100.0, 10.0],
        airspeed_m_s: 15.0,
        n_components: 64,
        seed: 7,
        force_per_m_s: Some([0.2; 3]),
        azimuth_rad: 0.0,
    })])
    .unwrap();
    let mut g = c.benchmark_group("disturbance_wrench");
    g.bench_function("paper_set", |b| {
        b.iter(|| paper.wrench(black_box(123.456), black_box(&s), black_box(&kin)))
    });
    g.bench_function("dryden_gust_64", |b| {
        b.iter(|| gust.wrench(black_box(123.456), black_box(&s), black_box(&kin)))
    });
    g.finish();

    let mut g = c.benchmark_group("dispersion");
    let d = Dispersion::paper();
    g.bench_function("paper_sample_at", |b| {
        b.iter(|| d.sample_at(black_box(42), black_box(7)))
    });
    g.bench_function("sample_rng", |b| {
        b.iter(|| sample_rng(black_box(42), black_box(7)))
    });
    g.finish();
}

criterion_group!(benches, bench_wrench);
criterion_main!(benches);
