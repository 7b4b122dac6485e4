//! A dense box-constrained QP, `min 1/2 x^T H x + c^T x` subject to
//! `lo <= x <= hi`, solved by the projected Newton method (Bertsekas,
//! "Projected Newton methods for optimization problems with simple
//! constraints", SIAM J. Control Optim. 20(2), 1982): the variables at a
//! bound whose gradient pushes them out are held, a Newton step is taken on
//! the others (a Cholesky factor of their block of `H`), and the step is
//! projected back into the box with an Armijo search along the projection
//! arc.
//!
//! Why by hand: the MPC's condensed problem is exactly this (its only
//! constraints are the actuators' ranges), it is re-solved at every control
//! period from the previous plan shifted by one step, and from such a warm
//! start the active set rarely changes: one or two factorisations. An
//! interior-point solver cannot start from a plan and factorises its whole
//! KKT system a dozen times per solve. `tests/mpc` checks the answers
//! against `clarabel`'s; `cargo bench -p controllers --bench mpc` measures
//! both.
//!
//! Every iterate is inside the box (a projection), so stopping early still
//! gives an admissible point, with a lower cost than its start.

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QpReport {
    /// Newton iterations taken (factorisations of a free block).
    pub iterations: usize,
    /// Whether the projected gradient met the tolerance. `false`: the
    /// iteration limit was reached, or a step no longer lowered the cost;
    /// the answer is then admissible but not optimal.
    pub converged: bool,
}

/// The most Newton iterations of one solve. From a cold start a few times
/// the number of active-set changes; warm starts take one or two.
pub const MAX_QP_ITERATIONS: usize = 100;

/// Solves the box QP of `h` (`n x n`, row-major, symmetric positive
/// definite), `c`, `lo`, `hi` from `x` (its start, clamped into the box
/// first), which becomes the answer. `work` is scratch of at least `n * n`
/// entries. A non-finite `h` or `c` leaves `x` non-finite.
pub fn solve_box_qp(
    h: &[f64],
    c: &[f64],
    lo: &[f64],
    hi: &[f64],
    x: &mut [f64],
    work: &mut Vec<f64>,
) -> QpReport {
    let n = c.len();
    debug_assert!(h.len() == n * n && lo.len() == n && hi.len() == n && x.len() == n);
    if h.iter().chain(c).any(|v| !v.is_finite()) {
        x.fill(f64::NAN);
        return QpReport {
            iterations: 0,
            converged: false,
        };
    }
    for i in 0..n {
        let v = if x[i].is_finite() { x[i] } else { 0.0 };
        x[i] = v.clamp(lo[i], hi[i]);
    }
    work.resize(n * n, 0.0);
    let mut g = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut trial = vec![0.0; n];
    let mut free = vec![0usize; n];
    let scale = 1.0 + c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = 1e-10 * scale;
    let mut iterations = 0;
    let mut cost = objective(h, c, x);
    loop {
        gradient(h, c, x, &mut g);
        // The projected gradient's size: zero exactly at the optimum.
        let mut pg = 0.0f64;
        for i in 0..n {
            let step = (x[i] - g[i]).clamp(lo[i], hi[i]) - x[i];
            pg = pg.max(step.abs());
        }
        if pg <= tol {
            return QpReport {
                iterations,
                converged: true,
            };
        }
        if iterations == MAX_QP_ITERATIONS {
            return QpReport {
                iterations,
                converged: false,
            };
        }
        iterations += 1;
        // Held: at (or within eps of) a bound that the gradient pushes
        // against. Bertsekas's eps shrinks with the projected gradient.
        let eps = pg.min(1e-3);
        let mut m = 0;
        for i in 0..n {
            let at_lo = x[i] <= lo[i] + eps && g[i] > 0.0;
            let at_hi = x[i] >= hi[i] - eps && g[i] < 0.0;
            if !(at_lo || at_hi) {
                free[m] = i;
                m += 1;
            }
        }
        // Held variables take a diagonally scaled gradient step (D of
        // Bertsekas's x(a) = P[x - a D g]): it carries one within eps of
        // its bound onto it, where the projection keeps it.
        for i in 0..n {
            d[i] = -g[i] / h[i * n + i];
        }
        if m > 0 {
            // H_FF d_F = -g_F, in the scratch's leading m x m block.
            for (p, &i) in free[..m].iter().enumerate() {
                for (q, &j) in free[..m].iter().enumerate() {
                    work[p * m + q] = h[i * n + j];
                }
                trial[p] = -g[i];
            }
            cholesky_solve(&mut work[..m * m], &mut trial[..m], m);
            for (p, &i) in free[..m].iter().enumerate() {
                d[i] = trial[p];
            }
        }
        // Armijo along the projection arc x(a) = P(x + a d).
        let mut alpha = 1.0;
        let mut accepted = false;
        for _ in 0..40 {
            for i in 0..n {
                trial[i] = (x[i] + alpha * d[i]).clamp(lo[i], hi[i]);
            }
            let t = objective(h, c, &trial);
            let mut decrease = 0.0;
            for i in 0..n {
                decrease += g[i] * (x[i] - trial[i]);
            }
            if t <= cost - 1e-4 * decrease && t < cost {
                accepted = true;
                cost = t;
                x.copy_from_slice(&trial);
                break;
            }
            alpha *= 0.5;
        }
        if !accepted {
            // No step lowers the cost: the optimum to rounding.
            return QpReport {
                iterations,
                converged: pg <= 1e-7 * scale,
            };
        }
    }
}

/// `1/2 x^T H x + c^T x`.
pub fn objective(h: &[f64], c: &[f64], x: &[f64]) -> f64 {
    let n = c.len();
    let mut v = 0.0;
    for i in 0..n {
        let row = &h[i * n..(i + 1) * n];
        let mut hx = 0.0;
        for j in 0..n {
            hx += row[j] * x[j];
        }
        v += x[i] * (0.5 * hx + c[i]);
    }
    v
}

fn gradient(h: &[f64], c: &[f64], x: &[f64], g: &mut [f64]) {
    let n = c.len();
    for i in 0..n {
        let row = &h[i * n..(i + 1) * n];
        let mut s = c[i];
        for j in 0..n {
            s += row[j] * x[j];
        }
        g[i] = s;
    }
}

/// Solves `a x = b` in place for a symmetric positive definite `m x m` `a`
/// (row-major; overwritten by its Cholesky factor); `b` becomes `x`.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], m: usize) {
    for j in 0..m {
        let mut dj = a[j * m + j];
        for k in 0..j {
            dj -= a[j * m + k] * a[j * m + k];
        }
        let dj = dj.max(f64::MIN_POSITIVE).sqrt();
        a[j * m + j] = dj;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for k in 0..j {
                s -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = s / dj;
        }
    }
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * m + k] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= a[k * m + i] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
}
