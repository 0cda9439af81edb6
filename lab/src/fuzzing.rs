//! Entry points of the fuzz targets in `fuzz/` (cargo-fuzz, nightly) and of their corpus
//! replay on stable (`lab/tests/it/fuzz_corpus.rs`). Each takes arbitrary bytes and must return
//! without panicking, whatever they are; the few `assert!`s state properties that hold for
//! every input, so a violation is reported as a crash like a panic would be.
//!
//! Not part of the library's API: hidden from the docs and free to change.

use safegpt_engine::routing::tsplib;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_llm::cassette::CassetteBackend;
use safegpt_llm::client::parse_completion;
use safegpt_llm::parse::{GlobalReply, OnDeviceReply, parse_global, parse_on_device};
use safegpt_llm::request::{ChatRequest, Message};
use std::path::Path;

/// A fuzz target: its name and the function that must never panic on any input.
pub type Target = (&'static str, fn(&[u8]));

/// The targets by name, as in `fuzz/fuzz_targets/` and `fuzz/corpus/`.
pub const TARGETS: [Target; 5] = [
    ("scn_parse", scn_parse),
    ("geojson_import", geojson_import),
    ("llm_reply", llm_reply),
    ("cassette_read", cassette_read),
    ("tsplib_read", tsplib_read),
];

/// Runs at most this many sweep runs of a loaded scenario (each is a full rebuild).
const MAX_SWEEP_RUNS: usize = 16;
/// Builds the world of a loaded scenario only up to these sizes (to keep executions fast).
const MAX_BUILT_DRONES: u64 = 64;
const MAX_BUILT_CUSTOMERS: f64 = 2_000.0;

/// `.scn` text through the whole load pipeline (parse, imports, `--set`, resolve, lower,
/// `require`, engine validation, sweep) and the formatter. A first line `#set PATH=VALUE`
/// (a comment to the parser) is also passed as a `--set` override.
///
/// Properties: a loaded scenario passes the engine's own validation and, when small, builds
/// a world; every diagnostic renders; formatting is idempotent.
pub fn scn_parse(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let sets: Vec<String> = text
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("#set "))
        .map(|s| vec![s.to_string()])
        .unwrap_or_default();
    // Imports resolve against a folder that does not exist, so they fail cleanly.
    match safegpt_dsl::load_str("/nonexistent-fuzz/fuzz.scn", &text, &sets) {
        Ok(loaded) => {
            let s = &loaded.scenario;
            assert!(
                s.validate().is_ok(),
                "a loaded scenario fails engine validation"
            );
            if small(s) {
                assert!(
                    Simulation::new(s, SimOptions::default()).is_ok(),
                    "a loaded scenario cannot be built"
                );
            }
            if loaded
                .sweep
                .as_ref()
                .is_some_and(|w| w.len() <= MAX_SWEEP_RUNS)
            {
                match loaded.expand_sweep() {
                    Ok(runs) => {
                        for r in runs {
                            assert!(r.scenario.validate().is_ok(), "a sweep run is invalid");
                        }
                    }
                    Err(d) => render(&d),
                }
            }
        }
        Err(d) => {
            assert!(d.has_errors(), "a failed load reports no error");
            render(&d);
        }
    }
    if let Ok(f) = safegpt_dsl::format_source(&text) {
        assert_eq!(
            safegpt_dsl::format_source(&f).ok().as_deref(),
            Some(f.as_str()),
            "formatting is not idempotent"
        );
    }
}

/// The scenario `geojson_import` puts its GeoJSON into: an origin, a 10 km square, and the
/// file imported once with each feature's own kind and once with every feature a `KIND`.
const GEOJSON_SCENARIO: &str = "world {
    origin = latlon(52.5163, 13.3777)
    bounds = square(10 km)
    geojson fuzz = file(\"fuzz.geojson\"KIND)
}
fleet {
    size = 2
    aircraft = paper_table
}
chargers {
    power = 360 kW
}
customers {
    generate {
        count = 5
    }
}
horizon = 20 steps of 10 s
";

/// GeoJSON bytes through the importer (`geojson NAME = file(...)` in `world`): parsing,
/// kinds and names, projection, polygon checks, then the scenario's own checks; once with
/// the features' `kind` properties, and once each as no-fly zones and as sectors.
///
/// Properties: a loaded scenario passes the engine's validation and builds a world; a
/// failed load reports an error, and every diagnostic renders.
pub fn geojson_import(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    for kind in ["", ", kind = no_fly", ", kind = sector"] {
        let scn = GEOJSON_SCENARIO.replace("KIND", kind);
        let files = [("fuzz.geojson", text.as_ref())];
        match safegpt_dsl::load_str_with_files("/nonexistent-fuzz/fuzz.scn", &scn, &[], &files) {
            Ok(loaded) => {
                let s = &loaded.scenario;
                assert!(
                    s.validate().is_ok(),
                    "a loaded scenario fails engine validation"
                );
                assert!(
                    Simulation::new(s, SimOptions::default()).is_ok(),
                    "a loaded scenario cannot be built"
                );
            }
            Err(d) => {
                assert!(d.has_errors(), "a failed load reports no error");
                render(&d);
            }
        }
    }
}

fn render(d: &safegpt_dsl::Diagnostics) {
    let _ = d.render_human();
    let _ = d.to_json();
}

fn small(s: &safegpt_engine::scenario::Scenario) -> bool {
    s.fleet_size() <= MAX_BUILT_DRONES && s.customers.expected_count() <= MAX_BUILT_CUSTOMERS
}

/// The sector names the Global parser is given.
const SECTORS: [&str; 4] = ["east", "north", "west", "south"];

/// A reply text through both tier parsers, and a chat-completions body through the HTTP
/// reply parser (the bytes as a body, and the text wrapped in a well-formed body).
///
/// Properties: a parsed sector is one of the names given; a text wrapped in a completion
/// body comes back unchanged.
pub fn llm_reply(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    if let GlobalReply::Sector(i) = parse_global(&text, &SECTORS) {
        assert!(i < SECTORS.len(), "sector index out of range");
    }
    // Scenario-defined names: the first line's words.
    let names: Vec<&str> = text
        .lines()
        .next()
        .unwrap_or("")
        .split_whitespace()
        .take(8)
        .collect();
    if let GlobalReply::Sector(i) = parse_global(&text, &names) {
        assert!(i < names.len(), "sector index out of range");
    }
    if let OnDeviceReply::MoveTo(id) = parse_on_device(&text) {
        let _ = id;
    }
    let _ = parse_completion(&text);
    let body = serde_json::json!({
        "choices": [{"message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
    })
    .to_string();
    let c = parse_completion(&body).expect("a well-formed body parses");
    assert_eq!(c.content, text, "the content changed on the way");
}

/// A cassette file's bytes through the reader, then a replay of every recorded request and
/// of one that misses (the miss report quotes recorded requests).
pub fn cassette_read(data: &[u8]) {
    let path = Path::new("fuzz.jsonl");
    let Ok(mut c) = CassetteBackend::replay_from_bytes(path, data, "fuzz/1/gpt_only") else {
        return;
    };
    let requests: Vec<ChatRequest> = c.recorded().take(64).map(|it| it.request.clone()).collect();
    for r in requests {
        let _ = c.replay_request(r);
    }
    let miss = ChatRequest {
        model: "gpt-4o-mini".into(),
        messages: vec![Message {
            role: "user".into(),
            content: "Scene at t = 0 s:\nAction Plan:".into(),
        }],
        temperature: 0.0,
        max_tokens: 48,
        seed: 42,
        response_format: None,
        grammar: None,
    };
    let _ = c.replay_request(miss.clone());
    c.rewind();
    let _ = c.replay_request(miss);
}

/// A TSPLIB file through the instance reader and the tour reader.
///
/// Properties: an instance has as many finite coordinates as its dimension; a tour read
/// against it visits every node once.
pub fn tsplib_read(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    match tsplib::parse(&text) {
        Ok(inst) => {
            assert_eq!(inst.xs.len(), inst.ys.len());
            assert!(
                inst.xs.iter().chain(&inst.ys).all(|v| v.is_finite()),
                "a coordinate is not finite"
            );
            let _ = inst.costs();
            if let Ok(tour) = tsplib::parse_tour(&text, inst.len()) {
                let mut seen = vec![false; inst.len()];
                for &k in &tour {
                    assert!(!seen[k], "a node is visited twice");
                    seen[k] = true;
                }
                assert!(seen.iter().all(|&s| s), "a node is not visited");
            }
        }
        Err(e) => {
            let _ = (e.to_string(), e.line());
        }
    }
    for dimension in [0, 1, 5] {
        let _ = tsplib::parse_tour(&text, dimension);
    }
}
