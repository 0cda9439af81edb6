//! The shipped configurations for larger models on OpenAI-compatible servers
//! (`configs/servers/*.toml`: vLLM, llama.cpp's server, Ollama, the OpenAI API) load, send the
//! constraint each server reads (a GBNF grammar, or a strict JSON schema), parse the replies
//! that constraint produces, and record cassettes that replay offline like any other.

use crate::common;

use common::fake_llm::FakeLlm;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::run_episode;
use safegpt_llm::{RecordMode, RunConfig};
use safegpt_policies::PolicyContext;
use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Every object in a JSON schema lists all its properties as required and allows no others,
/// as OpenAI's strict structured outputs demand.
fn assert_strict(schema: &serde_json::Value, config: &str) {
    if let Some(props) = schema.get("properties").and_then(|p| p.as_object()) {
        let required: Vec<&str> = schema["required"]
            .as_array()
            .map(|r| r.iter().filter_map(|v| v.as_str()).collect())
            .unwrap_or_default();
        for key in props.keys() {
            assert!(
                required.contains(&key.as_str()),
                "{config}: property {key} is not required: {schema}"
            );
        }
        assert_eq!(
            schema["additionalProperties"],
            serde_json::json!(false),
            "{config}: {schema}"
        );
    }
}

/// Six steps of `paper.scn` under `gpt_only` with `llm`.
fn six_steps(llm: safegpt_llm::LlmConfig) -> Result<safegpt_engine::report::EpisodeReport, String> {
    let ctx = PolicyContext {
        llm,
        scenario_dir: Path::new(ROOT).join("scenarios"),
    };
    let s = safegpt_lab::load::load_scenario(
        &Path::new(ROOT).join("scenarios/paper.scn"),
        &["policy=gpt_only".into(), "horizon=6 steps of 10 s".into()],
        &[],
        false,
    )
    .unwrap()
    .scenario;
    run_episode(&s, SimOptions::default(), &ctx)
        .map(|o| o.report)
        .map_err(|e| e.to_string())
}

/// Flies six steps of `paper.scn` under `gpt_only` with `config`, each tier answered by its
/// own fake server in the format the config constrains to; returns the report and the
/// request bodies (global, on-device).
fn fly(
    config: &str,
    cassette: Option<(&Path, RecordMode)>,
) -> (serde_json::Value, Vec<String>, Vec<String>) {
    let mut llm = RunConfig::load(&Path::new(ROOT).join(config)).unwrap().llm;
    let json = llm.on_device.output == safegpt_llm::request::OutputFormat::JsonSchema;
    let (global_reply, device_reply) = if json {
        (
            r#"{"decision": "go_to_sector_east"}"#,
            r#"{"action": "return_to_base", "customer": null}"#,
        )
    } else {
        (
            "Decision: go_to_sector_east",
            "Action Plan: return_to_base()",
        )
    };
    let global = FakeLlm::start(vec![], Some(global_reply.into()), 10_000);
    let on_device = FakeLlm::start(vec![], Some(device_reply.into()), 10_000);
    llm.server.base_url = on_device.base_url.clone();
    llm.global.base_url = Some(global.base_url.clone());
    // The OpenAI config insists on a key; the fake needs none.
    llm.server.require_key = false;
    match cassette {
        Some((path, mode)) => {
            llm.cassette = Some(path.to_path_buf());
            llm.mode = mode;
        }
        None => llm.mode = RecordMode::Live,
    }
    let report = six_steps(llm).unwrap_or_else(|e| panic!("{config}: {e}"));
    let bodies = |server: &FakeLlm| -> Vec<String> {
        server
            .received
            .lock()
            .unwrap()
            .iter()
            .map(|(_, b)| b.clone())
            .collect()
    };
    (
        serde_json::to_value(&report).unwrap(),
        bodies(&global),
        bodies(&on_device),
    )
}

#[test]
fn each_server_config_sends_its_constraint_and_parses_its_replies() {
    for (config, model, constraint) in [
        (
            "configs/servers/vllm.toml",
            "Qwen/Qwen2.5-7B-Instruct",
            "json_schema",
        ),
        (
            "configs/servers/ollama.toml",
            "qwen2.5:7b-instruct",
            "json_schema",
        ),
        ("configs/servers/openai.toml", "gpt-4o-mini", "json_schema"),
        (
            "configs/servers/llama_server.toml",
            "qwen2.5-7b-instruct",
            "grammar",
        ),
    ] {
        let (report, global, on_device) = fly(config, None);
        assert!(!global.is_empty() && !on_device.is_empty(), "{config}");
        for body in global.iter().chain(&on_device) {
            let v: serde_json::Value = serde_json::from_str(body).unwrap();
            match constraint {
                "json_schema" => {
                    let rf = &v["response_format"];
                    assert_eq!(rf["type"], "json_schema", "{config}: {rf}");
                    assert_eq!(rf["json_schema"]["strict"], true, "{config}");
                    assert_strict(&rf["json_schema"]["schema"], config);
                    assert!(v.get("grammar").is_none(), "{config}");
                }
                _ => {
                    assert!(
                        v["grammar"]
                            .as_str()
                            .is_some_and(|g| g.contains("root ::="))
                    );
                    assert!(v.get("response_format").is_none(), "{config}");
                }
            }
        }
        let first: serde_json::Value = serde_json::from_str(&on_device[0]).unwrap();
        assert_eq!(first["model"], model, "{config}");
        let tiers = &report["policy_stats"]["tiers"];
        for tier in ["global", "on_device"] {
            assert_eq!(tiers[tier]["malformed"], 0, "{config} {tier}: {tiers}");
            assert_eq!(
                tiers[tier]["parsed"], tiers[tier]["calls"],
                "{config} {tier}"
            );
        }
    }
    let openai =
        std::fs::read_to_string(Path::new(ROOT).join("configs/servers/openai.toml")).unwrap();
    assert!(openai.contains("require_key = true"));
}

/// A cassette recorded from a larger model's server replays offline with the same report:
/// neither the format nor the replay depends on the model.
#[test]
fn a_larger_models_cassette_replays_offline() {
    let dir = std::env::temp_dir().join(format!("safegpt-server-configs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("vllm.jsonl");
    let (recorded, _, _) = fly(
        "configs/servers/vllm.toml",
        Some((&path, RecordMode::Record)),
    );
    let mut llm = RunConfig::load(&Path::new(ROOT).join("configs/servers/vllm.toml"))
        .unwrap()
        .llm;
    llm.cassette = Some(path.clone());
    llm.mode = RecordMode::Replay;
    // No server at all: the base URLs point nowhere.
    llm.server.base_url = "http://127.0.0.1:9/v1".into();
    let replayed = six_steps(llm).unwrap();
    let replayed = serde_json::to_value(&replayed).unwrap();
    for key in ["delivered", "decisions", "total_distance_m", "safety"] {
        assert_eq!(recorded[key], replayed[key], "{key}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// A configuration file's template paths are relative to the file, not to the current
/// folder: the cached-prompt config replays its cassette when run from `tests/` (before, the
/// templates were looked for under `tests/prompts/` and the run failed), and loading it
/// gives paths that exist wherever the process stands.
#[test]
fn config_template_paths_resolve_from_the_config_files_folder() {
    let config = RunConfig::load(&Path::new(ROOT).join("configs/smollm2_cached.toml")).unwrap();
    for t in [&config.llm.global_template, &config.llm.on_device_template] {
        let t = t.as_ref().expect("the config names its templates");
        assert!(t.is_file(), "{} does not exist", t.display());
    }
    let out = common::bin()
        .current_dir(Path::new(ROOT).join("tests"))
        .args([
            "run",
            "../scenarios/paper.scn",
            "--set",
            "policy=gpt_only",
            "--set",
            "horizon=20 steps of 10 s",
            "--config",
            "../configs/smollm2_cached.toml",
            "--cassette",
            "cassettes/paper_gpt_only_smollm2_cached_s1.jsonl",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
