//! Delivery deadlines (`customers { deadline = ... }`): a delivery after its order's
//! deadline still happens but is a miss, and the success rate counts on-time deliveries.
//! Broken on purpose (lateness never counted), the first test fails.

use crate::common;

use safegpt_engine::report::EpisodeReport;
use std::path::Path;

fn paper(sets: &[&str]) -> EpisodeReport {
    common::shipped_report("paper.scn", sets)
}

#[test]
fn late_deliveries_are_misses() {
    // All 100 orders at the start; the fleet needs about 17 minutes for them.
    let r = paper(&["customers.deadline=10 min"]);
    let on_time = r.on_time.expect("a deadline was set");
    assert_eq!(r.delivered, 100);
    assert!(
        on_time < r.delivered && on_time > 0,
        "{on_time} of {}",
        r.delivered
    );
    assert_eq!(r.success_rate, f64::from(on_time) / f64::from(r.ordered));
    // A deadline nobody can miss changes nothing but the count.
    let loose = paper(&["customers.deadline=5 h"]);
    assert_eq!(loose.on_time, Some(loose.delivered));
    assert_eq!(loose.success_rate, 1.0);
    assert_eq!(
        loose.total_distance_m, r.total_distance_m,
        "policies do not see deadlines"
    );
}

#[test]
fn without_a_deadline_nothing_is_late() {
    let r = paper(&[]);
    assert_eq!(r.on_time, None);
    assert_eq!(
        r.success_rate,
        f64::from(r.delivered) / f64::from(r.ordered)
    );
    let json = serde_json::to_string(&r).unwrap();
    assert!(
        !json.contains("on_time"),
        "absent from reports without deadlines"
    );
}

#[test]
fn a_deadline_needs_a_positive_duration() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.scn");
    for bad in ["customers.deadline=0 s", "customers.deadline=10"] {
        let err = safegpt_dsl::load_file(&path, &[bad.to_string()]).expect_err(bad);
        let shown = err.render_human();
        assert!(shown.contains("deadline"), "{bad}: {shown}");
    }
}
