//! The tuning's figures: the search's progress, and the objective's metric
//! on the held-out airships before and after.

use std::path::{Path, PathBuf};

use plots::{
    Color, Figure, Histogram, LineStyle, Panel, Scatter, Series, render_figure, render_histogram,
};

use crate::TuneError;
use crate::tune::TuneReport;

fn plot_err(stem: &Path) -> impl FnOnce(plots::PlotError) -> TuneError + '_ {
    move |source| TuneError::Plot {
        path: stem.to_path_buf(),
        source,
    }
}

/// Writes `tune_progress` and `tune_before_after` (`.svg`, `.png`).
pub(crate) fn write(dir: &Path, r: &TuneReport) -> Result<Vec<PathBuf>, TuneError> {
    let mut files = Vec::new();
    // Progress: each feasible candidate's statistic and the best so far.
    let (mut xs, mut ys, mut bx, mut by) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut best = f64::INFINITY;
    for c in &r.candidates {
        if c.in_sample.feasible {
            xs.push(c.index as f64);
            ys.push(c.in_sample.statistic);
            best = best.min(c.in_sample.statistic);
        }
        if best.is_finite() {
            bx.push(c.index as f64);
            by.push(best);
        }
    }
    let infeasible = r
        .candidates
        .iter()
        .filter(|c| !c.in_sample.feasible)
        .count();
    let mut p = Panel::new(
        format!(
            "{} of {} candidates meet the constraints ({} do not, not drawn)",
            xs.len(),
            r.candidates.len(),
            infeasible
        ),
        "candidate",
        r.objective.clone(),
    );
    p.series.push(Series {
        label: "best so far".into(),
        x: bx,
        y: by,
        style: LineStyle::Solid,
        color: Some(Color(31, 84, 200)),
    });
    p.points
        .push(Scatter::new("candidate", xs, ys).color(Color(120, 120, 120)));
    let fig = Figure {
        title: format!("Tuning {} of {}: the search", r.spec.controller, r.scenario),
        panels: vec![p],
        columns: 1,
        width_px: 1000,
        height_px: 600,
    };
    let stem = dir.join("tune_progress");
    files.extend(render_figure(&fig, &stem).map_err(plot_err(&stem))?);
    // Before and after, on the held-out airships.
    let (before, after) = &r.held_out_values;
    let finite = |v: &[f64]| {
        v.iter()
            .copied()
            .filter(|x| x.is_finite())
            .collect::<Vec<f64>>()
    };
    let (fb, fa) = (finite(before), finite(after));
    let mut h = Histogram::new(
        format!(
            "{} on {} held-out airships (diverged or unconverged runs not drawn)",
            r.spec.objective.metric.name(),
            before.len()
        ),
        r.spec.objective.metric.name(),
        "airships",
        40,
    );
    h = h.with_group(
        format!(
            "the scenario's gains: {} of {} finite",
            fb.len(),
            before.len()
        ),
        fb,
    );
    if !after.is_empty() {
        h = h.with_group(format!("tuned: {} of {} finite", fa.len(), after.len()), fa);
    }
    let stem = dir.join("tune_before_after");
    files.extend(render_histogram(&h, &stem).map_err(plot_err(&stem))?);
    Ok(files)
}
