//! The fleet planner's speed: planning `paper.scn` (seeds 1-10) and `metro_scale.scn`, and
//! re-planning one arriving order into the metro plan, each against the construction and
//! first local search of the same instance measured in the same process.
//! Run with `cargo bench --bench vrp` (figures in `docs/routing.md`).
//!
//! Times are the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), which other processes on a
//! shared machine do not inflate.

use safegpt_engine::demand;
use safegpt_engine::geometry::Point;
use safegpt_engine::routing::vrp::{
    TripLimit, VrpOptions, VrpProblem, WorldCosts, check_solution, repair, solve_vrp,
};
use safegpt_engine::scenario::Scenario;
use safegpt_engine::world::World;
use std::hint::black_box;
use std::path::Path;

fn cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid timespec for the call to write into.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc == 0 {
        ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
    } else {
        f64::NAN
    }
}

fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let start = cpu_s();
    let out = f();
    (out, cpu_s() - start)
}

fn scenario(file: &str, seed: u64) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(file);
    let mut s = safegpt_dsl::load_file(&path, &[])
        .expect("the scenario loads")
        .scenario;
    s.seed = seed;
    s
}

/// The scenario's customers, costs, capacity and trip limit.
fn instance(s: &Scenario) -> (Vec<Point>, WorldCosts, u32, TripLimit) {
    let world = World::new(s);
    let points: Vec<Point> = demand::generate(s).iter().map(|c| c.position).collect();
    let costs = WorldCosts::new(&world, &points).expect("routable");
    let (capacity, limit) = TripLimit::of_fleet(&world.aircraft).expect("an aircraft");
    (points, costs, capacity, limit)
}

fn main() {
    let defaults = VrpOptions::default();
    let quick = VrpOptions {
        iterations: 0,
        ..VrpOptions::default()
    };
    println!(
        "| instance | construction + local search [s] | planner at defaults [s] | ratio | closed trips [m] |"
    );
    println!("|---|---|---|---|---|");
    let mut worst: f64 = 0.0;
    for seed in 1..=10 {
        let s = scenario("paper.scn", seed);
        let (_, costs, cap, limit) = instance(&s);
        let p = VrpProblem::unit(&costs, cap, limit).unwrap();
        let (_, base) = timed(|| black_box(solve_vrp(&p, &quick)));
        let (plan, full) = timed(|| black_box(solve_vrp(&p, &defaults)));
        check_solution(&p, &plan).unwrap();
        worst = worst.max(full);
        println!(
            "| paper seed {seed} | {base:.4} | {full:.3} | {:.0} | {:.0} |",
            full / base,
            plan.length
        );
    }
    println!("\nslowest paper plan: {worst:.3} s (target: at most 1 s)\n");

    let s = scenario("metro_scale.scn", 1);
    let (points, costs, cap, limit) = instance(&s);
    let p = VrpProblem::unit(&costs, cap, limit.clone()).unwrap();
    let (first, base) = timed(|| black_box(solve_vrp(&p, &quick)));
    let (plan, full) = timed(|| black_box(solve_vrp(&p, &defaults)));
    check_solution(&p, &plan).unwrap();
    println!(
        "| metro_scale (10,000 customers) | construction + local search [s] | planner at defaults [s] |"
    );
    println!("|---|---|---|");
    println!("| plan | {base:.3} | {full:.3} |");
    println!(
        "\nplan lengths: {:.0} m after local search, {:.0} m at defaults (target: a complete plan in at most 10 s)\n",
        first.length, plan.length
    );

    // One order arrives: the plan without customer `c`, repaired with it inserted.
    let mut times = Vec::new();
    for c in [1usize, 2_500, 5_000, 7_500, 10_000] {
        let partial: Vec<Vec<usize>> = plan
            .trips
            .iter()
            .map(|t| t.iter().copied().filter(|&x| x != c).collect::<Vec<_>>())
            .filter(|t| !t.is_empty())
            .collect();
        let (fixed, t) = timed(|| black_box(repair(&p, &partial, defaults.neighbours).unwrap()));
        check_solution(&p, &fixed).unwrap();
        times.push(t);
    }
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    let max = times.iter().copied().fold(0.0, f64::max);
    println!(
        "re-planning one arrival into the metro plan ({} customers): mean {:.2} ms, max {:.2} ms over {} arrivals, {:.4} of the construction's time (target: at most 10 ms)",
        points.len(),
        1e3 * mean,
        1e3 * max,
        times.len(),
        mean / base
    );
}
