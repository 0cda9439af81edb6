//! `safegpt sweep --records chunks`: the chunked record format gives the same bytes at any
//! `--jobs`, across `--shard` + `merge`, and after an interruption resumed with `--resume`,
//! which runs only the runs without a complete record. And `docs/cluster.md` shows the Slurm
//! job scripts that `scripts/slurm_selftest.sh` runs, as they are.

use crate::common;
use common::{assert_same_folders, bin, files_under, fresh_path as tmp};

use std::path::Path;

/// 2 fleet sizes x 6 seeds x 2 policies = 24 short runs.
fn sweep(out: &Path, extra: &[&str]) -> String {
    let o = bin()
        .args([
            "sweep",
            "scenarios/fleet_sweep.scn",
            "--sweep",
            "fleet.size=2,4",
        ])
        .args(["--seeds", "1..6", "--policies", "greedy,gpt_only"])
        .args(["--set", "customers.generate.count=20"])
        .args(["--set", "horizon=80 steps of 10 s"])
        .args(["--records", "chunks", "--quiet", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    common::ok(&o);
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn chunks_give_the_same_bytes_at_any_jobs_and_across_shards() {
    let one = tmp("chunks_jobs1");
    let two = tmp("chunks_jobs2");
    sweep(&one, &["--jobs", "1"]);
    sweep(&two, &["--jobs", "2"]);
    assert_same_folders(&one, &two);
    let names: Vec<String> = files_under(&one).into_keys().collect();
    assert!(
        names.contains(&"runs/chunk-00000.jsonl".to_string()),
        "{names:?}"
    );
    assert!(
        !names
            .iter()
            .any(|n| n.starts_with("runs/run-") || n.contains("journal"))
    );
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(one.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["records"], "chunks");

    let mut shards = Vec::new();
    for k in 1..=3 {
        let d = tmp(&format!("chunks_shard{k}"));
        sweep(&d, &["--shard", &format!("{k}/3")]);
        shards.push(d);
    }
    let merged = tmp("chunks_merged");
    common::ok(
        &bin()
            .arg("merge")
            .args(&shards)
            .arg("--out")
            .arg(&merged)
            .output()
            .unwrap(),
    );
    assert_same_folders(&one, &merged);

    // A folder of per-run files is another sweep for --resume.
    let o = bin()
        .args([
            "sweep",
            "scenarios/fleet_sweep.scn",
            "--sweep",
            "fleet.size=2,4",
        ])
        .args(["--seeds", "1..6", "--policies", "greedy,gpt_only"])
        .args(["--set", "customers.generate.count=20"])
        .args(["--set", "horizon=80 steps of 10 s"])
        .args(["--quiet", "--resume", "--out"])
        .arg(&one)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let report = common::words(&o.stderr);
    assert!(report.contains("its record formats differ"), "{report}");
}

#[test]
fn an_interrupted_chunked_sweep_resumes_exactly() {
    let whole = tmp("chunks_whole");
    sweep(&whole, &[]);
    // An interruption: the process wrote 10 records to its journal, the last one cut short,
    // and never sealed the chunks. One kept record is marked to tell whether it is rerun.
    let d = tmp("chunks_resume");
    std::fs::create_dir_all(d.join("runs")).unwrap();
    std::fs::copy(whole.join("manifest.json"), d.join("manifest.json")).unwrap();
    let text = std::fs::read_to_string(whole.join("runs/chunk-00000.jsonl")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut marked: serde_json::Value = serde_json::from_str(lines[4]).unwrap();
    marked["metrics"]["delivered"] = serde_json::json!(777);
    let mut journal = String::new();
    for (i, line) in lines.iter().take(9).enumerate() {
        if i == 4 {
            journal.push_str(&serde_json::to_string(&marked).unwrap());
        } else {
            journal.push_str(line);
        }
        journal.push('\n');
    }
    journal.push_str(&lines[9][..lines[9].len() / 2]);
    std::fs::write(d.join("runs/journal-1-2.jsonl"), journal).unwrap();

    let err = sweep(&d, &["--resume"]);
    assert!(
        err.contains("9 kept from an earlier attempt, 15 run now"),
        "{err}"
    );
    let names: Vec<String> = files_under(&d).into_keys().collect();
    assert!(!names.iter().any(|n| n.contains("journal")), "{names:?}");
    let resumed = std::fs::read_to_string(d.join("runs/chunk-00000.jsonl")).unwrap();
    let back: Vec<&str> = resumed.lines().collect();
    assert_eq!(back.len(), lines.len());
    assert!(
        back[4].contains("\"delivered\":777"),
        "a finished run was run again"
    );
    for i in (0..lines.len()).filter(|i| *i != 4) {
        assert_eq!(back[i], lines[i], "run {i}");
    }
}

#[test]
fn the_cluster_page_shows_the_job_scripts_the_self_test_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let docs = std::fs::read_to_string(root.join("docs/cluster.md")).unwrap();
    for script in ["scripts/slurm/sweep.sbatch", "scripts/slurm/merge.sbatch"] {
        let text = std::fs::read_to_string(root.join(script)).unwrap();
        assert!(
            docs.contains(&format!("```bash\n{text}```")),
            "docs/cluster.md does not show {script} as it is"
        );
    }
}
