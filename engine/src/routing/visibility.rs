//! Shortest paths around no-fly zones over a visibility graph.
//!
//! Each zone contributes candidate waypoints: a polygon its convex corners, pushed outwards by
//! a hair (`1e-6` of the zone's size) so that a path along an edge never grazes it; a circle the
//! corners of a circumscribed regular polygon, whose edges are tangent to (and so never cross)
//! the true circle. Two waypoints are joined when the straight segment between them enters no
//! zone, checked against the *true* zones with [`Zone::blocks_segment`], so every leg of every
//! path is clear by construction. Shortest paths between waypoints are petgraph Dijkstra
//! searches, precomputed for all pairs; a query links its two endpoints to the waypoints they
//! see and takes the best combination; the corners of that path come from petgraph A* between
//! the two waypoints it links to.
//!
//! Approximating a circle by `m` sides lengthens the part of a detour that follows the circle by
//! at most a factor `1 / cos(π / m)` (0.48 % for the default 32 sides). Building costs about
//! `O(V² Z)` segment tests for `V` waypoints and `Z` zones, plus `V` Dijkstra searches.

use super::costs::MatrixCosts;
use crate::geometry::{Point, Zone, distance, point};
use petgraph::graph::{NodeIndex, UnGraph};
use std::f64::consts::PI;

/// Why no path could be given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    /// An endpoint lies strictly inside a zone.
    #[error("point ({x:.3}, {y:.3}) m lies inside no-fly zone {zone}")]
    EndpointInZone {
        /// x, metres.
        x: f64,
        /// y, metres.
        y: f64,
        /// Index of the zone in the list given to [`ObstaclePaths::new`].
        zone: usize,
    },
    /// The zones separate the endpoints.
    #[error("no zone-free path from ({ax:.3}, {ay:.3}) m to ({bx:.3}, {by:.3}) m")]
    Unreachable {
        /// Start x, metres.
        ax: f64,
        /// Start y, metres.
        ay: f64,
        /// End x, metres.
        bx: f64,
        /// End y, metres.
        by: f64,
    },
}

/// A zone-free polyline between two points.
#[derive(Clone, Debug, PartialEq)]
pub struct ObstaclePath {
    /// The corners, from start to end inclusive; consecutive points are joined by clear legs.
    pub waypoints: Vec<Point>,
    /// Total length, metres.
    pub length_m: f64,
}

/// The waypoints a shortest detour enters and leaves the visibility graph by.
struct Link {
    enter: usize,
    leave: usize,
    length_m: f64,
}

/// Axis-aligned box of a zone, for a quick rejection before the exact test.
#[derive(Clone, Copy, Debug)]
struct Aabb {
    min: Point,
    max: Point,
}

impl Aabb {
    fn misses_segment(&self, a: &Point, b: &Point) -> bool {
        a.x.max(b.x) < self.min.x
            || a.x.min(b.x) > self.max.x
            || a.y.max(b.y) < self.min.y
            || a.y.min(b.y) > self.max.y
    }
}

/// The no-fly zones of a world, prepared for shortest-path queries.
#[derive(Clone, Debug)]
pub struct ObstaclePaths {
    zones: Vec<Zone>,
    boxes: Vec<Aabb>,
    graph: UnGraph<Point, f64>,
    /// Shortest waypoint-to-waypoint distances, metres, row-major (`INFINITY`: unreachable).
    between: Vec<f64>,
}

impl ObstaclePaths {
    /// Sides of the polygon that stands in for a circular zone, by default.
    pub const DEFAULT_CIRCLE_SIDES: usize = 32;

    /// [`Self::new`], shared: the same zones give the same prepared graph, so the last few
    /// zone sets prepared in this process are kept and handed out again. Every episode of a
    /// scenario (training runs thousands) has the same zones and draws only new customers,
    /// so the graph and its all-pairs corner distances are built once per world, not per
    /// episode. The result is the one [`Self::new`] would build, whichever thread asks first.
    pub fn shared(zones: &[Zone]) -> std::sync::Arc<ObstaclePaths> {
        /// Zone sets kept; a sweep over a few maps stays within it.
        const KEPT: usize = 8;
        type Kept = Vec<(Vec<Zone>, std::sync::Arc<ObstaclePaths>)>;
        static PREPARED: std::sync::Mutex<Kept> = std::sync::Mutex::new(Vec::new());
        if let Ok(kept) = PREPARED.lock() {
            if let Some((_, p)) = kept.iter().find(|(z, _)| z.as_slice() == zones) {
                return p.clone();
            }
        }
        let prepared = std::sync::Arc::new(ObstaclePaths::new(zones));
        if let Ok(mut kept) = PREPARED.lock() {
            if !kept.iter().any(|(z, _)| z.as_slice() == zones) {
                if kept.len() == KEPT {
                    kept.remove(0);
                }
                kept.push((zones.to_vec(), prepared.clone()));
            }
        }
        prepared
    }

    /// Prepares `zones` with circles approximated by [`Self::DEFAULT_CIRCLE_SIDES`] sides.
    pub fn new(zones: &[Zone]) -> ObstaclePaths {
        Self::with_circle_sides(zones, Self::DEFAULT_CIRCLE_SIDES)
    }

    /// Prepares `zones` with circles approximated by `sides` (at least 3) sides.
    pub fn with_circle_sides(zones: &[Zone], sides: usize) -> ObstaclePaths {
        let sides = sides.max(3);
        let boxes = zones.iter().map(zone_box).collect();
        let mut me = ObstaclePaths {
            zones: zones.to_vec(),
            boxes,
            graph: UnGraph::default(),
            between: Vec::new(),
        };
        let mut corners = Vec::new();
        for z in zones {
            zone_corners(z, sides, &mut corners);
        }
        for c in corners {
            if me.inside_zone(&c).is_none() {
                me.graph.add_node(c);
            }
        }
        let v = me.graph.node_count();
        for i in 0..v {
            for j in i + 1..v {
                let (a, b) = (me.graph[NodeIndex::new(i)], me.graph[NodeIndex::new(j)]);
                if me.is_clear(&a, &b) {
                    me.graph
                        .add_edge(NodeIndex::new(i), NodeIndex::new(j), distance(&a, &b));
                }
            }
        }
        me.between = vec![f64::INFINITY; v * v];
        for i in 0..v {
            let dist =
                petgraph::algo::dijkstra(&me.graph, NodeIndex::new(i), None, |e| *e.weight());
            for (node, d) in dist {
                me.between[i * v + node.index()] = d;
            }
        }
        me
    }

    /// The zones.
    pub fn zones(&self) -> &[Zone] {
        &self.zones
    }

    /// The visibility graph over the waypoints (weights in metres).
    pub fn graph(&self) -> &UnGraph<Point, f64> {
        &self.graph
    }

    /// The index of a zone that strictly contains `p`, if any.
    pub fn inside_zone(&self, p: &Point) -> Option<usize> {
        self.zones.iter().position(|z| z.contains(p))
    }

    /// Whether the straight segment `a`-`b` enters no zone.
    pub fn is_clear(&self, a: &Point, b: &Point) -> bool {
        self.zones
            .iter()
            .zip(&self.boxes)
            .all(|(z, bx)| bx.misses_segment(a, b) || !z.blocks_segment(a, b))
    }

    fn check_endpoint(&self, p: &Point) -> Result<(), PathError> {
        match self.inside_zone(p) {
            Some(zone) => Err(PathError::EndpointInZone {
                x: p.x,
                y: p.y,
                zone,
            }),
            None => Ok(()),
        }
    }

    /// The waypoints visible from `p` (the straight segment to them enters no zone), with
    /// their distances, metres: what every query through `p` needs, so callers that ask
    /// about the same points again may keep it ([`Self::length_seen_m`]).
    pub fn visible_from(&self, p: &Point) -> Vec<(usize, f64)> {
        self.graph
            .node_indices()
            .filter_map(|n| {
                let w = self.graph[n];
                self.is_clear(p, &w).then(|| (n.index(), distance(p, &w)))
            })
            .collect()
    }

    fn unreachable(a: &Point, b: &Point) -> PathError {
        PathError::Unreachable {
            ax: a.x,
            ay: a.y,
            bx: b.x,
            by: b.y,
        }
    }

    /// The length of the shortest zone-free path from `a` to `b`, metres.
    pub fn length_m(&self, a: &Point, b: &Point) -> Result<f64, PathError> {
        Ok(self
            .best_link(a, b)?
            .map_or_else(|| distance(a, b), |l| l.length_m))
    }

    /// The shortest zone-free path from `a` to `b`, with its corners.
    ///
    /// The same search as [`Self::length_m`], then the corners between the two waypoints it
    /// links to by petgraph A* on the visibility graph (no per-query copy of the graph).
    pub fn path(&self, a: &Point, b: &Point) -> Result<ObstaclePath, PathError> {
        let Some(link) = self.best_link(a, b)? else {
            return Ok(ObstaclePath {
                waypoints: vec![*a, *b],
                length_m: distance(a, b),
            });
        };
        let mut waypoints = vec![*a];
        waypoints.extend(self.waypoint_walk(link.enter, link.leave));
        waypoints.push(*b);
        Ok(ObstaclePath {
            waypoints,
            length_m: link.length_m,
        })
    }

    /// [`Self::length_m`] with the waypoints visible from each end given
    /// ([`Self::visible_from`] of `a` and of `b`): the same result, bit for bit.
    pub fn length_seen_m(
        &self,
        a: &Point,
        b: &Point,
        seen: impl FnMut(&Point) -> std::sync::Arc<[(usize, f64)]>,
    ) -> Result<f64, PathError> {
        Ok(self
            .best_link_seen(a, b, seen)?
            .map_or_else(|| distance(a, b), |l| l.length_m))
    }

    /// How the shortest path from `a` to `b` uses the waypoints: `None` when the straight
    /// segment is clear, otherwise the first and last waypoint and the total length.
    fn best_link(&self, a: &Point, b: &Point) -> Result<Option<Link>, PathError> {
        self.best_link_seen(a, b, |p| self.visible_from(p).into())
    }

    fn best_link_seen(
        &self,
        a: &Point,
        b: &Point,
        mut seen: impl FnMut(&Point) -> std::sync::Arc<[(usize, f64)]>,
    ) -> Result<Option<Link>, PathError> {
        self.check_endpoint(a)?;
        self.check_endpoint(b)?;
        if self.is_clear(a, b) {
            return Ok(None);
        }
        let (va, vb) = (seen(a), seen(b));
        let v = self.graph.node_count();
        let mut best: Option<Link> = None;
        for &(u, du) in va.iter() {
            let row = &self.between[u * v..(u + 1) * v];
            for &(w, dw) in vb.iter() {
                let length_m = du + row[w] + dw;
                if length_m < best.as_ref().map_or(f64::INFINITY, |l| l.length_m) {
                    best = Some(Link {
                        enter: u,
                        leave: w,
                        length_m,
                    });
                }
            }
        }
        best.map(Some).ok_or_else(|| Self::unreachable(a, b))
    }

    /// The waypoints of a shortest graph path from `from` to `to`, both included (petgraph
    /// A* on the visibility graph; coincident corners of touching zones make zero-length
    /// edges, so a greedy walk over the distance table could circle between them).
    fn waypoint_walk(&self, from: usize, to: usize) -> Vec<Point> {
        let target = self.graph[NodeIndex::new(to)];
        let found = petgraph::algo::astar(
            &self.graph,
            NodeIndex::new(from),
            |n| n.index() == to,
            |e| *e.weight(),
            |n| distance(&self.graph[n], &target),
        );
        match found {
            Some((_, nodes)) => nodes.into_iter().map(|n| self.graph[n]).collect(),
            None => vec![self.graph[NodeIndex::new(from)], target],
        }
    }

    /// Shortest zone-free lengths between all pairs of `points`, metres, as a cost matrix.
    ///
    /// About `O(n V² + n² V)` for `n` points and `V` waypoints, far below `n²` separate
    /// queries.
    pub fn distance_matrix(&self, points: &[Point]) -> Result<MatrixCosts, PathError> {
        self.distance_matrix_seen(points, |p| self.visible_from(p).into())
    }

    /// [`Self::distance_matrix`] with the waypoints visible from each point given (as in
    /// [`Self::length_seen_m`]). Entry `(i, j)`, `i < j`, equals
    /// `length_m(points[i], points[j])` bit for bit (the same sums, and a floating-point
    /// minimum commutes with adding the last leg), and `(j, i)` is the same number.
    pub fn distance_matrix_seen(
        &self,
        points: &[Point],
        mut seen: impl FnMut(&Point) -> std::sync::Arc<[(usize, f64)]>,
    ) -> Result<MatrixCosts, PathError> {
        for p in points {
            self.check_endpoint(p)?;
        }
        let n = points.len();
        let v = self.graph.node_count();
        let seen: Vec<std::sync::Arc<[(usize, f64)]>> = points.iter().map(&mut seen).collect();
        let mut cells = vec![0.0; n * n];
        let mut via = vec![f64::INFINITY; v];
        for i in 0..n {
            // via[w]: shortest from point i to waypoint w through the graph.
            via.fill(f64::INFINITY);
            for &(u, du) in seen[i].iter() {
                let row = &self.between[u * v..(u + 1) * v];
                for (w, slot) in via.iter_mut().enumerate() {
                    *slot = slot.min(du + row[w]);
                }
            }
            for j in i + 1..n {
                let d = if self.is_clear(&points[i], &points[j]) {
                    distance(&points[i], &points[j])
                } else {
                    seen[j]
                        .iter()
                        .map(|&(w, dw)| via[w] + dw)
                        .fold(f64::INFINITY, f64::min)
                };
                if !d.is_finite() {
                    return Err(Self::unreachable(&points[i], &points[j]));
                }
                cells[i * n + j] = d;
                cells[j * n + i] = d;
            }
        }
        Ok(MatrixCosts::from_fn(n, |i, j| cells[i * n + j]))
    }
}

fn zone_box(z: &Zone) -> Aabb {
    match z {
        Zone::Circle { center, radius_m } => Aabb {
            min: point(center.x - radius_m, center.y - radius_m),
            max: point(center.x + radius_m, center.y + radius_m),
        },
        Zone::Polygon(poly) => {
            let mut b = Aabb {
                min: point(f64::INFINITY, f64::INFINITY),
                max: point(f64::NEG_INFINITY, f64::NEG_INFINITY),
            };
            for v in &poly.vertices {
                b.min = point(b.min.x.min(v.x), b.min.y.min(v.y));
                b.max = point(b.max.x.max(v.x), b.max.y.max(v.y));
            }
            b
        }
    }
}

/// Candidate waypoints of one zone, appended to `out`.
fn zone_corners(z: &Zone, sides: usize, out: &mut Vec<Point>) {
    match z {
        Zone::Circle { center, radius_m } => {
            if radius_m.is_nan() || *radius_m <= 0.0 || !radius_m.is_finite() {
                return;
            }
            let margin = 1e-6 * radius_m.max(1.0);
            let r = (radius_m + margin) / (PI / sides as f64).cos();
            for k in 0..sides {
                let t = 2.0 * PI * k as f64 / sides as f64;
                out.push(point(center.x + r * t.cos(), center.y + r * t.sin()));
            }
        }
        Zone::Polygon(poly) => {
            let v = &poly.vertices;
            let n = v.len();
            if n < 3 {
                return;
            }
            let ccw = poly.signed_area_m2() > 0.0;
            let b = zone_box(z);
            let margin = 1e-6 * (b.max.x - b.min.x).max(b.max.y - b.min.y).max(1.0);
            for i in 0..n {
                let (u, p, w) = (v[(i + n - 1) % n], v[i], v[(i + 1) % n]);
                let (e1, e2) = (p - u, w - p);
                if e1.norm() == 0.0 || e2.norm() == 0.0 {
                    continue;
                }
                let turn = e1.x * e2.y - e1.y * e2.x;
                let convex = if ccw { turn > 0.0 } else { turn < 0.0 };
                if !convex {
                    continue;
                }
                // Outward normals of the two edges (right of travel when counter-clockwise).
                let (e1, e2) = (e1.normalize(), e2.normalize());
                let sign = if ccw { 1.0 } else { -1.0 };
                let n1 = point(e1.y * sign, -e1.x * sign);
                let n2 = point(e2.y * sign, -e2.x * sign);
                let bis = (n1.coords + n2.coords).normalize();
                let cos_half = bis.dot(&n1.coords).max(1e-3);
                out.push(p + bis * (margin / cos_half));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Polygon;

    #[test]
    fn detour_around_a_circle_is_close_to_the_true_geodesic() {
        let z = Zone::Circle {
            center: point(0.0, 0.0),
            radius_m: 10.0,
        };
        let op = ObstaclePaths::new(std::slice::from_ref(&z));
        let (a, b) = (point(-20.0, 0.0), point(20.0, 0.0));
        let p = op.path(&a, &b).unwrap();
        // Two tangents of sqrt(400 - 100) and, between their touching points, an arc of 60°.
        let truth = 2.0 * 300f64.sqrt() + (PI / 3.0) * 10.0;
        assert!(p.length_m >= truth - 1e-9, "{} < {truth}", p.length_m);
        assert!(p.length_m <= truth * 1.005, "{} vs {truth}", p.length_m);
        assert!((op.length_m(&a, &b).unwrap() - p.length_m).abs() < 1e-9);
        for w in p.waypoints.windows(2) {
            assert!(!z.blocks_segment(&w[0], &w[1]));
        }
    }

    #[test]
    fn square_detour_and_errors() {
        let sq = Zone::Polygon(Polygon {
            vertices: vec![
                point(0.0, 0.0),
                point(0.0, 10.0),
                point(10.0, 10.0),
                point(10.0, 0.0),
            ],
        });
        let op = ObstaclePaths::new(std::slice::from_ref(&sq));
        let p = op.path(&point(-5.0, 5.0), &point(15.0, 5.0)).unwrap();
        let truth = 2.0 * (25.0f64 + 25.0).sqrt() + 10.0;
        assert!((p.length_m - truth).abs() < 1e-4, "{}", p.length_m);
        assert!(matches!(
            op.path(&point(5.0, 5.0), &point(15.0, 5.0)),
            Err(PathError::EndpointInZone { zone: 0, .. })
        ));
        // A point walled in by a ring of zones is unreachable.
        let ring: Vec<Zone> = (0..4)
            .map(|k| {
                let (x0, y0, x1, y1) = [
                    (-10.0, -10.0, 10.0, -8.0),
                    (8.0, -10.0, 10.0, 10.0),
                    (-10.0, 8.0, 10.0, 10.0),
                    (-10.0, -10.0, -8.0, 10.0),
                ][k];
                Zone::Polygon(Polygon {
                    vertices: vec![point(x0, y0), point(x1, y0), point(x1, y1), point(x0, y1)],
                })
            })
            .collect();
        let op = ObstaclePaths::new(&ring);
        assert!(matches!(
            op.path(&point(0.0, 0.0), &point(30.0, 0.0)),
            Err(PathError::Unreachable { .. })
        ));
        assert!(op.length_m(&point(0.0, 0.0), &point(30.0, 0.0)).is_err());
    }
}
