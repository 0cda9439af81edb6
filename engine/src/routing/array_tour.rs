//! The array tour used by local search: the order plus each node's position.
//!
//! A 2-opt move reverses one side of the cycle; reversing whichever side is shorter keeps a move
//! at most `n / 2` swaps. Every change to the array is a reversal of a position range, so a
//! journal of ranges is enough to undo a rejected kick.

/// A cyclic tour as an array of nodes and the inverse (position) array.
#[derive(Clone, Debug)]
pub(crate) struct ArrayTour {
    pub(crate) order: Vec<u32>,
    pub(crate) pos: Vec<u32>,
    /// Reversals applied since the journal was switched on, as (first position, length).
    journal: Option<Vec<(u32, u32)>>,
}

impl ArrayTour {
    pub(crate) fn new(order: &[usize]) -> ArrayTour {
        let mut pos = vec![0u32; order.len()];
        for (i, &c) in order.iter().enumerate() {
            pos[c] = i as u32;
        }
        ArrayTour {
            order: order.iter().map(|&c| c as u32).collect(),
            pos,
            journal: None,
        }
    }

    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.order.len()
    }

    #[inline]
    pub(crate) fn next(&self, c: usize) -> usize {
        let p = self.pos[c] as usize + 1;
        if p == self.order.len() {
            self.order[0] as usize
        } else {
            self.order[p] as usize
        }
    }

    #[inline]
    pub(crate) fn prev(&self, c: usize) -> usize {
        let p = self.pos[c] as usize;
        if p == 0 {
            self.order[self.order.len() - 1] as usize
        } else {
            self.order[p - 1] as usize
        }
    }

    #[inline]
    pub(crate) fn pos_of(&self, c: usize) -> usize {
        self.pos[c] as usize
    }

    #[inline]
    pub(crate) fn at(&self, p: usize) -> usize {
        self.order[p] as usize
    }

    /// Starts recording reversals (clearing any earlier record).
    pub(crate) fn start_journal(&mut self) {
        match &mut self.journal {
            Some(j) => j.clear(),
            None => self.journal = Some(Vec::new()),
        }
    }

    /// Undoes every reversal recorded since [`ArrayTour::start_journal`], newest first.
    pub(crate) fn undo_journal(&mut self) {
        if let Some(mut j) = self.journal.take() {
            while let Some((first, len)) = j.pop() {
                self.raw_reverse(first as usize, len as usize);
            }
            j.clear();
            self.journal = Some(j);
        }
    }

    /// Reverses `len` positions starting at `first`, wrapping around the end.
    pub(crate) fn reverse_range(&mut self, first: usize, len: usize) {
        if len < 2 {
            return;
        }
        if let Some(j) = &mut self.journal {
            j.push((first as u32, len as u32));
        }
        self.raw_reverse(first, len);
    }

    fn raw_reverse(&mut self, first: usize, len: usize) {
        let n = self.order.len();
        let mut i = first;
        let mut j = first + len - 1;
        if j >= n {
            j -= n;
        }
        for _ in 0..len / 2 {
            let (a, b) = (self.order[i], self.order[j]);
            self.order[i] = b;
            self.order[j] = a;
            self.pos[b as usize] = i as u32;
            self.pos[a as usize] = j as u32;
            i += 1;
            if i == n {
                i = 0;
            }
            j = if j == 0 { n - 1 } else { j - 1 };
        }
    }

    /// Reverses the path from position `i` forward to position `j` (inclusive), or the rest of
    /// the cycle when that is shorter; both give the same cyclic tour.
    #[inline]
    pub(crate) fn reverse_path(&mut self, i: usize, j: usize) {
        let n = self.order.len();
        let len = if j >= i { j - i + 1 } else { j + n - i + 1 };
        if 2 * len <= n {
            self.reverse_range(i, len);
        } else if len < n {
            let first = if j + 1 == n { 0 } else { j + 1 };
            self.reverse_range(first, n - len);
        }
    }

    /// The 2-opt exchange: removes edges `(a, b)` and `(c, d)`, adds `(a, c)` and `(b, d)`.
    ///
    /// Both removed edges must run the same way round the cycle: `b = next(a)` and
    /// `d = next(c)`, or `b = prev(a)` and `d = prev(c)`.
    #[inline]
    pub(crate) fn exchange(&mut self, a: usize, b: usize, c: usize, d: usize) {
        if self.next(a) == b {
            debug_assert_eq!(self.next(c), d);
            self.reverse_path(self.pos_of(b), self.pos_of(c));
        } else {
            debug_assert_eq!(self.prev(a), b);
            debug_assert_eq!(self.prev(c), d);
            self.reverse_path(self.pos_of(c), self.pos_of(b));
        }
    }

    /// The order as `usize`s, rotated so that node `first` comes first.
    pub(crate) fn to_order_from(&self, first: usize) -> Vec<usize> {
        let n = self.order.len();
        if n == 0 {
            return Vec::new();
        }
        let p = self.pos[first] as usize;
        (0..n).map(|i| self.order[(p + i) % n] as usize).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn consistent(t: &ArrayTour) -> bool {
        t.order
            .iter()
            .enumerate()
            .all(|(i, &c)| t.pos[c as usize] as usize == i)
    }

    #[test]
    fn exchange_swaps_two_edges_either_way_round() {
        let mut t = ArrayTour::new(&[0, 1, 2, 3, 4, 5, 6, 7]);
        t.exchange(1, 2, 5, 6);
        assert!(consistent(&t));
        assert_eq!(t.to_order_from(0), vec![0, 1, 5, 4, 3, 2, 6, 7]);
        let mut t = ArrayTour::new(&[0, 1, 2, 3, 4, 5, 6, 7]);
        t.exchange(2, 1, 6, 5);
        assert!(consistent(&t));
        let o = t.to_order_from(0);
        let has = |a: usize, b: usize| {
            (0..8).any(|i| {
                let (x, y) = (o[i], o[(i + 1) % 8]);
                (x, y) == (a, b) || (y, x) == (a, b)
            })
        };
        assert!(has(2, 6) && has(1, 5) && !has(1, 2) && !has(5, 6));
    }

    #[test]
    fn journal_undoes_wrapping_reversals() {
        let start: Vec<usize> = (0..11).collect();
        let mut t = ArrayTour::new(&start);
        t.start_journal();
        t.reverse_range(9, 4);
        t.reverse_path(2, 8);
        t.exchange(3, t.next(3), 7, t.next(7));
        assert!(consistent(&t));
        t.undo_journal();
        assert!(consistent(&t));
        assert_eq!(t.to_order_from(0), start);
    }
}
