//! The per-run table: one row per (sample, controller), samples
//! increasing, in `samples.csv`, `samples.parquet` or both
//! ([`TableFormat`]). Both files have the same columns ([`columns`]) with
//! the same values: one list of typed cells ([`cells`]) feeds both
//! writers, so they cannot drift apart.
//!
//! In Parquet the types are the cells' own: `UINT_64` integers, UTF-8
//! strings, `DOUBLE` floats and booleans, nullable where the CSV leaves a
//! cell empty. Rows go out in row groups of [`ROWS_PER_GROUP`] (snappy
//! compressed), so memory stays flat whatever the batch's size.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;

use parquet::basic::{Compression, IntType, LogicalType, Repetition, Type as PhysicalType};
use parquet::data_type::ByteArray;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use sim_runner::Scenario;
use sim_runner::output::AtomicFile;

use crate::MonteCarloError;
use crate::sample::{SampleRecord, SampleRun};

/// The type of a column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// An unsigned integer (CSV: decimal; Parquet: `INT64` as `UINT_64`).
    U64,
    /// A string.
    Text,
    /// A string that may be missing (CSV: empty; Parquet: null).
    OptText,
    /// A float (CSV: shortest round-trip form; Parquet: `DOUBLE`).
    F64,
    /// A float that may be missing.
    OptF64,
    /// A boolean that may be missing (CSV: `true`, `false` or empty).
    OptBool,
}

/// One column of the table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColumnDef {
    /// Its name (the CSV header, the Parquet field).
    pub name: String,
    /// Its type.
    pub kind: Kind,
}

/// One cell of a row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cell<'a> {
    /// [`Kind::U64`].
    U64(u64),
    /// [`Kind::Text`].
    Text(&'a str),
    /// [`Kind::OptText`].
    OptText(Option<&'a str>),
    /// [`Kind::F64`].
    F64(f64),
    /// [`Kind::OptF64`].
    OptF64(Option<f64>),
    /// [`Kind::OptBool`].
    OptBool(Option<bool>),
}

/// A column of every table: its name, type and cell, read from the run's
/// record (its seed is the batch's master seed).
struct RunColumn {
    name: &'static str,
    kind: Kind,
    cell: for<'a> fn(&'a SampleRecord, &'a SampleRun, u64) -> Cell<'a>,
}

macro_rules! column {
    ($name:literal, $kind:ident, |$rec:ident, $run:ident, $seed:ident| $cell:expr) => {
        RunColumn {
            name: $name,
            kind: Kind::$kind,
            cell: |$rec, $run, $seed| {
                let _ = (&$rec, &$run, &$seed);
                $cell
            },
        }
    };
}

/// The columns every table has, in order: the run's identity and outcome,
/// then its [`Metrics`](closed_loop::Metrics) (all but the per-axis
/// convergence times), with `converged_by_t_s` beside the convergence time.
const RUN_COLUMNS: [RunColumn; 23] = [
    column!("sample", U64, |rec, r, seed| Cell::U64(rec.sample)),
    column!("seed", U64, |rec, r, seed| Cell::U64(seed)),
    column!("label", Text, |rec, r, seed| Cell::Text(&r.label)),
    column!("controller", Text, |rec, r, seed| Cell::Text(&r.controller)),
    column!("outcome", Text, |rec, r, seed| Cell::Text(&r.outcome)),
    column!("diverged_at_s", OptF64, |rec, r, seed| Cell::OptF64(
        r.diverged_at_s
    )),
    column!("why", OptText, |rec, r, seed| Cell::OptText(
        r.why.as_deref()
    )),
    column!("convergence_time_s", OptF64, |rec, r, seed| Cell::OptF64(
        r.metrics.convergence_time_s
    )),
    column!("attitude_convergence_s", OptF64, |rec, r, seed| {
        Cell::OptF64(r.metrics.attitude_convergence_s)
    }),
    column!("converged_by_t_s", OptBool, |rec, r, seed| Cell::OptBool(
        r.converged_by_t_s
    )),
    column!("iae", F64, |rec, r, seed| Cell::F64(r.metrics.iae)),
    column!("ise", F64, |rec, r, seed| Cell::F64(r.metrics.ise)),
    column!("peak_tau1", F64, |rec, r, seed| Cell::F64(
        r.metrics.peak_tau[0]
    )),
    column!("peak_tau2", F64, |rec, r, seed| Cell::F64(
        r.metrics.peak_tau[1]
    )),
    column!("peak_tau3", F64, |rec, r, seed| Cell::F64(
        r.metrics.peak_tau[2]
    )),
    column!("peak_tau4", F64, |rec, r, seed| Cell::F64(
        r.metrics.peak_tau[3]
    )),
    column!("peak_tau5", F64, |rec, r, seed| Cell::F64(
        r.metrics.peak_tau[4]
    )),
    column!("peak_tau6", F64, |rec, r, seed| Cell::F64(
        r.metrics.peak_tau[5]
    )),
    column!("control_energy", F64, |rec, r, seed| Cell::F64(
        r.metrics.control_energy
    )),
    column!("chattering", F64, |rec, r, seed| Cell::F64(
        r.metrics.chattering
    )),
    column!("guard_activations", U64, |rec, r, seed| Cell::U64(
        r.metrics.guard_activations
    )),
    column!("final_position_error_m", F64, |rec, r, seed| Cell::F64(
        r.metrics.final_position_error_m
    )),
    column!("steps", U64, |rec, r, seed| Cell::U64(r.steps)),
];

/// The columns a batch with non-ideal actuators adds.
const ACTUATOR_COLUMNS: [RunColumn; 2] = [
    column!("mean_residual", OptF64, |rec, r, seed| Cell::OptF64(
        r.mean_residual
    )),
    column!("time_at_limits_s", OptF64, |rec, r, seed| Cell::OptF64(
        r.time_at_limits_s
    )),
];

/// The columns of the table of `scenario`'s batch: the run's metrics,
/// the actuator metrics when the actuators are not ideal, then each
/// dispersion parameter's true value and its factor (`f_` prefix).
pub fn columns(scenario: &Scenario) -> Vec<ColumnDef> {
    let col = |name: &str, kind| ColumnDef {
        name: name.to_string(),
        kind,
    };
    let actuated = !scenario.actuators.is_ideal();
    let mut c: Vec<ColumnDef> = run_columns(actuated).map(|r| col(r.name, r.kind)).collect();
    let params = &scenario.dispersion.params;
    c.extend(params.iter().map(|p| col(p.name(), Kind::F64)));
    c.extend(
        params
            .iter()
            .map(|p| col(&format!("f_{}", p.name()), Kind::F64)),
    );
    c
}

fn run_columns(actuated: bool) -> impl Iterator<Item = &'static RunColumn> {
    let extra: &'static [RunColumn] = if actuated { &ACTUATOR_COLUMNS } else { &[] };
    RUN_COLUMNS.iter().chain(extra)
}

/// The names of [`columns`]: the header of `samples.csv`.
pub fn header(scenario: &Scenario) -> Vec<String> {
    columns(scenario).into_iter().map(|c| c.name).collect()
}

/// The row of `run` (one of `rec`'s), in [`columns`]' order, into `out`.
pub fn cells<'a>(
    seed: u64,
    actuated: bool,
    rec: &'a SampleRecord,
    run: &'a SampleRun,
    out: &mut Vec<Cell<'a>>,
) {
    out.clear();
    out.extend(run_columns(actuated).map(|c| (c.cell)(rec, run, seed)));
    out.extend(rec.values.iter().map(|&v| Cell::F64(v)));
    out.extend(rec.factors.iter().map(|&v| Cell::F64(v)));
}

/// Which files hold the table.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TableFormat {
    /// `samples.csv` for a batch of up to [`PARQUET_ABOVE`] samples,
    /// `samples.parquet` above (a CSV of ten million samples takes 20 GB).
    #[default]
    Auto,
    /// `samples.csv` only.
    Csv,
    /// `samples.parquet` only.
    Parquet,
    /// Both.
    Both,
}

/// Samples of a batch above which [`TableFormat::Auto`] writes Parquet
/// instead of CSV (about 200 MB of CSV with three controllers).
pub const PARQUET_ABOVE: u64 = 100_000;

impl TableFormat {
    /// Whether a batch of `samples` (all shards) writes each file:
    /// `(csv, parquet)`.
    pub fn files(self, samples: u64) -> (bool, bool) {
        match self {
            TableFormat::Auto => (samples <= PARQUET_ABOVE, samples > PARQUET_ABOVE),
            TableFormat::Csv => (true, false),
            TableFormat::Parquet => (false, true),
            TableFormat::Both => (true, true),
        }
    }
}

impl fmt::Display for TableFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            TableFormat::Auto => "auto",
            TableFormat::Csv => "csv",
            TableFormat::Parquet => "parquet",
            TableFormat::Both => "both",
        })
    }
}

impl FromStr for TableFormat {
    type Err = MonteCarloError;

    fn from_str(s: &str) -> Result<Self, MonteCarloError> {
        match s.trim() {
            "auto" => Ok(TableFormat::Auto),
            "csv" => Ok(TableFormat::Csv),
            "parquet" => Ok(TableFormat::Parquet),
            "both" => Ok(TableFormat::Both),
            _ => Err(MonteCarloError::invalid(
                "--table",
                s,
                format!(
                    "expected auto, csv, parquet or both (auto: CSV up to {PARQUET_ABOVE} samples, Parquet above)"
                ),
            )),
        }
    }
}

/// Writes `samples.csv` row by row as records come (in sample order), to
/// a temporary file renamed into place by [`CsvRows::commit`].
pub(crate) struct CsvRows<W: std::io::Write> {
    w: csv::Writer<W>,
    path: PathBuf,
    seed: u64,
    actuated: bool,
    row: Vec<String>,
}

impl<W: std::io::Write> CsvRows<W> {
    fn new(w: W, path: &Path, scenario: &Scenario, seed: u64) -> Result<Self, MonteCarloError> {
        let header = header(scenario);
        let mut w = csv::Writer::from_writer(w);
        w.write_record(&header)
            .map_err(|e| MonteCarloError::output(path, e))?;
        Ok(CsvRows {
            w,
            path: path.to_path_buf(),
            seed,
            actuated: !scenario.actuators.is_ideal(),
            row: Vec::with_capacity(header.len()),
        })
    }

    /// The rows of one record.
    pub(crate) fn push(&mut self, rec: &SampleRecord) -> Result<(), MonteCarloError> {
        let mut row = Vec::with_capacity(self.row.capacity());
        for r in &rec.runs {
            cells(self.seed, self.actuated, rec, r, &mut row);
            self.row.clear();
            self.row.extend(row.iter().map(|c| match *c {
                Cell::U64(v) => v.to_string(),
                Cell::Text(s) => s.to_string(),
                Cell::OptText(s) => s.unwrap_or_default().to_string(),
                Cell::F64(v) => v.to_string(),
                Cell::OptF64(v) => v.map_or(String::new(), |v| v.to_string()),
                Cell::OptBool(b) => b.map_or(String::new(), |b| b.to_string()),
            }));
            self.w
                .write_record(&self.row)
                .map_err(|e| MonteCarloError::output(&self.path, e))?;
        }
        Ok(())
    }

    fn finish(self) -> Result<W, MonteCarloError> {
        let path = self.path;
        self.w
            .into_inner()
            .map_err(|e| MonteCarloError::output(&path, e.into_error()))
    }
}

impl CsvRows<AtomicFile> {
    /// Starts `samples.csv` at `path`.
    pub(crate) fn create(
        path: &Path,
        scenario: &Scenario,
        seed: u64,
    ) -> Result<Self, MonteCarloError> {
        let f = AtomicFile::create(path).map_err(|e| MonteCarloError::output(path, e))?;
        CsvRows::new(f, path, scenario, seed)
    }

    /// Flushes and renames into place.
    pub(crate) fn commit(self) -> Result<(), MonteCarloError> {
        let path = self.path.clone();
        self.finish()?
            .commit()
            .map_err(|e| MonteCarloError::output(&path, e))
    }
}

/// `samples.csv` of `records` (sorted by sample) in memory.
pub fn samples_csv(
    scenario: &Scenario,
    seed: u64,
    records: &[SampleRecord],
) -> Result<Vec<u8>, MonteCarloError> {
    let path = Path::new("samples.csv");
    let mut rows = CsvRows::new(Vec::new(), path, scenario, seed)?;
    for r in records {
        rows.push(r)?;
    }
    rows.finish()
}

/// Rows per Parquet row group: about 11,000 samples of three controllers,
/// some 13 MB of column buffers with the paper's 26 parameter columns.
pub const ROWS_PER_GROUP: usize = 32_768;

/// One column's values of the row group being filled, with the
/// definition levels (1 present, 0 null) of a nullable column.
enum Buffer {
    U64(Vec<i64>),
    Text(Vec<ByteArray>, Vec<i16>),
    F64(Vec<f64>, Vec<i16>),
    Bool(Vec<bool>, Vec<i16>),
}

impl Buffer {
    fn new(kind: Kind) -> Self {
        match kind {
            Kind::U64 => Buffer::U64(Vec::new()),
            Kind::Text | Kind::OptText => Buffer::Text(Vec::new(), Vec::new()),
            Kind::F64 | Kind::OptF64 => Buffer::F64(Vec::new(), Vec::new()),
            Kind::OptBool => Buffer::Bool(Vec::new(), Vec::new()),
        }
    }

    fn push(&mut self, cell: Cell<'_>) {
        fn opt<T>(vals: &mut Vec<T>, def: &mut Vec<i16>, v: Option<T>) {
            def.push(i16::from(v.is_some()));
            vals.extend(v);
        }
        match (self, cell) {
            // UINT_64 is stored in INT64's bits.
            (Buffer::U64(v), Cell::U64(x)) => v.push(x as i64),
            (Buffer::Text(v, _), Cell::Text(s)) => v.push(ByteArray::from(s)),
            (Buffer::Text(v, d), Cell::OptText(s)) => opt(v, d, s.map(ByteArray::from)),
            (Buffer::F64(v, _), Cell::F64(x)) => v.push(x),
            (Buffer::F64(v, d), Cell::OptF64(x)) => opt(v, d, x),
            (Buffer::Bool(v, d), Cell::OptBool(b)) => opt(v, d, b),
            _ => unreachable!("cells() and columns() list the same kinds"),
        }
    }
}

/// Writes `samples.parquet` row group by row group as records come (in
/// sample order), to a temporary file renamed into place by
/// [`ParquetRows::commit`].
pub(crate) struct ParquetRows {
    writer: SerializedFileWriter<AtomicFile>,
    path: PathBuf,
    seed: u64,
    actuated: bool,
    kinds: Vec<Kind>,
    buffers: Vec<Buffer>,
    rows: usize,
    rows_per_group: usize,
}

fn parquet_error(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> MonteCarloError + '_ {
    move |e| MonteCarloError::output(path, e)
}

impl ParquetRows {
    /// Starts `samples.parquet` at `path`; its key-value metadata names
    /// the scenario and the seed.
    pub(crate) fn create(
        path: &Path,
        scenario: &Scenario,
        seed: u64,
    ) -> Result<Self, MonteCarloError> {
        let columns = columns(scenario);
        let fields = columns
            .iter()
            .map(|c| {
                let (physical, logical, repetition) = match c.kind {
                    Kind::U64 => (
                        PhysicalType::INT64,
                        Some(LogicalType::Integer(IntType {
                            bit_width: 64,
                            is_signed: false,
                        })),
                        Repetition::REQUIRED,
                    ),
                    Kind::Text => (
                        PhysicalType::BYTE_ARRAY,
                        Some(LogicalType::String),
                        Repetition::REQUIRED,
                    ),
                    Kind::OptText => (
                        PhysicalType::BYTE_ARRAY,
                        Some(LogicalType::String),
                        Repetition::OPTIONAL,
                    ),
                    Kind::F64 => (PhysicalType::DOUBLE, None, Repetition::REQUIRED),
                    Kind::OptF64 => (PhysicalType::DOUBLE, None, Repetition::OPTIONAL),
                    Kind::OptBool => (PhysicalType::BOOLEAN, None, Repetition::OPTIONAL),
                };
                Type::primitive_type_builder(&c.name, physical)
                    .with_repetition(repetition)
                    .with_logical_type(logical)
                    .build()
                    .map(Arc::new)
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(parquet_error(path))?;
        let schema = Type::group_type_builder("samples")
            .with_fields(fields)
            .build()
            .map_err(parquet_error(path))?;
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_key_value_metadata(Some(vec![
                KeyValue::new("airship_smc.scenario".into(), scenario.name.clone()),
                KeyValue::new("airship_smc.seed".into(), seed.to_string()),
            ]))
            .build();
        let file = AtomicFile::create(path).map_err(|e| MonteCarloError::output(path, e))?;
        let writer = SerializedFileWriter::new(file, Arc::new(schema), Arc::new(props))
            .map_err(parquet_error(path))?;
        Ok(ParquetRows {
            writer,
            path: path.to_path_buf(),
            seed,
            actuated: !scenario.actuators.is_ideal(),
            kinds: columns.iter().map(|c| c.kind).collect(),
            buffers: columns.iter().map(|c| Buffer::new(c.kind)).collect(),
            rows: 0,
            rows_per_group: ROWS_PER_GROUP,
        })
    }

    /// The rows of one record.
    pub(crate) fn push(&mut self, rec: &SampleRecord) -> Result<(), MonteCarloError> {
        let mut row = Vec::with_capacity(self.kinds.len());
        for r in &rec.runs {
            cells(self.seed, self.actuated, rec, r, &mut row);
            for (b, &c) in self.buffers.iter_mut().zip(&row) {
                b.push(c);
            }
            self.rows += 1;
            if self.rows == self.rows_per_group {
                self.flush()?;
            }
        }
        Ok(())
    }

    /// Writes the buffered rows as one row group.
    fn flush(&mut self) -> Result<(), MonteCarloError> {
        if self.rows == 0 {
            return Ok(());
        }
        let err = parquet_error(&self.path);
        let mut group = self.writer.next_row_group().map_err(&err)?;
        let mut buffers = self.buffers.iter_mut().zip(&self.kinds);
        while let Some(mut col) = group.next_column().map_err(&err)? {
            let (b, &kind) = buffers.next().expect("one buffer per column");
            let nullable = matches!(kind, Kind::OptText | Kind::OptF64 | Kind::OptBool);
            match b {
                Buffer::U64(v) => {
                    col.typed::<parquet::data_type::Int64Type>()
                        .write_batch(v, None, None)
                        .map_err(&err)?;
                    v.clear();
                }
                Buffer::Text(v, d) => {
                    col.typed::<parquet::data_type::ByteArrayType>()
                        .write_batch(v, nullable.then_some(d.as_slice()), None)
                        .map_err(&err)?;
                    v.clear();
                    d.clear();
                }
                Buffer::F64(v, d) => {
                    col.typed::<parquet::data_type::DoubleType>()
                        .write_batch(v, nullable.then_some(d.as_slice()), None)
                        .map_err(&err)?;
                    v.clear();
                    d.clear();
                }
                Buffer::Bool(v, d) => {
                    col.typed::<parquet::data_type::BoolType>()
                        .write_batch(v, nullable.then_some(d.as_slice()), None)
                        .map_err(&err)?;
                    v.clear();
                    d.clear();
                }
            }
            col.close().map_err(&err)?;
        }
        group.close().map_err(&err)?;
        self.rows = 0;
        Ok(())
    }

    /// Writes the last row group and the footer, flushes and renames into
    /// place.
    pub(crate) fn commit(mut self) -> Result<(), MonteCarloError> {
        self.flush()?;
        let path = self.path.clone();
        let file = self.writer.into_inner().map_err(parquet_error(&path))?;
        file.commit().map_err(|e| MonteCarloError::output(&path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::{Field, Row};

    /// Real records of a short paper batch, with the cases the columns
    /// must carry: a diverged run with its reason, missing values, a seed
    /// beyond `i64::MAX`.
    fn records() -> (Scenario, Vec<SampleRecord>) {
        let mut scenario = Scenario::paper();
        scenario.sim.t_end_s = 0.05;
        let prepared = scenario.prepare().unwrap();
        let mut recs: Vec<SampleRecord> = (0..4)
            .map(|k| crate::run_sample(&scenario, &prepared, 9, k).unwrap())
            .collect();
        let r = &mut recs[1].runs[2];
        r.outcome = "diverged".into();
        r.diverged_at_s = Some(0.03);
        r.why = Some("non-finite state, \"quoted\", with a comma".into());
        recs[2].runs[1].metrics.convergence_time_s = Some(0.04);
        recs[2].runs[1].converged_by_t_s = Some(true);
        recs[3].runs[0].metrics.iae = f64::NAN;
        (scenario, recs)
    }

    fn rows(path: &Path) -> (usize, Vec<Row>) {
        let reader = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
        let groups = reader.metadata().num_row_groups();
        let rows = reader
            .get_row_iter(None)
            .unwrap()
            .map(Result::unwrap)
            .collect();
        (groups, rows)
    }

    /// Every cell read back from Parquet is the cell written, bit for bit,
    /// with the column's type, across several row groups.
    #[test]
    fn parquet_reads_back_cell_for_cell() {
        let (scenario, recs) = records();
        let seed = u64::MAX - 1;
        let dir = std::env::temp_dir().join(format!("montecarlo-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("samples.parquet");
        let mut w = ParquetRows::create(&path, &scenario, seed).unwrap();
        w.rows_per_group = 5;
        for r in &recs {
            w.push(r).unwrap();
        }
        w.commit().unwrap();
        let (groups, got) = rows(&path);
        let n_rows = recs.len() * scenario.controllers.len();
        assert_eq!(groups, n_rows.div_ceil(5));
        assert_eq!(got.len(), n_rows);
        let cols = columns(&scenario);
        let mut want = Vec::new();
        let mut i = 0;
        for rec in &recs {
            for run in &rec.runs {
                cells(seed, false, rec, run, &mut want);
                let row: Vec<(&String, &Field)> = got[i].get_column_iter().collect();
                assert_eq!(row.len(), cols.len());
                for ((c, cell), (name, field)) in cols.iter().zip(&want).zip(row) {
                    assert_eq!(&c.name, name);
                    let ok = match (*cell, field) {
                        (Cell::U64(a), Field::ULong(b)) => a == *b,
                        (Cell::Text(a), Field::Str(b)) => a == b,
                        (Cell::OptText(Some(a)), Field::Str(b)) => a == b,
                        (Cell::F64(a), Field::Double(b))
                        | (Cell::OptF64(Some(a)), Field::Double(b)) => a.to_bits() == b.to_bits(),
                        (Cell::OptBool(Some(a)), Field::Bool(b)) => a == *b,
                        (
                            Cell::OptText(None) | Cell::OptF64(None) | Cell::OptBool(None),
                            Field::Null,
                        ) => true,
                        _ => false,
                    };
                    assert!(ok, "row {i}, {name}: wrote {cell:?}, read {field:?}");
                }
                i += 1;
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The CSV writes the same cells as text: a row of `samples_csv`
    /// parses back to the cells.
    #[test]
    fn csv_rows_are_the_cells_as_text() {
        let (scenario, recs) = records();
        let csv = samples_csv(&scenario, 3, &recs).unwrap();
        let mut r = csv::Reader::from_reader(&csv[..]);
        assert_eq!(
            r.headers().unwrap().iter().collect::<Vec<_>>(),
            header(&scenario)
        );
        let got: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
        let mut want = Vec::new();
        cells(3, false, &recs[1], &recs[1].runs[2], &mut want);
        let row = &got[5];
        assert_eq!(&row[4], "diverged");
        assert_eq!(&row[6], recs[1].runs[2].why.as_deref().unwrap());
        for (cell, text) in want.iter().zip(row.iter()) {
            if let Cell::F64(v) = cell {
                assert_eq!(text.parse::<f64>().unwrap().to_bits(), v.to_bits());
            }
        }
        assert_eq!(&got[9][10], "NaN");
    }

    #[test]
    fn table_formats_parse_and_choose_by_size() {
        for f in ["auto", "csv", "parquet", "both"] {
            assert_eq!(f.parse::<TableFormat>().unwrap().to_string(), f);
        }
        let e = "xlsx".parse::<TableFormat>().unwrap_err().to_string();
        assert!(
            e.contains("--table") && e.contains("auto, csv, parquet or both"),
            "{e}"
        );
        assert_eq!(TableFormat::Auto.files(PARQUET_ABOVE), (true, false));
        assert_eq!(TableFormat::Auto.files(PARQUET_ABOVE + 1), (false, true));
        assert_eq!(TableFormat::Both.files(1), (true, true));
    }
}
