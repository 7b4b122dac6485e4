//! Histogram binning.

use crate::geometry::drawable;

/// Count `values` into `bins` equal bins over `range = (lo, hi)`.
///
/// Bins are half-open `[lo + i w, lo + (i + 1) w)` except the last, which
/// also takes `hi`. Values outside the range and non-finite values are not
/// counted. Returns an empty vector when `bins == 0` or the range is not a
/// finite `lo < hi`.
///
/// ```
/// let c = plots::bin_counts(&[0.0, 0.5, 1.0, 2.0, f64::NAN, 9.0], 2, (0.0, 2.0));
/// assert_eq!(c, vec![2, 2]);
/// ```
pub fn bin_counts(values: &[f64], bins: usize, range: (f64, f64)) -> Vec<u64> {
    let (lo, hi) = range;
    if bins == 0 || !(drawable(lo) && drawable(hi) && lo < hi) {
        return Vec::new();
    }
    let mut counts = vec![0_u64; bins];
    let scale = bins as f64 / (hi - lo);
    for &v in values {
        if !(v >= lo && v <= hi) {
            continue;
        }
        // Rounding can push a value just below `hi` to index `bins`.
        let i = (((v - lo) * scale).floor() as usize).min(bins - 1);
        counts[i] += 1;
    }
    counts
}

/// [`bin_counts`] with a weight per value (`weights[i]` for `values[i]`):
/// the bins' total weights.
pub(crate) fn bin_weights(
    values: &[f64],
    weights: &[f64],
    bins: usize,
    range: (f64, f64),
) -> Vec<f64> {
    let (lo, hi) = range;
    if bins == 0 || !(drawable(lo) && drawable(hi) && lo < hi) {
        return Vec::new();
    }
    let mut total = vec![0.0; bins];
    let scale = bins as f64 / (hi - lo);
    for (&v, &w) in values.iter().zip(weights) {
        if !(v >= lo && v <= hi && w.is_finite()) {
            continue;
        }
        let i = (((v - lo) * scale).floor() as usize).min(bins - 1);
        total[i] += w;
    }
    total
}

/// Bin edges matching [`bin_counts`]: `bins + 1` values from `lo` to `hi`.
pub(crate) fn bin_edges(bins: usize, range: (f64, f64)) -> Vec<f64> {
    let (lo, hi) = range;
    (0..=bins)
        .map(|i| {
            if i == bins {
                hi
            } else {
                lo + (hi - lo) * (i as f64 / bins as f64)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_and_counts_agree() {
        let e = bin_edges(4, (0.0, 1.0));
        assert_eq!(e, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        let c = bin_counts(&[0.0, 0.25, 0.49, 0.75, 1.0, 1.01, -0.1], 4, (0.0, 1.0));
        assert_eq!(c, vec![1, 2, 0, 2]);
    }

    #[test]
    fn weights_count_as_repeats() {
        let w = bin_weights(&[0.1, 0.6, 0.7, 3.0], &[2.0, 1.0, 0.5, 9.0], 2, (0.0, 1.0));
        assert_eq!(w, vec![2.0, 1.5]);
        assert_eq!(bin_counts(&[0.1, 0.1, 0.6, 0.7], 2, (0.0, 1.0)), vec![2, 2]);
    }

    #[test]
    fn degenerate_inputs_give_nothing() {
        assert!(bin_counts(&[1.0], 0, (0.0, 1.0)).is_empty());
        assert!(bin_counts(&[1.0], 3, (1.0, 1.0)).is_empty());
        assert!(bin_counts(&[1.0], 3, (f64::NAN, 1.0)).is_empty());
    }
}
