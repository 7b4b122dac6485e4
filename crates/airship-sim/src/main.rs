//! `airship-sim`: run or check a scenario file, the feasibility of its
//! `t_s`, and how far its airship drifts from logged flights.
//!
//! Exit codes: 0 success, 2 invalid scenario or arguments (nothing is
//! written), 1 a failure while running or writing results.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use feasibility::{
    FeasibilityError, FeasibilityOptions, feasibility, feasibility_table, write_feasibility,
};
use identification::output_error::{Optimiser, OutputErrorConfig};
use identification::smoother::SavitzkyGolay;
use identification::validation::{validate_table, write_validation};
use identification::{
    DriftConfig, IdentifyConfig, IdentifyError, Model, Validation, identify_table, rgblimp,
    write_identification,
};
use sim_runner::{Limits, Scenario, WriteOptions, output, run_and_write};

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

/// The resource limits a scenario is checked against.
#[derive(Args)]
struct LimitArgs {
    /// Largest number of integration steps per run.
    #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT_MAX_STEPS)]
    max_steps: u64,
    /// Largest number of trace rows per controller.
    #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT_MAX_TRACE_ROWS)]
    max_trace_rows: u64,
}

impl LimitArgs {
    fn limits(&self) -> Limits {
        Limits {
            max_steps: self.max_steps,
            max_trace_rows: Some(self.max_trace_rows),
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run every controller of a scenario and write summary.json, LABEL/trace.csv and the figures.
    Run {
        /// The scenario file (RON).
        scenario: PathBuf,
        /// Output folder: new, empty, or holding an earlier run of the same scenario.
        #[arg(long, short)]
        out: PathBuf,
        /// Replace the outputs of another scenario's run in --out.
        #[arg(long)]
        replace: bool,
        /// Skip the figures.
        #[arg(long)]
        no_plots: bool,
        /// Print only errors.
        #[arg(long, short)]
        quiet: bool,
        /// Print a progress line this often, s (the first after as long).
        #[arg(long, value_name = "S", default_value_t = 10.0)]
        progress_every_s: f64,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Which specified times t_s the scenario's actuators can fly, a priori (SPEC 9.2): the
    /// wrench of the TS-NTSMC's plan for each t_s, nominal and worst case over the dispersion;
    /// writes feasibility.json and the figure feasibility.svg/.png.
    Feasibility {
        /// The scenario file (RON).
        scenario: PathBuf,
        /// Output folder (created if missing; feasibility.* replaced).
        #[arg(long, short)]
        out: PathBuf,
        /// Smallest t_s of the grid, s.
        #[arg(long, value_name = "S", default_value_t = 1.0)]
        from_s: f64,
        /// Largest t_s of the grid, s.
        #[arg(long, value_name = "S", default_value_t = 100.0)]
        to_s: f64,
        /// Number of t_s values, evenly spaced.
        #[arg(long, value_name = "N", default_value_t = 100)]
        count: usize,
        /// Sampling step of the plan, s.
        #[arg(long, value_name = "S", default_value_t = 0.01)]
        step_s: f64,
        /// The TS-NTSMC whose gains are used (its label; default: the first).
        #[arg(long, value_name = "LABEL")]
        controller: Option<String>,
        /// Skip the figure.
        #[arg(long)]
        no_plots: bool,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Replay logged flights on scenarios' airships and measure how far each drifts from what
    /// flew (SPEC 10.4): from each flight's start, and restarted every second, at 1, 5 and 10 s;
    /// writes validate.json, validate.csv and the figures validate-tracks and validate-growth.
    Validate {
        /// The scenario files (RON) whose airships and thruster layouts are replayed, side by side.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// The flight logs: the toolkit's CSV format or RGBlimp files (told by their header),
        /// optionally gzipped, or Parquet files of the toolkit's columns.
        #[arg(long, required = true, num_args = 1..)]
        logs: Vec<PathBuf>,
        /// Output folder (created if missing; validate.* replaced).
        #[arg(long, short)]
        out: PathBuf,
        /// RK4 steps between two logged rows.
        #[arg(long, value_name = "N", default_value_t = 1)]
        substeps: u32,
        /// Time between two restarts of the multi-step prediction, s.
        #[arg(long, value_name = "S", default_value_t = 1.0)]
        restart_every_s: f64,
        /// Skip the figures.
        #[arg(long)]
        no_plots: bool,
    },
    /// Identify a scenario's airship from logged flights (SPEC 10): equation error on the
    /// regressor, then output error on replays, with intervals, correlations and what the logs
    /// cannot determine; then the base and the identified airship replayed side by side on the
    /// held-out logs. Writes identify.json, identify.csv, identified.ron and the validation's
    /// files.
    Identify {
        /// The base scenario (RON): the structure, the thruster layout and every parameter not
        /// fitted.
        scenario: PathBuf,
        /// The training logs (the toolkit's CSV or Parquet format, or RGBlimp files).
        #[arg(long, required = true, num_args = 1..)]
        train: Vec<PathBuf>,
        /// The held-out logs the result is validated on.
        #[arg(long, num_args = 1..)]
        test: Vec<PathBuf>,
        /// What to fit: names as a scenario writes them (m_kg, buoyancy_ratio, aero.drag[1]) or
        /// groups (masses, added_masses, inertias, buoyancy, cg, damping, aero, wind), comma-separated,
        /// each with optional bounds `=lo..hi`.
        #[arg(long, required = true, num_args = 1.., value_delimiter = ',')]
        fit: Vec<String>,
        /// Output folder (created if missing; its identify.* and validate.* replaced).
        #[arg(long, short)]
        out: PathBuf,
        /// Stop at the equation error (seconds, not minutes; biased by noisy derivatives).
        #[arg(long)]
        equation_error_only: bool,
        /// The output error's window lengths, one stage each, s (`inf`: whole segments).
        #[arg(long, value_name = "S", num_args = 1.., value_delimiter = ',', default_values_t = [3.0, f64::INFINITY])]
        windows_s: Vec<f64>,
        /// Iterations at most per output-error stage.
        #[arg(long, value_name = "N", default_value_t = 20)]
        max_iterations: u64,
        /// How each output-error stage is minimised: levenberg-marquardt (bounded steps by clarabel) or trust-region (argmin's, bounds by clamping).
        #[arg(long, value_name = "METHOD", default_value = "levenberg-marquardt")]
        optimiser: Optimiser,
        /// Metres of position error one radian of attitude error counts as in the output error.
        #[arg(long, value_name = "M", default_value_t = 0.3)]
        attitude_weight_m_per_rad: f64,
        /// Every how many logged rows the output error samples a replay.
        #[arg(long, value_name = "N", default_value_t = 6)]
        stride: usize,
        /// Rows either side of the centre in the Savitzky-Golay smoother.
        #[arg(long, value_name = "N", default_value_t = 7)]
        half_window: usize,
        /// Degree of the Savitzky-Golay smoother's local polynomial.
        #[arg(long, value_name = "N", default_value_t = 3)]
        smoother_order: usize,
        /// Skip the figures.
        #[arg(long)]
        no_plots: bool,
    },
    /// Validate a scenario file without running it.
    Check {
        /// The scenario file (RON).
        scenario: PathBuf,
        #[command(flatten)]
        limits: LimitArgs,
    },
}

/// Prints `message` and exits with 2 for bad input (nothing written), 1
/// for a failure while running.
fn fail(message: &dyn std::fmt::Display, bad_input: bool) -> ExitCode {
    eprintln!("error: {message}");
    if bad_input {
        ExitCode::from(2)
    } else {
        ExitCode::FAILURE
    }
}

fn validate(
    scenarios: &[PathBuf],
    logs: &[PathBuf],
    out: &Path,
    config: DriftConfig,
    figures: bool,
) -> ExitCode {
    let bad = |e: &IdentifyError| fail(e, e.is_bad_input());
    let models = match scenarios
        .iter()
        .map(|p| Model::from_scenario(p))
        .collect::<Result<Vec<_>, _>>()
    {
        Ok(m) => m,
        Err(e) => return bad(&e),
    };
    let flights = match read_logs(logs) {
        Ok(f) => f,
        Err(e) => return bad(&e),
    };
    let started = std::time::Instant::now();
    let drift = match identification::validate(&Validation {
        models,
        flights: flights.clone(),
        config,
    }) {
        Ok(d) => d,
        Err(e) => return bad(&e),
    };
    let wall = started.elapsed().as_secs_f64();
    match write_validation(&drift, &flights, &config, out, figures) {
        Ok(files) => {
            print!("{}", validate_table(&drift));
            println!(
                "{} flights on {} models in {wall:.3} s; wrote {} files under {}",
                flights.len(),
                drift.len(),
                files.len(),
                out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => bad(&e),
    }
}

/// Every log, in any format `rgblimp::read_any` tells by its header.
fn read_logs(paths: &[PathBuf]) -> Result<Vec<identification::FlightLog>, IdentifyError> {
    paths.iter().map(|p| rgblimp::read_any(p)).collect()
}

fn identify(
    scenario: &Path,
    train: &[PathBuf],
    test: &[PathBuf],
    out: &Path,
    cfg: &IdentifyConfig,
    figures: bool,
) -> ExitCode {
    let bad = |e: &IdentifyError| fail(e, e.is_bad_input());
    let base = match Scenario::load(scenario) {
        Ok(s) => s,
        Err(e) => return bad(&e.into()),
    };
    let (train, test) = match (read_logs(train), read_logs(test)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => return bad(&e),
    };
    let started = std::time::Instant::now();
    let id = match identification::identify(&base, scenario, &train, &test, cfg) {
        Ok(id) => id,
        Err(e) => return bad(&e),
    };
    let wall = started.elapsed().as_secs_f64();
    match write_identification(&id, &test, out, figures) {
        Ok(files) => {
            print!("{}", identify_table(&id));
            println!(
                "{} parameters from {} logs in {wall:.1} s; wrote {} files under {}",
                id.parameters.len(),
                train.len(),
                files.len(),
                out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => bad(&e),
    }
}

fn failed(e: &FeasibilityError) -> ExitCode {
    fail(e, e.is_bad_input())
}

fn load(path: &Path, limits: &Limits) -> Result<(Scenario, sim_runner::Prepared), ExitCode> {
    let scenario = Scenario::load_with(path, limits).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })?;
    let prepared = scenario.prepare_with(limits).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })?;
    Ok((scenario, prepared))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check { scenario, limits } => match load(&scenario, &limits.limits()) {
            Ok((s, p)) => {
                println!(
                    "{}: ok: scenario `{}`, {} controller(s), {} steps of {:?} s",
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
        Command::Identify {
            scenario,
            train,
            test,
            fit,
            out,
            equation_error_only,
            windows_s,
            max_iterations,
            optimiser,
            attitude_weight_m_per_rad,
            stride,
            half_window,
            smoother_order,
            no_plots,
        } => {
            let mut cfg = IdentifyConfig::new(fit);
            cfg.equation_error.smoother = SavitzkyGolay {
                half_window,
                order: smoother_order,
            };
            cfg.output_error = (!equation_error_only).then(|| OutputErrorConfig {
                stages_s: windows_s,
                stride,
                attitude_weight_m_per_rad,
                max_iterations,
                optimiser,
                ..OutputErrorConfig::default()
            });
            identify(&scenario, &train, &test, &out, &cfg, !no_plots)
        }
        Command::Validate {
            scenarios,
            logs,
            out,
            substeps,
            restart_every_s,
            no_plots,
        } => validate(
            &scenarios,
            &logs,
            &out,
            DriftConfig {
                substeps,
                restart_every_s,
                ..DriftConfig::default()
            },
            !no_plots,
        ),
        Command::Feasibility {
            scenario,
            out,
            from_s,
            to_s,
            count,
            step_s,
            controller,
            no_plots,
            limits,
        } => {
            if !(from_s.is_finite() && to_s.is_finite() && from_s > 0.0 && to_s >= from_s) {
                eprintln!("error: --from-s {from_s} --to-s {to_s}: need 0 < from <= to");
                return ExitCode::from(2);
            }
            let (s, p) = match load(&scenario, &limits.limits()) {
                Ok(v) => v,
                Err(code) => return code,
            };
            let opts = FeasibilityOptions {
                t_s: FeasibilityOptions::grid(from_s, to_s, count),
                step_s,
                controller,
            };
            let started = std::time::Instant::now();
            let f = match feasibility(&s, &p, &opts) {
                Ok(f) => f,
                Err(e) => return failed(&e),
            };
            let wall = started.elapsed().as_secs_f64();
            let written = write_feasibility(&f, &out, !no_plots);
            match written {
                Ok(files) => {
                    print!("{}", feasibility_table(&f));
                    println!(
                        "{} t_s checked in {wall:.3} s; wrote {} files under {}",
                        f.cases.len(),
                        files.len(),
                        out.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => failed(&e),
            }
        }
        Command::Run {
            scenario,
            out,
            replace,
            no_plots,
            quiet,
            progress_every_s,
            limits,
        } => {
            let Some(every) = std::time::Duration::try_from_secs_f64(progress_every_s)
                .ok()
                .filter(|d| !d.is_zero())
            else {
                eprintln!(
                    "error: --progress-every-s {progress_every_s}: must be a positive number of seconds"
                );
                return ExitCode::from(2);
            };
            let (s, p) = match load(&scenario, &limits.limits()) {
                Ok(v) => v,
                Err(code) => return code,
            };
            let opts = WriteOptions {
                figures: !no_plots,
                replace,
                progress: (!quiet).then_some(every),
            };
            match run_and_write(&s, &scenario, &p, &out, &opts) {
                Ok(c) => {
                    if !quiet {
                        print!("{}", output::comparison_table(&c.summary.runs));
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
                Err(e) => fail(&e, e.is_bad_input()),
            }
        }
    }
}
