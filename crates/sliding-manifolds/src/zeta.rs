//! The quintic `zeta(t)` of the time-specified manifold (paper (16)-(19),
//! SPEC 4.2).

use lanes::Real;
use serde::{Deserialize, Serialize};

use crate::error::indexed_names;
use crate::{ManifoldError, Vec6};

const E0_NAMES: [&str; 6] = indexed_names!("e0");
const DE0_NAMES: [&str; 6] = indexed_names!("de0");
const DDE0_NAMES: [&str; 6] = indexed_names!("dde0");

/// `zeta`, `zeta_dot`, `zeta_ddot` at one time (units of `e`, `e`/s, `e`/s²);
/// with `T` a lane vector, one quintic per lane.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ZetaSample<T = f64> {
    /// `zeta(t)`.
    pub zeta: [T; 6],
    /// `d zeta / dt`.
    pub zeta_dot: [T; 6],
    /// `d² zeta / dt²`.
    pub zeta_ddot: [T; 6],
}

impl ZetaSample {
    /// All zero: the value for every `t > t_s`.
    pub const ZERO: Self = Self {
        zeta: [0.0; 6],
        zeta_dot: [0.0; 6],
        zeta_ddot: [0.0; 6],
    };
}

impl<T: Real> ZetaSample<T> {
    /// All zero, in every lane.
    #[inline(always)]
    pub fn zero() -> Self {
        ZetaSample {
            zeta: [T::zero(); 6],
            zeta_dot: [T::zero(); 6],
            zeta_ddot: [T::zero(); 6],
        }
    }
}

/// Per axis, the quintic that starts at the initial error and its first two
/// derivatives and reaches zero, with zero first and second derivatives, at
/// `t = t_s` (paper (19), SPEC 4.2); zero afterwards:
///
/// ```text
/// zeta = e0 + de0 t + dde0 t²/2
///        - (10 e0/ts³ + 6 de0/ts² + 1.5 dde0/ts) t³
///        + (15 e0/ts⁴ + 8 de0/ts³ + 1.5 dde0/ts²) t⁴
///        - ( 6 e0/ts⁵ + 3 de0/ts⁴ + 0.5 dde0/ts³) t⁵      0 <= t <= t_s
/// zeta = 0                                                 t > t_s
/// ```
///
/// The coefficients are frozen at construction. They are stored in the
/// normalised time `tau = t/t_s` (so every coefficient has the scale of
/// `e0 + de0 t_s + dde0 t_s²` and the sum at `tau = 1` cancels to rounding),
/// with the derivative polynomials precomputed; [`QuinticZeta::eval`] is
/// three Horner evaluations, no `powf`. `t` is time since the start of the
/// run, s; for `t < 0` the polynomial is extrapolated.
///
/// With `T` a lane vector, lane `i` holds the quintic of sample `i`, all
/// with the same `t_s` ([`QuinticZeta::from_lanes`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuinticZeta<T = f64> {
    t_s: f64,
    inv_t_s: f64,
    /// `zeta = sum_k q[k] tau^k`.
    q: [[T; 6]; 6],
    /// `zeta_dot = sum_k dq[k] tau^k` (already divided by `t_s`).
    dq: [[T; 6]; 5],
    /// `zeta_ddot = sum_k ddq[k] tau^k` (already divided by `t_s²`).
    ddq: [[T; 6]; 4],
}

fn check_finite(names: &[&'static str; 6], v: &Vec6) -> Result<(), ManifoldError> {
    match names.iter().zip(v).find(|(_, x)| !x.is_finite()) {
        Some((name, &value)) => Err(ManifoldError::NonFiniteInput { name, value }),
        None => Ok(()),
    }
}

impl QuinticZeta {
    /// Freezes the coefficients from the initial error `e0` (m, rad), its
    /// rate `de0` and acceleration `dde0`, and the specified time `t_s` (s,
    /// finite and `> 0`; error field `t_s`). Non-finite initial conditions
    /// are [`ManifoldError::NonFiniteInput`]; a `t_s` so small or large that
    /// a coefficient overflows is an `InvalidParam` on `t_s`.
    pub fn new(e0: &Vec6, de0: &Vec6, dde0: &Vec6, t_s: f64) -> Result<Self, ManifoldError> {
        crate::error::check_positive("t_s", t_s)?;
        check_finite(&E0_NAMES, e0)?;
        check_finite(&DE0_NAMES, de0)?;
        check_finite(&DDE0_NAMES, dde0)?;

        let mut q = [[0.0; 6]; 6];
        let mut dq = [[0.0; 6]; 5];
        let mut ddq = [[0.0; 6]; 4];
        let ts2 = t_s * t_s;
        for i in 0..6 {
            // In tau = t/t_s: zeta = A + B tau + C tau² + (-10A -6B -3C) tau³
            //   + (15A + 8B + 3C) tau⁴ + (-6A - 3B - C) tau⁵,
            // A = e0, B = de0 t_s, C = dde0 t_s²/2 (paper (18)).
            let (a, b, c) = (e0[i], de0[i] * t_s, 0.5 * dde0[i] * ts2);
            let k = [
                a,
                b,
                c,
                -(10.0 * a + 6.0 * b + 3.0 * c),
                15.0 * a + 8.0 * b + 3.0 * c,
                -(6.0 * a + 3.0 * b + c),
            ];
            for (n, kn) in k.iter().enumerate() {
                q[n][i] = *kn;
            }
            for n in 0..5 {
                dq[n][i] = (n + 1) as f64 * k[n + 1] / t_s;
            }
            for n in 0..4 {
                ddq[n][i] = ((n + 2) * (n + 1)) as f64 * k[n + 2] / ts2;
            }
            // Exact initial values, not rounded through t_s.
            dq[0][i] = de0[i];
            ddq[0][i] = dde0[i];
        }
        let finite = |m: &[Vec6]| m.iter().flatten().all(|x| x.is_finite());
        if !(finite(&q) && finite(&dq) && finite(&ddq)) {
            return Err(ManifoldError::InvalidParam {
                field: "t_s",
                value: t_s,
                reason: "the quintic's coefficients overflow for this t_s and initial error",
            });
        }
        Ok(Self {
            t_s,
            inv_t_s: 1.0 / t_s,
            q,
            dq,
            ddq,
        })
    }

    /// The specified convergence time `t_s`, s.
    #[inline]
    pub fn t_s(&self) -> f64 {
        self.t_s
    }
}

impl<T: Real> QuinticZeta<T> {
    /// Lane `i` is `zeta(i)`, for `i < T::LANES`; `None` unless every lane
    /// has the same `t_s`.
    pub fn from_lanes(zeta: impl Fn(usize) -> QuinticZeta) -> Option<Self> {
        let lanes: Vec<QuinticZeta> = (0..T::LANES).map(zeta).collect();
        let t_s = lanes[0].t_s;
        if lanes.iter().any(|z| z.t_s.to_bits() != t_s.to_bits()) {
            return None;
        }
        let gather = |f: &dyn Fn(&QuinticZeta, usize, usize) -> f64, n: usize, i: usize| {
            T::from_fn(|l| f(&lanes[l], n, i))
        };
        Some(QuinticZeta {
            t_s,
            inv_t_s: lanes[0].inv_t_s,
            q: std::array::from_fn(|n| std::array::from_fn(|i| gather(&|z, n, i| z.q[n][i], n, i))),
            dq: std::array::from_fn(|n| {
                std::array::from_fn(|i| gather(&|z, n, i| z.dq[n][i], n, i))
            }),
            ddq: std::array::from_fn(|n| {
                std::array::from_fn(|i| gather(&|z, n, i| z.ddq[n][i], n, i))
            }),
        })
    }

    /// `zeta`, `zeta_dot`, `zeta_ddot` at time `t` (s since the start of the
    /// run); exactly zero for `t > t_s`.
    #[inline]
    pub fn eval(&self, t: f64) -> ZetaSample<T> {
        if t > self.t_s {
            return ZetaSample::zero();
        }
        let tau = t * self.inv_t_s;
        let (q, dq, ddq) = (&self.q, &self.dq, &self.ddq);
        ZetaSample {
            zeta: std::array::from_fn(|i| {
                ((((q[5][i] * tau + q[4][i]) * tau + q[3][i]) * tau + q[2][i]) * tau + q[1][i])
                    * tau
                    + q[0][i]
            }),
            zeta_dot: std::array::from_fn(|i| {
                (((dq[4][i] * tau + dq[3][i]) * tau + dq[2][i]) * tau + dq[1][i]) * tau + dq[0][i]
            }),
            zeta_ddot: std::array::from_fn(|i| {
                ((ddq[3][i] * tau + ddq[2][i]) * tau + ddq[1][i]) * tau + ddq[0][i]
            }),
        }
    }
}
