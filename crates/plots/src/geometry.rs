//! Pure geometry on data-space polylines: gap splitting, pixel-aware
//! decimation, clipping to the plot window and dash patterns.
//!
//! Nothing here touches plotters, so all of it is unit-testable.

/// Magnitudes above this are treated like NaN: plotters maps coordinates
/// with `f64 -> i32` arithmetic and tick generation that misbehaves near
/// `f64::MAX`.
pub(crate) const MAX_ABS: f64 = 1e300;

/// A value that can be placed on an axis.
#[inline]
pub(crate) fn drawable(v: f64) -> bool {
    v.is_finite() && v.abs() <= MAX_ABS
}

/// An axis-aligned window in data coordinates: `(x0, x1)` by `(y0, y1)`,
/// with `x0 < x1` and `y0 < y1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Window {
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Window {
    pub(crate) fn contains(&self, p: (f64, f64)) -> bool {
        p.0 >= self.x.0 && p.0 <= self.x.1 && p.1 >= self.y.0 && p.1 <= self.y.1
    }

    /// Liang–Barsky: the part of segment `a`–`b` inside the window, if any.
    pub(crate) fn clip_segment(
        &self,
        a: (f64, f64),
        b: (f64, f64),
    ) -> Option<((f64, f64), (f64, f64))> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let mut t0 = 0.0_f64;
        let mut t1 = 1.0_f64;
        for (p, q) in [
            (-dx, a.0 - self.x.0),
            (dx, self.x.1 - a.0),
            (-dy, a.1 - self.y.0),
            (dy, self.y.1 - a.1),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
                if t0 > t1 {
                    return None;
                }
            }
        }
        let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
        let start = if t0 == 0.0 { a } else { at(t0) };
        let end = if t1 == 1.0 { b } else { at(t1) };
        Some((start, end))
    }

    /// Does segment `a`–`b` touch the window?
    pub(crate) fn hits_segment(&self, a: (f64, f64), b: (f64, f64)) -> bool {
        self.clip_segment(a, b).is_some()
    }
}

/// Pair `x` with `y` and split into runs of consecutive drawable points.
/// A NaN, an infinity or an absurd magnitude in either coordinate is a gap.
pub fn split_finite(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if drawable(a) && drawable(b) {
            cur.push((a, b));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Reduce one gap-free polyline for drawing in a `width_px` × `height_px`
/// plot showing `x_range` × `y_range`, without changing what is drawn.
///
/// An extended M4 rule on runs of consecutive points: points that fall in the
/// same pixel column are replaced by the first and the last of the run and
/// the ones holding its lowest and highest `y` and `x` (in their original
/// order); then the same along pixel rows. Every extreme that can show up as
/// a pixel is kept, in particular the global minimum and maximum of `x` and
/// `y` and both end points. Works for time series (x increasing; at most 4
/// points per column survive) and x–y trajectories alike.
///
/// ```
/// let x: Vec<f64> = (0..100_000).map(|i| i as f64 * 1e-3).collect();
/// let y: Vec<f64> = x.iter().map(|t| (t * 7.0).sin() * t).collect();
/// let pts: Vec<(f64, f64)> = x.iter().copied().zip(y.iter().copied()).collect();
/// let d = plots::decimate(&pts, (0.0, 100.0), (-100.0, 100.0), 800, 500);
/// assert!(d.len() <= 4 * 800 + 4);
/// assert_eq!(d.first(), pts.first());
/// assert_eq!(d.last(), pts.last());
/// ```
pub fn decimate(
    points: &[(f64, f64)],
    x_range: (f64, f64),
    y_range: (f64, f64),
    width_px: u32,
    height_px: u32,
) -> Vec<(f64, f64)> {
    let key = |v: f64, r: (f64, f64), px: u32| -> i64 {
        let span = r.1 - r.0;
        if span.is_nan() || span <= 0.0 {
            return 0;
        }
        // `as` saturates, so points far outside the window are harmless.
        ((v - r.0) / span * f64::from(px.max(1))).floor() as i64
    };
    let by_column = extreme_runs(points, |p| key(p.0, x_range, width_px));
    extreme_runs(&by_column, |p| key(p.1, y_range, height_px))
}

/// For each maximal run of consecutive points sharing `key`, keep the first,
/// the last and the argmin/argmax of each coordinate, in index order.
fn extreme_runs(points: &[(f64, f64)], key: impl Fn(&(f64, f64)) -> i64) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(points.len().min(1 << 16));
    let mut start = 0;
    while start < points.len() {
        let k = key(&points[start]);
        let mut end = start + 1;
        while end < points.len() && key(&points[end]) == k {
            end += 1;
        }
        let run = &points[start..end];
        if run.len() <= 6 {
            out.extend_from_slice(run);
        } else {
            let mut idx = [0, run.len() - 1, 0, 0, 0, 0];
            for (i, p) in run.iter().enumerate() {
                if p.1 < run[idx[2]].1 {
                    idx[2] = i;
                }
                if p.1 > run[idx[3]].1 {
                    idx[3] = i;
                }
                if p.0 < run[idx[4]].0 {
                    idx[4] = i;
                }
                if p.0 > run[idx[5]].0 {
                    idx[5] = i;
                }
            }
            idx.sort_unstable();
            let mut last = usize::MAX;
            for i in idx {
                if i != last {
                    out.push(run[i]);
                    last = i;
                }
            }
        }
        start = end;
    }
    out
}

/// Cut a polyline to the window; pieces that leave and re-enter become
/// separate polylines. Isolated points inside the window survive as
/// one-point polylines.
pub(crate) fn clip_polyline(points: &[(f64, f64)], w: &Window) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    if points.len() == 1 {
        if w.contains(points[0]) {
            out.push(points.to_vec());
        }
        return out;
    }
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for pair in points.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        match w.clip_segment(a, b) {
            Some((s, e)) => {
                if cur.last() != Some(&s) {
                    if !cur.is_empty() {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.push(s);
                }
                cur.push(e);
                if e != b {
                    out.push(std::mem::take(&mut cur));
                }
            }
            None => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Split polylines into the "on" pieces of a dash pattern measured in
/// pixels. `px_per_unit` converts data units to pixels on each axis; the
/// pattern phase carries across vertices (and across the polylines of one
/// series). At most `max_repeats` pattern periods are emitted per call: a
/// longer path (a chattering signal drawn edge to edge) stretches the pattern
/// instead, which bounds the SVG size.
pub(crate) fn dash_polylines(
    lines: &[Vec<(f64, f64)>],
    pattern_px: &[f64],
    px_per_unit: (f64, f64),
    max_repeats: f64,
) -> Vec<Vec<(f64, f64)>> {
    let period: f64 = pattern_px.iter().sum();
    if pattern_px.is_empty() || period.is_nan() || period <= 0.0 {
        return lines.to_vec();
    }
    let (sx, sy) = px_per_unit;
    let seg_len = |a: (f64, f64), b: (f64, f64)| ((b.0 - a.0) * sx).hypot((b.1 - a.1) * sy);
    let total: f64 = lines
        .iter()
        .flat_map(|l| l.windows(2).map(|w| seg_len(w[0], w[1])))
        .sum();
    let stretch = if total / period > max_repeats {
        total / (period * max_repeats)
    } else {
        1.0
    };
    let pattern: Vec<f64> = pattern_px.iter().map(|d| d * stretch).collect();

    let mut out = Vec::new();
    let mut idx = 0; // current pattern element; even = on, odd = off
    let mut left = pattern[0]; // pixels left in the current element
    for line in lines {
        if line.len() == 1 {
            out.push(line.clone());
            continue;
        }
        let mut cur: Vec<(f64, f64)> = Vec::new();
        if idx % 2 == 0 {
            cur.push(line[0]);
        }
        for w in line.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = seg_len(a, b);
            let mut pos = 0.0;
            while len - pos > left {
                pos += left;
                let t = pos / len;
                let p = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                if idx % 2 == 0 {
                    cur.push(p);
                    out.push(std::mem::take(&mut cur));
                } else {
                    cur.push(p);
                }
                idx = (idx + 1) % pattern.len();
                left = pattern[idx];
            }
            left -= len - pos;
            if idx % 2 == 0 {
                cur.push(b);
            }
        }
        if idx % 2 == 0 && cur.len() >= 2 {
            out.push(cur);
        }
    }
    out
}

/// Reduce a band (`x`, `lo`, `hi` triples, gap-free) to at most two
/// vertices per run of points sharing a pixel column, keeping the envelope:
/// the lowest `lo` and the highest `hi` of the run.
pub(crate) fn decimate_band(
    triples: &[(f64, f64, f64)],
    x_range: (f64, f64),
    width_px: u32,
) -> Vec<(f64, f64, f64)> {
    let span = x_range.1 - x_range.0;
    let key = |x: f64| -> i64 {
        if span > 0.0 {
            ((x - x_range.0) / span * f64::from(width_px.max(1))).floor() as i64
        } else {
            0
        }
    };
    let mut out = Vec::new();
    let mut start = 0;
    while start < triples.len() {
        let k = key(triples[start].0);
        let mut end = start + 1;
        while end < triples.len() && key(triples[end].0) == k {
            end += 1;
        }
        let run = &triples[start..end];
        if run.len() <= 2 {
            out.extend_from_slice(run);
        } else {
            let lo = run.iter().map(|t| t.1).fold(f64::INFINITY, f64::min);
            let hi = run.iter().map(|t| t.2).fold(f64::NEG_INFINITY, f64::max);
            out.push((run[0].0, lo, hi));
            out.push((run[run.len() - 1].0, lo, hi));
        }
        start = end;
    }
    out
}

/// Sutherland–Hodgman: the part of a polygon inside the window.
pub(crate) fn clip_polygon(poly: &[(f64, f64)], w: &Window) -> Vec<(f64, f64)> {
    type Inside = fn(&Window, (f64, f64)) -> bool;
    type Cut = fn(&Window, (f64, f64), (f64, f64)) -> (f64, f64);
    let edges: [(Inside, Cut); 4] = [
        (
            |w, p| p.0 >= w.x.0,
            |w, a, b| {
                let t = (w.x.0 - a.0) / (b.0 - a.0);
                (w.x.0, a.1 + t * (b.1 - a.1))
            },
        ),
        (
            |w, p| p.0 <= w.x.1,
            |w, a, b| {
                let t = (w.x.1 - a.0) / (b.0 - a.0);
                (w.x.1, a.1 + t * (b.1 - a.1))
            },
        ),
        (
            |w, p| p.1 >= w.y.0,
            |w, a, b| {
                let t = (w.y.0 - a.1) / (b.1 - a.1);
                (a.0 + t * (b.0 - a.0), w.y.0)
            },
        ),
        (
            |w, p| p.1 <= w.y.1,
            |w, a, b| {
                let t = (w.y.1 - a.1) / (b.1 - a.1);
                (a.0 + t * (b.0 - a.0), w.y.1)
            },
        ),
    ];
    let mut cur = poly.to_vec();
    for (inside, cut) in edges {
        if cur.is_empty() {
            break;
        }
        let input = std::mem::take(&mut cur);
        let mut prev = input[input.len() - 1];
        for &p in &input {
            match (inside(w, p), inside(w, prev)) {
                (true, true) => cur.push(p),
                (true, false) => {
                    cur.push(cut(w, prev, p));
                    cur.push(p);
                }
                (false, true) => cur.push(cut(w, prev, p)),
                (false, false) => {}
            }
            prev = p;
        }
    }
    cur
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: Window = Window {
        x: (0.0, 1.0),
        y: (0.0, 1.0),
    };

    #[test]
    fn split_at_gaps() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [0.0, f64::NAN, 2.0, 3.0, f64::INFINITY, 5.0];
        let s = split_finite(&x, &y);
        assert_eq!(
            s,
            vec![
                vec![(0.0, 0.0)],
                vec![(2.0, 2.0), (3.0, 3.0)],
                vec![(5.0, 5.0)]
            ]
        );
    }

    #[test]
    fn clip_keeps_inside_and_cuts_crossings() {
        let pts = [(-1.0, 0.5), (0.5, 0.5), (2.0, 0.5), (2.0, 0.8), (0.5, 0.8)];
        let c = clip_polyline(&pts, &W);
        assert_eq!(
            c,
            vec![
                vec![(0.0, 0.5), (0.5, 0.5), (1.0, 0.5)],
                vec![(1.0, 0.8), (0.5, 0.8)]
            ]
        );
        assert!(clip_polyline(&[(3.0, 3.0), (4.0, 4.0)], &W).is_empty());
    }

    #[test]
    fn dashes_cover_half_of_a_line() {
        let line = vec![vec![(0.0, 0.0), (1.0, 0.0)]];
        let d = dash_polylines(&line, &[10.0, 10.0], (100.0, 100.0), 1e6);
        assert_eq!(d.len(), 5);
        let on: f64 = d.iter().map(|l| (l[l.len() - 1].0 - l[0].0) * 100.0).sum();
        assert!((on - 50.0).abs() < 1e-9, "{on}");
    }

    #[test]
    fn polygon_clip_to_window() {
        let sq = [(-1.0, 0.25), (2.0, 0.25), (2.0, 0.75), (-1.0, 0.75)];
        let c = clip_polygon(&sq, &W);
        assert_eq!(c.len(), 4);
        assert!(c.iter().all(|p| W.contains(*p)));
        assert!(clip_polygon(&[(2.0, 2.0), (3.0, 2.0), (3.0, 3.0)], &W).is_empty());
    }

    #[test]
    fn band_decimation_keeps_envelope() {
        let t: Vec<(f64, f64, f64)> = (0..1000)
            .map(|i| (i as f64 / 1000.0, -((i % 7) as f64), (i % 11) as f64))
            .collect();
        let d = decimate_band(&t, (0.0, 1.0), 10);
        assert!(d.len() <= 20);
        assert_eq!(d.iter().map(|p| p.1).fold(0.0, f64::min), -6.0);
        assert_eq!(d.iter().map(|p| p.2).fold(0.0, f64::max), 10.0);
    }

    #[test]
    fn dash_budget_bounds_output() {
        let zig: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, (i % 2) as f64)).collect();
        let d = dash_polylines(&[zig], &[6.0, 4.0], (1.0, 500.0), 100.0);
        assert!(d.len() <= 102, "{}", d.len());
    }
}
