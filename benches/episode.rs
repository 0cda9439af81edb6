//! Episodes per second, single-threaded, of the paper's set-up (10 drones, 100 customers) and
//! of issue 32's zone-heavy world (`benches/worlds/six_zones.scn`: the paper's fleet, six
//! no-fly zones, 67 customers), under `greedy` (the baseline) and the GPT policies with the
//! synthetic stand-in model. Each policy flies the same seeds; the figure is the best of three
//! passes, and the ratio is its time per episode over `greedy`'s in the same run.
//! Run with `cargo bench --bench episode` (`-- --quick` for fewer seeds, `-- --only
//! six_zones:safegpt` for one pair, as under a profiler).

use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::run_episode;
use safegpt_llm::synthetic::HallucinationRates;
use safegpt_policies::PolicyContext;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// The binary's allocator (as in `src/main.rs`), so the figures match `safegpt`.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The policies timed, the baseline first.
const POLICIES: [&str; 5] = ["greedy", "gpt_only", "gpt_rules", "rl_only", "safegpt"];

/// Best time per episode over three passes of `seeds` episodes, seconds, and the mean number
/// of decisions per episode.
fn per_episode_s(base: &Scenario, policy: &str, seeds: u64, ctx: &PolicyContext) -> (f64, u64) {
    let mut s = base.clone();
    s.policy.name = policy.into();
    s.policy.params.clear();
    let mut best = f64::MAX;
    let mut decisions = 0;
    for _ in 0..3 {
        decisions = 0;
        let start = Instant::now();
        for seed in 0..seeds {
            s.seed = seed;
            let out = run_episode(&s, SimOptions::default(), ctx).expect("runs");
            decisions += black_box(out.report.decisions);
        }
        best = best.min(start.elapsed().as_secs_f64() / seeds as f64);
    }
    (best, decisions / seeds)
}

fn main() {
    if std::env::args().any(|a| a == "--test" || a == "--list") {
        return;
    }
    let quick = std::env::args().any(|a| a == "--quick");
    let ctx = PolicyContext::synthetic(HallucinationRates::default());
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let six = safegpt_dsl::load_file(&here.join("benches/worlds/six_zones.scn"), &[])
        .unwrap_or_else(|e| panic!("six_zones.scn: {}", e.render_human()))
        .scenario;
    let worlds = [
        ("paper", Scenario::paper(), if quick { 200 } else { 2_000 }),
        ("six_zones", six, if quick { 20 } else { 200 }),
    ];
    // `--only WORLD:POLICY` times one pair (for a profiler).
    let only: Option<String> = std::env::args().skip_while(|a| a != "--only").nth(1);
    for (label, world, seeds) in &worlds {
        let mut greedy_s = 0.0;
        for policy in POLICIES {
            if only
                .as_ref()
                .is_some_and(|o| *o != format!("{label}:{policy}"))
            {
                continue;
            }
            let (t, decisions) = per_episode_s(world, policy, *seeds, &ctx);
            if policy == "greedy" {
                greedy_s = t;
            }
            println!(
                "{label:9} {policy:9}: {:8.0} episodes/s ({:7.1} us per episode, {decisions} decisions, \
                 {:.2} x greedy) over {seeds} seeds",
                1.0 / t,
                t * 1e6,
                t / greedy_s
            );
        }
    }
}
