//! Obstacle-avoiding paths: never through a zone, never shorter than the straight line.

use proptest::prelude::*;
use safegpt_engine::geometry::{Point, Polygon, Zone, distance, point};
use safegpt_engine::routing::{
    Costs, ObstaclePaths, PathError, SolverOptions, StopGraph, StopMetric,
};

/// A circle, an axis-aligned rectangle, a triangle or an L-shaped (non-convex) polygon inside
/// a 1 km square.
fn zone() -> impl Strategy<Value = Zone> {
    let centre = (100.0f64..900.0, 100.0f64..900.0);
    prop_oneof![
        (centre.clone(), 10.0f64..120.0).prop_map(|((x, y), r)| Zone::Circle {
            center: point(x, y),
            radius_m: r
        }),
        (centre.clone(), 10.0f64..150.0, 10.0f64..150.0).prop_map(|((x, y), w, h)| {
            Zone::Polygon(Polygon {
                vertices: vec![
                    point(x, y),
                    point(x + w, y),
                    point(x + w, y + h),
                    point(x, y + h),
                ],
            })
        }),
        (
            centre.clone(),
            (-100.0f64..100.0, -100.0f64..100.0),
            (-100.0f64..100.0, -100.0f64..100.0)
        )
            .prop_map(|((x, y), (ax, ay), (bx, by))| {
                Zone::Polygon(Polygon {
                    vertices: vec![point(x, y), point(x + ax, y + ay), point(x + bx, y + by)],
                })
            }),
        (centre, 40.0f64..150.0, any::<bool>()).prop_map(|((x, y), s, clockwise)| {
            let t = s / 3.0;
            let mut v = vec![
                point(x, y),
                point(x + s, y),
                point(x + s, y + t),
                point(x + t, y + t),
                point(x + t, y + s),
                point(x, y + s),
            ];
            if clockwise {
                v.reverse();
            }
            Zone::Polygon(Polygon { vertices: v })
        }),
    ]
}

fn clear_of(zones: &[Zone], a: &Point, b: &Point) -> bool {
    zones.iter().all(|z| !z.blocks_segment(a, b))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn paths_never_cross_a_zone_and_are_never_shorter_than_straight(
        zones in proptest::collection::vec(zone(), 1..5),
        a in (0.0f64..1000.0, 0.0f64..1000.0),
        b in (0.0f64..1000.0, 0.0f64..1000.0),
    ) {
        let (a, b) = (point(a.0, a.1), point(b.0, b.1));
        let paths = ObstaclePaths::with_circle_sides(&zones, 16);
        match paths.path(&a, &b) {
            Ok(p) => {
                prop_assert_eq!(p.waypoints.first(), Some(&a));
                prop_assert_eq!(p.waypoints.last(), Some(&b));
                for w in p.waypoints.windows(2) {
                    prop_assert!(clear_of(&zones, &w[0], &w[1]), "leg {:?} -> {:?} crosses a zone", w[0], w[1]);
                }
                let sum: f64 = p.waypoints.windows(2).map(|w| distance(&w[0], &w[1])).sum();
                prop_assert!((sum - p.length_m).abs() < 1e-6 * sum.max(1.0));
                prop_assert!(p.length_m >= distance(&a, &b) - 1e-9);
                if clear_of(&zones, &a, &b) {
                    prop_assert!((p.length_m - distance(&a, &b)).abs() < 1e-9);
                }
                let l = paths.length_m(&a, &b).unwrap();
                prop_assert!((l - p.length_m).abs() < 1e-6 * l.max(1.0), "{} vs {}", l, p.length_m);
            }
            Err(PathError::EndpointInZone { zone, .. }) => {
                prop_assert!(zones[zone].contains(&a) || zones[zone].contains(&b));
            }
            Err(PathError::Unreachable { .. }) => {
                // Only when zones overlap can they wall a point in; check the endpoints are free.
                prop_assert!(zones.iter().all(|z| !z.contains(&a) && !z.contains(&b)));
                prop_assert!(paths.length_m(&a, &b).is_err());
            }
        }
    }

    #[test]
    fn leg_matrix_agrees_with_single_queries(
        zones in proptest::collection::vec(zone(), 1..4),
        pts in proptest::collection::vec((0.0f64..1000.0, 0.0f64..1000.0), 2..6),
    ) {
        let paths = ObstaclePaths::with_circle_sides(&zones, 12);
        let pts: Vec<Point> = pts.into_iter().map(|(x, y)| point(x, y)).filter(|p| paths.inside_zone(p).is_none()).collect();
        if let Ok(m) = paths.distance_matrix(&pts) {
            for i in 0..pts.len() {
                for j in 0..pts.len() {
                    if i != j {
                        let l = paths.length_m(&pts[i], &pts[j]).unwrap();
                        prop_assert!((m.cost(i, j) - l).abs() < 1e-6 * l.max(1.0));
                    }
                }
            }
        }
    }
}

#[test]
fn circles_are_passed_on_the_short_side_and_close_to_the_arc() {
    // A wall of a circle between two points: the detour is the tangent-arc-tangent geodesic,
    // lengthened by at most 1 / cos(pi / 32) on the arc.
    let z = Zone::Circle {
        center: point(500.0, 500.0),
        radius_m: 100.0,
    };
    let paths = ObstaclePaths::new(std::slice::from_ref(&z));
    let (a, b) = (point(300.0, 500.0), point(700.0, 500.0));
    let l = paths.length_m(&a, &b).unwrap();
    let tangent = (200.0f64 * 200.0 - 100.0 * 100.0).sqrt();
    let arc = 100.0 * std::f64::consts::PI / 3.0;
    let truth = 2.0 * tangent + arc;
    assert!(
        l >= truth && l <= truth + arc * (1.0 / (std::f64::consts::PI / 32.0).cos() - 1.0) + 1e-6,
        "{l} vs {truth}"
    );
}

#[test]
fn stop_graph_legs_include_detours() {
    let zones = vec![Zone::Polygon(Polygon {
        vertices: vec![
            point(40.0, -10.0),
            point(60.0, -10.0),
            point(60.0, 10.0),
            point(40.0, 10.0),
        ],
    })];
    let paths = ObstaclePaths::new(&zones);
    let customers = [point(100.0, 0.0), point(0.0, 50.0)];
    let g = StopGraph::new(
        point(0.0, 0.0),
        &customers,
        StopMetric::Distance,
        Some(&paths),
    )
    .unwrap();
    let around = 2.0 * (40.0f64 * 40.0 + 10.0 * 10.0).sqrt() + 20.0;
    assert!(
        (g.lengths_m().cost(0, 1) - around).abs() < 1e-3,
        "{}",
        g.lengths_m().cost(0, 1)
    );
    assert!((g.lengths_m().cost(0, 2) - 50.0).abs() < 1e-12);
    let t = g.solve(&SolverOptions::default());
    assert_eq!(t.order()[0], 0);
    // A stop inside a zone is refused.
    let bad = StopGraph::new(
        point(0.0, 0.0),
        &[point(50.0, 0.0)],
        StopMetric::Distance,
        Some(&paths),
    );
    assert!(matches!(
        bad,
        Err(PathError::EndpointInZone { zone: 0, .. })
    ));
}

#[test]
fn random_scenes_produce_real_detours_that_stay_clear() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
    let (mut detours, mut total) = (0, 0);
    for _ in 0..20 {
        let zones: Vec<Zone> = (0..4)
            .map(|_| Zone::Circle {
                center: point(
                    rng.random_range(200.0..800.0),
                    rng.random_range(200.0..800.0),
                ),
                radius_m: rng.random_range(30.0..120.0),
            })
            .collect();
        let paths = ObstaclePaths::with_circle_sides(&zones, 16);
        for _ in 0..10 {
            let a = point(rng.random_range(0.0..1000.0), 0.0);
            let b = point(rng.random_range(0.0..1000.0), 1000.0);
            let p = paths
                .path(&a, &b)
                .expect("the edges of the square are free");
            total += 1;
            if p.waypoints.len() > 2 {
                detours += 1;
            }
            for w in p.waypoints.windows(2) {
                assert!(clear_of(&zones, &w[0], &w[1]));
            }
        }
    }
    assert!(
        detours * 4 >= total,
        "only {detours} of {total} paths needed a detour"
    );
}
