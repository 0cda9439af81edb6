//! The local-search driver: a queue of "active" nodes (don't-look bits) over an array tour.
//!
//! A node is dropped from the queue once no improving move starts from it, and queued again
//! when it becomes an endpoint of a changed edge (Bentley's don't-look bits kept as a FIFO
//! queue). The moves themselves live in [`two_opt`](super::two_opt) and
//! [`or_opt`](super::or_opt).

use super::array_tour::ArrayTour;
use super::costs::Costs;
use super::neighbours::Neighbours;
use super::tour::tour_length;
use std::collections::VecDeque;

/// Which move families a local search tries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Moves {
    pub(crate) two_opt: bool,
    pub(crate) or_opt: bool,
    pub(crate) three_opt: bool,
}

impl Moves {
    /// 2-opt and Or-opt.
    pub(crate) const OR_TWO_OPT: Moves = Moves {
        two_opt: true,
        or_opt: true,
        three_opt: false,
    };
    /// Everything: 2-opt, Or-opt and sequential 3-opt (the solvers' default).
    pub(crate) const ALL: Moves = Moves {
        two_opt: true,
        or_opt: true,
        three_opt: true,
    };
}

/// The state of one local search.
pub(crate) struct LocalSearch<'a, C: Costs + ?Sized> {
    pub(crate) costs: &'a C,
    pub(crate) nb: &'a Neighbours,
    pub(crate) tour: ArrayTour,
    queue: VecDeque<u32>,
    queued: Vec<bool>,
    /// The current tour length, kept up to date from the move gains.
    pub(crate) length: f64,
    /// Smallest gain that counts as an improvement (guards against cycling on float ties).
    pub(crate) eps: f64,
    moves: Moves,
}

impl<'a, C: Costs + ?Sized> LocalSearch<'a, C> {
    pub(crate) fn new(costs: &'a C, nb: &'a Neighbours, order: &[usize], moves: Moves) -> Self {
        let n = order.len();
        let length = tour_length(costs, order, true);
        LocalSearch {
            costs,
            nb,
            tour: ArrayTour::new(order),
            queue: VecDeque::with_capacity(n),
            queued: vec![false; n],
            length,
            eps: 1e-10 * length.abs().max(1e-300) / (n.max(1) as f64),
            moves,
        }
    }

    #[inline]
    pub(crate) fn d(&self, a: usize, b: usize) -> f64 {
        self.costs.cost(a, b)
    }

    /// Marks `c` active.
    #[inline]
    pub(crate) fn push(&mut self, c: usize) {
        if !self.queued[c] {
            self.queued[c] = true;
            self.queue.push_back(c as u32);
        }
    }

    /// Queues every node, in tour order.
    pub(crate) fn push_all(&mut self) {
        for p in 0..self.tour.len() {
            let c = self.tour.at(p);
            self.push(c);
        }
    }

    /// Applies improving moves until no active node is left.
    pub(crate) fn run(&mut self) {
        // Moves need at least five nodes to have two non-adjacent edges and a segment to move.
        if self.tour.len() < 5 {
            self.queue.clear();
            self.queued.fill(false);
            return;
        }
        while let Some(a) = self.queue.pop_front() {
            let a = a as usize;
            self.queued[a] = false;
            // Cheapest family first; 3-opt before Or-opt measured better on TSPLIB.
            let improved = (self.moves.two_opt && self.try_two_opt(a))
                || (self.moves.three_opt && self.try_three_opt(a))
                || (self.moves.or_opt && self.try_or_opt(a));
            if improved {
                // The endpoints (including `a`) were queued by the move.
                continue;
            }
        }
    }

    /// The tour as a node order starting at `first`.
    pub(crate) fn order_from(&self, first: usize) -> Vec<usize> {
        self.tour.to_order_from(first)
    }
}

/// Improves a closed tour in place with the chosen moves; returns the new length.
pub(crate) fn improve<C: Costs + ?Sized>(
    costs: &C,
    order: &mut [usize],
    k: usize,
    moves: Moves,
) -> f64 {
    let n = order.len();
    if n < 5 {
        return tour_length(costs, order, true);
    }
    let nb = costs.neighbours(k);
    let first = order[0];
    let mut ls = LocalSearch::new(costs, &nb, order, moves);
    ls.push_all();
    ls.run();
    order.copy_from_slice(&ls.order_from(first));
    tour_length(costs, order, true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::routing::costs::{EuclideanCosts, Rounding};
    use crate::routing::tour::is_permutation;

    fn random_costs(n: usize, seed: u64, rounding: Rounding) -> EuclideanCosts {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 1000.0
        };
        let xs = (0..n).map(|_| next()).collect();
        let ys = (0..n).map(|_| next()).collect();
        EuclideanCosts::new(xs, ys, rounding).unwrap()
    }

    #[test]
    fn tracked_length_matches_the_tour_for_every_move_family() {
        let families = [
            Moves {
                two_opt: true,
                or_opt: false,
                three_opt: false,
            },
            Moves {
                two_opt: false,
                or_opt: true,
                three_opt: false,
            },
            Moves {
                two_opt: false,
                or_opt: false,
                three_opt: true,
            },
            Moves::ALL,
        ];
        for (fi, moves) in families.into_iter().enumerate() {
            for seed in 0..6 {
                let n = [5, 6, 7, 9, 30, 200][seed as usize];
                let rounding = if seed % 2 == 0 {
                    Rounding::None
                } else {
                    Rounding::Nint
                };
                let c = random_costs(n, seed * 7 + fi as u64, rounding);
                let nb = c.neighbours(8);
                let start: Vec<usize> = (0..n).collect();
                let mut ls = LocalSearch::new(&c, &nb, &start, moves);
                ls.push_all();
                ls.run();
                let order = ls.order_from(0);
                assert!(is_permutation(&order, n));
                let real = tour_length(&c, &order, true);
                assert!(
                    (real - ls.length).abs() < 1e-6 * real,
                    "family {fi} n={n}: {real} vs {}",
                    ls.length
                );
                assert!(real <= tour_length(&c, &start, true) + 1e-9);
            }
        }
    }
}
