//! LLM-tier costs, single-threaded: replay overhead per decision and synthetic episodes/s.
//! Run with `cargo bench --bench llm`.

use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::run_episode;
use safegpt_llm::cassette::CassetteBackend;
use safegpt_llm::parse;
use safegpt_llm::prompt::PromptSet;
use safegpt_llm::state::{global_state, on_device_state};
use safegpt_llm::{Backend, BackendKind, Call, LlmConfig, RecordMode, TierState};
use safegpt_policies::PolicyContext;
use std::time::Instant;

/// The binary's allocator (as in `src/main.rs`), so the figures match `safegpt`.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn ctx(cassette: Option<std::path::PathBuf>, mode: RecordMode) -> PolicyContext {
    PolicyContext {
        llm: LlmConfig {
            backend: BackendKind::Synthetic,
            cassette,
            mode,
            // No memory section, so the timed loop below can rebuild the exact states.
            memory_in_prompt: 0,
            ..LlmConfig::default()
        },
        scenario_dir: Default::default(),
    }
}

fn main() {
    if std::env::args().any(|a| a == "--test" || a == "--list") {
        return;
    }
    let mut s = Scenario::paper();
    s.policy.name = "gpt_only".into();

    // Synthetic backend: episodes per second.
    let n = 1000u64;
    let mut best = 0.0f64;
    let mut decisions = 0;
    for _ in 0..3 {
        let start = Instant::now();
        for seed in 0..n {
            let mut sc = s.clone();
            sc.seed = seed;
            decisions = run_episode(&sc, SimOptions::default(), &ctx(None, RecordMode::Live))
                .expect("runs")
                .report
                .decisions;
        }
        best = best.max(n as f64 / start.elapsed().as_secs_f64());
    }
    println!(
        "gpt_only, synthetic backend: {best:.0} episodes/s ({decisions} decisions in the last episode)"
    );

    // Replay: record one episode, then replay it; time per decision includes rendering both
    // prompts, hashing, the lookup, parsing, and the simulation itself.
    let dir = std::env::temp_dir().join(format!("safegpt-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("paper.jsonl");
    let recorded = run_episode(
        &s,
        SimOptions::default(),
        &ctx(Some(path.clone()), RecordMode::Record),
    )
    .unwrap();
    let reps = 50;
    let mut best_us = f64::MAX;
    for _ in 0..3 {
        let start = Instant::now();
        for _ in 0..reps {
            run_episode(
                &s,
                SimOptions::default(),
                &ctx(Some(path.clone()), RecordMode::Replay),
            )
            .unwrap();
        }
        let per =
            start.elapsed().as_secs_f64() * 1e6 / (reps as f64 * recorded.report.decisions as f64);
        best_us = best_us.min(per);
    }
    println!(
        "replay, cassette loaded per episode: {best_us:.1} us per decision ({} decisions per episode)",
        recorded.report.decisions
    );

    // The per-decision path alone: render + hash + lookup + parse, with the cassette loaded
    // once, over every state of the recorded episode.
    let prompts = PromptSet::builtin();
    let mut cassette = CassetteBackend::open(
        &path,
        RecordMode::Replay,
        None,
        &safegpt_policies::run_label(&s),
        prompts.hashes().into_iter().collect(),
    )
    .unwrap();
    let states = collect_states(&s);
    let cfg = LlmConfig::default();
    let names: Vec<String> = s.world.sectors.iter().map(|x| x.name.clone()).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut best_us = f64::MAX;
    for _ in 0..5 {
        cassette.rewind();
        let start = Instant::now();
        for st in &states {
            let settings = match st {
                TierState::Global(_) => &cfg.global,
                TierState::OnDevice(_) => &cfg.on_device,
            };
            let reply = cassette
                .complete(&Call {
                    state: st,
                    prompts: &prompts,
                    settings,
                })
                .expect("recorded");
            match st {
                TierState::Global(_) => {
                    std::hint::black_box(parse::parse_global(&reply.content, &names));
                }
                TierState::OnDevice(_) => {
                    std::hint::black_box(parse::parse_on_device(&reply.content));
                }
            }
        }
        best_us = best_us.min(start.elapsed().as_secs_f64() * 1e6 / states.len() as f64);
    }
    println!(
        "replay overhead per decision (render + hash + lookup + parse): {best_us:.1} us over {} decisions",
        states.len()
    );
    breakdown(&states, &prompts, &cfg);
    let _ = std::fs::remove_dir_all(dir);
}

/// Replays the episode with a policy that records every tier state it is asked about, in
/// order, so the timed loop sees exactly the recorded requests.
fn collect_states(s: &Scenario) -> Vec<TierState> {
    struct Recorder {
        inner: Box<dyn Policy>,
        states: Vec<TierState>,
    }
    impl Policy for Recorder {
        fn name(&self) -> &str {
            "gpt_only"
        }
        fn assign_sector(&mut self, obs: &Observation<'_>, d: DroneId) -> SectorDecision {
            let memory = Vec::new();
            if let Some(st) = global_state(obs, d, memory) {
                self.states.push(TierState::Global(st));
            }
            self.inner.assign_sector(obs, d)
        }
        fn next_stop(&mut self, obs: &Observation<'_>, d: DroneId) -> StopDecision {
            if let Some(st) = on_device_state(obs, d, 16, Vec::new()) {
                self.states.push(TierState::OnDevice(st));
            }
            self.inner.next_stop(obs, d)
        }
    }
    let inner = safegpt_policies::build(s, &ctx(None, RecordMode::Live)).unwrap();
    let mut rec = Recorder {
        inner,
        states: Vec::new(),
    };
    let sim = safegpt_engine::sim::Simulation::new(s, SimOptions::default()).unwrap();
    sim.run_to_end(&mut rec);
    rec.states
}

/// Prints where a decision's replay time goes (render, hash, lookup, parse); kept for
/// profiling by hand.
#[allow(dead_code)]
fn breakdown(states: &[TierState], prompts: &PromptSet, cfg: &LlmConfig) {
    let t = Instant::now();
    let mut reqs = Vec::new();
    for st in states {
        let settings = match st {
            TierState::Global(_) => &cfg.global,
            TierState::OnDevice(_) => &cfg.on_device,
        };
        reqs.push(
            Call {
                state: st,
                prompts,
                settings,
            }
            .request()
            .unwrap(),
        );
    }
    let render = t.elapsed().as_secs_f64() * 1e6 / states.len() as f64;
    let t = Instant::now();
    let mut n = 0;
    for r in &reqs {
        n += r.canonical_json().len();
    }
    let canon = t.elapsed().as_secs_f64() * 1e6 / states.len() as f64;
    let t = Instant::now();
    for r in &reqs {
        n += r.key().len();
    }
    let key = t.elapsed().as_secs_f64() * 1e6 / states.len() as f64;
    println!(
        "breakdown per decision: render {render:.1} us, canonical json {canon:.1} us, canonical+sha256 {key:.1} us ({n})"
    );
}
