//! The way a drone flies during one phase: a start, the corners around no-fly zones, an end.

use super::{Point, distance};
use std::sync::Arc;

/// A polyline from a start point through zero or more corners to an end point, metres.
///
/// A straight leg holds no corners and allocates nothing; a detour shares its corners, so
/// cloning is cheap. Positions along it are placed by arc length, which is how a drone at
/// constant cruise speed moves along it.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyline {
    from: Point,
    corners: Option<Arc<[Point]>>,
    to: Point,
}

impl Polyline {
    /// The straight segment from `from` to `to`.
    pub fn straight(from: Point, to: Point) -> Polyline {
        Polyline {
            from,
            corners: None,
            to,
        }
    }

    /// A polyline through `points` (start and end inclusive); a single point stands still.
    /// Empty input gives the origin standing still.
    pub fn through(points: &[Point]) -> Polyline {
        match points {
            [] => Polyline::straight(Point::origin(), Point::origin()),
            [p] => Polyline::straight(*p, *p),
            [a, b] => Polyline::straight(*a, *b),
            [a, inner @ .., b] => Polyline {
                from: *a,
                corners: Some(inner.into()),
                to: *b,
            },
        }
    }

    /// The start, metres.
    pub fn start(&self) -> Point {
        self.from
    }

    /// The end, metres.
    pub fn end(&self) -> Point {
        self.to
    }

    /// The corners strictly between start and end.
    pub fn corners(&self) -> &[Point] {
        self.corners.as_deref().unwrap_or(&[])
    }

    /// Every point in order: start, corners, end.
    pub fn points(&self) -> impl Iterator<Item = Point> + '_ {
        std::iter::once(self.from)
            .chain(self.corners().iter().copied())
            .chain(std::iter::once(self.to))
    }

    /// The straight pieces in order, as (start, end) pairs.
    pub fn segments(&self) -> impl Iterator<Item = (Point, Point)> + '_ {
        self.points().zip(self.points().skip(1))
    }

    /// Total length, metres.
    pub fn length_m(&self) -> f64 {
        self.segments().map(|(a, b)| distance(&a, &b)).sum()
    }

    /// The point a share `fraction` (clamped to [0, 1]) of the way along, by arc length.
    pub fn at_fraction(&self, fraction: f64) -> Point {
        self.split(fraction).0
    }

    /// What is left to fly after a share `fraction` of the way: a polyline from the point
    /// reached through the corners not yet passed to the same end.
    pub fn remaining_after(&self, fraction: f64) -> Polyline {
        let (at, next_corner) = self.split(fraction);
        let corners = self.corners();
        let left = &corners[next_corner.min(corners.len())..];
        Polyline {
            from: at,
            corners: (!left.is_empty()).then(|| left.into()),
            to: self.to,
        }
    }

    /// The point `fraction` of the way along, and the index of the first corner not yet
    /// passed (the corner count when only the last piece is left).
    fn split(&self, fraction: f64) -> (Point, usize) {
        let f = if fraction.is_nan() {
            0.0
        } else {
            fraction.clamp(0.0, 1.0)
        };
        if self.corners.is_none() {
            return (self.from + (self.to - self.from) * f, 0);
        }
        let total = self.length_m();
        if f >= 1.0 || total <= 0.0 {
            return (self.to, self.corners().len());
        }
        let mut left = f * total;
        for (k, (a, b)) in self.segments().enumerate() {
            let piece = distance(&a, &b);
            if left < piece {
                return (a + (b - a) * (left / piece), k);
            }
            left -= piece;
        }
        (self.to, self.corners().len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::point;

    fn el() -> Polyline {
        // 30 m east, then 40 m north: 70 m.
        Polyline::through(&[point(0.0, 0.0), point(30.0, 0.0), point(30.0, 40.0)])
    }

    #[test]
    fn positions_follow_the_corners_by_arc_length() {
        let p = el();
        assert_eq!(p.length_m(), 70.0);
        assert_eq!(p.at_fraction(0.0), point(0.0, 0.0));
        assert_eq!(p.at_fraction(15.0 / 70.0), point(15.0, 0.0));
        assert_eq!(p.at_fraction(30.0 / 70.0), point(30.0, 0.0));
        let q = p.at_fraction(50.0 / 70.0);
        assert!((q - point(30.0, 20.0)).norm() < 1e-9, "{q}");
        assert_eq!(p.at_fraction(1.0), point(30.0, 40.0));
        assert_eq!(p.at_fraction(7.0), point(30.0, 40.0));
    }

    #[test]
    fn the_remainder_keeps_only_corners_ahead() {
        let p = el();
        let before = p.remaining_after(10.0 / 70.0);
        assert_eq!(before.start(), point(10.0, 0.0));
        assert_eq!(before.corners(), &[point(30.0, 0.0)]);
        assert!((before.length_m() - 60.0).abs() < 1e-9);
        let after = p.remaining_after(50.0 / 70.0);
        assert!(after.corners().is_empty());
        assert!((after.length_m() - 20.0).abs() < 1e-9);
        assert_eq!(after.end(), p.end());
    }

    #[test]
    fn a_straight_leg_interpolates_the_line() {
        let p = Polyline::straight(point(0.0, 0.0), point(10.0, 10.0));
        assert_eq!(p.at_fraction(0.5), point(5.0, 5.0));
        assert_eq!(p.remaining_after(0.5).start(), point(5.0, 5.0));
        assert_eq!(Polyline::through(&[point(1.0, 2.0)]).length_m(), 0.0);
    }
}
