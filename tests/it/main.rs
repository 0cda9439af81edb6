//! The root package's integration tests, in one binary (one link of the workspace instead of
//! one per file): the command line, whole episodes across the crates, golden snapshots, and
//! reproducibility. Each module is one former test file; tests of a single crate live in that
//! crate's `tests/it/`. Tests that take minutes or need outside programs (a fresh Python
//! environment, a real browser) are in `slow`, which `.ci/run` times on its own step:
//! `cargo test --workspace -- --skip slow::` is everything else.
//!
//! Run one module with `cargo test --test it MODULE::` (for example `golden_episodes::`).

mod adversary;
mod architecture;
mod cadence;
mod cli_check_fmt;
mod cli_diagnostics;
mod cli_run;
mod cli_train_compare;
mod cli_tsp;
mod cli_vrp;
mod closed_trips;
mod common;
mod deadlines;
mod engine_episodes;
mod episode_time;
mod flown_path;
mod follow_route;
mod geo_scenario;
mod golden_episodes;
mod gpt_stand_in;
mod invariants;
mod learned_layer_rules;
mod learned_seat;
mod liveness;
mod llm_calibrate;
mod llm_cassette;
mod llm_concurrency;
mod llm_faults;
mod llm_params;
mod llm_server_configs;
mod llm_tier_servers;
mod new_maps;
mod paper_regime;
mod plot_report;
mod policy_classical;
mod policy_params;
mod policy_planner;
mod policy_switch;
mod progress;
mod reproducibility;
mod resource_bounds;
mod rl_learning;
mod scale;
/// The scale scenario, one definition with `benches/scale.rs`.
#[path = "../../benches/shared/scale_world.rs"]
mod scale_world;
mod scenario_malformed;
mod secrets;
mod shield_properties;
mod shield_regressions;
mod sweep;
mod sweep_chunks;
mod tour_cache;
mod tour_fallback;
mod user_snapshot_example;
mod viewer;

/// Tests that take minutes or need programs from outside the Rust toolchain.
mod slow {
    mod browser;
    mod editor;
    mod python;
}
