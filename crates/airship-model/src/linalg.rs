//! Fixed-size 3-vectors and 3x3 matrices on the stack.
//!
//! Every 6x6 quantity of the airship is block-diagonal or a pair of 3-blocks
//! (translation, rotation), so the hot path never needs general 6x6 algebra.
//! Plain `Copy` structs keep it allocation-free and let the compiler keep
//! everything in registers; faer serves the batch statistics elsewhere.

use std::ops::{Add, AddAssign, Mul, Neg, Sub};

use lanes::Real;

/// A generalised 6-vector: `[x, y, z, roll, pitch, yaw]`-like quantities,
/// body velocities `[u, v, w, p, q, r]` or wrenches `[X, Y, Z, K, M, N]`.
/// `T` is `f64`, or a lane vector when samples run in lock-step.
pub type Vec6<T = f64> = [T; 6];

/// A 3-vector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3<T = f64>(pub [T; 3]);

/// A 3x3 matrix, row-major.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Mat3<T = f64>(pub [[T; 3]; 3]);

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3([0.0; 3]);
}

impl<T: Real> Vec3<T> {
    /// Builds a vector from its components.
    #[inline(always)]
    pub const fn new(x: T, y: T, z: T) -> Self {
        Vec3([x, y, z])
    }

    /// Every component of every lane `v`.
    #[inline(always)]
    pub fn splat(v: Vec3) -> Self {
        Vec3(v.0.map(T::splat))
    }

    /// Dot product.
    #[inline(always)]
    pub fn dot(self, o: Vec3<T>) -> T {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }

    /// Cross product `self x o`.
    #[inline(always)]
    pub fn cross(self, o: Vec3<T>) -> Vec3<T> {
        let [a0, a1, a2] = self.0;
        let [b0, b1, b2] = o.0;
        Vec3([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    }

    /// Component-wise product (a diagonal matrix times a vector).
    #[inline(always)]
    pub fn hadamard(self, o: Vec3<T>) -> Vec3<T> {
        Vec3([self.0[0] * o.0[0], self.0[1] * o.0[1], self.0[2] * o.0[2]])
    }

    /// Euclidean norm.
    #[inline]
    pub fn norm(self) -> T {
        self.dot(self).sqrt()
    }
}

impl<T: Real> Add for Vec3<T> {
    type Output = Vec3<T>;
    #[inline(always)]
    fn add(self, o: Vec3<T>) -> Vec3<T> {
        Vec3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}

impl<T: Real> AddAssign for Vec3<T> {
    #[inline(always)]
    fn add_assign(&mut self, o: Vec3<T>) {
        *self = *self + o;
    }
}

impl<T: Real> Sub for Vec3<T> {
    type Output = Vec3<T>;
    #[inline(always)]
    fn sub(self, o: Vec3<T>) -> Vec3<T> {
        Vec3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}

impl<T: Real> Neg for Vec3<T> {
    type Output = Vec3<T>;
    #[inline(always)]
    fn neg(self) -> Vec3<T> {
        Vec3([-self.0[0], -self.0[1], -self.0[2]])
    }
}

impl<T: Real> Mul<T> for Vec3<T> {
    type Output = Vec3<T>;
    #[inline(always)]
    fn mul(self, k: T) -> Vec3<T> {
        Vec3([self.0[0] * k, self.0[1] * k, self.0[2] * k])
    }
}

impl Mat3 {
    /// The identity.
    pub const IDENTITY: Mat3 = Mat3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
}

impl<T: Real> Mat3<T> {
    /// A diagonal matrix.
    #[inline(always)]
    pub fn diag(d: Vec3<T>) -> Mat3<T> {
        let o = T::zero();
        Mat3([[d.0[0], o, o], [o, d.0[1], o], [o, o, d.0[2]]])
    }

    /// Row `i`.
    #[inline(always)]
    pub fn row(&self, i: usize) -> Vec3<T> {
        Vec3(self.0[i])
    }

    /// `self * v`.
    #[inline(always)]
    pub fn mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        Vec3([self.row(0).dot(v), self.row(1).dot(v), self.row(2).dot(v)])
    }

    /// `self^T * v`, without forming the transpose.
    #[inline(always)]
    pub fn tr_mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let m = &self.0;
        let [a, b, c] = v.0;
        Vec3([
            m[0][0] * a + m[1][0] * b + m[2][0] * c,
            m[0][1] * a + m[1][1] * b + m[2][1] * c,
            m[0][2] * a + m[1][2] * b + m[2][2] * c,
        ])
    }

    /// The transpose.
    #[inline(always)]
    pub fn transpose(&self) -> Mat3<T> {
        let m = &self.0;
        Mat3([
            [m[0][0], m[1][0], m[2][0]],
            [m[0][1], m[1][1], m[2][1]],
            [m[0][2], m[1][2], m[2][2]],
        ])
    }

    /// `self * o`.
    #[inline]
    pub fn mul_mat(&self, o: &Mat3<T>) -> Mat3<T> {
        let mut out = [[T::zero(); 3]; 3];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = self.0[i][0] * o.0[0][j] + self.0[i][1] * o.0[1][j] + self.0[i][2] * o.0[2][j];
            }
        }
        Mat3(out)
    }

    /// `A diag(d) A^T`, symmetric by construction: the congruence that maps
    /// a diagonal body-frame inertia block to the earth frame.
    #[inline]
    pub fn congruence_diag(a: &Mat3<T>, d: Vec3<T>) -> Mat3<T> {
        let mut out = [[T::zero(); 3]; 3];
        for i in 0..3 {
            for j in i..3 {
                let x = a.0[i][0] * d.0[0] * a.0[j][0]
                    + a.0[i][1] * d.0[1] * a.0[j][1]
                    + a.0[i][2] * d.0[2] * a.0[j][2];
                out[i][j] = x;
                out[j][i] = x;
            }
        }
        Mat3(out)
    }

    /// Determinant.
    #[inline]
    pub fn det(&self) -> T {
        let m = &self.0;
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }

    /// Sum of squared entries (the squared Frobenius norm).
    #[inline]
    pub fn frobenius_sq(&self) -> T {
        let mut sum = T::zero();
        for x in self.0.iter().flatten() {
            sum += *x * *x;
        }
        sum
    }
}

/// Splits a 6-vector into its translational and rotational halves.
#[inline(always)]
pub fn split<T: Real>(x: &Vec6<T>) -> (Vec3<T>, Vec3<T>) {
    (Vec3([x[0], x[1], x[2]]), Vec3([x[3], x[4], x[5]]))
}

/// Joins translational and rotational halves into a 6-vector.
#[inline(always)]
pub fn join<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec6<T> {
    [a.0[0], a.0[1], a.0[2], b.0[0], b.0[1], b.0[2]]
}

/// Euclidean norm of a 6-vector.
#[inline]
pub fn norm6(x: &Vec6) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// A dense 6x6 matrix from two diagonal 3x3 blocks, for tests and reports
/// (the hot path never builds it).
pub fn block_diag(a: &Mat3, b: &Mat3) -> [[f64; 6]; 6] {
    let mut out = [[0.0; 6]; 6];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = a.0[i][j];
            out[i + 3][j + 3] = b.0[i][j];
        }
    }
    out
}

/// A dense 6x6 matrix, row-major: the mass matrix of an airship whose
/// origin is not its CG (built once per airship, never per step).
pub type Mat6<T = f64> = [[T; 6]; 6];

/// The lower Cholesky factor `L` of a symmetric matrix (`A = L L^T`), or
/// `None` unless it is positive definite.
pub fn cholesky6(a: &Mat6) -> Option<Mat6> {
    let mut l = [[0.0; 6]; 6];
    for i in 0..6 {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = a[i][i] - s;
                if !(d.is_finite() && d > 0.0) {
                    return None;
                }
                l[i][i] = d.sqrt();
            } else {
                l[i][j] = (a[i][j] - s) / l[j][j];
            }
        }
    }
    Some(l)
}

/// The inverse of a symmetric positive-definite 6x6 matrix, by its
/// Cholesky factor, or `None` unless it is positive definite.
pub fn spd_inverse6(a: &Mat6) -> Option<Mat6> {
    let l = cholesky6(a)?;
    let mut inv = [[0.0; 6]; 6];
    for col in 0..6 {
        // Solve L y = e_col, then L^T x = y.
        let mut y = [0.0; 6];
        for i in 0..6 {
            let e = if i == col { 1.0 } else { 0.0 };
            let s: f64 = (0..i).map(|k| l[i][k] * y[k]).sum();
            y[i] = (e - s) / l[i][i];
        }
        let mut x = [0.0; 6];
        for i in (0..6).rev() {
            let s: f64 = (i + 1..6).map(|k| l[k][i] * x[k]).sum();
            x[i] = (y[i] - s) / l[i][i];
        }
        for i in 0..6 {
            inv[i][col] = x[i];
        }
    }
    Some(inv)
}

/// `A x` for a dense 6x6 `A`.
#[inline(always)]
pub fn mul6<T: Real>(a: &Mat6<T>, x: &Vec6<T>) -> Vec6<T> {
    lanes::array_from_fn(|i| {
        let mut s = a[i][0] * x[0];
        for j in 1..6 {
            s += a[i][j] * x[j];
        }
        s
    })
}

impl<T: Real> Mat3<T> {
    /// `A B A^T` for a general `B` (symmetric when `B` is).
    #[inline]
    pub fn congruence(a: &Mat3<T>, b: &Mat3<T>) -> Mat3<T> {
        a.mul_mat(b).mul_mat(&a.transpose())
    }

    /// Block `(r, c)` (each 0 or 1) of a 6x6 matrix.
    #[inline]
    pub fn block(m: &Mat6<T>, r: usize, c: usize) -> Mat3<T> {
        Mat3(lanes::array_from_fn(|i| {
            lanes::array_from_fn(|j| m[3 * r + i][3 * c + j])
        }))
    }
}
