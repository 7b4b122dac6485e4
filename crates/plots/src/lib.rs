//! # plots
//!
//! Chart rendering for the airship-smc toolkit: the figures of the paper
//! (SPEC section 8: the x–y trajectory of Fig. 3, the tracking errors of
//! Figs. 4–5, the sliding variables of Figs. 6–7) and the Monte Carlo
//! report (envelopes, final-error scatters, histograms). Every figure is
//! written twice: SVG for the paper, PNG for a quick look.
//!
//! This crate is pure rendering. It knows nothing of airships, controllers or
//! simulations: callers pass plain data ([`Figure`], [`Panel`], [`Series`],
//! [`Band`], [`Scatter`], [`Histogram`]) with their own labels and units, and
//! get two files back.
//!
//! ## Decisions
//! - **Embedded font.** plotters' `ab_glyph` feature is used with DejaVu Sans
//!   compiled into the binary (`include_bytes!`) and registered once per
//!   process as `"sans-serif"`. The build needs only the Rust toolchain (no
//!   fontconfig, freetype or font-kit), and PNG text renders identically on
//!   every machine. The SVG names the family `sans-serif`; viewers draw it
//!   with their own sans-serif font.
//! - **Atomic writes.** `render_*(…, "dir/fig")` draws the SVG in memory and
//!   the PNG into hidden temporary files in `dir` (`.fig.svg.tmp.<pid>.<n>`,
//!   `.fig.png.tmp.<pid>.<n>.png`), syncs them, then renames them to
//!   `dir/fig.svg` and `dir/fig.png`. A reader never sees half a file; an
//!   error removes the temporaries and leaves any earlier `fig.*` untouched.
//!   The output directory must exist. The stem's extension, if any, is kept
//!   (`run.v2` gives `run.v2.svg`).
//! - **No panics.** Bad input (mismatched lengths, a non-finite fixed range,
//!   zero bins, an absurd image size) is a [`PlotError`]. Non-finite data
//!   values, and magnitudes above 1e300, are gaps. As a last resort a panic
//!   inside plotters is caught and returned as [`PlotError::BackendPanic`].
//! - **Long series.** Lines are decimated per pixel column and row with the
//!   M4 rule (first, min, max, last; see [`decimate`]), so 10^5 points draw
//!   as a few thousand without losing a visible extreme. Dash patterns are
//!   stretched on very long paths and scatter markers are thinned to one
//!   per marker-sized cell, which keeps SVG files small.
//!
//! ## Layout
//! Each panel has a title, axis labels (units come from the caller), a light
//! mesh and a legend of its labelled series, bands and scatters, placed in the
//! corner where it covers the least data, on a translucent white box. Panels
//! fill a grid of [`Figure::columns`] row by row. Auto ranges fit the finite
//! data with a 5 % margin; flat data is padded; an empty panel is an empty
//! frame. [`Panel::equal_aspect`] widens a range so both axes share one scale.
//!
//! ## Example
//! ```
//! use plots::{Color, Figure, Panel, Series, render_figure};
//!
//! let t: Vec<f64> = (0..=700).map(|i| i as f64 * 0.1).collect();
//! let desired: Vec<f64> = t.iter().map(|t| (0.1 * t).sin()).collect();
//! let actual: Vec<f64> = t.iter().map(|t| (0.1 * t).sin() + (-t).exp()).collect();
//! let fig = Figure::new("Tracking", 1, 800, 500).with_panel(
//!     Panel::new("x position", "t (s)", "x (m)")
//!         .with_series(Series::new("desired", t.clone(), desired).dotted().color(Color::RED))
//!         .with_series(Series::new("NTSMC", t, actual).color(Color::BLUE)),
//! );
//!
//! let dir = std::env::temp_dir().join(format!("plots-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let [svg, png] = render_figure(&fig, &dir.join("tracking"))?;
//! assert!(std::fs::read_to_string(&svg)?.contains("NTSMC"));
//! assert_eq!(&std::fs::read(&png)?[1..4], b"PNG");
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod axis;
mod error;
mod figure;
mod geometry;
mod hist;
mod render;
mod write;

use std::path::{Path, PathBuf};

pub use error::PlotError;
pub use figure::{Band, Color, Figure, Histogram, LineStyle, Panel, Scatter, Series};
pub use geometry::{decimate, split_finite};
pub use hist::bin_counts;

use axis::{Extent, fixed_range, tight_range};
use render::{BarGroup, ChartSpec, Scene};

/// Pixel size of [`render_histogram`] output.
pub const HISTOGRAM_SIZE_PX: (u32, u32) = (900, 600);

/// Largest accepted [`Histogram::bins`].
pub const MAX_BINS: usize = 10_000;

/// Render `fig` to `<out_stem>.svg` and `<out_stem>.png` (returned in that
/// order), atomically. The directory of `out_stem` must exist.
///
/// # Errors
/// [`PlotError::InvalidInput`] for inconsistent data or sizes,
/// [`PlotError::OutputDir`] when the directory is missing, and I/O or drawing
/// errors naming the file concerned. On error no new file is left behind.
pub fn render_figure(fig: &Figure, out_stem: &Path) -> Result<[PathBuf; 2], PlotError> {
    let charts = fig
        .panels
        .iter()
        .map(|panel| ChartSpec { panel, bars: &[] })
        .collect();
    let scene = Scene {
        title: &fig.title,
        charts,
        columns: fig.columns,
        size: (fig.width_px, fig.height_px),
    };
    write::write_scene(&scene, out_stem)
}

/// Render `h` at [`HISTOGRAM_SIZE_PX`] to `<out_stem>.svg` and
/// `<out_stem>.png`, atomically. Groups are overlaid as translucent bars over
/// shared bins, one palette colour per group, with a legend.
///
/// # Errors
/// As [`render_figure`]; also [`PlotError::InvalidInput`] when `bins` is 0 or
/// above [`MAX_BINS`] or the fixed range is not finite.
pub fn render_histogram(h: &Histogram, out_stem: &Path) -> Result<[PathBuf; 2], PlotError> {
    render_histogram_sized(h, HISTOGRAM_SIZE_PX, out_stem)
}

/// [`render_histogram`] at a chosen `(width, height)` in pixels.
///
/// # Errors
/// As [`render_histogram`].
pub fn render_histogram_sized(
    h: &Histogram,
    size_px: (u32, u32),
    out_stem: &Path,
) -> Result<[PathBuf; 2], PlotError> {
    let what = format!("histogram {:?}", h.title);
    if h.bins == 0 || h.bins > MAX_BINS {
        return Err(PlotError::invalid(
            what,
            format!("bins = {}; must be 1..={MAX_BINS}", h.bins),
        ));
    }
    let range = match h.range {
        Some(r) => fixed_range(r, &format!("range of {what}"))?,
        None => {
            let mut e = Extent::default();
            h.groups.iter().flat_map(|g| &g.1).for_each(|&v| e.add(v));
            tight_range(e)
        }
    };
    let edges = hist::bin_edges(h.bins, range);
    let groups: Vec<BarGroup> = h
        .groups
        .iter()
        .enumerate()
        .map(|(i, (label, values))| {
            let counts: Vec<f64> = match h.weights.get(i) {
                Some(w) if !w.is_empty() => hist::bin_weights(values, w, h.bins, range),
                _ => bin_counts(values, h.bins, range)
                    .iter()
                    .map(|&n| n as f64)
                    .collect(),
            };
            BarGroup {
                label: label.clone(),
                color: Color::palette(i),
                bars: counts
                    .iter()
                    .enumerate()
                    .filter(|&(_, &n)| n > 0.0)
                    .map(|(j, &n)| (edges[j], edges[j + 1], n))
                    .collect(),
            }
        })
        .collect();
    let max_count = groups
        .iter()
        .flat_map(|g| g.bars.iter().map(|b| b.2))
        .fold(1.0_f64, f64::max);
    let pad = (range.1 - range.0) * 0.02;
    let panel = Panel {
        title: h.title.clone(),
        x_label: h.x_label.clone(),
        y_label: h.y_label.clone(),
        x_range: Some((range.0 - pad, range.1 + pad)),
        // Headroom for the legend above the tallest bar.
        y_range: Some((0.0, max_count * (1.12 + 0.07 * groups.len() as f64))),
        ..Panel::default()
    };
    let scene = Scene {
        title: "",
        charts: vec![ChartSpec {
            panel: &panel,
            bars: &groups,
        }],
        columns: 1,
        size: size_px,
    };
    write::write_scene(&scene, out_stem)
}
