//! The wrenches a set of channels can hold, as a zonotope, and how much of
//! it a box of wrenches needs (SPEC 9.2).
//!
//! With channel outputs `y_j` in `[lo_j, hi_j]`, the achievable wrenches
//! are `{B y}`: a zonotope with centre `B (lo + hi)/2` and generators
//! `B_j (hi_j - lo_j)/2`. Only the weighted axes count (an axis of weight 0
//! is one the allocation ignores). A convex polytope is the intersection
//! of its facets' half-spaces, so a box of wrenches lies inside it exactly
//! when, along every facet normal `c`, the box's support does not pass the
//! zonotope's: `|c.(mid - centre)| + sum_i |c_i| half_i <=
//! sum_j |c.g_j|`. The normals are computed once per layout (one per set
//! of `d - 1` independent generators in `d` weighted axes), so the check
//! is a few dot products: exact, and cheap enough to sweep a whole plan for
//! a hundred specified times.

use airship_model::Vec6;

use crate::{AXES, Channels};

/// Numerical floor of a generator or normal, in the units of `B`.
const EPS: f64 = 1e-9;

/// How much of the layout's reach a box of wrenches needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Need {
    /// Support of the box over support of the zonotope along the worst
    /// facet normal: at most 1 when the whole box can be allocated exactly.
    /// Infinite when the box leaves the subspace the layout spans.
    pub utilisation: f64,
    /// The weighted axis (0..6) the worst normal leans on most.
    pub axis: usize,
}

/// The reach of a set of channels ([`Channels::reach`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Reach {
    /// The weighted axes, in order.
    axes: Vec<usize>,
    /// Centre of the zonotope on the weighted axes (weights applied).
    centre: Vec<f64>,
    /// Unit facet normals, and the zonotope's half-width along each.
    facets: Vec<(Vec<f64>, f64)>,
    /// Unit normals of the directions the layout cannot act in at all
    /// (when the generators span fewer than all weighted axes).
    missing: Vec<Vec<f64>>,
    weights: [f64; 6],
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// An orthonormal basis of the span of `vs` (Gram-Schmidt, twice for
/// stability), dropping vectors within `EPS` of the span so far.
fn orthonormal(vs: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for v in vs {
        let mut w = v.clone();
        for _ in 0..2 {
            for b in &basis {
                let p = dot(&w, b);
                w.iter_mut().zip(b).for_each(|(x, y)| *x -= p * y);
            }
        }
        let n = dot(&w, &w).sqrt();
        if n > EPS * (1.0 + dot(v, v).sqrt()) {
            basis.push(w.into_iter().map(|x| x / n).collect());
        }
    }
    basis
}

/// The unit vectors of `R^d` orthogonal to every vector of `basis`
/// (an orthonormal set): the complement, by Gram-Schmidt on the axes.
fn complement(basis: &[Vec<f64>], d: usize) -> Vec<Vec<f64>> {
    let mut all = basis.to_vec();
    let k = all.len();
    for i in 0..d {
        let mut e = vec![0.0; d];
        e[i] = 1.0;
        all.push(e);
        all = orthonormal(&all);
    }
    all.split_off(k)
}

/// Every subset of `k` of `0..n`, in lexicographic order.
fn subsets(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut cur = Vec::with_capacity(k);
    fn go(start: usize, n: usize, k: usize, cur: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if cur.len() == k {
            out.push(cur.clone());
            return;
        }
        for i in start..n {
            cur.push(i);
            go(i + 1, n, k, cur, out);
            cur.pop();
        }
    }
    go(0, n, k, &mut cur, &mut out);
    out
}

impl Reach {
    /// The reach of `ch`.
    pub fn new(ch: &Channels) -> Self {
        let weights = ch.weights();
        let axes: Vec<usize> = (0..6).filter(|&a| weights[a] > 0.0).collect();
        let b = ch.wrench_map();
        let gens: Vec<Vec<f64>> = (0..ch.len())
            .map(|j| {
                let (lo, hi) = ch.range(j);
                axes.iter()
                    .map(|&a| weights[a] * b[a][j] * 0.5 * (hi - lo))
                    .collect()
            })
            .filter(|g: &Vec<f64>| dot(g, g).sqrt() > EPS)
            .collect();
        let centre: Vec<f64> = axes
            .iter()
            .map(|&a| {
                (0..ch.len())
                    .map(|j| {
                        let (lo, hi) = ch.range(j);
                        weights[a] * b[a][j] * 0.5 * (lo + hi)
                    })
                    .sum()
            })
            .collect();
        let span = orthonormal(&gens);
        let missing = complement(&span, axes.len());
        let rank = span.len();
        // Facets of the zonotope within its span: normals (in the span) to
        // each set of rank - 1 independent generators.
        let mut facets: Vec<(Vec<f64>, f64)> = Vec::new();
        if rank > 0 {
            for set in subsets(gens.len(), rank - 1) {
                let chosen: Vec<Vec<f64>> = set.iter().map(|&j| gens[j].clone()).collect();
                let sub = orthonormal(&chosen);
                if sub.len() + 1 != rank {
                    continue;
                }
                // The direction of the span orthogonal to the chosen ones.
                let mut all = sub.clone();
                all.extend(span.iter().cloned());
                let c = orthonormal(&all).swap_remove(rank - 1);
                let half: f64 = gens.iter().map(|g| dot(&c, g).abs()).sum();
                let dup = facets
                    .iter()
                    .any(|(f, _)| (dot(f, &c).abs() - 1.0).abs() < 1e-9);
                if !dup {
                    facets.push((c, half));
                }
            }
        }
        Reach {
            axes,
            centre,
            facets,
            missing,
            weights,
        }
    }

    /// The directions of weighted wrench the layout cannot produce at all
    /// (unit vectors over the six axes, zero on unweighted ones): empty
    /// when its thrusters span every weighted axis. A demand with a
    /// component along one is out of reach whatever its size.
    pub fn missing(&self) -> Vec<Vec6> {
        self.missing
            .iter()
            .map(|c| {
                let mut d = [0.0; 6];
                for (k, &a) in self.axes.iter().enumerate() {
                    d[a] = c[k];
                }
                d
            })
            .collect()
    }

    /// The axes the layout acts on (weight > 0), `X Y Z K M N` names.
    pub fn axes(&self) -> Vec<&'static str> {
        self.axes.iter().map(|&a| AXES[a]).collect()
    }

    /// How much of the reach the box `mid ± half` (per axis, N and N·m;
    /// `half >= 0`) needs.
    pub fn need(&self, mid: &Vec6, half: &Vec6) -> Need {
        let m: Vec<f64> = self
            .axes
            .iter()
            .enumerate()
            .map(|(k, &a)| self.weights[a] * mid[a] - self.centre[k])
            .collect();
        let h: Vec<f64> = self
            .axes
            .iter()
            .map(|&a| self.weights[a] * half[a])
            .collect();
        let lean = |c: &[f64]| {
            let k = (0..c.len())
                .max_by(|&i, &j| c[i].abs().total_cmp(&c[j].abs()))
                .unwrap_or(0);
            self.axes.get(k).copied().unwrap_or(0)
        };
        let support =
            |c: &[f64]| dot(c, &m).abs() + c.iter().zip(&h).map(|(x, y)| x.abs() * y).sum::<f64>();
        for c in &self.missing {
            if support(c) > EPS * (1.0 + dot(&m, &m).sqrt()) {
                return Need {
                    utilisation: f64::INFINITY,
                    axis: lean(c),
                };
            }
        }
        let mut worst = Need {
            utilisation: 0.0,
            axis: self.axes.first().copied().unwrap_or(0),
        };
        for (c, width) in &self.facets {
            let u = support(c) / width;
            if u > worst.utilisation {
                worst = Need {
                    utilisation: u,
                    axis: lean(c),
                };
            }
        }
        worst
    }
}

impl Channels {
    /// The wrenches these channels can hold ([`Reach`]).
    pub fn reach(&self) -> Reach {
        Reach::new(self)
    }
}
