//! Episodes per second of the paper's set-up (10 drones, 100 customers) under `greedy`,
//! single-threaded. Run with `cargo bench --bench episode`.

use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_policies::Greedy;
use std::hint::black_box;
use std::time::Instant;

/// The binary's allocator (as in `src/main.rs`), so the figures match `safegpt`.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    if std::env::args().any(|a| a == "--test" || a == "--list") {
        return;
    }
    let base = Scenario::paper();
    let episodes = 5_000u64;
    let mut best = 0.0f64;
    let mut events = 0u64;
    for _ in 0..3 {
        let start = Instant::now();
        events = 0;
        for seed in 0..episodes {
            let mut s = base.clone();
            s.seed = seed;
            let out = Simulation::new(&s, SimOptions::default())
                .expect("valid")
                .run_to_end(&mut Greedy);
            events += black_box(out.report.events_processed);
        }
        best = best.max(episodes as f64 / start.elapsed().as_secs_f64());
    }
    println!(
        "paper scenario, greedy: {best:.0} episodes/s ({:.1} us per episode, {} events per episode on average)",
        1e6 / best,
        events / episodes
    );
}
