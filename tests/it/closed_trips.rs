//! Distance as users mean it: the closed-trip distance counts every drone's way home, and
//! `end = all_home` lets the episode run until the fleet is back on the ground.
//!
//! Broken on purpose (the way home left out of the closed-trip figure, or `all_home` ending
//! at the last delivery), these tests fail.

use crate::common;

use safegpt_engine::report::EpisodeReport;
use safegpt_engine::scenario::EpisodeEnd;
use std::path::Path;

fn paper(end: &str, policy: &str) -> EpisodeReport {
    common::shipped_report(
        "paper.scn",
        &[&format!("end={end}"), &format!("policy={policy}")],
    )
}

/// Under the default end the fleet is cut short at the last delivery; the closed-trip
/// figure adds the ways home, and it is exactly what the fleet flies when the episode runs
/// until every drone has landed (greedy flies home once nothing is left to deliver).
#[test]
fn the_closed_trip_distance_is_what_the_fleet_flies_until_it_is_home() {
    for policy in ["greedy", "classical"] {
        let cut = paper("last_delivery", policy);
        let home = paper("all_home", policy);
        assert_eq!(cut.end_reason, "all_served", "{policy}");
        assert_eq!(home.end_reason, "all_home", "{policy}");
        assert!(home.end_s > cut.end_s, "{policy}: all_home ends later");
        assert_eq!(home.makespan_s, cut.makespan_s, "{policy}: same deliveries");
        assert!(
            cut.closed_trip_distance_m > cut.total_distance_m + 100.0,
            "{policy}: drones were still flying home at the last delivery: {} vs {}",
            cut.closed_trip_distance_m,
            cut.total_distance_m
        );
        assert!(
            (home.total_distance_m - home.closed_trip_distance_m).abs() < 1e-6,
            "{policy}: with every drone home both figures agree"
        );
        assert!(
            (cut.closed_trip_distance_m - home.total_distance_m).abs() < 1e-3,
            "{policy}: projected {} m, flown {} m",
            cut.closed_trip_distance_m,
            home.total_distance_m
        );
    }
}

#[test]
fn an_unknown_end_is_refused_with_the_choices() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.scn");
    let name = path.to_string_lossy();
    let text = std::fs::read_to_string(&path).expect("paper.scn");
    let text = format!("{text}\nend = everyone_home\n");
    let err = safegpt_dsl::load_str(&name, &text, &[]).expect_err("refused");
    let shown = err.render_human();
    assert!(shown.contains("everyone_home"), "{shown}");
    assert!(
        shown.contains("all_home") && shown.contains("last_delivery"),
        "{shown}"
    );
    let ok = safegpt_dsl::load_str(&name, &text.replace("everyone_home", "all_home"), &[])
        .unwrap_or_else(|d| panic!("{}", d.render_human()));
    assert_eq!(ok.scenario.horizon.end, EpisodeEnd::AllHome);
}
