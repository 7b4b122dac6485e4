//! The toolkit's flight-log format (docs/identification.md#the-flight-log-format):
//! a CSV file (optionally gzip-compressed, `.csv.gz`) with a header row, or
//! a Parquet file (`.parquet`, uncompressed or Snappy) with the same
//! columns as numbers (double, float or integer). Rows are numbered as in
//! the CSV form: the header is row 1, so a Parquet file's record `k`
//! (from 1) is row `k + 1`.
//!
//! | column | unit | |
//! |---|---|---|
//! | `t_s` | s | required, strictly increasing |
//! | `x_m`, `y_m`, `z_m` | m | required, earth frame NED |
//! | `roll_rad`, `pitch_rad`, `yaw_rad` | rad | required, ZYX Euler angles |
//! | `u_m_s`, `v_m_s`, `w_m_s`, `p_rad_s`, `q_rad_s`, `r_rad_s` | m/s, rad/s | optional, all or none: body velocity |
//! | `tau_x_n` ... `tau_n_n_m` | N, N·m | the inputs as the body wrench about the model's origin (all six), or |
//! | `thrust_<name>_n` | N | the inputs as the thrusts of a scenario's `Thrusters` layout, by name |
//!
//! Any other column is refused (a typo would otherwise drop an input). A
//! step longer than [`GAP_FACTOR`] times the log's median step is a gap:
//! the log is split there into segments, each replayed on its own. A
//! segment needs at least two rows.
//!
//! **Per-flight constants** (what was known of the airship on that flight
//! alone: a payload's mass, where a movable gondola was) sit beside the
//! log in `<name>.constants.csv` ([`constants_path`]), with the header
//! `name,value` and one row per parameter, named as a scenario writes it
//! (`m_kg`, `z_g_m`, `i_xz_kg_m2`, `aero.drag[1]`) or as a thruster's
//! position, `thrusters.<name>.position_m[i]` (`i` = 0, 1, 2). They replace
//! the base scenario's values for that flight only, wherever it is
//! replayed or fitted; a fitted parameter cannot be one.

use std::io::Read;
use std::path::{Path, PathBuf};

use airship_model::Vec6;

use crate::IdentifyError;

/// A step longer than this many median steps splits a log.
pub const GAP_FACTOR: f64 = 1.5;

/// The pose columns, in `eta` order.
pub const POSE_COLUMNS: [&str; 6] = ["x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad"];

/// The body-velocity columns, in `V` order.
pub const VELOCITY_COLUMNS: [&str; 6] =
    ["u_m_s", "v_m_s", "w_m_s", "p_rad_s", "q_rad_s", "r_rad_s"];

/// The body-wrench columns, in `tau` order.
pub const WRENCH_COLUMNS: [&str; 6] = [
    "tau_x_n",
    "tau_y_n",
    "tau_z_n",
    "tau_k_n_m",
    "tau_m_n_m",
    "tau_n_n_m",
];

/// What drove the airship, one row per logged time.
#[derive(Clone, Debug, PartialEq)]
pub enum Inputs {
    /// The body wrench `tau` about the model's origin, N and N·m.
    Wrench(Vec<Vec6>),
    /// The thrusts of a `Thrusters` layout, N: `values[k][j]` is thruster
    /// `names[j]` at row `k`.
    Thrusts {
        /// The thrusters' names, as in the scenario's layout.
        names: Vec<String>,
        /// One row of thrusts per logged time.
        values: Vec<Vec<f64>>,
    },
}

/// A flight log, validated: strictly increasing time, finite values, every
/// column present, split at its gaps.
#[derive(Clone, Debug, PartialEq)]
pub struct FlightLog {
    /// Its name in reports (the file's stem unless set).
    pub name: String,
    /// Where it was read from.
    pub path: PathBuf,
    /// Time of each row, s.
    pub t_s: Vec<f64>,
    /// Pose `eta` of each row (m, rad).
    pub eta: Vec<Vec6>,
    /// Body velocity `V` of each row, if logged.
    pub nu: Option<Vec<Vec6>>,
    /// The inputs.
    pub inputs: Inputs,
    /// Row ranges `[start, end)` between gaps, each at least two rows.
    pub segments: Vec<std::ops::Range<usize>>,
    /// The per-flight constants read beside it (none unless its
    /// `.constants.csv` exists), in the file's order.
    pub constants: Vec<Constant>,
}

/// One per-flight constant: a parameter's value on this flight, and where
/// it was given (for messages).
#[derive(Clone, Debug, PartialEq)]
pub struct Constant {
    /// The parameter, named as a scenario writes it
    /// (`z_g_m`, `thrusters.left.position_m[2]`).
    pub name: String,
    /// Its value on this flight, in the parameter's unit.
    pub value: f64,
    /// The file it came from: the constants file, or the log itself when
    /// its reader derived the constant from a column (the RGBlimp's
    /// gondola).
    pub path: PathBuf,
    /// Its row there (the header is row 1).
    pub row: usize,
    /// The column it is named in (`name` in a constants file).
    pub column: String,
}

impl Constant {
    /// The error `reason` about this constant, at its file, row and column.
    pub fn error(&self, reason: impl Into<String>) -> IdentifyError {
        IdentifyError::log(&self.path, Some(self.row), Some(&self.column), reason)
    }
}

impl FlightLog {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether it has no rows (never, once read).
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Reads a log in the toolkit's format (`.csv`, `.csv.gz` or
    /// `.parquet`).
    pub fn read(path: &Path) -> Result<FlightLog, IdentifyError> {
        let (header, rows) = read_table(path)?;
        let mut log = parse(path, &header, &rows)?;
        log.constants = read_constants(path)?;
        Ok(log)
    }

    /// Builds a log from its columns, with the same checks as a file (rows
    /// are numbered from 1, as in a file after its header). `path` names it
    /// in messages.
    pub fn from_columns(
        path: &Path,
        t_s: Vec<f64>,
        eta: Vec<Vec6>,
        nu: Option<Vec<Vec6>>,
        inputs: Inputs,
    ) -> Result<FlightLog, IdentifyError> {
        let n = t_s.len();
        let lens_ok = eta.len() == n
            && nu.as_ref().is_none_or(|v| v.len() == n)
            && match &inputs {
                Inputs::Wrench(w) => w.len() == n,
                Inputs::Thrusts { names, values } => {
                    values.len() == n && values.iter().all(|r| r.len() == names.len())
                }
            };
        if !lens_ok {
            return Err(IdentifyError::log(
                path,
                None,
                None,
                "columns of different lengths",
            ));
        }
        let bad = |row: usize, column: &str, v: f64| {
            IdentifyError::log(
                path,
                Some(row + 2),
                Some(column),
                format!("{v} is not finite"),
            )
        };
        for k in 0..n {
            if !t_s[k].is_finite() {
                return Err(bad(k, "t_s", t_s[k]));
            }
            for (i, c) in POSE_COLUMNS.iter().enumerate() {
                if !eta[k][i].is_finite() {
                    return Err(bad(k, c, eta[k][i]));
                }
            }
            if let Some(nu) = &nu {
                for (i, c) in VELOCITY_COLUMNS.iter().enumerate() {
                    if !nu[k][i].is_finite() {
                        return Err(bad(k, c, nu[k][i]));
                    }
                }
            }
            match &inputs {
                Inputs::Wrench(w) => {
                    for (i, c) in WRENCH_COLUMNS.iter().enumerate() {
                        if !w[k][i].is_finite() {
                            return Err(bad(k, c, w[k][i]));
                        }
                    }
                }
                Inputs::Thrusts { names, values } => {
                    for (j, name) in names.iter().enumerate() {
                        if !values[k][j].is_finite() {
                            return Err(bad(k, &format!("thrust_{name}_n"), values[k][j]));
                        }
                    }
                }
            }
        }
        let segments = segments(path, &t_s)?;
        Ok(FlightLog {
            name: log_name(path),
            path: path.to_path_buf(),
            t_s,
            eta,
            nu,
            inputs,
            segments,
            constants: Vec::new(),
        })
    }

    /// Writes the log in the toolkit's format (CSV, shortest round-trip
    /// decimals, so reading it back gives the same bits).
    pub fn to_csv(&self) -> String {
        let mut header: Vec<String> = vec!["t_s".into()];
        header.extend(POSE_COLUMNS.iter().map(|s| s.to_string()));
        if self.nu.is_some() {
            header.extend(VELOCITY_COLUMNS.iter().map(|s| s.to_string()));
        }
        match &self.inputs {
            Inputs::Wrench(_) => header.extend(WRENCH_COLUMNS.iter().map(|s| s.to_string())),
            Inputs::Thrusts { names, .. } => {
                header.extend(names.iter().map(|n| format!("thrust_{n}_n")))
            }
        }
        let mut out = header.join(",");
        out.push('\n');
        for k in 0..self.len() {
            let mut row: Vec<String> = vec![self.t_s[k].to_string()];
            row.extend(self.eta[k].iter().map(|x| x.to_string()));
            if let Some(nu) = &self.nu {
                row.extend(nu[k].iter().map(|x| x.to_string()));
            }
            match &self.inputs {
                Inputs::Wrench(w) => row.extend(w[k].iter().map(|x| x.to_string())),
                Inputs::Thrusts { values, .. } => {
                    row.extend(values[k].iter().map(|x| x.to_string()))
                }
            }
            out.push_str(&row.join(","));
            out.push('\n');
        }
        out
    }
}

/// A log file's header and rows of numbers, whatever its format (told by
/// its name: `.parquet`, else CSV, gunzipped when it ends in `.gz`).
pub(crate) fn read_table(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), IdentifyError> {
    if path.extension().is_some_and(|e| e == "parquet") {
        parquet_table(path)
    } else {
        numeric_table(path, &read_text(path)?)
    }
}

/// A Parquet file's column names and its records as numbers.
fn parquet_table(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), IdentifyError> {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let file = std::fs::File::open(path).map_err(|e| IdentifyError::io(path, e))?;
    let bad =
        |e: parquet::errors::ParquetError| IdentifyError::log(path, None, None, e.to_string());
    let reader = SerializedFileReader::new(file).map_err(bad)?;
    let header: Vec<String> = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    check_unique(path, &header)?;
    let mut rows = Vec::new();
    for (k, rec) in reader.get_row_iter(None).map_err(bad)?.enumerate() {
        let row = k + 2;
        let rec = rec.map_err(|e| IdentifyError::log(path, Some(row), None, e.to_string()))?;
        let mut values = Vec::with_capacity(header.len());
        for (name, field) in rec.get_column_iter() {
            let v = match field {
                Field::Double(x) => *x,
                Field::Float(x) => f64::from(*x),
                Field::Int(x) => f64::from(*x),
                Field::Long(x) => *x as f64,
                Field::Null => f64::NAN,
                other => {
                    return Err(IdentifyError::log(
                        path,
                        Some(row),
                        Some(name),
                        format!("{other} is not a number"),
                    ));
                }
            };
            values.push(v);
        }
        rows.push(values);
    }
    Ok((header, rows))
}

fn check_unique(path: &Path, header: &[String]) -> Result<(), IdentifyError> {
    let mut seen = std::collections::BTreeSet::new();
    for h in header {
        if !seen.insert(h) {
            return Err(IdentifyError::log(
                path,
                Some(1),
                Some(h),
                "the column appears twice",
            ));
        }
    }
    Ok(())
}

/// A log's name: its file name without `.csv.gz`, `.csv` or `.parquet`.
fn log_name(path: &Path) -> String {
    let file = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    for ext in [".csv.gz", ".csv", ".parquet", ".gz"] {
        if let Some(stem) = file.strip_suffix(ext) {
            return stem.to_string();
        }
    }
    file
}

/// Where a log's per-flight constants are looked for: `<name>.constants.csv`
/// in the log's folder (`data_4.csv.gz` -> `data_4.constants.csv`).
pub fn constants_path(log: &Path) -> PathBuf {
    log.with_file_name(format!("{}.constants.csv", log_name(log)))
}

/// The per-flight constants beside the log at `log` (none when its
/// [`constants_path`] does not exist). Refused with the row and column: a
/// header other than `name,value`, an empty or repeated name, a value that
/// is not a finite number.
pub fn read_constants(log: &Path) -> Result<Vec<Constant>, IdentifyError> {
    let path = constants_path(log);
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = read_text(&path)?;
    let (mut reader, header) = csv_with_header(&path, &text)?;
    if header != ["name", "value"] {
        return Err(IdentifyError::log(
            &path,
            Some(1),
            None,
            format!(
                "the header is `{}`: a constants file has the header `name,value`",
                header.join(",")
            ),
        ));
    }
    let mut out: Vec<Constant> = Vec::new();
    for (k, rec) in reader.records().enumerate() {
        let row = k + 2;
        let rec = rec.map_err(|e| IdentifyError::log(&path, Some(row), None, e.to_string()))?;
        if rec.len() != 2 {
            return Err(IdentifyError::log(
                &path,
                Some(row),
                None,
                format!("{} fields: a constant is `name,value`", rec.len()),
            ));
        }
        let (name, field) = (rec[0].to_string(), &rec[1]);
        let at = |column: &str, reason: String| {
            IdentifyError::log(&path, Some(row), Some(column), reason)
        };
        if name.is_empty() {
            return Err(at("name", "the name is empty".into()));
        }
        if let Some(first) = out.iter().find(|c| c.name == name) {
            return Err(at(
                "name",
                format!("`{name}` is given twice (first on row {})", first.row),
            ));
        }
        let value = match field.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            _ => return Err(at("value", format!("`{field}` is not a finite number"))),
        };
        out.push(Constant {
            name,
            value,
            path: path.clone(),
            row,
            column: "name".into(),
        });
    }
    Ok(out)
}

/// A file's text, gunzipped when its name ends in `.gz`.
pub(crate) fn read_text(path: &Path) -> Result<String, IdentifyError> {
    let bytes = std::fs::read(path).map_err(|e| IdentifyError::io(path, e))?;
    if path.extension().is_some_and(|e| e == "gz") {
        let mut text = String::new();
        flate2::read::GzDecoder::new(&bytes[..])
            .read_to_string(&mut text)
            .map_err(|e| IdentifyError::io(path, e))?;
        Ok(text)
    } else {
        String::from_utf8(bytes).map_err(|e| IdentifyError::log(path, None, None, e.to_string()))
    }
}

/// A CSV reader over `text` (fields trimmed) and its header row.
fn csv_with_header<'t>(
    path: &Path,
    text: &'t str,
) -> Result<(csv::Reader<&'t [u8]>, Vec<String>), IdentifyError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| IdentifyError::log(path, Some(1), None, e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect();
    Ok((reader, header))
}

/// The header and the rows of a CSV text, every field parsed as a number;
/// a field that is not one is an error naming its row and column.
pub(crate) fn numeric_table(
    path: &Path,
    text: &str,
) -> Result<(Vec<String>, Vec<Vec<f64>>), IdentifyError> {
    let (mut reader, header) = csv_with_header(path, text)?;
    check_unique(path, &header)?;
    let mut rows = Vec::new();
    for (k, rec) in reader.records().enumerate() {
        let row = k + 2;
        let rec = rec.map_err(|e| IdentifyError::log(path, Some(row), None, e.to_string()))?;
        if rec.len() != header.len() {
            return Err(IdentifyError::log(
                path,
                Some(row),
                None,
                format!("{} fields, the header has {}", rec.len(), header.len()),
            ));
        }
        let mut values = Vec::with_capacity(rec.len());
        for (j, field) in rec.iter().enumerate() {
            let v: f64 = field.parse().map_err(|_| {
                IdentifyError::log(
                    path,
                    Some(row),
                    Some(&header[j]),
                    format!("`{field}` is not a number"),
                )
            })?;
            values.push(v);
        }
        rows.push(values);
    }
    Ok((header, rows))
}

/// A log from its table: the columns checked and mapped.
pub(crate) fn parse(
    path: &Path,
    header: &[String],
    rows: &[Vec<f64>],
) -> Result<FlightLog, IdentifyError> {
    let col = |name: &str| header.iter().position(|h| h == name);
    let need = |name: &str| {
        col(name)
            .ok_or_else(|| IdentifyError::log(path, Some(1), Some(name), "the column is missing"))
    };
    let t = need("t_s")?;
    let pose: Vec<usize> = POSE_COLUMNS
        .iter()
        .map(|c| need(c))
        .collect::<Result<_, _>>()?;
    let all_or_none = |cols: &[&str]| -> Result<Option<Vec<usize>>, IdentifyError> {
        let found: Vec<Option<usize>> = cols.iter().map(|c| col(c)).collect();
        if found.iter().all(Option::is_none) {
            return Ok(None);
        }
        match cols.iter().zip(&found).find(|(_, f)| f.is_none()) {
            Some((missing, _)) => Err(IdentifyError::log(
                path,
                Some(1),
                Some(missing),
                format!(
                    "the column is missing: {} come all together or not at all",
                    cols.join(", ")
                ),
            )),
            None => Ok(Some(found.into_iter().flatten().collect())),
        }
    };
    let vel = all_or_none(&VELOCITY_COLUMNS)?;
    let wrench = all_or_none(&WRENCH_COLUMNS)?;
    let thrusts: Vec<(usize, String)> = header
        .iter()
        .enumerate()
        .filter_map(|(j, h)| {
            h.strip_prefix("thrust_")
                .and_then(|r| r.strip_suffix("_n"))
                .filter(|n| !n.is_empty())
                .map(|n| (j, n.to_string()))
        })
        .collect();
    // Every column must be one of the format's.
    for (j, h) in header.iter().enumerate() {
        let known = j == t
            || pose.contains(&j)
            || vel.as_ref().is_some_and(|v| v.contains(&j))
            || wrench.as_ref().is_some_and(|v| v.contains(&j))
            || thrusts.iter().any(|(k, _)| *k == j);
        if !known {
            return Err(IdentifyError::log(
                path,
                Some(1),
                Some(h),
                "not a column of the flight-log format (t_s, the pose, optionally the body \
                 velocity, and tau_* or thrust_<name>_n: docs/identification.md)",
            ));
        }
    }
    let inputs = match (wrench, thrusts.is_empty()) {
        (Some(_), false) => {
            return Err(IdentifyError::log(
                path,
                Some(1),
                Some(&thrusts[0].1),
                "a log gives its inputs as the wrench (tau_*) or as thrusts (thrust_*), not both",
            ));
        }
        (None, true) => {
            return Err(IdentifyError::log(
                path,
                Some(1),
                Some("tau_x_n"),
                "no inputs: give the body wrench (tau_x_n .. tau_n_n_m) or thrusts (thrust_<name>_n)",
            ));
        }
        (Some(w), true) => Inputs::Wrench(rows.iter().map(|r| six(r, &w)).collect()),
        (None, false) => Inputs::Thrusts {
            names: thrusts.iter().map(|(_, n)| n.clone()).collect(),
            values: rows
                .iter()
                .map(|r| thrusts.iter().map(|(j, _)| r[*j]).collect())
                .collect(),
        },
    };
    FlightLog::from_columns(
        path,
        rows.iter().map(|r| r[t]).collect(),
        rows.iter().map(|r| six(r, &pose)).collect(),
        vel.map(|v| rows.iter().map(|r| six(r, &v)).collect()),
        inputs,
    )
}

fn six(row: &[f64], cols: &[usize]) -> Vec6 {
    std::array::from_fn(|i| row[cols[i]])
}

/// Checks that time strictly increases and splits it at its gaps.
fn segments(path: &Path, t: &[f64]) -> Result<Vec<std::ops::Range<usize>>, IdentifyError> {
    if t.len() < 2 {
        return Err(IdentifyError::log(
            path,
            None,
            None,
            format!("{} rows: a log needs at least two", t.len()),
        ));
    }
    for k in 1..t.len() {
        if t[k] <= t[k - 1] {
            return Err(IdentifyError::log(
                path,
                Some(k + 2),
                Some("t_s"),
                format!(
                    "time {} s after {} s on the row before: time must strictly increase",
                    t[k],
                    t[k - 1]
                ),
            ));
        }
    }
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let median = steps[steps.len() / 2];
    let mut out = Vec::new();
    let mut start = 0;
    for k in 1..t.len() {
        if t[k] - t[k - 1] > GAP_FACTOR * median {
            out.push(start..k);
            start = k;
        }
    }
    out.push(start..t.len());
    // A piece of a single row cannot be replayed: it is dropped.
    out.retain(|r| r.len() >= 2);
    Ok(out)
}
