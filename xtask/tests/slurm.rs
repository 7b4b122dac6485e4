//! Issue 6: a real one-node Slurm cluster runs a sharded batch as a job
//! array plus a dependent merge job, and the merged files equal a
//! single-machine run byte for byte.
//!
//! The test brings the cluster up itself from Debian's packages
//! (`scripts/slurm/install.sh`, `scripts/slurm/cluster.sh`) and stops it at
//! the end, whatever happens. Installing packages and starting daemons
//! changes the machine, so it runs only when asked: `.ci/run` sets
//! `AIRSHIP_SMC_SYSTEM_TESTS=1`; elsewhere it is reported as ignored, with
//! SKIPPED and how to enable it. Asked, it is still ignored (with the
//! reason) where the packages cannot be installed or Slurm cannot start
//! (not root, no registry): the cluster is brought up before the trial, so
//! that the harness knows.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap()
}

fn script(name: &str, args: &[&str]) -> Output {
    Command::new("bash")
        .arg(root().join("scripts/slurm").join(name))
        .args(args)
        .output()
        .expect("bash runs")
}

/// Stops the cluster when dropped, also on a panic.
struct Cluster {
    state: PathBuf,
    conf: String,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = script("cluster.sh", &["stop", self.state.to_str().unwrap()]);
    }
}

fn xtask(args: &[&str], conf: &str, limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .env("SLURM_CONF", conf)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "xtask {args:?} ran over {limit:?}\n{}\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn ok(out: &Output, what: &str) -> String {
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{what} failed:\n{text}");
    text
}

/// Set to `1` to let tests install packages and start system services.
const SYSTEM_TESTS_ENV: &str = "AIRSHIP_SMC_SYSTEM_TESTS";

/// The one-node cluster, up; or why it cannot be brought up here.
fn start_cluster() -> Result<Cluster, String> {
    if std::env::var(SYSTEM_TESTS_ENV).as_deref() != Ok("1") {
        return Err(format!(
            "installs and starts Slurm and munge daemons; run with {SYSTEM_TESTS_ENV}=1 to allow it (.ci/run does)"
        ));
    }
    let uid = Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    if uid != "0" {
        return Err("needs root to install and run Slurm's daemons".into());
    }
    let install = script("install.sh", &[]);
    match install.status.code() {
        Some(0) => {}
        Some(3) => {
            return Err(format!(
                "Slurm's packages cannot be installed here: {}",
                String::from_utf8_lossy(&install.stderr).trim()
            ));
        }
        _ => panic!(
            "scripts/slurm/install.sh failed: {}",
            String::from_utf8_lossy(&install.stderr)
        ),
    }
    let state = root().join("target/slurm-test-cluster");
    let started = script("cluster.sh", &["start", state.to_str().unwrap()]);
    match started.status.code() {
        Some(0) => {}
        Some(3) => {
            return Err(format!(
                "Slurm cannot start here: {}",
                String::from_utf8_lossy(&started.stderr).trim()
            ));
        }
        _ => {
            let _ = script("cluster.sh", &["stop", state.to_str().unwrap()]);
            panic!(
                "the one-node cluster did not come up:\n{}\n{}",
                String::from_utf8_lossy(&started.stdout),
                String::from_utf8_lossy(&started.stderr)
            );
        }
    }
    Ok(Cluster {
        conf: state.join("slurm.conf").display().to_string(),
        state,
    })
}

fn main() -> std::process::ExitCode {
    let start = Instant::now();
    let cluster = if test_support::listing() {
        Err("listing only".to_string())
    } else {
        start_cluster()
    };
    let skip = cluster.as_ref().err().cloned();
    test_support::run_trial(
        "slurm_array_batch_equals_a_single_machine_run",
        skip,
        move || {
            if let Ok(cluster) = cluster {
                slurm_array_batch_equals_a_single_machine_run(cluster, start);
            }
        },
    )
}

fn slurm_array_batch_equals_a_single_machine_run(cluster: Cluster, start: Instant) {
    let work = root().join("target/slurm-test-run");
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).unwrap();
    // The paper scenario, cut to the two TS-NTSMC laws over 35 s.
    let text = std::fs::read_to_string(root().join("scenarios/paper.ron")).unwrap();
    let i = text
        .find("        (\n            label: \"ntsmc\"")
        .unwrap();
    let j = text
        .find("        (\n            label: \"ts-ntsmc-20\"")
        .unwrap();
    let short = format!("{}{}", &text[..i], &text[j..]).replace("t_end_s: 400.0", "t_end_s: 35.0");
    let scenario = work.join("short.ron");
    std::fs::write(&scenario, short).unwrap();
    let scenario = scenario.display().to_string();
    let run = work.join("cluster");
    let run_s = run.display().to_string();
    let conf = cluster.conf.clone();

    let out = xtask(
        &[
            "slurm",
            "--samples",
            "16",
            "--array",
            "4",
            "--scenario",
            &scenario,
            "--out",
            &run_s,
            "--time",
            "00:05:00",
            "--submit",
            "--wait",
        ],
        &conf,
        Duration::from_secs(300),
    );
    ok(&out, "xtask slurm --submit --wait");
    for k in 0..4 {
        assert!(
            run.join(format!("shard-{k}/summary.json")).is_file(),
            "shard {k} did not finish"
        );
    }

    let single = work.join("single");
    let out = xtask(
        &[
            "montecarlo",
            "--samples",
            "16",
            "--scenario",
            &scenario,
            "--out",
            single.to_str().unwrap(),
            "--jobs",
            "2",
        ],
        &conf,
        Duration::from_secs(300),
    );
    ok(&out, "xtask montecarlo");
    for f in [
        "samples.csv",
        "summary.json",
        "error_envelope.svg",
        "convergence_histogram.svg",
    ] {
        let a = std::fs::read(single.join(f)).unwrap();
        let b = std::fs::read(run.join("merged").join(f)).unwrap();
        assert!(a == b, "merged {f} differs from the single-machine run");
    }

    // A lost task: the merge refuses to run and names it; rerun alone, it
    // completes the set and the merge gives the same bytes again.
    std::fs::remove_dir_all(run.join("shard-2")).unwrap();
    let shards: Vec<String> = (0..4)
        .map(|k| run.join(format!("shard-{k}")).display().to_string())
        .collect();
    let present: Vec<&str> = [0, 1, 3].iter().map(|&k| shards[k].as_str()).collect();
    let mut args = vec!["merge"];
    args.extend(&present);
    let remerged = work.join("remerged").display().to_string();
    args.extend(["--out", &remerged]);
    let out = xtask(&args, &conf, Duration::from_secs(60));
    let msg = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        !out.status.success(),
        "merge of an incomplete set must refuse"
    );
    assert!(
        msg.contains("2/4") || msg.contains("shard 2"),
        "the refusal names the missing shard: {msg}"
    );
    let rerun = Command::new("bash")
        .arg(run.join("rerun.sh"))
        .arg("2")
        .env("SLURM_CONF", &conf)
        .output()
        .unwrap();
    ok(&rerun, "rerun.sh 2");
    let deadline = Instant::now() + Duration::from_secs(120);
    while !run.join("shard-2/summary.json").is_file() {
        assert!(
            Instant::now() < deadline,
            "the rerun of task 2 did not finish"
        );
        std::thread::sleep(Duration::from_millis(250));
    }
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(String::as_str));
    args.extend(["--out", &remerged]);
    ok(
        &xtask(&args, &conf, Duration::from_secs(60)),
        "merge after the rerun",
    );
    assert_eq!(
        std::fs::read(single.join("samples.csv")).unwrap(),
        std::fs::read(work.join("remerged/samples.csv")).unwrap()
    );
    drop(cluster);
    let _ = writeln!(
        std::io::stderr(),
        "slurm test: {:.1} s including install and cluster start/stop",
        start.elapsed().as_secs_f64()
    );
}
