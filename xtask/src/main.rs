//! `cargo xtask`: project automation. It drives the runner; it holds no
//! physics or control of its own (see `docs/architecture.md`).

mod bench;
mod slurm;

use std::path::{Path, PathBuf};

use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use controllers::ControllerConfig;
use montecarlo::{BatchConfig, MonteCarloError, Progress, Shard, TableFormat};
use sim_runner::{Limits, Scenario, ScenarioError, WriteOptions, output, run_and_write};

/// A command-line argument out of range: reported like a bad scenario
/// (exit code 2, nothing written).
#[derive(Debug)]
pub struct Usage(pub String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// Whether `e` is bad input (a scenario or an argument), which exits with
/// 2 as in `airship-sim`, rather than a failure while running (1).
fn is_bad_input(e: &anyhow::Error) -> bool {
    if e.downcast_ref::<Usage>().is_some() {
        return true;
    }
    if let Some(s) = e.downcast_ref::<ScenarioError>() {
        return s.is_bad_input();
    }
    if let Some(t) = e.downcast_ref::<tuning::TuneError>() {
        return t.is_bad_input();
    }
    if let Some(f) = e.downcast_ref::<feasibility::FeasibilityError>() {
        return f.is_bad_input();
    }
    e.downcast_ref::<MonteCarloError>()
        .is_some_and(MonteCarloError::is_bad_input)
}

/// The message of `e`: the workspace's errors already name their cause;
/// others get their chain of context.
fn message(e: &anyhow::Error) -> String {
    if e.downcast_ref::<ScenarioError>().is_some()
        || e.downcast_ref::<MonteCarloError>().is_some()
        || e.downcast_ref::<tuning::TuneError>().is_some()
        || e.downcast_ref::<feasibility::FeasibilityError>().is_some()
        || e.downcast_ref::<Usage>().is_some()
    {
        e.to_string()
    } else {
        format!("{e:#}")
    }
}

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
        /// Output folder (another scenario's run there is replaced only in
        /// the default target/paper, or with --replace).
        #[arg(long, default_value = PAPER_OUT)]
        out: PathBuf,
        /// Replace the outputs of another scenario's run in --out.
        #[arg(long)]
        replace: bool,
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
    /// Monte Carlo batch over the scenario's parameter dispersion (SPEC 5):
    /// every controller on each perturbed airship. Resumable: rerun the same
    /// command after an interruption.
    Montecarlo {
        /// The scenario.
        #[arg(long, default_value = "scenarios/paper.ron")]
        scenario: PathBuf,
        /// Samples of the whole batch (all shards).
        #[arg(long, default_value_t = 256)]
        samples: u64,
        /// Master seed: sample k depends only on (seed, k).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Worker threads (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only the samples k with k % K == I (merge the shards with `merge`).
        #[arg(long, value_name = "I/K")]
        shard: Option<String>,
        /// Output folder.
        #[arg(long, default_value = "target/montecarlo")]
        out: PathBuf,
        /// Largest number of integration steps of one run.
        #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT_MAX_STEPS)]
        max_steps: u64,
        /// Samples up to which every statistic is exact; above, quantiles
        /// (summary, histogram, envelope) come from DDSketches of 1 %
        /// relative accuracy and memory stays flat.
        #[arg(long, value_name = "N", default_value_t = montecarlo::EXACT_UP_TO)]
        exact_up_to: u64,
        /// The per-run table: samples.csv, samples.parquet or both (auto:
        /// CSV up to 100000 samples, Parquet above).
        #[arg(long, value_name = "auto|csv|parquet|both", default_value = "auto")]
        table: TableFormat,
    },
    /// Which t_s the TS-NTSMC can fly on real actuators, verified (SPEC 9.3):
    /// the a-priori answer of `airship-sim feasibility`, then for each t_s a
    /// Monte Carlo batch over the dispersion with the actuators, reporting
    /// P(converged by t_s) with a 95 % Clopper-Pearson interval and the
    /// smallest t_s whose lower bound reaches 1 - eps. Resumable per t_s.
    Verify {
        /// The scenario (with its actuators and dispersion).
        #[arg(long, default_value = "scenarios/actuated.ron")]
        scenario: PathBuf,
        /// The TS-NTSMC (label; default: the scenario's first).
        #[arg(long)]
        controller: Option<String>,
        /// The t_s to fly, s, comma-separated (default: 0.6 to 2 times the
        /// a-priori answer, on its grid).
        #[arg(long, value_delimiter = ',', value_name = "S,S,..")]
        t_s: Vec<f64>,
        /// Tolerated share of airships that miss t_s, in (0, 1).
        #[arg(long, default_value_t = 0.05)]
        eps: f64,
        /// Airships per t_s (at least 72 can verify eps = 0.05: with n
        /// airships and none missing, the 95 % lower bound is 0.025^(1/n)).
        #[arg(long, default_value_t = 100)]
        samples: u64,
        /// Master seed (every t_s flies the same airships).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Worker threads (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Output folder: feasibility.json, verify.json, the figures, one
        /// batch folder per t_s.
        #[arg(long, default_value = "target/verify")]
        out: PathBuf,
        /// The a-priori grid: from, to and count of t_s values, s.
        #[arg(long, default_value_t = 1.0)]
        from_s: f64,
        /// See --from-s.
        #[arg(long, default_value_t = 100.0)]
        to_s: f64,
        /// See --from-s.
        #[arg(long, default_value_t = 100)]
        count: usize,
        /// Largest number of integration steps of one run.
        #[arg(long, value_name = "N", default_value_t = Limits::DEFAULT_MAX_STEPS)]
        max_steps: u64,
    },
    /// Tune a controller's gains over the scenario's dispersion (SPEC 9.4):
    /// every candidate flies the same airships, constraints on Clopper-Pearson
    /// bounds, argmin's Nelder-Mead or particle swarm; the winner is checked
    /// on held-out airships. Every option can instead be written in the
    /// scenario's `tuning:` section (a flag overrides its field). Resumable:
    /// rerun the same command after an interruption.
    Tune {
        /// The scenario.
        #[arg(long, default_value = "scenarios/paper.ron")]
        scenario: PathBuf,
        /// What to tune and under what (each flag overrides its field of
        /// the scenario's `tuning:` section).
        #[command(flatten)]
        args: tuning::TuneArgs,
        /// Worker threads (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Output folder.
        #[arg(long, default_value = "target/tune")]
        out: PathBuf,
    },
    /// Measure throughput: steps/s per controller, the paper comparison's
    /// wall time, and Monte Carlo sample-steps/s; writes a JSON record.
    Bench {
        /// The scenario.
        #[arg(long, default_value = "scenarios/paper.ron")]
        scenario: PathBuf,
        /// Monte Carlo samples (TS-NTSMC t_s = 20 s).
        #[arg(long, default_value_t = 16)]
        samples: u64,
        /// Repeats; the best is kept.
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// The JSON record.
        #[arg(long, default_value = "target/bench/bench.json")]
        out: PathBuf,
    },
    /// Write (and with --submit, submit) the batch as a Slurm job array plus
    /// a merge job that runs when every task succeeded (docs/cluster.md).
    Slurm(slurm::SlurmArgs),
    /// Combine the folders of shards 0/K .. K-1/K of one batch into the files
    /// the unsharded batch writes.
    Merge {
        /// The shard folders, in any order.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// The per-run table, as for `montecarlo`.
        #[arg(long, value_name = "auto|csv|parquet|both", default_value = "auto")]
        table: TableFormat,
    },
    /// Print a batch folder's journal (journal/samples.bin) as JSON lines,
    /// one sample per line, in sample order (floats as exact strings).
    Journal {
        /// The batch folder.
        dir: PathBuf,
    },
}

/// `cargo xtask paper`'s own output folder.
const PAPER_OUT: &str = "target/paper";

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Errors are printed here, without anyhow's backtrace (RUST_BACKTRACE
    // is for panics): a bad input is a message, not a crash.
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            if is_bad_input(&e) {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    // Under `cargo xtask` relative paths are taken from the workspace root,
    // wherever cargo was started; the bare binary (e.g. a Slurm task) keeps
    // its working directory.
    if std::env::var_os("CARGO").is_some() {
        std::env::set_current_dir(workspace_root())?;
    }
    match cli.task {
        Task::Paper {
            scenario,
            out,
            replace,
        } => paper(&scenario, &out, replace || out == Path::new(PAPER_OUT)),
        Task::Kappa {
            scenario,
            target_s,
            bracket,
            tol_s,
        } => kappa(&scenario, target_s, [bracket[0], bracket[1]], tol_s),
        Task::Montecarlo {
            scenario,
            samples,
            seed,
            jobs,
            shard,
            out,
            max_steps,
            exact_up_to,
            table,
        } => {
            let shard = shard.map(|s| s.parse::<Shard>()).transpose()?;
            let cfg = BatchConfig {
                samples,
                seed,
                jobs,
                shard,
                out,
                progress: Progress::Auto,
                isa: closed_loop::Isa::detect(),
                max_steps,
                stop_after: None,
                hold_first_group: None,
                exact_up_to,
                table,
            };
            montecarlo(&scenario, &cfg)
        }
        Task::Verify {
            scenario,
            controller,
            t_s,
            eps,
            samples,
            seed,
            jobs,
            out,
            from_s,
            to_s,
            count,
            max_steps,
        } => {
            let cfg = BatchConfig {
                samples,
                seed,
                jobs,
                shard: None,
                out,
                progress: Progress::Auto,
                isa: closed_loop::Isa::detect(),
                max_steps,
                stop_after: None,
                hold_first_group: None,
                exact_up_to: montecarlo::EXACT_UP_TO,
                table: TableFormat::Auto,
            };
            verify(&scenario, controller, t_s, eps, [from_s, to_s], count, &cfg)
        }
        Task::Tune {
            scenario,
            args,
            jobs,
            out,
        } => tune(&scenario, &args, jobs, out),
        Task::Merge { dirs, out, table } => merge(&dirs, &out, table),
        Task::Journal { dir } => journal(&dir),
        Task::Slurm(args) => slurm::run(&args, &workspace_root()),
        Task::Bench {
            scenario,
            samples,
            repeats,
            out,
        } => bench::run(&scenario, samples, repeats, &out),
    }
}

/// Peak resident memory of this process, from `/proc/self/status` (Linux).
fn peak_rss() -> Option<String> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(format!("{:.1} MB", kb / 1024.0))
}

fn verify(
    scenario_file: &Path,
    controller: Option<String>,
    t_s: Vec<f64>,
    eps: f64,
    [from_s, to_s]: [f64; 2],
    count: usize,
    cfg: &BatchConfig,
) -> Result<()> {
    use feasibility::{FeasibilityOptions, VerifyOptions, write_feasibility, write_verification};
    // The batches keep no trace: check the scenario as they will.
    let limits = Limits {
        max_steps: cfg.max_steps,
        max_trace_rows: None,
    };
    let scenario = Scenario::load_with(scenario_file, &limits)?;
    let prepared = scenario.prepare_with(&limits)?;
    let opts = FeasibilityOptions {
        t_s: FeasibilityOptions::grid(from_s, to_s, count),
        step_s: 0.01,
        controller: controller.clone(),
    };
    let f = feasibility::feasibility(&scenario, &prepared, &opts)?;
    println!("a priori: {}", f.verdict);
    let t_s = if t_s.is_empty() { f.verify_grid() } else { t_s };
    let v = feasibility::verify(
        &scenario,
        &VerifyOptions {
            controller: Some(f.controller.clone()),
            t_s,
            eps,
        },
        cfg,
        Some(&f),
    )?;
    // Written once the verification's arguments passed (it checks them
    // before anything runs or is written).
    write_verification(&cfg.out, &v, Some(&f))?;
    write_feasibility(&f, &cfg.out, true)?;
    println!(
        "{:>8}  {:>10}  {:>7}  {:>17}  {:>8}  {:>8}",
        "t_s (s)", "converged", "p", "95 % interval", "verified", "a priori"
    );
    for c in &v.cases {
        println!(
            "{:>8}  {:>10}  {:>7.3}  {:>17}  {:>8}  {:>8}",
            c.t_s,
            format!("{}/{}", c.converged_by_t_s, c.samples),
            c.p_hat,
            format!("[{:.3}, {:.3}]", c.lower, c.upper),
            if c.verified { "yes" } else { "no" },
            match c.a_priori_worst {
                Some(true) => "feasible",
                Some(false) => "no",
                None => "-",
            }
        );
    }
    println!("{}", v.verdict);
    println!(
        "wrote feasibility.json, verify.json and the figures under {}",
        cfg.out.display()
    );
    Ok(())
}

fn tune(
    scenario_file: &Path,
    args: &tuning::TuneArgs,
    jobs: Option<usize>,
    out: PathBuf,
) -> Result<()> {
    let file = tuning::TuningFile::load(scenario_file)?;
    let (spec, t_end_s) = file.spec(args)?;
    let scenario = file.scenario;
    let start = std::time::Instant::now();
    let cfg = tuning::TuneConfig {
        spec,
        jobs,
        out,
        stop_after: None,
        progress: true,
        t_end_s,
    };
    let run = tuning::tune(&scenario, &cfg)?;
    let wall = start.elapsed().as_secs_f64();
    let r = &run.report;
    let row = |name: &str, e: &tuning::eval::Evaluation| {
        println!(
            "{name:<28} {:>14.6} {:>12} {:>10.3} {:>14}",
            e.statistic,
            format!("{}/{}", e.diverged, e.samples),
            e.diverged_upper,
            e.converged_by_t_s_lower
                .map_or("-".to_string(), |l| format!("{l:.3}"))
        );
    };
    println!(
        "{:<28} {:>14} {:>12} {:>10} {:>14}",
        "", r.objective, "diverged", "P(div) ub", "P(by t_s) lb"
    );
    row("own gains, in-sample", &r.before_in_sample);
    row("own gains, held out", &r.before_held_out);
    if let (Some(i), Some(w)) = (r.best, &r.winner_held_out) {
        row("tuned, in-sample", &r.candidates[i].in_sample);
        row("tuned, held out", w);
        println!("tuned gains: {:?}", r.candidates[i].params);
    }
    println!("{}", r.verdict);
    println!(
        "{} candidates ({} flown now) in {:.1} s wall: {:.1} candidates per minute; wrote {} files under {}",
        r.candidates.len(),
        run.computed,
        wall,
        run.computed as f64 / (wall / 60.0).max(1e-9),
        run.files.len(),
        cfg.out.display()
    );
    Ok(())
}

fn montecarlo(scenario_file: &Path, cfg: &BatchConfig) -> Result<()> {
    // The engine's messages name the file, shard or sample; print them alone.
    let r = montecarlo::run_batch_file(scenario_file, cfg)?;
    let summary = r.summary.context("the batch is incomplete")?;
    print!("{}", montecarlo::batch_table(&summary));
    println!(
        "{} samples ({} computed, {} from the journal) in {:.1} s wall: {:.2} samples/s computed; peak RSS {}",
        r.samples_in_shard,
        r.computed,
        r.reused,
        r.wall_s,
        r.computed as f64 / r.wall_s.max(1e-9),
        peak_rss().unwrap_or_else(|| "unknown".into())
    );
    let (csv, parquet) = cfg.table.files(cfg.samples);
    let table = match (csv, parquet) {
        (true, true) => "samples.csv, samples.parquet",
        (false, true) => "samples.parquet",
        _ => "samples.csv",
    };
    println!("{table}, summary.json and figures in {}", r.dir.display());
    Ok(())
}

/// `cargo xtask journal DIR`: the journal as JSON lines on stdout. A
/// closed pipe (`| head`) ends it quietly.
fn journal(dir: &Path) -> Result<()> {
    use std::io::Write;
    let manifest = montecarlo::journal::read_manifest(dir)?.with_context(|| {
        format!(
            "{} holds no batch (no journal/manifest.json)",
            dir.display()
        )
    })?;
    let mut reader =
        montecarlo::journal::JournalReader::open(dir, manifest.samples, manifest.shard_or_whole())?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let quiet_on_pipe = |e: std::io::Error| -> Result<()> {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            Ok(())
        } else {
            Err(e.into())
        }
    };
    for rec in reader.by_ref() {
        let line = serde_json::to_string(&rec?)?;
        if let Err(e) = writeln!(out, "{line}") {
            return quiet_on_pipe(e);
        }
    }
    out.flush().or_else(quiet_on_pipe)?;
    let scan = reader.into_scan();
    if scan.torn {
        eprintln!(
            "note: the journal ends in a torn frame after its {} records ({} bytes): a resume cuts it",
            scan.done, scan.valid_len
        );
    }
    match montecarlo::journal::read_checkpoint(dir)? {
        Some(c) if c.done < scan.done => eprintln!(
            "note: journal/state.ron covers the first {} records: a resume cuts the {} after them and flies them again",
            c.done,
            scan.done - c.done
        ),
        _ => {}
    }
    Ok(())
}

fn merge(dirs: &[PathBuf], out: &Path, table: TableFormat) -> Result<()> {
    let m = montecarlo::merge(dirs, out, Progress::Auto, table)?;
    print!("{}", montecarlo::batch_table(&m.summary));
    println!("{} files in {}", m.files.len(), m.dir.display());
    Ok(())
}

fn paper(scenario_file: &Path, out: &Path, replace: bool) -> Result<()> {
    let scenario = Scenario::load(scenario_file)?;
    let prepared = scenario.prepare()?;
    let opts = WriteOptions {
        figures: true,
        replace,
        progress: Some(std::time::Duration::from_secs(10)),
    };
    let c = run_and_write(&scenario, scenario_file, &prepared, out, &opts)?;
    print!("{}", output::comparison_table(&c.summary.runs));
    println!(
        "{} runs of {} s in {:.3} s wall; figures and traces in {}",
        c.summary.runs.len(),
        c.summary.t_end_s,
        c.summary.wall_s,
        out.display()
    );
    Ok(())
}

fn kappa(
    scenario_file: &Path,
    target_s: f64,
    [mut lo, mut hi]: [f64; 2],
    tol_s: f64,
) -> Result<()> {
    let mut scenario = Scenario::load(scenario_file)?;
    let index = scenario
        .controllers
        .iter()
        .position(|c| matches!(c.law, ControllerConfig::Ntsmc(_)))
        .ok_or_else(|| {
            Usage(format!(
                "{}: the scenario has no Ntsmc controller to tune",
                scenario_file.display()
            ))
        })?;
    let mut time_at = |kappa: f64| -> Result<Option<f64>> {
        if let ControllerConfig::Ntsmc(p) = &mut scenario.controllers[index].law {
            p.kappa = kappa;
        }
        let prepared = scenario.prepare()?;
        let run = closed_loop::fly_one(
            &prepared.flight(),
            &prepared.controllers[index],
            &prepared.sample(),
            &mut (),
        );
        let t = run.metrics.convergence_time_s;
        println!(
            "kappa = {kappa:.6}: convergence {}",
            t.map_or("never".into(), |t| format!("{t:.3} s"))
        );
        Ok(t)
    };
    // A larger kappa converges sooner: t(lo) > target > t(hi).
    let t_lo = time_at(lo)?.unwrap_or(f64::INFINITY);
    let t_hi = time_at(hi)?.unwrap_or(f64::INFINITY);
    if !(t_lo > target_s && t_hi < target_s) {
        bail!(
            "the bracket [{lo}, {hi}] gives {t_lo} s and {t_hi} s, which do not straddle {target_s} s"
        );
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
