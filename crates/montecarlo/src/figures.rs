//! The batch's figures, SVG and PNG, drawn with the `plots` crate.

use std::path::{Path, PathBuf};

use plots::{
    Band, Color, Figure, Histogram, Panel, Scatter, Series, render_figure, render_histogram,
};
use sim_runner::{Prepared, Scenario};

use crate::MonteCarloError;
use crate::accum::SKETCH_ALPHA;
use crate::report::{BatchAcc, BatchSummary};
use crate::sample::ENVELOPE_INTERVALS;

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
    acc: &BatchAcc,
) -> Result<Vec<PathBuf>, MonteCarloError> {
    let mut files = Vec::new();
    let n = acc.n;
    // Drawn from sketches (above `exact_up_to` samples; the envelope above
    // `ENVELOPE_EXACT_UP_TO`), a figure says so.
    let sketch_note = |sketched: bool| {
        if sketched {
            format!(" (DDSketch, {} % accuracy)", SKETCH_ALPHA * 100.0)
        } else {
            String::new()
        }
    };
    let from = sketch_note(acc.per.iter().any(|c| c.columns[0].sketched()));
    let envelope_from = sketch_note(acc.envelope_sketched());

    // Convergence-time histogram, one group per controller.
    let stem = dir.join("convergence_histogram");
    let mut h = Histogram::new(
        format!("Position convergence time, {n} samples (converged runs){from}"),
        "convergence time (s)",
        "samples",
        60,
    );
    for (c, entry) in scenario.controllers.iter().enumerate() {
        let column = &acc.per[c].columns[0];
        let (t, w) = column.histogram_points();
        let label = match &summary.controllers[c].convergence_time_s {
            Some(st) => format!(
                "{}: {} of {n}, p5-p95 {:.3}-{:.3} s",
                entry.display_name(),
                column.len(),
                st.p5,
                st.p95
            ),
            None => format!("{}: 0 of {n}", entry.display_name()),
        };
        h = h.with_weighted_group(label, t, w);
    }
    files.extend(render_histogram(&h, &stem).map_err(plot_err(&stem))?);

    // Error envelopes: p5-p95 band and median of log10 ||e_pos|| over time.
    let stem = dir.join("error_envelope");
    let t_end = prepared.sim.t_end_s();
    let times: Vec<f64> = (0..=ENVELOPE_INTERVALS)
        .map(|j| t_end * j as f64 / ENVELOPE_INTERVALS as f64)
        .collect();
    let tol = prepared.sim.metrics.position_tol_m.log10();
    let (cols, w, hgt) = grid(3, scenario.controllers.len());
    let mut fig = Figure::new(
        format!("Position-error envelope over {n} samples (p5-p95 band, median){envelope_from}"),
        cols,
        w,
        hgt,
    );
    for (c, entry) in scenario.controllers.iter().enumerate() {
        let qs = acc.per[c].envelope.log10_quantiles(&[0.05, 0.5, 0.95]);
        let (mut lo, mut mid, mut hi) = (Vec::new(), Vec::new(), Vec::new());
        for q in qs.iter().take(times.len()) {
            lo.push(q[0]);
            mid.push(q[1]);
            hi.push(q[2]);
        }
        let (ymin, ymax) = lo
            .iter()
            .chain(&hi)
            .filter(|v| v.is_finite())
            .fold((tol, tol), |(a, b), &v| (a.min(v), b.max(v)));
        let completed = summary.controllers[c]
            .outcomes
            .get("completed")
            .copied()
            .unwrap_or(0);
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
                    format!("tolerance {} m", prepared.sim.metrics.position_tol_m),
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
                let scatter = &acc.per[c].scatter;
                let (x, y): (Vec<f64>, Vec<f64>) = scatter.iter().map(|(f, t)| (f[i], *t)).unzip();
                let shown = if scatter.len() < acc.per[c].columns[0].len() as usize {
                    format!(
                        " (first {} of {} runs)",
                        scatter.len(),
                        acc.per[c].columns[0].len()
                    )
                } else {
                    String::new()
                };
                Panel::new(
                    format!("{}: SRC = {src:+.2}{shown}", entry.display_name()),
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
