//! Trip building: capacity, battery reserve, coverage and optimal order within each trip.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use safegpt_engine::energy::JOULES_PER_KWH;
use safegpt_engine::geometry::{Point, Zone, distance, point};
use safegpt_engine::routing::{
    EuclideanCosts, ObstaclePaths, TripError, TripPlan, build_trips, exact_closed, trip_energy_j,
};
use safegpt_engine::scenario::AircraftSpec;

fn customers(n: usize, half_m: f64, rng: &mut Pcg64Mcg) -> Vec<Point> {
    (0..n)
        .map(|_| {
            point(
                rng.random_range(-half_m..half_m),
                rng.random_range(-half_m..half_m),
            )
        })
        .collect()
}

/// Checks every invariant of a plan built without obstacles.
fn check_plan(plan: &TripPlan, wh: Point, cs: &[Point], a: &AircraftSpec, start_j: f64) {
    let usable = start_j - a.battery.reserve_fraction * a.battery.capacity_j;
    let mut served = vec![0u32; cs.len()];
    for trip in &plan.trips {
        assert!(!trip.customers.is_empty());
        assert!(
            trip.customers.len() <= a.capacity_packages as usize,
            "over capacity"
        );
        assert!(
            trip.energy_j <= usable + 1e-6,
            "reserve broken: {} > {usable}",
            trip.energy_j
        );
        // Length and energy recomputed independently from the legs.
        let mut stops = vec![wh];
        stops.extend(trip.customers.iter().map(|&c| cs[c]));
        stops.push(wh);
        let len: f64 = stops.windows(2).map(|w| distance(&w[0], &w[1])).sum();
        assert!((len - trip.length_m).abs() < 1e-6 * len.max(1.0));
        let per_m = a.rotor.energy_per_metre_j(a.cruise_speed_m_s);
        let hover = a.rotor.hover_power_w()
            * (a.phases.takeoff_s
                + a.phases.landing_s
                + a.phases.drop_s * trip.customers.len() as f64);
        assert!((trip.energy_j - (per_m * len + hover)).abs() < 1e-6 * trip.energy_j);
        assert!((trip_energy_j(a, len, trip.customers.len()) - trip.energy_j).abs() < 1e-6);
        // The order is optimal for its customers.
        let pts: Vec<Point> = std::iter::once(wh)
            .chain(trip.customers.iter().map(|&c| cs[c]))
            .collect();
        let best = exact_closed(&EuclideanCosts::from_points(&pts).unwrap())
            .unwrap()
            .length();
        assert!(
            (best - trip.length_m).abs() < 1e-6 * best.max(1.0),
            "trip not optimal"
        );
        for &c in &trip.customers {
            served[c] += 1;
        }
    }
    for &c in &plan.unservable {
        served[c] += 10;
        // Truly unservable: even a lone out-and-back exceeds the usable energy.
        assert!(trip_energy_j(a, 2.0 * distance(&wh, &cs[c]), 1) > usable);
    }
    for (c, &k) in served.iter().enumerate() {
        assert!(k == 1 || k == 10, "customer {c} served {k} times");
    }
}

#[test]
fn paper_aircraft_trips_fill_the_capacity() {
    let a = AircraftSpec::preset("paper_table").unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    for n in [1usize, 3, 4, 5, 9, 17, 40] {
        let cs = customers(n, 500.0, &mut rng);
        let plan = build_trips(point(0.0, 0.0), &cs, &a, a.battery.capacity_j, None).unwrap();
        check_plan(&plan, point(0.0, 0.0), &cs, &a, a.battery.capacity_j);
        assert!(plan.unservable.is_empty());
        // Energy is never binding in a 1 km square, so trips are full but for one.
        assert_eq!(plan.trips.len(), n.div_ceil(4), "n={n}");
    }
}

#[test]
fn a_low_battery_forces_shorter_trips_and_keeps_the_reserve() {
    let a = AircraftSpec::preset("paper_table").unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(2);
    let cs = customers(24, 20_000.0, &mut rng);
    for start_kwh in [60.0, 80.0, 150.0] {
        let start_j = start_kwh * JOULES_PER_KWH;
        let plan = build_trips(point(0.0, 0.0), &cs, &a, start_j, None).unwrap();
        check_plan(&plan, point(0.0, 0.0), &cs, &a, start_j);
        if start_kwh == 60.0 {
            // 60 kWh minus the 30 kWh reserve leaves room for few drops per trip.
            assert!(plan.trips.iter().all(|t| t.customers.len() <= 2));
            assert!(!plan.trips.is_empty() && !plan.unservable.is_empty());
        } else if start_kwh == 150.0 {
            assert!(plan.trips.iter().any(|t| t.customers.len() > 1));
        }
    }
}

#[test]
fn far_customers_are_reported_unservable() {
    let a = AircraftSpec::preset("small_quadrotor").unwrap();
    // 0.1 kWh, 20 % reserve, 1 package: about 3.8 km out and back at 15 m/s, less the hover.
    let cs = vec![
        point(100.0, 0.0),
        point(0.0, 50_000.0),
        point(-300.0, 200.0),
    ];
    let plan = build_trips(point(0.0, 0.0), &cs, &a, a.battery.capacity_j, None).unwrap();
    check_plan(&plan, point(0.0, 0.0), &cs, &a, a.battery.capacity_j);
    assert_eq!(plan.unservable, vec![1]);
    assert_eq!(plan.trips.len(), 2);
    // No customers, no trips.
    let empty = build_trips(point(0.0, 0.0), &[], &a, a.battery.capacity_j, None).unwrap();
    assert!(empty.trips.is_empty() && empty.unservable.is_empty());
}

#[test]
fn random_fleets_respect_capacity_and_reserve() {
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    for _ in 0..12 {
        let mut a = AircraftSpec::preset("paper_table").unwrap();
        a.capacity_packages = rng.random_range(1..=6);
        a.battery.reserve_fraction = rng.random_range(0.0..0.5);
        let start_j = rng.random_range(0.3..1.0) * a.battery.capacity_j;
        let n = rng.random_range(0..30);
        let cs = customers(n, rng.random_range(500.0..30_000.0), &mut rng);
        let plan = build_trips(point(0.0, 0.0), &cs, &a, start_j, None).unwrap();
        check_plan(&plan, point(0.0, 0.0), &cs, &a, start_j);
    }
}

#[test]
fn trips_fly_around_zones() {
    let a = AircraftSpec::preset("paper_table").unwrap();
    let zones = vec![Zone::Circle {
        center: point(250.0, 0.0),
        radius_m: 100.0,
    }];
    let paths = ObstaclePaths::new(&zones);
    let cs = vec![point(500.0, 0.0), point(500.0, 50.0), point(-200.0, 0.0)];
    let plan = build_trips(point(0.0, 0.0), &cs, &a, a.battery.capacity_j, Some(&paths)).unwrap();
    assert_eq!(plan.trips.len(), 1);
    let straight = 2.0 * 500.0 + 50.0 + 2.0 * 200.0 + 0.0;
    assert!(
        plan.trips[0].length_m > straight,
        "{} <= {straight}",
        plan.trips[0].length_m
    );
    // A customer inside the zone is an error naming the zone.
    let bad = build_trips(
        point(0.0, 0.0),
        &[point(250.0, 10.0)],
        &a,
        a.battery.capacity_j,
        Some(&paths),
    );
    assert!(matches!(bad, Err(TripError::Path(_))));
}

#[test]
fn invalid_aircraft_and_energy_are_errors() {
    let mut a = AircraftSpec::preset("paper_table").unwrap();
    let cs = [point(1.0, 1.0)];
    assert!(matches!(
        build_trips(point(0.0, 0.0), &cs, &a, f64::NAN, None),
        Err(TripError::BadEnergy(_))
    ));
    a.capacity_packages = 0;
    assert!(matches!(
        build_trips(point(0.0, 0.0), &cs, &a, 1e9, None),
        Err(TripError::InvalidAircraft { .. })
    ));
}
