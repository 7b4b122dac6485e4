//! Criterion benches of the loop: whole runs of each paper controller
//! (time per RK4 step = time / steps; criterion reports steps/s as
//! throughput), one by one and in a lock-step group.

use std::hint::black_box;

use airship_model::{Dynamics, F64x};
use closed_loop::{ClosedLoop, Isa, fly_one};
use controllers::{AnyLaw, TsNtsmc};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sim_runner::Scenario;

/// Lanes of the lock-step bench (what the batch engine uses with AVX2).
const LANES: usize = 4;

fn bench_runs(c: &mut Criterion) {
    let mut scenario = Scenario::paper();
    scenario.sim.t_end_s = 10.0;
    let p = scenario.prepare().unwrap();
    let (flight, sample) = (p.flight(), p.sample());
    let mut g = c.benchmark_group("paper_run_10s");
    g.throughput(Throughput::Elements(p.sim.n_steps));
    g.sample_size(20);
    for (entry, law) in scenario.controllers.iter().zip(&p.controllers) {
        g.bench_function(entry.label.as_str(), |b| {
            b.iter(|| fly_one(black_box(&flight), law, &sample, &mut ()))
        });
    }
    g.finish();
}

/// The TS-NTSMC on `LANES` copies of the plant in lock-step: throughput in
/// sample-steps, to set beside `paper_run_10s/ts-ntsmc-20`.
fn bench_lockstep(c: &mut Criterion) {
    let mut scenario = Scenario::paper();
    scenario.sim.t_end_s = 10.0;
    let p = scenario.prepare().unwrap();
    let Some(AnyLaw::TsNtsmc(law)) = p.controllers.get(1).map(|c| *c.law()) else {
        panic!("the paper's second controller is the TS-NTSMC");
    };
    let plant = Dynamics::<F64x<LANES>>::splat(&p.plant);
    let mut g = c.benchmark_group("paper_run_10s_lockstep");
    g.throughput(Throughput::Elements(p.sim.n_steps * LANES as u64));
    g.sample_size(20);
    g.bench_function("ts-ntsmc-20", |b| {
        b.iter(|| {
            ClosedLoop::new(
                black_box(plant),
                TsNtsmc::<F64x<LANES>>::lanes(&law),
                &p.reference,
            )
            .with_disturbance(&p.disturbances)
            .run_lanes(
                Isa::detect(),
                black_box(p.initial),
                &p.sim,
                &mut [(); LANES],
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench_runs, bench_lockstep);
criterion_main!(benches);
