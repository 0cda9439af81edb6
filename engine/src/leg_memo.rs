//! Flown leg lengths around the no-fly zones, remembered for the episode.
//!
//! Customers, chargers and the warehouse never move, and a drone decides where it stands
//! (at a customer it just served, at the warehouse), so the shield, the learned layer, the
//! planners and the prompts ask for the same legs again and again. Without zones a leg is a
//! straight line and costs nothing to recompute; around zones each one is a visibility
//! search. [`LegMemo`] keeps, per episode, what those searches found:
//!
//! - per point, the zone corners visible from it ([`ObstaclePaths::visible_from`], the
//!   `O(V · zones)` part of every query through it);
//! - per ordered pair of points, the flown length (or that none exists).
//!
//! Both are filled lazily, on first use, so nothing is paid for legs never asked about and a
//! world of 100,000 customers never builds its full matrix. Each table has a size cap; past
//! it, answers are computed without being kept. A kept answer is the very number a fresh
//! search returns (the searches are pure functions of the two points), so the memo changes
//! no result and no decision; `tests` check this on random points.
//!
//! Keys are the points' bit patterns, so only points that are bit for bit equal share an
//! entry. Lookups use an `FxHashMap`, whose order is never observed.

use crate::geometry::Point;
use crate::routing::{MatrixCosts, ObstaclePaths};
use rustc_hash::FxHashMap;
use std::sync::{Arc, Mutex};

/// Most points whose visible corners are kept.
pub const MAX_POINTS: usize = 50_000;
/// Most ordered pairs whose length is kept.
pub const MAX_PAIRS: usize = 1_000_000;
/// [`LegMemo::matrix`] searches the new pairs one by one when there are at most this many
/// per point (one new row, a few new points), and builds the whole matrix otherwise.
pub const FEW_MISSING: usize = 2;

type PointKey = (u64, u64);

fn key(p: &Point) -> PointKey {
    (p.x.to_bits(), p.y.to_bits())
}

/// Whether a matrix over `n` points is cheaper from the pair table than computed afresh
/// (through the remembered visible corners, without the pair table). A lookup in a large
/// table misses the cache (about 100 ns); the one-pass matrix costs per pair a clearance test
/// against every zone and a minimum over the visible corners, plus each point's sweep over the
/// corner table. Measured on `shield_scale`: with 2 zones (64 corners) and 400-stop plans the
/// pair table was 1.6 times slower than computing; with 12 zones (216 corners) and 512 stops
/// several times faster. Either way every entry is the same number.
fn pairs_pay(paths: &ObstaclePaths, n: usize) -> bool {
    if n <= SMALL_MATRIX {
        return true;
    }
    let corners = paths.graph().node_count() as f64;
    let zones = paths.zones().len() as f64;
    let per_pair_ns = 4.0 * zones + corners / 2.0 + corners * corners / n as f64;
    per_pair_ns > 100.0
}

/// Matrices of at most this many points always use the pair table (a decision's tour).
pub const SMALL_MATRIX: usize = 64;

/// What the memo holds and how often it answered, for the scale report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MemoStats {
    /// Points whose visible corners are kept.
    pub points: usize,
    /// Zone corners kept over all those points.
    pub corners_kept: usize,
    /// Ordered pairs whose length is kept.
    pub pairs: usize,
    /// Leg queries answered from the pair table.
    pub hits: u64,
    /// Leg queries that ran a search.
    pub misses: u64,
}

impl MemoStats {
    /// Approximate heap bytes of the tables (entries and hash-table slack), bytes.
    pub fn approx_bytes(&self) -> usize {
        // A hashbrown slot is its entry plus one control byte; tables run at most 7/8 full.
        let pair_slot = std::mem::size_of::<((PointKey, PointKey), Option<f64>)>() + 1;
        let point_slot = std::mem::size_of::<(PointKey, Arc<[(usize, f64)]>)>() + 1;
        let corner = std::mem::size_of::<(usize, f64)>();
        (self.pairs * pair_slot + self.points * point_slot) * 8 / 7
            + self.corners_kept * corner
            + self.points * 2 * std::mem::size_of::<usize>()
    }
}

#[derive(Default)]
struct Tables {
    seen: FxHashMap<PointKey, Arc<[(usize, f64)]>>,
    legs: FxHashMap<(PointKey, PointKey), Option<f64>>,
    stats: MemoStats,
}

impl Tables {
    fn seen(&mut self, paths: &ObstaclePaths, p: &Point) -> Arc<[(usize, f64)]> {
        if let Some(v) = self.seen.get(&key(p)) {
            return v.clone();
        }
        let v: Arc<[(usize, f64)]> = paths.visible_from(p).into();
        if self.seen.len() < MAX_POINTS {
            self.stats.points += 1;
            self.stats.corners_kept += v.len();
            self.seen.insert(key(p), v.clone());
        }
        v
    }

    /// Searches the leg from `a` to `b` through the remembered corners and keeps the answer.
    fn search(&mut self, paths: &ObstaclePaths, a: &Point, b: &Point) -> Option<f64> {
        let length = paths.length_seen_m(a, b, |p| self.seen(paths, p)).ok();
        self.keep(a, b, length);
        length
    }

    fn keep(&mut self, a: &Point, b: &Point, length: Option<f64>) {
        if self.legs.len() < MAX_PAIRS && self.legs.insert((key(a), key(b)), length).is_none() {
            self.stats.pairs += 1;
        }
    }
}

/// The per-episode tables of [`crate::world::World`]'s leg queries around zones.
#[derive(Default)]
pub struct LegMemo {
    tables: Mutex<Tables>,
}

impl LegMemo {
    /// The flown length from `a` to `b` around `paths`' zones, metres, or `None` when no path
    /// exists: [`ObstaclePaths::length_m`], remembered.
    pub fn length_m(&self, paths: &ObstaclePaths, a: &Point, b: &Point) -> Option<f64> {
        let Ok(mut t) = self.tables.lock() else {
            return paths.length_m(a, b).ok();
        };
        if let Some(&hit) = t.legs.get(&(key(a), key(b))) {
            t.stats.hits += 1;
            return hit;
        }
        t.stats.misses += 1;
        t.search(paths, a, b)
    }

    /// Flown lengths between every pair of `points`, metres, or `None` when some pair has no
    /// path: [`ObstaclePaths::distance_matrix`], from remembered pairs where they are known
    /// (large matrices over few zone corners are computed afresh instead, see `pairs_pay`).
    /// When at most [`FEW_MISSING`] of the pairs (per point) are new, as when a drone that
    /// moved asks about the same customers again, only those are searched (through the
    /// remembered visible corners); otherwise the whole matrix is built by the one-pass
    /// method. Either way each entry `(i, j)`, `i < j`, is `length_m(points[i], points[j])`.
    pub fn matrix(&self, paths: &ObstaclePaths, points: &[Point]) -> Option<MatrixCosts> {
        let Ok(mut t) = self.tables.lock() else {
            return paths.distance_matrix(points).ok();
        };
        let t = &mut *t;
        let n = points.len();
        if !pairs_pay(paths, n) {
            return paths
                .distance_matrix_seen(points, |p| t.seen(paths, p))
                .ok();
        }
        let mut cells = vec![0.0; n * n];
        let mut missing = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                match t.legs.get(&(key(&points[i]), key(&points[j]))) {
                    Some(Some(d)) => {
                        cells[i * n + j] = *d;
                        cells[j * n + i] = *d;
                    }
                    Some(None) => return None,
                    None => missing.push((i, j)),
                }
            }
        }
        if missing.is_empty() {
            t.stats.hits += 1;
            return Some(MatrixCosts::from_cells_unchecked(n, cells));
        }
        t.stats.misses += 1;
        if missing.len() <= FEW_MISSING * n {
            for (i, j) in missing {
                let d = t.search(paths, &points[i], &points[j])?;
                cells[i * n + j] = d;
                cells[j * n + i] = d;
            }
            return Some(MatrixCosts::from_cells_unchecked(n, cells));
        }
        let m = paths
            .distance_matrix_seen(points, |p| t.seen(paths, p))
            .ok()?;
        for (i, j) in missing {
            t.keep(
                &points[i],
                &points[j],
                Some(crate::routing::Costs::cost(&m, i, j)),
            );
        }
        Some(m)
    }

    /// What the tables hold now.
    pub fn stats(&self) -> MemoStats {
        self.tables.lock().map(|t| t.stats).unwrap_or_default()
    }
}

impl Clone for LegMemo {
    /// An empty memo: a copy of a world starts without its answers (they would be the same).
    fn clone(&self) -> Self {
        LegMemo::default()
    }
}

impl std::fmt::Debug for LegMemo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LegMemo")
            .field("stats", &self.stats())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Polygon, Zone, point};
    use proptest::prelude::*;

    fn zones() -> Vec<Zone> {
        vec![
            Zone::Circle {
                center: point(200.0, 150.0),
                radius_m: 90.0,
            },
            Zone::Polygon(Polygon {
                vertices: vec![
                    point(-300.0, -300.0),
                    point(-150.0, -300.0),
                    point(-150.0, -100.0),
                    point(-300.0, -100.0),
                ],
            }),
        ]
    }

    /// Matrices above [`SMALL_MATRIX`] points (computed afresh when the pair table does not
    /// pay) give the fresh matrix too, bit for bit, with few zones and with many.
    #[test]
    fn large_matrices_equal_fresh_ones() {
        use rand::RngExt;
        let mut rng = crate::rng::stream(5, "leg_memo_test", 0);
        let points: Vec<Point> = (0..SMALL_MATRIX * 2)
            .map(|_| {
                point(
                    rng.random::<f64>() * 1000.0 - 500.0,
                    rng.random::<f64>() * 1000.0 - 500.0,
                )
            })
            .collect();
        let many: Vec<Zone> = (0..12)
            .map(|i| Zone::Circle {
                center: point(-450.0 + 80.0 * i as f64, 40.0 * (i % 3) as f64),
                radius_m: 25.0,
            })
            .collect();
        for zs in [zones(), many] {
            let paths = ObstaclePaths::new(&zs);
            let points: Vec<Point> = points
                .iter()
                .copied()
                .filter(|p| paths.inside_zone(p).is_none())
                .collect();
            assert!(points.len() > SMALL_MATRIX);
            let memo = LegMemo::default();
            let fresh = paths.distance_matrix(&points).ok();
            assert!(fresh.is_some(), "every point is reachable");
            for _ in 0..2 {
                let kept = memo.matrix(&paths, &points);
                assert_eq!(fresh.is_some(), kept.is_some());
                if let (Some(f), Some(k)) = (&fresh, kept) {
                    let bits =
                        |m: &MatrixCosts| m.cells().iter().map(|c| c.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(f), bits(&k));
                }
            }
        }
    }

    proptest! {
        /// Every remembered answer, asked again in any order and mixed with matrices, is the
        /// fresh search's, bit for bit.
        #[test]
        fn remembered_legs_equal_fresh_searches(
            coords in prop::collection::vec((-500.0f64..500.0, -500.0f64..500.0), 2..12),
            repeats in 1usize..3,
            extra in (-500.0f64..500.0, -500.0f64..500.0),
        ) {
            let paths = ObstaclePaths::new(&zones());
            let memo = LegMemo::default();
            let points: Vec<Point> = coords.iter().map(|&(x, y)| point(x, y)).collect();
            for _ in 0..repeats {
                for a in &points {
                    for b in &points {
                        let fresh = paths.length_m(a, b).ok();
                        let kept = memo.length_m(&paths, a, b);
                        prop_assert_eq!(fresh.map(f64::to_bits), kept.map(f64::to_bits));
                    }
                }
                let fresh = paths.distance_matrix(&points).ok();
                let kept = memo.matrix(&paths, &points);
                prop_assert_eq!(fresh.is_some(), kept.is_some());
                if let (Some(f), Some(k)) = (fresh, kept) {
                    for i in 0..points.len() {
                        for j in 0..points.len() {
                            prop_assert_eq!(
                                crate::routing::Costs::cost(&f, i, j).to_bits(),
                                crate::routing::Costs::cost(&k, i, j).to_bits()
                            );
                        }
                    }
                }
            }
            // One new point: its pairs are searched one by one, the rest remembered.
            let mut more = points.clone();
            more.push(point(extra.0, extra.1));
            let fresh = paths.distance_matrix(&more).ok();
            let kept = memo.matrix(&paths, &more);
            prop_assert_eq!(fresh.is_some(), kept.is_some());
            if let (Some(f), Some(k)) = (fresh, kept) {
                prop_assert_eq!(
                    f.cells().iter().map(|c| c.to_bits()).collect::<Vec<_>>(),
                    k.cells().iter().map(|c| c.to_bits()).collect::<Vec<_>>()
                );
            }
            let (st, n) = (memo.stats(), more.len() as u64);
            // The second pass asks only pairs already kept.
            prop_assert!(repeats < 2 || st.hits >= (n - 1) * (n - 1));
            prop_assert!(st.pairs as u64 <= n * n && st.points as u64 <= n);
        }
    }
}
