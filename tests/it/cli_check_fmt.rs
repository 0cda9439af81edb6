//! `safegpt check` and `safegpt fmt`, run as a user would.

use crate::common;
use common::safegpt;

#[test]
fn check_accepts_every_shipped_scenario() {
    let out = safegpt(&[
        "check",
        "scenarios/paper.scn",
        "scenarios/rush_hour.scn",
        "scenarios/downtown_nofly.scn",
        "scenarios/tight_battery.scn",
        "scenarios/unbalanced_sectors.scn",
        "scenarios/mixed_fleet.scn",
        "scenarios/fleet_sweep.scn",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("scenarios/fleet_sweep.scn: ok (10 drones, 180 runs"),
        "{stdout}"
    );
}

#[test]
fn check_reports_errors_on_stderr_and_exits_1() {
    let out = safegpt(&["check", "tests/scn/malformed/many_errors.scn"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("scn::unit::missing"), "{stderr}");
    assert!(
        stderr.contains("tests/scn/malformed/many_errors.scn:10:13"),
        "{stderr}"
    );
    assert!(stderr.contains("4 errors"), "{stderr}");
}

#[test]
fn check_json_prints_one_object_per_line() {
    let out = safegpt(&[
        "check",
        "--message-format",
        "json",
        "tests/scn/malformed/many_errors.scn",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4, "{stdout}");
    assert_eq!(lines[2]["code"], "scn::unit::missing");
    assert_eq!(lines[2]["line"], 10);
}

#[test]
fn check_applies_set() {
    let ok = safegpt(&["check", "scenarios/paper.scn", "--set", "fleet.size=20"]);
    assert!(ok.status.success());
    assert!(String::from_utf8_lossy(&ok.stdout).contains("(20 drones"));
    let bad = safegpt(&["check", "scenarios/paper.scn", "--set", "policy=gredy"]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("did you mean `greedy`?"));
}

#[test]
fn fmt_check_and_rewrite() {
    let dir = std::env::temp_dir().join(format!("safegpt-fmt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("ugly.scn");
    std::fs::write(&file, "seed=3 # root\nfleet{size=2;aircraft=paper_table}\n").unwrap();
    let path = file.to_str().unwrap();
    let check = safegpt(&["fmt", "--check", path]);
    assert_eq!(check.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&check.stdout).contains("would reformat"));
    assert!(safegpt(&["fmt", path]).status.success());
    let text = std::fs::read_to_string(&file).unwrap();
    assert_eq!(
        text,
        "seed = 3  # root\nfleet {\n    size = 2\n    aircraft = paper_table\n}\n"
    );
    assert!(safegpt(&["fmt", "--check", path]).status.success());
    assert!(
        safegpt(&["fmt", "--check", "scenarios/paper.scn"])
            .status
            .success()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
