//! Drawing a scene (a grid of charts) onto any plotters backend.
//!
//! The same code draws the SVG and the PNG; only [`Target`] differs, because
//! the bitmap rasteriser fills a thick polyline as one polygon (which leaves
//! holes where a chattering signal overlaps itself), so there thick lines go
//! segment by segment.

use std::collections::HashSet;
use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::Color as _;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::axis::{Extent, auto_range, equalize, fixed_range, tick_formatter};
use crate::error::PlotError;
use crate::figure::{Color, LineStyle, Panel};
use crate::geometry::{
    Window, clip_polygon, clip_polyline, dash_polylines, decimate, decimate_band, drawable,
    split_finite,
};

/// The font family every text uses; registered from the embedded DejaVu Sans.
pub(crate) const FONT_FAMILY: &str = "sans-serif";

/// Translucency of band fills and histogram bars.
const BAND_ALPHA: f64 = 0.22;
const BAR_ALPHA: f64 = 0.45;
/// Most labelled ticks per axis.
const X_TICKS: usize = 8;
const Y_TICKS: usize = 7;
/// Dash periods allowed per series before the pattern is stretched.
const MAX_DASH_PERIODS: f64 = 1500.0;

/// Which backend is being drawn on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Target {
    Svg,
    Png,
}

/// Histogram bars of one group: `(x0, x1, count)` for each non-empty bin.
#[derive(Debug, Clone)]
pub(crate) struct BarGroup {
    pub label: String,
    pub color: Color,
    pub bars: Vec<(f64, f64, f64)>,
}

/// One chart cell of a scene.
pub(crate) struct ChartSpec<'a> {
    pub panel: &'a Panel,
    pub bars: &'a [BarGroup],
}

/// Everything drawn into one pair of files.
pub(crate) struct Scene<'a> {
    pub title: &'a str,
    pub charts: Vec<ChartSpec<'a>>,
    pub columns: usize,
    pub size: (u32, u32),
}

fn rgb(c: Color) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Names the part being drawn and the output file in every error.
struct Ctx<'p> {
    path: &'p Path,
    what: String,
}

impl Ctx<'_> {
    fn err<E: std::fmt::Display>(&self) -> impl Fn(E) -> PlotError + '_ {
        move |e| PlotError::Draw {
            what: self.what.clone(),
            path: self.path.to_path_buf(),
            message: e.to_string(),
        }
    }
}

/// Check everything that can be rejected before a file is touched.
pub(crate) fn validate(scene: &Scene<'_>) -> Result<(), PlotError> {
    let (w, h) = scene.size;
    if !(64..=16_384).contains(&w) || !(64..=16_384).contains(&h) {
        return Err(PlotError::invalid(
            "figure size",
            format!("{w} x {h} px; each side must be 64..=16384"),
        ));
    }
    if u64::from(w) * u64::from(h) > 50_000_000 {
        return Err(PlotError::invalid(
            "figure size",
            format!("{w} x {h} px is more than 50 Mpx"),
        ));
    }
    for (i, c) in scene.charts.iter().enumerate() {
        let p = c.panel;
        let name = |kind: &str, label: &str| format!("{kind} {label:?} in panel {i} {:?}", p.title);
        for s in &p.series {
            if s.x.len() != s.y.len() {
                return Err(PlotError::invalid(
                    name("series", &s.label),
                    format!("x has {} values, y has {}", s.x.len(), s.y.len()),
                ));
            }
        }
        for b in &p.bands {
            if b.x.len() != b.lo.len() || b.x.len() != b.hi.len() {
                return Err(PlotError::invalid(
                    name("band", &b.label),
                    format!(
                        "x has {} values, lo {}, hi {}",
                        b.x.len(),
                        b.lo.len(),
                        b.hi.len()
                    ),
                ));
            }
        }
        for s in &p.points {
            if s.x.len() != s.y.len() {
                return Err(PlotError::invalid(
                    name("scatter", &s.label),
                    format!("x has {} values, y has {}", s.x.len(), s.y.len()),
                ));
            }
        }
        if let Some(r) = p.x_range {
            fixed_range(r, &format!("x range of panel {i} {:?}", p.title))?;
        }
        if let Some(r) = p.y_range {
            fixed_range(r, &format!("y range of panel {i} {:?}", p.title))?;
        }
    }
    Ok(())
}

/// Draw the whole scene on `root`.
pub(crate) fn draw_scene<DB: DrawingBackend>(
    scene: &Scene<'_>,
    root: &DrawingArea<DB, Shift>,
    target: Target,
    path: &Path,
) -> Result<(), PlotError> {
    let ctx = Ctx {
        path,
        what: "figure".into(),
    };
    root.fill(&WHITE).map_err(ctx.err())?;
    let (w, h) = root.dim_in_pixel();
    let body = if scene.title.is_empty() {
        root.clone()
    } else {
        let fs = (f64::from(w.min(h * 4 / 3)) / 1000.0).clamp(0.8, 2.0);
        titled(root, scene.title, 24.0 * fs, &ctx)?
    };
    if scene.charts.is_empty() {
        return Ok(());
    }
    let cols = scene.columns.clamp(1, scene.charts.len());
    let rows = scene.charts.len().div_ceil(cols);
    let cells = body.split_evenly((rows, cols));
    for (i, (chart, cell)) in scene.charts.iter().zip(&cells).enumerate() {
        let ctx = Ctx {
            path,
            what: format!("panel {i} {:?}", chart.panel.title),
        };
        draw_chart(cell, chart, target, &ctx)?;
    }
    Ok(())
}

/// Draw `text` centred in a strip at the top of `area`; return the rest.
fn titled<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    px: f64,
    ctx: &Ctx<'_>,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    let (w, h) = area.dim_in_pixel();
    let strip = (px * 1.8).round() as u32;
    if strip + 30 > h {
        return Err(PlotError::invalid(
            ctx.what.clone(),
            format!("{h} px is too little height for the title {text:?}"),
        ));
    }
    let (top, rest) = area.split_vertically(strip);
    let style =
        TextStyle::from((FONT_FAMILY, px).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
    top.draw(&Text::new(
        text,
        ((w / 2) as i32, (strip / 2) as i32),
        style,
    ))
    .map_err(ctx.err())?;
    Ok(rest)
}

/// Sizes derived from the cell size, so text stays legible at any figure size.
struct Metrics {
    title_px: f64,
    desc_px: f64,
    tick_px: f64,
    legend_px: f64,
    line_w: u32,
    marker_r: u32,
    margin: u32,
    sample_len: i32,
}

impl Metrics {
    fn for_cell(w: u32, h: u32) -> Self {
        let s = (f64::from(w) / 640.0)
            .min(f64::from(h) / 480.0)
            .clamp(0.7, 1.6);
        Self {
            title_px: 17.0 * s,
            desc_px: 15.0 * s,
            tick_px: 13.0 * s,
            legend_px: 14.0 * s,
            line_w: (2.0 * s).round().max(1.0) as u32,
            marker_r: (3.0 * s).round().max(2.0) as u32,
            margin: (12.0 * s).round() as u32,
            sample_len: (30.0 * s).round() as i32,
        }
    }

    fn y_label_area(&self, yr: (f64, f64)) -> u32 {
        let f = tick_formatter(yr, Y_TICKS);
        let chars = RangedCoordf64::from(yr.0..yr.1)
            .key_points(Y_TICKS)
            .iter()
            .map(|v| f(v).chars().count())
            .max()
            .unwrap_or(1);
        (self.desc_px * 1.6 + self.tick_px * 0.62 * chars as f64 + 12.0).round() as u32
    }

    fn x_label_area(&self) -> u32 {
        (self.tick_px * 1.4 + self.desc_px * 1.6 + 12.0).round() as u32
    }
}

/// Data extents of a chart, honouring fixed ranges: with only x fixed, the
/// y extent counts points inside that x range (and vice versa).
fn data_ranges(c: &ChartSpec<'_>) -> Result<(AxisRange, AxisRange), PlotError> {
    let p = c.panel;
    let fx = p.x_range.map(|r| fixed_range(r, "x range")).transpose()?;
    let fy = p.y_range.map(|r| fixed_range(r, "y range")).transpose()?;
    let (mut ex, mut ey) = (Extent::default(), Extent::default());
    let mut visit = |x: f64, y: f64| {
        if !(drawable(x) && drawable(y)) {
            return;
        }
        if fy.is_none_or(|r| y >= r.0 && y <= r.1) {
            ex.add(x);
        }
        if fx.is_none_or(|r| x >= r.0 && x <= r.1) {
            ey.add(y);
        }
    };
    for s in &p.series {
        s.x.iter().zip(&s.y).for_each(|(&x, &y)| visit(x, y));
    }
    for b in &p.bands {
        for ((&x, &lo), &hi) in b.x.iter().zip(&b.lo).zip(&b.hi) {
            if drawable(lo) && drawable(hi) {
                visit(x, lo);
                visit(x, hi);
            }
        }
    }
    for s in &p.points {
        s.x.iter().zip(&s.y).for_each(|(&x, &y)| visit(x, y));
    }
    for g in c.bars {
        for &(x0, x1, n) in &g.bars {
            visit(x0, 0.0);
            visit(x1, n);
        }
    }
    Ok((
        fx.unwrap_or_else(|| auto_range(ex)),
        fy.unwrap_or_else(|| auto_range(ey)),
    ))
}

/// `(lo, hi)` of one axis.
type AxisRange = (f64, f64);

/// A series, band or scatter reduced to what is drawn in the window.
enum Item {
    Line {
        label: String,
        color: Color,
        style: LineStyle,
        pieces: Vec<Vec<(f64, f64)>>,
    },
    Band {
        label: String,
        color: Color,
        polys: Vec<Vec<(f64, f64)>>,
    },
    Points {
        label: String,
        color: Color,
        pts: Vec<(f64, f64)>,
    },
    Bars {
        label: String,
        color: Color,
        rects: Vec<((f64, f64), (f64, f64))>,
    },
}

impl Item {
    fn label(&self) -> &str {
        match self {
            Self::Line { label, .. }
            | Self::Band { label, .. }
            | Self::Points { label, .. }
            | Self::Bars { label, .. } => label,
        }
    }

    /// How much of this item lies in `w` (segments, markers, edges touching it).
    fn hits(&self, w: &Window) -> usize {
        let segs = |poly: &[(f64, f64)], closed: bool| -> usize {
            let mut n = poly
                .windows(2)
                .filter(|s| w.hits_segment(s[0], s[1]))
                .count();
            if closed && poly.len() > 2 && w.hits_segment(poly[poly.len() - 1], poly[0]) {
                n += 1;
            }
            if poly.len() == 1 && w.contains(poly[0]) {
                n += 1;
            }
            n
        };
        match self {
            Self::Line { pieces, .. } => pieces.iter().map(|p| segs(p, false)).sum(),
            Self::Band { polys, .. } => polys.iter().map(|p| segs(p, true)).sum(),
            Self::Points { pts, .. } => pts.iter().filter(|p| w.contains(**p)).count(),
            Self::Bars { rects, .. } => rects
                .iter()
                .filter(|(a, b)| a.0 <= w.x.1 && b.0 >= w.x.0 && a.1 <= w.y.1 && b.1 >= w.y.0)
                .count(),
        }
    }
}

/// Reduce the chart's data to the items drawn in `win` on a `pw` × `ph` plot.
fn prepare_items(c: &ChartSpec<'_>, win: &Window, pw: u32, ph: u32, m: &Metrics) -> Vec<Item> {
    let p = c.panel;
    let mut next_color = 0;
    let mut pick = |given: Option<Color>| {
        given.unwrap_or_else(|| {
            next_color += 1;
            Color::palette(next_color - 1)
        })
    };
    let mut items = Vec::new();
    for s in &p.series {
        let color = pick(s.color);
        let pieces: Vec<Vec<(f64, f64)>> = split_finite(&s.x, &s.y)
            .iter()
            .flat_map(|seg| clip_polyline(&decimate(seg, win.x, win.y, pw, ph), win))
            .map(|piece| {
                // A polyline that never moves is drawn as a dot.
                if piece.iter().all(|q| *q == piece[0]) {
                    vec![piece[0]]
                } else {
                    piece
                }
            })
            .collect();
        items.push(Item::Line {
            label: s.label.clone(),
            color,
            style: s.style,
            pieces,
        });
    }
    for b in &p.bands {
        let color = pick(b.color);
        let mut polys = Vec::new();
        let mut run: Vec<(f64, f64, f64)> = Vec::new();
        let mut flush = |run: &mut Vec<(f64, f64, f64)>| {
            if run.len() >= 2 {
                let d = decimate_band(run, win.x, pw);
                let mut poly: Vec<(f64, f64)> = d.iter().map(|t| (t.0, t.1)).collect();
                poly.extend(d.iter().rev().map(|t| (t.0, t.2)));
                let clipped = clip_polygon(&poly, win);
                if clipped.len() >= 3 {
                    polys.push(clipped);
                }
            }
            run.clear();
        };
        for ((&x, &lo), &hi) in b.x.iter().zip(&b.lo).zip(&b.hi) {
            if drawable(x) && drawable(lo) && drawable(hi) {
                run.push((x, lo.min(hi), lo.max(hi)));
            } else {
                flush(&mut run);
            }
        }
        flush(&mut run);
        items.push(Item::Band {
            label: b.label.clone(),
            color,
            polys,
        });
    }
    for s in &p.points {
        let color = pick(s.color);
        // One marker per cell of a marker-radius grid: indistinguishable
        // on screen, and it bounds the SVG size.
        let cell = f64::from(m.marker_r.max(1));
        let (sx, sy) = (
            f64::from(pw) / (win.x.1 - win.x.0),
            f64::from(ph) / (win.y.1 - win.y.0),
        );
        let mut seen = HashSet::new();
        let pts =
            s.x.iter()
                .zip(&s.y)
                .map(|(&x, &y)| (x, y))
                .filter(|&(x, y)| drawable(x) && drawable(y) && win.contains((x, y)))
                .filter(|&(x, y)| {
                    let key = (
                        ((x - win.x.0) * sx / cell).floor() as i64,
                        ((y - win.y.0) * sy / cell).floor() as i64,
                    );
                    seen.insert(key)
                })
                .collect();
        items.push(Item::Points {
            label: s.label.clone(),
            color,
            pts,
        });
    }
    for g in c.bars {
        let rects = g
            .bars
            .iter()
            .filter_map(|&(x0, x1, n)| {
                let (a, b) = (x0.max(win.x.0), x1.min(win.x.1));
                let (lo, hi) = (0.0_f64.max(win.y.0), n.min(win.y.1));
                (a < b && lo < hi).then_some(((a, lo), (b, hi)))
            })
            .collect();
        items.push(Item::Bars {
            label: g.label.clone(),
            color: g.color,
            rects,
        });
    }
    items
}

type Chart<'c, DB> = ChartContext<'c, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn draw_chart<DB: DrawingBackend>(
    cell: &DrawingArea<DB, Shift>,
    c: &ChartSpec<'_>,
    target: Target,
    ctx: &Ctx<'_>,
) -> Result<(), PlotError> {
    let p = c.panel;
    let (cw, ch) = cell.dim_in_pixel();
    let m = Metrics::for_cell(cw, ch);
    let too_small = || {
        PlotError::invalid(
            ctx.what.clone(),
            format!("a {cw} x {ch} px cell is too small for axes, labels and a plot"),
        )
    };
    let area = if p.title.is_empty() {
        cell.clone()
    } else {
        titled(cell, &p.title, m.title_px, ctx)?
    };
    let (aw, ah) = area.dim_in_pixel();

    let (mut xr, mut yr) = data_ranges(c)?;
    let x_area = m.x_label_area();
    let mut y_area = m.y_label_area(yr);
    let plot_dims = |y_area: u32| -> Option<(u32, u32)> {
        let w = i64::from(aw) - i64::from(y_area) - 3 * i64::from(m.margin);
        let h = i64::from(ah) - i64::from(x_area) - 2 * i64::from(m.margin);
        (w >= 30 && h >= 30).then_some((w as u32, h as u32))
    };
    let (data_x, data_y) = (xr, yr);
    if p.equal_aspect {
        // Tick labels depend on the widened range, the plot width on them.
        let (w, h) = plot_dims(y_area).ok_or_else(too_small)?;
        (xr, yr) = equalize(data_x, data_y, w, h);
        y_area = m.y_label_area(yr);
    }
    plot_dims(y_area).ok_or_else(too_small)?;

    let mut builder = ChartBuilder::on(&area);
    builder
        .margin(m.margin)
        .margin_right(2 * m.margin)
        .x_label_area_size(x_area)
        .y_label_area_size(y_area);
    let mut chart: Chart<'_, DB> = builder
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(ctx.err())?;
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    if pw < 2 || ph < 2 {
        return Err(too_small());
    }
    if p.equal_aspect {
        // Exact, from the plot size plotters actually laid out.
        (xr, yr) = equalize(data_x, data_y, pw, ph);
        chart = builder
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(ctx.err())?;
    }

    let fx = tick_formatter(xr, X_TICKS);
    let fy = tick_formatter(yr, Y_TICKS);
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .axis_desc_style((FONT_FAMILY, m.desc_px))
        .label_style((FONT_FAMILY, m.tick_px))
        .x_labels(X_TICKS)
        .y_labels(Y_TICKS)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .bold_line_style(RGBColor(200, 200, 200).mix(0.8))
        .light_line_style(RGBColor(235, 235, 235).mix(0.7))
        .max_light_lines(4)
        .draw()
        .map_err(ctx.err())?;

    let win = Window { x: xr, y: yr };
    let items = prepare_items(c, &win, pw, ph, &m);
    let px_per_unit = (f64::from(pw) / (xr.1 - xr.0), f64::from(ph) / (yr.1 - yr.0));
    draw_items(&mut chart, &items, &m, px_per_unit, target, ctx)?;
    draw_legend(&chart, &items, &win, &m, ctx)
}

fn draw_items<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    items: &[Item],
    m: &Metrics,
    px_per_unit: (f64, f64),
    target: Target,
    ctx: &Ctx<'_>,
) -> Result<(), PlotError> {
    // Bands and bars first, lines over them, markers on top.
    let order = |it: &Item| match it {
        Item::Band { .. } | Item::Bars { .. } => 0,
        Item::Line { .. } => 1,
        Item::Points { .. } => 2,
    };
    for layer in 0..3 {
        for it in items.iter().filter(|it| order(it) == layer) {
            match it {
                Item::Band { color, polys, .. } => {
                    let fill = rgb(*color).mix(BAND_ALPHA).filled();
                    chart
                        .draw_series(polys.iter().map(|p| Polygon::new(p.clone(), fill)))
                        .map_err(ctx.err())?;
                }
                Item::Bars { color, rects, .. } => {
                    let fill = rgb(*color).mix(BAR_ALPHA).filled();
                    let edge = rgb(*color).stroke_width(1);
                    chart
                        .draw_series(rects.iter().map(|&(a, b)| Rectangle::new([a, b], fill)))
                        .map_err(ctx.err())?;
                    chart
                        .draw_series(rects.iter().map(|&(a, b)| Rectangle::new([a, b], edge)))
                        .map_err(ctx.err())?;
                }
                Item::Line {
                    color,
                    style,
                    pieces,
                    ..
                } => {
                    let lw = f64::from(m.line_w);
                    let pattern: Vec<f64> = style.pattern().iter().map(|d| d * lw).collect();
                    let drawn = if pattern.is_empty() {
                        pieces.clone()
                    } else {
                        dash_polylines(pieces, &pattern, px_per_unit, MAX_DASH_PERIODS)
                    };
                    let stroke = rgb(*color).stroke_width(m.line_w);
                    let thick_bitmap = target == Target::Png && m.line_w > 1;
                    let paths: Vec<Vec<(f64, f64)>> = if thick_bitmap {
                        drawn
                            .iter()
                            .filter(|p| p.len() >= 2)
                            .flat_map(|p| p.windows(2).map(|s| s.to_vec()))
                            .collect()
                    } else {
                        drawn.iter().filter(|p| p.len() >= 2).cloned().collect()
                    };
                    chart
                        .draw_series(paths.into_iter().map(|p| PathElement::new(p, stroke)))
                        .map_err(ctx.err())?;
                    // Isolated points (between gaps, or a one-point series).
                    let dot = rgb(*color).filled();
                    chart
                        .draw_series(
                            drawn
                                .iter()
                                .filter(|p| p.len() == 1)
                                .map(|p| Circle::new(p[0], m.line_w.max(2), dot)),
                        )
                        .map_err(ctx.err())?;
                }
                Item::Points { color, pts, .. } => {
                    let dot = rgb(*color).filled();
                    chart
                        .draw_series(pts.iter().map(|&q| Circle::new(q, m.marker_r, dot)))
                        .map_err(ctx.err())?;
                }
            }
        }
    }
    Ok(())
}

/// Legend geometry in plot-area pixels.
struct LegendLayout {
    margin: i32,
    row_h: i32,
    w: i32,
    h: i32,
}

/// The legend corner (top-left pixel, relative to the plot area) that
/// covers the least data, preferring upper right, then upper left,
/// lower right, lower left.
fn legend_origin(
    items: &[Item],
    win: &Window,
    plot_px: (u32, u32),
    l: &LegendLayout,
) -> (i32, i32) {
    let (pw, ph) = (plot_px.0 as i32, plot_px.1 as i32);
    let inset = 6;
    let left = inset;
    let right = (pw - l.w - inset).max(0);
    let top = inset;
    let bottom = (ph - l.h - inset).max(0);
    let to_data = |px: i32, py: i32| {
        (
            win.x.0 + f64::from(px) / f64::from(pw) * (win.x.1 - win.x.0),
            win.y.1 - f64::from(py) / f64::from(ph) * (win.y.1 - win.y.0),
        )
    };
    let mut best = (usize::MAX, (right, top));
    for (x, y) in [(right, top), (left, top), (right, bottom), (left, bottom)] {
        let (x0, y1) = to_data(x, y);
        let (x1, y0) = to_data(x + l.w, y + l.h);
        let b = Window {
            x: (x0, x1),
            y: (y0, y1),
        };
        let n: usize = items.iter().map(|it| it.hits(&b)).sum();
        if n < best.0 {
            best = (n, (x, y));
        }
    }
    best.1
}

/// The legend sample of an item, `len` pixels wide, starting at `(x, y)`.
fn draw_glyph<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    item: &Item,
    (x, y): (i32, i32),
    m: &Metrics,
    ctx: &Ctx<'_>,
) -> Result<(), PlotError> {
    let len = m.sample_len;
    match item {
        Item::Line { style, color, .. } => {
            let lw = f64::from(m.line_w);
            let pattern: Vec<f64> = style.pattern().iter().map(|d| d * lw).collect();
            let base = vec![vec![(0.0, 0.0), (f64::from(len), 0.0)]];
            let stroke = rgb(*color).stroke_width(m.line_w);
            for piece in dash_polylines(&base, &pattern, (1.0, 1.0), f64::INFINITY) {
                let pts: Vec<(i32, i32)> = piece
                    .iter()
                    .map(|&(dx, _)| (x + dx.round() as i32, y))
                    .collect();
                area.draw(&PathElement::new(pts, stroke))
                    .map_err(ctx.err())?;
            }
        }
        Item::Band { color, .. } | Item::Bars { color, .. } => {
            let alpha = if matches!(item, Item::Band { .. }) {
                BAND_ALPHA
            } else {
                BAR_ALPHA
            };
            let half = (m.legend_px * 0.35).round() as i32;
            let corners = [(x, y - half), (x + len, y + half)];
            area.draw(&Rectangle::new(corners, rgb(*color).mix(alpha).filled()))
                .map_err(ctx.err())?;
            area.draw(&Rectangle::new(corners, rgb(*color).stroke_width(1)))
                .map_err(ctx.err())?;
        }
        Item::Points { color, .. } => {
            area.draw(&Circle::new(
                (x + len / 2, y),
                m.marker_r,
                rgb(*color).filled(),
            ))
            .map_err(ctx.err())?;
        }
    }
    Ok(())
}

/// Legend of the labelled items in the emptiest corner, on a translucent
/// white box.
fn draw_legend<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    items: &[Item],
    win: &Window,
    m: &Metrics,
    ctx: &Ctx<'_>,
) -> Result<(), PlotError> {
    let labelled: Vec<&Item> = items.iter().filter(|it| !it.label().is_empty()).collect();
    if labelled.is_empty() {
        return Ok(());
    }
    let area = chart.plotting_area().strip_coord_spec();
    let font = TextStyle::from((FONT_FAMILY, m.legend_px).into_font());
    let mut text_w = 0_u32;
    for it in &labelled {
        let (w, _) = area
            .estimate_text_size(it.label(), &font)
            .map_err(ctx.err())?;
        text_w = text_w.max(w);
    }
    let margin = (m.legend_px * 0.6).round() as i32;
    let row_h = (m.legend_px * 1.35).round() as i32;
    let layout = LegendLayout {
        margin,
        row_h,
        w: 3 * margin + m.sample_len + text_w as i32,
        h: 2 * margin + row_h * labelled.len() as i32 - (row_h - m.legend_px.round() as i32),
    };
    let plot_px = area.dim_in_pixel();
    let (x0, y0) = legend_origin(items, win, plot_px, &layout);
    let corners = [(x0, y0), (x0 + layout.w, y0 + layout.h)];
    area.draw(&Rectangle::new(corners, WHITE.mix(0.85).filled()))
        .map_err(ctx.err())?;
    area.draw(&Rectangle::new(corners, BLACK.mix(0.5).stroke_width(1)))
        .map_err(ctx.err())?;
    let style = font.pos(Pos::new(HPos::Left, VPos::Center));
    for (i, it) in labelled.iter().enumerate() {
        let yc = y0 + layout.margin + i as i32 * layout.row_h + (m.legend_px / 2.0).round() as i32;
        draw_glyph(&area, it, (x0 + layout.margin, yc), m, ctx)?;
        let tx = x0 + 2 * layout.margin + m.sample_len;
        area.draw(&Text::new(it.label(), (tx, yc), style.clone()))
            .map_err(ctx.err())?;
    }
    Ok(())
}
