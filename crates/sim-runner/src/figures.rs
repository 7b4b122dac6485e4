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
        .take_while(|r| r.time_s <= t_max + 1e-9)
        .map(|r| (r.time_s, f(r)))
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
        .filter_map(|(_, t)| t.rows.last().map(|r| r.time_s))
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

/// The stem of the figure an actuated run writes in its own folder.
pub const ACTUATOR_FIGURE: &str = "actuators";

/// What the actuators of one run did over time: a panel per channel (per
/// thruster, or per axis of a wrench box with the law's demand beside the
/// achieved wrench), its limits drawn. `None` when the run had ideal
/// actuators or logged nothing.
pub fn actuator_figure(
    dir: &Path,
    display: &str,
    trace: &Trace,
) -> Result<Option<[PathBuf; 2]>, ScenarioError> {
    let Some(a) = trace.actuators.as_ref().filter(|_| !trace.rows.is_empty()) else {
        return Ok(None);
    };
    let t: Vec<f64> = trace.rows.iter().map(|r| r.time_s).collect();
    let t_end = t.last().copied().unwrap_or(0.0);
    const LIMIT: (Color, LineStyle) = (Color(220, 30, 30), LineStyle::Dotted);
    const DEMAND: (Color, LineStyle) = (Color(120, 120, 120), LineStyle::Dashed);
    let panels: Vec<Panel> = (0..a.names.len())
        .map(|j| {
            let (lo, hi) = a.ranges[j];
            let unit = if a.thrusters {
                "N".to_string()
            } else {
                actuators::AXES[j]
                    .rsplit('_')
                    .next()
                    .map_or("", |u| if u == "m" { "N·m" } else { "N" })
                    .to_string()
            };
            let mut s = vec![series(
                "achieved",
                t.clone(),
                a.channel(j).collect(),
                style(0),
            )];
            if !a.thrusters {
                let demand = trace.rows.iter().map(|r| r.tau[j]).collect();
                s.push(series("demanded", t.clone(), demand, DEMAND));
            }
            s.push(series("limits", vec![0.0, t_end], vec![hi, hi], LIMIT));
            s.push(series("", vec![0.0, t_end], vec![lo, lo], LIMIT));
            let mut p = panel(&a.names[j], "t (s)", &unit, s, Some((0.0, t_end)));
            // The demand of a saturated law can be orders of magnitude
            // past the limits: keep the limits in view.
            let pad = 0.2 * (hi - lo);
            p.y_range = Some((lo - pad, hi + pad));
            p
        })
        .collect();
    let rows = panels.len();
    let fig = Figure {
        title: if a.thrusters {
            format!("{display}: each thrust over time, with its range")
        } else {
            format!("{display}: the wrench achieved and demanded, with the box's limits")
        },
        panels,
        columns: 1,
        width_px: 1000,
        height_px: (200 * rows as u32 + 120).max(500),
    };
    Ok(Some(render_figure(&fig, &dir.join(ACTUATOR_FIGURE))?))
}
