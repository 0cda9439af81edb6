//! Property tests of the local searches and the heuristic solver.

use proptest::prelude::*;
use safegpt_engine::routing::{
    EuclideanCosts, MatrixCosts, Rounding, SolverOptions, is_permutation, or_opt, or_two_opt,
    solve_closed, tour_length, two_opt,
};

/// Points on a coarse grid (so duplicates and ties happen) or spread freely.
fn instance() -> impl Strategy<Value = (EuclideanCosts, Vec<usize>)> {
    (5usize..70, any::<bool>(), any::<bool>()).prop_flat_map(|(n, coarse, nint)| {
        let coord = if coarse {
            (0u32..6).prop_map(|v| v as f64 * 10.0).boxed()
        } else {
            (0.0f64..1000.0).boxed()
        };
        (
            proptest::collection::vec(coord.clone(), n),
            proptest::collection::vec(coord, n),
            Just((0..n).collect::<Vec<usize>>()).prop_shuffle(),
            Just(nint),
        )
            .prop_map(|(xs, ys, order, nint)| {
                let r = if nint { Rounding::Nint } else { Rounding::None };
                (EuclideanCosts::new(xs, ys, r).unwrap(), order)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn two_opt_never_lengthens_and_keeps_a_permutation((costs, start) in instance(), k in 1usize..12) {
        let before = tour_length(&costs, &start, true);
        let mut order = start.clone();
        let after = two_opt(&costs, &mut order, k);
        prop_assert!(is_permutation(&order, start.len()));
        prop_assert_eq!(order[0], start[0]);
        prop_assert!(after <= before + 1e-9, "{} > {}", after, before);
        prop_assert!((after - tour_length(&costs, &order, true)).abs() < 1e-9);
    }

    #[test]
    fn or_opt_never_lengthens_and_keeps_a_permutation((costs, start) in instance(), k in 1usize..12) {
        let before = tour_length(&costs, &start, true);
        let mut order = start.clone();
        let after = or_opt(&costs, &mut order, k);
        prop_assert!(is_permutation(&order, start.len()));
        prop_assert!(after <= before + 1e-9, "{} > {}", after, before);
        let mut both = start.clone();
        let after_both = or_two_opt(&costs, &mut both, k);
        prop_assert!(is_permutation(&both, start.len()));
        prop_assert!(after_both <= before + 1e-9);
    }

    #[test]
    fn solver_returns_a_tour_from_node_zero((costs, _start) in instance(), iterations in 0u64..200, seed in any::<u64>()) {
        let opts = SolverOptions { iterations: Some(iterations), seed, exact_up_to: 0, ..SolverOptions::default() };
        let t = solve_closed(&costs, &opts);
        prop_assert!(is_permutation(t.order(), costs.xs().len()));
        prop_assert_eq!(t.order()[0], 0);
        prop_assert!((t.length() - tour_length(&costs, t.order(), true)).abs() < 1e-6);
    }
}

#[test]
fn two_opt_removes_every_crossing_of_a_square() {
    // 0-2-1-3 crosses itself; 2-opt must untangle it into the perimeter 40 (with a 5th point
    // at the centre of the bottom edge so the local search runs).
    let costs = EuclideanCosts::new(
        vec![0.0, 10.0, 10.0, 0.0, 5.0],
        vec![0.0, 10.0, 0.0, 10.0, 0.0],
        Rounding::None,
    )
    .unwrap();
    let mut order = vec![0, 1, 2, 3, 4];
    let len = two_opt(&costs, &mut order, 4);
    assert!((len - 40.0).abs() < 1e-9, "{len}: {order:?}");
}

#[test]
fn iterated_search_is_deterministic_for_a_seed_and_improves() {
    let n = 300;
    let mut s = 42u64;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 * 1000.0
    };
    let xs: Vec<f64> = (0..n).map(|_| next()).collect();
    let ys: Vec<f64> = (0..n).map(|_| next()).collect();
    let costs = EuclideanCosts::new(xs, ys, Rounding::None).unwrap();
    let local = solve_closed(&costs, &SolverOptions::default());
    let opts = SolverOptions {
        iterations: Some(400),
        seed: 9,
        ..SolverOptions::default()
    };
    let a = solve_closed(&costs, &opts);
    let b = solve_closed(&costs, &opts);
    assert_eq!(a.order(), b.order());
    assert!(a.length() <= local.length());
}

#[test]
fn matrix_costs_use_the_same_solver() {
    // A non-geometric metric: the solver falls back to sorted rows for candidate lists.
    let n = 40;
    let cells: Vec<f64> = (0..n * n)
        .map(|k| {
            let (i, j) = (k / n, k % n);
            if i == j {
                0.0
            } else {
                ((i * j + i + j) % 17 + 1) as f64
            }
        })
        .collect();
    let m = MatrixCosts::new(cells).unwrap();
    let t = solve_closed(
        &m,
        &SolverOptions {
            iterations: Some(100),
            ..SolverOptions::default()
        },
    );
    assert!(is_permutation(t.order(), n));
    let identity: Vec<usize> = (0..n).collect();
    assert!(t.length() <= tour_length(&m, &identity, true));
}
