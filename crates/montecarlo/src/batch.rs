//! Running, resuming and merging batches.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use sim_runner::output::write_atomic;
use sim_runner::{Limits, Scenario};

use crate::accum::Envelope;
use crate::figures::write_figures;
use crate::journal::{
    CHECKPOINT_EVERY_S, Checkpoint, JournalReader, JournalWriter, Manifest, has_records,
    journal_dir, read_checkpoint, read_journal, read_manifest, samples_path, write_checkpoint,
    write_journal, write_manifest,
};
use crate::progress::Reporter;
use crate::report::{BatchAcc, BatchSummary, DivergedRows};
use crate::sample::{SampleRecord, run_samples};
use crate::table::{CsvRows, ParquetRows, TableFormat};
use crate::{BatchConfig, MonteCarloError, Progress, Shard};

/// What [`run_batch`] did.
#[derive(Clone, Debug)]
pub struct BatchReport {
    /// The output folder.
    pub dir: PathBuf,
    /// The shard run (`None`: the whole batch).
    pub shard: Option<Shard>,
    /// Samples this folder is to hold (the shard's share of the batch).
    pub samples_in_shard: u64,
    /// Samples found already in the journal.
    pub reused: u64,
    /// Samples computed by this call.
    pub computed: u64,
    /// Whether every sample of the shard is now in the journal (and the
    /// final files were written).
    pub complete: bool,
    /// Wall-clock time of this call, s (never written to a file).
    pub wall_s: f64,
    /// `summary.json`'s content, when complete.
    pub summary: Option<BatchSummary>,
    /// Files written, when complete.
    pub files: Vec<PathBuf>,
    /// The most records that waited at once for an earlier sample to be
    /// journalled: below [`BatchReport::waiting_cap`] plus one group per
    /// worker, whatever the batch's size.
    pub peak_waiting: usize,
    /// The cap on waiting records (16 per worker and lane) beyond which a
    /// worker whose group is not the next to be written waits.
    pub waiting_cap: usize,
}

/// What [`merge`] did.
#[derive(Clone, Debug)]
pub struct MergeReport {
    /// The output folder.
    pub dir: PathBuf,
    /// `summary.json`'s content.
    pub summary: BatchSummary,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// Loads `scenario_file` and runs the batch ([`run_batch`]).
pub fn run_batch_file(
    scenario_file: &Path,
    cfg: &BatchConfig,
) -> Result<BatchReport, MonteCarloError> {
    cfg.validate()?;
    let scenario = Scenario::load_with(scenario_file, &cfg.limits()).map_err(|source| {
        MonteCarloError::Scenario {
            path: scenario_file.to_path_buf(),
            source: Box::new(source),
        }
    })?;
    run_batch(&scenario, &scenario_file.display().to_string(), cfg)
}

fn scenario_error(file: &str) -> impl FnOnce(sim_runner::ScenarioError) -> MonteCarloError + '_ {
    move |source| MonteCarloError::Scenario {
        path: PathBuf::from(file),
        source: Box::new(source),
    }
}

/// Consecutive samples of `it`, `lanes` at a time: the lock-step groups.
struct Groups<I> {
    it: I,
    lanes: usize,
}

impl<I: Iterator<Item = u64>> Iterator for Groups<I> {
    type Item = Vec<u64>;

    fn next(&mut self) -> Option<Vec<u64>> {
        let group: Vec<u64> = self.it.by_ref().take(self.lanes).collect();
        (!group.is_empty()).then_some(group)
    }
}

/// Removes what a killed writer of `dir` left: the temporaries of atomic
/// writes, in the folder and its journal. The caller holds the folder's lock.
fn remove_leftovers(dir: &Path) -> Result<(), MonteCarloError> {
    for d in [dir.to_path_buf(), journal_dir(dir)] {
        sim_runner::output::remove_stale_temporaries(&d)
            .map_err(|e| MonteCarloError::output(&d, e))?;
    }
    Ok(())
}

/// Runs (or resumes) a batch of `scenario` into `cfg.out`; `scenario_file`
/// is recorded in the manifest (informational).
///
/// Everything is checked before anything is written: the arguments, the
/// scenario (within `cfg.max_steps`), the worker pool. Refuses a folder
/// that holds another batch's samples; a folder holding only another
/// batch's manifest (no sample recorded) is taken over. Computes only the
/// samples missing from the journal, walking the shard's index range
/// against it (nothing of the size of the batch is held in memory),
/// appending each as it finishes; when the shard is complete, writes
/// `samples.csv`, `summary.json` and the figures from the journal. A write
/// that fails (a full disk) is rolled back and stops every worker: the
/// journal stays resumable.
pub fn run_batch(
    scenario: &Scenario,
    scenario_file: &str,
    cfg: &BatchConfig,
) -> Result<BatchReport, MonteCarloError> {
    let start = Instant::now();
    cfg.validate()?;
    let prepared = scenario
        .prepare_with(&cfg.limits())
        .map_err(scenario_error(scenario_file))?;
    let shard = cfg.shard.unwrap_or(Shard::WHOLE);
    let manifest = Manifest {
        exact_up_to: cfg.exact_up_to,
        ..Manifest::new(
            &scenario.name,
            scenario_file,
            scenario.to_ron(),
            cfg.seed,
            cfg.samples,
            cfg.shard.filter(|s| *s != Shard::WHOLE),
        )
    };
    let jobs = cfg
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("montecarlo-{i}"))
        .build()
        .map_err(|e| {
            MonteCarloError::invalid(
                "--jobs",
                jobs,
                format!("cannot start the worker threads: {e}"),
            )
        })?;
    let out = &cfg.out;
    if out.exists() && !out.is_dir() {
        return Err(MonteCarloError::invalid(
            "--out",
            out.display(),
            "exists and is not a folder",
        ));
    }
    manifest.check_size()?;
    let jdir = journal_dir(out);
    std::fs::create_dir_all(&jdir).map_err(|e| MonteCarloError::io(&jdir, e))?;
    let _lock = crate::journal::lock(out)?;
    remove_leftovers(out)?;
    match read_manifest(out)? {
        Some(existing) => {
            let d = existing.differences(&manifest);
            // Another batch's folder is taken over only when nothing of it
            // would be lost: no sample in its journal, no final file.
            let holds_results = has_records(out)?
                || ["samples.csv", "summary.json"]
                    .iter()
                    .any(|f| out.join(f).exists());
            if !d.is_empty() && holds_results {
                return Err(MonteCarloError::BatchMismatch {
                    dir: out.clone(),
                    differences: d.join("; "),
                });
            }
            // The same batch (a path spelled differently), or another
            // batch's manifest with no sample behind it: nothing to lose.
            if existing != manifest {
                if !d.is_empty() {
                    // A torn fragment of the other batch's first record,
                    // and its state (of no record).
                    JournalWriter::open(out, 0, 0, 0)?;
                    remove_state(out)?;
                }
                write_manifest(out, &manifest)?;
            }
        }
        None => {
            let journal = samples_path(out);
            if journal.exists() {
                return Err(MonteCarloError::Journal {
                    path: journal,
                    line: None,
                    message:
                        "a journal without journal/manifest.json: not a batch this engine wrote"
                            .into(),
                });
            }
            // A state with no manifest is no batch's.
            remove_state(out)?;
            write_manifest(out, &manifest)?;
        }
    }
    // What the checkpoint covers is reused, once checked to be this
    // journal's first records; whatever follows (records whose envelopes
    // were not saved, a torn or zero-filled tail) is cut unread and flown
    // again.
    let fresh = BatchAcc::new_envelopes(scenario, cfg.exact_up_to);
    let (reused, valid_len, last_crc, envelopes) = match read_checkpoint(out)? {
        Some(c)
            if c.envelopes.len() == fresh.len()
                && c.envelopes.iter().zip(&fresh).all(|(a, b)| a.same_shape(b)) =>
        {
            check_state(out, cfg.samples, shard, &c)?;
            (c.done, c.journal_len, c.last_crc, c.envelopes)
        }
        Some(c) => {
            return Err(MonteCarloError::Journal {
                path: crate::journal::state_path(out),
                line: None,
                message: format!(
                    "the batch state holds envelopes of {} controllers, the batch has {}: not this batch's state",
                    c.envelopes.len(),
                    scenario.controllers.len()
                ),
            });
        }
        // Every batch saves its state before its first record: records
        // without one are not to be thrown away unasked.
        None if has_records(out)? => {
            let scan = read_journal(out, cfg.samples, shard, |_| {})?;
            return Err(MonteCarloError::Journal {
                path: crate::journal::state_path(out),
                line: None,
                message: format!(
                    "missing, but the journal holds {} samples: the batch cannot resume without it (a merge killed before it finished? rerun the merge; else move the journal away to start over)",
                    scan.done
                ),
            });
        }
        None => (0, 0, 0, fresh),
    };
    let samples_in_shard = shard.len(cfg.samples);
    let limit = cfg.stop_after.map_or(u64::MAX, |n| n as u64);
    let to_run = (samples_in_shard - reused).min(limit);
    let to_run_n = usize::try_from(to_run).unwrap_or(usize::MAX);
    // The missing samples: the shard's after the journal's prefix.
    let missing = || {
        shard
            .samples(cfg.samples)
            .skip(usize::try_from(reused).unwrap_or(usize::MAX))
            .take(to_run_n)
    };
    // Records are appended in sample order: one that finishes before an
    // earlier sample waits here until the earlier one is written, so the
    // journal is always the shard's first samples (resume = its length;
    // the final pass = one read in order). It holds the records that
    // finished ahead of a slower group: a few groups per worker, whatever
    // the batch's size.
    let mut in_order = InOrder {
        journal: JournalWriter::open(out, valid_len, reused, last_crc)?,
        next: missing().peekable(),
        waiting: BTreeMap::new(),
        peak_waiting: 0,
        envelopes,
        dir: out.clone(),
        saved: Instant::now(),
    };
    in_order.checkpoint()?;
    let writer = Mutex::new(in_order);
    // Records waiting for an earlier sample are capped: a worker whose
    // group is not the next to be written waits while the buffer is full
    // (the next group is being flown by another worker, which never
    // waits), so a slow group cannot make memory grow.
    let max_waiting = 16 * jobs * cfg.isa.lanes();
    let first = missing().next();
    let room = std::sync::Condvar::new();
    let what = match cfg.shard {
        Some(s) => format!("montecarlo {s}"),
        None => "montecarlo".to_string(),
    };
    let reporter = Reporter::new(cfg.progress, to_run, reused, &what);
    let computed = AtomicU64::new(0);
    let stop = AtomicBool::new(false);
    let failure: Mutex<Option<MonteCarloError>> = Mutex::new(None);
    let fail = |e: MonteCarloError| {
        stop.store(true, Ordering::SeqCst);
        let mut f = failure.lock().unwrap_or_else(|p| p.into_inner());
        f.get_or_insert(e);
    };
    // The missing samples, walked lazily: the index range of the shard
    // against the journal's set, in groups of lock-step lanes. Each
    // sample's record is the same whatever group it lands in (see
    // `run_samples`).
    let groups = Groups {
        it: missing()
            // After a failure the walk ends too, not only the work.
            .take_while(|_| !stop.load(Ordering::SeqCst)),
        lanes: cfg.isa.lanes(),
    };
    pool.install(|| {
        groups.par_bridge().for_each(|group| {
            if stop.load(Ordering::SeqCst) {
                return;
            }
            if let Some(hold) = cfg.hold_first_group
                && first == Some(group[0])
            {
                std::thread::sleep(hold);
            }
            {
                let mut w = writer.lock().unwrap_or_else(|p| p.into_inner());
                while w.waiting.len() >= max_waiting
                    && w.next.peek().is_some_and(|k| *k < group[0])
                    && !stop.load(Ordering::SeqCst)
                {
                    w = room.wait(w).unwrap_or_else(|p| p.into_inner());
                }
            }
            match run_samples(scenario, &prepared, cfg.seed, &group, cfg.isa) {
                Ok(recs) => {
                    let mut w = writer.lock().unwrap_or_else(|p| p.into_inner());
                    w.waiting.extend(recs.into_iter().map(|r| (r.sample, r)));
                    w.peak_waiting = w.peak_waiting.max(w.waiting.len());
                    let mut ready = Vec::new();
                    while let Some(rec) = w.next_ready() {
                        ready.push(rec);
                    }
                    match w.append(ready) {
                        Ok(n) => {
                            computed.fetch_add(n, Ordering::SeqCst);
                            (0..n).for_each(|_| reporter.inc(&what));
                        }
                        Err(e) => {
                            // Under the writer's lock: the first failure
                            // is the one reported. Workers waiting for
                            // room are woken to stop.
                            fail(e);
                            room.notify_all();
                            return;
                        }
                    }
                    if w.saved.elapsed().as_secs_f64() >= CHECKPOINT_EVERY_S
                        && let Err(e) = w.checkpoint()
                    {
                        fail(e);
                    }
                    room.notify_all();
                }
                Err(e) => {
                    fail(e);
                    room.notify_all();
                }
            }
        });
    });
    reporter.finish();
    let mut w = writer.into_inner().unwrap_or_else(|p| p.into_inner());
    // The state of what was journalled, whatever stopped the run (after a
    // failed write too: the journal was rolled back to its last record).
    let saved = w.checkpoint();
    if let Some(e) = failure.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    saved?;
    let (envelopes, peak_waiting) = (w.envelopes, w.peak_waiting);
    let computed = computed.into_inner();
    let complete = reused + computed == samples_in_shard;
    let (summary, files) = if complete {
        let records = JournalReader::open(out, cfg.samples, shard)?;
        let (s, f) = write_outputs(out, &manifest, records, envelopes, cfg.table)?;
        (Some(s), f)
    } else {
        (None, Vec::new())
    };
    Ok(BatchReport {
        dir: out.clone(),
        shard: cfg.shard,
        samples_in_shard,
        reused,
        computed,
        complete,
        wall_s: start.elapsed().as_secs_f64(),
        summary,
        files,
        peak_waiting,
        waiting_cap: max_waiting,
    })
}

/// The journal's writer, the records waiting for an earlier sample, and
/// the envelopes of the records journalled.
struct InOrder<I: Iterator<Item = u64>> {
    journal: JournalWriter,
    /// The samples still to append, in order.
    next: std::iter::Peekable<I>,
    waiting: BTreeMap<u64, SampleRecord>,
    /// The most records `waiting` held.
    peak_waiting: usize,
    envelopes: Vec<Envelope>,
    dir: PathBuf,
    saved: Instant,
}

impl<I: Iterator<Item = u64>> InOrder<I> {
    /// The next record in sample order, if it has finished.
    fn next_ready(&mut self) -> Option<SampleRecord> {
        let rec = self.next.peek().and_then(|k| self.waiting.remove(k))?;
        self.next.next();
        Some(rec)
    }

    /// Journals `recs` (the next in sample order) without their
    /// envelopes, which go into the accumulators once the records are on
    /// disk; how many were journalled.
    fn append(&mut self, mut recs: Vec<SampleRecord>) -> Result<u64, MonteCarloError> {
        let env: Vec<Vec<Vec<f32>>> = recs
            .iter_mut()
            .map(|rec| {
                rec.runs
                    .iter_mut()
                    .map(|r| std::mem::take(&mut r.envelope))
                    .collect()
            })
            .collect();
        self.journal.append_all(&recs)?;
        for e in &env {
            for (acc, e) in self.envelopes.iter_mut().zip(e) {
                acc.push(e);
            }
        }
        Ok(recs.len() as u64)
    }

    /// Saves the state of the records journalled so far.
    fn checkpoint(&mut self) -> Result<(), MonteCarloError> {
        self.saved = Instant::now();
        write_checkpoint(
            &self.dir,
            &Checkpoint {
                done: self.journal.records(),
                journal_len: self.journal.len(),
                last_crc: self.journal.last_crc(),
                envelopes: self.envelopes.clone(),
            },
        )
    }
}

/// Writes the table (`samples.csv` and/or `samples.parquet`, as `table`
/// says for the batch's size), `diverged.csv`, `summary.json` and the
/// figures of `records` (in sample order) into `dir`, in one streaming
/// pass: the rows go to their files as they come, the statistics into
/// [`BatchAcc`]. The scenario is rebuilt from the manifest, so a merge and
/// a run write the same bytes. A table file of the other format, left by
/// an earlier run of the batch, is removed: the folder holds one answer.
fn write_outputs(
    dir: &Path,
    manifest: &Manifest,
    records: impl IntoIterator<Item = Result<SampleRecord, MonteCarloError>>,
    envelopes: Vec<Envelope>,
    table: TableFormat,
) -> Result<(BatchSummary, Vec<PathBuf>), MonteCarloError> {
    let scenario = Scenario::from_ron_with(
        &manifest.scenario_ron,
        Path::new(&manifest.scenario_file),
        &Limits::NONE,
    )
    .map_err(scenario_error(&manifest.scenario_file))?;
    // Accepted when the batch started: no limit applies again.
    let prepared = scenario
        .prepare_with(&Limits::NONE)
        .map_err(scenario_error(&manifest.scenario_file))?;
    let mut files = Vec::new();
    let (want_csv, want_parquet) = table.files(manifest.samples);
    let csv_path = dir.join("samples.csv");
    let pq_path = dir.join("samples.parquet");
    let mut csv = want_csv
        .then(|| CsvRows::create(&csv_path, &scenario, manifest.seed))
        .transpose()?;
    let mut pq = want_parquet
        .then(|| ParquetRows::create(&pq_path, &scenario, manifest.seed))
        .transpose()?;
    let div_path = dir.join("diverged.csv");
    let mut div = DivergedRows::create(&div_path, &scenario)?;
    let mut acc = BatchAcc::new(&scenario, manifest.exact_up_to).with_envelopes(envelopes);
    for rec in records {
        let rec = rec?;
        if let Some(csv) = csv.as_mut() {
            csv.push(&rec)?;
        }
        if let Some(pq) = pq.as_mut() {
            pq.push(&rec)?;
        }
        div.push(&rec)?;
        acc.push(&rec);
    }
    if let Some(csv) = csv {
        csv.commit()?;
        files.push(csv_path.clone());
    }
    if let Some(pq) = pq {
        pq.commit()?;
        files.push(pq_path.clone());
    }
    // Once the table asked for is in place.
    for (path, wanted) in [(&csv_path, want_csv), (&pq_path, want_parquet)] {
        if !wanted {
            match std::fs::remove_file(path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(MonteCarloError::io(path, e));
                }
                _ => {}
            }
        }
    }
    div.commit()?;
    files.push(div_path);
    let s = acc.summary(manifest, &scenario, &prepared, manifest.shard);
    let path = dir.join("summary.json");
    let mut json = serde_json::to_vec_pretty(&s).map_err(|e| MonteCarloError::output(&path, e))?;
    json.push(b'\n');
    write_atomic(&path, &json).map_err(|e| MonteCarloError::output(&path, e))?;
    files.push(path);
    files.extend(write_figures(dir, &scenario, &prepared, &s, &acc)?);
    Ok((s, files))
}

/// Checks that `c` is the state of `dir`'s journal: its first `c.done`
/// records end exactly at byte `c.journal_len`, the last with payload
/// CRC-32 `c.last_crc`. Reads that prefix only.
fn check_state(
    dir: &Path,
    samples: u64,
    shard: Shard,
    c: &Checkpoint,
) -> Result<(), MonteCarloError> {
    let mut reader = JournalReader::prefix(dir, samples, shard, c.journal_len)?;
    for rec in reader.by_ref() {
        rec?;
    }
    let scan = reader.into_scan();
    if (scan.done, scan.valid_len, scan.last_crc) != (c.done, c.journal_len, c.last_crc) {
        return Err(MonteCarloError::Journal {
            path: crate::journal::state_path(dir),
            line: None,
            message: format!(
                "the batch state covers {} samples in the journal's first {} bytes (the last with checksum {:08x}), but the journal holds {} samples there in {} bytes (the last {:08x}): not this journal's state",
                c.done, c.journal_len, c.last_crc, scan.done, scan.valid_len, scan.last_crc
            ),
        });
    }
    Ok(())
}

/// Removes `dir`'s batch state (another batch's, or no batch's).
fn remove_state(dir: &Path) -> Result<(), MonteCarloError> {
    let state = crate::journal::state_path(dir);
    match std::fs::remove_file(&state) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(MonteCarloError::io(state, e)),
        _ => Ok(()),
    }
}

/// Lists the first sample indices of `total`, then how many more.
fn list_samples(first: &[u64], total: u64) -> String {
    let mut s: Vec<String> = first.iter().map(u64::to_string).collect();
    if total > first.len() as u64 {
        s.push(format!("and {} more", total - first.len() as u64));
    }
    s.join(", ")
}

/// Combines the folders of shards `0/K .. K-1/K` of one batch into `out`:
/// exactly the table (`table`, as [`BatchConfig::table`]), `summary.json`
/// and figures the unsharded batch writes, plus a journal (sorted by
/// sample) and a whole-batch manifest, so `out` is itself a complete batch
/// folder.
///
/// Refuses, naming the shard or folder at fault: folders that are not
/// batches, shards of different scenarios, seeds, sample counts or shard
/// counts, a shard given twice, a missing shard, an incomplete shard, and an
/// `out` that is one of the inputs or holds another batch.
pub fn merge(
    dirs: &[PathBuf],
    out: &Path,
    progress: Progress,
    table: TableFormat,
) -> Result<MergeReport, MonteCarloError> {
    if dirs.is_empty() {
        return Err(MonteCarloError::merge("no shard folders given", None));
    }
    let same_dir = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    let mut manifests = Vec::with_capacity(dirs.len());
    for d in dirs {
        if same_dir(d, out) {
            return Err(MonteCarloError::merge(
                format!(
                    "--out {} is one of the shard folders; merge into another folder",
                    out.display()
                ),
                None,
            ));
        }
        let m = read_manifest(d)?.ok_or_else(|| {
            MonteCarloError::merge(
                format!(
                    "{} is not a Monte Carlo batch folder (it has no journal/manifest.json)",
                    d.display()
                ),
                None,
            )
        })?;
        manifests.push(m);
    }
    let (d0, m0) = (&dirs[0], &manifests[0]);
    let k0 = m0.shard_or_whole().count;
    for (d, m) in dirs.iter().zip(&manifests).skip(1) {
        let sh = m.shard_or_whole();
        let what = |field: &str, a: String, b: String| {
            MonteCarloError::merge(
                format!(
                    "{} (shard {sh}) has {field} {a}, but {} (shard {}) has {field} {b}: shards of different batches",
                    d.display(),
                    d0.display(),
                    m0.shard_or_whole()
                ),
                Some((sh.index, sh.count)),
            )
        };
        if m.scenario_hash != m0.scenario_hash {
            return Err(what(
                "scenario",
                format!("{:?} ({})", m.scenario, m.scenario_hash),
                format!("{:?} ({})", m0.scenario, m0.scenario_hash),
            ));
        }
        if m.seed != m0.seed {
            return Err(what("seed", m.seed.to_string(), m0.seed.to_string()));
        }
        if m.code_version != m0.code_version {
            return Err(what(
                "code version",
                format!("{:?}", m.code_version),
                format!("{:?}", m0.code_version),
            ));
        }
        if m.samples != m0.samples {
            return Err(what(
                "samples",
                m.samples.to_string(),
                m0.samples.to_string(),
            ));
        }
        if m.envelope_intervals != m0.envelope_intervals {
            return Err(what(
                "envelope intervals",
                m.envelope_intervals.to_string(),
                m0.envelope_intervals.to_string(),
            ));
        }
        if sh.count != k0 {
            return Err(what("shard count", sh.count.to_string(), k0.to_string()));
        }
        if m.exact_up_to != m0.exact_up_to {
            return Err(what(
                "exact statistics up to",
                m.exact_up_to.to_string(),
                m0.exact_up_to.to_string(),
            ));
        }
    }
    let mut by_index: BTreeMap<u64, usize> = BTreeMap::new();
    for (i, m) in manifests.iter().enumerate() {
        let sh = m.shard_or_whole();
        if let Some(&first) = by_index.get(&sh.index) {
            return Err(MonteCarloError::merge(
                format!(
                    "shard {sh} is given twice: {} and {}",
                    dirs[first].display(),
                    dirs[i].display()
                ),
                Some((sh.index, sh.count)),
            ));
        }
        by_index.insert(sh.index, i);
    }
    // Shards given are distinct and in 0..K: exactly K - given are missing.
    let n_missing = k0 - by_index.len() as u64;
    if n_missing > 0 {
        let first: Vec<u64> = (0..k0)
            .filter(|i| !by_index.contains_key(i))
            .take(10)
            .collect();
        let names: Vec<String> = first.iter().map(|i| format!("{i}/{k0}")).collect();
        return Err(if n_missing == 1 {
            MonteCarloError::merge(
                format!("shard {} is missing", names[0]),
                Some((first[0], k0)),
            )
        } else {
            let more = if n_missing > 10 {
                format!(" and {} more", n_missing - 10)
            } else {
                String::new()
            };
            MonteCarloError::merge(
                format!("shards {}{more} are missing", names.join(", ")),
                None,
            )
        });
    }
    let samples = m0.samples;
    // First pass: every shard complete (each journal read through once,
    // record by record: nothing of its size is held).
    let mut total = 0u64;
    let mut journal_len = 0u64;
    // Each shard's checked prefix: its length, which the second pass
    // reads, and its last record's payload CRC (the merged journal's last
    // record is the last sample's).
    let mut prefixes = vec![(0u64, 0u32); k0 as usize];
    // The shards' envelopes, merged as they are read (one state in memory
    // at a time): bin counts and sorted exact values do not depend on how
    // the samples were split.
    let scenario = Scenario::from_ron_with(
        &m0.scenario_ron,
        Path::new(&m0.scenario_file),
        &Limits::NONE,
    )
    .map_err(scenario_error(&m0.scenario_file))?;
    let mut envelopes = BatchAcc::new_envelopes(&scenario, m0.exact_up_to);
    for (&index, &i) in &by_index {
        let sh = Shard { index, count: k0 };
        // What the shard's state covers (checked to be its journal's first
        // records) is what it holds; nothing after it is read.
        let state = read_checkpoint(&dirs[i])?;
        if let Some(c) = &state {
            check_state(&dirs[i], samples, sh, c)?;
            total += c.done;
            journal_len += c.journal_len;
            prefixes[index as usize] = (c.journal_len, c.last_crc);
        }
        let covered = state.as_ref().map_or(0, |c| c.done);
        if let Some(state) = state {
            if state.envelopes.len() != envelopes.len() {
                return Err(MonteCarloError::merge(
                    format!(
                        "shard {sh} ({}) has a state of {} controllers, the batch has {}",
                        dirs[i].display(),
                        state.envelopes.len(),
                        envelopes.len()
                    ),
                    Some((index, k0)),
                ));
            }
            for (acc, e) in envelopes.iter_mut().zip(state.envelopes) {
                acc.merge(e).map_err(|why| {
                    MonteCarloError::merge(
                        format!("shard {sh} ({}): {why}", dirs[i].display()),
                        Some((index, k0)),
                    )
                })?;
            }
        }
        let lacking = sh.len(samples) - covered;
        if lacking > 0 {
            let first: Vec<u64> = sh
                .samples(samples)
                .skip(usize::try_from(covered).unwrap_or(usize::MAX))
                .take(10)
                .collect();
            return Err(MonteCarloError::merge(
                format!(
                    "shard {sh} ({}) lacks {lacking} {} ({}): it is incomplete; rerun it with the same arguments to finish it",
                    dirs[i].display(),
                    if lacking == 1 { "sample" } else { "samples" },
                    list_samples(&first, lacking)
                ),
                Some((index, k0)),
            ));
        }
    }
    // The whole batch's manifest, as an unsharded run writes it.
    let shard0 = &manifests[by_index[&0]];
    let manifest = Manifest {
        shard: None,
        ..shard0.clone()
    };
    let jdir = journal_dir(out);
    std::fs::create_dir_all(&jdir).map_err(|e| MonteCarloError::io(&jdir, e))?;
    let _lock = crate::journal::lock(out)?;
    remove_leftovers(out)?;
    if let Some(existing) = read_manifest(out)? {
        let d = existing.differences(&manifest);
        if !d.is_empty() {
            return Err(MonteCarloError::BatchMismatch {
                dir: out.to_path_buf(),
                differences: d.join("; "),
            });
        }
    }
    if progress != Progress::Off {
        eprintln!(
            "merge: {} shards, {total} samples into {}",
            dirs.len(),
            out.display()
        );
    }
    // Second pass: the journals interleaved in sample order (sample k is
    // shard k mod K's next record) into the merged journal; then the final
    // files from it, as a batch writes them. Memory: one reader per shard.
    let mut readers = by_index
        .iter()
        .map(|(&index, &i)| {
            let sh = Shard { index, count: k0 };
            JournalReader::prefix(&dirs[i], samples, sh, prefixes[index as usize].0)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let interleaved = (0..samples).map(|k| {
        readers[(k % k0) as usize].next().unwrap_or_else(|| {
            Err(MonteCarloError::merge(
                format!("shard {}/{k0} ended before sample {k}", k % k0),
                Some((k % k0, k0)),
            ))
        })
    });
    // The state first: a merge killed before its journal is complete
    // leaves a state that covers more than the journal, which a rerun in
    // this folder refuses (rerunning the merge writes both again).
    // (The merged journal is the shards' lines, interleaved.)
    write_manifest(out, &manifest)?;
    write_checkpoint(
        out,
        &Checkpoint {
            done: total,
            journal_len,
            last_crc: prefixes[((samples - 1) % k0) as usize].1,
            envelopes: envelopes.clone(),
        },
    )?;
    write_journal(out, interleaved)?;
    let merged = JournalReader::open(out, samples, Shard::WHOLE)?;
    let (summary, files) = write_outputs(out, &manifest, merged, envelopes, table)?;
    Ok(MergeReport {
        dir: out.to_path_buf(),
        summary,
        files,
    })
}
