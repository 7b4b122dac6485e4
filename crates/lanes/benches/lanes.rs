//! `sin_cos` of the three Euler angles: the library's three calls beside
//! this crate's one 4-wide evaluation, and four samples' angles at once.

use criterion::{Criterion, criterion_group, criterion_main};
use lanes::{F64x, Real};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let x = [0.0123, -0.0456, 0.234];
    c.bench_function("sin_cos x3 (library)", |b| {
        b.iter(|| black_box(black_box(x).map(f64::sin_cos)))
    });
    c.bench_function("sin_cos x3 (f64::sin_cos3)", |b| {
        b.iter(|| black_box(f64::sin_cos3(black_box(x))))
    });
    let xl = [
        F64x([0.0123, 0.2, -0.1, 0.3]),
        F64x([-0.0456; 4]),
        F64x([0.234; 4]),
    ];
    c.bench_function("sin_cos x3 x 4 samples (F64x<4>::sin_cos3)", |b| {
        b.iter(|| black_box(F64x::<4>::sin_cos3(black_box(xl))))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
