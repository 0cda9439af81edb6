//! Scale: wall time of one `greedy` episode as customers and drones grow, against the paper
//! episode measured in the same process, and the peak memory of the largest episode.
//! Run with `cargo bench --bench scale` (figures and method in `docs/scale.md`).
//!
//! Every point is the paper world and aircraft with `drones` drones, as many chargers, and
//! `customers` customers placed uniformly and all ordered at the start, over a horizon of
//! 3,000 steps of 10 s (long enough for 1,000 drones to serve 100,000 customers; episodes
//! end as soon as every customer is served). An episode's time includes building it
//! (drawing the customers, building the indexes) and running it to the end.
//!
//! Times are the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), which other processes on a
//! shared machine do not inflate, with the wall time beside it; ratios and the n log n column
//! use CPU time (wall time where the clock is missing).
//!
//! The peak memory (VmHWM) of the 100,000-customer episode is measured in a child process
//! that runs only that episode, so nothing else in this process counts towards it.

#[path = "shared/scale_world.rs"]
mod scale_world;

use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_policies::Greedy;
use scale_world::scale_scenario as scenario;
use std::hint::black_box;
use std::process::Command;
use std::time::Instant;

/// The binary's allocator (as in `src/main.rs`), so the figures match `safegpt`.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Set in the child process to `customers,drones`: run that one episode and print VmHWM.
const CHILD_ENV: &str = "SAFEGPT_SCALE_BENCH_CHILD";

/// The budget for the 1,000-drone, 10,000-customer episode, seconds.
const BUDGET_10K_S: f64 = 1.0;
/// The budget for the peak memory of the 100,000-customer episode, bytes.
const BUDGET_MEMORY_BYTES: u64 = 1 << 30;

/// What one episode produced, for the table.
struct Run {
    /// CPU time of this thread (wall time without a thread CPU clock), seconds.
    seconds: f64,
    wall_s: f64,
    delivered: u32,
    events: u64,
    end_s: f64,
}

/// Builds and runs one episode of `s`.
fn episode(s: &Scenario) -> Run {
    let (start, cpu_start) = (Instant::now(), cpu_ns());
    let out = Simulation::new(s, SimOptions::default())
        .expect("valid scale scenario")
        .run_to_end(&mut Greedy);
    let wall_s = start.elapsed().as_secs_f64();
    let seconds = match (cpu_start, cpu_ns()) {
        (Some(a), Some(b)) => (b - a) as f64 * 1e-9,
        _ => wall_s,
    };
    let report = black_box(out.report);
    Run {
        seconds,
        wall_s,
        delivered: report.delivered,
        events: report.events_processed,
        end_s: report.end_s,
    }
}

/// The fastest of `reps` runs of `s`.
fn best_of(s: &Scenario, reps: u32) -> Run {
    let mut best = episode(s);
    for _ in 1..reps {
        let run = episode(s);
        if run.seconds < best.seconds {
            best = run;
        }
    }
    best
}

/// CPU time of the calling thread so far, nanoseconds (`CLOCK_THREAD_CPUTIME_ID`, exact to
/// the nanosecond; `/proc/thread-self/schedstat` lags by up to a scheduler tick, which read
/// 0 ms for a 3 ms episode on a quiet machine).
fn cpu_ns() -> Option<u64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then(|| ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64)
}

/// Peak resident memory of this process (VmHWM), bytes.
fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The child: one episode, then its peak memory on stdout.
fn child(spec: &str) {
    let mut parts = spec
        .split(',')
        .map(|p| p.parse::<u32>().expect("customers,drones"));
    let (customers, drones) = (parts.next().unwrap(), parts.next().unwrap());
    let run = episode(&scenario(customers, drones));
    println!(
        "{} {} {}",
        peak_memory_bytes().unwrap_or(0),
        run.delivered,
        run.seconds
    );
}

/// Runs one episode in a child process; returns its peak memory in bytes.
fn peak_memory_of(customers: u32, drones: u32) -> Option<u64> {
    let exe = std::env::current_exe().ok()?;
    let out = Command::new(exe)
        .env(CHILD_ENV, format!("{customers},{drones}"))
        .output()
        .ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    text.split_whitespace().next()?.parse().ok()
}

fn mib(bytes: u64) -> f64 {
    bytes as f64 / (1024.0 * 1024.0)
}

fn main() {
    if let Ok(spec) = std::env::var(CHILD_ENV) {
        child(&spec);
        return;
    }
    if std::env::args().any(|a| a == "--test" || a == "--list") {
        return;
    }

    // Baseline: the paper episode (10 drones, 100 customers), many times, best of three.
    let paper = Scenario::paper();
    let episodes = 2_000u32;
    let (mut baseline_s, mut baseline_wall_s) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..3 {
        let (mut cpu, mut wall) = (0.0, 0.0);
        for _ in 0..episodes {
            let run = episode(&paper);
            black_box(run.delivered);
            cpu += run.seconds;
            wall += run.wall_s;
        }
        baseline_s = baseline_s.min(cpu / f64::from(episodes));
        baseline_wall_s = baseline_wall_s.min(wall / f64::from(episodes));
    }
    println!(
        "baseline: paper episode under greedy, {:.1} us CPU, {:.1} us wall (best of 3 x {episodes})",
        baseline_s * 1e6,
        baseline_wall_s * 1e6
    );
    println!();

    let header = format!(
        "{:>9} {:>6} {:>10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>12}",
        "customers",
        "drones",
        "delivered",
        "end s",
        "events",
        "cpu ms",
        "wall ms",
        "x paper",
        "t/(n log n)"
    );

    println!(
        "customers at 1,000 drones (t/(n log n) relative to the 1k point; flat or falling = n log n or better)"
    );
    println!("{header}");
    let mut first: Option<f64> = None;
    let mut ten_k = None;
    for (customers, reps) in [(1_000u32, 5u32), (10_000, 3), (100_000, 1)] {
        let run = best_of(&scenario(customers, 1000), reps);
        let n = f64::from(customers);
        let per = run.seconds / (n * n.log2());
        let rel = per / *first.get_or_insert(per);
        if customers == 10_000 {
            ten_k = Some((run.seconds, run.wall_s));
        }
        println!(
            "{customers:>9} {:>6} {:>10} {:>9.0} {:>9} {:>9.1} {:>9.1} {:>9.0} {:>12.2}",
            1000,
            run.delivered,
            run.end_s,
            run.events,
            run.seconds * 1e3,
            run.wall_s * 1e3,
            run.seconds / baseline_s,
            rel
        );
    }
    println!();

    println!("drones at 10,000 customers");
    println!("{header}");
    for (drones, reps) in [(10u32, 3u32), (100, 3), (1_000, 3)] {
        let run = best_of(&scenario(10_000, drones), reps);
        println!(
            "{:>9} {drones:>6} {:>10} {:>9.0} {:>9} {:>9.1} {:>9.1} {:>9.0} {:>12}",
            10_000,
            run.delivered,
            run.end_s,
            run.events,
            run.seconds * 1e3,
            run.wall_s * 1e3,
            run.seconds / baseline_s,
            "-"
        );
    }
    println!();

    if let Some((cpu, wall)) = ten_k {
        let verdict = if cpu.max(wall) <= BUDGET_10K_S {
            "within"
        } else {
            "OVER"
        };
        println!(
            "1,000 drones, 10,000 customers: {:.0} ms CPU, {:.0} ms wall ({verdict} the {BUDGET_10K_S} s budget)",
            cpu * 1e3,
            wall * 1e3
        );
    }
    match peak_memory_of(100_000, 1000) {
        Some(bytes) => {
            let verdict = if bytes <= BUDGET_MEMORY_BYTES {
                "within"
            } else {
                "OVER"
            };
            println!(
                "1,000 drones, 100,000 customers: peak memory {:.1} MiB (VmHWM of a child process; {verdict} the 1 GiB budget)",
                mib(bytes)
            );
        }
        None => println!("peak memory: not available (no /proc/self/status?)"),
    }
}
