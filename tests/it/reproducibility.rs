//! Reproducibility of what `safegpt` writes: the same scenario, seed and cassette give
//! byte-identical `report.json` and `trace.jsonl` across runs, `--jobs` values and build
//! profiles, and every output says what produced it.
//!
//! Debug versus release: the SHA-256 of the files of eight runs (seven scenarios, every
//! policy, both committed real-model cassettes) are an insta snapshot,
//! `golden/reproducibility/cli_digests.snap`. `cargo test` checks it with the debug binary,
//! and `.ci/run` runs this file again with `--release`, so both profiles must produce the
//! same bytes. After an intended change of behaviour:
//! `INSTA_UPDATE=always cargo test --test it reproducibility::`, review, then
//! `cargo test --release --test it reproducibility::` must pass too.

use crate::common;
use crate::common::{root, temp_dir as temp};
use common::{ok, safegpt};

use std::path::Path;

fn sha256(bytes: &[u8]) -> String {
    safegpt_llm::request::sha256_hex(bytes)
}

/// The runs whose bytes are pinned: (name, arguments after `run SCENARIO`).
const CASES: &[(&str, &str, &[&str])] = &[
    (
        "paper_greedy_seed7",
        "scenarios/paper.scn",
        &["--seed", "7"],
    ),
    (
        "rush_hour_classical",
        "scenarios/rush_hour.scn",
        &[
            "--policy",
            "classical",
            "--set",
            "horizon=120 steps of 10 s",
        ],
    ),
    (
        "downtown_nofly_gpt_rules",
        "scenarios/downtown_nofly.scn",
        &[
            "--set",
            "policy=gpt_rules",
            "--set",
            "policy.hallucination.duplicate_visit=0.3",
        ],
    ),
    (
        "tight_battery_safegpt",
        "scenarios/tight_battery.scn",
        &[
            "--set",
            "policy=safegpt",
            "--set",
            "horizon=240 steps of 10 s",
        ],
    ),
    (
        "mixed_fleet_gpt_only",
        "scenarios/mixed_fleet.scn",
        &["--set", "policy=gpt_only", "--seed", "11"],
    ),
    (
        "unbalanced_sectors_rl_only",
        "scenarios/unbalanced_sectors.scn",
        &["--set", "policy=rl_only"],
    ),
    (
        "paper_gpt_only_smollm2_replay",
        "scenarios/paper.scn",
        &[
            "--set",
            "policy=gpt_only",
            "--set",
            "horizon=40 steps of 10 s",
            "--config",
            "configs/smollm2.toml",
            "--cassette",
            "tests/cassettes/paper_gpt_only_smollm2.jsonl",
        ],
    ),
    (
        "paper_safegpt_smollm2_replay",
        "scenarios/paper.scn",
        &[
            "--set",
            "policy=safegpt",
            "--set",
            "policy.checkpoint=\"../tests/cassettes/paper_safegpt_smollm2.checkpoint.json\"",
            "--config",
            "configs/smollm2.toml",
            "--cassette",
            "tests/cassettes/paper_safegpt_smollm2.jsonl",
        ],
    ),
];

/// Runs one case into `dir`; returns the bytes of report.json, trace.jsonl, manifest.json.
fn run_case(scenario: &str, extra: &[&str], dir: &Path) -> [Vec<u8>; 3] {
    let mut args = vec!["run", scenario, "--trace", "--out", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    ok(&safegpt(&args));
    ["report.json", "trace.jsonl", "manifest.json"].map(|f| {
        std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(f).display()))
    })
}

#[test]
fn cli_outputs_match_their_digests_in_debug_and_release() {
    let base = temp("digests");
    let mut lines = String::from("case report.json trace.jsonl\n");
    for (name, scenario, extra) in CASES {
        let [report, trace, _] = run_case(scenario, extra, &base.join(name));
        assert!(trace.len() > 1000, "{name}: a short trace");
        lines.push_str(&format!("{name} {} {}\n", sha256(&report), sha256(&trace)));
    }
    insta::with_settings!({
        snapshot_path => root().join("golden/reproducibility"),
        prepend_module_to_snapshot => false,
        omit_expression => true,
    }, {
        insta::assert_snapshot!("cli_digests", lines);
    });
    let _ = std::fs::remove_dir_all(base);
}

#[test]
fn the_same_run_twice_gives_identical_files_with_their_provenance() {
    let base = temp("twice");
    let (_, scenario, extra) = CASES[6];
    let a = run_case(scenario, extra, &base.join("a"));
    let b = run_case(scenario, extra, &base.join("b"));
    assert!(a == b, "two runs differ");
    let m: serde_json::Value = serde_json::from_slice(&a[2]).unwrap();
    assert_eq!(m["safegpt_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(m["engine_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(m["scenario"], "paper");
    assert_eq!(m["scenario_file"], "paper.scn");
    assert_eq!(m["seed"], 1);
    assert_eq!(m["policy"], "gpt_only");
    assert_eq!(m["files"]["report.json"], sha256(&a[0]));
    assert_eq!(m["files"]["trace.jsonl"], sha256(&a[1]));
    let cassette = std::fs::read(root().join("tests/cassettes/paper_gpt_only_smollm2.jsonl"));
    assert_eq!(m["cassette"]["sha256"], sha256(&cassette.unwrap()));
    assert_eq!(m["cassette"]["file"], "paper_gpt_only_smollm2.jsonl");
    // The source hash is the one `safegpt check` prints (its first 12 digits).
    let check = ok(&safegpt(&["check", "scenarios/paper.scn"]));
    let hash = m["source_hash"].as_str().unwrap();
    assert_eq!(hash.len(), 64);
    assert!(check.contains(&hash[..12]), "{check}");
    // The manifest names no local path and no wall-clock time.
    let text = String::from_utf8(a[2].clone()).unwrap();
    assert!(!text.contains(&root().display().to_string()), "{text}");
    // The report carries the scenario, the seed and the engine version too.
    let r: serde_json::Value = serde_json::from_slice(&a[0]).unwrap();
    assert_eq!(
        (&r["scenario"], &r["seed"], &r["engine_version"]),
        (&m["scenario"], &m["seed"], &m["engine_version"])
    );
    let _ = std::fs::remove_dir_all(base);
}

#[test]
fn a_different_override_changes_the_run_hash_but_not_the_source_hash() {
    let base = temp("hashes");
    let a = run_case("scenarios/paper.scn", &["--seed", "3"], &base.join("a"));
    let b = run_case("scenarios/paper.scn", &["--seed", "4"], &base.join("b"));
    let ma: serde_json::Value = serde_json::from_slice(&a[2]).unwrap();
    let mb: serde_json::Value = serde_json::from_slice(&b[2]).unwrap();
    assert_eq!(ma["source_hash"], mb["source_hash"]);
    assert_ne!(ma["scenario_sha256"], mb["scenario_sha256"]);
    assert_eq!(
        (ma["seed"].as_u64(), mb["seed"].as_u64()),
        (Some(3), Some(4))
    );
    let _ = std::fs::remove_dir_all(base);
}

#[test]
fn train_writes_the_same_bytes_at_any_job_count() {
    let base = temp("train");
    let train = |jobs: &str| {
        let dir = base.join(jobs);
        std::fs::create_dir_all(&dir).unwrap();
        let (ckpt, log) = (dir.join("c.json"), dir.join("c.log.jsonl"));
        ok(&safegpt(&[
            "train",
            "scenarios/paper.scn",
            "--episodes",
            "16",
            "--quiet",
            "--jobs",
            jobs,
            "--out",
            ckpt.to_str().unwrap(),
            "--log",
            log.to_str().unwrap(),
            "--set",
            "fleet.size=3",
            "--set",
            "horizon=40 steps of 10 s",
        ]));
        (std::fs::read(ckpt).unwrap(), std::fs::read(log).unwrap())
    };
    let one = train("1");
    let two = train("2");
    assert!(
        one.0 == two.0,
        "the checkpoints differ between --jobs 1 and 2"
    );
    assert!(
        one.1 == two.1,
        "the training logs differ between --jobs 1 and 2"
    );
    let c: serde_json::Value = serde_json::from_slice(&one.0).unwrap();
    assert_eq!(c["safegpt_version"], env!("CARGO_PKG_VERSION"));
    assert!(c["seed"].is_u64(), "{}", c["seed"]);
    let _ = std::fs::remove_dir_all(base);
}
