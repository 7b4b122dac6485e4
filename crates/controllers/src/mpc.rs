//! Linear time-varying model predictive control: the constrained baseline,
//! and the one law here that respects the actuators' limits by
//! construction.
//!
//! Every `step_s` the law plans `N = horizon` wrenches (or thrusts) ahead
//! and applies the first, held until the next plan (the standard
//! receding-horizon scheme; Rawlings, Mayne & Diehl, *Model Predictive
//! Control: Theory, Computation, and Design*, 2nd ed., 2017, ch. 1-2):
//!
//! ```text
//! min  sum_{k=1..N} dx_k^T Q_k dx_k + sum_{k=0..N-1} (T w_k - tau_r,k)^T R (T w_k - tau_r,k)
//! s.t. dx_{k+1} = A_k dx_k + B_k (T w_k - tau_r,k) + c_k,   dx_0 = x - x_r(t)
//!      lo <= w_k <= hi
//! ```
//!
//! - `x = (eta, V)`, `dx = x - x_r`; the reference state `x_r` and wrench
//!   `tau_r` follow the desired trajectory on the **nominal** model
//!   (`V_r = J^-1 eta_d_dot`, `tau_r = M V_r_dot + C V_r + D V_r + g`).
//!   The law sees one [`RefSample`] per call, as every law, so the
//!   reference over the horizon is its second-order expansion
//!   `eta_d + eta_d_dot s + eta_d_ddot s²/2`: exact for the ramps and
//!   circles of the shipped scenarios' horizons to `O(s³)`.
//! - `A_k`, `B_k`: the nominal model linearised at `(xb_k, taub_k)`
//!   (central differences in the state; `B = [0; M^-1]` exactly),
//!   discretised at second order, `A = I + h A_c + h² A_c²/2`,
//!   `B = (h I + h² A_c/2) B_c`; `c_k` makes the step exact at the
//!   linearisation point: `c_k = F(xb_k, taub_k) - x_r,k+1 - A_k (xb_k - x_r,k)
//!   - B_k (taub_k - tau_r,k)`, with `F` the nonlinear model's RK4 over `h`.
//! - The linearisation points ([`Linearise`]): by default the nominal
//!   model's rollout from the state under the last plan shifted by one
//!   step (`Prediction`); or the reference itself, `xb = x_r`,
//!   `taub = tau_r` (`Reference`). The second is what "linearised along
//!   the reference" says, and it is wrong where the airship is far from
//!   its reference in speed: `scenarios/realistic.ron` starts 13 m/s
//!   faster than its reference, where the Munk moment `(m_v - m_u) u v`
//!   is 236 N·m and its linearisation at the reference a seventh of it;
//!   the plan spins the hull a full turn before it recovers
//!   (`tests/mpc`'s flights and `docs/realistic.md` measure both).
//! - `Q_k = diag(q_eta, q_velocity)`, `Q_N = terminal Q`, `R = diag(r_wrench)`.
//! - The inputs `w` are the actuators' own channels, `tau = T w`
//!   ([`InputLimits`]): the six axes of a wrench box (`T = I`) with their
//!   ranges, or a thruster layout's thrusts through its wrench map. An
//!   ideal actuator leaves `w` unbounded, and the law is then the
//!   finite-horizon LQR of the same problem (`tests/mpc` checks that
//!   against a Riccati recursion). Lags and slew limits are not modelled.
//!
//! The problem is condensed (the states eliminated, `O(N²)` work by a
//! backward recursion per input block) to a dense box QP in `m N`
//! variables, solved by projected Newton ([`crate::box_qp`]) from the
//! previous plan shifted by one step. Every iterate is inside the box, so
//! the law never commands outside its limits, even when a solve stops at
//! its iteration limit; a solve on non-finite data gives a non-finite
//! wrench, and the run ends there as diverged, with its time.
//!
//! It is a sampled law: the runner calls it once per control period, and
//! it re-plans when `step_s` has passed since its last plan (so a 20 Hz MPC
//! flies inside a 100 Hz loop). Unlike the other laws it allocates its
//! QP's scratch on each plan.

use airship_model::{Airship, F64x, Kinematics, Real, State, Vec6};
use serde::{Deserialize, Serialize};

use crate::box_qp::{QpReport, solve_box_qp};
use crate::{ControlError, ControlOutput, Controller, GROUP_LANES, RefSample, tracking_error};

/// The most channels a plan can hold per step (as many as a thruster
/// layout may have).
pub const MAX_INPUTS: usize = 16;

/// The most decision variables of one plan (`horizon` times the channels):
/// the dense QP's `H` is their square.
pub const MAX_DECISIONS: usize = 480;

/// What the MPC plans and within which ranges: `tau = T w` with
/// `lo <= w <= hi`, per channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputLimits {
    len: usize,
    /// `T[axis][channel]`.
    map: [[f64; MAX_INPUTS]; 6],
    lo: [f64; MAX_INPUTS],
    hi: [f64; MAX_INPUTS],
}

impl InputLimits {
    /// The body wrench itself, unbounded (an ideal actuator).
    pub fn unlimited() -> Self {
        Self::identity([f64::NEG_INFINITY; 6], [f64::INFINITY; 6])
    }

    fn identity(lo: Vec6, hi: Vec6) -> Self {
        let mut map = [[0.0; MAX_INPUTS]; 6];
        for a in 0..6 {
            map[a][a] = 1.0;
        }
        let mut l = [0.0; MAX_INPUTS];
        let mut h = [0.0; MAX_INPUTS];
        l[..6].copy_from_slice(&lo);
        h[..6].copy_from_slice(&hi);
        InputLimits {
            len: 6,
            map,
            lo: l,
            hi: h,
        }
    }

    /// `n` channels with wrench map `map` (`map[axis][channel]`, N or N·m
    /// per unit) and ranges `lo[j] <= w_j <= hi[j]` (infinite for none).
    pub fn channels(
        map: &[[f64; MAX_INPUTS]; 6],
        lo: &[f64],
        hi: &[f64],
    ) -> Result<Self, ControlError> {
        let n = lo.len();
        let bad = |field, value, reason| ControlError::InvalidParam {
            controller: "Mpc",
            field,
            value,
            reason,
        };
        if n == 0 || n > MAX_INPUTS || hi.len() != n {
            return Err(bad(
                "limits",
                n as f64,
                "needs 1 to 16 channels, each with a range",
            ));
        }
        for j in 0..n {
            if lo[j].is_nan() || hi[j].is_nan() || lo[j] > hi[j] || lo[j] == f64::INFINITY {
                return Err(bad("limits", lo[j], "each range needs lo <= hi, not NaN"));
            }
            for a in 0..6 {
                if !map[a][j].is_finite() {
                    return Err(bad("limits", map[a][j], "the wrench map must be finite"));
                }
            }
        }
        let mut l = [0.0; MAX_INPUTS];
        let mut h = [0.0; MAX_INPUTS];
        l[..n].copy_from_slice(lo);
        h[..n].copy_from_slice(hi);
        let mut m = [[0.0; MAX_INPUTS]; 6];
        for a in 0..6 {
            m[a][..n].copy_from_slice(&map[a][..n]);
        }
        Ok(InputLimits {
            len: n,
            map: m,
            lo: l,
            hi: h,
        })
    }

    /// The number of channels.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none (never).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Channel `j`'s range.
    pub fn range(&self, j: usize) -> (f64, f64) {
        (self.lo[j], self.hi[j])
    }

    /// The body wrench `T w` of channel values `w`.
    pub fn wrench(&self, w: &[f64]) -> Vec6 {
        let mut tau = [0.0; 6];
        for a in 0..6 {
            for j in 0..self.len {
                tau[a] += self.map[a][j] * w[j];
            }
        }
        tau
    }
}

/// Scenario-file form:
/// `Mpc(horizon: 20, step_s: 0.05, q_eta: (...), q_velocity: (...), r_wrench: (...), terminal: 10.0)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpcParams {
    /// Steps planned ahead, `N >= 1`; `N` times the channels at most
    /// [`MAX_DECISIONS`].
    pub horizon: usize,
    /// The plan's step and the law's rate, s (`> 0`): it re-plans every
    /// `step_s`. Normally the hold's period or a multiple of it.
    pub step_s: f64,
    /// Weight on the error of `eta` per axis, 1/m² or 1/rad² (`>= 0`).
    pub q_eta: Vec6,
    /// Weight on the error of the body velocity `V`, per axis (`>= 0`).
    pub q_velocity: Vec6,
    /// Weight on the wrench's departure from the reference's, 1/N² or
    /// 1/(N·m)² per axis (`> 0`).
    pub r_wrench: Vec6,
    /// The last step's state weight, in multiples of `Q` (`>= 0`).
    #[serde(default = "default_terminal")]
    pub terminal: f64,
    /// Where the model is linearised (default `Prediction`).
    #[serde(default)]
    pub linearise: Linearise,
}

/// Where the MPC linearises the nominal model for a plan.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Linearise {
    /// Along the model's own rollout from the state under the last plan,
    /// shifted by a step (the real-time iteration of Diehl, Bock &
    /// Schlöder, SIAM J. Control Optim. 43(5), 2005, one Gauss-Newton step
    /// per plan): right where the airship is, even far from the reference.
    #[default]
    Prediction,
    /// Along the reference: one set of matrices whatever the state. Wrong
    /// by the terms quadratic in the error, which on an airship 13 m/s
    /// faster than its reference are most of the Munk moment.
    Reference,
}

fn default_terminal() -> f64 {
    10.0
}

impl MpcParams {
    /// Weights for the 7 kg Cloudship-class airship of
    /// `scenarios/actuated.ron` at 20 Hz with a 1 s horizon: about 1 N of
    /// surge per 10 cm of error, stiff on the attitude.
    pub fn example() -> Self {
        MpcParams {
            horizon: 20,
            step_s: 0.05,
            q_eta: [100.0, 100.0, 100.0, 1000.0, 1000.0, 1000.0],
            q_velocity: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0],
            r_wrench: [0.1, 0.1, 0.1, 1.0, 1.0, 1.0],
            terminal: 10.0,
            linearise: Linearise::Prediction,
        }
    }

    /// Validates the parameters and builds the law on `nominal` with the
    /// channels `limits`.
    pub fn build_on(&self, nominal: Airship, limits: InputLimits) -> Result<Mpc, ControlError> {
        let bad = |field, value: f64, reason| {
            Err(ControlError::InvalidParam {
                controller: "Mpc",
                field,
                value,
                reason,
            })
        };
        if self.horizon == 0 {
            return bad("horizon", 0.0, "must be at least 1 step");
        }
        if self.horizon * limits.len() > MAX_DECISIONS {
            return bad(
                "horizon",
                self.horizon as f64,
                "times the channels must be at most 480 (the dense QP grows as its square)",
            );
        }
        crate::error::positive("Mpc", "step_s", self.step_s)?;
        const Q_ETA: [&str; 6] = [
            "q_eta[0]", "q_eta[1]", "q_eta[2]", "q_eta[3]", "q_eta[4]", "q_eta[5]",
        ];
        const Q_V: [&str; 6] = [
            "q_velocity[0]",
            "q_velocity[1]",
            "q_velocity[2]",
            "q_velocity[3]",
            "q_velocity[4]",
            "q_velocity[5]",
        ];
        const R: [&str; 6] = [
            "r_wrench[0]",
            "r_wrench[1]",
            "r_wrench[2]",
            "r_wrench[3]",
            "r_wrench[4]",
            "r_wrench[5]",
        ];
        for i in 0..6 {
            for (name, v) in [(Q_ETA[i], self.q_eta[i]), (Q_V[i], self.q_velocity[i])] {
                if !(v.is_finite() && v >= 0.0) {
                    return bad(name, v, "must be finite and >= 0");
                }
            }
            crate::error::positive("Mpc", R[i], self.r_wrench[i])?;
        }
        if !(self.terminal.is_finite() && self.terminal >= 0.0) {
            return bad("terminal", self.terminal, "must be finite and >= 0");
        }
        Ok(Mpc {
            p: *self,
            nominal,
            limits,
            plan: [0.0; MAX_DECISIONS],
            planned: false,
            held: None,
            last: QpReport {
                iterations: 0,
                converged: true,
            },
            plans: 0,
            unconverged: 0,
        })
    }
}

/// The linear MPC ([module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mpc {
    p: MpcParams,
    nominal: Airship,
    limits: InputLimits,
    /// The last plan, `w` per step (`horizon x len`): the next one's start.
    plan: [f64; MAX_DECISIONS],
    planned: bool,
    /// The time of the last plan and the body wrench it applies.
    held: Option<(f64, Vec6)>,
    last: QpReport,
    plans: u64,
    unconverged: u64,
}

/// One plan's linear time-varying problem, before condensing: what
/// `tests/mpc` checks the QP against (a Riccati recursion on the same
/// matrices must give the same first input when nothing binds).
#[derive(Clone, Debug, PartialEq)]
pub struct LtvProblem {
    /// `A_k`, `k = 0..N`, 12 x 12 row-major.
    pub a: Vec<[f64; 144]>,
    /// `B_k T`, 12 x m row-major.
    pub b: Vec<Vec<f64>>,
    /// `d_k = c_k - B_k tau_r,k`: the affine term in `w`.
    pub d: Vec<[f64; 12]>,
    /// `T^T R tau_r,k` (m), so that the input cost is `w^T (T^T R T) w - 2 (T^T R tau_r)^T w`.
    pub rt: Vec<Vec<f64>>,
    /// `T^T R T + mu I` (m x m, row-major), the same every step.
    pub r: Vec<f64>,
    /// `diag(Q_k)`, `k = 1..=N` (index 0 unused).
    pub q: Vec<[f64; 12]>,
    /// `dx_0`.
    pub dx0: [f64; 12],
    /// Channels per step.
    pub m: usize,
}

type X = [f64; 12];

impl Mpc {
    /// The parameters.
    pub fn params(&self) -> &MpcParams {
        &self.p
    }

    /// The channels and their ranges.
    pub fn limits(&self) -> &InputLimits {
        &self.limits
    }

    /// The last plan (`horizon x len` channel values).
    pub fn plan(&self) -> &[f64] {
        &self.plan[..self.p.horizon * self.limits.len]
    }

    /// How the last solve ended.
    pub fn last_report(&self) -> QpReport {
        self.last
    }

    /// Plans made, and how many of them stopped before optimality.
    pub fn plan_counts(&self) -> (u64, u64) {
        (self.plans, self.unconverged)
    }

    /// `x_dot = (J V, V_dot)` of the nominal model.
    fn f(&self, x: &X, tau: &Vec6) -> X {
        let state = split_state(x);
        let kin = Kinematics::evaluate(&state.eta);
        let eta_dot = kin.eta_dot(&state.nu);
        let nu_dot = self.nominal.body_acceleration(&state, &kin, tau);
        join_state(&eta_dot, &nu_dot)
    }

    fn rk4(&self, x: &X, tau: &Vec6, h: f64) -> X {
        let k1 = self.f(x, tau);
        let k2 = self.f(&axpy(x, 0.5 * h, &k1), tau);
        let k3 = self.f(&axpy(x, 0.5 * h, &k2), tau);
        let k4 = self.f(&axpy(x, h, &k3), tau);
        std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }

    /// The reference state and wrench `s` seconds after the sample `r`.
    fn reference_at(&self, r: &RefSample, s: f64) -> (X, Vec6) {
        let eta: Vec6 = std::array::from_fn(|i| {
            r.eta_d[i] + r.eta_d_dot[i] * s + 0.5 * r.eta_d_ddot[i] * s * s
        });
        let eta_dot: Vec6 = std::array::from_fn(|i| r.eta_d_dot[i] + r.eta_d_ddot[i] * s);
        let kin = Kinematics::evaluate(&eta);
        let nu = kin.body_velocity(&eta_dot);
        let jdot = kin.jdot_nu(&nu);
        let nu_dot = kin.body_velocity(&std::array::from_fn(|i| r.eta_d_ddot[i] - jdot[i]));
        let a0 = self
            .nominal
            .body_acceleration(&State { eta, nu }, &kin, &[0.0; 6]);
        let tau = self
            .nominal
            .dynamics()
            .mul_mass(&std::array::from_fn(|i| nu_dot[i] - a0[i]));
        (join_state(&eta, &nu), tau)
    }

    /// The linear time-varying problem of a plan from `state` at the
    /// reference sample `r`.
    pub fn problem(&self, state: &State, r: &RefSample) -> LtvProblem {
        let n = self.p.horizon;
        let m = self.limits.len;
        let h = self.p.step_s;
        let refs: Vec<(X, Vec6)> = (0..=n)
            .map(|k| self.reference_at(r, k as f64 * h))
            .collect();
        let x = join_state(&state.eta, &state.nu);
        // Where to linearise: the reference, or the nominal model's rollout
        // from the state under the last plan shifted by a step (the
        // reference's wrench before the first plan).
        let bar_tau: Vec<Vec6> = (0..n)
            .map(|k| match (self.p.linearise, self.planned) {
                (Linearise::Prediction, true) => {
                    let from = (k + 1).min(n - 1);
                    self.limits.wrench(&self.plan[from * m..(from + 1) * m])
                }
                _ => refs[k].1,
            })
            .collect();
        let mut bar_x: Vec<X> = Vec::with_capacity(n);
        match self.p.linearise {
            Linearise::Reference => bar_x.extend(refs[..n].iter().map(|r| r.0)),
            Linearise::Prediction => {
                let mut xk = x;
                for k in 0..n {
                    bar_x.push(xk);
                    xk = self.rk4(&xk, &bar_tau[k], h);
                }
            }
        }
        let minv = self.nominal.dynamics().m_inv_dense();
        let mut a = Vec::with_capacity(n);
        let mut b = Vec::with_capacity(n);
        let mut d = Vec::with_capacity(n);
        let mut rt = Vec::with_capacity(n);
        for k in 0..n {
            let (xr, taur) = refs[k];
            let (xb, taub) = (bar_x[k], bar_tau[k]);
            // A_c by central differences, column by column.
            let mut ac = [0.0; 144];
            for j in 0..12 {
                let dj = 1e-6 * (1.0 + xb[j].abs());
                let mut xp = xb;
                let mut xm = xb;
                xp[j] += dj;
                xm[j] -= dj;
                let fp = self.f(&xp, &taub);
                let fm = self.f(&xm, &taub);
                for i in 0..12 {
                    ac[i * 12 + j] = (fp[i] - fm[i]) / (2.0 * dj);
                }
            }
            let ac2 = matmul12(&ac, &ac);
            let mut ak = [0.0; 144];
            for i in 0..144 {
                ak[i] = h * ac[i] + 0.5 * h * h * ac2[i];
            }
            for i in 0..12 {
                ak[i * 12 + i] += 1.0;
            }
            // B_c = [0; M^-1]; B_k = (h I + h² A_c / 2) B_c, 12 x 6.
            let mut bk = [[0.0; 6]; 12];
            for i in 0..12 {
                for c in 0..6 {
                    let mut s = if i >= 6 { h * minv[i - 6][c] } else { 0.0 };
                    for l in 6..12 {
                        s += 0.5 * h * h * ac[i * 12 + l] * minv[l - 6][c];
                    }
                    bk[i][c] = s;
                }
            }
            let mut bt = vec![0.0; 12 * m];
            for i in 0..12 {
                for j in 0..m {
                    let mut s = 0.0;
                    for c in 0..6 {
                        s += bk[i][c] * self.limits.map[c][j];
                    }
                    bt[i * m + j] = s;
                }
            }
            // e_{k+1} = A e_k + B (tau - tau_r) + c_k on e = x - x_r, with
            // c_k = F(xb, taub) - x_r,k+1 - A (xb - x_r,k) - B (taub - tau_r);
            // d_k = c_k - B tau_r.
            let next = self.rk4(&xb, &taub, h);
            let xr1 = refs[k + 1].0;
            let mut dk = [0.0; 12];
            for i in 0..12 {
                let mut s = next[i] - xr1[i];
                for l in 0..12 {
                    s -= ak[i * 12 + l] * (xb[l] - xr[l]);
                }
                for c in 0..6 {
                    s -= bk[i][c] * taub[c];
                }
                dk[i] = s;
            }
            let mut rtk = vec![0.0; m];
            for j in 0..m {
                for c in 0..6 {
                    rtk[j] += self.limits.map[c][j] * self.p.r_wrench[c] * taur[c];
                }
            }
            a.push(ak);
            b.push(bt);
            d.push(dk);
            rt.push(rtk);
        }
        // T^T R T, and a small ridge so that a layout with fewer thrusters
        // than axes still has a strictly convex QP.
        let mut rr = vec![0.0; m * m];
        let mut top = 0.0f64;
        for i in 0..m {
            for j in 0..m {
                let mut s = 0.0;
                for c in 0..6 {
                    s += self.limits.map[c][i] * self.p.r_wrench[c] * self.limits.map[c][j];
                }
                rr[i * m + j] = s;
            }
            top = top.max(rr[i * m + i]);
        }
        for i in 0..m {
            rr[i * m + i] += 1e-9 * top + f64::MIN_POSITIVE;
        }
        let qd: X = std::array::from_fn(|i| {
            if i < 6 {
                self.p.q_eta[i]
            } else {
                self.p.q_velocity[i - 6]
            }
        });
        let mut q = vec![qd; n + 1];
        q[n] = qd.map(|v| v * self.p.terminal);
        let dx0 = std::array::from_fn(|i| x[i] - refs[0].0[i]);
        LtvProblem {
            a,
            b,
            d,
            rt,
            r: rr,
            q,
            dx0,
            m,
        }
    }

    /// Plans from `state` at the reference sample `r`: the body wrench to
    /// apply now.
    fn replan(&mut self, state: &State, r: &RefSample) -> Vec6 {
        let pb = self.problem(state, r);
        let n = self.p.horizon;
        let m = pb.m;
        let nv = n * m;
        let (hm, c) = condense(&pb);
        let mut lo = vec![0.0; nv];
        let mut hi = vec![0.0; nv];
        for k in 0..n {
            for j in 0..m {
                lo[k * m + j] = self.limits.lo[j];
                hi[k * m + j] = self.limits.hi[j];
            }
        }
        // The previous plan, one step on (its last step repeated).
        let mut x = vec![0.0; nv];
        if self.planned {
            for k in 0..n {
                let from = (k + 1).min(n - 1);
                x[k * m..(k + 1) * m].copy_from_slice(&self.plan[from * m..(from + 1) * m]);
            }
        }
        let mut work = Vec::new();
        let report = solve_box_qp(&hm, &c, &lo, &hi, &mut x, &mut work);
        self.plan[..nv].copy_from_slice(&x);
        self.planned = x.iter().all(|v| v.is_finite());
        self.last = report;
        self.plans += 1;
        self.unconverged += u64::from(!report.converged);
        self.limits.wrench(&x[..m])
    }
}

/// The condensed QP of `pb`: `H` (row-major, `mN x mN`) and `c` with the
/// plan's cost `1/2 W^T H W + c^T W` up to a constant (halved).
///
/// `dx_k = z_k + sum_{j<k} G_{k,j} w_j` with the free response `z`
/// (`z_{k+1} = A_k z_k + d_k`) and `G_{k,j} = A_{k-1}..A_{j+1} B_j`; then
/// `H_ij = B_i^T L_{i+1}^(j)` for `i >= j`, where
/// `L_l^(j) = Q_l G_{l,j} + A_l^T L_{l+1}^(j)`, and
/// `c_i = B_i^T mu_{i+1} - T^T R tau_r,i` with `mu_l = Q_l z_l + A_l^T mu_{l+1}`.
pub fn condense(pb: &LtvProblem) -> (Vec<f64>, Vec<f64>) {
    let n = pb.a.len();
    let m = pb.m;
    let nv = n * m;
    let mut hm = vec![0.0; nv * nv];
    let mut g = vec![0.0; (n + 1) * 12 * m];
    let mut lam = vec![0.0; 12 * m];
    let mut tmp = vec![0.0; 12 * m];
    for j in 0..n {
        // G_{j+1,j} = B_j; G_{l+1,j} = A_l G_{l,j}.
        g[(j + 1) * 12 * m..(j + 2) * 12 * m].copy_from_slice(&pb.b[j]);
        for l in j + 1..n {
            let (head, tail) = g.split_at_mut((l + 1) * 12 * m);
            let gl = &head[l * 12 * m..];
            let out = &mut tail[..12 * m];
            mat_mul(&pb.a[l], gl, out, m);
        }
        // L_N = Q_N G_N, then down to L_{j+1}.
        for l in (j + 1..=n).rev() {
            let gl = &g[l * 12 * m..(l + 1) * 12 * m];
            if l == n {
                for i in 0..12 {
                    for c in 0..m {
                        lam[i * m + c] = pb.q[l][i] * gl[i * m + c];
                    }
                }
            } else {
                mat_tr_mul(&pb.a[l], &lam, &mut tmp, m);
                for i in 0..12 {
                    for c in 0..m {
                        lam[i * m + c] = pb.q[l][i] * gl[i * m + c] + tmp[i * m + c];
                    }
                }
            }
            // H_{l-1, j} = B_{l-1}^T L_l, and its mirror.
            let i0 = l - 1;
            let bi = &pb.b[i0];
            for r in 0..m {
                for c in 0..m {
                    let mut s = 0.0;
                    for k in 0..12 {
                        s += bi[k * m + r] * lam[k * m + c];
                    }
                    hm[(i0 * m + r) * nv + j * m + c] = s;
                    hm[(j * m + c) * nv + i0 * m + r] = s;
                }
            }
        }
    }
    for k in 0..n {
        for r in 0..m {
            for c in 0..m {
                hm[(k * m + r) * nv + k * m + c] += pb.r[r * m + c];
            }
        }
    }
    // The free response and its cost's gradient.
    let mut z = vec![[0.0; 12]; n + 1];
    z[0] = pb.dx0;
    for k in 0..n {
        for i in 0..12 {
            let mut s = pb.d[k][i];
            for l in 0..12 {
                s += pb.a[k][i * 12 + l] * z[k][l];
            }
            z[k + 1][i] = s;
        }
    }
    let mut c = vec![0.0; nv];
    let mut mu = [0.0; 12];
    for l in (1..=n).rev() {
        let mut next = [0.0; 12];
        for i in 0..12 {
            let mut s = pb.q[l][i] * z[l][i];
            if l < n {
                for k in 0..12 {
                    s += pb.a[l][k * 12 + i] * mu[k];
                }
            }
            next[i] = s;
        }
        mu = next;
        let i0 = l - 1;
        for r in 0..m {
            let mut s = -pb.rt[i0][r];
            for k in 0..12 {
                s += pb.b[i0][k * m + r] * mu[k];
            }
            c[i0 * m + r] = s;
        }
    }
    (hm, c)
}

/// `out = A G` (12 x 12 times 12 x m).
fn mat_mul(a: &[f64; 144], g: &[f64], out: &mut [f64], m: usize) {
    for i in 0..12 {
        for c in 0..m {
            let mut s = 0.0;
            for k in 0..12 {
                s += a[i * 12 + k] * g[k * m + c];
            }
            out[i * m + c] = s;
        }
    }
}

/// `out = A^T L` (12 x 12 transposed times 12 x m).
fn mat_tr_mul(a: &[f64; 144], l: &[f64], out: &mut [f64], m: usize) {
    for i in 0..12 {
        for c in 0..m {
            let mut s = 0.0;
            for k in 0..12 {
                s += a[k * 12 + i] * l[k * m + c];
            }
            out[i * m + c] = s;
        }
    }
}

fn matmul12(a: &[f64; 144], b: &[f64; 144]) -> [f64; 144] {
    let mut out = [0.0; 144];
    for i in 0..12 {
        for k in 0..12 {
            let aik = a[i * 12 + k];
            for j in 0..12 {
                out[i * 12 + j] += aik * b[k * 12 + j];
            }
        }
    }
    out
}

fn axpy(x: &X, h: f64, d: &X) -> X {
    std::array::from_fn(|i| x[i] + h * d[i])
}

fn split_state(x: &X) -> State {
    State {
        eta: std::array::from_fn(|i| x[i]),
        nu: std::array::from_fn(|i| x[i + 6]),
    }
}

fn join_state(eta: &Vec6, nu: &Vec6) -> X {
    std::array::from_fn(|i| if i < 6 { eta[i] } else { nu[i - 6] })
}

impl Controller for Mpc {
    fn control(
        &mut self,
        time_s: f64,
        state: &State,
        kin: &Kinematics,
        r: &RefSample,
    ) -> ControlOutput {
        let due = match self.held {
            Some((t0, _)) => time_s - t0 >= self.p.step_s * (1.0 - 1e-9),
            None => true,
        };
        let tau = if due {
            let tau = self.replan(state, r);
            self.held = Some((time_s, tau));
            tau
        } else {
            self.held.map_or([f64::NAN; 6], |(_, t)| t)
        };
        let (e, _) = tracking_error(state, kin, r);
        ControlOutput {
            u: kin.u_from_tau(&tau),
            s: e,
            guard_active: false,
            disturbance: [0.0; 6],
        }
    }

    fn reset(&mut self) {
        self.plan = [0.0; MAX_DECISIONS];
        self.planned = false;
        self.held = None;
        self.plans = 0;
        self.unconverged = 0;
    }

    /// One call is one control period: it re-plans when `step_s` has
    /// passed, and holds its wrench between plans.
    fn is_sampled(&self) -> bool {
        true
    }
}

/// [`GROUP_LANES`] MPCs, one per lane: a plan is a QP per airship, so the
/// lanes are planned one by one (each with the bits it has alone).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MpcLanes {
    lanes: [Mpc; GROUP_LANES],
}

impl Controller<F64x<GROUP_LANES>> for MpcLanes {
    fn control(
        &mut self,
        time_s: f64,
        state: &State<F64x<GROUP_LANES>>,
        kin: &Kinematics<F64x<GROUP_LANES>>,
        r: &RefSample,
    ) -> ControlOutput<F64x<GROUP_LANES>> {
        let outs: [ControlOutput; GROUP_LANES] =
            std::array::from_fn(|l| self.lanes[l].control(time_s, &state.lane(l), &kin.lane(l), r));
        let pack = |f: &dyn Fn(&ControlOutput) -> Vec6| -> Vec6<F64x<GROUP_LANES>> {
            std::array::from_fn(|i| F64x(std::array::from_fn(|l| f(&outs[l])[i])))
        };
        ControlOutput {
            u: pack(&|o| o.u),
            s: pack(&|o| o.s),
            guard_active: <F64x<GROUP_LANES> as Real>::Mask::default(),
            disturbance: [F64x([0.0; GROUP_LANES]); 6],
        }
    }

    fn reset(&mut self) {
        self.lanes.iter_mut().for_each(Controller::reset);
    }

    fn is_sampled(&self) -> bool {
        true
    }
}

impl crate::Lanes for Mpc {
    type Group = MpcLanes;

    fn group(&self) -> MpcLanes {
        let mut fresh = *self;
        fresh.reset();
        MpcLanes {
            lanes: [fresh; GROUP_LANES],
        }
    }
}

impl crate::LawParams for MpcParams {
    type Law = Mpc;
    const GAINS: &'static [crate::Gain<Self>] = &[
        crate::Gain::position("q_eta_pos", |p| &mut p.q_eta),
        crate::Gain::attitude("q_eta_att", |p| &mut p.q_eta),
        crate::Gain::position("q_velocity_pos", |p| &mut p.q_velocity),
        crate::Gain::attitude("q_velocity_att", |p| &mut p.q_velocity),
        crate::Gain::position("r_wrench_pos", |p| &mut p.r_wrench),
        crate::Gain::attitude("r_wrench_att", |p| &mut p.r_wrench),
        crate::Gain::scalar("terminal", |p| &mut p.terminal),
    ];

    /// On an ideal actuator: the wrench unbounded.
    fn build(&self, nominal: Airship) -> Result<Mpc, ControlError> {
        self.build_on(nominal, InputLimits::unlimited())
    }

    fn build_limited(&self, nominal: Airship, limits: &InputLimits) -> Result<Mpc, ControlError> {
        self.build_on(nominal, *limits)
    }

    fn horizon_s(&self) -> Option<f64> {
        Some(self.horizon as f64 * self.step_s)
    }
}
