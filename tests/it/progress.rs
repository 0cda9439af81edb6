//! Progress of long commands when stderr is not a terminal (as under nohup or Slurm): plain
//! lines, with rounded rates, from `train`, `sweep` and `compare`, and a `train` rate that
//! agrees with its closing summary.

use crate::common;
use common::{bin, fresh_path};

/// Runs the binary with a plain line after every item.
fn with_lines(args: &[&str]) -> (String, String) {
    let out = bin()
        .env("SAFEGPT_PROGRESS_SECS", "0")
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The rate of a progress line (`…, 315/s, …`), which must be a rounded number.
fn rate_of(line: &str) -> f64 {
    let field = line
        .split(", ")
        .find(|f| f.ends_with("/s"))
        .unwrap_or_else(|| panic!("no rate in {line}"));
    let number = field.trim_end_matches("/s");
    let decimals = number.split('.').nth(1).map_or(0, str::len);
    assert!(decimals <= 1, "unrounded rate in {line}");
    number.parse().unwrap()
}

#[test]
fn train_prints_plain_lines_whose_rate_agrees_with_its_summary() {
    let ck = fresh_path("progress_train").join("nested/ck.json");
    let (stdout, stderr) = with_lines(&[
        "train",
        "scenarios/paper.scn",
        "--episodes",
        "64",
        "--out",
        ck.to_str().unwrap(),
    ]);
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("progress:"))
        .collect();
    assert!(lines.len() >= 2, "{stderr}");
    let last = lines.last().unwrap();
    assert!(
        last.starts_with("progress: 64/64 episodes (100 %)"),
        "{last}"
    );
    // The summary's rate is episodes over the same clock's elapsed time.
    let summary: f64 = stdout
        .split('(')
        .nth(1)
        .and_then(|t| t.split(" episodes/s").next())
        .unwrap()
        .parse()
        .unwrap();
    let bar = rate_of(last);
    assert!(
        (bar - summary).abs() <= 0.25 * summary,
        "bar {bar}/s, summary {summary}/s"
    );
    assert!(stdout.contains("cost [0."), "{stdout}");
    assert!(ck.exists(), "the missing --out folder is created");
}

#[test]
fn sweep_and_compare_print_plain_lines() {
    let out = fresh_path("progress_sweep");
    let (_, stderr) = with_lines(&[
        "sweep",
        "scenarios/fleet_sweep.scn",
        "--seeds",
        "1..2",
        "--policies",
        "greedy",
        "--sweep",
        "fleet.size=2",
        "--set",
        "customers.generate.count=5",
        "--set",
        "horizon=10 steps of 10 s",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(stderr.contains("progress: 2/2 runs (100 %)"), "{stderr}");
    let (_, stderr) = with_lines(&[
        "compare",
        "scenarios/paper.scn",
        "--policies",
        "greedy,gpt_only",
        "--seeds",
        "1..2",
        "--set",
        "horizon=20 steps of 10 s",
    ]);
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("progress:"))
        .collect();
    assert!(!lines.is_empty(), "{stderr}");
    assert!(
        lines.last().unwrap().starts_with("progress: 4/4 episodes"),
        "{stderr}"
    );
    rate_of(lines.last().unwrap());
}
