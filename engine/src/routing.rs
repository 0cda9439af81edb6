//! Routing: stop graphs, TSP solvers, obstacle-aware paths and trip building.
//!
//! One module serves the on-device planner, the baselines and the shield's fallback:
//!
//! - **Costs.** Solvers see nodes `0..n` and a symmetric [`Costs`]: [`EuclideanCosts`] (flat
//!   coordinate arrays, distances on the fly, optional TSPLIB rounding) or [`MatrixCosts`]
//!   (any metric, dense). A [`StopGraph`] is the petgraph view of a warehouse and its customers,
//!   with edge costs from a [`StopMetric`] (distance or cruise energy) and, when there are no-fly
//!   zones, leg lengths from [`ObstaclePaths`].
//! - **Solvers.** [`solve_closed`] and [`solve_open`] are exact up to
//!   [`SolverOptions::exact_up_to`] nodes (a fixed table for five, Held-Karp to
//!   [`MAX_EXACT_NODES`]); above that they build a greedy-edge tour, improve it with 2-opt,
//!   sequential 3-opt and Or-opt over candidate lists with don't-look bits, and optionally run
//!   an iterated local search (local double-bridge kicks) bounded by time or iterations.
//! - **Trips.** [`build_trips`] splits a drone's customers into trips within its capacity and
//!   battery reserve, each ordered exactly.
//! - **TSPLIB.** [`tsplib`] reads `EUC_2D` files, for comparing the solver with others.
//!
//! Determinism: every solver is a pure function of its input and [`SolverOptions`], except that
//! a time limit stops the iterated search after however many trials fit; with
//! `time_limit: None` and an iteration count the output is bit-for-bit reproducible.
//!
//! ```
//! use safegpt_engine::geometry::point;
//! use safegpt_engine::routing::{EuclideanCosts, SolverOptions, solve_closed};
//!
//! let stops = [point(0.0, 0.0), point(10.0, 0.0), point(0.0, 10.0), point(10.0, 10.0)];
//! let costs = EuclideanCosts::from_points(&stops).unwrap();
//! let tour = solve_closed(&costs, &SolverOptions::default());
//! assert_eq!(tour.order()[0], 0);
//! assert!((tour.length() - 40.0).abs() < 1e-9);
//! ```

mod array_tour;
mod construct;
mod costs;
mod exact;
mod ils;
mod local_search;
mod neighbours;
mod open;
mod or_opt;
mod stop_graph;
mod three_opt;
mod tour;
mod trips;
pub mod tsplib;
mod two_opt;
mod visibility;
pub mod vrp;

pub use costs::{Costs, EuclideanCosts, MatrixCosts, Rounding};
pub use exact::{MAX_EXACT_NODES, exact_closed, exact_open};
pub use neighbours::Neighbours;
pub use or_opt::{or_opt, or_two_opt};
pub use stop_graph::{Stop, StopGraph, StopMetric};
pub use tour::{Tour, is_permutation, tour_length};
pub use trips::{Trip, TripError, TripPlan, build_trips, trip_energy_j};
pub use two_opt::two_opt;
pub use visibility::{ObstaclePath, ObstaclePaths, PathError};

use local_search::{LocalSearch, Moves};
use std::time::{Duration, Instant};

/// How the solvers run. Every field has a safe default; see [`SolverOptions::default`].
#[derive(Clone, Debug, PartialEq)]
pub struct SolverOptions {
    /// Wall-clock budget for the iterated local search after the first local optimum. `None`
    /// (default): no time limit. The search runs only if this or `iterations` is set.
    pub time_limit: Option<Duration>,
    /// Most kicks of the iterated local search. `None` (default): no count limit.
    pub iterations: Option<u64>,
    /// Seed of the kick generator (`Pcg64Mcg`). Default 0.
    pub seed: u64,
    /// Instances of at most this many nodes are solved exactly (effective range 4 to
    /// [`MAX_EXACT_NODES`]: smaller values still solve up to four nodes exactly, larger ones are
    /// capped). Default 12: every trip of up to 11 packages is optimal, in well under a
    /// millisecond.
    pub exact_up_to: usize,
    /// Candidate-list length for local search, nodes (>= 1). Default 10 (Johnson and McGeoch
    /// use 8-16 for uniform points).
    pub neighbours: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            time_limit: None,
            iterations: None,
            seed: 0,
            exact_up_to: 12,
            neighbours: 10,
        }
    }
}

impl SolverOptions {
    /// Local search followed by an iterated search of `budget` wall-clock time.
    pub fn with_time_limit(budget: Duration) -> SolverOptions {
        SolverOptions {
            time_limit: Some(budget),
            ..SolverOptions::default()
        }
    }

    fn budget(&self, from: Instant) -> ils::Budget {
        ils::Budget {
            deadline: self.time_limit.map(|t| from + t),
            iterations: self.iterations,
        }
    }

    /// Instances up to this size go to the exact solver; below five nodes the local search has
    /// no moves, so those are always solved exactly.
    fn exact_limit(&self) -> usize {
        self.exact_up_to.clamp(4, MAX_EXACT_NODES)
    }
}

/// Errors of the routing module's solvers and cost builders.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RoutingError {
    /// The x and y arrays differ in length.
    #[error("coordinate arrays differ in length: {xs} x values, {ys} y values")]
    CoordinateLengths {
        /// Number of x values.
        xs: usize,
        /// Number of y values.
        ys: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("coordinate of node {index} is not finite")]
    NonFiniteCoordinate {
        /// The node.
        index: usize,
    },
    /// A matrix whose cell count is not a square.
    #[error("a cost matrix needs n * n cells, got {cells}")]
    MatrixNotSquare {
        /// Number of cells given.
        cells: usize,
    },
    /// A negative, NaN or infinite cost.
    #[error("cost from {i} to {j} is {cost}, expected a finite non-negative number")]
    BadCost {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// The value.
        cost: f64,
    },
    /// `cost(i, j) != cost(j, i)`.
    #[error("cost matrix is not symmetric at ({i}, {j})")]
    Asymmetric {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
    },
    /// More nodes than the exact solvers take.
    #[error("{nodes} nodes is too many for the exact solver (at most {max})")]
    TooLargeForExact {
        /// Nodes asked for.
        nodes: usize,
        /// The limit.
        max: usize,
    },
    /// A start or end node that does not exist, or an end equal to the start.
    #[error("bad path endpoints: start {start}, end {end:?}, {nodes} nodes")]
    BadEndpoints {
        /// The start node.
        start: usize,
        /// The end node, if fixed.
        end: Option<usize>,
        /// Number of nodes.
        nodes: usize,
    },
}

fn check_endpoints(n: usize, start: usize, end: Option<usize>) -> Result<(), RoutingError> {
    let bad = start >= n || end.is_some_and(|e| e >= n || (e == start && n > 1));
    if bad {
        return Err(RoutingError::BadEndpoints {
            start,
            end,
            nodes: n,
        });
    }
    Ok(())
}

/// The best closed tour the options allow, starting (and ending) at node 0.
///
/// Exact for up to [`SolverOptions::exact_up_to`] nodes; otherwise greedy edge, then 2-opt,
/// 3-opt and Or-opt to a local optimum, then the iterated local search while the budget lasts.
pub fn solve_closed<C: Costs + ?Sized>(costs: &C, options: &SolverOptions) -> Tour {
    let started = Instant::now();
    let n = costs.len();
    if n <= options.exact_limit() {
        return exact_closed(costs).expect("size checked against MAX_EXACT_NODES");
    }
    let nb = costs.neighbours(options.neighbours.max(1));
    let start = construct::greedy_edge(costs, &nb);
    let mut ls = LocalSearch::new(costs, &nb, &start, Moves::ALL);
    ls.push_all();
    ls.run();
    ils::iterate(&mut ls, options.budget(started), options.seed);
    Tour::new(costs, ls.order_from(0), true)
}

/// The best open path the options allow from `start`, ending at `end` if given.
///
/// Exact for small instances as in [`solve_closed`]; otherwise the closed-tour heuristics run
/// on the costs plus one dummy node that ties the path's ends together.
pub fn solve_open<C: Costs + ?Sized>(
    costs: &C,
    start: usize,
    end: Option<usize>,
    options: &SolverOptions,
) -> Result<Tour, RoutingError> {
    let started = Instant::now();
    let n = costs.len();
    check_endpoints(n, start, end)?;
    if n <= options.exact_limit() {
        return exact_open(costs, start, end);
    }
    let nb = costs.neighbours(options.neighbours.max(1));
    // A path from the greedy tour: rotate to `start`, then move `end` to the back.
    let closed = construct::greedy_edge(costs, &nb);
    let at = closed.iter().position(|&v| v == start).expect("start < n");
    let mut path: Vec<usize> = closed[at..].iter().chain(&closed[..at]).copied().collect();
    if let Some(e) = end {
        path.retain(|&v| v != e);
        path.push(e);
    }
    Ok(improve_open(
        costs,
        path,
        end,
        &nb,
        Some((started, options)),
    ))
}

/// Improves the open path `path` (a permutation of every node of `costs`, from its first node
/// to its last) by the local search of [`solve_open`] alone, without its perturbation rounds:
/// the repair after a stop is added to or removed from a solved path, far cheaper than
/// solving again. Both ends stay where they are, and the result is never longer.
pub fn repair_open<C: Costs + ?Sized>(costs: &C, path: Vec<usize>, neighbours: usize) -> Tour {
    if path.len() < 4 {
        return Tour::new(costs, path, false);
    }
    let nb = costs.neighbours(neighbours.max(1));
    let end = path.last().copied();
    improve_open(costs, path, end, &nb, None)
}

/// The local search over `path` with a dummy node tying its ends; with `ils`, the
/// perturbation rounds of `options` within its budget from `started`.
fn improve_open<C: Costs + ?Sized>(
    costs: &C,
    path: Vec<usize>,
    end: Option<usize>,
    nb: &Neighbours,
    ils: Option<(Instant, &SolverOptions)>,
) -> Tour {
    let n = costs.len();
    let start = path[0];
    let path_len = tour_length(costs, &path, false);
    let with = open::WithDummy {
        inner: costs,
        start,
        end,
        big: 2.0 * path_len + 1.0,
    };
    let nb = with.patch(nb);
    let mut order = Vec::with_capacity(n + 1);
    order.push(n);
    order.extend_from_slice(&path);
    let mut ls = LocalSearch::new(&with, &nb, &order, Moves::ALL);
    ls.push_all();
    ls.run();
    if let Some((started, options)) = ils {
        ils::iterate(&mut ls, options.budget(started), options.seed);
    }
    let mut result = ls.order_from(n);
    result.remove(0);
    if result.first() != Some(&start) {
        result.reverse();
    }
    let valid = result.first() == Some(&start) && end.is_none_or(|e| result.last() == Some(&e));
    debug_assert!(valid, "the dummy node left the path's ends");
    if !valid {
        result = path;
    }
    Tour::new(costs, result, false)
}
