//! The durable record of a batch: `journal/manifest.json` (what the batch
//! is), `journal/samples.bin` (one frame per finished sample, in sample
//! order) and `journal/state.ron` (what a resume needs beyond the records).
//!
//! # The record frame
//!
//! ```text
//! len: u32 LE | CRC-32 of len: u32 LE | payload: len bytes | CRC-32 of the payload: u32 LE
//! ```
//!
//! The payload is the [`SampleRecord`] in [postcard](https://docs.rs/postcard)
//! (varint integers, floats as their eight little-endian bytes, so every
//! value is exact and the same on every machine). A frame cut short by a
//! kill (its length sound), a last frame whose checksum fails, and zeros
//! to the end of the file (a write the disk did not finish) are a torn
//! end: cut, and the samples flown again. Any other bad frame (a length or
//! payload failing its checksum with records after it) is corruption,
//! refused with its record number and byte offset. A resume reads only
//! what `state.ron` covers and checks that it ends on a frame boundary
//! with the frame the state names. `cargo xtask journal DIR` prints the
//! records as JSON lines.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sim_runner::output::{AtomicFile, write_atomic};

use crate::sample::{ENVELOPE_INTERVALS, SampleRecord};
use crate::{MonteCarloError, Shard};

/// The manifest's format tag; a different one is refused.
pub const FORMAT: &str = "airship-smc montecarlo journal v3";

pub use sim_runner::fnv1a64;

/// The identity of a scenario: FNV-1a of its canonical RON text
/// ([`sim_runner::Scenario::to_ron`]), so comments and layout of the file do
/// not matter but every value does ([`sim_runner::Scenario::hash`]).
pub fn scenario_hash(scenario_ron: &str) -> String {
    format!("fnv1a64:{:016x}", fnv1a64(scenario_ron.as_bytes()))
}

/// `journal/manifest.json`: what the batch in a folder is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    /// The scenario's name.
    pub scenario: String,
    /// The scenario file, as given (informational: not part of the identity).
    pub scenario_file: String,
    /// [`scenario_hash`] of `scenario_ron`.
    pub scenario_hash: String,
    /// The code that computed the samples ([`sim_runner::CODE_VERSION`];
    /// empty in manifests written before it was recorded). A journal is
    /// resumed, and shards merged, only by the same code: samples of two
    /// versions could differ in their last bits.
    #[serde(default)]
    pub code_version: String,
    /// Master seed.
    pub seed: u64,
    /// Samples of the whole batch (all shards).
    pub samples: u64,
    /// The shard this folder holds (`None`: the whole batch).
    pub shard: Option<Shard>,
    /// Intervals of the envelope grid.
    pub envelope_intervals: usize,
    /// Samples up to which the statistics are exact
    /// ([`BatchConfig::exact_up_to`](crate::BatchConfig::exact_up_to)).
    #[serde(default = "default_exact_up_to")]
    pub exact_up_to: u64,
    /// The scenario, canonical RON: merges rebuild it from here.
    pub scenario_ron: String,
}

fn default_exact_up_to() -> u64 {
    crate::accum::EXACT_UP_TO
}

/// Largest manifest read, bytes. It holds the scenario's canonical RON,
/// JSON-escaped, and a few fields; [`Manifest::check_size`] refuses, before
/// anything is written, a batch whose manifest would not fit.
pub const MAX_MANIFEST_BYTES: u64 = 16 * sim_runner::MAX_SCENARIO_BYTES;

impl Manifest {
    /// Refuses a manifest too large to be read back ([`MAX_MANIFEST_BYTES`]).
    pub fn check_size(&self) -> Result<(), MonteCarloError> {
        let n = serde_json::to_vec_pretty(self).map_or(u64::MAX, |v| v.len() as u64);
        if n > MAX_MANIFEST_BYTES {
            return Err(MonteCarloError::invalid(
                "--scenario",
                &self.scenario,
                format!(
                    "its canonical form takes {n} bytes in the manifest, more than the {MAX_MANIFEST_BYTES} a batch reads back"
                ),
            ));
        }
        Ok(())
    }

    /// The manifest of a batch.
    pub fn new(
        scenario_name: &str,
        scenario_file: &str,
        scenario_ron: String,
        seed: u64,
        samples: u64,
        shard: Option<Shard>,
    ) -> Self {
        Manifest {
            format: FORMAT.to_string(),
            scenario: scenario_name.to_string(),
            scenario_file: scenario_file.to_string(),
            scenario_hash: scenario_hash(&scenario_ron),
            code_version: sim_runner::CODE_VERSION.to_string(),
            seed,
            samples,
            shard,
            envelope_intervals: ENVELOPE_INTERVALS,
            exact_up_to: crate::accum::EXACT_UP_TO,
            scenario_ron,
        }
    }

    /// The shard, `0/1` for a whole batch.
    pub fn shard_or_whole(&self) -> Shard {
        self.shard.unwrap_or(Shard::WHOLE)
    }

    /// What differs between the batch in a folder (`self`) and the one
    /// asked for, in words; empty if they are the same batch.
    pub fn differences(&self, asked: &Manifest) -> Vec<String> {
        let mut d = Vec::new();
        if self.format != asked.format {
            d.push(format!(
                "format: {:?} in the folder, {:?} expected",
                self.format, asked.format
            ));
        }
        if self.scenario_hash != asked.scenario_hash {
            d.push(format!(
                "scenario: {:?} ({}) in the folder, {:?} ({}) asked",
                self.scenario, self.scenario_hash, asked.scenario, asked.scenario_hash
            ));
        }
        if self.code_version != asked.code_version {
            d.push(format!(
                "code: {:?} computed the samples in the folder, this is {:?} (finish the batch with the build that started it)",
                self.code_version, asked.code_version
            ));
        }
        if self.seed != asked.seed {
            d.push(format!(
                "seed: {} in the folder, {} asked",
                self.seed, asked.seed
            ));
        }
        if self.exact_up_to != asked.exact_up_to {
            d.push(format!(
                "exact statistics up to {} samples in the folder, {} asked",
                self.exact_up_to, asked.exact_up_to
            ));
        }
        if self.samples != asked.samples {
            d.push(format!(
                "samples: {} in the folder, {} asked",
                self.samples, asked.samples
            ));
        }
        if self.shard != asked.shard {
            let s = |s: Option<Shard>| s.map_or("none".to_string(), |s| s.to_string());
            d.push(format!(
                "shard: {} in the folder, {} asked",
                s(self.shard),
                s(asked.shard)
            ));
        }
        if self.envelope_intervals != asked.envelope_intervals {
            d.push(format!(
                "envelope grid: {} intervals in the folder, {} expected",
                self.envelope_intervals, asked.envelope_intervals
            ));
        }
        d
    }
}

/// Takes the batch folder's lock (an advisory lock on `journal/lock`, held
/// until the returned file is dropped or the process ends, even by a kill),
/// so two processes never append to one journal: a Slurm task rerun while
/// the original still runs is refused rather than interleaved.
pub(crate) fn lock(dir: &Path) -> Result<std::fs::File, MonteCarloError> {
    let path = journal_dir(dir).join("lock");
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| MonteCarloError::io(&path, e))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(MonteCarloError::Busy {
            dir: dir.to_path_buf(),
        }),
        Err(std::fs::TryLockError::Error(e)) => Err(MonteCarloError::io(&path, e)),
    }
}

/// `DIR/journal`.
pub fn journal_dir(dir: &Path) -> PathBuf {
    dir.join("journal")
}

/// `DIR/journal/manifest.json`.
pub fn manifest_path(dir: &Path) -> PathBuf {
    journal_dir(dir).join("manifest.json")
}

/// `DIR/journal/samples.bin`.
pub fn samples_path(dir: &Path) -> PathBuf {
    journal_dir(dir).join("samples.bin")
}

/// Reads `DIR/journal/manifest.json`; `Ok(None)` if there is none.
pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>, MonteCarloError> {
    use std::io::Read;
    let path = manifest_path(dir);
    let limit = MAX_MANIFEST_BYTES;
    let mut text = String::new();
    match File::open(&path) {
        Ok(f) => {
            f.take(limit + 1)
                .read_to_string(&mut text)
                .map_err(|e| MonteCarloError::io(&path, e))?;
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(MonteCarloError::io(path, e)),
    }
    if text.len() as u64 > limit {
        return Err(MonteCarloError::Journal {
            path,
            line: None,
            message: format!(
                "larger than {} MiB: not a Monte Carlo manifest",
                limit >> 20
            ),
        });
    }
    let m: Manifest = serde_json::from_str(&text).map_err(|e| MonteCarloError::Journal {
        path: path.clone(),
        line: Some(e.line()),
        message: format!("not a Monte Carlo manifest: {e}"),
    })?;
    if m.format != FORMAT {
        return Err(MonteCarloError::Journal {
            path,
            line: None,
            message: format!("format {:?}, this engine reads {FORMAT:?}", m.format),
        });
    }
    Ok(Some(m))
}

/// Writes the manifest atomically.
pub fn write_manifest(dir: &Path, m: &Manifest) -> Result<(), MonteCarloError> {
    let path = manifest_path(dir);
    let mut json = serde_json::to_vec_pretty(m).map_err(|e| MonteCarloError::output(&path, e))?;
    json.push(b'\n');
    write_atomic(&path, &json).map_err(|e| MonteCarloError::output(&path, e))
}

/// `journal/state.ron`: what a resume and a merge need that the records do
/// not hold, for the journal's first `done` records (`journal_len` bytes):
/// each controller's error envelope so far. Written atomically when the
/// batch starts, every [`CHECKPOINT_EVERY_S`] while it runs, and when it
/// stops; a resume cuts the journal back to the state's length, so a kill
/// loses at most that much work.
#[derive(Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Records covered.
    pub done: u64,
    /// Bytes of the journal they take.
    pub journal_len: u64,
    /// The payload CRC-32 of the last record covered (0 when none): a
    /// state copied from another journal is refused.
    pub last_crc: u32,
    /// Each controller's envelope over those records.
    pub envelopes: Vec<crate::accum::Envelope>,
}

/// Seconds between checkpoints of a running batch.
pub const CHECKPOINT_EVERY_S: f64 = 10.0;

/// `DIR/journal/state.ron`.
pub fn state_path(dir: &Path) -> PathBuf {
    journal_dir(dir).join("state.ron")
}

/// The checkpoint of `dir`, if any.
pub fn read_checkpoint(dir: &Path) -> Result<Option<Checkpoint>, MonteCarloError> {
    let path = state_path(dir);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(MonteCarloError::io(path, e)),
    };
    ron::from_str(&text)
        .map(Some)
        .map_err(|e| MonteCarloError::Journal {
            path,
            line: Some(e.span.start.line),
            message: format!("unreadable batch state: {}", e.code),
        })
}

/// Writes `dir`'s checkpoint atomically.
pub fn write_checkpoint(dir: &Path, c: &Checkpoint) -> Result<(), MonteCarloError> {
    let path = state_path(dir);
    let text = ron::to_string(c).map_err(|e| MonteCarloError::output(&path, e))?;
    write_atomic(&path, text.as_bytes()).map_err(|e| MonteCarloError::output(&path, e))
}

/// Bytes around a record's payload: its length and the length's CRC-32
/// before, the payload's CRC-32 after.
pub const FRAME_OVERHEAD: u64 = 12;

/// Largest record payload read back, bytes. A record is a few hundred
/// bytes per controller; a length beyond this is not a record's.
pub const MAX_RECORD_BYTES: u32 = 16 << 20;

/// One record as a journal frame ([module docs](self)).
pub fn encode_record(rec: &SampleRecord) -> Result<Vec<u8>, postcard::Error> {
    let mut frame = vec![0; 8];
    frame = postcard::to_extend(rec, frame)?;
    let len = ((frame.len() - 8) as u32).to_le_bytes();
    frame[..4].copy_from_slice(&len);
    frame[4..8].copy_from_slice(&crc32fast::hash(&len).to_le_bytes());
    let crc = crc32fast::hash(&frame[8..]);
    frame.extend_from_slice(&crc.to_le_bytes());
    Ok(frame)
}

/// What [`read_journal`] found.
#[derive(Debug, Default)]
pub struct JournalScan {
    /// Length of the valid prefix, bytes (everything before a torn end).
    pub valid_len: u64,
    /// Whether a torn end was found after `valid_len`: a frame cut short
    /// by the end of the file, a last frame whose checksum fails, or zeros
    /// to the end of the file (what a power cut leaves when a file's size
    /// reached the disk before its data).
    pub torn: bool,
    /// Records read: the shard's first `done` samples, in order.
    pub done: u64,
    /// The payload CRC-32 of the last record read (0 before the first):
    /// [`Checkpoint::last_crc`] ties a state to its journal.
    pub last_crc: u32,
}

/// A journal read record by record, in file order. The engine writes a
/// shard's samples in order, each once, so the journal is always the
/// shard's first `done` samples; any other content (a corrupt or
/// unreadable frame, a sample out of place, of another shard or recorded
/// twice) is an error naming the record and its byte offset. A torn end
/// ([`JournalScan::torn`]) ends the reading. A missing journal is empty.
pub struct JournalReader {
    path: PathBuf,
    reader: Option<BufReader<File>>,
    samples: u64,
    shard: Shard,
    /// Read no further than this byte ([`JournalReader::prefix`]).
    limit: u64,
    buf: Vec<u8>,
    scan: JournalScan,
}

/// Reads up to `buf.len()` bytes, fewer only at the end of the file.
fn fill(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Whether `seen` and everything left in `r` are zero bytes.
fn zeros_to_the_end(seen: &[u8], r: &mut impl BufRead) -> std::io::Result<bool> {
    if seen.iter().any(|&b| b != 0) {
        return Ok(false);
    }
    loop {
        let buf = r.fill_buf()?;
        if buf.is_empty() {
            return Ok(true);
        }
        if buf.iter().any(|&b| b != 0) {
            return Ok(false);
        }
        let n = buf.len();
        r.consume(n);
    }
}

impl JournalReader {
    /// Opens the journal of `dir`, a batch of `samples` in shard `shard`.
    pub fn open(dir: &Path, samples: u64, shard: Shard) -> Result<Self, MonteCarloError> {
        Self::prefix(dir, samples, shard, u64::MAX)
    }

    /// Opens the first `len` bytes of the journal of `dir` only: what a
    /// checkpoint covers. Whatever follows is not read, so damage there
    /// (a resume cuts it) cannot stop a resume.
    pub fn prefix(
        dir: &Path,
        samples: u64,
        shard: Shard,
        len: u64,
    ) -> Result<Self, MonteCarloError> {
        let path = samples_path(dir);
        let reader = match File::open(&path) {
            Ok(f) => Some(BufReader::with_capacity(1 << 16, f)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(MonteCarloError::io(path, e)),
        };
        Ok(JournalReader {
            path,
            reader,
            samples,
            shard,
            limit: len,
            buf: Vec::new(),
            scan: JournalScan::default(),
        })
    }

    /// The scan, once read.
    pub fn into_scan(self) -> JournalScan {
        self.scan
    }

    fn torn(&mut self) -> Result<Option<SampleRecord>, MonteCarloError> {
        self.scan.torn = true;
        self.reader = None;
        Ok(None)
    }

    fn read_one(&mut self) -> Result<Option<SampleRecord>, MonteCarloError> {
        if self.scan.valid_len >= self.limit {
            self.reader = None;
        }
        let Some(reader) = self.reader.as_mut() else {
            return Ok(None);
        };
        let io = |e| MonteCarloError::io(&self.path, e);
        let record = self.scan.done + 1;
        let offset = self.scan.valid_len;
        let bad = |path: &Path, message: String| MonteCarloError::JournalRecord {
            path: path.to_path_buf(),
            record,
            offset,
            message,
        };
        let mut head = [0u8; 8];
        match fill(reader, &mut head).map_err(io)? {
            0 => {
                self.reader = None;
                return Ok(None);
            }
            8 => {}
            _ => return self.torn(),
        }
        let len = u32::from_le_bytes([head[0], head[1], head[2], head[3]]);
        let head_ok = crc32fast::hash(&head[..4]).to_le_bytes() == head[4..];
        if !head_ok || len == 0 || len > MAX_RECORD_BYTES {
            if zeros_to_the_end(&head, reader).map_err(io)? {
                return self.torn();
            }
            return Err(bad(
                &self.path,
                if head_ok {
                    format!("a frame of {len} bytes: not a sample record (the file is corrupt)")
                } else {
                    "the frame's length fails its checksum (the file is corrupt)".into()
                },
            ));
        }
        let n = len as usize + 4;
        self.buf.resize(n, 0);
        if fill(reader, &mut self.buf).map_err(io)? < n {
            // A sound length that runs past the end: a write cut short.
            return self.torn();
        }
        let (payload, crc) = self.buf.split_at(len as usize);
        let crc_now = crc32fast::hash(payload);
        if crc_now.to_le_bytes() != crc {
            // The last frame, or zeros to the end: a write the disk did
            // not finish. Anything else: corruption, which cutting would
            // silently lose samples to.
            let last = reader.fill_buf().map_err(io)?.is_empty();
            if last || zeros_to_the_end(&self.buf, reader).map_err(io)? {
                return self.torn();
            }
            return Err(bad(
                &self.path,
                "checksum mismatch, with records after it: the file is corrupt".into(),
            ));
        }
        let rec: SampleRecord = match postcard::take_from_bytes(payload) {
            Ok((rec, [])) => rec,
            Ok((_, rest)) => {
                return Err(bad(
                    &self.path,
                    format!("{} bytes after the sample record", rest.len()),
                ));
            }
            Err(e) => {
                return Err(bad(&self.path, format!("unreadable sample record: {e}")));
            }
        };
        let (samples, shard) = (self.samples, self.shard);
        if rec.sample >= samples || !shard.contains(rec.sample) {
            return Err(bad(
                &self.path,
                format!(
                    "sample {} does not belong to this batch ({samples} samples, shard {shard})",
                    rec.sample
                ),
            ));
        }
        let expected = shard.index + self.scan.done * shard.count;
        if rec.sample != expected {
            return Err(bad(
                &self.path,
                format!(
                    "sample {} where sample {expected} belongs: a journal holds its shard's samples in order, each once",
                    rec.sample
                ),
            ));
        }
        self.scan.done += 1;
        self.scan.valid_len += n as u64 + 8;
        self.scan.last_crc = crc_now;
        Ok(Some(rec))
    }
}

impl Iterator for JournalReader {
    type Item = Result<SampleRecord, MonteCarloError>;

    fn next(&mut self) -> Option<Self::Item> {
        match self.read_one() {
            Ok(Some(r)) => Some(Ok(r)),
            Ok(None) => None,
            Err(e) => {
                self.reader = None;
                Some(Err(e))
            }
        }
    }
}

/// Streams the journal of a batch of `samples` in shard `shard`, calling
/// `each` on every record in file order ([`JournalReader`]'s checks).
pub fn read_journal(
    dir: &Path,
    samples: u64,
    shard: Shard,
    mut each: impl FnMut(SampleRecord),
) -> Result<JournalScan, MonteCarloError> {
    let mut reader = JournalReader::open(dir, samples, shard)?;
    for rec in reader.by_ref() {
        each(rec?);
    }
    Ok(reader.into_scan())
}

/// Whether the journal of `dir` holds at least one complete frame (its
/// length, payload and checksum); a missing journal holds none.
pub fn has_records(dir: &Path) -> Result<bool, MonteCarloError> {
    let path = samples_path(dir);
    let file = match File::open(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(MonteCarloError::io(path, e)),
    };
    let len = file
        .metadata()
        .map_err(|e| MonteCarloError::io(&path, e))?
        .len();
    let mut head = [0u8; 4];
    let got = fill(&mut &file, &mut head).map_err(|e| MonteCarloError::io(&path, e))?;
    let payload = u64::from(u32::from_le_bytes(head));
    Ok(got == 4 && payload > 0 && len >= payload + FRAME_OVERHEAD)
}

/// The journal opened for appending, after cutting a torn end.
///
/// A failed append (a full disk, a quota, an I/O error) is rolled back:
/// the file is cut to its last complete record, and every later append is
/// refused, so no record can ever follow a fragment, even once space is
/// back. The journal stays resumable whatever the OS did with the write.
pub struct JournalWriter {
    path: PathBuf,
    file: File,
    /// Bytes of complete records.
    len: u64,
    /// Records in the file.
    records: u64,
    /// The payload CRC-32 of the last record.
    last_crc: u32,
    /// Why appends stopped, after a failed one.
    failed: Option<String>,
}

impl JournalWriter {
    /// Opens (creating) the journal and truncates it to `valid_len` bytes,
    /// dropping a torn end so the next record starts on a frame boundary;
    /// `records` is how many complete records those bytes hold, `last_crc`
    /// the last one's payload CRC-32 ([`JournalScan::last_crc`]).
    pub fn open(
        dir: &Path,
        valid_len: u64,
        records: u64,
        last_crc: u32,
    ) -> Result<Self, MonteCarloError> {
        let path = samples_path(dir);
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| MonteCarloError::io(&path, e))?;
        let len = file
            .metadata()
            .map_err(|e| MonteCarloError::io(&path, e))?
            .len();
        if len != valid_len {
            file.set_len(valid_len)
                .map_err(|e| MonteCarloError::io(&path, e))?;
            file.sync_data()
                .map_err(|e| MonteCarloError::io(&path, e))?;
        }
        Ok(JournalWriter {
            path,
            file,
            len: valid_len,
            records,
            last_crc,
            failed: None,
        })
    }

    /// Bytes of complete records.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// Whether the journal holds no record.
    pub fn is_empty(&self) -> bool {
        self.records == 0
    }

    /// Records in the file.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// The payload CRC-32 of the last record (0 when none).
    pub fn last_crc(&self) -> u32 {
        self.last_crc
    }

    /// Appends one record as one frame and waits until it is on disk
    /// ([`JournalWriter::append_all`]).
    pub fn append(&mut self, rec: &SampleRecord) -> Result<(), MonteCarloError> {
        self.append_all(std::slice::from_ref(rec))
    }

    /// Appends records (the next in sample order) as frames in one write,
    /// and waits until they are on disk: one `sync_data` for the lot, so
    /// a group of lock-step samples costs one disk flush, not one each. On
    /// failure all of them are rolled back and the writer refuses any
    /// further record ([`MonteCarloError::JournalWrite`] says which).
    pub fn append_all(&mut self, recs: &[SampleRecord]) -> Result<(), MonteCarloError> {
        let Some(first) = recs.first() else {
            return Ok(());
        };
        if let Some(why) = &self.failed {
            return Err(MonteCarloError::JournalStopped {
                path: self.path.clone(),
                sample: first.sample,
                why: why.clone(),
            });
        }
        let mut frames = Vec::new();
        let mut last_crc = self.last_crc;
        for rec in recs {
            let frame = encode_record(rec).map_err(|e| MonteCarloError::output(&self.path, e))?;
            let tail: [u8; 4] = frame[frame.len() - 4..].try_into().expect("4 bytes");
            last_crc = u32::from_le_bytes(tail);
            frames.extend(frame);
        }
        match self
            .file
            .write_all(&frames)
            .and_then(|()| self.file.sync_data())
        {
            Ok(()) => {
                self.len += frames.len() as u64;
                self.records += recs.len() as u64;
                self.last_crc = last_crc;
                Ok(())
            }
            Err(source) => {
                // Cut whatever part of the frame reached the file.
                let rolled_back = self
                    .file
                    .set_len(self.len)
                    .and_then(|()| self.file.sync_data())
                    .is_ok();
                self.failed = Some(source.to_string());
                Err(MonteCarloError::JournalWrite {
                    path: self.path.clone(),
                    sample: first.sample,
                    records: self.records,
                    rolled_back,
                    source,
                })
            }
        }
    }
}

/// Writes a whole journal atomically from records in sample order (the
/// journal of a merged batch), streaming: nothing of its size is held.
pub fn write_journal(
    dir: &Path,
    records: impl IntoIterator<Item = Result<SampleRecord, MonteCarloError>>,
) -> Result<(), MonteCarloError> {
    let path = samples_path(dir);
    let mut f = AtomicFile::create(&path).map_err(|e| MonteCarloError::output(&path, e))?;
    for r in records {
        let frame = encode_record(&r?).map_err(|e| MonteCarloError::output(&path, e))?;
        f.write_all(&frame)
            .map_err(|e| MonteCarloError::io(&path, e))?;
    }
    f.commit().map_err(|e| MonteCarloError::output(&path, e))
}
