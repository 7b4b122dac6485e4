//! What feasibility writes: `feasibility.json` and its figure, the
//! a-priori table `airship-sim feasibility` prints, and `verify.json` and
//! its figure.

use std::path::{Path, PathBuf};

use actuators::AXES;
use plots::{Band, Color, Figure, Panel, Scatter, Series, render_figure};

use sim_runner::output::write_atomic;

use crate::FeasibilityError;
use crate::a_priori::{Feasibility, TsCheck};
use crate::verify::Verification;

/// `feasibility.json` and (with `figures`) the figure `feasibility` (SVG and PNG) in `out`:
/// per axis, the required peak against `t_s`, nominal and worst case with
/// the margin, and a box's limits; the utilisation against `t_s` for
/// limited actuators.
pub fn write_feasibility(
    f: &Feasibility,
    out: &Path,
    figures: bool,
) -> Result<Vec<PathBuf>, FeasibilityError> {
    std::fs::create_dir_all(out).map_err(|e| FeasibilityError::output(out, e))?;
    let json = out.join("feasibility.json");
    let text = serde_json::to_string_pretty(f).expect("plain data serialises");
    write_atomic(&json, text.as_bytes())?;
    if !figures {
        return Ok(vec![json]);
    }
    let ts: Vec<f64> = f.cases.iter().map(|c| c.t_s).collect();
    let mut fig = Figure::new(
        format!("Feasibility of t_s: {} ({})", f.controller, f.actuators),
        3,
        1500,
        if f.utilisation_any() { 1200 } else { 800 },
    );
    let units = ["N", "N", "N", "N·m", "N·m", "N·m"];
    for a in 0..6 {
        let mut p = Panel::new(
            format!("axis {}", AXES[a]),
            "t_s (s)",
            format!("peak |tau_{}| ({})", AXES[a], units[a]),
        )
        .with_series(
            Series::new(
                "nominal + margin",
                ts.clone(),
                f.cases
                    .iter()
                    .map(|c| c.peak_nominal[a] + c.margin[a])
                    .collect(),
            )
            .solid()
            .color(Color(31, 84, 200)),
        )
        .with_series(
            Series::new(
                "worst case + margin",
                ts.clone(),
                f.cases
                    .iter()
                    .map(|c| c.peak_worst[a] + c.margin[a])
                    .collect(),
            )
            .dashed()
            .color(Color(200, 30, 30)),
        );
        // Peaks fall like t_s^-2 from the grid's smallest t_s: show the
        // range around the limits and the grid's upper nine tenths.
        let worst: Vec<f64> = f
            .cases
            .iter()
            .map(|c| c.peak_worst[a] + c.margin[a])
            .collect();
        let mut sorted = worst.clone();
        sorted.sort_by(f64::total_cmp);
        let typical = sorted.get(sorted.len() * 9 / 10).copied().unwrap_or(1.0);
        let top = f.limits.map_or(0.0, |l| 1.5 * l[a]).max(1.2 * typical);
        if top.is_finite() && top > 0.0 {
            p = p.y_range(0.0, top);
        }
        if let Some(l) = f.limits {
            p = p.with_series(
                Series::new("limit", ts.clone(), vec![l[a]; ts.len()])
                    .dotted()
                    .color(Color(40, 40, 40)),
            );
        }
        fig = fig.with_panel(p);
    }
    if f.utilisation_any() {
        let u = |g: fn(&TsCheck) -> Option<f64>| -> Vec<f64> {
            f.cases
                .iter()
                .map(|c| g(c).unwrap_or(f64::NAN).min(1e3))
                .collect()
        };
        let mut worst = u(|c| c.utilisation_worst);
        worst.sort_by(f64::total_cmp);
        let typical = worst.get(worst.len() * 9 / 10).copied().unwrap_or(1.0);
        let top = (1.2 * typical).clamp(2.0, 1e3);
        fig = fig.with_panel(
            Panel::new(
                "utilisation of the actuators' reach",
                "t_s (s)",
                "needed / available (1 = the limit)",
            )
            .with_series(
                Series::new("nominal", ts.clone(), u(|c| c.utilisation_nominal))
                    .color(Color(31, 84, 200)),
            )
            .with_series(
                Series::new("worst case", ts.clone(), u(|c| c.utilisation_worst))
                    .dashed()
                    .color(Color(200, 30, 30)),
            )
            .with_series(
                Series::new("limit", ts.clone(), vec![1.0; ts.len()])
                    .dotted()
                    .color(Color(40, 40, 40)),
            )
            .y_range(0.0, top),
        );
    }
    let mut files = vec![json];
    files.extend(render_figure(&fig, &out.join("feasibility"))?);
    Ok(files)
}

/// The feasibility sweep in a few lines: the first instant, the
/// reference, a short table of `t_s` (at most a dozen rows, evenly
/// picked), and the verdict.
pub fn feasibility_table(f: &Feasibility) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let fmt6 = |v: &[f64; 6]| {
        v.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let _ = writeln!(
        s,
        "feasibility of t_s for {} on `{}` ({}, axes {}), plan sampled every {} s over {} s",
        f.controller,
        f.scenario,
        f.actuators,
        f.axes.join(" "),
        f.step_s,
        f.horizon_s
    );
    let _ = writeln!(
        s,
        "t = 0: wrench {} (worst |tau| {}){}",
        fmt6(&f.initial.wrench_nominal),
        fmt6(&f.initial.wrench_worst),
        match f.initial.utilisation_worst {
            Some(u) => format!(", {u:.3} of the reach"),
            None => String::new(),
        }
    );
    if let Some(b) = f
        .reference_binding
        .as_ref()
        .filter(|_| f.actuators != "ideal")
    {
        let _ = writeln!(
            s,
            "tracking the reference alone: {:.3} of the reach at most (on {} at t = {:.2} s)",
            b.utilisation, b.axis, b.time_s
        );
    }
    let _ = writeln!(
        s,
        "{:>8}  {:>9}  {:>9}  {:>8}  {:>10}  {:<52}  binds",
        "t_s (s)",
        "use nom",
        "use worst",
        "feas nom",
        "feas worst",
        "worst-case peak + margin: x y z (N) roll pitch yaw (N·m)"
    );
    let n = f.cases.len();
    let rows = 12.min(n);
    let mut picked: Vec<usize> = (0..rows)
        .map(|i| {
            if rows > 1 {
                i * (n - 1) / (rows - 1)
            } else {
                0
            }
        })
        .collect();
    picked.dedup();
    for i in picked {
        let c = &f.cases[i];
        let u = |x: Option<f64>| x.map_or("-".to_string(), |u| format!("{u:.3}"));
        let _ = writeln!(
            s,
            "{:>8.2}  {:>9}  {:>9}  {:>8}  {:>10}  {:<52}  {}",
            c.t_s,
            u(c.utilisation_nominal),
            u(c.utilisation_worst),
            c.feasible_nominal,
            c.feasible_worst,
            c.peak_worst
                .iter()
                .zip(&c.margin)
                .map(|(p, m)| format!("{:.1}", p + m))
                .collect::<Vec<_>>()
                .join(" "),
            c.binding
                .as_ref()
                .filter(|_| f.actuators != "ideal" || !c.feasible_worst)
                .map_or(String::new(), |b| format!(
                    "{} at {:.2} s",
                    b.axis, b.time_s
                ))
        );
    }
    let _ = writeln!(s, "{}", f.verdict);
    s
}

/// `verify.json` and `verify.svg`/`.png` in `dir`: the measured
/// `P(converged by t_s)` with its Clopper-Pearson band and the `1 - eps`
/// line against `t_s`, above the a-priori utilisation of the actuators'
/// reach (nominal and worst case, feasible below 1) on the same `t_s` axis.
pub fn write_verification(
    dir: &Path,
    v: &Verification,
    a_priori: Option<&Feasibility>,
) -> Result<Vec<PathBuf>, FeasibilityError> {
    let json = dir.join("verify.json");
    let bytes = serde_json::to_vec_pretty(v).expect("plain data serialises");
    write_atomic(&json, &bytes)?;
    let mut files = vec![json];
    files.extend(verify_figure(dir, v, a_priori)?);
    Ok(files)
}

fn verify_figure(
    dir: &Path,
    v: &Verification,
    a_priori: Option<&Feasibility>,
) -> Result<Vec<PathBuf>, FeasibilityError> {
    let t: Vec<f64> = v.cases.iter().map(|c| c.t_s).collect();
    // The verified grid, with a margin, on both panels: the a-priori curve
    // spans its own (wider) grid and is clipped to it.
    let (first, last) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0),
    );
    let pad = 0.1 * (last - first).max(1.0);
    let (t_lo, t_hi) = ((first - pad).max(0.0), last + pad);
    let line =
        |label: &str, x: Vec<f64>, y: Vec<f64>, color: Color, style: plots::LineStyle| Series {
            label: label.to_string(),
            x,
            y,
            style,
            color: Some(color),
        };
    let mut p = Panel::new(
        format!(
            "P(converged by t_s), {} airships per t_s, 95 % Clopper-Pearson",
            v.samples
        ),
        "t_s (s)",
        "P(converged by t_s)",
    );
    p.series.push(line(
        "measured",
        t.clone(),
        v.cases.iter().map(|c| c.p_hat).collect(),
        Color(31, 84, 200),
        plots::LineStyle::Solid,
    ));
    p.series.push(line(
        &format!("1 - eps = {}", 1.0 - v.eps),
        vec![t_lo, t_hi],
        vec![1.0 - v.eps; 2],
        Color(220, 30, 30),
        plots::LineStyle::Dotted,
    ));
    p.bands.push(
        Band::new(
            "95 % interval",
            t.clone(),
            v.cases.iter().map(|c| c.lower).collect(),
            v.cases.iter().map(|c| c.upper).collect(),
        )
        .color(Color(31, 84, 200)),
    );
    p.points.push(
        Scatter::new("", t.clone(), v.cases.iter().map(|c| c.p_hat).collect())
            .color(Color(31, 84, 200)),
    );
    p.x_range = Some((t_lo, t_hi));
    p.y_range = Some((-0.02, 1.02));
    let mut panels = vec![p];
    if let Some(f) = a_priori {
        let ta: Vec<f64> = f.cases.iter().map(|c| c.t_s).collect();
        let mut q = Panel::new(
            "A priori: utilisation of the actuators' reach (feasible at most 1)",
            "t_s (s)",
            "utilisation",
        );
        for (label, pick, color) in [
            (
                "nominal",
                (|c: &TsCheck| c.utilisation_nominal) as fn(&_) -> _,
                Color(20, 150, 60),
            ),
            (
                "worst case over the box",
                |c| c.utilisation_worst,
                Color(200, 30, 190),
            ),
        ] {
            let y: Vec<f64> = f
                .cases
                .iter()
                .map(|c| pick(c).unwrap_or(f64::NAN))
                .collect();
            q.series
                .push(line(label, ta.clone(), y, color, plots::LineStyle::Solid));
        }
        q.series.push(line(
            "the reach",
            vec![t_lo, t_hi],
            vec![1.0; 2],
            Color(220, 30, 30),
            plots::LineStyle::Dotted,
        ));
        q.x_range = Some((t_lo, t_hi));
        // Utilisation falls like t_s^-2: keep 0-3 in view.
        q.y_range = Some((0.0, 3.0));
        panels.push(q);
    }
    let rows = panels.len() as u32;
    let fig = Figure {
        title: format!(
            "{}: which t_s the TS-NTSMC ({}'s gains) can fly, verified over the dispersion",
            v.scenario, v.controller
        ),
        panels,
        columns: 1,
        width_px: 1000,
        height_px: 420 * rows + 80,
    };
    let stem = dir.join("verify");
    Ok(render_figure(&fig, &stem)
        .map_err(|e| FeasibilityError::output(dir, format!("figure {}: {e}", stem.display())))?
        .to_vec())
}
