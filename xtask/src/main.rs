//! `cargo xtask`: project automation. It drives the runner; it holds no
//! physics or control of its own (see `docs/architecture.md`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use controllers::ControllerConfig;
use sim_runner::{Scenario, output, run_and_write, run_one};

#[derive(Parser)]
#[command(name = "cargo xtask", about = "airship-smc project tasks")]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Reproduce the paper: run scenarios/paper.ron, write the figures and print the table.
    Paper {
        /// The scenario.
        #[arg(long, default_value = "scenarios/paper.ron")]
        scenario: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "target/paper")]
        out: PathBuf,
    },
    /// Find the NTSMC kappa that gives a convergence time, by bisection (SPEC 4.1).
    Kappa {
        /// The scenario (its first Ntsmc controller is tuned).
        #[arg(long, default_value = "scenarios/paper.ron")]
        scenario: PathBuf,
        /// The convergence time to hit, s.
        #[arg(long, default_value_t = 338.12)]
        target_s: f64,
        /// The bracket `[lo, hi]` of kappa.
        #[arg(long, num_args = 2, default_values_t = [2.5, 3.0])]
        bracket: Vec<f64>,
        /// Stop when the time is within this many seconds of the target.
        #[arg(long, default_value_t = 0.5)]
        tol_s: f64,
    },
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    // Relative paths are relative to the workspace root, wherever cargo runs.
    std::env::set_current_dir(workspace_root())?;
    match cli.task {
        Task::Paper { scenario, out } => paper(&scenario, &out),
        Task::Kappa {
            scenario,
            target_s,
            bracket,
            tol_s,
        } => kappa(&scenario, target_s, [bracket[0], bracket[1]], tol_s),
    }
}

fn paper(scenario_file: &Path, out: &Path) -> Result<()> {
    let scenario = Scenario::load(scenario_file)?;
    let prepared = scenario.prepare()?;
    let c = run_and_write(&scenario, scenario_file, &prepared, out, true)?;
    print!("{}", output::table(&c.summary.runs));
    println!(
        "{} runs of {} s in {:.3} s wall; figures and traces in {}",
        c.summary.runs.len(),
        c.summary.t_end_s,
        c.summary.wall_s,
        out.display()
    );
    Ok(())
}

fn kappa(scenario_file: &Path, target_s: f64, [mut lo, mut hi]: [f64; 2], tol_s: f64) -> Result<()> {
    let mut scenario = Scenario::load(scenario_file)?;
    let index = scenario
        .controllers
        .iter()
        .position(|c| matches!(c.law, ControllerConfig::Ntsmc(_)))
        .context("the scenario has no Ntsmc controller")?;
    let mut time_at = |kappa: f64| -> Result<Option<f64>> {
        if let ControllerConfig::Ntsmc(p) = &mut scenario.controllers[index].law {
            p.kappa = kappa;
        }
        let prepared = scenario.prepare()?;
        let r = run_one(
            &prepared,
            &scenario.controllers[index],
            &prepared.controllers[index],
            &prepared.plant,
            &prepared.disturbances,
            false,
        );
        let t = r.summary.metrics.convergence_time_s;
        println!("kappa = {kappa:.6}: convergence {}", t.map_or("never".into(), |t| format!("{t:.3} s")));
        Ok(t)
    };
    // A larger kappa converges sooner: t(lo) > target > t(hi).
    let t_lo = time_at(lo)?.unwrap_or(f64::INFINITY);
    let t_hi = time_at(hi)?.unwrap_or(f64::INFINITY);
    if !(t_lo > target_s && t_hi < target_s) {
        bail!("the bracket [{lo}, {hi}] gives {t_lo} s and {t_hi} s, which do not straddle {target_s} s");
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        let t = time_at(mid)?.unwrap_or(f64::INFINITY);
        if (t - target_s).abs() <= tol_s {
            println!("kappa = {mid:.6} gives {t:.3} s (target {target_s} s)");
            return Ok(());
        }
        if t > target_s {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    bail!("no kappa within {tol_s} s of {target_s} s in [{lo}, {hi}]")
}
