//! Sequential 3-opt as two linked 2-opt exchanges (the depth-3 step of Lin-Kernighan).
//!
//! From `a` with tour neighbour `b`, a candidate `c` of `a` and `d` next to `c` give the 2-opt
//! exchange `(a, b), (c, d) -> (a, c), (b, d)`. When closing with `(b, d)` does not pay, the
//! search goes one level deeper without touching the array: from `d` it adds `(d, e)` for a
//! candidate `e` of `d` (while the partial gain stays positive) and closes with a second
//! exchange on the imagined tour, removing `(e, f)` and adding `(f, b)`. The neighbour `f` of
//! `e` in the imagined tour is read off the real one in `O(1)`: inside the reversed stretch
//! `b..c` the tour runs backwards. Only an improving pair of exchanges is applied.

use super::costs::Costs;
use super::local_search::LocalSearch;

/// Candidates of `d` tried at the second level (10, the default list length, measured better
/// than 5 on TSPLIB for a few percent more time).
const SECOND_LEVEL_BREADTH: usize = 10;

impl<C: Costs + ?Sized> LocalSearch<'_, C> {
    /// Tries the 3-opt moves that start at node `a`; applies the first improving one.
    pub(crate) fn try_three_opt(&mut self, a: usize) -> bool {
        let n = self.tour.len();
        let nb = self.nb;
        for forward in [true, false] {
            let step = |s: &Self, v: usize| {
                if forward {
                    s.tour.next(v)
                } else {
                    s.tour.prev(v)
                }
            };
            let back = |s: &Self, v: usize| {
                if forward {
                    s.tour.prev(v)
                } else {
                    s.tour.next(v)
                }
            };
            // Offset of v from b in the search direction.
            let offset = |s: &Self, b: usize, v: usize| {
                let (pb, pv) = (s.tour.pos_of(b), s.tour.pos_of(v));
                let raw = if forward { pv + n - pb } else { pb + n - pv };
                if raw >= n { raw - n } else { raw }
            };
            let b = step(self, a);
            let d_ab = self.d(a, b);
            for (&c, &d_ac) in nb.of(a).iter().zip(nb.costs_of(a)) {
                let g1 = d_ab - d_ac;
                if g1 <= self.eps {
                    break;
                }
                let c = c as usize;
                let d = step(self, c);
                if c == b || d == a {
                    continue;
                }
                let g1c = g1 + self.d(c, d);
                let seg_end = offset(self, b, c);
                for (&e, &d_de) in nb
                    .of(d)
                    .iter()
                    .zip(nb.costs_of(d))
                    .take(SECOND_LEVEL_BREADTH)
                {
                    let g2 = g1c - d_de;
                    if g2 <= self.eps {
                        break;
                    }
                    let e = e as usize;
                    if e == b || e == c || e == d {
                        continue;
                    }
                    // f: the node before e in the imagined tour a c .. b d ..
                    let f = if offset(self, b, e) <= seg_end {
                        step(self, e)
                    } else {
                        back(self, e)
                    };
                    if f == d {
                        continue;
                    }
                    let gain = g2 + self.d(e, f) - self.d(f, b);
                    if gain > self.eps {
                        self.tour.exchange(a, b, c, d);
                        self.tour.exchange(d, b, e, f);
                        self.length -= gain;
                        for v in [a, b, c, d, e, f] {
                            self.push(v);
                        }
                        return true;
                    }
                }
            }
        }
        false
    }
}
