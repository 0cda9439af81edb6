//! The shield's cost against the size of what it plans (issue 31). Run with
//! `cargo bench --bench shield_scale` (figures and method in `docs/scale.md`).
//!
//! 1. **Per decision.** One drone of `P` packages (4 to 512) among `2P` customers, all
//!    ordered at the start, in a 4 km square with `Z` no-fly zones (0, 3 or 12), for 100
//!    steps of 10 s. Every On-Device decision of `gpt_only`, `gpt_rules` and `safegpt` (the
//!    stand-in model) is timed on its own, with the packages aboard when it was asked (the
//!    fastest of three identical runs is kept). The
//!    shield's cost is a shielded policy's mean time per decision less `gpt_only`'s on the
//!    same world (the same stand-in model behind both). The table prints it with the growth
//!    exponent between neighbouring sizes, `log(t2 / t1) / log(P2 / P1)`; the issue asks for
//!    at most 2 (quadratic).
//! 2. **Per episode.** Issue 31's two large worlds (as filed, `benches/worlds/`, and as
//!    variants with the paper's 150 kWh battery and zones on a ring), every shipped scenario
//!    and the new maps under every policy, against `greedy` on the same world in the same process: the bound is
//!    `max(20 x greedy, 2 s)`. A policy that needs what the bench does not have (a cassette,
//!    a server) is listed as skipped with the reason.
//! 3. **Paths per world** (issue 32). The visibility graph and its all-pairs corner table are
//!    built once per zone set in a process (`ObstaclePaths::shared`), the legs between points
//!    lazily per episode (`engine::leg_memo`): the build time and table size against the zone
//!    corners, and what the memo holds after one `safegpt` episode (10 drones of 4 packages)
//!    against the customers, beside the size of a full matrix over them.

use safegpt_engine::geometry::{Polygon, Zone, point};
use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{
    Observation, PendingDecision, Policy, PolicyData, PolicyFailure, SectorDecision, StopDecision,
};
use safegpt_engine::scenario::{
    Arrivals, CustomerGroup, NoFlyZone, Placement, Scenario, WorldSpec,
};
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_policies::PolicyContext;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// The binary's allocator (as in `src/main.rs`), so the figures match `safegpt`.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Packages per drone in part 1.
const PACKAGES: [u32; 5] = [4, 16, 64, 256, 512];
/// No-fly zones in part 1.
const ZONES: [usize; 3] = [0, 3, 12];

/// A policy that times each `next_stop` of the one it wraps.
struct Timed {
    inner: Box<dyn Policy>,
    /// (packages aboard, seconds) per On-Device decision.
    stops: Vec<(u32, f64)>,
}

impl Policy for Timed {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        self.inner.assign_sector(obs, drone)
    }
    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let aboard = obs.drone(drone).map_or(0, |d| d.packages);
        let started = Instant::now();
        let d = self.inner.next_stop(obs, drone);
        self.stops.push((aboard, started.elapsed().as_secs_f64()));
        d
    }
    fn prepare(&mut self, obs: &Observation<'_>, pending: &[PendingDecision]) {
        self.inner.prepare(obs, pending)
    }
    fn decision_note(&mut self) -> Option<PolicyData> {
        self.inner.decision_note()
    }
    fn failure(&self) -> Option<PolicyFailure> {
        self.inner.failure()
    }
    fn episode_end(&mut self) {
        self.inner.episode_end()
    }
    fn episode_stats(&self) -> Option<PolicyData> {
        self.inner.episode_stats()
    }
}

/// `z` zones on a ring 1.2 km from the warehouse, circles and bars in turn.
fn zones(z: usize) -> Vec<NoFlyZone> {
    (0..z)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / z as f64;
            let (x, y) = (1200.0 * a.cos(), 1200.0 * a.sin());
            NoFlyZone {
                name: format!("z{i}"),
                zone: if i % 2 == 0 {
                    Zone::Circle {
                        center: point(x, y),
                        radius_m: 120.0,
                    }
                } else {
                    Zone::Polygon(Polygon {
                        vertices: vec![
                            point(x - 200.0, y - 60.0),
                            point(x + 200.0, y - 60.0),
                            point(x + 200.0, y + 60.0),
                            point(x - 200.0, y + 60.0),
                        ],
                    })
                },
            }
        })
        .collect()
}

/// One drone of `packages` among `customers`, in a 4 km square with `zones`.
fn world(drones: u32, packages: u32, customers: u64, zones: Vec<NoFlyZone>) -> Scenario {
    let mut s = Scenario::paper();
    s.world = WorldSpec::compass_square(2000.0);
    s.world.no_fly_zones = zones;
    s.aircraft[0].capacity_packages = packages;
    s.fleet[0].count = drones;
    s.customers.explicit.clear();
    s.customers.generated = vec![CustomerGroup {
        count: Some(customers),
        placement: Placement::Uniform { sector: None },
        arrivals: Arrivals::AtStart,
    }];
    s.horizon.duration_s = 1000.0;
    s
}

/// The On-Device decisions of the fastest of three runs of `policy` on `s` (the same
/// decisions each time: only the clock differs): (packages aboard, seconds).
fn decisions(s: &Scenario, policy: &str) -> Vec<(u32, f64)> {
    (0..3)
        .map(|_| decisions_once(s, policy))
        .min_by(|a, b| mean_us(a).total_cmp(&mean_us(b)))
        .unwrap_or_default()
}

fn decisions_once(s: &Scenario, policy: &str) -> Vec<(u32, f64)> {
    let s = safegpt_lab::compare::for_policy(s, policy, &BTreeMap::new());
    let inner = safegpt_policies::build(&s, &PolicyContext::default()).expect("policy builds");
    let mut timed = Timed {
        inner,
        stops: Vec::new(),
    };
    Simulation::new(&s, SimOptions::default())
        .expect("valid world")
        .run_to_end(&mut timed);
    timed.stops
}

fn mean_us(xs: &[(u32, f64)]) -> f64 {
    1e6 * xs.iter().map(|x| x.1).sum::<f64>() / xs.len().max(1) as f64
}

fn mean_aboard(xs: &[(u32, f64)]) -> f64 {
    xs.iter().map(|x| x.0 as f64).sum::<f64>() / xs.len().max(1) as f64
}

fn per_decision() {
    // Warm the allocator and the caches on one world before timing.
    decisions_once(&world(1, 64, 128, zones(3)), "safegpt");
    println!(
        "== 1. shield cost per On-Device decision (us), one drone, 2P customers, fastest of 3 runs"
    );
    println!(
        "{:>5} {:>3} {:>9} {:>9} {:>9} {:>9} {:>10} {:>8} {:>10} {:>8}",
        "P", "Z", "aboard", "gpt_only", "gpt_rules", "safegpt", "hard", "exp", "learned", "exp"
    );
    let mut worst = 0.0f64;
    for z in ZONES {
        let mut last: Option<(f64, f64, f64)> = None;
        for p in PACKAGES {
            let s = world(1, p, 2 * p as u64, zones(z));
            let base = decisions(&s, "gpt_only");
            let rules = decisions(&s, "gpt_rules");
            let safe = decisions(&s, "safegpt");
            let aboard = mean_aboard(&rules);
            let hard = (mean_us(&rules) - mean_us(&base)).max(1e-3);
            let learned = (mean_us(&safe) - mean_us(&base)).max(1e-3);
            let exps = last.map(|(a0, h0, l0)| {
                let k = (aboard / a0).ln();
                ((hard / h0).ln() / k, (learned / l0).ln() / k)
            });
            if let (Some((eh, el)), true) = (exps, p >= 64) {
                worst = worst.max(eh).max(el);
            }
            let show = |e: Option<f64>| e.map_or("-".to_string(), |e| format!("{e:.2}"));
            println!(
                "{p:>5} {z:>3} {aboard:>9.1} {:>9.1} {:>9.1} {:>9.1} {hard:>10.1} {:>8} {learned:>10.1} {:>8}",
                mean_us(&base),
                mean_us(&rules),
                mean_us(&safe),
                show(exps.map(|e| e.0)),
                show(exps.map(|e| e.1)),
            );
            last = Some((aboard, hard, learned));
        }
    }
    println!(
        "largest growth exponent from 64 packages up: {worst:.2} ({})",
        if worst <= 2.0 {
            "at most quadratic"
        } else {
            "MORE THAN QUADRATIC"
        }
    );
}

/// Captures the world's leg memo after every decision of the policy it wraps.
struct MemoWatch {
    inner: Box<dyn Policy>,
    last: safegpt_engine::leg_memo::MemoStats,
}

impl Policy for MemoWatch {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        let d = self.inner.assign_sector(obs, drone);
        self.last = obs.world().leg_memo_stats();
        d
    }
    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let d = self.inner.next_stop(obs, drone);
        self.last = obs.world().leg_memo_stats();
        d
    }
    fn episode_end(&mut self) {
        self.inner.episode_end()
    }
}

/// Part 3: what the paths around the zones cost to build, once per zone set, and what the
/// episode's lazy leg memo holds at the end of a `safegpt` episode, against a full matrix
/// over every customer (what an eager build would store).
fn paths_per_world() {
    println!();
    println!("== 3. paths around zones: build once per zone set, legs lazily per episode");
    println!(
        "{:>3} {:>8} {:>10} {:>10} {:>9} {:>8} {:>8} {:>10} {:>12} {:>10}",
        "Z",
        "corners",
        "build ms",
        "table KiB",
        "customers",
        "points",
        "pairs",
        "memo KiB",
        "full MiB",
        "episode ms"
    );
    for z in [3usize, 6, 12] {
        let zs: Vec<_> = zones(z).into_iter().map(|n| n.zone).collect();
        let started = Instant::now();
        let paths = safegpt_engine::routing::ObstaclePaths::new(&zs);
        let build_ms = started.elapsed().as_secs_f64() * 1e3;
        let v = paths.graph().node_count();
        for customers in [67u64, 1_000, 10_000] {
            let s = world(10, 4, customers, zones(z));
            let s = safegpt_lab::compare::for_policy(&s, "safegpt", &BTreeMap::new());
            let inner =
                safegpt_policies::build(&s, &PolicyContext::default()).expect("policy builds");
            let mut watch = MemoWatch {
                inner,
                last: Default::default(),
            };
            let started = Instant::now();
            Simulation::new(&s, SimOptions::default())
                .expect("valid world")
                .run_to_end(&mut watch);
            let episode_ms = started.elapsed().as_secs_f64() * 1e3;
            let m = watch.last;
            let full_mib = (customers as f64 + 1.0).powi(2) * 8.0 / (1 << 20) as f64;
            println!(
                "{z:>3} {v:>8} {build_ms:>10.2} {:>10.1} {customers:>9} {:>8} {:>8} {:>10.1} {full_mib:>12.1} {episode_ms:>10.1}",
                (v * v * 8) as f64 / 1024.0,
                m.points,
                m.pairs,
                m.approx_bytes() as f64 / 1024.0,
            );
        }
    }
}

/// Median wall time of `runs` episodes of `s` under `policy`, or why it cannot run here.
fn episode_s(s: &Scenario, policy: &str, runs: usize) -> Result<f64, String> {
    let s = safegpt_lab::compare::for_policy(s, policy, &BTreeMap::new());
    let mut times = Vec::new();
    for _ in 0..runs {
        let started = Instant::now();
        safegpt_lab::run::run_episode(&s, SimOptions::default(), &PolicyContext::default())
            .map_err(|e| e.to_string())?;
        times.push(started.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

fn per_episode() {
    println!();
    println!(
        "== 2. episode wall time against greedy's on the same world (bound: max(20 x greedy, 2 s))"
    );
    let mut worlds: Vec<(String, Scenario)> = vec![
        (
            "variant: 1 x 300 packages, 1,000 customers, 1 zone".into(),
            world(1, 300, 1000, zones(1)),
        ),
        (
            "variant: 2 x 400 packages, 3,000 customers, 2 zones".into(),
            world(2, 400, 3000, zones(2)),
        ),
    ];
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["benches/worlds", "scenarios", "scenarios/new_maps"] {
        let mut found: Vec<_> = std::fs::read_dir(here.join(dir))
            .expect("a scenario folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "scn"))
            .collect();
        found.sort();
        files.extend(found);
    }
    for f in files {
        match safegpt_dsl::load_file(&f, &[]) {
            Ok(l) => worlds.push((
                f.strip_prefix(here).unwrap_or(&f).display().to_string(),
                l.scenario,
            )),
            Err(e) => println!("{}: does not load: {}", f.display(), e.render_human()),
        }
    }
    let mut over = 0;
    let mut worst = (0.0f64, String::new());
    for (label, s) in &worlds {
        let greedy = episode_s(s, "greedy", 3).expect("greedy runs everywhere");
        let bound = (20.0 * greedy).max(2.0);
        println!(
            "{label}: greedy {:.2} ms, bound {:.0} ms",
            greedy * 1e3,
            bound * 1e3
        );
        for policy in safegpt_policies::registry::names() {
            match episode_s(s, policy, 1) {
                Ok(t) => {
                    let ok = t <= bound;
                    over += usize::from(!ok);
                    if t / bound > worst.0 {
                        worst = (t / bound, format!("{policy} on {label}"));
                    }
                    println!(
                        "  {policy:<12} {:>10.2} ms {:>8.1} x greedy {}",
                        t * 1e3,
                        t / greedy,
                        if ok { "" } else { "OVER THE BOUND" }
                    );
                }
                Err(e) => println!("  {policy:<12} skipped: {}", e.lines().next().unwrap_or("")),
            }
        }
    }
    println!(
        "{over} episodes over the bound; the closest to it: {:.0} % of the bound ({})",
        100.0 * worst.0,
        worst.1
    );
}

fn main() {
    if std::env::args().any(|a| a == "--test" || a == "--list") {
        return;
    }
    let started = Instant::now();
    per_decision();
    per_episode();
    paths_per_world();
    println!("\n(bench took {:.0} s)", started.elapsed().as_secs_f64());
}
