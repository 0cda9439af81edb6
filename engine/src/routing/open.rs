//! Open paths through the closed-tour heuristics: one extra "dummy" node.
//!
//! The dummy costs 0 to the start (and to the fixed end, if any) and a constant `big` to every
//! other node. Any closed tour through the dummy then costs `path + big` (free end) or `path`
//! (fixed end) when the dummy sits between the required endpoints, and at least `2 big` (or
//! `big`) otherwise. Local search never lengthens a tour, so starting from a tour with the dummy
//! in place and `big` above the start tour's length keeps it in place.

use super::costs::Costs;
use super::neighbours::Neighbours;

/// The inner costs plus a dummy node at index `inner.len()`.
pub(crate) struct WithDummy<'a, C: Costs + ?Sized> {
    pub(crate) inner: &'a C,
    pub(crate) start: usize,
    pub(crate) end: Option<usize>,
    pub(crate) big: f64,
}

impl<C: Costs + ?Sized> WithDummy<'_, C> {
    #[inline]
    fn dummy_cost(&self, other: usize) -> f64 {
        if other == self.start || Some(other) == self.end {
            0.0
        } else {
            self.big
        }
    }

    /// The inner candidate lists with the dummy added next to the endpoints.
    pub(crate) fn patch(&self, inner: &Neighbours) -> Neighbours {
        let mut rows = inner.rows();
        let dummy = inner.len() as u32;
        rows[self.start].insert(0, (0.0, dummy));
        let mut own = vec![(0.0, self.start as u32)];
        if let Some(e) = self.end {
            rows[e].insert(0, (0.0, dummy));
            own.push((0.0, e as u32));
        }
        rows.push(own);
        Neighbours::from_rows(rows)
    }
}

impl<C: Costs + ?Sized> Costs for WithDummy<'_, C> {
    #[inline]
    fn len(&self) -> usize {
        self.inner.len() + 1
    }

    #[inline]
    fn cost(&self, i: usize, j: usize) -> f64 {
        let dummy = self.inner.len();
        if i == dummy {
            self.dummy_cost(j)
        } else if j == dummy {
            self.dummy_cost(i)
        } else {
            self.inner.cost(i, j)
        }
    }
}
