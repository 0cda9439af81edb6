//! Ordering of a selection for the `classical` policy.
//!
//! A selection is ordered as an open path from the drone to the warehouse or as a closed tour
//! from the warehouse, by `routing::solve_open` / `routing::solve_closed` over the sub-matrix of
//! the leg lengths the selection spans: exact up to [`ClassicalParams::exact_stops`] customers,
//! local search with a bounded kick count beyond.

use super::Classical;
#[cfg(doc)]
use super::ClassicalParams;
use safegpt_engine::geometry::Point;
use safegpt_engine::routing::{Costs, MatrixCosts, SolverOptions, solve_closed, solve_open};
use safegpt_engine::world::World;

impl Classical {
    /// The shortest closed tour from the warehouse (last node of `legs`) through `trip`
    /// (nodes of `legs`), as the customers in visiting order: exact for up to
    /// [`ClassicalParams::exact_stops`] customers, the local optimum beyond (no kicks: this
    /// only prices the trips of a partition, and the trip the drone takes is ordered again,
    /// with kicks, by [`Classical::order`]; kicking every trip of a 3,000-customer partition
    /// took seconds per take-off).
    pub(super) fn closed_order(&self, legs: &MatrixCosts, trip: &[usize]) -> Vec<usize> {
        if trip.len() <= 2 {
            return trip.to_vec();
        }
        let nodes: Vec<usize> = std::iter::once(legs.len() - 1)
            .chain(trip.iter().copied())
            .collect();
        let sub = SubCosts {
            legs,
            nodes: &nodes,
        };
        let options = self.solver(nodes.len(), 1, 0);
        solve_closed(&sub, &options).order()[1..]
            .iter()
            .map(|&i| nodes[i])
            .collect()
    }

    /// Solver options for `nodes` nodes: exact up to [`ClassicalParams::exact_stops`] customers
    /// plus `ends` fixed nodes, otherwise local search and `kicks_per_node` kicks per node.
    pub(super) fn solver(&self, nodes: usize, ends: usize, kicks_per_node: u64) -> SolverOptions {
        SolverOptions {
            time_limit: None,
            iterations: Some(kicks_per_node * nodes as u64),
            seed: 0,
            exact_up_to: self.params.exact_stops + ends,
            ..SolverOptions::default()
        }
    }

    /// The shortest open path from node 0 through `chosen` (nodes of `legs`) to the last node.
    pub(super) fn order(&self, legs: &MatrixCosts, chosen: &[usize]) -> Vec<usize> {
        if chosen.len() <= 1 {
            return chosen.to_vec();
        }
        let end = legs.len() - 1;
        let nodes: Vec<usize> = std::iter::once(0)
            .chain(chosen.iter().copied())
            .chain(std::iter::once(end))
            .collect();
        let sub = SubCosts {
            legs,
            nodes: &nodes,
        };
        let options = self.solver(nodes.len(), 2, self.params.kicks_per_node);
        match solve_open(&sub, 0, Some(nodes.len() - 1), &options) {
            Ok(tour) => {
                let order = tour.order();
                order[1..order.len() - 1]
                    .iter()
                    .map(|&i| nodes[i])
                    .collect()
            }
            Err(_) => chosen.to_vec(),
        }
    }
}

/// Leg lengths between `from` and `stops` one query at a time (the fallback when the stop
/// graph cannot be built), metres.
pub(super) fn leg_matrix(world: &World, from: Point, stops: &[Point]) -> MatrixCosts {
    let points: Vec<Point> = std::iter::once(from).chain(stops.iter().copied()).collect();
    let n = points.len();
    let mut cells = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            let d = world.leg_length_m(&points[i], &points[j]);
            cells[i * n + j] = d;
            cells[j * n + i] = d;
        }
    }
    MatrixCosts::new(cells).expect("finite, non-negative and symmetric by construction")
}

/// Length of the open path node 0 → `order` → last node of `legs`, metres.
pub(super) fn path_length(legs: &MatrixCosts, order: &[usize]) -> f64 {
    let end = legs.len() - 1;
    let mut at = 0;
    let mut total = 0.0;
    for &n in order.iter().chain(std::iter::once(&end)) {
        total += legs.cost(at, n);
        at = n;
    }
    total
}

/// The costs of `legs` restricted to `nodes` (node `i` here is `nodes[i]` there).
pub(super) struct SubCosts<'a> {
    pub(super) legs: &'a MatrixCosts,
    pub(super) nodes: &'a [usize],
}

impl Costs for SubCosts<'_> {
    fn len(&self) -> usize {
        self.nodes.len()
    }

    fn cost(&self, i: usize, j: usize) -> f64 {
        self.legs.cost(self.nodes[i], self.nodes[j])
    }
}
