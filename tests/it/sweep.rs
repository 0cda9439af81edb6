//! `safegpt sweep` and `safegpt merge`: results independent of `--jobs`, shards that merge
//! into the folder one run writes, resuming without redoing runs, the tables' contents, and
//! per-run cassettes that replay, and a live sweep that keeps within the server's limits.

use crate::common;
use common::{assert_same_folders, bin, files_under, fresh_path as tmp};

use common::fake_llm::{ConcurrentFakeLlm, plausible_answer};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

/// A small sweep: 2 fleet sizes x 3 seeds (x 2 policies = 12 short runs by default).
const SMALL: [&str; 8] = [
    "sweep",
    "scenarios/fleet_sweep.scn",
    "--sweep",
    "fleet.size=2,4",
    "--seeds",
    "1..3",
    "--set",
    "customers.generate.count=20",
];

fn sweep(out: &Path, extra: &[&str]) -> std::process::Output {
    let policies: &[&str] = if extra.contains(&"--policies") {
        &[]
    } else {
        &["--policies", "greedy,gpt_only"]
    };
    bin()
        .args(SMALL)
        .args(policies)
        .args(["--set", "horizon=80 steps of 10 s", "--quiet", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn ok(o: std::process::Output) -> std::process::Output {
    common::ok(&o);
    o
}

fn csv_rows(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            header
                .iter()
                .cloned()
                .zip(rec.unwrap().iter().map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn jobs_and_shards_give_the_same_bytes() {
    let one = tmp("jobs1");
    let two = tmp("jobs2");
    ok(sweep(&one, &["--jobs", "1"]));
    ok(sweep(&two, &["--jobs", "2"]));
    assert_same_folders(&one, &two);

    let mut shards = Vec::new();
    for k in 1..=3 {
        let d = tmp(&format!("shard{k}"));
        ok(sweep(&d, &["--jobs", "2", "--shard", &format!("{k}/3")]));
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("manifest.json")).unwrap())
                .unwrap();
        assert_eq!(m["shard"], format!("{k}/3"));
        assert_eq!(
            csv_rows(&d.join("runs.csv")).len(),
            4,
            "12 runs in 3 slices"
        );
        shards.push(d);
    }
    let merged = tmp("merged");
    ok(bin()
        .arg("merge")
        .args(&shards)
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap());
    assert_same_folders(&one, &merged);

    // Two slices are not the whole sweep: merge says what is missing.
    let partial = tmp("partial");
    let o = bin()
        .arg("merge")
        .args(&shards[..2])
        .arg("--out")
        .arg(&partial)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("4 of 12 runs are missing"), "{err}");
}

#[test]
fn tables_hold_every_axis_seed_policy_and_metric() {
    let d = tmp("tables");
    ok(sweep(&d, &[]));
    let runs = csv_rows(&d.join("runs.csv"));
    assert_eq!(runs.len(), 12);
    let first = &runs[0];
    for col in [
        "run",
        "fleet.size",
        "policy",
        "seed",
        "success_pct",
        "battery_pct",
        "distance_km",
        "kwh_per_delivery",
        "hallucination_duplicate_visit_pct",
        "executed_safety_violations",
    ] {
        assert!(first.contains_key(col), "runs.csv lacks {col}");
    }
    // The first axis varies slowest: fleet size, then seed, then policy.
    let keys: Vec<(String, String, String)> = runs
        .iter()
        .map(|r| {
            (
                r["fleet.size"].clone(),
                r["seed"].clone(),
                r["policy"].clone(),
            )
        })
        .collect();
    assert_eq!(keys[0], ("2".into(), "1".into(), "greedy".into()));
    assert_eq!(keys[1], ("2".into(), "1".into(), "gpt_only".into()));
    assert_eq!(keys[11], ("4".into(), "3".into(), "gpt_only".into()));
    // Each row is the run's own record.
    for r in &runs {
        let rec: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(d.join("runs").join(format!("{}.json", r["run"]))).unwrap(),
        )
        .unwrap();
        assert_eq!(rec["report"]["seed"].to_string(), r["seed"]);
        assert_eq!(rec["report"]["policy"], r["policy"].as_str());
        assert_eq!(rec["report"]["delivered"].to_string(), r["delivered"]);
    }
    // summary.csv: per point and policy, the mean and CI over the three seeds.
    let summary = csv_rows(&d.join("summary.csv"));
    let pick = |size: &str, policy: &str, metric: &str| {
        summary
            .iter()
            .find(|r| r["fleet.size"] == size && r["policy"] == policy && r["metric"] == metric)
            .unwrap_or_else(|| panic!("no {size}/{policy}/{metric}"))
            .clone()
    };
    let row = pick("4", "greedy", "delivered");
    assert_eq!(row["n"], "3");
    let values: Vec<f64> = runs
        .iter()
        .filter(|r| r["fleet.size"] == "4" && r["policy"] == "greedy")
        .map(|r| r["delivered"].parse().unwrap())
        .collect();
    let mean = values.iter().sum::<f64>() / 3.0;
    assert!((row["mean"].parse::<f64>().unwrap() - mean).abs() < 1e-9);
    assert!(!row["ci95"].is_empty());
    let metrics = summary
        .iter()
        .filter(|r| r["fleet.size"] == "2" && r["policy"] == "gpt_only")
        .count();
    assert_eq!(summary.len(), 4 * metrics, "2 sizes x 2 policies");

    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["format"], "safegpt-sweep/1");
    assert_eq!(m["seeds"], serde_json::json!([1, 2, 3]));
    assert_eq!(m["policies"], serde_json::json!(["greedy", "gpt_only"]));
    assert_eq!(m["point_axes"], serde_json::json!(["fleet.size"]));
    assert_eq!(m["runs_total"], 12);
    assert_eq!(m["backend"], "synthetic");
    assert_eq!(m["safegpt_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(m["scenario_hash"].as_str().unwrap().len(), 64);
    assert!(m["shard"].is_null());
}

#[test]
fn resume_runs_only_what_is_missing() {
    let d = tmp("resume");
    let whole = tmp("resume_whole");
    ok(sweep(&whole, &[]));
    ok(sweep(&d, &[]));
    // Without --resume a folder with results is refused.
    let o = sweep(&d, &[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    // An interruption: two runs never finished. A third record is marked so we can tell
    // whether it is run again.
    std::fs::remove_file(d.join("runs/run-00003.json")).unwrap();
    std::fs::remove_file(d.join("runs/run-00010.json")).unwrap();
    let marked = d.join("runs/run-00005.json");
    let text = std::fs::read_to_string(&marked).unwrap();
    let mut rec: serde_json::Value = serde_json::from_str(&text).unwrap();
    rec["metrics"]["delivered"] = serde_json::json!(777);
    std::fs::write(&marked, serde_json::to_string_pretty(&rec).unwrap()).unwrap();
    let o = ok(sweep(&d, &["--resume"]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("12 run(s)"), "{err}");
    let runs = csv_rows(&d.join("runs.csv"));
    assert_eq!(runs[5]["delivered"], "777", "a finished run was run again");
    let whole_runs = csv_rows(&whole.join("runs.csv"));
    assert_eq!(runs[3], whole_runs[3]);
    assert_eq!(runs[10], whole_runs[10]);
    // A different sweep cannot be resumed into the folder.
    let o = bin()
        .args(SMALL)
        .args(["--policies", "greedy,gpt_only"])
        .args([
            "--set",
            "horizon=90 steps of 10 s",
            "--quiet",
            "--resume",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("different sweep"));
}

#[test]
fn per_run_cassettes_record_merge_and_replay() {
    let cassettes = tmp("cassettes");
    let rec = tmp("recorded");
    ok(sweep(
        &rec,
        &[
            "--policies",
            "gpt_only",
            "--cassettes",
            cassettes.to_str().unwrap(),
            "--record-mode",
            "record",
        ],
    ));
    let per_run: Vec<_> = std::fs::read_dir(&cassettes)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("run-"))
        .collect();
    assert_eq!(per_run.len(), 6, "{per_run:?}");
    let merged = std::fs::read_to_string(cassettes.join("sweep.jsonl")).unwrap();
    assert!(merged.lines().count() > 6);
    // Replay from the per-run cassettes, then from the merged file: the same results.
    let again = tmp("replayed");
    ok(sweep(
        &again,
        &[
            "--policies",
            "gpt_only",
            "--cassettes",
            cassettes.to_str().unwrap(),
            "--record-mode",
            "replay",
        ],
    ));
    assert_eq!(
        std::fs::read(rec.join("runs.csv")).unwrap(),
        std::fs::read(again.join("runs.csv")).unwrap()
    );
    let from_merged = tmp("from_merged");
    ok(sweep(
        &from_merged,
        &[
            "--policies",
            "gpt_only",
            "--cassette",
            cassettes.join("sweep.jsonl").to_str().unwrap(),
            "--record-mode",
            "replay",
        ],
    ));
    assert_eq!(
        std::fs::read(rec.join("runs.csv")).unwrap(),
        std::fs::read(from_merged.join("runs.csv")).unwrap()
    );
}

#[test]
fn bad_sweep_arguments_are_explained() {
    let d = tmp("bad");
    let o = bin()
        .args([
            "sweep",
            "scenarios/fleet_sweep.scn",
            "--sweep",
            "fleet.size=two",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--sweep"), "{err}");
    let o = bin()
        .args([
            "sweep",
            "scenarios/fleet_sweep.scn",
            "--shard",
            "4/3",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("K/N"));
}

/// The small sweep of the live-server test: 2 fleet sizes x 2 seeds of `gpt_only`.
const LIVE_SWEEP: [&str; 12] = [
    "sweep",
    "scenarios/fleet_sweep.scn",
    "--sweep",
    "fleet.size=4,6",
    "--seeds",
    "1..2",
    "--policies",
    "gpt_only",
    "--set",
    "customers.generate.count=12",
    "--set",
    "horizon=6 steps of 10 s",
];

/// A sweep against a live server: four episodes at once (`--jobs 4`), each allowed four
/// requests in flight, but `[llm] concurrency = 2` for the whole process. The server sees at
/// most two requests at a time, every run records its own cassette, and `--resume` after a
/// lost run asks the server only for that run's calls.
#[test]
fn a_live_sweep_stays_within_the_gate_records_per_run_and_resumes() {
    let server = ConcurrentFakeLlm::start(plausible_answer, |_| Duration::from_millis(15));
    let work = tmp("live");
    std::fs::create_dir_all(&work).unwrap();
    let config = work.join("safegpt.toml");
    std::fs::write(
        &config,
        format!(
            "[llm]\nbackend = \"openai\"\nconcurrency = 2\nrequests_per_minute = 100000\n\n\
             [llm.server]\nbase_url = \"{}\"\napi_key_env = \"SAFEGPT_TEST_NO_SUCH_KEY\"\n\
             concurrency = 4\nmax_retries = 0\ntimeout_s = 10.0\n",
            server.base_url
        ),
    )
    .unwrap();
    let cassettes = work.join("cassettes");
    let out = work.join("out");
    let live = |extra: &[&str]| {
        bin()
            .args(LIVE_SWEEP)
            .args(["--jobs", "4", "--quiet", "--record-mode", "record"])
            .arg("--config")
            .arg(&config)
            .arg("--cassettes")
            .arg(&cassettes)
            .arg("--out")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    ok(live(&[]));
    let seen = server.flights.lock().unwrap().clone();
    assert!(seen.max_in_flight <= 2, "{} in flight", seen.max_in_flight);
    assert_eq!(seen.max_in_flight, 2, "runs overlap up to the gate");
    let interactions = |file: &Path| std::fs::read_to_string(file).unwrap().lines().count() - 1;
    let per_run: usize = (0..4)
        .map(|i| interactions(&cassettes.join(format!("run-{i:05}.jsonl"))))
        .sum();
    assert_eq!(
        per_run,
        seen.arrivals.len(),
        "every call is in a run's cassette"
    );
    let merged = std::fs::read(cassettes.join("sweep.jsonl")).unwrap();
    let finished = files_under(&out);

    // Lose run 2 (its record and cassette), as an interrupted sweep would, and resume.
    let lost = interactions(&cassettes.join("run-00002.jsonl"));
    std::fs::remove_file(out.join("runs/run-00002.json")).unwrap();
    std::fs::remove_file(cassettes.join("run-00002.jsonl")).unwrap();
    ok(live(&["--resume"]));
    let asked = server.flights.lock().unwrap().arrivals.len() - seen.arrivals.len();
    assert_eq!(
        asked, lost,
        "only the lost run's calls go to the server again"
    );
    assert!(files_under(&out) == finished, "the resumed folder differs");
    assert_eq!(
        std::fs::read(cassettes.join("sweep.jsonl")).unwrap(),
        merged
    );

    // Offline, from the merged cassette: the same results without the server.
    drop(server);
    let replayed = work.join("replayed");
    ok(bin()
        .args(LIVE_SWEEP)
        .args(["--quiet", "--record-mode", "replay"])
        .arg("--config")
        .arg(&config)
        .arg("--cassette")
        .arg(cassettes.join("sweep.jsonl"))
        .arg("--out")
        .arg(&replayed)
        .output()
        .unwrap());
    assert_eq!(
        std::fs::read(out.join("runs.csv")).unwrap(),
        std::fs::read(replayed.join("runs.csv")).unwrap()
    );
}

/// `sweep --seeds` takes the lists and ranges `compare --seeds` takes (one parser).
#[test]
fn sweep_seeds_take_the_same_lists_and_ranges_as_compare() {
    for form in ["1..3,7", "1,2,3,7", "1 2 3 7", "[1, 2, 3, 7]"] {
        let out = tmp("sweep_seed_forms");
        let run = bin()
            .args(["sweep", "scenarios/fleet_sweep.scn", "--seeds", form])
            .args(["--policies", "greedy", "--sweep", "fleet.size=2"])
            .args(["--set", "customers.generate.count=5"])
            .args(["--set", "horizon=10 steps of 10 s", "--quiet", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{form}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap())
                .unwrap();
        assert_eq!(manifest["seeds"], serde_json::json!([1, 2, 3, 7]), "{form}");
    }
}
