//! The batch tests that need a real full disk: a small tmpfs, mounted for
//! each and unmounted after (also on a panic). Where one cannot be mounted
//! (not root, no `mount`), they are reported as ignored, with `SKIPPED`
//! and the reason on stderr: never counted as passed.

mod common;

use std::process::ExitCode;

use common::{assert_same_files, cfg, short_paper, temp_dir};
use montecarlo::journal::{JournalWriter, read_journal};
use montecarlo::{MonteCarloError, Shard, run_batch_file, run_sample};
use sim_runner::Scenario;
use test_support::{Tmpfs, run_trials};

fn main() -> ExitCode {
    let why = Tmpfs::unavailable(&temp_dir("tmpfs-probe"));
    run_trials(
        &[
            (
                "a_transient_full_disk_never_corrupts_the_journal",
                a_transient_full_disk_never_corrupts_the_journal,
            ),
            (
                "a_batch_on_a_full_disk_resumes_to_the_same_bytes",
                a_batch_on_a_full_disk_resumes_to_the_same_bytes,
            ),
        ],
        why,
    )
}

/// 1: a failed append must not leave a fragment for a later record to
/// follow. The disk fills mid-record, space comes back (another process
/// frees it), and a second worker appends: before the fix that record
/// landed after the fragment and every later resume failed with
/// `samples.jsonl:N: unreadable sample record` (the journal was JSON lines
/// then; it is the same with frames).
fn a_transient_full_disk_never_corrupts_the_journal() {
    let root = temp_dir("enospc-writer");
    let fs = Tmpfs::mount(&root.join("fs"), "64k");
    let mut scenario = Scenario::paper();
    scenario.sim.t_end_s = 0.5;
    let prepared = scenario.prepare().unwrap();
    let record = run_sample(&scenario, &prepared, 1, 0).unwrap();
    let dir = fs.dir().join("batch");
    std::fs::create_dir_all(dir.join("journal")).unwrap();
    let mut w = JournalWriter::open(&dir, 0, 0, 0).unwrap();
    let mut written = Vec::new();
    let mut k = 0;
    let failure = loop {
        let rec = montecarlo::SampleRecord {
            sample: k,
            ..record.clone()
        };
        match w.append(&rec) {
            Ok(()) => written.push(k),
            Err(e) => break e,
        }
        k += 1;
        assert!(k < 10_000, "the 64k disk never filled");
    };
    assert!(
        matches!(
            failure,
            MonteCarloError::JournalWrite {
                rolled_back: true,
                ..
            }
        ),
        "{failure}"
    );
    let msg = failure.to_string();
    assert!(
        msg.contains("No space left") && msg.contains("rerun"),
        "{msg}"
    );
    // Space is back, and another worker has a record to append.
    fs.resize("4m");
    let late = montecarlo::SampleRecord {
        sample: k + 1,
        ..record.clone()
    };
    let refused = w.append(&late);
    assert!(
        matches!(refused, Err(MonteCarloError::JournalStopped { .. })),
        "a writer that failed once appends nothing more"
    );
    drop(w);
    let mut read = Vec::new();
    let scan = read_journal(&dir, u64::MAX, Shard::WHOLE, |r| read.push(r.sample)).unwrap();
    assert!(!scan.torn, "the partial record was cut at once");
    assert_eq!(read, written);
}

/// 1: the same through a whole batch on a full disk: the error says what
/// happened and what to do, the journal is resumable, and once space is
/// back the rerun gives the bytes of an uninterrupted batch (it keeps what
/// the last checkpoint that fitted on the disk covers, and flies the rest).
fn a_batch_on_a_full_disk_resumes_to_the_same_bytes() {
    let root = temp_dir("enospc-batch");
    let scenario = short_paper(&root, 2.0);
    let n = 200;
    run_batch_file(&scenario, &cfg(&root.join("straight"), n, 2)).unwrap();
    let fs = Tmpfs::mount(&root.join("fs"), "96k");
    let dir = fs.dir().join("b");
    let e = run_batch_file(&scenario, &cfg(&dir, n, 2)).unwrap_err();
    assert!(
        matches!(e, MonteCarloError::JournalWrite { .. }),
        "expected a journal write failure, got {e}"
    );
    let scan = read_journal(&dir, n, Shard::WHOLE, |_| {}).unwrap();
    let len = std::fs::metadata(dir.join("journal/samples.bin"))
        .unwrap()
        .len();
    assert!(!scan.torn && scan.valid_len == len, "a fragment was left");
    fs.resize("16m");
    let covered = montecarlo::journal::read_checkpoint(&dir)
        .unwrap()
        .map_or(0, |c| c.done);
    let r = run_batch_file(&scenario, &cfg(&dir, n, 2)).unwrap();
    assert!(r.complete && r.reused == covered, "{r:?}");
    assert_same_files(&root.join("straight"), &dir);
}
