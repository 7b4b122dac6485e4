//! The RGBlimp's flight files (Zhu, Cheng and Zhang, RA-L 2024; the ABNODE
//! repository, MIT licence; `data/rgblimp/README.md`), mapped to a
//! [`FlightLog`].
//!
//! A file has no time column: its rows are at 60 Hz. Its columns used here
//! are `p_1..3` (m, NED), `e_1..3` (roll, pitch, yaw, rad), `vb_1..3` and
//! `wb_1..3` (body velocity and rates), `rb_series_1..3` (the gondola's
//! position, m, a per-flight constant: away from its default place it
//! gives the flight's constants, [`gondola_constants`]), `Fl_series` and `Fr_series`
//! (the left and right thrusts, N, logged as thrusts `left` and `right`) and
//! `vb_dot_sim_*`, `wb_dot_sim_*` (the authors' first-principles model's
//! accelerations at each logged state, kept to check a port of it).

use std::path::Path;

use airship_model::Vec6;

use crate::flight_log::{Inputs, parse, read_constants, read_table};
use crate::{Constant, FlightLog, IdentifyError};

/// The RGBlimp's logging rate, Hz.
pub const RATE_HZ: f64 = 60.0;

/// The gondola's default place (rdx = 0), m: every shipped flight has it,
/// and `scenarios/rgblimp.ron` is built on it.
pub const DEFAULT_GONDOLA_M: [f64; 3] = [0.0747, 0.0006, 0.238];

/// The published hull without its gondola (`parameters.py`): mass, kg; CG
/// from the centre of volume, m; principal inertia about the centre of
/// volume, kg m².
const HULL_MASS_KG: f64 = 0.10482;
const HULL_CG_M: [f64; 3] = [-0.0432, -0.0003, 0.0079];
const HULL_INERTIA_KG_M2: [f64; 3] = [0.03, 0.015, 0.01];
/// The gondola's mass, kg.
const GONDOLA_MASS_KG: f64 = 0.05407;

/// What the gondola at `rb_m` makes of the published airship, as the
/// per-flight constants of a flight flown so: the CG's offset (`m r + mb
/// rb` over the whole mass), the inertia about the centre of volume (the
/// hull's plus the gondola as a point mass, `mb (|rb|² I - rb rb^T)`, its
/// products `mb rb_x rb_y` and so on, as `scenarios/rgblimp.ron` writes
/// them) and the propellers' depth (they hang from the gondola). The
/// hull's own values are the published ones: fitting the CG or the
/// inertias is then refused on such a flight, as they are known there.
pub fn gondola_constants(rb_m: [f64; 3]) -> Vec<(String, f64)> {
    let (m, mb) = (HULL_MASS_KG, GONDOLA_MASS_KG);
    let cg: [f64; 3] = std::array::from_fn(|i| (m * HULL_CG_M[i] + mb * rb_m[i]) / (m + mb));
    let r2 = rb_m.iter().map(|x| x * x).sum::<f64>();
    let principal: [f64; 3] =
        std::array::from_fn(|i| HULL_INERTIA_KG_M2[i] + mb * (r2 - rb_m[i] * rb_m[i]));
    let [x, y, z] = rb_m;
    vec![
        ("x_g_m".into(), cg[0]),
        ("y_g_m".into(), cg[1]),
        ("z_g_m".into(), cg[2]),
        ("i_x_kg_m2".into(), principal[0]),
        ("i_y_kg_m2".into(), principal[1]),
        ("i_z_kg_m2".into(), principal[2]),
        ("i_xy_kg_m2".into(), mb * x * y),
        ("i_xz_kg_m2".into(), mb * x * z),
        ("i_yz_kg_m2".into(), mb * y * z),
        ("thrusters.left.position_m[2]".into(), z),
        ("thrusters.right.position_m[2]".into(), z),
    ]
}

/// The constants of a log read by `from_table` (its gondola's, if it was
/// away from its default place) and those beside it: a name given both
/// ways is refused at the constants file's row.
fn with_constants_beside(mut log: FlightLog, path: &Path) -> Result<FlightLog, IdentifyError> {
    let beside = read_constants(path)?;
    for c in beside {
        if let Some(g) = log.constants.iter().find(|g| g.name == c.name) {
            return Err(c.error(format!(
                "`{}` is set by the gondola's position ({}, row {}, column {})",
                c.name,
                g.path.display(),
                g.row,
                g.column
            )));
        }
        log.constants.push(c);
    }
    Ok(log)
}

/// One RGBlimp flight.
#[derive(Clone, Debug, PartialEq)]
pub struct RgblimpFlight {
    /// The flight as a log in the toolkit's terms, with thrusts `left` and
    /// `right`.
    pub log: FlightLog,
    /// The gondola's position, m (the same in every row, or the file is
    /// refused: a moving gondola changes the airship within a flight,
    /// which this reader does not model).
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
    let mut flight = from_table(path, &header, &rows)?;
    flight.log = with_constants_beside(flight.log, path)?;
    Ok(flight)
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
    let mut log = FlightLog::from_columns(
        path,
        (0..rows.len()).map(|k| k as f64 / RATE_HZ).collect(),
        rows.iter().map(|r| pair(r, p, e)).collect(),
        Some(rows.iter().map(|r| pair(r, vb, wb)).collect()),
        Inputs::Thrusts {
            names: vec!["left".into(), "right".into()],
            values: rows.iter().map(|r| vec![r[fl], r[fr]]).collect(),
        },
    )?;
    if gondola_m != DEFAULT_GONDOLA_M {
        log.constants = gondola_constants(gondola_m)
            .into_iter()
            .map(|(name, value)| Constant {
                name,
                value,
                path: path.to_path_buf(),
                row: 2,
                column: header[rb[0]].clone(),
            })
            .collect();
    }
    Ok(RgblimpFlight {
        log,
        gondola_m,
        model_acceleration: rows.iter().map(|r| pair(r, va, wa)).collect(),
    })
}

/// Reads a log in either format: an RGBlimp file (told by its header) or
/// the toolkit's, with the per-flight constants beside it.
pub fn read_any(path: &Path) -> Result<FlightLog, IdentifyError> {
    let (header, rows) = read_table(path)?;
    if is_rgblimp_header(&header) {
        with_constants_beside(from_table(path, &header, &rows)?.log, path)
    } else {
        let mut log = parse(path, &header, &rows)?;
        log.constants = read_constants(path)?;
        Ok(log)
    }
}
