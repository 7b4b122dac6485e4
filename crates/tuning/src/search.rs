//! The search: argmin's Nelder-Mead over the unit cube of the tuned gains
//! (each axis linear or logarithmic between its bounds), every candidate
//! cached by its exact coordinates so that a resumed search flies none twice.

use std::cell::RefCell;
use std::collections::BTreeMap;

use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::neldermead::NelderMead;

/// Cost of a point outside the unit cube: never flown, worse than any
/// candidate, growing with the distance so that the simplex comes back.
const OUTSIDE: f64 = 1e15;

/// The coordinates' exact bits: the cache key.
pub fn key(u: &[f64]) -> Vec<u64> {
    u.iter().map(|x| x.to_bits()).collect()
}

/// Minimises `cost` over `[0, 1]^d` from `start` with Nelder-Mead (argmin),
/// evaluating at most `max_evals` distinct points; `cost` sees each point
/// once (a point seen again is answered from the cache, as is every point
/// of `seen`, a resumed search's). Returns the points in the order first
/// evaluated, with their costs. Stops early when `cost` returns `None`
/// (an interrupted evaluation).
pub fn minimise(
    start: &[f64],
    max_evals: usize,
    seen: &BTreeMap<Vec<u64>, f64>,
    mut cost: impl FnMut(&[f64]) -> Option<f64>,
) -> Vec<(Vec<f64>, f64)> {
    let d = start.len();
    // The first simplex: the start and a quarter step along each axis
    // (back inside when the step would leave the cube).
    let mut simplex = vec![start.to_vec()];
    for i in 0..d {
        let mut v = start.to_vec();
        v[i] = if v[i] + 0.25 <= 1.0 {
            v[i] + 0.25
        } else {
            v[i] - 0.25
        };
        simplex.push(v);
    }
    struct Problem<'a, F> {
        cost: RefCell<F>,
        seen: &'a BTreeMap<Vec<u64>, f64>,
        log: RefCell<Vec<(Vec<f64>, f64)>>,
        cache: RefCell<BTreeMap<Vec<u64>, f64>>,
        max_evals: usize,
        stopped: RefCell<bool>,
    }
    impl<F: FnMut(&[f64]) -> Option<f64>> CostFunction for Problem<'_, F> {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, u: &Vec<f64>) -> Result<f64, Error> {
            let out: f64 = u.iter().map(|x| (x.clamp(0.0, 1.0) - x).abs()).sum();
            if out > 0.0 {
                return Ok(OUTSIDE * (1.0 + out));
            }
            let k = key(u);
            if let Some(c) = self.cache.borrow().get(&k) {
                return Ok(*c);
            }
            if *self.stopped.borrow() || self.log.borrow().len() >= self.max_evals {
                // Out of budget: the search may still ask; it learns nothing.
                return Ok(OUTSIDE);
            }
            let c = match self.seen.get(&k) {
                Some(c) => *c,
                None => match (self.cost.borrow_mut())(u) {
                    Some(c) => c,
                    None => {
                        *self.stopped.borrow_mut() = true;
                        return Ok(OUTSIDE);
                    }
                },
            };
            self.cache.borrow_mut().insert(k, c);
            self.log.borrow_mut().push((u.clone(), c));
            Ok(c)
        }
    }
    let problem = Problem {
        cost: RefCell::new(&mut cost),
        seen,
        log: RefCell::new(Vec::new()),
        cache: RefCell::new(BTreeMap::new()),
        max_evals,
        stopped: RefCell::new(false),
    };
    let solver = match NelderMead::new(simplex).with_sd_tolerance(1e-9) {
        Ok(s) => s,
        Err(_) => return Vec::new(),
    };
    // Each iteration evaluates one to d + 2 points; the budget is counted
    // in distinct points by the cost function itself.
    let iters = (4 * max_evals) as u64;
    let run = Executor::new(problem, solver)
        .configure(|st| st.max_iters(iters))
        .run();
    match run {
        Ok(res) => res
            .problem
            .problem
            .map(|p| p.log.into_inner())
            .unwrap_or_default(),
        Err(_) => Vec::new(),
    }
}
