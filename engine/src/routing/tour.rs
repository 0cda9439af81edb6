//! The solvers' answer: an order of nodes and its cost.

use super::costs::Costs;

/// A visiting order with its cost.
///
/// A closed tour returns to its first node (for [`solve_closed`](super::solve_closed) the first
/// node is always node 0, the warehouse); an open tour ends at its last node.
#[derive(Clone, Debug, PartialEq)]
pub struct Tour {
    order: Vec<usize>,
    length: f64,
    closed: bool,
}

impl Tour {
    /// A tour from an order, costed with `costs`.
    pub fn new<C: Costs + ?Sized>(costs: &C, order: Vec<usize>, closed: bool) -> Tour {
        let length = tour_length(costs, &order, closed);
        Tour {
            order,
            length,
            closed,
        }
    }

    /// The nodes in visiting order, each exactly once.
    pub fn order(&self) -> &[usize] {
        &self.order
    }

    /// The order, by value.
    pub fn into_order(self) -> Vec<usize> {
        self.order
    }

    /// The total cost, in the unit of the costs it was solved on (including the closing leg of
    /// a closed tour).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Whether the tour returns to its first node.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// The legs as `(from, to)` node pairs, including the closing leg of a closed tour.
    pub fn legs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let n = self.order.len();
        let count = if self.closed && n > 1 {
            n
        } else {
            n.saturating_sub(1)
        };
        (0..count).map(move |i| (self.order[i], self.order[(i + 1) % n]))
    }
}

/// The cost of visiting `order`, returning to the start when `closed`.
pub fn tour_length<C: Costs + ?Sized>(costs: &C, order: &[usize], closed: bool) -> f64 {
    let mut total: f64 = order.windows(2).map(|w| costs.cost(w[0], w[1])).sum();
    if closed && order.len() > 1 {
        total += costs.cost(order[order.len() - 1], order[0]);
    }
    total
}

/// Whether `order` visits each of `0..n` exactly once.
pub fn is_permutation(order: &[usize], n: usize) -> bool {
    if order.len() != n {
        return false;
    }
    let mut seen = vec![false; n];
    for &v in order {
        if v >= n || seen[v] {
            return false;
        }
        seen[v] = true;
    }
    true
}
