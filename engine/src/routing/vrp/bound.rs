//! A valid lower bound on any plan's length, to report how far a plan can be from the optimum.
//!
//! Two classical bounds, the larger is kept:
//! - *radial* (Haimovich and Rinnooy Kan): a trip is at least twice as long as its farthest
//!   customer is from the depot, and that distance is at least the demand-weighted mean of its
//!   customers' distances, so any plan is at least `Σ 2 c(0, i) q_i / Q` long;
//! - *spanning tree*: all trips together form a connected graph through the depot and every
//!   customer, so they are at least as long as a minimum spanning tree (Prim, `O(n²)`, computed
//!   for at most [`MST_UP_TO`] nodes).
//!
//! Both assume the triangle inequality (rounded CVRPLIB costs keep it to within the rounding).
//! Neither is tight: on `paper.scn` (100 uniform customers, capacity 4) the best plans known
//! are about 23 % above it, so a gap to the bound is an upper limit on the gap to the optimum.

use super::problem::VrpProblem;
use crate::routing::costs::Costs;

/// The largest instance whose spanning-tree bound is computed.
pub const MST_UP_TO: usize = 5_000;

/// A lower bound and its parts, in the costs' unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowerBound {
    /// The radial bound.
    pub radial: f64,
    /// The spanning-tree bound (`None` above [`MST_UP_TO`] nodes).
    pub spanning_tree: Option<f64>,
}

impl LowerBound {
    /// The bound: the larger part.
    pub fn value(&self) -> f64 {
        self.radial.max(self.spanning_tree.unwrap_or(0.0))
    }
}

/// The lower bound of a problem's servable customers.
pub fn lower_bound<C: Costs + ?Sized>(p: &VrpProblem<'_, C>) -> LowerBound {
    let n = p.costs.len();
    let nodes: Vec<usize> = std::iter::once(0)
        .chain((1..n).filter(|&c| p.servable(c)))
        .collect();
    let radial = nodes[1..]
        .iter()
        .map(|&i| 2.0 * p.costs.cost(0, i) * f64::from(p.demands[i]))
        .sum::<f64>()
        / f64::from(p.capacity);
    let spanning_tree = (nodes.len() <= MST_UP_TO).then(|| prim(p, &nodes));
    LowerBound {
        radial,
        spanning_tree,
    }
}

fn prim<C: Costs + ?Sized>(p: &VrpProblem<'_, C>, nodes: &[usize]) -> f64 {
    let m = nodes.len();
    if m < 2 {
        return 0.0;
    }
    let mut best = vec![f64::INFINITY; m];
    let mut done = vec![false; m];
    best[0] = 0.0;
    let mut total = 0.0;
    for _ in 0..m {
        let Some(k) = (0..m)
            .filter(|&k| !done[k])
            .min_by(|&a, &b| best[a].total_cmp(&best[b]).then(a.cmp(&b)))
        else {
            break;
        };
        done[k] = true;
        total += best[k];
        for j in 0..m {
            if !done[j] {
                let c = p.costs.cost(nodes[k], nodes[j]);
                if c < best[j] {
                    best[j] = c;
                }
            }
        }
    }
    total
}
