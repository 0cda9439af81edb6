//! Nearest-order queries: a static 2-d tree per sector over its customers, with a live subset.
//!
//! Each sector's tree is built once, over every customer in the sector whatever its status.
//! The simulator switches a customer *live* when its order can be claimed (waiting, not
//! claimed) and off again when it is claimed or served, so the live points of sector `s` are
//! exactly those counted by `SectorCounts::unclaimed`. Every node keeps its bounding box and
//! the number of live points below it; a query skips empty subtrees and those whose box is
//! farther than the best point found so far.
//!
//! *Invariant:* a query returns exactly what a linear scan over the live points would: the
//! smallest `(metric, id)` pair, compared with [`f64::total_cmp`] and then by id. The layout
//! of the tree never shows through, so results do not depend on how it was built.

use crate::geometry::{Point, distance, point};
use crate::ids::{CustomerId, SectorId};
use crate::world::Customer;

/// Most points in a leaf.
const LEAF: usize = 8;

/// One point of a tree.
#[derive(Clone, Copy, Debug)]
struct Entry {
    at: Point,
    id: CustomerId,
    live: bool,
}

/// A node: its bounding box and live count. Children of node `k` are `2k + 1` and `2k + 2`;
/// its range of entries is passed down from the root (halved at each level).
#[derive(Clone, Copy, Debug)]
struct Node {
    min: Point,
    max: Point,
    live: u32,
}

/// The tree of one sector.
#[derive(Clone, Debug, Default)]
struct Tree {
    entries: Vec<Entry>,
    nodes: Vec<Node>,
}

/// Where a customer sits: its sector's tree, its entry and its leaf node.
#[derive(Clone, Copy, Debug)]
struct Place {
    sector: u32,
    entry: u32,
    leaf: u32,
}

/// The live (claimable) customers of every sector, for nearest-point queries.
#[derive(Clone, Debug)]
pub(crate) struct ClaimableIndex {
    trees: Vec<Tree>,
    /// Indexed by customer id; `None` for customers outside every sector.
    places: Vec<Option<Place>>,
}

impl ClaimableIndex {
    /// An index over `customers` (none live yet), with `sectors` sectors.
    pub(crate) fn new(customers: &[Customer], sectors: usize) -> ClaimableIndex {
        let mut trees = vec![Tree::default(); sectors];
        for c in customers {
            if let Some(s) = c.sector {
                trees[s.index()].entries.push(Entry {
                    at: c.position,
                    id: c.id,
                    live: false,
                });
            }
        }
        let mut places = vec![None; customers.len()];
        for (s, tree) in trees.iter_mut().enumerate() {
            let n = tree.entries.len();
            if n > 0 {
                tree.build(0, 0, n);
                tree.place_leaves(s as u32, 0, 0, n, &mut places);
            }
        }
        ClaimableIndex { trees, places }
    }

    /// Makes customer `c` live (claimable) or not. Customers outside every sector are ignored.
    pub(crate) fn set_live(&mut self, c: CustomerId, live: bool) {
        let Some(place) = self.places.get(c.index()).copied().flatten() else {
            return;
        };
        let tree = &mut self.trees[place.sector as usize];
        let entry = &mut tree.entries[place.entry as usize];
        if entry.live == live {
            return;
        }
        entry.live = live;
        let mut k = place.leaf as usize;
        loop {
            let node = &mut tree.nodes[k];
            if live {
                node.live += 1;
            } else {
                node.live -= 1;
            }
            if k == 0 {
                break;
            }
            k = (k - 1) / 2;
        }
    }

    /// Whether customer `c` is live.
    pub(crate) fn is_live(&self, c: CustomerId) -> bool {
        self.places
            .get(c.index())
            .copied()
            .flatten()
            .is_some_and(|p| self.trees[p.sector as usize].entries[p.entry as usize].live)
    }

    /// Number of live customers in `sector`.
    pub(crate) fn live_count(&self, sector: SectorId) -> u32 {
        self.trees
            .get(sector.index())
            .and_then(|t| t.nodes.first())
            .map_or(0, |n| n.live)
    }

    /// The live customer of `sector` with the smallest `(metric(position), id)`, with its
    /// metric.
    ///
    /// `bound(min, max)` must be a lower bound of `metric` over the box `[min, max]`; a
    /// subtree is skipped only when its bound is strictly greater than the best metric so far,
    /// so ties are always examined.
    pub(crate) fn nearest(
        &self,
        sector: SectorId,
        metric: impl Fn(&Point) -> f64,
        bound: impl Fn(&Point, &Point) -> f64,
    ) -> Option<(f64, CustomerId)> {
        let tree = self.trees.get(sector.index())?;
        if tree.nodes.first().is_none_or(|n| n.live == 0) {
            return None;
        }
        let mut best = None;
        tree.search(0, 0, tree.entries.len(), &metric, &bound, &mut best);
        best
    }
}

/// The point of the box `[min, max]` nearest to `q`.
pub(crate) fn clamp_to_box(q: &Point, min: &Point, max: &Point) -> Point {
    point(q.x.clamp(min.x, max.x), q.y.clamp(min.y, max.y))
}

/// A lower bound of [`distance`]`(q, p)` over every `p` in the box `[min, max]`, exact in
/// floating point: each coordinate difference to the clamped point is no larger in magnitude
/// than to any point of the box, and rounding is monotone.
pub(crate) fn box_distance(q: &Point, min: &Point, max: &Point) -> f64 {
    distance(q, &clamp_to_box(q, min, max))
}

/// Whether `(m, id)` comes before the best pair so far.
fn better(m: f64, id: CustomerId, best: &Option<(f64, CustomerId)>) -> bool {
    match best {
        None => true,
        Some((bm, bid)) => m.total_cmp(bm).then(id.cmp(bid)).is_lt(),
    }
}

impl Tree {
    /// Arranges `entries[lo..hi]` under node `k` and fills in its box (live counts start at 0).
    fn build(&mut self, k: usize, lo: usize, hi: usize) {
        if self.nodes.len() <= k {
            self.nodes.resize(
                k + 1,
                Node {
                    min: Point::origin(),
                    max: Point::origin(),
                    live: 0,
                },
            );
        }
        let slice = &mut self.entries[lo..hi];
        let (mut min, mut max) = (slice[0].at, slice[0].at);
        for e in slice.iter() {
            min = point(min.x.min(e.at.x), min.y.min(e.at.y));
            max = point(max.x.max(e.at.x), max.y.max(e.at.y));
        }
        self.nodes[k] = Node { min, max, live: 0 };
        if hi - lo <= LEAF {
            return;
        }
        let mid = (lo + hi) / 2;
        let by_x = max.x - min.x >= max.y - min.y;
        slice.select_nth_unstable_by(mid - lo, |a, b| {
            let (ka, kb) = if by_x {
                (a.at.x, b.at.x)
            } else {
                (a.at.y, b.at.y)
            };
            ka.total_cmp(&kb).then(a.id.cmp(&b.id))
        });
        self.build(2 * k + 1, lo, mid);
        self.build(2 * k + 2, mid, hi);
    }

    /// Records the entry and leaf of every customer under node `k`.
    fn place_leaves(
        &self,
        sector: u32,
        k: usize,
        lo: usize,
        hi: usize,
        places: &mut [Option<Place>],
    ) {
        if hi - lo <= LEAF {
            for (i, e) in self.entries[lo..hi].iter().enumerate() {
                places[e.id.index()] = Some(Place {
                    sector,
                    entry: (lo + i) as u32,
                    leaf: k as u32,
                });
            }
            return;
        }
        let mid = (lo + hi) / 2;
        self.place_leaves(sector, 2 * k + 1, lo, mid, places);
        self.place_leaves(sector, 2 * k + 2, mid, hi, places);
    }

    /// Branch and bound below node `k` (entries `lo..hi`), which has live points.
    fn search(
        &self,
        k: usize,
        lo: usize,
        hi: usize,
        metric: &impl Fn(&Point) -> f64,
        bound: &impl Fn(&Point, &Point) -> f64,
        best: &mut Option<(f64, CustomerId)>,
    ) {
        if hi - lo <= LEAF {
            for e in self.entries[lo..hi].iter().filter(|e| e.live) {
                let m = metric(&e.at);
                if better(m, e.id, best) {
                    *best = Some((m, e.id));
                }
            }
            return;
        }
        let mid = (lo + hi) / 2;
        let left = (2 * k + 1, lo, mid);
        let right = (2 * k + 2, mid, hi);
        let bound_of = |c: usize| {
            let node = &self.nodes[c];
            (node.live > 0).then(|| bound(&node.min, &node.max))
        };
        let (bl, br) = (bound_of(left.0), bound_of(right.0));
        // The child with the smaller bound first (the left one on a tie or alone).
        let order = match (bl, br) {
            (Some(a), Some(b)) if b < a => [(br, right), (bl, left)],
            _ => [(bl, left), (br, right)],
        };
        for (b, (c, l, h)) in order {
            let Some(b) = b else { continue };
            if best.is_some_and(|(bm, _)| b > bm) {
                continue;
            }
            self.search(c, l, h, metric, bound, best);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{self, unit_f64};
    use crate::time::SimTime;
    use crate::world::CustomerStatus;

    fn customers(n: usize, grid: bool, seed: u64) -> Vec<Customer> {
        let mut r = rng::stream(seed, "spatial_test", 0);
        (0..n)
            .map(|i| {
                // On a coarse grid, many points coincide and many distances tie.
                let (x, y) = if grid {
                    (
                        (unit_f64(&mut r) * 6.0).floor() * 10.0,
                        (unit_f64(&mut r) * 6.0).floor() * 10.0,
                    )
                } else {
                    (unit_f64(&mut r) * 100.0, unit_f64(&mut r) * 100.0 - 50.0)
                };
                Customer {
                    id: CustomerId(i as u32),
                    position: point(x, y),
                    sector: (i % 7 != 3).then_some(SectorId((i % 2) as u32)),
                    arrival: SimTime::ZERO,
                    label: None,
                    status: CustomerStatus::Waiting,
                    claimed_by: None,
                }
            })
            .collect()
    }

    fn scan(
        cs: &[Customer],
        live: &[bool],
        s: SectorId,
        metric: impl Fn(&Point) -> f64,
    ) -> Option<(f64, CustomerId)> {
        cs.iter()
            .filter(|c| live[c.id.index()] && c.sector == Some(s))
            .map(|c| (metric(&c.position), c.id))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
    }

    #[test]
    fn nearest_matches_a_linear_scan() {
        for (n, grid) in [
            (0, false),
            (1, false),
            (9, true),
            (300, false),
            (2000, true),
        ] {
            let cs = customers(n, grid, n as u64);
            let mut index = ClaimableIndex::new(&cs, 2);
            let mut live = vec![false; n];
            let mut r = rng::stream(7, "spatial_test", 1);
            for step in 0..600 {
                if n > 0 {
                    let c = (unit_f64(&mut r) * n as f64) as usize;
                    let on = unit_f64(&mut r) < 0.6;
                    index.set_live(CustomerId(c as u32), on);
                    live[c] = on && cs[c].sector.is_some();
                }
                let q = point(
                    unit_f64(&mut r) * 140.0 - 20.0,
                    unit_f64(&mut r) * 140.0 - 70.0,
                );
                for s in [SectorId(0), SectorId(1), SectorId(5)] {
                    let expect = scan(&cs, &live, s, |p| distance(&q, p));
                    let got = index.nearest(s, |p| distance(&q, p), |a, b| box_distance(&q, a, b));
                    assert_eq!(got, expect, "n {n} step {step} sector {s}");
                    let live_n = live
                        .iter()
                        .zip(&cs)
                        .filter(|(l, c)| **l && c.sector == Some(s))
                        .count();
                    assert_eq!(index.live_count(s) as usize, live_n);
                }
            }
        }
    }

    #[test]
    fn box_distance_is_a_lower_bound() {
        let mut r = rng::stream(3, "spatial_test", 2);
        for _ in 0..10_000 {
            let mut v = || unit_f64(&mut r) * 2e3 - 1e3;
            let (q, a, b) = (point(v(), v()), point(v(), v()), point(v(), v()));
            let (min, max) = (
                point(a.x.min(b.x), a.y.min(b.y)),
                point(a.x.max(b.x), a.y.max(b.y)),
            );
            let p = point(v().clamp(min.x, max.x), v().clamp(min.y, max.y));
            assert!(box_distance(&q, &min, &max) <= distance(&q, &p));
        }
    }
}
