//! The paper's figures (SPEC 8) from the traces of a comparison:
//! Fig. 3 `trajectory_xy`, Fig. 4 `tracking_errors`, Fig. 5
//! `tracking_errors_70s`, Figs. 6-7 `sliding_s1_s3` and `sliding_s4_s6`,
//! each as SVG and PNG.

use std::path::{Path, PathBuf};

use plots::{Color, Figure, LineStyle, Panel, Series, render_figure};

use crate::ScenarioError;
use crate::scenario::ControllerEntry;
use crate::trace::Trace;

/// The paper's line styles: NTSMC blue solid, TS-NTSMC green dash-dot and
/// magenta dashed; further controllers take the palette in turn.
fn style(i: usize) -> (Color, LineStyle) {
    const STYLES: [(Color, LineStyle); 6] = [
        (Color(31, 84, 200), LineStyle::Solid),
        (Color(20, 150, 60), LineStyle::DashDot),
        (Color(200, 30, 190), LineStyle::Dashed),
        (Color(230, 120, 20), LineStyle::Solid),
        (Color(90, 90, 90), LineStyle::DashDot),
        (Color(20, 170, 190), LineStyle::Dashed),
    ];
    STYLES[i % STYLES.len()]
}

const DESIRED: (Color, LineStyle) = (Color(220, 30, 30), LineStyle::Dotted);

fn series(label: &str, x: Vec<f64>, y: Vec<f64>, (color, style): (Color, LineStyle)) -> Series {
    Series {
        label: label.to_string(),
        x,
        y,
        style,
        color: Some(color),
    }
}

fn panel(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: Vec<Series>,
    x_range: Option<(f64, f64)>,
) -> Panel {
    Panel {
        title: title.to_string(),
        x_label: x_label.to_string(),
        y_label: y_label.to_string(),
        series,
        x_range,
        y_range: None,
        equal_aspect: false,
        bands: Vec::new(),
        points: Vec::new(),
    }
}

/// Rows up to `t_max`.
fn column(trace: &Trace, t_max: f64, f: impl Fn(&crate::TraceRow) -> f64) -> (Vec<f64>, Vec<f64>) {
    trace
        .rows
        .iter()
        .take_while(|r| r.t_s <= t_max + 1e-9)
        .map(|r| (r.t_s, f(r)))
        .unzip()
}

/// A figure of three stacked panels over time, one per component.
fn time_figure(
    title: &str,
    runs: &[(&ControllerEntry, &Trace)],
    t_max: f64,
    panels: [(&str, &str); 3],
    value: impl Fn(&crate::TraceRow, usize) -> f64,
) -> Figure {
    let panels = panels
        .iter()
        .enumerate()
        .map(|(k, (name, unit))| {
            let series = runs
                .iter()
                .enumerate()
                .map(|(i, (entry, trace))| {
                    let (t, y) = column(trace, t_max, |r| value(r, k));
                    series(entry.display_name(), t, y, style(i))
                })
                .collect();
            panel(name, "t (s)", unit, series, Some((0.0, t_max)))
        })
        .collect();
    Figure {
        title: title.to_string(),
        panels,
        columns: 1,
        width_px: 1000,
        height_px: 1100,
    }
}

/// The stems of the figures [`paper_figures`] writes (each `.svg` and `.png`).
pub const FIGURE_NAMES: [&str; 5] = [
    "trajectory_xy",
    "tracking_errors",
    "tracking_errors_70s",
    "sliding_s1_s3",
    "sliding_s4_s6",
];

/// Writes the five figures of the paper into `out` and returns their paths.
pub fn paper_figures(
    out: &Path,
    runs: &[(&ControllerEntry, &Trace)],
) -> Result<Vec<PathBuf>, ScenarioError> {
    let mut files = Vec::new();
    let t_end = runs
        .iter()
        .filter_map(|(_, t)| t.rows.last().map(|r| r.t_s))
        .fold(0.0, f64::max);
    // Fig. 3: the x-y plane.
    let mut xy = Vec::new();
    if let Some((_, first)) = runs.iter().max_by_key(|(_, t)| t.rows.len()) {
        let (x, y) = first.rows.iter().map(|r| (r.eta_d[0], r.eta_d[1])).unzip();
        xy.push(series("desired", x, y, DESIRED));
    }
    for (i, (entry, trace)) in runs.iter().enumerate() {
        let (x, y) = trace.rows.iter().map(|r| (r.eta[0], r.eta[1])).unzip();
        xy.push(series(entry.display_name(), x, y, style(i)));
    }
    let mut p = panel(
        "Desired and actual trajectories",
        "x (m, north)",
        "y (m, east)",
        xy,
        None,
    );
    p.equal_aspect = true;
    let fig = Figure {
        title: "Fig. 3: trajectory in the x-y plane".into(),
        panels: vec![p],
        columns: 1,
        width_px: 1000,
        height_px: 900,
    };
    files.extend(render_figure(&fig, &out.join("trajectory_xy"))?);
    // Figs. 4-5: position errors.
    let err_panels = [("e_x", "e_x (m)"), ("e_y", "e_y (m)"), ("e_z", "e_z (m)")];
    for (name, title, t_max) in [
        ("tracking_errors", "Fig. 4: position tracking errors", t_end),
        (
            "tracking_errors_70s",
            "Fig. 5: position tracking errors, 0-70 s",
            t_end.min(70.0),
        ),
    ] {
        let fig = time_figure(title, runs, t_max, err_panels, |r, k| r.eta[k] - r.eta_d[k]);
        files.extend(render_figure(&fig, &out.join(name))?);
    }
    // Figs. 6-7: sliding variables.
    for (name, title, first, labels) in [
        (
            "sliding_s1_s3",
            "Fig. 6: sliding variables s1-s3",
            0,
            [("s1", "s1"), ("s2", "s2"), ("s3", "s3")],
        ),
        (
            "sliding_s4_s6",
            "Fig. 7: sliding variables s4-s6",
            3,
            [("s4", "s4"), ("s5", "s5"), ("s6", "s6")],
        ),
    ] {
        let fig = time_figure(title, runs, t_end, labels, |r, k| r.s[first + k]);
        files.extend(render_figure(&fig, &out.join(name))?);
    }
    Ok(files)
}
