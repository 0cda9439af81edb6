//! Or-opt: move a segment of one to three consecutive nodes elsewhere, either way round.
//!
//! From an active node `a`, the segments that end at `a` (going forwards or backwards) are
//! tried. Removing the segment `s1..s2` from between `p` and `x` gains
//! `g0 = cost(p, s1) + cost(s2, x) - cost(p, x)`; it is reinserted into an edge `(c, e)` next to a
//! candidate `c` of `s1` or of `s2` (gain criterion: only while `cost(s1, c) < g0`). The move is
//! three 2-opt exchanges on the array tour, done on whichever side of the cycle is shorter.

use super::costs::Costs;
use super::local_search::{LocalSearch, Moves, improve};

/// The longest segment moved, nodes.
const MAX_SEGMENT: usize = 3;

impl<C: Costs + ?Sized> LocalSearch<'_, C> {
    /// Tries the Or-opt moves of segments ending at `a`; applies the first improving one.
    pub(crate) fn try_or_opt(&mut self, a: usize) -> bool {
        let n = self.tour.len();
        for len in 1..=MAX_SEGMENT.min(n.saturating_sub(4)) {
            for forward in [true, false] {
                if len == 1 && !forward {
                    continue;
                }
                // The segment in tour order: s1 ..= s2.
                let (s1, s2) = if forward {
                    (a, self.walk(a, len - 1, true))
                } else {
                    (self.walk(a, len - 1, false), a)
                };
                if self.try_move_segment(s1, s2, len) {
                    return true;
                }
            }
        }
        false
    }

    fn walk(&self, mut c: usize, steps: usize, forward: bool) -> usize {
        for _ in 0..steps {
            c = if forward {
                self.tour.next(c)
            } else {
                self.tour.prev(c)
            };
        }
        c
    }

    /// Whether `c` lies in the segment of `len` nodes starting at position `first`.
    #[inline]
    fn in_segment(&self, c: usize, first: usize, len: usize) -> bool {
        let n = self.tour.len();
        let p = self.tour.pos_of(c);
        let off = if p >= first { p - first } else { p + n - first };
        off < len
    }

    fn try_move_segment(&mut self, s1: usize, s2: usize, len: usize) -> bool {
        let p = self.tour.prev(s1);
        let x = self.tour.next(s2);
        let g0 = self.d(p, s1) + self.d(s2, x) - self.d(p, x);
        if g0 <= self.eps {
            return false;
        }
        let first = self.tour.pos_of(s1);
        let nb = self.nb;
        // `end` is the segment end placed next to candidate `c`; `other` is the far end.
        for (end, other) in [(s1, s2), (s2, s1)] {
            for (&c, &d_end_c) in nb.of(end).iter().zip(nb.costs_of(end)) {
                if d_end_c >= g0 - self.eps {
                    break;
                }
                let c = c as usize;
                if self.in_segment(c, first, len) {
                    continue;
                }
                // Insert into (c, next c) or into (prev c, c), with `end` touching `c`.
                for after in [true, false] {
                    let e = if after {
                        self.tour.next(c)
                    } else {
                        self.tour.prev(c)
                    };
                    if self.in_segment(e, first, len) {
                        continue;
                    }
                    let add = d_end_c + self.d(other, e) - self.d(c, e);
                    let gain = g0 - add;
                    if gain > self.eps {
                        // As a forward edge (u, w): u, then the segment, then w.
                        let (u, w, u_end) = if after { (c, e, end) } else { (e, c, other) };
                        let reversed = u_end != s1;
                        self.move_segment(s1, s2, p, x, u, w, reversed);
                        self.length -= gain;
                        for v in [p, x, s1, s2, u, w] {
                            self.push(v);
                        }
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Moves the segment `s1..s2` (between `p` and `x`) into the forward edge `(u, w)`, giving
    /// `u s1..s2 w`, or `u s2..s1 w` when `reversed`.
    #[allow(clippy::too_many_arguments)]
    fn move_segment(
        &mut self,
        s1: usize,
        s2: usize,
        p: usize,
        x: usize,
        u: usize,
        w: usize,
        reversed: bool,
    ) {
        let n = self.tour.len();
        let gap = |from: usize, to: usize| {
            let (a, b) = (self.tour.pos_of(from), self.tour.pos_of(to));
            if b >= a { b - a + 1 } else { b + n - a + 1 }
        };
        // Either walk forwards from x to u, or backwards from p to w; use the shorter gap.
        if gap(x, u) <= gap(w, p) {
            // p [s1..s2] x .. u w  ->  p x .. u [s2..s1] w
            self.tour.exchange(p, s1, u, w);
            self.tour.exchange(p, u, x, s2);
        } else {
            // u w .. p [s1..s2] x  ->  u [s2..s1] w .. p x
            self.tour.exchange(x, s2, w, u);
            self.tour.exchange(x, w, p, s1);
        }
        if !reversed && s1 != s2 {
            self.tour.exchange(u, s2, s1, w);
        }
    }
}

/// Improves the closed tour `order` with Or-opt alone (segments of 1-3 nodes, candidate lists of
/// `k` nodes, don't-look bits); returns the new length. The first node stays first.
///
/// The result is never longer than the input and is always a permutation of it.
pub fn or_opt<C: Costs + ?Sized>(costs: &C, order: &mut [usize], k: usize) -> f64 {
    improve(
        costs,
        order,
        k,
        Moves {
            two_opt: false,
            or_opt: true,
            three_opt: false,
        },
    )
}

/// Improves the closed tour `order` with 2-opt and Or-opt together (the "Or-2opt" local search
/// of the solvers); returns the new length. The first node stays first.
pub fn or_two_opt<C: Costs + ?Sized>(costs: &C, order: &mut [usize], k: usize) -> f64 {
    improve(costs, order, k, Moves::OR_TWO_OPT)
}
