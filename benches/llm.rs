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
    committed_cassettes();
}

/// Every committed real-model cassette (`tests/cassettes/paper_*_smollm2*.jsonl`), replayed
/// whole with the cassette loaded per episode, as `safegpt run` does. The time per decision
/// includes the simulation, the shield and loading the file, so it bounds the replay overhead
/// from above; the same policy on the same seed with the synthetic backend (no prompts, no
/// cassette), run in the same process, is the baseline, and the difference estimates the
/// overhead itself. Target: at most 60 us per decision.
fn committed_cassettes() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("tests/cassettes");
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(&dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| {
        let name = p.file_name().unwrap_or_default().to_string_lossy();
        name.starts_with("paper_") && name.contains("_smollm2") && name.ends_with(".jsonl")
    });
    files.sort();
    println!(
        "committed cassettes, whole episodes replayed (best of 5, cassette loaded per episode):"
    );
    let mut worst: f64 = 0.0;
    for file in files {
        let name = file.file_stem().unwrap().to_string_lossy().into_owned();
        let policy = name
            .strip_prefix("paper_")
            .and_then(|n| n.split("_smollm2").next())
            .unwrap_or("gpt_only")
            .to_string();
        let cached = name.contains("_cached");
        let seed: u64 = name
            .rsplit_once("_s")
            .and_then(|(_, s)| s.parse().ok())
            .unwrap_or(1);
        let config = if cached {
            "configs/smollm2_cached.toml"
        } else {
            "configs/smollm2.toml"
        };
        let mut sets = vec![format!("policy={policy}"), format!("seed={seed}")];
        // The old layout's gpt_only recording covers the first 400 s (docs/llm.md).
        if name == "paper_gpt_only_smollm2" {
            sets.push("horizon=40 steps of 10 s".into());
        }
        let stem = name
            .rsplit_once("_s")
            .filter(|(_, s)| s.parse::<u64>().is_ok())
            .map_or(name.as_str(), |(a, _)| a);
        let checkpoint = dir.join(format!("{stem}.checkpoint.json"));
        if policy == "safegpt" && checkpoint.exists() {
            sets.push(format!("policy.checkpoint=\"{}\"", checkpoint.display()));
        }
        let s =
            safegpt_lab::load::load_scenario(&root.join("scenarios/paper.scn"), &sets, &[], false)
                .expect("paper.scn loads")
                .scenario;
        let mut llm = safegpt_llm::RunConfig::load(&root.join(config))
            .expect("config")
            .llm;
        llm.cassette = Some(file.clone());
        llm.mode = RecordMode::Replay;
        let replay = PolicyContext {
            llm: llm.clone(),
            scenario_dir: root.join("scenarios"),
        };
        let synthetic = PolicyContext {
            llm: LlmConfig {
                backend: BackendKind::Synthetic,
                cassette: None,
                mode: RecordMode::Live,
                ..llm
            },
            scenario_dir: root.join("scenarios"),
        };
        let time = |ctx: &PolicyContext| -> Result<(f64, u64), String> {
            let mut best = f64::MAX;
            let mut decisions = 1;
            for _ in 0..5 {
                let start = Instant::now();
                let out = run_episode(&s, SimOptions::default(), ctx).map_err(|e| e.to_string())?;
                decisions = out.report.decisions.max(1);
                best = best.min(start.elapsed().as_secs_f64() * 1e6 / decisions as f64);
            }
            Ok((best, decisions))
        };
        let ((replayed, n), (baseline, m)) = match (time(&replay), time(&synthetic)) {
            (Ok(r), Ok(b)) => (r, b),
            (Err(e), _) | (_, Err(e)) => {
                println!(
                    "  {name}: does not replay ({})",
                    e.lines().next().unwrap_or("")
                );
                continue;
            }
        };
        worst = worst.max(replayed);
        println!(
            "  {name}: {replayed:.1} us per decision over {n} decisions; synthetic baseline {baseline:.1} us ({m} decisions); ratio {:.2}, overhead about {:.1} us",
            replayed / baseline,
            replayed - baseline
        );
    }
    println!(
        "  slowest: {worst:.1} us per decision, everything included (target: overhead <= 60 us)"
    );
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
