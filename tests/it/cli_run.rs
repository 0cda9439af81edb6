//! `safegpt run` from the outside: output, files, determinism, errors.

use crate::common;
use common::{fresh_path as temp_dir, safegpt};

use std::path::Path;

#[test]
fn default_run_prints_a_table_with_the_seed_and_version() {
    let out = safegpt(&["run"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("policy greedy  seed 1"), "{text}");
    assert!(text.contains(env!("CARGO_PKG_VERSION")), "{text}");
    assert!(text.contains("delivered 100/100"), "{text}");
    assert_eq!(
        text.lines()
            .filter(|l| l.trim_start().starts_with('D'))
            .count(),
        10
    );
}

#[test]
fn output_files_are_byte_identical_across_runs() {
    let read = |dir: &Path| {
        (
            std::fs::read(dir.join("report.json")).unwrap(),
            std::fs::read(dir.join("trace.jsonl")).unwrap(),
        )
    };
    let a = temp_dir("a");
    let b = temp_dir("b");
    for dir in [&a, &b] {
        let out = safegpt(&[
            "run",
            "--seed",
            "7",
            "--trace",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(out.status.success());
    }
    let (ra, ta) = read(&a);
    let (rb, tb) = read(&b);
    assert_eq!(ra, rb);
    assert_eq!(ta, tb);
    let report: serde_json::Value = serde_json::from_slice(&ra).unwrap();
    assert_eq!(report["seed"], 7);
    let lines = String::from_utf8(ta).unwrap();
    assert!(lines.lines().count() > 100);
    for line in lines.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        assert!(v["t_us"].is_u64() && v["event"].is_string(), "{line}");
    }
    let _ = std::fs::remove_dir_all(a);
    let _ = std::fs::remove_dir_all(b);
}

#[test]
fn json_format_is_the_report() {
    let out = safegpt(&["run", "--format", "json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["delivered"], 100);
    assert_eq!(v["drones"].as_array().unwrap().len(), 10);
}

#[test]
fn unknown_policy_is_a_clear_error() {
    let out = safegpt(&["run", "--policy", "grredy"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown policy `grredy`"), "{err}");
    assert!(err.contains("greedy"), "{err}");
}

#[test]
fn stop_at_ends_the_episode_early_and_bad_times_are_refused() {
    let out = safegpt(&[
        "run",
        "scenarios/paper.scn",
        "--stop-at",
        "120",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["end_reason"], "stopped");
    assert_eq!(r["end_s"], 120.0);
    let dir = temp_dir("stop-at");
    let out = safegpt(&[
        "run",
        "scenarios/paper.scn",
        "--stop-at",
        "120s",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["stop_at_s"], 120.0, "the manifest says the run was cut");
    for bad in ["-3", "soon", "NaN"] {
        let arg = format!("--stop-at={bad}");
        let out = safegpt(&["run", "scenarios/paper.scn", &arg]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("simulated time in seconds"), "{bad}: {err}");
    }
}

/// Issue 18: a folder given as the scenario is named as such, and `run --view` says where
/// the page went.
#[test]
fn a_folder_is_refused_by_name_and_the_viewer_page_is_announced() {
    let out = common::safegpt(&["run", "."]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("`.` is a folder"), "{err}");
    let dir = common::temp_dir("announce_view");
    let out = common::safegpt(&[
        "run",
        "scenarios/paper.scn",
        "--set",
        "horizon=20 steps of 10 s",
        "--view",
        "--out",
        dir.to_str().unwrap(),
    ]);
    common::ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("view.html"), "{err}");
    assert!(dir.join("view.html").is_file());
}

/// The `outputs { }` block: `dir` is resolved against the scenario's folder (as imports
/// are), and `formats` decide the files `run` writes; `sweep` writes into the same `dir`.
#[test]
fn the_outputs_block_chooses_the_folder_and_the_files() {
    let root = temp_dir("outputs_block");
    let sub = root.join("sub");
    std::fs::create_dir_all(sub.join("common")).unwrap();
    for e in std::fs::read_dir("scenarios/common").unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), sub.join("common").join(e.file_name())).unwrap();
    }
    let paper = std::fs::read_to_string("scenarios/paper.scn").unwrap();
    let start = paper.find("outputs {").unwrap();
    let end = start + paper[start..].find('}').unwrap() + 1;
    let text = format!(
        "{}outputs {{\n    formats = [csv, jsonl]\n    dir = \"results\"\n}}{}",
        &paper[..start],
        &paper[end..]
    );
    let scn = sub.join("o.scn");
    std::fs::write(&scn, text).unwrap();
    let run = safegpt(&[
        "run",
        scn.to_str().unwrap(),
        "--set",
        "horizon=30 steps of 10 s",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let written = sub.join("results");
    assert!(written.join("drones.csv").exists(), "csv asked for");
    assert!(
        written.join("trace.jsonl").exists(),
        "jsonl implies the trace"
    );
    assert!(
        !written.join("report.json").exists(),
        "json was not asked for"
    );
    let csv = std::fs::read_to_string(written.join("drones.csv")).unwrap();
    assert_eq!(csv.lines().count(), 11, "a header and ten drones:\n{csv}");
    let manifest = std::fs::read_to_string(written.join("manifest.json")).unwrap();
    assert!(manifest.contains("drones.csv") && manifest.contains("trace.jsonl"));
    // Nothing lands where the command ran.
    assert!(!Path::new("results").exists());
    let sweep = safegpt(&[
        "sweep",
        scn.to_str().unwrap(),
        "--seeds",
        "1..2",
        "--policies",
        "greedy",
        "--set",
        "horizon=10 steps of 10 s",
        "--quiet",
    ]);
    assert!(
        sweep.status.success(),
        "{}",
        String::from_utf8_lossy(&sweep.stderr)
    );
    assert!(written.join("summary.csv").exists());
}

/// `view DIR` finds the scenario a run was made with from the folder's manifest, so it
/// need not be named again.
#[test]
fn view_reads_the_scenario_from_the_run_manifest() {
    let dir = temp_dir("view_manifest");
    let run = safegpt(&[
        "run",
        "scenarios/rush_hour.scn",
        "--set",
        "horizon=40 steps of 10 s",
        "--trace",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let view = safegpt(&["view", dir.to_str().unwrap()]);
    assert!(
        view.status.success(),
        "{}",
        String::from_utf8_lossy(&view.stderr)
    );
    assert!(dir.join("view.html").exists());
}

/// `run`'s table shows what the policy saw: hallucinations by kind and overrides by layer.
#[test]
fn the_run_table_shows_the_shield() {
    let out = safegpt(&["run", "scenarios/paper.scn", "--set", "policy=safegpt"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "hallucinations (proposals breaking a rule, of ",
        "GPT proposals overridden, by layer: rule ",
        "the critic replaced the actor's own pick ",
        "gpt: ",
        "safety ledger (engine): lost 0",
        "% of one battery capacity per drone",
    ] {
        assert!(text.contains(want), "{want} in\n{text}");
    }
}
