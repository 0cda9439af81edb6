//! Training throughput of the learned layer: `safegpt` on the paper scenario with the
//! synthetic backend, as episodes per second on every core, next to `gpt_only` episodes run
//! one after another in the same process (the baseline: an episode without learning).
//! The target is 10,000 episodes in 60 s (167 episodes/s) on this 2-core machine.
//! Run with `cargo bench --bench train` (add `-- 10000` for the full 10,000 episodes).

use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::run_episode;
use safegpt_lab::train::{TrainOptions, train};
use safegpt_llm::synthetic::HallucinationRates;
use safegpt_policies::PolicyContext;
use safegpt_shield::learned::agent::AgentConfig;
use safegpt_shield::learned::features::RewardSpec;
use std::time::Instant;

/// The binary's allocator (as in `src/main.rs`), so the figures match `safegpt train`.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    if std::env::args().any(|a| a == "--test" || a == "--list") {
        return;
    }
    let episodes: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(2_000);
    let ctx = PolicyContext::synthetic(HallucinationRates::default());
    let mut s = Scenario::paper();

    s.policy.name = "gpt_only".into();
    let n = 500;
    let start = Instant::now();
    for seed in 0..n {
        let mut sc = s.clone();
        sc.seed = seed;
        run_episode(&sc, SimOptions::default(), &ctx).expect("runs");
    }
    let baseline = n as f64 / start.elapsed().as_secs_f64();

    let opts = TrainOptions {
        episodes,
        seed: None,
        policy: "safegpt".into(),
        config: AgentConfig::default(),
        reward: RewardSpec::default(),
        init: None,
    };
    let start = Instant::now();
    train(&s, &ctx, &opts, |_| {}).expect("trains");
    let wall = start.elapsed().as_secs_f64();
    let rate = episodes as f64 / wall;
    println!(
        "train safegpt: {episodes} episodes in {wall:.1} s = {rate:.0} episodes/s on {} threads \
         (10,000 would take {:.0} s); gpt_only without learning, one thread: {baseline:.0} \
         episodes/s; ratio {:.2}",
        rayon::current_num_threads(),
        10_000.0 / rate,
        rate / baseline
    );
}
