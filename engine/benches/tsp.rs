//! Routing benchmark: prints a table of solver times and tour quality.
//!
//! `cargo bench -p safegpt-engine --bench tsp` (release). Environment knobs:
//! `TSP_BENCH_REF_SECS` (default 10): the length of the long iterated search that sets the
//! best known tour of each random instance; `TSP_BENCH_QUICK=1`: fewer seeds and a 2 s
//! reference, for a smoke run.
//!
//! All runs are single-threaded. Gaps are percent above the TSPLIB optimum (nint lengths) or,
//! for random instances, above the best tour found by the long iterated search.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use safegpt_engine::geometry::{Polygon, Zone, point};
use safegpt_engine::routing::{
    EuclideanCosts, ObstaclePaths, Rounding, SolverOptions, exact_closed, solve_closed, tsplib,
};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn random_costs(n: usize, seed: u64) -> EuclideanCosts {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let xs = (0..n).map(|_| rng.random::<f64>() * 1000.0).collect();
    let ys = (0..n).map(|_| rng.random::<f64>() * 1000.0).collect();
    EuclideanCosts::new(xs, ys, Rounding::None).expect("finite")
}

/// Mean wall time of `f` over enough repetitions to fill about `target`.
fn time_per_call<T>(target: Duration, mut f: impl FnMut() -> T) -> Duration {
    let t0 = Instant::now();
    black_box(f());
    let once = t0.elapsed().max(Duration::from_nanos(20));
    let reps = (target.as_secs_f64() / once.as_secs_f64()).clamp(1.0, 5e6) as u32;
    let t0 = Instant::now();
    for _ in 0..reps {
        black_box(f());
    }
    t0.elapsed() / reps
}

fn fmt_dur(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 1e-6 {
        format!("{:.0} ns", s * 1e9)
    } else if s < 1e-3 {
        format!("{:.2} µs", s * 1e6)
    } else if s < 1.0 {
        format!("{:.2} ms", s * 1e3)
    } else {
        format!("{:.2} s", s)
    }
}

fn gap(len: f64, best: f64) -> f64 {
    100.0 * (len / best - 1.0)
}

fn tsplib_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/tsplib")
}

fn exact_section() {
    println!("## Exact solver (closed tour from node 0), mean per solve over random instances\n");
    println!("| stops | time | target |");
    println!("|---|---|---|");
    for n in 2..=12 {
        let instances: Vec<EuclideanCosts> = (0..16).map(|s| random_costs(n, 1000 + s)).collect();
        let mut k = 0;
        let t = time_per_call(Duration::from_millis(200), || {
            k = (k + 1) % instances.len();
            exact_closed(&instances[k]).expect("small").length()
        });
        let target = match n {
            5 => "< 2 µs",
            12 => "< 0.1 ms (research note)",
            _ => "",
        };
        println!("| {n} | {} | {target} |", fmt_dur(t));
    }
    println!();
}

fn visibility_section() {
    println!("## Visibility-graph paths (1 km square, 6 circles of 32 sides + 3 polygons)\n");
    let mut zones: Vec<Zone> = [
        (200.0, 200.0, 60.0),
        (500.0, 300.0, 80.0),
        (800.0, 250.0, 50.0),
        (300.0, 700.0, 70.0),
        (650.0, 650.0, 90.0),
        (850.0, 850.0, 40.0),
    ]
    .iter()
    .map(|&(x, y, r)| Zone::Circle {
        center: point(x, y),
        radius_m: r,
    })
    .collect();
    zones.push(Zone::Polygon(Polygon {
        vertices: vec![
            point(100.0, 450.0),
            point(250.0, 450.0),
            point(250.0, 520.0),
            point(100.0, 520.0),
        ],
    }));
    zones.push(Zone::Polygon(Polygon {
        vertices: vec![
            point(480.0, 480.0),
            point(560.0, 430.0),
            point(600.0, 540.0),
        ],
    }));
    zones.push(Zone::Polygon(Polygon {
        vertices: vec![
            point(700.0, 420.0),
            point(900.0, 420.0),
            point(900.0, 460.0),
            point(760.0, 460.0),
            point(760.0, 560.0),
            point(700.0, 560.0),
        ],
    }));
    let t0 = Instant::now();
    let paths = ObstaclePaths::new(&zones);
    let build = t0.elapsed();
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    let mut pairs = Vec::new();
    while pairs.len() < 200 {
        let a = point(rng.random::<f64>() * 1000.0, rng.random::<f64>() * 1000.0);
        let b = point(rng.random::<f64>() * 1000.0, rng.random::<f64>() * 1000.0);
        if paths.inside_zone(&a).is_none()
            && paths.inside_zone(&b).is_none()
            && !paths.is_clear(&a, &b)
        {
            pairs.push((a, b));
        }
    }
    let mut k = 0;
    let t_len = time_per_call(Duration::from_millis(300), || {
        k = (k + 1) % pairs.len();
        paths
            .length_m(&pairs[k].0, &pairs[k].1)
            .map(|l| l as u64)
            .unwrap_or(0)
    });
    let t_path = time_per_call(Duration::from_millis(300), || {
        k = (k + 1) % pairs.len();
        paths
            .path(&pairs[k].0, &pairs[k].1)
            .map(|p| p.waypoints.len())
            .unwrap_or(0)
    });
    let stops: Vec<_> = (0..101)
        .map(|_| {
            loop {
                let p = point(rng.random::<f64>() * 1000.0, rng.random::<f64>() * 1000.0);
                if paths.inside_zone(&p).is_none() {
                    break p;
                }
            }
        })
        .collect();
    let t_matrix = time_per_call(Duration::from_millis(300), || {
        paths.distance_matrix(&stops).map(|m| m.cells().len())
    });
    println!(
        "| item | time |\n|---|---|\n| build ({} waypoints, {} visibility edges) | {} |\n| blocked-pair length query (all-pairs table) | {} |\n| blocked-pair path query (petgraph A*) | {} |\n| 101 x 101 leg matrix | {} |\n",
        paths.graph().node_count(),
        paths.graph().edge_count(),
        fmt_dur(build),
        fmt_dur(t_len),
        fmt_dur(t_path),
        fmt_dur(t_matrix)
    );
}

fn tsplib_section() {
    println!("## TSPLIB (nint lengths): gap above the optimum\n");
    println!("| instance | n | optimum | local search | time | gap | ILS 100 ms | gap |");
    println!("|---|---|---|---|---|---|---|---|");
    let cases = [
        ("berlin52", 7542.0),
        ("kroA100", 21282.0),
        ("ch150", 6528.0),
        ("a280", 2579.0),
        ("pcb442", 50778.0),
    ];
    let (mut sum_ls, mut sum_ils) = (0.0, 0.0);
    for (name, opt) in cases {
        let text =
            std::fs::read_to_string(tsplib_dir().join(format!("{name}.tsp"))).expect("tsplib file");
        let inst = tsplib::parse(&text).expect("valid");
        let costs = inst.costs();
        let ls = solve_closed(&costs, &SolverOptions::default());
        let t_ls = time_per_call(Duration::from_millis(100), || {
            solve_closed(&costs, &SolverOptions::default()).length()
        });
        let ils = solve_closed(
            &costs,
            &SolverOptions::with_time_limit(Duration::from_millis(100)),
        );
        let (g_ls, g_ils) = (gap(ls.length(), opt), gap(ils.length(), opt));
        sum_ls += g_ls;
        sum_ils += g_ils;
        println!(
            "| {name} | {} | {opt} | {} | {} | {g_ls:.2} % | {} | {g_ils:.2} % |",
            inst.len(),
            ls.length(),
            fmt_dur(t_ls),
            ils.length()
        );
    }
    println!(
        "| **mean** | | | | | **{:.2} %** (target <= 3 %) | | **{:.2} %** (target <= 1 %) |\n",
        sum_ls / 5.0,
        sum_ils / 5.0
    );
}

fn random_section(quick: bool) {
    let ref_secs: f64 = std::env::var("TSP_BENCH_REF_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(if quick { 2.0 } else { 10.0 });
    let seeds: Vec<u64> = if quick { vec![1] } else { vec![1, 2, 3] };
    println!("## Uniform random n = 1,000 (best known: {ref_secs} s iterated search, seed 99)\n");
    println!("| seed | best known | local opt. time | local opt. gap | 100 ms ILS gap |");
    println!("|---|---|---|---|---|");
    let (mut g_ls, mut g_ils, mut t_sum) = (0.0, 0.0, Duration::ZERO);
    for &seed in &seeds {
        let costs = random_costs(1000, seed);
        let best = solve_closed(
            &costs,
            &SolverOptions {
                seed: 99,
                ..SolverOptions::with_time_limit(Duration::from_secs_f64(ref_secs))
            },
        )
        .length();
        let ls = solve_closed(&costs, &SolverOptions::default()).length();
        let t = time_per_call(Duration::from_millis(300), || {
            solve_closed(&costs, &SolverOptions::default()).length()
        });
        let ils = solve_closed(
            &costs,
            &SolverOptions::with_time_limit(Duration::from_millis(100)),
        )
        .length();
        let best = best.min(ls).min(ils);
        g_ls += gap(ls, best);
        g_ils += gap(ils, best);
        t_sum += t;
        println!(
            "| {seed} | {best:.1} | {} | {:.2} % | {:.2} % |",
            fmt_dur(t),
            gap(ls, best),
            gap(ils, best)
        );
    }
    let k = seeds.len() as f64;
    println!(
        "| **mean** | | **{}** (target <= 5 ms) | **{:.2} %** (target <= 4.5 %) | **{:.2} %** (target <= 2 %) |\n",
        fmt_dur(t_sum / seeds.len() as u32),
        g_ls / k,
        g_ils / k
    );

    println!(
        "## Uniform random n = 10,000: local optimum (greedy edge + 2-opt + 3-opt + Or-opt)\n"
    );
    println!("| seed | time | length | vs. 0.7124 sqrt(n A) |");
    println!("|---|---|---|---|");
    for &seed in &seeds {
        let costs = random_costs(10_000, seed);
        let t0 = Instant::now();
        let len = solve_closed(&costs, &SolverOptions::default()).length();
        let t = t0.elapsed();
        let t2 = {
            let t0 = Instant::now();
            black_box(solve_closed(&costs, &SolverOptions::default()).length());
            t0.elapsed()
        };
        // Beardwood-Halton-Hammersley constant, asymptotic, no boundary correction.
        let bhh = 0.7124 * (10_000.0f64 * 1e6).sqrt();
        println!(
            "| {seed} | {} (target <= 100 ms) | {len:.0} | {:+.1} % |",
            fmt_dur(t.min(t2)),
            gap(len, bhh)
        );
    }
    println!();
}

fn main() {
    // `cargo bench` passes `--bench`; any other argument is a filter on section names.
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let want = |s: &str| filter.is_empty() || filter.iter().any(|f| s.contains(f.as_str()));
    let quick = std::env::var("TSP_BENCH_QUICK").is_ok_and(|v| v == "1");
    println!("# safegpt-engine routing benchmark (single thread, wall-clock times)\n");
    if want("exact") {
        exact_section();
    }
    if want("visibility") {
        visibility_section();
    }
    if want("tsplib") {
        tsplib_section();
    }
    if want("random") {
        random_section(quick);
    }
}
