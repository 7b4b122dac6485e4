//! Criterion benches of the run loop: whole runs of each paper controller
//! (time per RK4 step = time / steps; criterion reports steps/s as throughput).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sim_runner::{Scenario, simulate};

fn bench_runs(c: &mut Criterion) {
    let mut scenario = Scenario::paper();
    scenario.sim.t_end_s = 10.0;
    let p = scenario.prepare().unwrap();
    let mut g = c.benchmark_group("paper_run_10s");
    g.throughput(Throughput::Elements(p.sim.n_steps));
    g.sample_size(20);
    for (entry, law) in scenario.controllers.iter().zip(&p.controllers) {
        g.bench_function(entry.label.as_str(), |b| {
            b.iter(|| {
                let mut law = *law;
                simulate(
                    black_box(&p.plant),
                    &mut law,
                    &p.reference,
                    &p.disturbances,
                    black_box(p.initial),
                    &p.sim,
                    &p.metrics,
                    &mut (),
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_runs);
criterion_main!(benches);
