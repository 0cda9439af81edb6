//! 2-opt: replace two edges `(a, b)`, `(c, d)` by `(a, c)`, `(b, d)`, reversing the path between.
//!
//! Moves are searched from an active node `a` in both tour directions, over `a`'s candidate
//! list with the gain criterion: a candidate `c` is only worth trying while
//! `cost(a, c) < cost(a, b)`, and since the list is sorted the scan stops at the first one that
//! fails. The first improving move is applied.

use super::costs::Costs;
use super::local_search::{LocalSearch, Moves, improve};

impl<C: Costs + ?Sized> LocalSearch<'_, C> {
    /// Tries the 2-opt moves that start at node `a`; applies the first improving one.
    pub(crate) fn try_two_opt(&mut self, a: usize) -> bool {
        for forward in [true, false] {
            let b = if forward {
                self.tour.next(a)
            } else {
                self.tour.prev(a)
            };
            let d_ab = self.d(a, b);
            let nb = self.nb;
            for (&c, &d_ac) in nb.of(a).iter().zip(nb.costs_of(a)) {
                let g1 = d_ab - d_ac;
                if g1 <= self.eps {
                    break;
                }
                let c = c as usize;
                let d = if forward {
                    self.tour.next(c)
                } else {
                    self.tour.prev(c)
                };
                if c == b || d == a {
                    continue;
                }
                let gain = g1 + self.d(c, d) - self.d(b, d);
                if gain > self.eps {
                    self.tour.exchange(a, b, c, d);
                    self.length -= gain;
                    self.push(a);
                    self.push(b);
                    self.push(c);
                    self.push(d);
                    return true;
                }
            }
        }
        false
    }
}

/// Improves the closed tour `order` with 2-opt alone (candidate lists of `k` nodes, don't-look
/// bits) until no improving move is left; returns the new length. The first node stays first.
///
/// The result is never longer than the input and is always a permutation of it.
pub fn two_opt<C: Costs + ?Sized>(costs: &C, order: &mut [usize], k: usize) -> f64 {
    improve(
        costs,
        order,
        k,
        Moves {
            two_opt: true,
            or_opt: false,
            three_opt: false,
        },
    )
}
