//! The RGBlimp's flight files (Zhu, Cheng and Zhang, RA-L 2024; the ABNODE
//! repository, MIT licence; `data/rgblimp/README.md`), mapped to a
//! [`FlightLog`].
//!
//! A file has no time column: its rows are at 60 Hz. Its columns used here
//! are `p_1..3` (m, NED), `e_1..3` (roll, pitch, yaw, rad), `vb_1..3` and
//! `wb_1..3` (body velocity and rates), `rb_series_1..3` (the gondola's
//! position, m, a per-flight constant here), `Fl_series` and `Fr_series`
//! (the left and right thrusts, N, logged as thrusts `left` and `right`) and
//! `vb_dot_sim_*`, `wb_dot_sim_*` (the authors' first-principles model's
//! accelerations at each logged state, kept to check a port of it).

use std::path::Path;

use airship_model::Vec6;

use crate::flight_log::{Inputs, parse, read_table};
use crate::{FlightLog, IdentifyError};

/// The RGBlimp's logging rate, Hz.
pub const RATE_HZ: f64 = 60.0;

/// One RGBlimp flight.
#[derive(Clone, Debug, PartialEq)]
pub struct RgblimpFlight {
    /// The flight as a log in the toolkit's terms, with thrusts `left` and
    /// `right`.
    pub log: FlightLog,
    /// The gondola's position, m (the same in every row, or the file is
    /// refused: a moving gondola changes the airship, which this reader
    /// does not model).
    pub gondola_m: [f64; 3],
    /// The authors' model's body accelerations at each row,
    /// `(u_dot, ..., r_dot)`.
    pub model_acceleration: Vec<Vec6>,
}

/// Whether a header is an RGBlimp file's.
pub fn is_rgblimp_header(header: &[String]) -> bool {
    ["p_1", "e_1", "vb_1", "wb_1", "Fl_series", "Fr_series"]
        .iter()
        .all(|c| header.iter().any(|h| h == c))
}

/// Reads an RGBlimp flight file (`data_*.csv` or `.csv.gz`).
pub fn read(path: &Path) -> Result<RgblimpFlight, IdentifyError> {
    let (header, rows) = read_table(path)?;
    from_table(path, &header, &rows)
}

fn from_table(
    path: &Path,
    header: &[String],
    rows: &[Vec<f64>],
) -> Result<RgblimpFlight, IdentifyError> {
    let col = |name: &str| {
        header.iter().position(|h| h == name).ok_or_else(|| {
            IdentifyError::log(
                path,
                Some(1),
                Some(name),
                "the column is missing (an RGBlimp file has it)",
            )
        })
    };
    let cols = |names: [&str; 3]| -> Result<[usize; 3], IdentifyError> {
        Ok([col(names[0])?, col(names[1])?, col(names[2])?])
    };
    let p = cols(["p_1", "p_2", "p_3"])?;
    let e = cols(["e_1", "e_2", "e_3"])?;
    let vb = cols(["vb_1", "vb_2", "vb_3"])?;
    let wb = cols(["wb_1", "wb_2", "wb_3"])?;
    let rb = cols(["rb_series_1", "rb_series_2", "rb_series_3"])?;
    let (fl, fr) = (col("Fl_series")?, col("Fr_series")?);
    let va = cols(["vb_dot_sim_1", "vb_dot_sim_2", "vb_dot_sim_3"])?;
    let wa = cols(["wb_dot_sim_1", "wb_dot_sim_2", "wb_dot_sim_3"])?;
    let pair = |r: &[f64], a: [usize; 3], b: [usize; 3]| -> Vec6 {
        [r[a[0]], r[a[1]], r[a[2]], r[b[0]], r[b[1]], r[b[2]]]
    };
    let gondola_m = rows
        .first()
        .map_or([0.0; 3], |r| [r[rb[0]], r[rb[1]], r[rb[2]]]);
    for (k, r) in rows.iter().enumerate() {
        for (i, &c) in rb.iter().enumerate() {
            if r[c] != gondola_m[i] {
                return Err(IdentifyError::log(
                    path,
                    Some(k + 2),
                    Some(&header[c]),
                    format!(
                        "the gondola moved ({} m, {} m in the first row): this reader takes it as fixed",
                        r[c], gondola_m[i]
                    ),
                ));
            }
        }
    }
    let log = FlightLog::from_columns(
        path,
        (0..rows.len()).map(|k| k as f64 / RATE_HZ).collect(),
        rows.iter().map(|r| pair(r, p, e)).collect(),
        Some(rows.iter().map(|r| pair(r, vb, wb)).collect()),
        Inputs::Thrusts {
            names: vec!["left".into(), "right".into()],
            values: rows.iter().map(|r| vec![r[fl], r[fr]]).collect(),
        },
    )?;
    Ok(RgblimpFlight {
        log,
        gondola_m,
        model_acceleration: rows.iter().map(|r| pair(r, va, wa)).collect(),
    })
}

/// Reads a log in either format: an RGBlimp file (told by its header) or
/// the toolkit's.
pub fn read_any(path: &Path) -> Result<FlightLog, IdentifyError> {
    let (header, rows) = read_table(path)?;
    if is_rgblimp_header(&header) {
        from_table(path, &header, &rows).map(|f| f.log)
    } else {
        parse(path, &header, &rows)
    }
}
