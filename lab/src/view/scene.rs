//! The static map of an episode: area, warehouse, sectors (as polygons), no-fly zones.

use super::data::{OriginView, SectorView, WorldView, ZoneView};
use super::round;
use safegpt_engine::geometry::{Bounds, Compass, Point, SectorShape, Zone, point};
use safegpt_engine::scenario::Scenario;

/// The map of `scenario`.
pub(crate) fn world_view(scenario: &Scenario) -> WorldView {
    let w = &scenario.world;
    WorldView {
        bounds_m: [
            w.bounds.min.x,
            w.bounds.min.y,
            w.bounds.max.x,
            w.bounds.max.y,
        ]
        .map(metres),
        warehouse_m: xy(&w.warehouse),
        sectors: w
            .sectors
            .iter()
            .map(|s| SectorView {
                name: s.name.clone(),
                polygon_m: sector_polygon(&s.shape, &w.warehouse, &w.bounds)
                    .iter()
                    .map(xy)
                    .collect(),
            })
            .collect(),
        no_fly: w
            .no_fly_zones
            .iter()
            .map(|z| match &z.zone {
                Zone::Circle { center, radius_m } => ZoneView {
                    name: z.name.clone(),
                    circle_m: Some([metres(center.x), metres(center.y), metres(*radius_m)]),
                    polygon_m: None,
                },
                Zone::Polygon(p) => ZoneView {
                    name: z.name.clone(),
                    circle_m: None,
                    polygon_m: Some(p.vertices.iter().map(xy).collect()),
                },
            })
            .collect(),
        chargers: scenario.chargers.count,
        charger_kw: round(scenario.chargers.power_w / 1e3, 3),
        origin: w.origin.map(|o| OriginView {
            lat_deg: round(o.lat_deg, 7),
            lon_deg: round(o.lon_deg, 7),
        }),
    }
}

/// A coordinate rounded for display: 0.1 m.
pub(crate) fn metres(v: f64) -> f64 {
    round(v, 1)
}

/// A point as `[x, y]`, rounded to 0.1 m.
pub(crate) fn xy(p: &Point) -> [f64; 2] {
    [metres(p.x), metres(p.y)]
}

/// The part of the area a sector covers, as a polygon. A compass quadrant is the area's
/// rectangle clipped by the two diagonals through the warehouse.
pub(crate) fn sector_polygon(
    shape: &SectorShape,
    warehouse: &Point,
    bounds: &Bounds,
) -> Vec<Point> {
    match shape {
        SectorShape::Polygon { polygon } => polygon.vertices.clone(),
        SectorShape::Compass { direction } => {
            // Each quadrant is {a·(p − w) ≥ 0} ∩ {b·(p − w) ≥ 0} for two diagonal normals.
            let (a, b) = match direction {
                Compass::East => ((1.0, -1.0), (1.0, 1.0)),
                Compass::North => ((-1.0, 1.0), (1.0, 1.0)),
                Compass::West => ((-1.0, 1.0), (-1.0, -1.0)),
                Compass::South => ((1.0, -1.0), (-1.0, -1.0)),
            };
            let rect = vec![
                bounds.min,
                point(bounds.max.x, bounds.min.y),
                bounds.max,
                point(bounds.min.x, bounds.max.y),
            ];
            clip(&clip(&rect, warehouse, a), warehouse, b)
        }
    }
}

/// Sutherland–Hodgman: the part of convex polygon `poly` where `n · (p − origin) ≥ 0`.
fn clip(poly: &[Point], origin: &Point, n: (f64, f64)) -> Vec<Point> {
    let side = |p: &Point| n.0 * (p.x - origin.x) + n.1 * (p.y - origin.y);
    let mut out = Vec::with_capacity(poly.len() + 1);
    for (i, p) in poly.iter().enumerate() {
        let q = &poly[(i + 1) % poly.len()];
        let (sp, sq) = (side(p), side(q));
        if sp >= 0.0 {
            out.push(*p);
        }
        if (sp >= 0.0) != (sq >= 0.0) {
            let f = sp / (sp - sq);
            out.push(p + (q - p) * f);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(poly: &[Point]) -> f64 {
        let n = poly.len();
        (0..n)
            .map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                a.x * b.y - b.x * a.y
            })
            .sum::<f64>()
            .abs()
            / 2.0
    }

    #[test]
    fn compass_quadrants_tile_the_area() {
        let bounds = Bounds::square(500.0);
        let w = point(100.0, -50.0);
        let total: f64 = Compass::ALL
            .iter()
            .map(|&direction| {
                area(&sector_polygon(
                    &SectorShape::Compass { direction },
                    &w,
                    &bounds,
                ))
            })
            .sum();
        assert!((total - 1e6).abs() < 1e-6, "{total}");
        let east = sector_polygon(
            &SectorShape::Compass {
                direction: Compass::East,
            },
            &point(0.0, 0.0),
            &bounds,
        );
        assert!((area(&east) - 250_000.0).abs() < 1e-6);
        assert!(east.iter().all(|p| p.x >= -1e-9));
    }
}
