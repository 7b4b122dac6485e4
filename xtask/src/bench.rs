//! `cargo xtask bench`: end-to-end throughput of the paper scenario, so
//! each change to the hot path is judged by a figure (issue 7).
//!
//! Three figures, each the best of `repeats` runs:
//! - single run, one thread: RK4 steps per second for each paper controller;
//! - the whole paper comparison with traces (what `airship-sim run` computes
//!   before writing files), wall time on every core;
//! - a Monte Carlo batch of TS-NTSMC (t_s = 20 s) samples on every core:
//!   sample-steps per second, journal and final files included.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use montecarlo::{BatchConfig, Progress};
use sim_runner::{Scenario, run_all};

fn best_of<T>(repeats: usize, mut f: impl FnMut() -> Result<T>) -> Result<(f64, T)> {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        let v = f()?;
        best = best.min(start.elapsed().as_secs_f64());
        last = Some(v);
    }
    Ok((best, last.expect("at least one run")))
}

/// Runs the benchmark and writes `out` (JSON).
pub fn run(scenario_file: &Path, samples: u64, repeats: usize, out: &Path) -> Result<()> {
    let scenario = Scenario::load(scenario_file)?;
    let prepared = scenario.prepare()?;
    let steps = prepared.sim.n_steps;
    let mut single = Vec::new();
    println!(
        "single run, one thread ({} steps of {} s):",
        steps, prepared.sim.dt_s
    );
    for (entry, law) in scenario.controllers.iter().zip(&prepared.controllers) {
        let (flight, sample) = (prepared.flight(), prepared.sample());
        let (wall, _) = best_of(repeats, || {
            Ok(closed_loop::fly_one(&flight, law, &sample, &mut ()))
        })?;
        let rate = steps as f64 / wall;
        println!(
            "  {:<24} {:>8.3} s  {:>6.2} M steps/s  {:>6.0} ns/step",
            entry.display_name(),
            wall,
            rate / 1e6,
            1e9 / rate
        );
        single.push(serde_json::json!({
            "label": entry.label, "wall_s": wall, "steps": steps,
            "steps_per_s": rate, "ns_per_step": 1e9 / rate,
        }));
    }
    let (comparison_wall, _) = best_of(repeats, || Ok(run_all(&scenario, &prepared, true)))?;
    println!(
        "paper comparison with traces, every core: {comparison_wall:.3} s wall ({} runs)",
        scenario.controllers.len()
    );

    // Monte Carlo: TS-NTSMC t_s = 20 s only.
    let mut mc = scenario.clone();
    mc.controllers.retain(|c| c.label == "ts-ntsmc-20");
    if mc.controllers.is_empty() {
        mc.controllers.truncate(1);
        mc.controllers.push(scenario.controllers[0].clone());
    }
    let dir = Path::new("target/bench/montecarlo");
    let (mc_wall, report) = best_of(repeats, || {
        let _ = std::fs::remove_dir_all(dir);
        let cfg = BatchConfig::new(dir)
            .samples(samples)
            .progress(Progress::Off);
        montecarlo::run_batch(&mc, &scenario_file.display().to_string(), &cfg)
            .map_err(anyhow::Error::from)
    })?;
    let sample_steps = samples as f64 * steps as f64;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let isa = closed_loop::Isa::detect();
    println!(
        "Monte Carlo, {} samples of {} on {threads} threads ({} lanes, {isa}): {mc_wall:.2} s wall, {:.2} M sample-steps/s ({} computed)",
        samples,
        mc.controllers[0].label,
        isa.lanes(),
        sample_steps / mc_wall / 1e6,
        report.computed
    );
    let json = serde_json::json!({
        "scenario": scenario_file.display().to_string(),
        "threads": threads,
        "repeats": repeats,
        "single_run": single,
        "paper_comparison_wall_s": comparison_wall,
        "montecarlo": {
            "controller": mc.controllers[0].label, "samples": samples,
            "wall_s": mc_wall, "sample_steps_per_s": sample_steps / mc_wall,
            "lanes": isa.lanes(), "isa": isa.name(),
        },
    });
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent)?;
    }
    let mut text = serde_json::to_vec_pretty(&json)?;
    text.push(b'\n');
    sim_runner::output::write_atomic(out, &text)?;
    println!("wrote {}", out.display());
    Ok(())
}
