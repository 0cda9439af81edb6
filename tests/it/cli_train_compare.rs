//! `safegpt train` and `safegpt compare` from the outside.

use crate::common;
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
    assert_eq!(c["format"], safegpt_shield::learned::checkpoint::FORMAT);
    assert!(
        c["trained_on"]["customers"].is_string(),
        "{}",
        c["trained_on"]
    );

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

    // ...and `run` through --checkpoint, which must name the policy flown.
    let mut args = vec![
        "run",
        "scenarios/paper.scn",
        "--set",
        "policy=safegpt",
        "--checkpoint",
        &flag,
        "--format",
        "json",
    ];
    args.extend(SMALL);
    let out = safegpt(&args);
    let report: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    let trained = &report["policy_stats"]["learned"]["checkpoint_trained_on"];
    assert_eq!(trained["scenario"], "paper");
    assert_eq!(
        trained["differs"],
        serde_json::json!([]),
        "trained on this very set-up"
    );
    assert!(String::from_utf8_lossy(&out.stderr).is_empty());
    let wrong = format!("rl_only={}", ckpt.display());
    let out = safegpt(&[
        "run",
        "scenarios/paper.scn",
        "--set",
        "policy=safegpt",
        "--checkpoint",
        &wrong,
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("this run flies `safegpt`"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The built-in checkpoint, trained on `paper.scn`, used on another scenario: the run warns
/// on stderr and the report names what differs.
#[test]
fn a_checkpoint_used_on_another_scenario_is_flagged() {
    let out = safegpt(&[
        "run",
        "scenarios/rush_hour.scn",
        "--set",
        "policy=safegpt",
        "--format",
        "json",
    ]);
    let report: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    let trained = &report["policy_stats"]["learned"]["checkpoint_trained_on"];
    assert_eq!(trained["scenario"], "paper");
    assert!(
        trained["differs"].as_array().is_some_and(|d| !d.is_empty()),
        "{trained}"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("trained on `paper`") && err.contains("customers"),
        "{err}"
    );
    let out = safegpt(&[
        "run",
        "scenarios/paper.scn",
        "--set",
        "policy=safegpt",
        "--format",
        "json",
    ]);
    assert!(
        String::from_utf8_lossy(&out.stderr).is_empty(),
        "no warning on its own scenario"
    );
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

/// `compare --seeds` takes the same lists and ranges as `sweep --seeds`.
#[test]
fn compare_seeds_take_ranges_and_lists() {
    let head = |seeds: &str| {
        let out = safegpt(&[
            "compare",
            "scenarios/paper.scn",
            "--policies",
            "greedy",
            "--seeds",
            seeds,
            "--set",
            "horizon=20 steps of 10 s",
        ]);
        ok(&out).lines().next().unwrap_or_default().to_string()
    };
    let want = "seeds [1, 2, 3, 7]";
    for form in [
        "1..3,7",
        "1,2,3,7",
        "1 2 3 7",
        "1..2, 3..3 ,7",
        "[1, 2, 3, 7]",
    ] {
        assert!(head(form).contains(want), "{form}: {}", head(form));
    }
    let out = safegpt(&["compare", "scenarios/paper.scn", "--seeds", "5..2"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("write `2..5`"));
}

/// `compare` prints the paper's figures beside ours, states every column's unit, names
/// energy above one battery as such, and says when the tables' zeros mean that nothing
/// happened.
#[test]
fn compare_shows_the_papers_figures_units_and_when_nothing_happened() {
    let md = ok(&safegpt(&[
        "compare",
        "scenarios/paper.scn",
        "--policies",
        "greedy,gpt_only",
        "--seeds",
        "1..2",
        "--config",
        "tests/data/no_hallucinations.toml",
    ]));
    for want in [
        "| *paper: GPT-only* | *98* |",
        "| *paper: SafeGPT* | *100* |",
        "| *paper: GPT-only* | *76.4* | *9.4* |",
        "| *paper: SafeGPT's GPT* | *0.64* | *0.24* | *0.08* | *0.04* |",
        "over 100 % after recharging",
        "lost [total]",
        "return [per episode]",
        "lost drones [per episode]",
        "A *false override* replaced a proposal that broke no safety constraint",
        "No hallucination occurred for `gpt_only` in these 2 episodes",
    ] {
        assert!(md.contains(want), "{want} in\n{md}");
    }
    let md = ok(&safegpt(&[
        "compare",
        "scenarios/paper.scn",
        "--policies",
        "greedy,classical",
        "--seeds",
        "1",
        "--set",
        "horizon=30 steps of 10 s",
    ]));
    assert!(md.contains("No policy here consults a GPT"), "{md}");
    // A shorter horizon is no longer the paper's set-up: its figures are left out, and the
    // header says why.
    assert!(!md.contains("*paper:"), "{md}");
    assert!(md.contains("not the paper's set-up"), "{md}");
}

/// The paper's italic rows stand only beside the paper's own set-up: an unrelated scenario's
/// tables have none of them.
#[test]
fn the_papers_rows_are_left_out_for_another_scenario() {
    let md = ok(&safegpt(&[
        "compare",
        "scenarios/tight_battery.scn",
        "--policies",
        "greedy,gpt_only",
        "--seeds",
        "1",
    ]));
    assert!(!md.contains("*paper:"), "{md}");
    assert!(md.contains("not the paper's set-up"), "{md}");
}

/// `compare --baseline` adds each policy's paired difference against the baseline to the
/// Markdown and the JSON, from the same episodes as the tables; a baseline that was not
/// compared is refused before anything runs.
#[test]
fn compare_reports_paired_differences_against_a_baseline() {
    let args = |baseline: &str, format: &str| {
        safegpt(&[
            "compare",
            "scenarios/paper.scn",
            "--policies",
            "greedy,gpt_only",
            "--seeds",
            "1..4",
            "--set",
            "customers.generate.count=20",
            "--baseline",
            baseline,
            "--format",
            format,
            "--quiet",
        ])
    };
    let md = ok(&args("gpt_only", "markdown"));
    assert!(
        md.contains("**Paired differences against `gpt_only`**"),
        "{md}"
    );
    assert!(md.contains("| greedy − gpt_only (4 seeds) |"), "{md}");
    let json: serde_json::Value = serde_json::from_str(&ok(&args("gpt_only", "json"))).unwrap();
    let paired = &json["paired"];
    assert_eq!(paired["baseline"], "gpt_only");
    let greedy = &paired["policies"][0];
    assert_eq!(greedy["policy"], "greedy");
    assert_eq!(greedy["seeds"], 4);
    // The paired mean is the difference of the two policies' own means over the same seeds.
    let summaries = json["summaries"].as_array().unwrap();
    let mean = |i: usize| summaries[i]["distance_km"]["mean"].as_f64().unwrap();
    let distance = greedy["differences"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["metric"] == "distance")
        .unwrap();
    let paired_mean = distance["difference"]["mean"].as_f64().unwrap();
    assert!(
        paired_mean.abs() > 1e-3,
        "the two policies fly different distances"
    );
    assert!(
        (paired_mean - (mean(0) - mean(1))).abs() < 1e-9,
        "{distance}"
    );

    let refused = args("safegpt", "markdown");
    assert!(!refused.status.success());
    let err = common::words(&refused.stderr);
    assert!(err.contains("add it to --policies"), "{err}");
}

/// `compare --variant` runs a policy with changed parameters under its own label on the same
/// seeds: here the learned override switched off (`override_threshold = 1000`), which must
/// show as no critic overrides in the variant's row while the policy itself has some. Bad
/// variants are refused before anything runs.
#[test]
fn compare_runs_a_variant_beside_its_policy() {
    let run = |variant: &str| {
        safegpt(&[
            "compare",
            "scenarios/paper.scn",
            "--policies",
            "safegpt",
            "--seeds",
            "1..3",
            "--set",
            "policy.hallucination.battery_unsafe=0.2",
            "--variant",
            variant,
            "--baseline",
            "safegpt",
            "--format",
            "json",
            "--quiet",
        ])
    };
    let json: serde_json::Value =
        serde_json::from_str(&ok(&run("no_override=safegpt,override_threshold=1000"))).unwrap();
    assert_eq!(
        json["comparison"]["policies"],
        serde_json::json!(["safegpt", "no_override"])
    );
    let critic = |i: usize| json["summaries"][i]["override_pct"][1].as_f64().unwrap();
    assert!(critic(0) > 0.0, "safegpt's critic overrides: {}", critic(0));
    assert_eq!(critic(1), 0.0, "the variant has the override off");
    assert_eq!(json["paired"]["policies"][0]["policy"], "no_override");

    for (bad, says) in [
        (
            "no_override=safegpt,overide_threshold=1",
            "overide_threshold",
        ),
        (
            "safegpt=safegpt,future_cost=false",
            "cannot label a variant",
        ),
        ("x=nonesuch", "is not a policy"),
        ("safegpt", "names no policy"),
    ] {
        let out = run(bad);
        assert!(!out.status.success(), "{bad}");
        let err = common::words(&out.stderr);
        assert!(err.contains(says), "{bad}: {err}");
    }
}

/// A comparison replayed from a cassette says so in its header: the config names an OpenAI
/// server, but no model was called.
#[test]
fn a_replayed_comparison_says_no_model_was_called() {
    let md = ok(&safegpt(&[
        "compare",
        "scenarios/paper.scn",
        "--policies",
        "gpt_only",
        "--seeds",
        "1",
        "--set",
        "horizon=40 steps of 10 s",
        "--config",
        "configs/smollm2.toml",
        "--cassette",
        "tests/cassettes/paper_gpt_only_smollm2.jsonl",
    ]));
    assert!(
        md.contains("LLM backend `openai` replayed from cassettes (no model was called)"),
        "{md}"
    );
}

/// Absurd values are refused before anything runs: no episode to train on (and no checkpoint
/// written), no worker thread, and a battery that reaches almost nothing.
#[test]
fn absurd_values_are_refused() {
    let dir = temp_dir("absurd");
    let ckpt = dir.join("never.json");
    let out = safegpt(&[
        "train",
        "scenarios/paper.scn",
        "--episodes",
        "0",
        "--out",
        ckpt.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("0 episodes would run nothing"));
    assert!(!ckpt.exists(), "a checkpoint was written");
    // An untrained checkpoint on purpose (the ablation) is asked for by name.
    ok(&safegpt(&[
        "train",
        "scenarios/paper.scn",
        "--untrained",
        "--quiet",
        "--out",
        ckpt.to_str().unwrap(),
    ]));
    assert!(ckpt.exists());
    for args in [
        &["compare", "scenarios/paper.scn", "--jobs", "0"][..],
        &["sweep", "scenarios/fleet_sweep.scn", "--jobs", "0"][..],
        &[
            "train",
            "scenarios/paper.scn",
            "--jobs",
            "0",
            "--episodes",
            "1",
        ][..],
        &["compare", "scenarios/paper.scn", "--episodes", "0"][..],
    ] {
        let out = safegpt(args);
        assert!(!out.status.success(), "{args:?} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("would run nothing"), "{args:?}: {err}");
    }
    let out = safegpt(&[
        "check",
        "scenarios/paper.scn",
        "--set",
        "aircraft.paper_table.battery.capacity=1 Wh",
        "--set",
        "aircraft.paper_table.phases.takeoff=0 s",
        "--set",
        "aircraft.paper_table.phases.landing=0 s",
        "--set",
        "aircraft.paper_table.phases.drop=0 s",
    ]);
    assert!(!out.status.success(), "a 1 Wh battery was accepted");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("scn::aircraft::cannot_fly"), "{err}");
    assert!(err.contains("reaches almost nothing"), "{err}");
    let _ = std::fs::remove_dir_all(dir);
}
