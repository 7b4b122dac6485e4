//! `cargo xtask slurm`: the Monte Carlo batch as a Slurm job array.
//!
//! It writes `RUN/submit.sh`, two `sbatch` calls on the scripts in
//! `scripts/slurm/` with every value filled in: a job array whose task `I`
//! runs shard `I/K` into `RUN/shard-I`, and a merge job that starts only
//! when every task succeeded (`--dependency=afterok`) and writes
//! `RUN/merged/`. With `--submit` it runs them; with `--wait` it also waits
//! for the merge and prints the summary table. `RUN/rerun.sh I [J ...]`
//! reruns failed or cancelled tasks alone (a shard resumes from its
//! journal). See `docs/cluster.md`.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use clap::Args;

/// Arguments of `cargo xtask slurm`.
#[derive(Args, Debug)]
pub struct SlurmArgs {
    /// Samples of the whole batch.
    #[arg(long)]
    samples: u64,
    /// Array tasks K (= shards): task I runs the samples k with k % K == I.
    #[arg(long)]
    array: u64,
    /// Master seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The scenario (made absolute: the compute nodes must see it).
    #[arg(long, default_value = "scenarios/paper.ron")]
    scenario: PathBuf,
    /// The batch folder (made absolute: on a file system the nodes share).
    #[arg(long, default_value = "target/slurm-run")]
    out: PathBuf,
    /// CPUs per array task (the shard's worker threads).
    #[arg(long, default_value_t = 1)]
    cpus_per_task: u32,
    /// Time limit per array task (sbatch --time).
    #[arg(long, default_value = "02:00:00")]
    time: String,
    /// Memory per array task (sbatch --mem).
    #[arg(long, default_value = "1G")]
    mem: String,
    /// Partition (sbatch --partition), if not the cluster's default.
    #[arg(long)]
    partition: Option<String>,
    /// Submit the array and the merge job now.
    #[arg(long)]
    submit: bool,
    /// With --submit: wait for the merge job and print the summary.
    #[arg(long, requires = "submit")]
    wait: bool,
}

fn absolute(p: &Path) -> Result<PathBuf> {
    Ok(if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir()?.join(p)
    })
}

/// Single-quotes a word for bash.
fn sh(word: &str) -> String {
    format!("'{}'", word.replace('\'', r"'\''"))
}

fn export_value(name: &str, value: &str) -> Result<String> {
    // sbatch --export splits on commas.
    if value.contains(',') {
        bail!(crate::Usage(format!(
            "{name} = {value:?} contains a comma, which sbatch --export cannot pass"
        )));
    }
    Ok(format!("{name}={value}"))
}

/// The two sbatch command lines (without the dependency of the second).
struct Plan {
    array: Vec<String>,
    merge: Vec<String>,
    rerun: Vec<String>,
}

fn plan(a: &SlurmArgs, root: &Path) -> Result<(PathBuf, Plan)> {
    if a.samples == 0 {
        bail!(crate::Usage("--samples must be at least 1".into()));
    }
    if a.array == 0 || a.array > a.samples {
        bail!(crate::Usage(format!(
            "--array {} must be between 1 and --samples {}",
            a.array, a.samples
        )));
    }
    if a.cpus_per_task == 0 {
        bail!(crate::Usage("--cpus-per-task must be at least 1".into()));
    }
    let scenario = absolute(&a.scenario)?;
    if !scenario.is_file() {
        bail!(crate::Usage(format!(
            "scenario {} not found",
            scenario.display()
        )));
    }
    // Validate it now rather than in K failed tasks.
    // As a batch checks it: no trace is kept, so no trace limit applies.
    sim_runner::Scenario::load_with(&scenario, &sim_runner::Limits::default().without_trace())?;
    let run = absolute(&a.out)?;
    if run.display().to_string().contains('%') {
        bail!(crate::Usage(format!(
            "--out {} contains `%`, which sbatch expands in --output file names",
            run.display()
        )));
    }
    let xtask = std::env::current_exe().context("locating the xtask binary")?;
    let scripts = root
        .canonicalize()
        .unwrap_or_else(|_| root.to_path_buf())
        .join("scripts/slurm");
    let env = [
        export_value("RUN", &run.display().to_string())?,
        export_value("SHARDS", &a.array.to_string())?,
        export_value("SAMPLES", &a.samples.to_string())?,
        export_value("SEED", &a.seed.to_string())?,
        export_value("SCENARIO", &scenario.display().to_string())?,
        export_value("XTASK", &xtask.display().to_string())?,
    ]
    .join(",");
    let mut common = Vec::new();
    if let Some(p) = &a.partition {
        common.push(format!("--partition={p}"));
    }
    let task_opts = |array: &str| {
        let mut v = vec![
            "sbatch".to_string(),
            "--parsable".to_string(),
            format!("--array={array}"),
            format!("--cpus-per-task={}", a.cpus_per_task),
            format!("--time={}", a.time),
            format!("--mem={}", a.mem),
            format!("--output={}/logs/shard-%a.out", run.display()),
            format!("--export=ALL,{env}"),
        ];
        v.extend(common.iter().cloned());
        v.push(scripts.join("montecarlo.sbatch").display().to_string());
        v
    };
    let array = task_opts(&format!("0-{}", a.array - 1));
    let rerun = task_opts("$tasks");
    let mut merge = vec![
        "sbatch".to_string(),
        "--parsable".to_string(),
        "--kill-on-invalid-dep=yes".to_string(),
        format!("--output={}/logs/merge.out", run.display()),
        format!("--export=ALL,{env}"),
    ];
    merge.extend(common);
    merge.push(scripts.join("merge.sbatch").display().to_string());
    Ok((
        run,
        Plan {
            array,
            merge,
            rerun,
        },
    ))
}

fn job_id(stdout: &[u8]) -> Result<String> {
    // --parsable prints `JOBID` or `JOBID;CLUSTER`.
    let text = String::from_utf8_lossy(stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch printed {text:?}, not a job id");
    }
    Ok(id)
}

fn sbatch(args: &[String]) -> Result<String> {
    let out = Command::new(&args[0])
        .args(&args[1..])
        .output()
        .with_context(|| {
            format!(
                "running {} (is Slurm installed, and SLURM_CONF set?)",
                args[0]
            )
        })?;
    if !out.status.success() {
        bail!(
            "{} failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    job_id(&out.stdout)
}

/// Writes the scripts and, with `--submit`, submits them.
pub fn run(a: &SlurmArgs, root: &Path) -> Result<()> {
    let (run, plan) = plan(a, root)?;
    std::fs::create_dir_all(run.join("logs"))
        .with_context(|| format!("creating {}", run.display()))?;
    // Single-quote every word but the task list of rerun.sh, which bash expands.
    let quote = |v: &[String]| {
        v.iter()
            .map(|w| {
                if w.contains("$tasks") {
                    format!("\"{w}\"")
                } else {
                    sh(w)
                }
            })
            .collect::<Vec<_>>()
            .join(" ")
    };
    let submit = format!(
        "#!/usr/bin/env bash\n\
         # Written by `cargo xtask slurm`: {} samples in {} array tasks, seed {}.\n\
         set -euo pipefail\n\
         array=$({})\n\
         array=${{array%%;*}}  # --parsable may print JOBID;CLUSTER\n\
         merge=$({} --dependency=afterok:\"$array\" {})\n\
         echo \"array job $array, merge job $merge; outputs in {}\"\n",
        a.samples,
        a.array,
        a.seed,
        quote(&plan.array),
        quote(&plan.merge[..plan.merge.len() - 1]),
        sh(plan.merge.last().expect("the script")),
        run.display()
    );
    let rerun = format!(
        "#!/usr/bin/env bash\n\
         # Reruns array tasks alone, e.g. `rerun.sh 3 7`; each resumes its shard's\n\
         # journal. Then merge: {} merge {}/shard-* --out {}/merged\n\
         set -euo pipefail\n\
         [ $# -ge 1 ] || {{ echo \"usage: $0 TASK [TASK ...]\" >&2; exit 2; }}\n\
         tasks=$(IFS=,; echo \"$*\")\n\
         {}\n",
        std::env::current_exe()?.display(),
        run.display(),
        run.display(),
        quote(&plan.rerun)
    );
    for (name, text) in [("submit.sh", submit), ("rerun.sh", rerun)] {
        let path = run.join(name);
        sim_runner::output::write_atomic(&path, text.as_bytes())?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))?;
        }
    }
    println!("wrote {}/submit.sh and rerun.sh", run.display());
    if !a.submit {
        println!("submit with: {}/submit.sh", run.display());
        return Ok(());
    }
    let array = sbatch(&plan.array)?;
    let mut merge_cmd = plan.merge.clone();
    let script = merge_cmd.pop().expect("the script");
    merge_cmd.push(format!("--dependency=afterok:{array}"));
    if a.wait {
        merge_cmd.push("--wait".into());
    }
    merge_cmd.push(script);
    println!("submitted array job {array} ({} tasks)", a.array);
    let merge = sbatch(&merge_cmd);
    if a.wait {
        let summary = run.join("merged/summary.json");
        let merge = merge.with_context(|| {
            format!(
                "the merge job failed; see {}/logs/ (rerun failed tasks with {}/rerun.sh)",
                run.display(),
                run.display()
            )
        })?;
        if !summary.is_file() {
            bail!(
                "merge job {merge} finished but {} is missing",
                summary.display()
            );
        }
        println!("merge job {merge} done: {}", run.join("merged").display());
    } else {
        println!("submitted merge job {} (after array job {array})", merge?);
    }
    Ok(())
}
