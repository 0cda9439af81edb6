//! Plane geometry of the delivery area: points, bounds, no-fly zones and sector shapes.
//!
//! All coordinates are metres in a world frame with x pointing east and y pointing north.

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

mod polyline;
pub use polyline::Polyline;

/// A position in the world frame, metres.
pub type Point = Point2<f64>;

/// A displacement in the world frame, metres.
pub type Vector = Vector2<f64>;

/// Builds a point from its coordinates in metres.
#[inline]
pub fn point(x_m: f64, y_m: f64) -> Point {
    Point::new(x_m, y_m)
}

/// Straight-line distance between two points, metres.
#[inline]
pub fn distance(a: &Point, b: &Point) -> f64 {
    (b - a).norm()
}

/// An axis-aligned rectangle, metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// South-west corner.
    pub min: Point,
    /// North-east corner.
    pub max: Point,
}

impl Bounds {
    /// A square of half-width `half_m` centred on the origin.
    pub fn square(half_m: f64) -> Bounds {
        Bounds {
            min: point(-half_m, -half_m),
            max: point(half_m, half_m),
        }
    }

    /// Whether `p` lies inside or on the boundary.
    pub fn contains(&self, p: &Point) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Width (x extent), metres.
    pub fn width_m(&self) -> f64 {
        self.max.x - self.min.x
    }

    /// Height (y extent), metres.
    pub fn height_m(&self) -> f64 {
        self.max.y - self.min.y
    }

    /// The length of the diagonal, metres: an upper bound on any in-bounds straight leg.
    pub fn diagonal_m(&self) -> f64 {
        distance(&self.min, &self.max)
    }
}

/// A simple polygon given by its vertices in order (either orientation), metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Polygon {
    /// The vertices; the last one connects back to the first.
    pub vertices: Vec<Point>,
}

impl Polygon {
    /// Whether `p` lies strictly inside (even-odd rule; points on an edge count as outside).
    pub fn contains(&self, p: &Point) -> bool {
        let v = &self.vertices;
        let n = v.len();
        if n < 3
            || self
                .edges()
                .any(|(a, b)| segment_point_distance(&a, &b, p) < 1e-9)
        {
            return false;
        }
        let mut inside = false;
        let mut j = n - 1;
        for i in 0..n {
            let (a, b) = (v[i], v[j]);
            if (a.y > p.y) != (b.y > p.y) {
                let x_cross = (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x;
                if p.x < x_cross {
                    inside = !inside;
                }
            }
            j = i;
        }
        inside
    }

    /// Whether `p` lies inside or on the boundary (within 1e-9 m of an edge): the closed
    /// polygon. Sectors that tile an area share their edges, and a point on a shared edge must
    /// still belong to one of them.
    pub fn covers(&self, p: &Point) -> bool {
        self.vertices.len() >= 3
            && (self.contains(p)
                || self
                    .edges()
                    .any(|(a, b)| segment_point_distance(&a, &b, p) < 1e-9))
    }

    /// The polygon's edges as point pairs.
    pub fn edges(&self) -> impl Iterator<Item = (Point, Point)> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| (self.vertices[i], self.vertices[(i + 1) % n]))
    }

    /// Signed area, square metres (positive when counter-clockwise).
    pub fn signed_area_m2(&self) -> f64 {
        self.edges()
            .map(|(a, b)| a.x * b.y - b.x * a.y)
            .sum::<f64>()
            / 2.0
    }
}

/// An area drones must never enter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Zone {
    /// A disc.
    Circle {
        /// Centre, metres.
        center: Point,
        /// Radius, metres.
        radius_m: f64,
    },
    /// A polygon.
    Polygon(Polygon),
}

impl Zone {
    /// Whether `p` lies strictly inside the zone.
    pub fn contains(&self, p: &Point) -> bool {
        match self {
            Zone::Circle { center, radius_m } => distance(center, p) < *radius_m,
            Zone::Polygon(poly) => poly.contains(p),
        }
    }

    /// Whether the straight segment `a`-`b` passes through the zone's interior.
    ///
    /// Touching the boundary (a tangent, or running along an edge) does not count, so paths
    /// that hug a zone's corners are allowed.
    pub fn blocks_segment(&self, a: &Point, b: &Point) -> bool {
        match self {
            Zone::Circle { center, radius_m } => {
                segment_point_distance(a, b, center) < *radius_m * (1.0 - 1e-9)
            }
            Zone::Polygon(poly) => segment_enters_polygon(a, b, poly),
        }
    }
}

/// Shortest distance from `p` to the segment `a`-`b`, metres.
pub fn segment_point_distance(a: &Point, b: &Point, p: &Point) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 == 0.0 {
        return distance(a, p);
    }
    let t = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
    distance(&(a + ab * t), p)
}

fn cross(o: &Point, a: &Point, b: &Point) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// Whether segments `p1`-`p2` and `q1`-`q2` cross at a point interior to both.
fn segments_cross_properly(p1: &Point, p2: &Point, q1: &Point, q2: &Point) -> bool {
    let d1 = cross(q1, q2, p1);
    let d2 = cross(q1, q2, p2);
    let d3 = cross(p1, p2, q1);
    let d4 = cross(p1, p2, q2);
    let eps = 1e-9;
    ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps))
        && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))
}

fn segment_enters_polygon(a: &Point, b: &Point, poly: &Polygon) -> bool {
    if poly.vertices.len() < 3 {
        return false;
    }
    if poly
        .edges()
        .any(|(p, q)| segments_cross_properly(a, b, &p, &q))
    {
        return true;
    }
    // No proper crossing: the segment is inside, outside, or runs through vertices. Sample the
    // pieces between the points where it meets the boundary and test their midpoints.
    let mut ts = vec![0.0, 1.0];
    let ab = b - a;
    for v in &poly.vertices {
        let len2 = ab.norm_squared();
        if len2 > 0.0 && segment_point_distance(a, b, v) < 1e-7 {
            ts.push(((v - a).dot(&ab) / len2).clamp(0.0, 1.0));
        }
    }
    ts.sort_by(f64::total_cmp);
    ts.windows(2)
        .any(|w| w[1] - w[0] > 1e-12 && poly.contains(&(a + ab * ((w[0] + w[1]) / 2.0))))
}

/// One of the four compass quadrants around the warehouse, split along the diagonals.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Compass {
    /// Bearings in (-45°, 45°] from the warehouse.
    East,
    /// Bearings in (45°, 135°].
    North,
    /// Bearings beyond 135° either way.
    West,
    /// Bearings in (-135°, -45°].
    South,
}

impl Compass {
    /// The four directions in their canonical order (east, north, west, south).
    pub const ALL: [Compass; 4] = [Compass::East, Compass::North, Compass::West, Compass::South];

    /// The lower-case name used in scenarios and prompts.
    pub fn name(self) -> &'static str {
        match self {
            Compass::East => "east",
            Compass::North => "north",
            Compass::West => "west",
            Compass::South => "south",
        }
    }

    /// The quadrant of `p` as seen from `origin`; every point has exactly one.
    ///
    /// By bearing: east is (-45°, 45°], north (45°, 135°], west beyond 135° either way, south
    /// (-135°, -45°]. The origin itself counts as east.
    pub fn of(origin: &Point, p: &Point) -> Compass {
        let angle_deg = (p.y - origin.y).atan2(p.x - origin.x).to_degrees();
        if angle_deg > -45.0 && angle_deg <= 45.0 {
            Compass::East
        } else if angle_deg > 45.0 && angle_deg <= 135.0 {
            Compass::North
        } else if angle_deg > -135.0 && angle_deg <= -45.0 {
            Compass::South
        } else {
            Compass::West
        }
    }
}

/// The region a sector covers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SectorShape {
    /// A compass quadrant around the warehouse.
    Compass {
        /// Which quadrant.
        direction: Compass,
    },
    /// An explicit polygon.
    Polygon {
        /// The region.
        polygon: Polygon,
    },
}

impl SectorShape {
    /// Whether `p` lies in this sector's interior, given the warehouse position (for
    /// polygons, points on an edge do not: two sectors sharing an edge do not overlap).
    pub fn contains(&self, warehouse: &Point, p: &Point) -> bool {
        match self {
            SectorShape::Compass { direction } => Compass::of(warehouse, p) == *direction,
            SectorShape::Polygon { polygon } => polygon.contains(p),
        }
    }

    /// Whether `p` may belong to this sector: its interior or, for polygons, its boundary
    /// too (the closed region). A point belongs to the first sector that covers it.
    pub fn covers(&self, warehouse: &Point, p: &Point) -> bool {
        match self {
            SectorShape::Compass { direction } => Compass::of(warehouse, p) == *direction,
            SectorShape::Polygon { polygon } => polygon.covers(p),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compass_partitions_the_plane() {
        let o = point(0.0, 0.0);
        assert_eq!(Compass::of(&o, &point(10.0, 1.0)), Compass::East);
        assert_eq!(Compass::of(&o, &point(1.0, 10.0)), Compass::North);
        assert_eq!(Compass::of(&o, &point(-10.0, 1.0)), Compass::West);
        assert_eq!(Compass::of(&o, &point(1.0, -10.0)), Compass::South);
        for &(x, y) in &[
            (5.0, 5.0),
            (-5.0, 5.0),
            (-5.0, -5.0),
            (5.0, -5.0),
            (0.0, 0.0),
        ] {
            let p = point(x, y);
            let n = Compass::ALL
                .iter()
                .filter(|&&c| (SectorShape::Compass { direction: c }).contains(&o, &p))
                .count();
            assert_eq!(n, 1, "point {p:?} in {n} quadrants");
        }
    }

    #[test]
    fn polygon_contains_and_blocks() {
        let sq = Polygon {
            vertices: vec![
                point(0.0, 0.0),
                point(10.0, 0.0),
                point(10.0, 10.0),
                point(0.0, 10.0),
            ],
        };
        assert!(sq.contains(&point(5.0, 5.0)));
        assert!(!sq.contains(&point(15.0, 5.0)));
        let z = Zone::Polygon(sq);
        assert!(z.blocks_segment(&point(-5.0, 5.0), &point(15.0, 5.0)));
        assert!(!z.blocks_segment(&point(-5.0, 15.0), &point(15.0, 15.0)));
        // Along an edge and through two opposite corners' outside: allowed.
        assert!(!z.blocks_segment(&point(-5.0, 0.0), &point(15.0, 0.0)));
        // Corner to corner through the interior: blocked.
        assert!(z.blocks_segment(&point(0.0, 0.0), &point(10.0, 10.0)));
    }

    #[test]
    fn circle_blocks_only_through_interior() {
        let z = Zone::Circle {
            center: point(0.0, 0.0),
            radius_m: 10.0,
        };
        assert!(z.blocks_segment(&point(-20.0, 0.0), &point(20.0, 0.0)));
        assert!(!z.blocks_segment(&point(-20.0, 10.0), &point(20.0, 10.0)));
        assert!(!z.blocks_segment(&point(-20.0, 0.0), &point(-15.0, 0.0)));
    }
}
