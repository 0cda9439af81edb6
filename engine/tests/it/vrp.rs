//! The fleet planner (`routing::vrp`): every plan is feasible, local search never lengthens a
//! plan, repairs keep what they are given, plans are reproducible, and the planner reaches the
//! CVRPLIB best-known solutions it is benchmarked against (docs/routing.md).

use safegpt_test_support as common;

use proptest::prelude::*;
use safegpt_engine::geometry::{Point, point};
use safegpt_engine::routing::vrp::{
    TripLimit, VrpOptions, VrpProblem, VrpSolution, check_solution, cvrplib, improve, lower_bound,
    repair, solve_vrp,
};
use safegpt_engine::routing::{Costs, EuclideanCosts};

fn costs(points: &[(f64, f64)]) -> EuclideanCosts {
    let pts: Vec<Point> = points.iter().map(|&(x, y)| point(x, y)).collect();
    EuclideanCosts::from_points(&pts).unwrap()
}

fn options(iterations: u64, seed: u64) -> VrpOptions {
    VrpOptions {
        iterations,
        seed,
        ..VrpOptions::default()
    }
}

/// A random instance: a depot and 1-60 customers, demands up to the capacity, and either no
/// trip limit or one that shrinks with each stop (as a drone's battery does).
/// Points (the depot first), demands (the depot's 0), capacity, and an optional trip limit
/// `(base, per stop)`.
type Instance = (Vec<(f64, f64)>, Vec<u32>, u32, Option<(f64, f64)>);

fn instance() -> impl Strategy<Value = Instance> {
    (1usize..=60, 1u32..=6, any::<bool>()).prop_flat_map(|(n, capacity, limited)| {
        (
            prop::collection::vec((-1000.0f64..1000.0, -1000.0f64..1000.0), n + 1),
            prop::collection::vec(1u32..=capacity, n),
            Just(capacity),
            if limited {
                (1500.0f64..5000.0, 0.0f64..300.0).prop_map(Some).boxed()
            } else {
                Just(None).boxed()
            },
        )
            .prop_map(|(pts, mut dem, cap, lim)| {
                dem.insert(0, 0);
                (pts, dem, cap, lim)
            })
    })
}

fn limit_of(lim: Option<(f64, f64)>, capacity: u32) -> TripLimit {
    match lim {
        None => TripLimit::Unlimited,
        Some((base, per_stop)) => TripLimit::ByStops(
            (0..=capacity)
                .map(|k| base - per_stop * f64::from(k))
                .collect(),
        ),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: common::proptest_cases(64), ..ProptestConfig::default() })]

    /// Every customer served once (or listed as unservable, and only if it truly is), every
    /// trip within the capacity and the trip limit, the length the sum of the trips.
    #[test]
    fn every_plan_is_feasible((pts, dem, cap, lim) in instance(), seed in 0u64..4) {
        let c = costs(&pts);
        let p = VrpProblem::new(&c, dem.clone(), cap, limit_of(lim, cap)).unwrap();
        let s = solve_vrp(&p, &options(300, seed));
        prop_assert!(check_solution(&p, &s).is_ok(), "{:?}", check_solution(&p, &s));
        let own = feasible(&c, &dem, cap, &limit_of(lim, cap), &s);
        prop_assert!(own.is_ok(), "{:?}", own);
        prop_assert!(s.length <= s.first_length + 1e-6);
        prop_assert!(s.length + 1e-6 >= lower_bound(&p).value());
    }

    /// Local search from a random feasible plan (customers dealt in random order into trips
    /// as they fit) gives a feasible plan that is never longer.
    #[test]
    fn local_search_never_lengthens((pts, dem, cap, lim) in instance(), order_seed in any::<u64>()) {
        let c = costs(&pts);
        let p = VrpProblem::new(&c, dem.clone(), cap, limit_of(lim, cap)).unwrap();
        let start = random_plan(&p, &c, &dem, cap, &limit_of(lim, cap), order_seed);
        let before = length(&c, &start);
        let after = improve(&p, &start, 10).unwrap();
        let own = feasible(&c, &dem, cap, &limit_of(lim, cap), &after);
        prop_assert!(own.is_ok(), "{:?}", own);
        prop_assert!(after.length <= before + 1e-6, "{} > {before}", after.length);
    }

    /// A repair keeps a feasible plan feasible, inserts every missing customer, and does not
    /// come out longer than its insertions left the plan.
    #[test]
    fn repair_inserts_the_missing((pts, dem, cap, lim) in instance(), drop in 1usize..5) {
        let c = costs(&pts);
        let limit = limit_of(lim, cap);
        let p = VrpProblem::new(&c, dem.clone(), cap, limit.clone()).unwrap();
        let full = solve_vrp(&p, &options(100, 1));
        // Leave out every `drop`-th customer of the plan and repair.
        let partial: Vec<Vec<usize>> = full
            .trips
            .iter()
            .map(|t| t.iter().copied().filter(|c| c % (drop + 1) != 0).collect())
            .collect();
        let fixed = repair(&p, &partial, 10).unwrap();
        let own = feasible(&c, &dem, cap, &limit, &fixed);
        prop_assert!(own.is_ok(), "{:?}", own);
        prop_assert!(fixed.length <= fixed.first_length + 1e-6);
    }

    /// With a cost per trip, local search from a random feasible plan never makes its
    /// objective (length plus the cost of every trip) worse, and the plan stays feasible.
    #[test]
    fn local_search_never_worsens_the_objective_with_a_trip_cost(
        (pts, dem, cap, lim) in instance(),
        order_seed in any::<u64>(),
        trip_cost in 0.0f64..500.0,
    ) {
        let c = costs(&pts);
        let p = VrpProblem::new(&c, dem.clone(), cap, limit_of(lim, cap))
            .unwrap()
            .with_trip_cost(trip_cost)
            .unwrap();
        let start = random_plan(&p, &c, &dem, cap, &limit_of(lim, cap), order_seed);
        let trips = start.iter().filter(|t| !t.is_empty()).count();
        let before = length(&c, &start) + trip_cost * trips as f64;
        let after = improve(&p, &start, 10).unwrap();
        let own = feasible(&c, &dem, cap, &limit_of(lim, cap), &after);
        prop_assert!(own.is_ok(), "{:?}", own);
        let objective = after.length + trip_cost * after.trips.len() as f64;
        prop_assert!(objective <= before + 1e-6, "{objective} > {before}");
    }
}

/// Three pairs of customers 120° apart, 3 packages a trip: the shortest plan flies each pair
/// on its own trip (3 trips, about 600); with a cost of 200 per trip, two trips that split one
/// pair (about 746 long) are cheaper.
#[test]
fn a_trip_cost_trades_length_for_fewer_trips() {
    let mut pts = vec![(0.0, 0.0)];
    for k in 0..3 {
        let a = f64::from(k) * 2.0 * std::f64::consts::PI / 3.0;
        for off in [-1.0, 1.0] {
            pts.push((
                100.0 * a.cos() - off * a.sin(),
                100.0 * a.sin() + off * a.cos(),
            ));
        }
    }
    let c = costs(&pts);
    let plan = |trip_cost: f64| {
        let p = VrpProblem::unit(&c, 3, TripLimit::Unlimited)
            .unwrap()
            .with_trip_cost(trip_cost)
            .unwrap();
        let s = solve_vrp(&p, &options(2_000, 1));
        assert!(check_solution(&p, &s).is_ok());
        s
    };
    let shortest = plan(0.0);
    let fewer = plan(200.0);
    assert_eq!(shortest.trips.len(), 3, "{:?}", shortest.trips);
    assert_eq!(fewer.trips.len(), 2, "{:?}", fewer.trips);
    assert!(fewer.length > shortest.length + 100.0);
    assert!(fewer.length + 400.0 < shortest.length + 600.0);
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(
            VrpProblem::unit(&c, 3, TripLimit::Unlimited)
                .unwrap()
                .with_trip_cost(bad)
                .is_err()
        );
    }
}

/// The feasibility check again, written here without the planner's code: each servable
/// customer once, loads and lengths within the capacity and the limit.
fn feasible(
    c: &EuclideanCosts,
    dem: &[u32],
    cap: u32,
    limit: &TripLimit,
    s: &VrpSolution,
) -> Result<(), String> {
    let mut count = vec![0u32; c.len()];
    for t in &s.trips {
        let load: u32 = t.iter().map(|&i| dem[i]).sum();
        let len = length(c, std::slice::from_ref(t));
        if load > cap || len > limit.max_length(t.len()) + 1e-6 {
            return Err(format!("trip {t:?}: load {load} of {cap}, length {len}"));
        }
        for &i in t {
            count[i] += 1;
        }
    }
    for (i, &served) in count.iter().enumerate().skip(1) {
        let alone = 2.0 * c.cost(0, i) <= limit.max_length(1) + 1e-9;
        if served != u32::from(alone) {
            return Err(format!("customer {i} served {served} times"));
        }
    }
    let total = length(c, &s.trips);
    if (total - s.length).abs() > 1e-6 * total.max(1.0) {
        return Err(format!("length {} against {total}", s.length));
    }
    Ok(())
}

fn length(c: &EuclideanCosts, trips: &[Vec<usize>]) -> f64 {
    trips
        .iter()
        .map(|t| {
            let mut prev = 0;
            let mut l = 0.0;
            for &s in t {
                l += c.cost(prev, s);
                prev = s;
            }
            l + if t.is_empty() { 0.0 } else { c.cost(prev, 0) }
        })
        .sum()
}

/// Customers in a seeded random order, each appended to the last trip while it fits.
fn random_plan(
    p: &VrpProblem<'_, EuclideanCosts>,
    c: &EuclideanCosts,
    dem: &[u32],
    cap: u32,
    limit: &TripLimit,
    seed: u64,
) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (1..c.len()).filter(|&i| p.servable(i)).collect();
    let mut x = seed | 1;
    for i in (1..order.len()).rev() {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        order.swap(i, (x % (i as u64 + 1)) as usize);
    }
    let mut trips: Vec<Vec<usize>> = Vec::new();
    for cust in order {
        let fits = trips.last().is_some_and(|t| {
            let mut cand = t.clone();
            cand.push(cust);
            let load: u32 = cand.iter().map(|&i| dem[i]).sum();
            load <= cap && length(c, &[cand.clone()]) <= limit.max_length(cand.len())
        });
        if fits {
            trips.last_mut().unwrap().push(cust);
        } else {
            trips.push(vec![cust]);
        }
    }
    trips
}

/// X-n101-k25 (Uchoa et al. 2017) and its costs.
fn x_n101_k25() -> (cvrplib::CvrpInstance, EuclideanCosts) {
    let text =
        std::fs::read_to_string(common::repo_path("tests/data/cvrplib/X-n101-k25.vrp")).unwrap();
    let inst = cvrplib::parse(&text).unwrap();
    let c = inst.costs();
    (inst, c)
}

/// The instance with its own demands and capacity, no trip limit.
fn as_given<'a>(
    inst: &cvrplib::CvrpInstance,
    c: &'a EuclideanCosts,
) -> VrpProblem<'a, EuclideanCosts> {
    VrpProblem::new(c, inst.demands.clone(), inst.capacity, TripLimit::Unlimited).unwrap()
}

#[test]
fn the_same_options_give_the_same_plan_and_another_seed_may_not() {
    let (inst, c) = x_n101_k25();
    let p = as_given(&inst, &c);
    let a = solve_vrp(&p, &options(3000, 7));
    let b = solve_vrp(&p, &options(3000, 7));
    assert_eq!(a, b);
    let seeds: Vec<VrpSolution> = (1..=3).map(|s| solve_vrp(&p, &options(3000, s))).collect();
    assert!(
        seeds.iter().any(|s| s.trips != a.trips),
        "the seed must steer the search"
    );
}

/// X-n101-k25 (Uchoa et al. 2017), best known and proven optimal 27,591. The planner at its
/// defaults (20,000 trials, about 0.3 s) comes within 2 %, and the search improves on the
/// first local optimum; with no trials it does not reach that.
#[test]
fn x_n101_k25_comes_within_two_percent_of_the_optimum() {
    let (inst, c) = x_n101_k25();
    assert_eq!((inst.xs.len(), inst.capacity), (101, 206));
    let p = as_given(&inst, &c);
    let s = solve_vrp(&p, &VrpOptions::default());
    check_solution(&p, &s).unwrap();
    assert!(s.length <= 27_591.0 * 1.02, "length {}", s.length);
    assert!(
        s.length < s.first_length,
        "the trials must improve the first plan"
    );
    let none = solve_vrp(&p, &options(0, 1));
    assert!(
        none.length > 27_591.0 * 1.02,
        "local search alone: {}",
        none.length
    );
}

#[test]
fn a_trip_limit_is_kept_even_when_it_costs_distance() {
    // Four customers on a line; the trip limit allows at most two per trip.
    let c = costs(&[
        (0.0, 0.0),
        (100.0, 0.0),
        (110.0, 0.0),
        (120.0, 0.0),
        (130.0, 0.0),
    ]);
    let free = VrpProblem::unit(&c, 4, TripLimit::Unlimited).unwrap();
    let s = solve_vrp(&free, &options(200, 1));
    assert_eq!(s.trips.len(), 1);
    let limited =
        VrpProblem::unit(&c, 4, TripLimit::ByStops(vec![1e9, 1e9, 1e9, 0.0, 0.0])).unwrap();
    let s = solve_vrp(&limited, &options(200, 1));
    check_solution(&limited, &s).unwrap();
    assert_eq!(s.trips.len(), 2);
    assert!(s.trips.iter().all(|t| t.len() <= 2));
}

#[test]
fn a_customer_too_far_for_any_trip_is_listed_not_planned() {
    let c = costs(&[(0.0, 0.0), (10.0, 0.0), (5000.0, 0.0)]);
    let p = VrpProblem::unit(&c, 4, TripLimit::ByStops(vec![1000.0; 5])).unwrap();
    let s = solve_vrp(&p, &options(10, 1));
    assert_eq!(s.unservable, vec![2]);
    assert_eq!(s.trips, vec![vec![1]]);
    check_solution(&p, &s).unwrap();
}

#[test]
fn bad_instances_are_refused_with_reasons() {
    let c = costs(&[(0.0, 0.0), (10.0, 0.0)]);
    assert!(VrpProblem::new(&c, vec![0], 4, TripLimit::Unlimited).is_err());
    assert!(VrpProblem::new(&c, vec![0, 1], 0, TripLimit::Unlimited).is_err());
    let e = VrpProblem::new(&c, vec![0, 5], 4, TripLimit::Unlimited)
        .err()
        .unwrap();
    assert_eq!(
        e.to_string(),
        "customer 1 demands 5, more than the capacity 4"
    );
    let p = VrpProblem::unit(&c, 4, TripLimit::Unlimited).unwrap();
    let e = repair(&p, &[vec![1, 1]], 5).err().unwrap();
    assert!(e.to_string().contains("served twice"), "{e}");
}

#[test]
fn cvrplib_errors_name_the_line() {
    let cases = [
        (
            "NAME : x\nTYPE : CVRP\nDIMENSION : 2\nCAPACITY : 4\nNODE_COORD_SECTION\n1 0 0\n2 1 nan\n",
            Some(7),
            "finite coordinate",
        ),
        ("TYPE : TSP\n", Some(1), "TYPE must be CVRP"),
        ("DIMENSION : 2\nEDGE_WEIGHT_TYPE : GEO\n", Some(2), "EUC_2D"),
        (
            "DIMENSION : 2\nCAPACITY : 4\nNODE_COORD_SECTION\n1 0 0\n3 1 1\n",
            Some(5),
            "node id",
        ),
        (
            "DIMENSION : 2\nCAPACITY : 4\nNODE_COORD_SECTION\n1 0 0\n2 1 1\nDEMAND_SECTION\n1 0\n2 9\n",
            None,
            "more than the capacity",
        ),
        (
            "DIMENSION : 2\nNODE_COORD_SECTION\n1 0 0\n2 1 1\nDEMAND_SECTION\n1 0\n2 1\n",
            None,
            "CAPACITY",
        ),
        (
            "DIMENSION : 2\nCAPACITY : 4\nNODE_COORD_SECTION\n1 0 0\nDEMAND_SECTION\n1 0\n2 1\n",
            None,
            "no coordinates",
        ),
    ];
    for (text, line, needle) in cases {
        let e = cvrplib::parse(text)
            .err()
            .unwrap_or_else(|| panic!("accepted: {text}"));
        assert_eq!(e.line(), line, "{e}");
        assert!(e.to_string().contains(needle), "`{e}` lacks `{needle}`");
    }
}

#[test]
fn the_bound_is_below_every_plan_and_the_optimum() {
    let (inst, c) = x_n101_k25();
    let p = as_given(&inst, &c);
    let b = lower_bound(&p);
    assert!(b.value() < 27_591.0);
    assert!(
        b.value() > 0.7 * 27_591.0,
        "a bound this weak says nothing: {b:?}"
    );
    assert!(b.spanning_tree.is_some());
}
