//! `safegpt train` and `safegpt compare` from the outside.

mod common;
use common::{ok, safegpt, temp_dir};

const SMALL: [&str; 4] = ["--set", "fleet.size=3", "--set", "horizon=60 steps of 10 s"];

#[test]
fn train_writes_a_checkpoint_and_a_log_that_run_and_compare_load() {
    let dir = temp_dir("train");
    let ckpt = dir.join("c.json");
    let log = dir.join("c.log.jsonl");
    let mut args = vec![
        "train",
        "scenarios/paper.scn",
        "--episodes",
        "16",
        "--quiet",
        "--out",
        ckpt.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
    ];
    args.extend(SMALL);
    let text = ok(&safegpt(&args));
    assert!(
        text.contains("trained safegpt on paper for 16 episodes"),
        "{text}"
    );
    assert!(text.contains("seed 1"), "{text}");
    let log_text = std::fs::read_to_string(&log).unwrap();
    assert_eq!(
        log_text.lines().count(),
        2,
        "16 episodes in iterations of 8"
    );
    let first: serde_json::Value = serde_json::from_str(log_text.lines().next().unwrap()).unwrap();
    for key in [
        "mean_return",
        "mean_cost",
        "lambda",
        "learned_override_rate",
        "losses",
    ] {
        assert!(first.get(key).is_some(), "{key} in {first}");
    }
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&ckpt).unwrap()).unwrap();
    assert_eq!(c["episodes"], 16);
    assert_eq!(c["format"], "safegpt-checkpoint/1");

    // `run` loads it through the policy block...
    let set = format!("policy.checkpoint=\"{}\"", ckpt.display());
    let mut args = vec![
        "run",
        "scenarios/paper.scn",
        "--set",
        "policy=safegpt",
        "--set",
        &set,
        "--format",
        "json",
    ];
    args.extend(SMALL);
    let report: serde_json::Value = serde_json::from_str(&ok(&safegpt(&args))).unwrap();
    assert_eq!(report["policy"], "safegpt");
    assert_eq!(report["policy_stats"]["shield"]["executed_violations"], 0);

    // ...and `compare` through --checkpoint.
    let flag = format!("safegpt={}", ckpt.display());
    let mut args = vec![
        "compare",
        "scenarios/paper.scn",
        "--seeds",
        "1,2",
        "--policies",
        "gpt_only,safegpt",
        "--checkpoint",
        &flag,
    ];
    args.extend(SMALL);
    let md = ok(&safegpt(&args));
    assert!(md.contains("| safegpt |"), "{md}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn compare_prints_the_paper_tables_and_is_the_same_at_any_thread_count() {
    let dir = temp_dir("compare");
    let run = |jobs: &str, out: &std::path::Path| {
        let mut args = vec![
            "compare",
            "scenarios/paper.scn",
            "--seeds",
            "1,2,3",
            "--policies",
            "greedy,classical,gpt_only,gpt_rules,safegpt,rl_only",
            "--jobs",
            jobs,
            "--out",
            out.to_str().unwrap(),
            "--set",
            "policy.hallucination.duplicate_visit=0.3",
        ];
        args.extend(SMALL);
        ok(&safegpt(&args))
    };
    let one = run("1", &dir.join("a"));
    let two = run("2", &dir.join("b"));
    assert_eq!(one, two);
    assert_eq!(
        std::fs::read(dir.join("a/comparison.json")).unwrap(),
        std::fs::read(dir.join("b/comparison.json")).unwrap()
    );
    for table in [
        "Table II",
        "Table III",
        "Table IV",
        "Table V",
        "Safety and efficiency",
    ] {
        assert!(one.contains(table), "{table}: {one}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("a/comparison.json")).unwrap())
            .unwrap();
    let summaries = json["summaries"].as_array().unwrap();
    let by = |p: &str| summaries.iter().find(|s| s["policy"] == p).unwrap().clone();
    assert!(by("gpt_only")["duplicate_visits"].as_u64().unwrap() > 0);
    assert!(
        by("gpt_only")["executed_safety_violations"]
            .as_u64()
            .unwrap()
            > 0
    );
    for p in ["gpt_rules", "safegpt", "rl_only", "greedy", "classical"] {
        assert_eq!(by(p)["executed_safety_violations"], 0, "{p}");
        assert_eq!(by(p)["duplicate_visits"], 0, "{p}");
    }
    assert!(by("safegpt")["override_pct"][0].as_f64().unwrap() > 0.0);
    assert_eq!(json["comparison"]["runs"].as_array().unwrap().len(), 18);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_arguments_are_refused_clearly() {
    let out = safegpt(&["compare", "scenarios/paper.scn", "--policies", "nope"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown policy `nope`"));
    let out = safegpt(&[
        "train",
        "scenarios/paper.scn",
        "--policy",
        "greedy",
        "--episodes",
        "1",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot train `greedy`"));
    let out = safegpt(&[
        "run",
        "scenarios/paper.scn",
        "--set",
        "policy=safegpt",
        "--set",
        "policy.checkpoint=\"/nonexistent/c.json\"",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/c.json"));
}
