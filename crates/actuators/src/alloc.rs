//! Bounded least-squares allocation: the thrusts that come closest to a
//! demanded wrench within their ranges.
//!
//! `f = argmin ||W (B f - tau)||^2 + mu ||f||^2` subject to `lo <= f <= hi`
//! (SPEC 9.1), a strictly convex box QP `min 1/2 f^T H f - g^T f` with
//! `H = B^T W^2 B + mu I` and `g = B^T W^2 tau`. At most
//! [`MAX_CHANNELS`](crate::MAX_CHANNELS) variables, so a primal active-set
//! method with a dense Cholesky factor of the free block finishes in a few
//! iterations and allocates nothing; `tests/main.rs` checks it against the
//! interior-point solver `clarabel` on random layouts and wrenches.

use crate::MAX_CHANNELS;

/// A box QP of one layout, factored for repeated wrenches.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxLsq {
    n: usize,
    /// `H` (row-major, `n x n`).
    h: [[f64; MAX_CHANNELS]; MAX_CHANNELS],
    /// `B^T W^2` (`n x 6`), so that `g = bw * tau`.
    bw: [[f64; 6]; MAX_CHANNELS],
    /// `H^-1 B^T W^2` (`n x 6`): the unconstrained minimiser `K tau`, which
    /// is the answer whenever it lies in the box (a strictly convex QP).
    k: [[f64; 6]; MAX_CHANNELS],
    lo: [f64; MAX_CHANNELS],
    hi: [f64; MAX_CHANNELS],
}

/// Where a variable is in the active set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Free,
    Lo,
    Hi,
}

/// The most active-set changes of one solve: each adds or frees one bound,
/// and a strictly convex QP never returns to a working set. With at most
/// 16 variables a solve needs about `n` from a cold start; 64 is a guard
/// (the property test asserts it is never reached).
const MAX_ITER: usize = 64;

impl BoxLsq {
    /// The QP of the wrench map `b` (`b[axis][j]`, 6 x n), axis weights `w`,
    /// regularisation `mu > 0` and ranges `lo <= hi`.
    pub fn new(
        b: &[[f64; MAX_CHANNELS]; 6],
        n: usize,
        w: &[f64; 6],
        mu: f64,
        lo: &[f64],
        hi: &[f64],
    ) -> Self {
        assert!(n <= MAX_CHANNELS && lo.len() == n && hi.len() == n);
        let mut h = [[0.0; MAX_CHANNELS]; MAX_CHANNELS];
        let mut bw = [[0.0; 6]; MAX_CHANNELS];
        for j in 0..n {
            for a in 0..6 {
                bw[j][a] = b[a][j] * w[a] * w[a];
            }
            for k in 0..n {
                let mut s = 0.0;
                for a in 0..6 {
                    s += bw[j][a] * b[a][k];
                }
                h[j][k] = s + if j == k { mu } else { 0.0 };
            }
        }
        let mut l = [0.0; MAX_CHANNELS];
        let mut u = [0.0; MAX_CHANNELS];
        l[..n].copy_from_slice(lo);
        u[..n].copy_from_slice(hi);
        let mut k = [[0.0; 6]; MAX_CHANNELS];
        for a in 0..6 {
            let mut hc = h;
            let mut col = [0.0; MAX_CHANNELS];
            for j in 0..n {
                col[j] = bw[j][a];
            }
            cholesky_solve(&mut hc, &mut col, n);
            for j in 0..n {
                k[j][a] = col[j];
            }
        }
        BoxLsq {
            n,
            h,
            bw,
            k,
            lo: l,
            hi: u,
        }
    }

    /// The number of variables.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no variables.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// `1/2 f^T H f - g^T f`, the objective up to the constant
    /// `||W tau||^2 / 2`.
    pub fn objective(&self, f: &[f64], tau: &[f64; 6]) -> f64 {
        let g = self.g(tau);
        let mut v = 0.0;
        for j in 0..self.n {
            let mut hf = 0.0;
            for k in 0..self.n {
                hf += self.h[j][k] * f[k];
            }
            v += 0.5 * f[j] * hf - g[j] * f[j];
        }
        v
    }

    fn g(&self, tau: &[f64; 6]) -> [f64; MAX_CHANNELS] {
        let mut g = [0.0; MAX_CHANNELS];
        for j in 0..self.n {
            let mut s = 0.0;
            for a in 0..6 {
                s += self.bw[j][a] * tau[a];
            }
            g[j] = s;
        }
        g
    }

    /// The optimal thrusts for `tau`, starting from `warm` (the previous
    /// solution, or zeros): `f[..n]` and the number of active-set changes.
    /// A non-finite `tau` gives non-finite thrusts, which the run reports.
    pub fn solve(&self, tau: &[f64; 6], warm: &[f64]) -> ([f64; MAX_CHANNELS], usize) {
        let n = self.n;
        let g = self.g(tau);
        let mut f = [0.0; MAX_CHANNELS];
        if g[..n].iter().any(|v| !v.is_finite()) {
            f[..n].fill(f64::NAN);
            return (f, 0);
        }
        // Inside the box the unconstrained minimiser is the optimum: a
        // matrix-vector product, the common case of a run within its limits.
        let mut inside = true;
        for j in 0..n {
            let mut x = 0.0;
            for a in 0..6 {
                x += self.k[j][a] * tau[a];
            }
            f[j] = x;
            inside &= x >= self.lo[j] && x <= self.hi[j];
        }
        if inside {
            return (f, 0);
        }
        let mut side = [Side::Free; MAX_CHANNELS];
        for j in 0..n {
            let x = warm.get(j).copied().unwrap_or(0.0);
            let x = if x.is_finite() { x } else { 0.0 };
            f[j] = x.clamp(self.lo[j], self.hi[j]);
            side[j] = if f[j] <= self.lo[j] {
                Side::Lo
            } else if f[j] >= self.hi[j] {
                Side::Hi
            } else {
                Side::Free
            };
        }
        for iter in 0..MAX_ITER {
            // The minimiser over the free variables, the bound ones fixed.
            let mut idx = [0usize; MAX_CHANNELS];
            let mut m = 0;
            for j in 0..n {
                if side[j] == Side::Free {
                    idx[m] = j;
                    m += 1;
                }
            }
            let mut x = [0.0; MAX_CHANNELS];
            if m > 0 {
                let mut a = [[0.0; MAX_CHANNELS]; MAX_CHANNELS];
                let mut rhs = [0.0; MAX_CHANNELS];
                for (p, &j) in idx[..m].iter().enumerate() {
                    let mut r = g[j];
                    for k in 0..n {
                        if side[k] != Side::Free {
                            r -= self.h[j][k] * f[k];
                        }
                    }
                    rhs[p] = r;
                    for (q, &k) in idx[..m].iter().enumerate() {
                        a[p][q] = self.h[j][k];
                    }
                }
                cholesky_solve(&mut a, &mut rhs, m);
                x[..m].copy_from_slice(&rhs[..m]);
            }
            // Step towards it as far as the bounds allow.
            let mut alpha = 1.0;
            let mut block = None;
            for (p, &j) in idx[..m].iter().enumerate() {
                let d = x[p] - f[j];
                if x[p] < self.lo[j] && d < 0.0 {
                    let a = (self.lo[j] - f[j]) / d;
                    if a < alpha {
                        alpha = a;
                        block = Some((j, Side::Lo));
                    }
                } else if x[p] > self.hi[j] && d > 0.0 {
                    let a = (self.hi[j] - f[j]) / d;
                    if a < alpha {
                        alpha = a;
                        block = Some((j, Side::Hi));
                    }
                }
            }
            for (p, &j) in idx[..m].iter().enumerate() {
                f[j] = (f[j] + alpha * (x[p] - f[j])).clamp(self.lo[j], self.hi[j]);
            }
            if let Some((j, s)) = block {
                f[j] = if s == Side::Lo {
                    self.lo[j]
                } else {
                    self.hi[j]
                };
                side[j] = s;
                continue;
            }
            // At the subspace minimum: free the bound with the most wrong
            // multiplier, or stop.
            let mut worst = (0.0, None);
            for j in 0..n {
                if side[j] == Side::Free {
                    continue;
                }
                let mut grad = -g[j];
                for k in 0..n {
                    grad += self.h[j][k] * f[k];
                }
                // At lo the objective must not fall as f grows (grad >= 0);
                // at hi it must not fall as f shrinks (grad <= 0).
                let wrong = if side[j] == Side::Lo { -grad } else { grad };
                let scale = 1e-12 * (1.0 + self.h[j][j] * (self.hi[j] - self.lo[j]));
                if wrong > scale && wrong > worst.0 {
                    worst = (wrong, Some(j));
                }
            }
            match worst.1 {
                Some(j) => side[j] = Side::Free,
                None => return (f, iter),
            }
        }
        (f, MAX_ITER)
    }
}

/// Solves `a x = b` in place (`b` becomes `x`) for the leading `m x m`
/// block of a symmetric positive definite `a`.
fn cholesky_solve(
    a: &mut [[f64; MAX_CHANNELS]; MAX_CHANNELS],
    b: &mut [f64; MAX_CHANNELS],
    m: usize,
) {
    for j in 0..m {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        let d = d.max(f64::MIN_POSITIVE).sqrt();
        a[j][j] = d;
        for i in j + 1..m {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s / d;
        }
    }
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i][k] * b[k];
        }
        b[i] = s / a[i][i];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= a[k][i] * b[k];
        }
        b[i] = s / a[i][i];
    }
}
