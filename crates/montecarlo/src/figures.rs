//! The batch's figures, SVG and PNG, drawn with the `plots` crate.

use std::path::{Path, PathBuf};

use plots::{
    Band, Color, Figure, Histogram, Panel, Scatter, Series, render_figure, render_histogram,
};
use sim_runner::{Prepared, Scenario};

use crate::MonteCarloError;
use crate::report::{BatchSummary, metric_of};
use crate::sample::{ENVELOPE_INTERVALS, SampleRecord};
use crate::stats::quantile_sorted;

/// Smallest error drawn on the log scale, m.
const LOG_FLOOR_M: f64 = 1e-9;

fn plot_err(stem: &Path) -> impl FnOnce(plots::PlotError) -> MonteCarloError + '_ {
    move |source| MonteCarloError::Plot {
        path: stem.to_path_buf(),
        source,
    }
}

fn grid(cols: usize, n: usize) -> (usize, u32, u32) {
    let cols = cols.min(n).max(1);
    let rows = n.div_ceil(cols).max(1);
    (cols, 520 * cols as u32, 420 * rows as u32 + 60)
}

/// Writes `convergence_histogram`, `error_envelope` and
/// `sensitivity_scatter` (`.svg` and `.png`) into `dir`.
pub fn write_figures(
    dir: &Path,
    scenario: &Scenario,
    prepared: &Prepared,
    summary: &BatchSummary,
    records: &[SampleRecord],
) -> Result<Vec<PathBuf>, MonteCarloError> {
    let mut files = Vec::new();
    let n = records.len();

    // Convergence-time histogram, one group per controller.
    let stem = dir.join("convergence_histogram");
    let mut h = Histogram::new(
        format!("Position convergence time, {n} samples (converged runs)"),
        "convergence time (s)",
        "samples",
        60,
    );
    for (c, entry) in scenario.controllers.iter().enumerate() {
        let t: Vec<f64> = records
            .iter()
            .filter_map(|r| r.runs[c].convergence_time_s)
            .collect();
        let label = match &summary.controllers[c].convergence_time_s {
            Some(st) => format!(
                "{}: {} of {n}, p5-p95 {:.3}-{:.3} s",
                entry.display_name(),
                t.len(),
                st.p5,
                st.p95
            ),
            None => format!("{}: 0 of {n}", entry.display_name()),
        };
        h = h.with_group(label, t);
    }
    files.extend(render_histogram(&h, &stem).map_err(plot_err(&stem))?);

    // Error envelopes: p5-p95 band and median of log10 ||e_pos|| over time.
    let stem = dir.join("error_envelope");
    let t_end = prepared.sim.t_end_s();
    let times: Vec<f64> = (0..=ENVELOPE_INTERVALS)
        .map(|j| t_end * j as f64 / ENVELOPE_INTERVALS as f64)
        .collect();
    let tol = prepared.metrics.position_tol_m.log10();
    let (cols, w, hgt) = grid(3, scenario.controllers.len());
    let mut fig = Figure::new(
        format!("Position-error envelope over {n} samples (p5-p95 band, median)"),
        cols,
        w,
        hgt,
    );
    for (c, entry) in scenario.controllers.iter().enumerate() {
        let (mut lo, mut mid, mut hi) = (Vec::new(), Vec::new(), Vec::new());
        let mut column: Vec<f64> = Vec::with_capacity(n);
        for j in 0..times.len() {
            column.clear();
            column.extend(
                records
                    .iter()
                    .filter_map(|r| r.runs[c].envelope.get(j))
                    .map(|&e| f64::from(e).max(LOG_FLOOR_M).log10())
                    .filter(|v| v.is_finite()),
            );
            column.sort_by(f64::total_cmp);
            let q = |p| quantile_sorted(&column, p).unwrap_or(f64::NAN);
            lo.push(q(0.05));
            mid.push(q(0.5));
            hi.push(q(0.95));
        }
        let (ymin, ymax) = lo
            .iter()
            .chain(&hi)
            .filter(|v| v.is_finite())
            .fold((tol, tol), |(a, b), &v| (a.min(v), b.max(v)));
        let completed = records.iter().filter(|r| r.runs[c].completed()).count();
        let title = if completed == n {
            entry.display_name().to_string()
        } else {
            format!(
                "{} ({completed} of {n} completed; diverged runs drop out)",
                entry.display_name()
            )
        };
        let mut panel = Panel::new(title, "t (s)", "log10 ||e_pos|| (m)")
            .with_band(Band::new("p5-p95", times.clone(), lo, hi).color(Color::palette(c)))
            .with_series(Series::new("median", times.clone(), mid).color(Color::BLACK))
            .with_series(
                Series::new(
                    format!("tolerance {} m", prepared.metrics.position_tol_m),
                    vec![0.0, t_end],
                    vec![tol, tol],
                )
                .dashed()
                .color(Color::RED),
            );
        if let Some(t_s) = entry.law.specified_time_s() {
            panel = panel.with_series(
                Series::new(format!("t_s = {t_s} s"), vec![t_s, t_s], vec![ymin, ymax])
                    .dotted()
                    .color(Color::GRAY),
            );
        }
        fig = fig.with_panel(panel);
    }
    files.extend(render_figure(&fig, &stem).map_err(plot_err(&stem))?);

    // Convergence time against each controller's most influential factor.
    let stem = dir.join("sensitivity_scatter");
    let mut fig = Figure::new(
        "Convergence time against the most influential parameter (largest |SRC|)",
        cols,
        w,
        hgt,
    );
    for (c, entry) in scenario.controllers.iter().enumerate() {
        let fit = summary.sensitivity.controllers[c]
            .metrics
            .iter()
            .find(|m| m.metric == "convergence_time_s")
            .and_then(|m| m.top());
        let panel = match fit {
            Some((name, src)) => {
                let i = scenario
                    .dispersion
                    .params
                    .iter()
                    .position(|p| p.name() == name)
                    .unwrap_or(0);
                let (x, y): (Vec<f64>, Vec<f64>) = records
                    .iter()
                    .filter_map(|r| {
                        metric_of(r, c, "convergence_time_s").map(|t| (r.factors[i], t))
                    })
                    .unzip();
                Panel::new(
                    format!("{}: SRC = {src:+.2}", entry.display_name()),
                    format!("factor of {name} (true / nominal)"),
                    "convergence time (s)",
                )
                .with_points(Scatter::new("converged runs", x, y).color(Color::palette(c)))
            }
            None => Panel::new(
                format!("{}: no convergence-time fit", entry.display_name()),
                "factor (true / nominal)",
                "convergence time (s)",
            ),
        };
        fig = fig.with_panel(panel);
    }
    files.extend(render_figure(&fig, &stem).map_err(plot_err(&stem))?);
    Ok(files)
}
