//! Criterion benches: the hot-path evaluations of every manifold, the
//! fractional powers (fast cube root vs libm `cbrt` vs `powf`), `zeta(t)`
//! and the switching terms.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use sliding_manifolds::{
    FractionalPower, NtsmManifold, QuinticZeta, Switching, TsParams, Vec6, sat, signed_pow,
};

const E: Vec6 = [50.0, -50.0, 10.0, 0.01, 0.01, 0.01];
const E_DOT: Vec6 = [15.0, -2.5, 0.3, 0.001, -0.001, 0.02];

fn bench_ntsm(c: &mut Criterion) {
    let fast = NtsmManifold::paper();
    let general = NtsmManifold::new([2.0; 6], 7, 5).unwrap();
    let mut g = c.benchmark_group("ntsm");
    g.bench_function("s_5_3_fast_root", |b| {
        b.iter(|| fast.s(black_box(&E), black_box(&E_DOT)))
    });
    g.bench_function("s_7_5_powf", |b| {
        b.iter(|| general.s(black_box(&E), black_box(&E_DOT)))
    });
    g.bench_function("ds_de_dot_5_3", |b| {
        b.iter(|| fast.ds_de_dot(black_box(&E_DOT)))
    });
    g.bench_function("evaluate_5_3", |b| {
        b.iter(|| fast.evaluate(black_box(&E), black_box(&E_DOT)))
    });
    g.bench_function("evaluate_7_5", |b| {
        b.iter(|| general.evaluate(black_box(&E), black_box(&E_DOT)))
    });
    g.finish();
}

fn bench_powers(c: &mut Criterion) {
    let fast = FractionalPower::new(5, 3).unwrap();
    let general = FractionalPower::new(7, 5).unwrap();
    let mut g = c.benchmark_group("fractional_power_x6");
    let each = |f: &dyn Fn(f64) -> f64, x: &Vec6| -> Vec6 { x.map(f) };
    g.bench_function("pow_5_3_fast_root", |b| {
        b.iter(|| black_box(&E_DOT).map(|x| fast.pow(x)))
    });
    g.bench_function("pow_5_3_libm_cbrt", |b| {
        b.iter(|| {
            black_box(&E_DOT).map(|x| {
                let r = x.cbrt();
                x * (r * r)
            })
        })
    });
    g.bench_function("pow_5_3_powf_signed_pow", |b| {
        b.iter(|| black_box(&E_DOT).map(|x| signed_pow(x, 5.0 / 3.0)))
    });
    g.bench_function("pow_7_5_powf", |b| {
        b.iter(|| black_box(&E_DOT).map(|x| general.pow(x)))
    });
    g.bench_function("pow_minus_one_5_3_fast_root", |b| {
        b.iter(|| black_box(&E_DOT).map(|x| fast.pow_minus_one(x)))
    });
    g.bench_function("pow_two_minus_5_3_fast_root", |b| {
        b.iter(|| black_box(&E_DOT).map(|x| fast.pow_two_minus(x)))
    });
    g.bench_function("powers_5_3_fast_root", |b| {
        b.iter(|| black_box(&E_DOT).map(|x| fast.powers(x)))
    });
    g.bench_function("powers_7_5_powf", |b| {
        b.iter(|| black_box(&E_DOT).map(|x| general.powers(x)))
    });
    g.bench_function("three_separate_7_5_powf", |b| {
        b.iter(|| {
            let x = black_box(&E_DOT);
            (
                each(&|v| general.pow(v), x),
                each(&|v| general.pow_minus_one(v), x),
                each(&|v| general.pow_two_minus(v), x),
            )
        })
    });
    g.finish();
}

fn bench_zeta(c: &mut Criterion) {
    let ts = TsParams::paper(20.0);
    let zeta = ts.zeta(&E, &E_DOT, &[0.1; 6]).unwrap();
    let manifold = ts.build().unwrap();
    let mut g = c.benchmark_group("time_specified");
    g.bench_function("zeta_eval_interior", |b| {
        b.iter(|| zeta.eval(black_box(7.3)))
    });
    g.bench_function("zeta_eval_after_ts", |b| {
        b.iter(|| zeta.eval(black_box(25.0)))
    });
    g.bench_function("zeta_new", |b| {
        b.iter(|| {
            QuinticZeta::new(
                black_box(&E),
                black_box(&E_DOT),
                black_box(&[0.1; 6]),
                black_box(20.0),
            )
        })
    });
    g.bench_function("zeta_eval_plus_s", |b| {
        b.iter(|| {
            let z = zeta.eval(black_box(7.3));
            manifold.s(black_box(&E), black_box(&E_DOT), &z)
        })
    });
    g.finish();
}

fn bench_switching(c: &mut Criterion) {
    let x: Vec6 = [0.3, -0.2, 0.05, 0.01, -0.04, 0.002];
    let unit = Switching::UnitVector;
    let layer = Switching::BoundaryLayer { delta: 0.1 };
    let mut g = c.benchmark_group("switching");
    g.bench_function("unit_vector", |b| b.iter(|| unit.apply(black_box(&x))));
    g.bench_function("boundary_layer", |b| b.iter(|| layer.apply(black_box(&x))));
    g.bench_function("sat_x6", |b| {
        b.iter(|| black_box(&x).map(|v| sat(v, black_box(0.1))))
    });
    let fast = NtsmManifold::paper();
    g.bench_function("ntsm_s_plus_unit_vector", |b| {
        b.iter(|| unit.apply(&fast.s(black_box(&E), black_box(&E_DOT))))
    });
    g.finish();
}

criterion_group!(
    benches,
    bench_ntsm,
    bench_powers,
    bench_zeta,
    bench_switching
);
criterion_main!(benches);
