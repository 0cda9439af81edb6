//! The exact solvers against brute force, and the public solve functions on small instances.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use safegpt_engine::routing::{
    Costs, EuclideanCosts, MAX_EXACT_NODES, MatrixCosts, Rounding, RoutingError, SolverOptions,
    exact_closed, exact_open, is_permutation, solve_closed, solve_open, tour_length,
};

fn random_points(n: usize, rng: &mut Pcg64Mcg) -> EuclideanCosts {
    let xs = (0..n).map(|_| rng.random::<f64>() * 1000.0).collect();
    let ys = (0..n).map(|_| rng.random::<f64>() * 1000.0).collect();
    EuclideanCosts::new(xs, ys, Rounding::None).unwrap()
}

/// A random symmetric matrix that need not satisfy the triangle inequality.
fn random_matrix(n: usize, rng: &mut Pcg64Mcg) -> MatrixCosts {
    let mut cells = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            let c = (rng.random::<f64>() * 100.0).round();
            cells[i * n + j] = c;
            cells[j * n + i] = c;
        }
    }
    MatrixCosts::new(cells).unwrap()
}

/// Every order of `rest`, by Heap's algorithm.
fn for_each_permutation(rest: &mut [usize], f: &mut dyn FnMut(&[usize])) {
    let n = rest.len();
    let mut c = vec![0; n];
    f(rest);
    let mut i = 0;
    while i < n {
        if c[i] < i {
            if i % 2 == 0 {
                rest.swap(0, i);
            } else {
                rest.swap(c[i], i);
            }
            f(rest);
            c[i] += 1;
            i = 0;
        } else {
            c[i] = 0;
            i += 1;
        }
    }
}

fn brute_closed<C: Costs>(c: &C) -> f64 {
    let n = c.len();
    if n <= 1 {
        return 0.0;
    }
    let mut rest: Vec<usize> = (1..n).collect();
    let mut best = f64::INFINITY;
    let mut order = vec![0; n];
    for_each_permutation(&mut rest, &mut |p| {
        order[1..].copy_from_slice(p);
        best = best.min(tour_length(c, &order, true));
    });
    best
}

fn brute_open<C: Costs>(c: &C, start: usize, end: Option<usize>) -> f64 {
    let n = c.len();
    let mut rest: Vec<usize> = (0..n).filter(|&v| v != start).collect();
    let mut best = f64::INFINITY;
    let mut order = vec![start; n];
    for_each_permutation(&mut rest, &mut |p| {
        if end.is_some_and(|e| p.last() != Some(&e)) {
            return;
        }
        order[1..].copy_from_slice(p);
        best = best.min(tour_length(c, &order, false));
    });
    best
}

#[test]
fn exact_closed_equals_brute_force_up_to_nine_stops() {
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    for n in 1..=9 {
        let trials = if n <= 7 { 20 } else { 4 };
        for _ in 0..trials {
            let p = random_points(n, &mut rng);
            let t = exact_closed(&p).unwrap();
            assert!(is_permutation(t.order(), n));
            assert_eq!(t.order()[0], 0);
            assert!((t.length() - brute_closed(&p)).abs() < 1e-7, "n={n}");
            let m = random_matrix(n, &mut rng);
            let t = exact_closed(&m).unwrap();
            assert_eq!(t.length(), brute_closed(&m), "matrix n={n}");
        }
    }
}

#[test]
fn exact_open_equals_brute_force_with_free_and_fixed_ends() {
    let mut rng = Pcg64Mcg::seed_from_u64(2);
    for n in 2..=8 {
        for _ in 0..6 {
            let p = random_points(n, &mut rng);
            let start = rng.random_range(0..n);
            let end = (start + 1 + rng.random_range(0..n - 1)) % n;
            let free = exact_open(&p, start, None).unwrap();
            assert_eq!(free.order()[0], start);
            assert!(!free.is_closed());
            assert!((free.length() - brute_open(&p, start, None)).abs() < 1e-7);
            let fixed = exact_open(&p, start, Some(end)).unwrap();
            assert_eq!(fixed.order()[0], start);
            assert_eq!(*fixed.order().last().unwrap(), end);
            assert!((fixed.length() - brute_open(&p, start, Some(end))).abs() < 1e-7);
        }
    }
}

#[test]
fn held_karp_solves_twelve_stops_on_a_circle() {
    // Points on a circle, listed in a scrambled order: the optimum is the angular order.
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    for _ in 0..3 {
        let n = 12;
        let mut angles: Vec<f64> = (0..n)
            .map(|_| rng.random::<f64>() * std::f64::consts::TAU)
            .collect();
        angles.sort_by(f64::total_cmp);
        let mut labels: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            labels.swap(i, rng.random_range(0..=i));
        }
        let mut xs = vec![0.0; n];
        let mut ys = vec![0.0; n];
        for (k, &a) in angles.iter().enumerate() {
            xs[labels[k]] = 100.0 * a.cos();
            ys[labels[k]] = 100.0 * a.sin();
        }
        let c = EuclideanCosts::new(xs, ys, Rounding::None).unwrap();
        let hull: f64 = tour_length(&c, &labels, true);
        let t = exact_closed(&c).unwrap();
        assert!((t.length() - hull).abs() < 1e-9, "{} vs {hull}", t.length());
        // The default options route 12 stops exactly too.
        let s = solve_closed(&c, &SolverOptions::default());
        assert!((s.length() - hull).abs() < 1e-9);
    }
}

#[test]
fn held_karp_twelve_is_never_beaten_by_local_search() {
    let mut rng = Pcg64Mcg::seed_from_u64(4);
    let heuristic_only = SolverOptions {
        exact_up_to: 0,
        iterations: Some(300),
        ..SolverOptions::default()
    };
    for _ in 0..3 {
        let p = random_points(12, &mut rng);
        let exact = exact_closed(&p).unwrap().length();
        let h = solve_closed(&p, &heuristic_only).length();
        assert!(exact <= h + 1e-9, "{exact} > {h}");
    }
}

#[test]
fn limits_and_bad_endpoints_are_errors() {
    let mut rng = Pcg64Mcg::seed_from_u64(5);
    let p = random_points(MAX_EXACT_NODES + 1, &mut rng);
    assert!(matches!(
        exact_closed(&p),
        Err(RoutingError::TooLargeForExact { nodes: 17, max: 16 })
    ));
    let p = random_points(5, &mut rng);
    let opts = SolverOptions::default();
    assert!(matches!(
        solve_open(&p, 5, None, &opts),
        Err(RoutingError::BadEndpoints { .. })
    ));
    assert!(matches!(
        solve_open(&p, 1, Some(1), &opts),
        Err(RoutingError::BadEndpoints { .. })
    ));
    assert!(matches!(
        solve_open(&p, 1, Some(9), &opts),
        Err(RoutingError::BadEndpoints { .. })
    ));
}

#[test]
fn degenerate_sizes_are_handled() {
    for n in 0..=3 {
        let c = EuclideanCosts::new(vec![1.0; n], vec![2.0; n], Rounding::None).unwrap();
        let t = solve_closed(&c, &SolverOptions::default());
        assert!(is_permutation(t.order(), n));
        assert_eq!(t.length(), 0.0);
    }
}

#[test]
fn heuristic_open_paths_keep_their_ends() {
    let mut rng = Pcg64Mcg::seed_from_u64(6);
    for &n in &[13usize, 40, 150] {
        let p = random_points(n, &mut rng);
        for end in [None, Some(n - 1)] {
            let t = solve_open(
                &p,
                3,
                end,
                &SolverOptions {
                    iterations: Some(200),
                    ..SolverOptions::default()
                },
            )
            .unwrap();
            assert!(is_permutation(t.order(), n));
            assert_eq!(t.order()[0], 3);
            if let Some(e) = end {
                assert_eq!(*t.order().last().unwrap(), e);
            }
            // No worse than the closed tour opened at the start (a valid path from 3).
            let closed = solve_closed(&p, &SolverOptions::default());
            let at = closed.order().iter().position(|&v| v == 3).unwrap();
            let mut o = closed.order()[at..].to_vec();
            o.extend_from_slice(&closed.order()[..at]);
            if end.is_none() {
                assert!(t.length() <= tour_length(&p, &o, false) + 1e-6);
            }
        }
    }
    // Small open instances go to the exact solver and agree with brute force.
    let p = random_points(8, &mut rng);
    let t = solve_open(&p, 2, Some(5), &SolverOptions::default()).unwrap();
    assert!((t.length() - brute_open(&p, 2, Some(5))).abs() < 1e-7);
}

#[test]
fn heuristic_open_matches_exact_on_small_instances() {
    // With the exact solver switched off, the dummy-node construction still finds good paths.
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    let opts = SolverOptions {
        exact_up_to: 0,
        iterations: Some(500),
        ..SolverOptions::default()
    };
    for _ in 0..5 {
        let p = random_points(9, &mut rng);
        let exact = exact_open(&p, 0, Some(8)).unwrap().length();
        let h = solve_open(&p, 0, Some(8), &opts).unwrap();
        assert_eq!(h.order()[0], 0);
        assert_eq!(h.order()[8], 8);
        assert!(
            h.length() <= exact * 1.05 + 1e-9,
            "{} vs {exact}",
            h.length()
        );
    }
}

#[test]
fn a_matrix_of_costs_solves_to_the_same_tour_as_the_costs_themselves() {
    let mut rng = Pcg64Mcg::seed_from_u64(41);
    let points = random_points(9, &mut rng);
    let matrix = MatrixCosts::from_costs(&points);
    for i in 0..9 {
        for j in 0..9 {
            assert_eq!(matrix.cost(i, j), points.cost(i, j), "({i}, {j})");
        }
    }
    let options = SolverOptions::default();
    let direct = solve_closed(&points, &options);
    let via_matrix = solve_closed(&matrix, &options);
    assert_eq!(direct.order(), via_matrix.order());
    let order = via_matrix.clone().into_order();
    assert_eq!(order, via_matrix.order());
    assert!(is_permutation(&order, 9));
}
