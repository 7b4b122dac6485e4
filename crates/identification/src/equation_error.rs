//! Equation error (SPEC 10.2): the logged wrench against the model's
//! inverse dynamics at the logged motion, `tau = Y(eta, V, V_dot) theta +
//! A(V) c`, with `V` and `V_dot` from the Savitzky-Golay filter.
//!
//! The residual is linear in the regression vector `Theta = [theta; c]`
//! (the regressor's 32 entries and the loads' coefficients), and `Theta`
//! is multilinear in the airship's own parameters (`theta` has `m x_g`,
//! `beta m x_c`), so the fit is a Gauss-Newton iteration in the named
//! parameters whose every step is the bounded least-squares problem
//! `min |J d + r|² s.t. lo <= p + d <= hi`, solved by clarabel. The data
//! enter once, as per-axis sums `G_i = sum phi_i phi_i^T` and `b_i = sum
//! phi_i tau_i` over every row: the iterations cost nothing per row.
//!
//! The six wrench axes are weighted by the inverse of their residual's RMS
//! (first at the base parameters, then once more at the first fit's), so
//! that newtons and newton-metres count alike.

use airship_model::{Airship, AirshipParams, Kinematics, Regressor, THETA_LEN, Vec3, Vec6, theta};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};

use crate::estimate::{Normal, Spread, Undetermined, spread, weakest};
use crate::fit_params::{FitParam, values, with_constants, with_values};
use crate::smoother::SavitzkyGolay;
use crate::{AirshipConstants, FlightLog, drift};

/// How the equation error is set up.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct EquationErrorConfig {
    /// The smoother of the velocities and their derivatives.
    pub smoother: SavitzkyGolay,
    /// Length of a cluster of residuals for the covariance, s (as long as
    /// an output-error window: the smoother's errors, correlated over its
    /// window, stay inside one).
    pub cluster_s: f64,
    /// Gauss-Newton iterations at most, per weighting pass.
    pub max_iterations: usize,
}

impl Default for EquationErrorConfig {
    fn default() -> Self {
        EquationErrorConfig {
            smoother: SavitzkyGolay::default(),
            cluster_s: 3.0,
            max_iterations: 30,
        }
    }
}

/// One logged row, ready for the regressor.
struct Row {
    kin: Kinematics,
    nu: Vec6,
    nu_dot: Vec6,
    tau: Vec6,
    cluster: usize,
    /// Its flight's constants: an index into [`Rows::groups`].
    group: usize,
}

/// The logs as regression rows: the velocities smoothed and differentiated
/// per segment, rows at a singular attitude left out.
pub struct Rows {
    rows: Vec<Row>,
    clusters: usize,
    /// The distinct per-flight constants (one empty set when no flight has
    /// any): the rows of each group share one regression vector.
    groups: Vec<AirshipConstants>,
}

impl Rows {
    /// Every row of `flights` (each with its body wrenches and its
    /// per-flight constants on the airship).
    pub fn new(
        flights: &[(&FlightLog, &[Vec6], &AirshipConstants)],
        cfg: &EquationErrorConfig,
    ) -> Rows {
        let mut rows = Vec::new();
        let mut clusters = 0;
        let mut groups: Vec<AirshipConstants> = Vec::new();
        for (log, tau, constants) in flights {
            let group = match groups.iter().position(|g| g == *constants) {
                Some(g) => g,
                None => {
                    groups.push((*constants).clone());
                    groups.len() - 1
                }
            };
            let nu = drift::velocities(log);
            // Each run of rows with finite velocities (an estimated
            // velocity is NaN at a singular attitude) is smoothed alone,
            // so that no NaN spreads into its neighbours.
            let runs = log.segments.iter().flat_map(|seg| {
                let mut runs = Vec::new();
                let mut start = seg.start;
                for k in seg.clone() {
                    if nu[k].iter().any(|x| !x.is_finite()) {
                        if k > start {
                            runs.push(start..k);
                        }
                        start = k + 1;
                    }
                }
                if seg.end > start {
                    runs.push(start..seg.end);
                }
                runs
            });
            for seg in runs {
                let t = &log.t_s[seg.clone()];
                let (nu_s, nu_dot) = cfg.smoother.smooth(t, &nu[seg.clone()]);
                let t0 = t[0];
                let first = clusters;
                for (i, k) in seg.clone().enumerate() {
                    let Ok(kin) = Kinematics::new(&log.eta[k]) else {
                        continue;
                    };
                    let c = first + ((t[i] - t0) / cfg.cluster_s).floor() as usize;
                    clusters = clusters.max(c + 1);
                    rows.push(Row {
                        kin,
                        nu: nu_s[i],
                        nu_dot: nu_dot[i],
                        tau: tau[k],
                        cluster: c,
                        group,
                    });
                }
            }
        }
        Rows {
            rows,
            clusters,
            groups,
        }
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

/// The regression row of axis `i` of one logged row: `phi` with
/// `tau_i = phi . Theta`.
fn phi(base: &AirshipParams, row: &Row, out: &mut [[f64; 6]]) {
    let y = Regressor::new(base.g0_m_s2, &row.kin, &row.nu, &row.nu_dot);
    for (j, col) in out.iter_mut().enumerate().take(THETA_LEN) {
        for i in 0..6 {
            col[i] = y.0[i][j];
        }
    }
    if let Some(a) = &base.aero {
        let v = Vec3([row.nu[0], row.nu[1], row.nu[2]]);
        let w = Vec3([row.nu[3], row.nu[4], row.nu[5]]);
        for (col, c) in out[THETA_LEN..].iter_mut().zip(Regressor::aero(a, v, w)) {
            *col = c;
        }
    }
}

/// The regression vector of an airship: `theta` then the loads'
/// coefficients.
fn regression_vector(p: &AirshipParams) -> Vec<f64> {
    let mut v = theta(p).to_vec();
    if let Some(a) = &p.aero {
        v.extend(a.coefficients());
    }
    v
}

/// The regression vector of each group of rows for the airship `p` (the
/// fitted values in place, each group's constants over them).
fn group_vectors(p: &AirshipParams, groups: &[AirshipConstants]) -> Vec<Vec<f64>> {
    groups
        .iter()
        .map(|c| regression_vector(&with_constants(p, c)))
        .collect()
}

/// The per-axis sums of the data, one per group of rows.
struct Sums {
    /// `G_i`, `L x L` row-major, per axis.
    g: [Vec<f64>; 6],
    /// `b_i`, per axis.
    b: [Vec<f64>; 6],
    /// `sum tau_i²`, per axis.
    s: [f64; 6],
    rows: usize,
}

fn sums(base: &AirshipParams, rows: &Rows) -> Vec<Sums> {
    let l = regression_vector(base).len();
    let mut all: Vec<Sums> = (0..rows.groups.len())
        .map(|_| Sums {
            g: std::array::from_fn(|_| vec![0.0; l * l]),
            b: std::array::from_fn(|_| vec![0.0; l]),
            s: [0.0; 6],
            rows: 0,
        })
        .collect();
    let mut cols = vec![[0.0; 6]; l];
    for row in &rows.rows {
        phi(base, row, &mut cols);
        let out = &mut all[row.group];
        out.rows += 1;
        for i in 0..6 {
            let (g, b) = (&mut out.g[i], &mut out.b[i]);
            for r in 0..l {
                let a = cols[r][i];
                if a == 0.0 {
                    continue;
                }
                b[r] += a * row.tau[i];
                for c in 0..l {
                    g[r * l + c] += a * cols[c][i];
                }
            }
            out.s[i] += row.tau[i] * row.tau[i];
        }
    }
    all
}

/// `d Theta / d p` (`L x n`, row-major), exact: `Theta` is linear in each
/// parameter alone, so a central difference has no truncation error.
fn tangent(
    base: &AirshipParams,
    fit: &[FitParam],
    p: &[f64],
    group: &AirshipConstants,
) -> Vec<f64> {
    let base = &with_constants(base, group);
    let l = regression_vector(base).len();
    let n = fit.len();
    let mut t = vec![0.0; l * n];
    for (j, f) in fit.iter().enumerate() {
        if let Some(a) = f.aero_index() {
            t[(THETA_LEN + a) * n + j] = 1.0;
            continue;
        }
        let h = 1e-3 * p[j].abs().max(1e-3);
        let mut up = p.to_vec();
        let mut down = p.to_vec();
        up[j] += h;
        down[j] -= h;
        let tu = regression_vector(&with_values(base, fit, &up));
        let td = regression_vector(&with_values(base, fit, &down));
        for r in 0..l {
            t[r * n + j] = (tu[r] - td[r]) / (2.0 * h);
        }
    }
    t
}

/// Per axis, `Theta^T G Theta - 2 b^T Theta + s`: the squared residual.
fn axis_costs(s: &Sums, th: &[f64]) -> [f64; 6] {
    let l = th.len();
    std::array::from_fn(|i| {
        let mut q = 0.0;
        for r in 0..l {
            let gr: f64 = (0..l).map(|c| s.g[i][r * l + c] * th[c]).sum();
            q += th[r] * (gr - 2.0 * s.b[i][r]);
        }
        (q + s.s[i]).max(0.0)
    })
}

/// The weighted squared residual of every group at the airship `q`.
fn cost(sums: &[Sums], groups: &[AirshipConstants], q: &AirshipParams, w2: &[f64; 6]) -> f64 {
    sums.iter()
        .zip(group_vectors(q, groups))
        .map(|(s, th)| {
            axis_costs(s, &th)
                .iter()
                .zip(w2)
                .map(|(c, w)| c * w)
                .sum::<f64>()
        })
        .sum()
}

/// Per axis, the RMS residual over every row at the airship `q`.
fn rms(sums: &[Sums], groups: &[AirshipConstants], q: &AirshipParams, rows: usize) -> Vec6 {
    let mut c = [0.0; 6];
    for (s, th) in sums.iter().zip(group_vectors(q, groups)) {
        for (a, b) in c.iter_mut().zip(axis_costs(s, &th)) {
            *a += b;
        }
    }
    c.map(|c| (c / rows.max(1) as f64).sqrt())
}

/// The normal equations in the named parameters at `p` (no clusters),
/// summed over the groups of rows.
fn normal(
    sums: &[Sums],
    groups: &[AirshipConstants],
    base: &AirshipParams,
    fit: &[FitParam],
    p: &[f64],
    w2: &[f64; 6],
) -> Normal {
    let mut out: Option<Normal> = None;
    for (s, g) in sums.iter().zip(groups) {
        let part = normal_group(s, g, base, fit, p, w2);
        match &mut out {
            Some(o) => o.merge(part),
            None => out = Some(part),
        }
    }
    out.unwrap_or_else(|| Normal::zeros(fit.len()))
}

/// [`normal`] on one group of rows.
fn normal_group(
    s: &Sums,
    group: &AirshipConstants,
    base: &AirshipParams,
    fit: &[FitParam],
    p: &[f64],
    w2: &[f64; 6],
) -> Normal {
    let params = with_constants(&with_values(base, fit, p), group);
    let th = regression_vector(&params);
    let t = tangent(base, fit, p, group);
    let (l, n) = (th.len(), fit.len());
    let mut out = Normal::zeros(n);
    // H = sum_i w_i² T^T G_i T and g = sum_i w_i² T^T (G_i Theta - b_i).
    let mut gt = vec![0.0; l * n];
    for i in 0..6 {
        for r in 0..l {
            for j in 0..n {
                gt[r * n + j] = (0..l).map(|c| s.g[i][r * l + c] * t[c * n + j]).sum();
            }
        }
        for a in 0..n {
            for b in 0..n {
                out.h[a * n + b] +=
                    w2[i] * (0..l).map(|r| t[r * n + a] * gt[r * n + b]).sum::<f64>();
            }
        }
        let resid: Vec<f64> = (0..l)
            .map(|r| (0..l).map(|c| s.g[i][r * l + c] * th[c]).sum::<f64>() - s.b[i][r])
            .collect();
        for a in 0..n {
            out.g[a] += w2[i] * (0..l).map(|r| t[r * n + a] * resid[r]).sum::<f64>();
        }
    }
    out.cost = axis_costs(s, &th).iter().zip(w2).map(|(c, w)| c * w).sum();
    out.residuals = 6 * s.rows;
    out
}

/// The step `d` minimising `1/2 d^T H d + g^T d` within `lo - p <= d <=
/// hi - p`, by clarabel, in coordinates scaled by `sqrt(diag H)`; `None`
/// when the solver does not finish (no step is better than an unfinished
/// one).
pub fn bounded_step(nrm: &Normal, p: &[f64], fit: &[FitParam]) -> Option<Vec<f64>> {
    let n = nrm.len();
    let scale: Vec<f64> = (0..n)
        .map(|i| {
            let d = nrm.h[i * n + i];
            if d > 0.0 { 1.0 / d.sqrt() } else { 0.0 }
        })
        .collect();
    // P: the upper triangle of the scaled H, by column, with a whisper of
    // ridge so that a flat direction stays put.
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for c in 0..n {
        for r in 0..=c {
            let mut v = nrm.h[r * n + c] * scale[r] * scale[c];
            if r == c {
                v += 1e-12;
            }
            rowval.push(r);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    let pm = CscMatrix::new(n, n, colptr, rowval, nzval);
    let q: Vec<f64> = (0..n).map(|i| nrm.g[i] * scale[i]).collect();
    // z = d / scale: z_i <= (hi - p) / scale and -z_i <= (p - lo) / scale.
    let mut rows: Vec<(usize, f64, f64)> = Vec::new();
    for (i, f) in fit.iter().enumerate() {
        if scale[i] == 0.0 {
            continue;
        }
        if f.hi.is_finite() {
            rows.push((i, 1.0, (f.hi - p[i]) / scale[i]));
        }
        if f.lo.is_finite() {
            rows.push((i, -1.0, (p[i] - f.lo) / scale[i]));
        }
    }
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for c in 0..n {
        for (k, &(i, s, _)) in rows.iter().enumerate() {
            if i == c {
                rowval.push(k);
                nzval.push(s);
            }
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(rows.len(), n, colptr, rowval, nzval);
    let b: Vec<f64> = rows.iter().map(|r| r.2.max(0.0)).collect();
    let cones = [NonnegativeConeT(rows.len())];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .build()
        .expect("the settings are valid");
    let mut solver = DefaultSolver::new(&pm, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    let z = match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => solver.solution.x.clone(),
        _ => return None,
    };
    // An interior-point solution stops a hair inside an active bound: a
    // full step that ends within a millionth of a bound (relative to the
    // bound, or to the parameter's scale near zero) ends on it, so that
    // the parameter is reported at its bound.
    let d = (0..n)
        .map(|i| {
            let d = z[i] * scale[i];
            if !d.is_finite() {
                return 0.0;
            }
            let (v, f) = (p[i] + d, &fit[i]);
            let near = |b: f64| (v - b).abs() <= 1e-6 * b.abs().max(scale[i]);
            if f.hi.is_finite() && near(f.hi) {
                f.hi - p[i]
            } else if f.lo.is_finite() && near(f.lo) {
                f.lo - p[i]
            } else {
                d
            }
        })
        .collect();
    Some(d)
}

/// Bounded Gauss-Newton from `p0`; returns the point and the iterations.
fn gauss_newton(
    s: &[Sums],
    groups: &[AirshipConstants],
    base: &AirshipParams,
    fit: &[FitParam],
    p0: &[f64],
    w2: &[f64; 6],
    max_iterations: usize,
) -> (Vec<f64>, usize) {
    let mut p = p0.to_vec();
    for it in 1..=max_iterations {
        let nrm = normal(s, groups, base, fit, &p, w2);
        // A step the solver did not finish is no step.
        let Some(d) = bounded_step(&nrm, &p, fit) else {
            return (p, it);
        };
        // A step that leaves the physical airship (a mass matrix that is
        // not positive definite) or raises the cost (the model is
        // multilinear, not linear) is halved until it does neither.
        let cost_of = |v: &[f64]| cost(s, groups, &with_values(base, fit, v), w2);
        let mut frac = 1.0;
        let next = loop {
            let next: Vec<f64> = fit
                .iter()
                .enumerate()
                .map(|(i, f)| f.clamp(p[i] + frac * d[i]))
                .collect();
            let valid = groups
                .iter()
                .all(|g| Airship::new(with_constants(&with_values(base, fit, &next), g)).is_ok());
            if (valid && cost_of(&next) <= nrm.cost) || frac < 1e-6 {
                break next;
            }
            frac *= 0.5;
        };
        if frac < 1e-6 {
            return (p, it);
        }
        let mut moved = 0.0_f64;
        for (i, next) in next.into_iter().enumerate() {
            let h = nrm.h[i * fit.len() + i];
            moved = moved.max((next - p[i]).abs() * h.sqrt());
            p[i] = next;
        }
        if moved <= 1e-9 * nrm.cost.sqrt().max(1e-300) {
            return (p, it);
        }
    }
    (p, max_iterations)
}

/// What an equation-error fit gives.
#[derive(Clone, Debug, PartialEq)]
pub struct EquationErrorFit {
    /// Every named parameter's value (an undetermined one at its base).
    pub values: Vec<f64>,
    /// Which were fitted (not undetermined).
    pub free: Vec<bool>,
    /// The undetermined ones and why, in the order they were set aside.
    pub undetermined: Vec<(usize, Undetermined)>,
    /// The spread of the free ones (in the order of `free`'s `true`s).
    pub spread: Spread,
    /// The RMS of each axis' residual at the fit, N and N·m.
    pub rms: Vec6,
    /// The RMS at the base, N and N·m.
    pub base_rms: Vec6,
    /// Gauss-Newton iterations over every pass.
    pub iterations: usize,
    /// The rows used.
    pub rows: usize,
}

impl EquationErrorFit {
    /// The fit of a subset `idx` of a longer list of parameters, as a fit
    /// of that list: the others (a wind's components, which the equation
    /// error does not see) at their `base_values`, not free, undetermined
    /// by nothing here (their spread is not the equation error's).
    pub fn expanded(self, idx: &[usize], base_values: &[f64]) -> EquationErrorFit {
        let mut values = base_values.to_vec();
        let mut free = vec![false; base_values.len()];
        for (k, &i) in idx.iter().enumerate() {
            values[i] = self.values[k];
            free[i] = self.free[k];
        }
        EquationErrorFit {
            values,
            free,
            undetermined: self
                .undetermined
                .into_iter()
                .map(|(k, why)| (idx[k], why))
                .collect(),
            ..self
        }
    }
}

/// The equation-error fit of `fit` from `base` on `rows` (see the module
/// docs); a parameter the rows do not excite, or only in combination with
/// others, is set aside at its base value and the rest fitted again. (A
/// statistically weak one stays: the output error judges it.)
pub fn fit(
    base: &AirshipParams,
    fit: &[FitParam],
    rows: &Rows,
    cfg: &EquationErrorConfig,
) -> EquationErrorFit {
    let s = sums(base, rows);
    let groups = &rows.groups;
    let base_values = values(base, fit);
    let rms_of = |p: &AirshipParams| -> Vec6 { rms(&s, groups, p, rows.len()) };
    let base_rms = rms_of(base);
    let mut free = vec![true; fit.len()];
    let mut undetermined = Vec::new();
    let mut iterations = 0;
    loop {
        let idx: Vec<usize> = (0..fit.len()).filter(|&i| free[i]).collect();
        if idx.is_empty() {
            return EquationErrorFit {
                rms: base_rms,
                values: base_values,
                free,
                undetermined,
                spread: spread(&Normal::zeros(0)),
                base_rms,
                iterations,
                rows: rows.len(),
            };
        }
        let sub: Vec<FitParam> = idx.iter().map(|&i| fit[i].clone()).collect();
        let start: Vec<f64> = idx.iter().map(|&i| base_values[i]).collect();
        // Two passes: weights from the base's residuals, then the fit's.
        let mut w2 = base_rms.map(|r| if r > 0.0 { 1.0 / (r * r) } else { 1.0 });
        let mut p = start;
        for _ in 0..2 {
            let (next, it) = gauss_newton(&s, groups, base, &sub, &p, &w2, cfg.max_iterations);
            iterations += it;
            p = next;
            let rms = rms_of(&with_values(base, &sub, &p));
            w2 = rms.map(|r| if r > 0.0 { 1.0 / (r * r) } else { 1.0 });
        }
        let mut nrm = normal(&s, groups, base, &sub, &p, &w2);
        nrm.clusters = clusters(base, &sub, &p, rows, &w2);
        let sp = spread(&nrm);
        let names: Vec<String> = sub.iter().map(|f| f.name.clone()).collect();
        // Structural only (no magnitude is judged by its interval here):
        // the output error judges the statistically weak.
        let none = vec![false; sub.len()];
        match weakest(&sp, &p, &none, &none, &names) {
            Some((k, why)) => {
                free[idx[k]] = false;
                undetermined.push((idx[k], why));
            }
            _ => {
                let mut values = base_values.clone();
                for (k, &i) in idx.iter().enumerate() {
                    values[i] = p[k];
                }
                let fitted = with_values(base, fit, &values);
                return EquationErrorFit {
                    rms: rms_of(&fitted),
                    values,
                    free,
                    undetermined,
                    spread: sp,
                    base_rms,
                    iterations,
                    rows: rows.len(),
                };
            }
        }
    }
}

/// Per cluster, `J_b^T W² r_b` at `p`: a second pass over the rows.
fn clusters(
    base: &AirshipParams,
    fit: &[FitParam],
    p: &[f64],
    rows: &Rows,
    w2: &[f64; 6],
) -> Vec<Vec<f64>> {
    let ths = group_vectors(&with_values(base, fit, p), &rows.groups);
    let ts: Vec<Vec<f64>> = rows
        .groups
        .iter()
        .map(|g| tangent(base, fit, p, g))
        .collect();
    let (l, n) = (ths[0].len(), fit.len());
    // Per cluster, sum_k sum_i w_i² phi_ki r_ki (length L), then T^T times it
    // (a cluster lies within one flight, so within one group).
    let mut acc = vec![(vec![0.0; l], 0); rows.clusters];
    let mut cols = vec![[0.0; 6]; l];
    for row in &rows.rows {
        phi(base, row, &mut cols);
        let th = &ths[row.group];
        acc[row.cluster].1 = row.group;
        let a = &mut acc[row.cluster].0;
        for i in 0..6 {
            let r: f64 = (0..l).map(|c| cols[c][i] * th[c]).sum::<f64>() - row.tau[i];
            for c in 0..l {
                a[c] += w2[i] * cols[c][i] * r;
            }
        }
    }
    acc.into_iter()
        .filter(|(a, _)| a.iter().any(|x| *x != 0.0))
        .map(|(a, g)| {
            let t = &ts[g];
            (0..n)
                .map(|j| (0..l).map(|r| t[r * n + j] * a[r]).sum())
                .collect()
        })
        .collect()
}
