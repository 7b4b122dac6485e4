//! What a validation writes: `validate.json` (every figure, per flight and
//! averaged), `validate.csv` (a row per model and flight, and a row `all`
//! per model: pandas, MATLAB and jq read either without help), the
//! figures `validate-tracks` (measured against predicted paths) and
//! `validate-growth` (the error growth with horizon), SVG and PNG, and the
//! table `airship-sim validate` prints.

use std::path::{Path, PathBuf};

use plots::{Color, Figure, Panel, Series, render_figure};
use serde::Serialize;
use sim_runner::output::write_atomic;

use crate::drift::{AtHorizon, DriftConfig, HORIZONS_S};
use crate::{FlightLog, IdentifyError, ModelDrift};

/// `validate.json`'s shape.
#[derive(Serialize)]
struct Report<'a> {
    /// The flights, in order.
    flights: Vec<&'a str>,
    /// RK4 steps per logged step.
    substeps: u32,
    /// Restart interval of the multi-step prediction, s.
    restart_every_s: f64,
    /// The horizons of every `at` and `prediction`, s.
    horizons_s: &'a [f64],
    /// Each model's drift.
    models: &'a [ModelDrift],
}

/// The columns of `validate.csv`.
pub const CSV_COLUMNS: [&str; 16] = [
    "model",
    "flight",
    "duration_s",
    "mean_position_m",
    "final_position_m",
    "position_at_1s_m",
    "position_at_5s_m",
    "position_at_10s_m",
    "prediction_1s_m",
    "prediction_5s_m",
    "prediction_10s_m",
    "mean_attitude_rad",
    "final_attitude_rad",
    "prediction_1s_rad",
    "prediction_5s_rad",
    "prediction_10s_rad",
];

fn num(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite())
        .map(|v| format!("{v}"))
        .unwrap_or_default()
}

fn at(a: &[AtHorizon], pick: fn(&AtHorizon) -> Option<f64>) -> Vec<String> {
    a.iter().map(|h| num(pick(h))).collect()
}

/// `validate.csv` as text.
pub fn validate_csv(models: &[ModelDrift]) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    let quote = |s: &str| {
        if s.contains([',', '"', '\n']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    for m in models {
        for f in &m.flights {
            let mut row = vec![quote(&m.model), quote(&f.flight), num(Some(f.duration_s))];
            row.push(num(Some(f.from_start.mean_position_m)));
            row.push(num(Some(f.from_start.final_position_m)));
            row.extend(at(&f.from_start.at, |h| h.position_m));
            row.extend(at(&f.prediction, |h| h.position_m));
            row.push(num(Some(f.from_start.mean_attitude_rad)));
            row.push(num(Some(f.from_start.final_attitude_rad)));
            row.extend(at(&f.prediction, |h| h.attitude_rad));
            out.push_str(&row.join(","));
            out.push('\n');
        }
        let s = &m.summary;
        let total: f64 = m.flights.iter().map(|f| f.duration_s).sum();
        let mut row = vec![quote(&m.model), "all".to_string(), num(Some(total))];
        row.push(num(Some(s.mean_position_m)));
        row.push(num(Some(s.final_position_m)));
        row.extend(at(&s.at, |h| h.position_m));
        row.extend(at(&s.prediction, |h| h.position_m));
        row.push(num(Some(s.mean_attitude_rad)));
        row.push(num(Some(s.final_attitude_rad)));
        row.extend(at(&s.prediction, |h| h.attitude_rad));
        out.push_str(&row.join(","));
        out.push('\n');
    }
    out
}

/// The table `airship-sim validate` prints: per model, the averages over
/// the flights.
pub fn validate_table(models: &[ModelDrift]) -> String {
    let cm = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
    let mut out = format!(
        "{:<24} {:>7} {:>9} {:>9} {:>7} {:>7} {:>7} {:>9} {:>9} {:>9}\n",
        "model (position error, m)",
        "flights",
        "mean",
        "final",
        "at 1s",
        "at 5s",
        "at 10s",
        "pred 1s",
        "pred 5s",
        "pred 10s"
    );
    for m in models {
        let s = &m.summary;
        out.push_str(&format!(
            "{:<24} {:>7} {:>9} {:>9} {:>7} {:>7} {:>7} {:>9} {:>9} {:>9}\n",
            m.model,
            s.flights,
            cm(Some(s.mean_position_m)),
            cm(Some(s.final_position_m)),
            cm(s.at[0].position_m),
            cm(s.at[1].position_m),
            cm(s.at[2].position_m),
            cm(s.prediction[0].position_m),
            cm(s.prediction[1].position_m),
            cm(s.prediction[2].position_m),
        ));
        for f in &m.flights {
            if let Some(why) = &f.stopped {
                out.push_str(&format!("  {}: the replay stopped: {why}\n", f.flight));
            }
        }
    }
    out
}

/// Creates the output folder `out` if missing.
pub(crate) fn create_dir(out: &Path) -> Result<(), IdentifyError> {
    std::fs::create_dir_all(out).map_err(|e| IdentifyError::Output {
        path: out.to_path_buf(),
        source: Box::new(e),
    })
}

/// Writes `validate.json`, `validate.csv` and (with `figures`) the two
/// figures into `out`, each file whole or not at all.
pub fn write_validation(
    models: &[ModelDrift],
    flights: &[FlightLog],
    config: &DriftConfig,
    out: &Path,
    figures: bool,
) -> Result<Vec<PathBuf>, IdentifyError> {
    create_dir(out)?;
    let report = Report {
        flights: flights.iter().map(|f| f.name.as_str()).collect(),
        substeps: config.substeps,
        restart_every_s: config.restart_every_s,
        horizons_s: &HORIZONS_S,
        models,
    };
    let json = out.join("validate.json");
    let text = serde_json::to_string_pretty(&report).expect("plain data serialises");
    write_atomic(&json, text.as_bytes())?;
    let csv = out.join("validate.csv");
    write_atomic(&csv, validate_csv(models).as_bytes())?;
    let mut written = vec![json, csv];
    if figures {
        written.extend(render_figure(
            &tracks_figure(models, flights),
            &out.join("validate-tracks"),
        )?);
        written.extend(render_figure(
            &growth_figure(models),
            &out.join("validate-growth"),
        )?);
    }
    Ok(written)
}

/// Measured against predicted paths in the horizontal plane, a panel per
/// flight (at most twelve).
fn tracks_figure(models: &[ModelDrift], flights: &[FlightLog]) -> Figure {
    let shown = flights.len().min(12);
    let columns = shown.clamp(1, 4);
    let rows = shown.div_ceil(columns).max(1);
    let mut fig = Figure::new(
        "Logged flights against the models' replays (x-y plane, NED)",
        columns,
        420 * columns as u32,
        380 * rows as u32 + 60,
    );
    for (i, log) in flights.iter().take(shown).enumerate() {
        let mut p = Panel::new(log.name.clone(), "y (m, east)", "x (m, north)")
            .with_series(
                Series::new(
                    "measured",
                    log.eta.iter().map(|e| e[1]).collect(),
                    log.eta.iter().map(|e| e[0]).collect(),
                )
                .solid()
                .color(Color(0, 0, 0)),
            )
            .equal_aspect();
        for (j, m) in models.iter().enumerate() {
            if let Some(f) = m.flights.get(i) {
                p = p.with_series(
                    Series::new(
                        m.model.clone(),
                        f.track.iter().map(|t| t[2]).collect(),
                        f.track.iter().map(|t| t[1]).collect(),
                    )
                    .dashed()
                    .color(Color::palette(j)),
                );
            }
        }
        fig = fig.with_panel(p);
    }
    fig
}

/// The mean position error of the restarted replays against their
/// horizon, per model, pooled over the flights.
fn growth_figure(models: &[ModelDrift]) -> Figure {
    let mut p = Panel::new(
        "Multi-step prediction: error growth",
        "horizon (s)",
        "mean position error (m)",
    );
    for (j, m) in models.iter().enumerate() {
        let n = m.flights.iter().map(|f| f.curve.len()).max().unwrap_or(0);
        let mut x = Vec::with_capacity(n);
        let mut y = Vec::with_capacity(n);
        for i in 0..n {
            let (mut s, mut c, mut h) = (0.0, 0usize, 0.0);
            for f in &m.flights {
                if let Some(&(hz, e, k)) = f.curve.get(i) {
                    s += e * k as f64;
                    c += k;
                    h = hz;
                }
            }
            if c > 0 {
                x.push(h);
                y.push(s / c as f64);
            }
        }
        p = p.with_series(
            Series::new(m.model.clone(), x, y)
                .solid()
                .color(Color::palette(j)),
        );
    }
    Figure::new(
        "How fast the models drift from the logged flights",
        1,
        900,
        600,
    )
    .with_panel(p)
}
