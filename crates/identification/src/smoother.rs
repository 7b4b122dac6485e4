//! Savitzky-Golay smoothing and differentiation (Savitzky and Golay, Anal.
//! Chem. 36 (8), 1964): at every row, a polynomial of degree `order` is
//! fitted by least squares to the `2 half_window + 1` rows around it, and
//! its value and slope there are the smoothed signal and its derivative.
//!
//! The fit is done in the logged times themselves, so an uneven step is
//! handled; near a segment's ends the window is shifted inside the segment
//! (SciPy's `mode="interp"`). On evenly spaced rows away from the ends it
//! is the classic filter (the tests check SciPy's `savgol_coeffs`). Written
//! here because the one Rust crate (`savgol-rs`, one release in 2023)
//! smooths only and pulls nalgebra and two fitting crates; the solve is a
//! `(order + 1)²` system per row.

/// The filter's window and degree.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SavitzkyGolay {
    /// Rows either side of the centre: the window has `2 half_window + 1`.
    pub half_window: usize,
    /// Degree of the local polynomial (1 to 4, below the window's length).
    pub order: usize,
}

impl Default for SavitzkyGolay {
    /// 15 rows (0.25 s at 60 Hz), cubic: a quadratic's slope is biased by
    /// the signal's curvature over the window (a cubic's is not, at the
    /// price of more noise), which the coverage test sees.
    fn default() -> Self {
        SavitzkyGolay {
            half_window: 7,
            order: 3,
        }
    }
}

impl SavitzkyGolay {
    /// Whether the window and degree are usable (`1 <= order <= 4`,
    /// `order < 2 half_window + 1`).
    pub fn is_valid(&self) -> bool {
        (1..=4).contains(&self.order) && self.order < 2 * self.half_window + 1
    }

    /// The smoothed values and first derivatives (per second) of `y` at
    /// every time of `t_s` (one segment: increasing times). A segment
    /// shorter than the window is fitted as a whole; one with no more rows
    /// than the degree is differentiated by its end-to-end slope.
    pub fn smooth<const N: usize>(
        &self,
        t_s: &[f64],
        y: &[[f64; N]],
    ) -> (Vec<[f64; N]>, Vec<[f64; N]>) {
        assert_eq!(t_s.len(), y.len(), "one time per row");
        let n = t_s.len();
        let width = (2 * self.half_window + 1).min(n);
        let order = self.order.min(width.saturating_sub(1));
        let mut values = Vec::with_capacity(n);
        let mut slopes = Vec::with_capacity(n);
        for k in 0..n {
            let start = k.saturating_sub(self.half_window).min(n - width);
            let rows = start..start + width;
            if order == 0 {
                values.push(y[k]);
                slopes.push([0.0; N]);
                continue;
            }
            let scale = (t_s[rows.end - 1] - t_s[rows.start]).max(f64::MIN_POSITIVE);
            // Normal equations of the local fit in x = (t - t_k) / scale.
            let m = order + 1;
            let mut a = [[0.0; 5]; 5];
            let mut rhs = [[0.0; N]; 5];
            for j in rows {
                let x = (t_s[j] - t_s[k]) / scale;
                let mut pow = [1.0; 5];
                for d in 1..m {
                    pow[d] = pow[d - 1] * x;
                }
                for r in 0..m {
                    for c in 0..m {
                        a[r][c] += pow[r] * pow[c];
                    }
                    for (i, v) in y[j].iter().enumerate() {
                        rhs[r][i] += pow[r] * v;
                    }
                }
            }
            let coef = solve(&mut a, &mut rhs, m);
            values.push(coef[0]);
            slopes.push(std::array::from_fn(|i| coef[1][i] / scale));
        }
        (values, slopes)
    }
}

/// Gaussian elimination with partial pivoting of the `m x m` system
/// `a x = rhs` (every right-hand side at once); returns rows 0 and 1 of `x`.
fn solve<const N: usize>(
    a: &mut [[f64; 5]; 5],
    rhs: &mut [[f64; N]; 5],
    m: usize,
) -> [[f64; N]; 2] {
    for col in 0..m {
        let pivot = (col..m)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .expect("a column has rows");
        a.swap(col, pivot);
        rhs.swap(col, pivot);
        let d = a[col][col];
        for r in col + 1..m {
            let f = a[r][col] / d;
            for c in col..m {
                a[r][c] -= f * a[col][c];
            }
            for i in 0..N {
                rhs[r][i] -= f * rhs[col][i];
            }
        }
    }
    let mut x = [[0.0; N]; 5];
    for r in (0..m).rev() {
        for i in 0..N {
            let mut s = rhs[r][i];
            for c in r + 1..m {
                s -= a[r][c] * x[c][i];
            }
            x[r][i] = s / a[r][r];
        }
    }
    [x[0], x[1]]
}
