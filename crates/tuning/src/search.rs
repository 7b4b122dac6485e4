//! The search: argmin's Nelder-Mead or particle swarm over the unit cube of
//! the tuned gains (each axis linear or logarithmic between its bounds).
//! Every candidate is cached by its exact coordinates, so that a resumed
//! search flies none twice, and points are handed to the caller in batches
//! (the first simplex, a swarm's generation) so that a batch's candidates
//! fly together.

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;

use argmin::core::{CostFunction, Error, Executor};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::{Particle, ParticleSwarm};
use argmin_math::ArgminRandom;
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;

use crate::spec::Optimiser;

/// Cost of a point outside the unit cube (or past the budget): never
/// flown, worse than any candidate, growing with the distance so that the
/// simplex comes back.
const OUTSIDE: f64 = 1e15;

/// The coordinates' exact bits: the cache key.
pub fn key(u: &[f64]) -> Vec<u64> {
    u.iter().map(|x| x.to_bits()).collect()
}

/// What the search has evaluated, and the caller's batch cost.
struct Search<'a, F> {
    cost: RefCell<F>,
    seen: &'a BTreeMap<Vec<u64>, f64>,
    log: &'a RefCell<Vec<(Vec<f64>, f64)>>,
    cache: RefCell<BTreeMap<Vec<u64>, f64>>,
    max_evals: usize,
    /// No point may be evaluated any more: out of budget, or the caller
    /// was interrupted.
    done: Cell<bool>,
}

/// Why the search ended before its solver did.
#[derive(Debug, thiserror::Error)]
#[error("the search's budget is spent, or it was interrupted")]
struct Stop;

impl<F: FnMut(&[Vec<f64>]) -> Option<Vec<f64>>> Search<'_, F> {
    /// The costs of `points`, in order. Points already evaluated (in this
    /// search or in `seen`) are answered without the caller; the others
    /// (each once, at most the budget left) go to the caller in one call,
    /// and are logged in the order they first appear.
    fn batch(&self, points: &[&Vec<f64>]) -> Result<Vec<f64>, Error> {
        let mut out = vec![OUTSIDE; points.len()];
        // The points to log, in order: coordinates, known cost (from
        // `seen`) or the index among those the caller flies.
        let mut fresh: Vec<Vec<f64>> = Vec::new();
        let mut new: Vec<(Vec<f64>, Result<f64, usize>)> = Vec::new();
        let mut slot: Vec<Option<usize>> = vec![None; points.len()];
        let mut pending: BTreeMap<Vec<u64>, usize> = BTreeMap::new();
        let mut budget = self.max_evals.saturating_sub(self.log.borrow().len());
        let mut past_budget = false;
        for (i, u) in points.iter().enumerate() {
            let beyond: f64 = u.iter().map(|x| (x.clamp(0.0, 1.0) - x).abs()).sum();
            if beyond > 0.0 || !beyond.is_finite() {
                out[i] = OUTSIDE * (1.0 + beyond.min(1e3));
                continue;
            }
            let k = key(u);
            if let Some(c) = self.cache.borrow().get(&k) {
                out[i] = *c;
                continue;
            }
            if let Some(j) = pending.get(&k) {
                slot[i] = Some(*j);
                continue;
            }
            if budget == 0 || self.done.get() {
                // Past the budget: this batch is the search's last.
                self.done.set(true);
                past_budget = true;
                continue;
            }
            budget -= 1;
            let known = match self.seen.get(&k) {
                Some(c) => Ok(*c),
                None => {
                    fresh.push((*u).clone());
                    Err(fresh.len() - 1)
                }
            };
            pending.insert(k, new.len());
            slot[i] = Some(new.len());
            new.push(((*u).clone(), known));
        }
        if past_budget && new.is_empty() {
            // Nothing left to learn: end the solver's run.
            return Err(Stop.into());
        }
        let flown = if fresh.is_empty() {
            Vec::new()
        } else {
            match (self.cost.borrow_mut())(&fresh) {
                Some(c) if c.len() == fresh.len() => c,
                _ => {
                    self.done.set(true);
                    return Err(Stop.into());
                }
            }
        };
        let costs: Vec<f64> = new
            .iter()
            .map(|(_, k)| match k {
                Ok(c) => *c,
                Err(j) => flown[*j],
            })
            .collect();
        for ((u, _), c) in new.into_iter().zip(&costs) {
            self.cache.borrow_mut().insert(key(&u), *c);
            self.log.borrow_mut().push((u, *c));
        }
        for (i, s) in slot.iter().enumerate() {
            if let Some(j) = s {
                out[i] = costs[*j];
            }
        }
        Ok(out)
    }
}

impl<F: FnMut(&[Vec<f64>]) -> Option<Vec<f64>>> CostFunction for Search<'_, F> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> Result<f64, Error> {
        Ok(self.batch(&[u])?[0])
    }

    fn bulk_cost<P>(&self, params: &[P]) -> Result<Vec<f64>, Error>
    where
        P: std::borrow::Borrow<Vec<f64>>,
    {
        let points: Vec<&Vec<f64>> = params.iter().map(|p| p.borrow()).collect();
        self.batch(&points)
    }
}

/// Minimises `cost` over `[0, 1]^d` from `start` with `optimiser`
/// (argmin), evaluating at most `max_evals` distinct points. `cost` gets
/// batches of points never seen before (each point once: a point seen
/// again, or in `seen`, a resumed search's, is answered from the cache)
/// and returns their costs in order, or `None` when interrupted, which
/// ends the search. `seed` drives the swarm's draws. Returns the points in
/// the order first evaluated, with their costs: the same whatever the
/// batches' evaluation order, and the same for a resumed search.
pub fn minimise(
    optimiser: Optimiser,
    start: &[f64],
    max_evals: usize,
    seed: u64,
    seen: &BTreeMap<Vec<u64>, f64>,
    mut cost: impl FnMut(&[Vec<f64>]) -> Option<Vec<f64>>,
) -> Vec<(Vec<f64>, f64)> {
    let d = start.len();
    let log = RefCell::new(Vec::new());
    let search = Search {
        cost: RefCell::new(&mut cost),
        seen,
        log: &log,
        cache: RefCell::new(BTreeMap::new()),
        max_evals,
        done: Cell::new(false),
    };
    match optimiser {
        Optimiser::NelderMead => {
            // The first simplex: the start and a quarter step along each
            // axis (back inside when the step would leave the cube), flown
            // together; Nelder-Mead then finds them in the cache.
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
            // A budget smaller than the simplex ends the search here
            // (argmin's Nelder-Mead would evaluate the vertices past it).
            if search.bulk_cost(&simplex).is_err() || search.done.get() {
                return log.into_inner();
            }
            let Ok(solver) = NelderMead::new(simplex).with_sd_tolerance(1e-9) else {
                return log.into_inner();
            };
            // Each iteration evaluates one to d + 2 points; the budget is
            // counted in distinct points by the search itself.
            let iters = (4 * max_evals) as u64;
            // The run ends at the budget with a `Stop` error: not a failure.
            let _ = Executor::new(search, solver)
                .configure(|st| st.max_iters(iters))
                .run();
        }
        Optimiser::ParticleSwarm { particles } => {
            // The first generation: the start and particles drawn
            // uniformly in the cube, with velocities uniform in [-1, 1]^d
            // as argmin draws them (Xoshiro256++, portable).
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let (zero, one, minus) = (vec![0.0; d], vec![1.0; d], vec![-1.0; d]);
            let mut positions = vec![start.to_vec()];
            for _ in 1..particles {
                positions.push(Vec::<f64>::rand_from_range(&zero, &one, &mut rng));
            }
            let velocities: Vec<Vec<f64>> = (0..particles)
                .map(|_| Vec::<f64>::rand_from_range(&minus, &one, &mut rng))
                .collect();
            let Ok(costs) = search.bulk_cost(&positions) else {
                return log.into_inner();
            };
            let swarm: Vec<Particle<Vec<f64>, f64>> = positions
                .into_iter()
                .zip(costs)
                .zip(velocities)
                .map(|((p, c), v)| Particle::new(p, c, v))
                .collect();
            let solver = ParticleSwarm::new((zero, one), particles).with_rng_generator(rng);
            // Generations until the budget is spent (a generation's points
            // seen before cost nothing; the last may be cut short, its
            // points past the budget then cost `OUTSIDE`), at most four
            // times the budget's worth.
            let generations = (4 * max_evals).div_ceil(particles) as u64;
            let _ = Executor::new(search, solver)
                .configure(|st| st.population(swarm).max_iters(generations))
                .run();
        }
    }
    log.into_inner()
}
