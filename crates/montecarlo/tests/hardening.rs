//! Issue 11: batches against a full disk, huge arguments, leftovers and
//! path spellings. Each test reproduces a defect that was seen (its number
//! in the issue in the doc comment).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use montecarlo::{BatchConfig, MAX_JOBS, MonteCarloError, Shard, run_batch_file};
use sim_runner::Scenario;

use super::{FINAL_FILES, assert_same_files, cfg, short_paper, temp_dir};

/// 2: a huge `--samples` walks its index range against the journal
/// instead of listing the missing samples (1e12 aborted with "memory
/// allocation of 4294967296 bytes failed" and left a manifest that refused
/// a sane rerun). A folder holding only another batch's manifest is taken
/// over; one holding its samples is not.
#[test]
fn a_huge_batch_walks_its_range() {
    let root = temp_dir("huge");
    let scenario = short_paper(&root, 0.2);
    let dir = root.join("b");
    let mut c = cfg(&dir, 1_000_000_000_000, 2);
    c.stop_after = Some(0);
    let start = Instant::now();
    let r = run_batch_file(&scenario, &c).unwrap();
    assert_eq!((r.computed, r.complete), (0, false));
    assert!(start.elapsed() < Duration::from_secs(5));
    // Nothing recorded: a sane batch takes the folder over.
    let sane = run_batch_file(&scenario, &cfg(&dir, 4, 2)).unwrap();
    assert!(sane.complete);
    // With samples recorded, a different batch is refused.
    c.out = root.join("c");
    c.stop_after = Some(3);
    let r = run_batch_file(&scenario, &c).unwrap();
    assert_eq!((r.computed, r.samples_in_shard), (3, 1_000_000_000_000));
    let e = run_batch_file(&scenario, &cfg(&c.out, 4, 2)).unwrap_err();
    assert!(
        e.to_string()
            .contains("samples: 1000000000000 in the folder"),
        "{e}"
    );
}

/// 2: merging incomplete shards of a huge batch names what is missing
/// without listing it (a list of every missing sample aborted on memory).
#[test]
fn merging_incomplete_shards_of_a_huge_batch_reports_them() {
    let root = temp_dir("huge-merge");
    let scenario = short_paper(&root, 0.2);
    let n = 1_000_000_000_000;
    let dirs: Vec<PathBuf> = (0..2).map(|i| root.join(format!("s{i}"))).collect();
    for (i, d) in dirs.iter().enumerate() {
        let mut c = cfg(d, n, 2).shard(Shard::new(i as u64, 2).unwrap());
        c.stop_after = Some(2);
        run_batch_file(&scenario, &c).unwrap();
    }
    let start = Instant::now();
    let e = montecarlo::merge(
        &dirs,
        &root.join("m"),
        montecarlo::Progress::Off,
        montecarlo::TableFormat::Auto,
    )
    .unwrap_err()
    .to_string();
    assert!(start.elapsed() < Duration::from_secs(5));
    assert!(
        e.contains("lacks 499999999998 samples") && e.contains("and 499999999988 more"),
        "{e}"
    );
    // A shard set missing most of its shards is named briefly too.
    let mut c = cfg(&root.join("t0"), 1000, 1).shard(Shard::new(0, 1000).unwrap());
    c.stop_after = None;
    run_batch_file(&scenario, &c).unwrap();
    let e = montecarlo::merge(
        &[root.join("t0")],
        &root.join("m2"),
        montecarlo::Progress::Off,
        montecarlo::TableFormat::Auto,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("and 989 more are missing"), "{e}");
}

/// 2: a folder whose journal was deleted but whose final files remain is
/// not taken over by another batch (its results would be overwritten).
#[test]
fn a_finished_batch_without_its_journal_is_not_taken_over() {
    let root = temp_dir("no-journal");
    let scenario = short_paper(&root, 0.2);
    let dir = root.join("b");
    run_batch_file(&scenario, &cfg(&dir, 3, 1)).unwrap();
    std::fs::remove_file(dir.join("journal/samples.bin")).unwrap();
    let before = std::fs::read(dir.join("summary.json")).unwrap();
    let e = run_batch_file(&scenario, &cfg(&dir, 4, 1)).unwrap_err();
    assert!(matches!(e, MonteCarloError::BatchMismatch { .. }), "{e}");
    assert_eq!(std::fs::read(dir.join("summary.json")).unwrap(), before);
}

/// 2: `--jobs 100000` is refused at once (it spent 15 s starting threads),
/// before the folder is created.
#[test]
fn absurd_jobs_are_refused_before_anything_is_written() {
    let root = temp_dir("jobs");
    let scenario = short_paper(&root, 0.2);
    let dir = root.join("b");
    let start = Instant::now();
    let e = run_batch_file(&scenario, &cfg(&dir, 4, 100_000)).unwrap_err();
    assert!(start.elapsed() < Duration::from_secs(1));
    assert!(
        e.to_string().contains("--jobs 100000") && e.to_string().contains(&MAX_JOBS.to_string()),
        "{e}"
    );
    assert!(!dir.exists());
    // A horizon past the step limit: refused before anything is written too.
    let mut c = cfg(&dir, 4, 2);
    c.max_steps = 100;
    let e = run_batch_file(&scenario, &c).unwrap_err();
    assert!(e.to_string().contains("limited to 100 steps"), "{e}");
    assert!(!dir.exists());
}

/// 6: the temporaries of a write killed before its rename are removed by
/// the next run and by a merge (`.samples.csv.tmp-PID` stayed forever).
#[test]
fn leftover_temporaries_are_removed() {
    let root = temp_dir("leftovers");
    let scenario = short_paper(&root, 0.5);
    let dir = root.join("b");
    run_batch_file(&scenario, &cfg(&dir, 2, 1)).unwrap();
    let stale = [
        dir.join(".samples.csv.tmp-4000000"),
        dir.join(".summary.json.tmp-12"),
        dir.join("journal/.manifest.json.tmp-99"),
    ];
    for f in &stale {
        std::fs::write(f, "half written").unwrap();
    }
    let keep = dir.join("notes.tmp-1");
    std::fs::write(&keep, "a user's file").unwrap();
    run_batch_file(&scenario, &cfg(&dir, 2, 1)).unwrap();
    for f in &stale {
        assert!(!f.exists(), "{} is left", f.display());
    }
    assert!(keep.exists(), "only our own temporaries are removed");

    let merged = root.join("merged");
    std::fs::create_dir_all(merged.join("journal")).unwrap();
    let t = merged.join(".samples.csv.tmp-4000001");
    std::fs::write(&t, "x").unwrap();
    montecarlo::merge(
        std::slice::from_ref(&dir),
        &merged,
        montecarlo::Progress::Off,
        montecarlo::TableFormat::Auto,
    )
    .unwrap();
    assert!(!t.exists());
    assert_same_files(&dir, &merged);
}

/// 7: the same batch gives the same bytes whatever the spelling of the
/// scenario's path (summary.json recorded it as typed); the summary and the
/// manifest say which code computed it, and a journal of another code
/// version is not resumed.
#[test]
fn the_batch_identity_is_its_content_and_code() {
    let root = temp_dir("identity");
    let scenario = short_paper(&root, 0.5);
    std::fs::create_dir_all(root.join("sub")).unwrap();
    let spelled = root.join("sub/../.").join("scenario.ron");
    run_batch_file(&scenario, &cfg(&root.join("a"), 3, 2)).unwrap();
    run_batch_file(&spelled, &cfg(&root.join("b"), 3, 2)).unwrap();
    assert_same_files(&root.join("a"), &root.join("b"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("a/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["code_version"], sim_runner::CODE_VERSION);
    assert!(summary.get("scenario_file").is_none());
    assert_eq!(
        summary["scenario_hash"],
        Scenario::load(&scenario).unwrap().hash()
    );

    // A journal left by another build is refused, naming the versions.
    let dir = root.join("c");
    let mut c = cfg(&dir, 3, 2);
    c.stop_after = Some(1);
    run_batch_file(&scenario, &c).unwrap();
    let m = dir.join("journal/manifest.json");
    let text = std::fs::read_to_string(&m).unwrap();
    let other = text.replace(sim_runner::CODE_VERSION, "airship-smc 0.0.9 (0123456789ab)");
    assert_ne!(other, text);
    std::fs::write(&m, other).unwrap();
    let e = run_batch_file(&scenario, &cfg(&dir, 3, 2)).unwrap_err();
    assert!(e.to_string().contains("0.0.9 (0123456789ab)"), "{e}");
    for f in FINAL_FILES {
        assert!(!dir.join(f).exists());
    }
}

/// `BatchConfig::new`'s documented defaults include the step limit.
#[test]
fn the_default_step_limit_is_the_runner_s() {
    assert_eq!(
        BatchConfig::new("x").max_steps,
        sim_runner::Limits::DEFAULT_MAX_STEPS
    );
}
