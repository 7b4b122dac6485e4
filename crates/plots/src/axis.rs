//! Axis ranges (auto, fixed, padded, equal-aspect) and tick label text.

use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;

use crate::error::PlotError;
use crate::geometry::{MAX_ABS, drawable};

/// Relative margin added on each side of an auto range.
const AUTO_MARGIN: f64 = 0.05;

/// Running min/max of the drawable values seen so far.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Extent {
    lo: f64,
    hi: f64,
}

impl Default for Extent {
    fn default() -> Self {
        Self {
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
        }
    }
}

impl Extent {
    pub(crate) fn add(&mut self, v: f64) {
        if drawable(v) {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }

    fn get(&self) -> Option<(f64, f64)> {
        (self.lo <= self.hi).then_some((self.lo, self.hi))
    }
}

/// A range so narrow (relative to its magnitude) that plotters' tick
/// arithmetic would degenerate gets padded around its centre.
fn pad_if_flat(lo: f64, hi: f64) -> Option<(f64, f64)> {
    let mag = lo.abs().max(hi.abs());
    if hi - lo > mag * 1e-9 && hi - lo > 0.0 {
        return None;
    }
    let c = 0.5 * (lo + hi);
    let half = if mag > 0.0 { mag * 0.05 } else { 1.0 };
    Some((c - half, c + half))
}

/// The range drawn for data spanning `extent` (or `(0, 1)` when there is none).
pub(crate) fn auto_range(extent: Extent) -> (f64, f64) {
    let Some((lo, hi)) = extent.get() else {
        return (0.0, 1.0);
    };
    if let Some(padded) = pad_if_flat(lo, hi) {
        return padded;
    }
    let m = (hi - lo) * AUTO_MARGIN;
    (lo - m, hi + m)
}

/// The data range itself (no margin), padded when flat, `(0, 1)` when empty.
pub(crate) fn tight_range(extent: Extent) -> (f64, f64) {
    match extent.get() {
        Some((lo, hi)) => pad_if_flat(lo, hi).unwrap_or((lo, hi)),
        None => (0.0, 1.0),
    }
}

/// Check and normalise a caller-fixed range: finite, ordered, not flat.
pub(crate) fn fixed_range(r: (f64, f64), what: &str) -> Result<(f64, f64), PlotError> {
    let (a, b) = r;
    if !(drawable(a) && drawable(b)) {
        return Err(PlotError::invalid(
            what,
            format!("range ({a}, {b}) must be finite with magnitude <= {MAX_ABS:e}"),
        ));
    }
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    Ok(pad_if_flat(lo, hi).unwrap_or((lo, hi)))
}

/// Widen one of the ranges so one data unit spans the same number of
/// pixels on both axes of a `w` × `h` plot.
pub(crate) fn equalize(x: (f64, f64), y: (f64, f64), w: u32, h: u32) -> ((f64, f64), (f64, f64)) {
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let u = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
    let widen = |r: (f64, f64), px: f64| {
        let c = 0.5 * (r.0 + r.1);
        let half = 0.5 * u * px;
        (c - half, c + half)
    };
    (widen(x, w), widen(y, h))
}

/// Tick label text for an axis showing `range` with at most `max_ticks`
/// labels: the ticks plotters will place are computed, and the fewest
/// decimals that print all of them exactly are used; scientific notation for
/// very large or small magnitudes.
pub(crate) fn tick_formatter(
    range: (f64, f64),
    max_ticks: usize,
) -> impl Fn(&f64) -> String + Copy {
    let ticks = RangedCoordf64::from(range.0..range.1).key_points(max_ticks);
    let span = range.1 - range.0;
    let step = ticks
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > 0.0)
        .fold(span, f64::min);
    let mag = range.0.abs().max(range.1.abs());
    let scientific = !(1e-3..1e6).contains(&mag);
    let zero = step * 1e-6;
    let text = move |v: f64, d: usize| {
        if v.abs() <= zero {
            "0".to_string()
        } else if scientific {
            format!("{v:.d$e}")
        } else {
            format!("{v:.d$}")
        }
    };
    let exact = |d: usize| {
        ticks.iter().all(|&v| {
            text(v, d)
                .parse::<f64>()
                .is_ok_and(|back| (back - v).abs() <= step * 1e-3)
        })
    };
    let decimals = (0..=12).find(|&d| exact(d)).unwrap_or(12);
    move |v: &f64| text(*v, decimals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_range_pads_flat_and_empty() {
        let mut e = Extent::default();
        assert_eq!(auto_range(e), (0.0, 1.0));
        e.add(3.0);
        e.add(f64::NAN);
        let (lo, hi) = auto_range(e);
        assert!(lo < 3.0 && hi > 3.0);
        let mut z = Extent::default();
        z.add(0.0);
        assert_eq!(auto_range(z), (-1.0, 1.0));
    }

    #[test]
    fn auto_range_has_margin() {
        let mut e = Extent::default();
        e.add(0.0);
        e.add(10.0);
        assert_eq!(auto_range(e), (-0.5, 10.5));
    }

    #[test]
    fn equal_aspect_matches_units_per_pixel() {
        let (x, y) = equalize((0.0, 10.0), (0.0, 10.0), 400, 200);
        assert!(((x.1 - x.0) / 400.0 - (y.1 - y.0) / 200.0).abs() < 1e-12);
        assert_eq!(y, (0.0, 10.0));
    }

    #[test]
    fn tick_text() {
        let f = tick_formatter((0.0, 100.0), 8);
        assert_eq!(f(&50.0), "50");
        let f = tick_formatter((-0.5, 5.8), 7);
        assert_eq!(f(&5.0), "5");
        let f = tick_formatter((-0.022, 0.022), 7);
        assert_eq!(f(&0.01), "0.01");
        let f = tick_formatter((0.0, 1.05), 8);
        assert_eq!(f(&0.5), "0.5");
        let f = tick_formatter((0.0, 1e-5), 7);
        assert_eq!(f(&5e-6), "5e-6");
        assert_eq!(f(&0.0), "0");
        // 1.5e-5 is a tick, so every label gets one decimal.
        let f = tick_formatter((0.0, 2.5e-5), 7);
        assert_eq!(f(&5e-6), "5.0e-6");
        let f = tick_formatter((1e6, 1.5e6), 7);
        assert_eq!(f(&1.2e6), "1.2e6");
    }
}
