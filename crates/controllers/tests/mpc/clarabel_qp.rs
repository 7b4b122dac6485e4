//! The box QP `min 1/2 x^T H x + c^T x`, `lo <= x <= hi` by clarabel, the
//! interior-point reference of `controllers::box_qp` (its tests and its
//! bench).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};

/// The box QP by clarabel (an interior-point conic solver); infinite
/// bounds are left out.
pub fn clarabel_solve(h: &[f64], c: &[f64], lo: &[f64], hi: &[f64]) -> Vec<f64> {
    let n = c.len();
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for k in 0..n {
        for j in 0..=k {
            rowval.push(j);
            nzval.push(h[j * n + k]);
        }
        colptr.push(rowval.len());
    }
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    let mut rows = Vec::new(); // (column, sign, bound)
    for k in 0..n {
        if hi[k].is_finite() {
            rows.push((k, 1.0, hi[k]));
        }
        if lo[k].is_finite() {
            rows.push((k, -1.0, -lo[k]));
        }
    }
    let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
    for k in 0..n {
        for (r, &(col, sign, _)) in rows.iter().enumerate() {
            if col == k {
                rowval.push(r);
                nzval.push(sign);
            }
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(rows.len(), n, colptr, rowval, nzval);
    let b: Vec<f64> = rows.iter().map(|r| r.2).collect();
    let cones = [NonnegativeConeT(rows.len())];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .max_iter(200)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, c, &a, &b, &cones, settings).unwrap();
    solver.solve();
    // At these tolerances clarabel sometimes stops short of them
    // (`InsufficientProgress`) a hair from its optimum; its point, moved
    // into the box, is then still a bound on the optimum from above.
    assert!(
        matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved | SolverStatus::InsufficientProgress
        ),
        "clarabel: {:?}",
        solver.solution.status
    );
    (0..n)
        .map(|k| solver.solution.x[k].clamp(lo[k], hi[k]))
        .collect()
}
