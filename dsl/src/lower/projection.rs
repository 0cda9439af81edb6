//! The one projection from latitude and longitude to the scenario's metric plane.
//!
//! **Method: azimuthal equidistant projection on the WGS84 ellipsoid, centred on the origin.**
//! A point at geodesic distance `s` and azimuth `α` (clockwise from north) from the origin
//! lands at `x = s·sin α` (east), `y = s·cos α` (north), metres. `s` and `α` come from
//! Karney's solution of the inverse geodesic problem (`geo::Geodesic`, accurate to
//! nanometres), so distances and bearings *from the origin* are exact.
//!
//! **Error bound.** In geodesic polar coordinates the radial scale of this map is exactly 1
//! and the azimuthal scale is `k = s / m` (`m` the reduced length), and the two directions
//! are orthogonal. On a surface whose Gaussian curvature is positive and at most `K`,
//! `s·√K / sin(s·√K) >= k >= 1` (Rauch comparison). So for two points within `ρ` of the
//! origin the plane distance `d'` and the geodesic distance `d` satisfy
//! `d <= d' <= (1 + ε(ρ))·d` with `ε(ρ) = t / sin t - 1`, `t = ρ / R`, where
//! `R = √(M·N)` at the equator = 6 356 752 m is the smallest radius of Gaussian curvature of
//! WGS84. `ε ≈ ρ² / (6 R²)`: 4.1e-9 at 1 km, 1.0e-7 at 5 km, 1.65e-6 at 20 km, 1.03e-5 at
//! [`MAX_RADIUS_M`] = 50 km (a 1 m error on a 100 km leg). Points farther than that from
//! the origin are refused. `tests` checks the bound against Karney's geodesic distance.

use geo::{Bearing, Distance, Geodesic};
use safegpt_engine::geometry::{Point, point};
use safegpt_engine::scenario::GeoOrigin;

/// The farthest a projected point may lie from the origin, metres (geodesic distance).
pub(crate) const MAX_RADIUS_M: f64 = 50_000.0;

/// The smallest radius of Gaussian curvature of the WGS84 ellipsoid (at the equator,
/// `√(M·N) = a·√(1 - e²)`), metres.
const MIN_CURVATURE_RADIUS_M: f64 = 6_356_752.314;

/// Why a latitude and longitude cannot be placed on the plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum GeoProblem {
    /// The latitude, degrees, is not in [-90, 90].
    Latitude(f64),
    /// The longitude, degrees, is not in [-180, 180].
    Longitude(f64),
    /// The point lies this far from the origin, metres, beyond [`MAX_RADIUS_M`].
    TooFar(f64),
}

/// Checks a latitude and a longitude, degrees.
pub(crate) fn check_range(lat_deg: f64, lon_deg: f64) -> Result<GeoOrigin, GeoProblem> {
    if !(lat_deg.is_finite() && (-90.0..=90.0).contains(&lat_deg)) {
        return Err(GeoProblem::Latitude(lat_deg));
    }
    if !(lon_deg.is_finite() && (-180.0..=180.0).contains(&lon_deg)) {
        return Err(GeoProblem::Longitude(lon_deg));
    }
    Ok(GeoOrigin { lat_deg, lon_deg })
}

/// Projects `(lat_deg, lon_deg)` onto the plane of `origin`: metres east and north of it.
pub(crate) fn project(origin: &GeoOrigin, lat_deg: f64, lon_deg: f64) -> Result<Point, GeoProblem> {
    let p = check_range(lat_deg, lon_deg)?;
    let from = geo::Point::new(origin.lon_deg, origin.lat_deg);
    let to = geo::Point::new(p.lon_deg, p.lat_deg);
    let s = Geodesic.distance(from, to);
    // Written so that a NaN distance is refused too.
    if s.is_nan() || s > MAX_RADIUS_M {
        return Err(GeoProblem::TooFar(s));
    }
    if s == 0.0 {
        return Ok(point(0.0, 0.0));
    }
    let azimuth = Geodesic.bearing(from, to).to_radians();
    Ok(point(s * azimuth.sin(), s * azimuth.cos()))
}

/// The bound `ε(ρ)` on the relative error of a plane distance between two points within
/// `radius_m` of the origin (see the module docs).
pub(crate) fn relative_error_bound(radius_m: f64) -> f64 {
    let t = radius_m / MIN_CURVATURE_RADIUS_M;
    if t < 1e-4 {
        // t / sin t - 1 = t²/6 + 7 t⁴/360 + ...; the series avoids cancellation.
        t * t / 6.0 + 7.0 * t.powi(4) / 360.0
    } else {
        t / t.sin() - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Origins across latitudes, both hemispheres, and one next to the antimeridian.
    const ORIGINS: &[(f64, f64)] = &[
        (0.0, 0.0),
        (52.5163, 13.3777),
        (-33.8688, 151.2093),
        (69.6496, 18.9560),
        (40.7128, -74.0060),
        (-0.5, 179.9),
    ];

    /// The point at `distance_m` and `bearing_deg` from `(lat, lon)`, by Karney's direct
    /// solution.
    fn destination(lat: f64, lon: f64, bearing_deg: f64, distance_m: f64) -> (f64, f64) {
        use geo::Destination;
        let p = Geodesic.destination(geo::Point::new(lon, lat), bearing_deg, distance_m);
        (p.y(), p.x())
    }

    fn geodesic_m(a: (f64, f64), b: (f64, f64)) -> f64 {
        Geodesic.distance(geo::Point::new(a.1, a.0), geo::Point::new(b.1, b.0))
    }

    #[test]
    fn the_bound_holds_for_pairs_at_1_5_20_and_50_km() {
        let mut worst = [0.0f64; 4];
        for &(lat, lon) in ORIGINS {
            let origin = GeoOrigin {
                lat_deg: lat,
                lon_deg: lon,
            };
            for (r, &radius) in [1_000.0, 5_000.0, 20_000.0, 49_990.0].iter().enumerate() {
                // Pairs on the circle of `radius` (the worst place) and one inside it.
                for k in 0..12 {
                    let a = destination(lat, lon, k as f64 * 30.0, radius);
                    for (bearing, dist) in [(k as f64 * 30.0 + 95.0, radius), (200.0, radius * 0.4)]
                    {
                        let b = destination(lat, lon, bearing, dist);
                        let pa = project(&origin, a.0, a.1).unwrap();
                        let pb = project(&origin, b.0, b.1).unwrap();
                        let plane = safegpt_engine::geometry::distance(&pa, &pb);
                        let true_m = geodesic_m(a, b);
                        let bound = relative_error_bound(radius);
                        // 1e-6 m covers the geodesic solver's own rounding.
                        assert!(
                            plane <= true_m * (1.0 + bound) + 1e-6,
                            "origin ({lat}, {lon}), r = {radius} m: plane {plane} m, geodesic {true_m} m, bound {bound}"
                        );
                        assert!(
                            plane >= true_m - 1e-6,
                            "origin ({lat}, {lon}), r = {radius} m: plane {plane} m shorter than geodesic {true_m} m"
                        );
                        worst[r] = worst[r].max((plane - true_m).abs() / true_m);
                    }
                }
            }
        }
        // The bound is not vacuous: the measured error comes within a factor of 10 of it.
        for (r, radius) in [1_000.0, 5_000.0, 20_000.0, 49_990.0].iter().enumerate() {
            assert!(
                worst[r] > relative_error_bound(*radius) / 10.0,
                "r = {radius}: worst {} vs bound {}",
                worst[r],
                relative_error_bound(*radius)
            );
        }
    }

    #[test]
    fn distances_and_bearings_from_the_origin_are_exact() {
        let origin = GeoOrigin {
            lat_deg: 52.5163,
            lon_deg: 13.3777,
        };
        let east = destination(52.5163, 13.3777, 90.0, 1_000.0);
        let p = project(&origin, east.0, east.1).unwrap();
        assert!((p.x - 1_000.0).abs() < 1e-6 && p.y.abs() < 1e-6, "{p:?}");
        let north = destination(52.5163, 13.3777, 0.0, 5_000.0);
        let p = project(&origin, north.0, north.1).unwrap();
        assert!(p.x.abs() < 1e-6 && (p.y - 5_000.0).abs() < 1e-6, "{p:?}");
        assert_eq!(project(&origin, 52.5163, 13.3777), Ok(point(0.0, 0.0)));
    }

    #[test]
    fn the_bound_values_stated_in_the_docs() {
        let e = |km: f64| relative_error_bound(km * 1_000.0);
        assert!((e(1.0) - 4.12e-9).abs() < 0.01e-9, "{}", e(1.0));
        assert!((e(20.0) - 1.65e-6).abs() < 0.01e-6, "{}", e(20.0));
        assert!((e(50.0) - 1.03e-5).abs() < 0.01e-5, "{}", e(50.0));
    }

    #[test]
    fn ranges_and_reach_are_checked() {
        let origin = GeoOrigin {
            lat_deg: 52.5,
            lon_deg: 13.4,
        };
        assert_eq!(project(&origin, 91.0, 0.0), Err(GeoProblem::Latitude(91.0)));
        assert_eq!(
            project(&origin, 52.5, -180.5),
            Err(GeoProblem::Longitude(-180.5))
        );
        assert!(matches!(
            project(&origin, f64::NAN, 0.0),
            Err(GeoProblem::Latitude(_))
        ));
        match project(&origin, 53.0, 13.4) {
            Err(GeoProblem::TooFar(d)) => assert!((d - 55_640.0).abs() < 100.0, "{d}"),
            other => panic!("{other:?}"),
        }
        assert!(project(&origin, 52.9, 13.4).is_ok());
    }
}
