//! `airship-sim`: run or check a scenario file.
//!
//! Exit codes: 0 success, 2 invalid scenario or arguments (nothing is
//! written), 1 a failure while writing results.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use sim_runner::{Scenario, ScenarioError, output, run_and_write};

#[derive(Parser)]
#[command(
    name = "airship-sim",
    version,
    about = "Trajectory-tracking simulations of a 6-DOF robotic airship"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run every controller of a scenario and write summary.json, LABEL/trace.csv and the figures.
    Run {
        /// The scenario file (RON).
        scenario: PathBuf,
        /// Output folder (created if needed).
        #[arg(long, short)]
        out: PathBuf,
        /// Skip the figures.
        #[arg(long)]
        no_plots: bool,
        /// Print only errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Validate a scenario file without running it.
    Check {
        /// The scenario file (RON).
        scenario: PathBuf,
    },
}

fn load(path: &Path) -> Result<(Scenario, sim_runner::Prepared), ExitCode> {
    let scenario = Scenario::load(path).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })?;
    let prepared = scenario.prepare().map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })?;
    Ok((scenario, prepared))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check { scenario } => match load(&scenario) {
            Ok((s, p)) => {
                println!(
                    "{}: ok: scenario `{}`, {} controller(s), {} steps of {} s",
                    scenario.display(),
                    s.name,
                    s.controllers.len(),
                    p.sim.n_steps,
                    p.sim.dt_s
                );
                ExitCode::SUCCESS
            }
            Err(code) => code,
        },
        Command::Run {
            scenario,
            out,
            no_plots,
            quiet,
        } => {
            let (s, p) = match load(&scenario) {
                Ok(v) => v,
                Err(code) => return code,
            };
            match run_and_write(&s, &scenario, &p, &out, !no_plots) {
                Ok(c) => {
                    if !quiet {
                        print!("{}", output::table(&c.summary.runs));
                        println!(
                            "{} runs in {:.3} s wall; wrote {} files under {}",
                            c.summary.runs.len(),
                            c.summary.wall_s,
                            c.files.len(),
                            out.display()
                        );
                    }
                    ExitCode::SUCCESS
                }
                Err(e @ ScenarioError::Invalid { .. }) => {
                    eprintln!("error: {e}");
                    ExitCode::from(2)
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}
