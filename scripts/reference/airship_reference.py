#!/usr/bin/env python3
"""Independent reference implementation of the airship model and the two
control laws (NTSMC, TS-NTSMC) of SPEC.md, sections 1-6.

Written from /work/shared/SPEC.md (and the paper it cites) ALONE, without
reading the Rust crates, so that its output can serve as an external
validation reference for the Rust implementation (the `val_*` tests).

Deliberate choices to keep the computation path different from a
block-structured implementation:
  * J^-1 and M_eta^-1 are obtained by a dense 6x6 Gauss-Jordan elimination with
    partial pivoting (never R^T or an analytic T^-1);
  * M_eta, N_eta*eta_dot and G_eta are formed with explicit dense 6x6
    products, exactly as SPEC 2 writes them;
  * R is formed as the explicit product Rz*Ry*Rx.

Standard library only (math, json, argparse, sys, time, random).

Usage:
  python3 airship_reference.py --controller ts --t-s 20 --t-end 20 \
      --times 5,10,15,20 --out reference_ts20.json
  python3 airship_reference.py --controller ntsmc --kappa 2.79 --t-end 20 \
      --times 5,10,15,20 --out reference_ntsmc.json
  python3 airship_reference.py --self-test
"""

import argparse
import json
import math
import random
import sys
import time


class SimulationError(Exception):
    """A run ended as an outcome (SPEC 1 singularity, SPEC 6 non-finite)."""


# =============================================================================
# Small dense linear algebra (lists of lists, row-major)
# =============================================================================

def zeros(n, m):
    return [[0.0] * m for _ in range(n)]


def identity(n):
    a = zeros(n, n)
    for i in range(n):
        a[i][i] = 1.0
    return a


def transpose(a):
    return [list(col) for col in zip(*a)]


def mat_mul(a, b):
    bt = transpose(b)
    return [[sum(x * y for x, y in zip(row, col)) for col in bt] for row in a]


def mat_vec(a, x):
    return [sum(aij * xj for aij, xj in zip(row, x)) for row in a]


def vec_add(a, b):
    return [x + y for x, y in zip(a, b)]


def vec_sub(a, b):
    return [x - y for x, y in zip(a, b)]


def vec_scale(k, a):
    return [k * x for x in a]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def norm(a):
    return math.sqrt(dot(a, a))


def diag_mat(d):
    n = len(d)
    a = zeros(n, n)
    for i in range(n):
        a[i][i] = d[i]
    return a


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0]]


def inverse(a):
    """Dense inverse by Gauss-Jordan elimination with partial pivoting.

    Solves A X = I column-block at once; no structure of A is exploited."""
    n = len(a)
    # augmented [A | I]
    aug = [list(a[i]) + [1.0 if j == i else 0.0 for j in range(n)]
           for i in range(n)]
    for col in range(n):
        # partial pivoting: largest |entry| in this column at or below `col`
        piv = max(range(col, n), key=lambda r: abs(aug[r][col]))
        if aug[piv][col] == 0.0:
            raise SimulationError("singular matrix in inverse()")
        if piv != col:
            aug[col], aug[piv] = aug[piv], aug[col]
        prow = aug[col]
        inv_p = 1.0 / prow[col]
        prow = [x * inv_p for x in prow]
        aug[col] = prow
        for r in range(n):
            if r != col:
                f = aug[r][col]
                if f != 0.0:
                    row = aug[r]
                    aug[r] = [x - f * y for x, y in zip(row, prow)]
    return [row[n:] for row in aug]


# =============================================================================
# SPEC 2, Table 1: nominal parameters
# =============================================================================

G0 = 9.81  # m/s^2

NOMINAL = {
    "m": 9.5,
    "m_u": 1.2, "m_v": 7.5, "m_w": 7.5,
    "Ix": 2.2, "Iy": 19.0, "Iz": 19.2,
    "Ip": 0.0, "Iq": 9.1, "Ir": 9.1,
    "x_c": 0.0, "y_c": 0.0, "z_c": -0.05,
    "beta": 1.0,  # buoyancy ratio B = beta W (SPEC 2 default)
}


def mass_diag(p):
    """SPEC 2: M = diag(m+m_u, m+m_v, m+m_w, Ix+Ip, Iy+Iq, Iz+Ir)."""
    return [p["m"] + p["m_u"], p["m"] + p["m_v"], p["m"] + p["m_w"],
            p["Ix"] + p["Ip"], p["Iy"] + p["Iq"], p["Iz"] + p["Ir"]]


# =============================================================================
# SPEC 1: kinematics
# =============================================================================

def check_pitch(pitch):
    """SPEC 1: within 1e-6 rad of pitch = +-90 deg is an error, never a NaN."""
    # distance of pitch from the nearest odd multiple of pi/2
    d = abs(math.remainder(pitch - math.pi / 2.0, math.pi))
    if d < 1e-6:
        raise SimulationError("Singular: pitch within 1e-6 rad of +-90 deg")


def rot_R(roll, pitch, yaw):
    """SPEC 1: R = Rz(yaw) Ry(pitch) Rx(roll), body -> earth (explicit product)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = [[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]]
    ry = [[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]]
    rz = [[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]]
    return mat_mul(rz, mat_mul(ry, rx))


def mat_T(roll, pitch):
    """SPEC 1: T = [[1, s_r t_p, c_r t_p], [0, c_r, -s_r], [0, s_r/c_p, c_r/c_p]]."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, tp = math.cos(pitch), math.tan(pitch)
    return [[1.0, sr * tp, cr * tp],
            [0.0, cr, -sr],
            [0.0, sr / cp, cr / cp]]


def mat_T_dot(roll, pitch, roll_dot, pitch_dot):
    """d/dt T(roll, pitch), differentiated entry by entry (analytic)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp, tp = math.cos(pitch), math.sin(pitch), math.tan(pitch)
    sec2 = 1.0 / (cp * cp)
    return [
        [0.0,
         cr * roll_dot * tp + sr * sec2 * pitch_dot,     # d(s_r t_p)
         -sr * roll_dot * tp + cr * sec2 * pitch_dot],   # d(c_r t_p)
        [0.0,
         -sr * roll_dot,                                 # d(c_r)
         -cr * roll_dot],                                # d(-s_r)
        [0.0,
         cr * roll_dot / cp + sr * sp * sec2 * pitch_dot,   # d(s_r/c_p)
         -sr * roll_dot / cp + cr * sp * sec2 * pitch_dot], # d(c_r/c_p)
    ]


def mat_J(eta):
    """SPEC 1: J(eta) = blockdiag(R, T) as a dense 6x6."""
    roll, pitch, yaw = eta[3], eta[4], eta[5]
    check_pitch(pitch)
    r = rot_R(roll, pitch, yaw)
    t = mat_T(roll, pitch)
    j = zeros(6, 6)
    for i in range(3):
        for k in range(3):
            j[i][k] = r[i][k]
            j[3 + i][3 + k] = t[i][k]
    return j


def jdot_times_V(eta, V):
    """SPEC 2: J_dot V = [R S(w) v ; T_dot w], with S(w) v = w x v and the
    Euler-angle rates [roll_dot, pitch_dot, yaw_dot] = T w (SPEC 1)."""
    roll, pitch, yaw = eta[3], eta[4], eta[5]
    v, w = V[0:3], V[3:6]
    r = rot_R(roll, pitch, yaw)
    top = mat_vec(r, cross(w, v))
    ang_dot = mat_vec(mat_T(roll, pitch), w)
    tdot = mat_T_dot(roll, pitch, ang_dot[0], ang_dot[1])
    bottom = mat_vec(tdot, w)
    return top + bottom


# =============================================================================
# SPEC 2: body-frame dynamics (no damping: D = 0 in the paper scenario)
# =============================================================================

def coriolis_times_V(mdiag, V):
    """SPEC 2: C(V) V = [ w x (M1 v) ; v x (M1 v) + w x (M2 w) ]."""
    v, w = V[0:3], V[3:6]
    m1v = [mdiag[0] * v[0], mdiag[1] * v[1], mdiag[2] * v[2]]
    m2w = [mdiag[3] * w[0], mdiag[4] * w[1], mdiag[5] * w[2]]
    return cross(w, m1v) + vec_add(cross(v, m1v), cross(w, m2w))


def restoring(eta, p):
    """SPEC 2: g(eta), W = m g0 at the CG, B = beta W at r_b = (x_c, y_c, z_c)."""
    roll, pitch = eta[3], eta[4]
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    W = p["m"] * G0
    B = p["beta"] * W
    xc, yc, zc = p["x_c"], p["y_c"], p["z_c"]
    return [(W - B) * sp,
            -(W - B) * cp * sr,
            -(W - B) * cp * cr,
            yc * B * cp * cr - zc * B * cp * sr,
            -zc * B * sp - xc * B * cp * cr,
            xc * B * cp * sr + yc * B * sp]


def body_accel(eta, V, tau, p):
    """SPEC 2: V_dot = M^-1 (tau - C(V)V - g(eta)) (tau includes tau_dist)."""
    mdiag = mass_diag(p)
    cv = coriolis_times_V(mdiag, V)
    g = restoring(eta, p)
    return [(tau[i] - cv[i] - g[i]) / mdiag[i] for i in range(6)]


# =============================================================================
# SPEC 2: earth-frame terms used by the controllers (dense 6x6)
# =============================================================================

def earth_terms(eta, V, p):
    """Return (J, M_eta, N_eta*eta_dot, G_eta, eta_dot) with
         M_eta         = J^-T M J^-1
         N_eta*eta_dot = J^-T ( C(V)V - M J^-1 J_dot V )     (D = 0)
         G_eta         = J^-T g(eta)
    J^-1 by dense Gauss-Jordan elimination."""
    j = mat_J(eta)
    jinv = inverse(j)
    jinv_t = transpose(jinv)
    m = diag_mat(mass_diag(p))
    m_eta = mat_mul(jinv_t, mat_mul(m, jinv))
    eta_dot = mat_vec(j, V)                      # SPEC 1 (1)
    jdv = jdot_times_V(eta, V)
    cv = coriolis_times_V(mass_diag(p), V)
    m_jinv_jdv = mat_vec(m, mat_vec(jinv, jdv))
    n_eta_dot = mat_vec(jinv_t, vec_sub(cv, m_jinv_jdv))
    g_eta = mat_vec(jinv_t, restoring(eta, p))
    return j, m_eta, n_eta_dot, g_eta, eta_dot


# =============================================================================
# SPEC 3: reference trajectory (analytic derivatives)
# =============================================================================

def reference(t):
    """x_d = 180 sin(0.01 t), y_d = 120 sin(0.02 t), z_d = 10,
    roll_d = 0, pitch_d = 0, yaw_d = 0.02.  Returns (eta_d, eta_d_dot, eta_d_ddot)."""
    eta_d = [180.0 * math.sin(0.01 * t), 120.0 * math.sin(0.02 * t), 10.0,
             0.0, 0.0, 0.02]
    eta_d_dot = [180.0 * 0.01 * math.cos(0.01 * t),
                 120.0 * 0.02 * math.cos(0.02 * t), 0.0, 0.0, 0.0, 0.0]
    eta_d_ddot = [-180.0 * 0.01 * 0.01 * math.sin(0.01 * t),
                  -120.0 * 0.02 * 0.02 * math.sin(0.02 * t), 0.0, 0.0, 0.0, 0.0]
    return eta_d, eta_d_dot, eta_d_ddot


# =============================================================================
# SPEC 5: disturbance
# =============================================================================

def disturbance(t):
    """tau_d = 0.2 cos(pi t / 100) N on the body sway force (index 1)."""
    d = [0.0] * 6
    d[1] = 0.2 * math.cos(math.pi * t / 100.0)
    return d


# =============================================================================
# SPEC 1: signed fractional powers
# =============================================================================

def spow(x, e):
    """Odd-root reading: sign(x) |x|^e (used for a/b and 2-a/b)."""
    if x == 0.0:
        return 0.0
    return math.copysign(abs(x) ** e, x)


def apow(x, e):
    """Even-numerator reading: |x|^e (used for a/b - 1)."""
    return abs(x) ** e


def tracking_error(t, eta, V, p):
    """SPEC 4: e = eta - eta_d, e_dot = J V - eta_d_dot."""
    eta_d, eta_d_dot, eta_d_ddot = reference(t)
    j, m_eta, n_eta_dot, g_eta, eta_dot = earth_terms(eta, V, p)
    e = vec_sub(eta, eta_d)
    e_dot = vec_sub(eta_dot, eta_d_dot)
    return e, e_dot, eta_d_ddot, j, m_eta, n_eta_dot, g_eta


# =============================================================================
# SPEC 4.1: NTSMC
# =============================================================================

class NTSMC:
    def __init__(self, p, kappa=2.79, c=(2.0,) * 6, a=5, b=3, eps=1e-12):
        self.p = p
        self.kappa = float(kappa)
        self.c = [float(x) for x in c]
        self.a, self.b = a, b
        self.eps = eps
        self.guard_count = 0   # evaluations with ||h||^2 <= eps (eps dominates)

    def params(self):
        return {"kappa": self.kappa, "c": self.c, "a": self.a, "b": self.b,
                "eps": self.eps}

    def __call__(self, t, eta, V):
        a, b, c = self.a, self.b, self.c
        r = a / b
        e, e_dot, eta_d_ddot, j, m_eta, n_eta_dot, g_eta = \
            tracking_error(t, eta, V, self.p)
        # s = e + c e_dot^(a/b)
        s = [e[i] + c[i] * spow(e_dot[i], r) for i in range(6)]
        # Phi = c diag(|e_dot|^(a/b-1)) M_eta^-1   (M_eta^-1 by Gauss-Jordan)
        m_eta_inv = inverse(m_eta)
        dvec = [c[i] * apow(e_dot[i], r - 1.0) for i in range(6)]
        phi = [[dvec[i] * m_eta_inv[i][k] for k in range(6)] for i in range(6)]
        # h = Phi^T s
        h = mat_vec(transpose(phi), s)
        phi_f = math.sqrt(sum(x * x for row in phi for x in row))  # Frobenius
        h2 = dot(h, h)
        if h2 <= self.eps:
            self.guard_count += 1
        # u = M_eta eta_d_ddot + N_eta eta_dot + G_eta
        #     - (b/a) M_eta c^-1 e_dot^(2-a/b)
        #     - kappa ||s|| ||Phi||_F h / (||h||^2 + eps)
        term_ff = mat_vec(m_eta, eta_d_ddot)
        w = [spow(e_dot[i], 2.0 - r) / c[i] for i in range(6)]
        term_eq = vec_scale(b / a, mat_vec(m_eta, w))
        k_reach = self.kappa * norm(s) * phi_f / (h2 + self.eps)
        u = [term_ff[i] + n_eta_dot[i] + g_eta[i] - term_eq[i] - k_reach * h[i]
             for i in range(6)]
        return u, s


# =============================================================================
# SPEC 4.2: TS-NTSMC
# =============================================================================

class TSNTSMC:
    def __init__(self, p, t_s, e0, de0, dde0=None, gamma=10.0,
                 lambda1=(2.0, 2.0, 2.0, 5.0, 5.0, 5.0),
                 lambda2=(0.001, 0.002, 0.002, 0.01, 0.01, 0.01)):
        self.p = p
        self.t_s = float(t_s)
        self.gamma = float(gamma)
        self.l1 = [float(x) for x in lambda1]
        self.l2 = [float(x) for x in lambda2]
        if dde0 is None:
            dde0 = [0.0] * 6        # SPEC 4.2 default e_ddot(0) = 0
        # quintic (19), coefficients frozen at t = 0 from e(0), e_dot(0), e_ddot(0)
        ts = self.t_s
        self.coef = []
        for i in range(6):
            E, dE, ddE = e0[i], de0[i], dde0[i]
            self.coef.append([
                E,
                dE,
                ddE / 2.0,
                -(10.0 * E / ts ** 3 + 6.0 * dE / ts ** 2 + 1.5 * ddE / ts),
                15.0 * E / ts ** 4 + 8.0 * dE / ts ** 3 + 1.5 * ddE / ts ** 2,
                -(6.0 * E / ts ** 5 + 3.0 * dE / ts ** 4 + 0.5 * ddE / ts ** 3),
            ])

    def params(self):
        return {"specified_time_s": self.t_s, "gamma": self.gamma,
                "lambda1": self.l1, "lambda2": self.l2,
                "e_ddot0": "zero", "boundary_layer_delta": 0.0}

    def zeta(self, t):
        """zeta, zeta_dot, zeta_ddot (6 each); 0 for t > t_s."""
        if t > self.t_s:
            z = [0.0] * 6
            return z, list(z), list(z)
        z, zd, zdd = [], [], []
        for k in self.coef:
            z.append(k[0] + k[1] * t + k[2] * t ** 2 + k[3] * t ** 3
                     + k[4] * t ** 4 + k[5] * t ** 5)
            zd.append(k[1] + 2.0 * k[2] * t + 3.0 * k[3] * t ** 2
                      + 4.0 * k[4] * t ** 3 + 5.0 * k[5] * t ** 4)
            zdd.append(2.0 * k[2] + 6.0 * k[3] * t + 12.0 * k[4] * t ** 2
                       + 20.0 * k[5] * t ** 3)
        return z, zd, zdd

    def __call__(self, t, eta, V):
        l1, l2 = self.l1, self.l2
        e, e_dot, eta_d_ddot, j, m_eta, n_eta_dot, g_eta = \
            tracking_error(t, eta, V, self.p)
        z, zd, zdd = self.zeta(t)
        # s = lambda1 (e - zeta) + lambda2 (e_dot - zeta_dot)
        s = [l1[i] * (e[i] - z[i]) + l2[i] * (e_dot[i] - zd[i]) for i in range(6)]
        # u = M_eta eta_d_ddot + N_eta eta_dot + G_eta + M_eta zeta_ddot
        #     - M_eta lambda2^-1 lambda1 (e_dot - zeta_dot)
        #     - gamma lambda2 s / ||lambda2 s||     (0 at s = 0, no boundary layer)
        acc = [eta_d_ddot[i] + zdd[i] - l1[i] / l2[i] * (e_dot[i] - zd[i])
               for i in range(6)]
        m_acc = mat_vec(m_eta, acc)
        l2s = [l2[i] * s[i] for i in range(6)]
        nl2s = norm(l2s)
        sw = [0.0] * 6 if nl2s == 0.0 else [x / nl2s for x in l2s]
        u = [m_acc[i] + n_eta_dot[i] + g_eta[i] - self.gamma * sw[i]
             for i in range(6)]
        return u, s


# =============================================================================
# SPEC 6: simulation (classic RK4, control at every stage)
# =============================================================================

ETA0 = [50.0, -50.0, 10.0, 0.01, 0.01, 0.01]
V0 = [15.0, 2.5, 0.0, 0.001, 0.001, 0.0]


def closed_loop_deriv(t, x, ctrl, p):
    """x = [eta(6), V(6)].  The control u is earth-frame; the plant receives
    tau = J^T u + tau_dist (SPEC 2, SPEC 5).  Returns (x_dot, u, s)."""
    eta, V = x[0:6], x[6:12]
    u, s = ctrl(t, eta, V)
    j = mat_J(eta)
    tau = vec_add(mat_vec(transpose(j), u), disturbance(t))
    v_dot = body_accel(eta, V, tau, p)
    eta_dot = mat_vec(j, V)
    return eta_dot + v_dot, u, s


def check_finite(vals, t, what):
    for v in vals:
        if not math.isfinite(v):
            raise SimulationError("Diverged at t=%r: non-finite %s" % (t, what))


def simulate(ctrl, p, t_end, dt, sample_times, conv_tol=0.01, progress=True):
    """Integrate from (ETA0, V0).  A sample at time t is the state at the START
    of step k = round(t/dt) (after k RK4 steps) with s, u from stage 1 of step
    k.  Also returns the position convergence time (SPEC 7, every step)."""
    n_steps = int(round(t_end / dt))
    sample_ks = {int(round(ts / dt)): ts for ts in sample_times}
    x = ETA0 + V0
    samples = []
    last_violation_k = -1         # last step with max|e_pos| > conv_tol
    guard_steps = 0               # steps with the eps guard dominant at any stage
    wall0 = time.time()
    for k in range(n_steps + 1):
        t = k * dt                # time from the integer step, never accumulated
        guard_before = getattr(ctrl, "guard_count", 0)
        # SPEC 7: position convergence evaluated at every step
        eta_d = reference(t)[0]
        epos = max(abs(x[i] - eta_d[i]) for i in range(3))
        if not epos <= conv_tol:
            last_violation_k = k
        k1, u, s = closed_loop_deriv(t, x, ctrl, p)      # stage 1
        check_finite(k1 + u, t, "state derivative / control")
        if k in sample_ks:
            samples.append({"t_s": float(sample_ks[k]), "eta": x[0:6],
                            "nu": x[6:12], "s": s, "u": u})
        if k == n_steps:
            break
        # classic RK4; stage times t, t+dt/2, t+dt/2, t+dt
        th = t + dt / 2.0
        x2 = [x[i] + dt / 2.0 * k1[i] for i in range(12)]
        k2 = closed_loop_deriv(th, x2, ctrl, p)[0]
        x3 = [x[i] + dt / 2.0 * k2[i] for i in range(12)]
        k3 = closed_loop_deriv(th, x3, ctrl, p)[0]
        x4 = [x[i] + dt * k3[i] for i in range(12)]
        k4 = closed_loop_deriv(t + dt, x4, ctrl, p)[0]
        x = [x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
             for i in range(12)]
        if getattr(ctrl, "guard_count", 0) > guard_before:
            guard_steps += 1
        check_finite(x, t + dt, "state")
        if progress and (k + 1) % 1000 == 0:
            print("  t = %6.2f s  max|e_pos| = %.3e  (wall %.1f s)"
                  % ((k + 1) * dt, epos, time.time() - wall0), file=sys.stderr)
    if last_violation_k < 0:
        t_conv = 0.0
    elif last_violation_k >= n_steps:
        t_conv = math.inf
    else:
        t_conv = (last_violation_k + 1) * dt
    return samples, t_conv, guard_steps


def initial_errors(p):
    """e(0) and e_dot(0) from the initial state (SPEC 4.2, SPEC 6)."""
    e, e_dot = tracking_error(0.0, ETA0, V0, p)[0:2]
    return e, e_dot


# =============================================================================
# Self-test
# =============================================================================

def max_abs_diff(a, b):
    return max(abs(x - y) for x, y in zip(a, b))


def self_test():
    rng = random.Random(20240601)
    p = NOMINAL
    failures = []
    worst = {}

    def check(name, err, tol):
        worst[name] = max(worst.get(name, 0.0), err)
        if not err <= tol:
            failures.append("%s: error %.3e > tol %.1e" % (name, err, tol))

    def rand_state():
        eta = [rng.uniform(-100, 100), rng.uniform(-100, 100), rng.uniform(-20, 20),
               rng.uniform(-1.0, 1.0), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3)]
        V = [rng.uniform(-15, 15) for _ in range(3)] + \
            [rng.uniform(-1, 1) for _ in range(3)]
        return eta, V

    states = [(ETA0, V0)] + [rand_state() for _ in range(20)]
    for eta, V in states:
        roll, pitch, yaw = eta[3], eta[4], eta[5]
        # R orthonormal, det +1
        r = rot_R(roll, pitch, yaw)
        rtr = mat_mul(transpose(r), r)
        check("R^T R = I", max(abs(rtr[i][k] - (1.0 if i == k else 0.0))
                               for i in range(3) for k in range(3)), 1e-14)
        det = (r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
               - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
               + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]))
        check("det R = 1", abs(det - 1.0), 1e-14)
        # T T^-1 = I: analytic T^-1 and the Gauss-Jordan inverse
        t = mat_T(roll, pitch)
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        t_inv = [[1.0, 0.0, -sp], [0.0, cr, sr * cp], [0.0, -sr, cr * cp]]
        tti = mat_mul(t, t_inv)
        check("T T^-1 = I", max(abs(tti[i][k] - (1.0 if i == k else 0.0))
                                for i in range(3) for k in range(3)), 1e-12)
        t_inv_ge = inverse(t)
        check("T^-1 (GE) = T^-1 (analytic)",
              max(abs(t_inv_ge[i][k] - t_inv[i][k]) for i in range(3) for k in range(3)),
              1e-12)
        # V^T C(V) V = 0
        cv = coriolis_times_V(mass_diag(p), V)
        check("V^T C(V) V = 0 (rel)", abs(dot(V, cv)) / (norm(V) * norm(cv) + 1e-300), 1e-14)
        # J_dot V vs central finite difference of J(eta + h eta_dot) V
        eta_dot = mat_vec(mat_J(eta), V)
        h = 1e-6
        jp = mat_vec(mat_J(vec_add(eta, vec_scale(h, eta_dot))), V)
        jm = mat_vec(mat_J(vec_sub(eta, vec_scale(h, eta_dot))), V)
        fd = [(a - b) / (2.0 * h) for a, b in zip(jp, jm)]
        jdv = jdot_times_V(eta, V)
        check("J_dot V = central FD (rel)", max_abs_diff(jdv, fd) / (1.0 + norm(jdv)), 1e-7)
        # earth and body forms agree: M_eta eta_ddot + N_eta eta_dot + G_eta = u
        u = [rng.uniform(-50, 50) for _ in range(6)]
        j, m_eta, n_eta_dot, g_eta, _ = earth_terms(eta, V, p)
        tau = mat_vec(transpose(j), u)
        v_dot = body_accel(eta, V, tau, p)
        eta_ddot = vec_add(jdv, mat_vec(j, v_dot))   # d/dt (J V)
        lhs = vec_add(vec_add(mat_vec(m_eta, eta_ddot), n_eta_dot), g_eta)
        check("earth form = body form (rel)", max_abs_diff(lhs, u) / (1.0 + norm(u)), 1e-10)
        # M_eta^-1 (GE) = J M^-1 J^T
        mi = inverse(m_eta)
        mi2 = mat_mul(j, mat_mul(diag_mat([1.0 / x for x in mass_diag(p)]), transpose(j)))
        check("M_eta^-1 (GE) = J M^-1 J^T (rel)",
              max(abs(mi[i][k] - mi2[i][k]) for i in range(6) for k in range(6)), 1e-12)

    # Closed-form sliding dynamics on the nominal model (no disturbance).
    def e_ddot_closed_loop(t, eta, V, u):
        j = mat_J(eta)
        v_dot = body_accel(eta, V, mat_vec(transpose(j), u), p)
        eta_ddot = vec_add(jdot_times_V(eta, V), mat_vec(j, v_dot))
        return vec_sub(eta_ddot, reference(t)[2])

    e0, de0 = initial_errors(p)
    for t_s in (20.0, 30.0):
        ts_ctrl = TSNTSMC(p, t_s, e0, de0)
        # zeta(0) = e0, zeta'(0) = de0, zeta''(0) = 0; zeta = zeta' = zeta'' = 0 at t_s
        z, zd, zdd = ts_ctrl.zeta(0.0)
        check("zeta(0) = e0", max_abs_diff(z, e0), 0.0)
        check("zeta'(0) = de0", max_abs_diff(zd, de0), 0.0)
        check("zeta''(0) = 0", max(abs(x) for x in zdd), 0.0)
        z, zd, zdd = ts_ctrl.zeta(t_s)
        scale = 1.0 + max(abs(x) for x in e0 + de0)
        check("zeta(t_s) = 0", max(abs(x) for x in z) / scale, 1e-12)
        check("zeta'(t_s) = 0", max(abs(x) for x in zd) / scale, 1e-12)
        check("zeta''(t_s) = 0", max(abs(x) for x in zdd) / scale, 1e-12)
        zp = ts_ctrl.zeta(t_s + 1e-9)
        check("zeta = 0 after t_s", max(abs(x) for x in zp[0] + zp[1] + zp[2]), 0.0)
        # s(0) = 0 at the initial state
        u0, s0 = ts_ctrl(0.0, ETA0, V0)
        check("TS s(0) = 0", max(abs(x) for x in s0), 1e-12)
        # s_dot = -gamma lambda2 M_eta^-1 lambda2 s / ||lambda2 s||
        for eta, V in states[1:6]:
            tt = rng.uniform(0.0, t_s)
            u, s = ts_ctrl(tt, eta, V)
            e, e_dot = tracking_error(tt, eta, V, p)[0:2]
            z, zd, zdd = ts_ctrl.zeta(tt)
            ed2 = e_ddot_closed_loop(tt, eta, V, u)
            sdot = [ts_ctrl.l1[i] * (e_dot[i] - zd[i]) + ts_ctrl.l2[i] * (ed2[i] - zdd[i])
                    for i in range(6)]
            m_eta = earth_terms(eta, V, p)[1]
            l2s = [ts_ctrl.l2[i] * s[i] for i in range(6)]
            y = mat_vec(inverse(m_eta), vec_scale(1.0 / norm(l2s), l2s))
            expect = [-ts_ctrl.gamma * ts_ctrl.l2[i] * y[i] for i in range(6)]
            check("TS s_dot closed form", max_abs_diff(sdot, expect) / (1e-3 + norm(expect)),
                  1e-6)

    # NTSMC: s^T s_dot = -(a/b) kappa ||s|| ||Phi||_F ||h||^2/(||h||^2+eps)  (paper (9))
    nt = NTSMC(p, kappa=2.79)
    r = nt.a / nt.b
    for eta, V in states[1:6]:
        tt = rng.uniform(0.0, 20.0)
        u, s = nt(tt, eta, V)
        e, e_dot, _, j, m_eta = tracking_error(tt, eta, V, p)[0:5]
        ed2 = e_ddot_closed_loop(tt, eta, V, u)
        sdot = [e_dot[i] + r * nt.c[i] * apow(e_dot[i], r - 1.0) * ed2[i] for i in range(6)]
        mi = inverse(m_eta)
        phi = [[nt.c[i] * apow(e_dot[i], r - 1.0) * mi[i][k] for k in range(6)]
               for i in range(6)]
        h = mat_vec(transpose(phi), s)
        phi_f = math.sqrt(sum(x * x for row in phi for x in row))
        expect = -r * nt.kappa * norm(s) * phi_f * dot(h, h) / (dot(h, h) + nt.eps)
        check("NTSMC s^T s_dot closed form (rel)",
              abs(dot(s, sdot) - expect) / (1e-9 + abs(expect)), 1e-6)

    # singular pitch is an error, not a NaN
    try:
        mat_J([0, 0, 0, 0, math.pi / 2 - 1e-7, 0])
        failures.append("pitch near 90 deg was not rejected")
    except SimulationError:
        pass

    for name in worst:
        print("  %-38s worst %.3e" % (name, worst[name]), file=sys.stderr)
    if failures:
        print("SELF-TEST FAILED:", file=sys.stderr)
        for f in failures:
            print("  " + f, file=sys.stderr)
        return 1
    print("SELF-TEST PASSED (%d checks)" % len(worst), file=sys.stderr)
    return 0


# =============================================================================
# CLI
# =============================================================================

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", choices=["ts", "ntsmc"], default="ts")
    ap.add_argument("--t-s", type=float, default=20.0,
                    help="TS-NTSMC specified time t_s (s)")
    ap.add_argument("--kappa", type=float, default=2.79, help="NTSMC kappa")
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--times", default="5,10,15,20",
                    help="comma-separated sample times (s)")
    ap.add_argument("--out", help="output JSON file")
    ap.add_argument("--self-test", action="store_true")
    args = ap.parse_args(argv)

    if args.self_test:
        return self_test()

    p = dict(NOMINAL)
    times = [float(x) for x in args.times.split(",") if x.strip()]
    if args.controller == "ts":
        e0, de0 = initial_errors(p)
        ctrl = TSNTSMC(p, args.t_s, e0, de0)
        name = "ts-ntsmc"
    else:
        ctrl = NTSMC(p, kappa=args.kappa)
        name = "ntsmc"

    print("reference run: %s %s, t_end=%g, dt=%g" % (name, ctrl.params(), args.t_end,
                                                     args.dt), file=sys.stderr)
    wall0 = time.time()
    try:
        samples, t_conv, guard_steps = simulate(ctrl, p, args.t_end, args.dt, times)
    except SimulationError as exc:
        print("run ended: %s" % exc, file=sys.stderr)
        return 2
    wall = time.time() - wall0

    for smp in samples:
        ed = reference(smp["t_s"])[0]
        e = [smp["eta"][i] - ed[i] for i in range(3)]
        print("  t=%5.1f  e_pos = [%.6e, %.6e, %.6e]" % (smp["t_s"], *e), file=sys.stderr)
    print("position convergence time (tol 0.01 m, every step, within run): %s s"
          % t_conv, file=sys.stderr)
    print("wall time %.1f s" % wall, file=sys.stderr)

    out = {"generated_by": "scripts/reference/airship_reference.py",
           "spec": "SPEC.md sections 1-6",
           "controller": name}
    out.update(ctrl.params())
    if isinstance(ctrl, NTSMC):
        out["eps_dominant_evaluations"] = ctrl.guard_count
        # Steps (of the n_steps integrated) with the guard dominant at any
        # of their four stages; the final state's evaluation is no step.
        out["eps_dominant_steps"] = guard_steps
    out.update({
        "eta0": ETA0, "nu0": V0,
        "disturbance": "tau_d = 0.2 cos(pi t/100) N, body sway (index 1)",
        "integrator": "rk4, control at every stage, t = k*dt",
        "dt_s": args.dt,
        "t_end_s": args.t_end,
        "position_convergence_time_s": t_conv if math.isfinite(t_conv) else None,
        "samples": samples,
    })
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=1)
            f.write("\n")
        print("wrote %s" % args.out, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
