//! The geographic scenario `scenarios/geo/riverside.scn`, whose geometry comes from a GeoJSON
//! file and lat/lon points: it checks, runs, sweeps and shows in the viewer through the
//! binary, and its lowered world is a golden snapshot.

use crate::common::{self, fresh_path};
use crate::viewer::page_data;

const SCENARIO: &str = "scenarios/geo/riverside.scn";

fn safegpt(args: &[&str]) -> String {
    common::ok(&common::safegpt(args))
}

#[test]
fn riverside_checks() {
    let said = safegpt(&["check", SCENARIO]);
    assert!(said.contains("riverside.scn: ok"), "{said}");
}

#[test]
fn riverside_runs_and_shows_its_imported_geometry_in_the_viewer() {
    let out = fresh_path("geo-run");
    safegpt(&["run", SCENARIO, "--out", out.to_str().unwrap(), "--view"]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    // 40 generated, 2 written with latlon, 3 imported from GeoJSON.
    assert_eq!(report["total_customers"], 45, "{report:#}");
    assert!(report["delivered"].as_u64().unwrap() > 0, "{report:#}");
    let html = std::fs::read_to_string(out.join("view.html")).unwrap();
    let world = &page_data(&html)["episodes"][0]["world"];
    let sectors: Vec<&str> = world["sectors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(sectors, ["west", "centre_south", "centre_north", "east"]);
    let zones: Vec<(&str, usize)> = world["no_fly"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| {
            let n = z["polygon_m"].as_array().map_or(0, Vec::len);
            (z["name"].as_str().unwrap(), n)
        })
        .collect();
    // The river band's 30 vertices, the octagon, and both parts of the MultiPolygon.
    assert_eq!(
        zones,
        [
            ("riverside", 30),
            ("hospital_helipad", 8),
            ("ministries_1", 4),
            ("ministries_2", 4)
        ]
    );
    assert_eq!(world["chargers"], 3, "three imported pads");
    assert_eq!(world["origin"]["lat_deg"], 52.5163);
    assert_eq!(world["origin"]["lon_deg"], 13.3777);
    assert!(html.contains("east of origin (m)") && html.contains("north of origin (m)"));

    // `safegpt view` of the run's trace draws the same map.
    let page = out.join("again.html");
    safegpt(&[
        "view",
        out.join("trace.jsonl").to_str().unwrap(),
        "--scenario",
        SCENARIO,
        "--out",
        page.to_str().unwrap(),
    ]);
    let again = std::fs::read_to_string(&page).unwrap();
    assert_eq!(&page_data(&again)["episodes"][0]["world"], world);
}

#[test]
fn riverside_sweeps() {
    let out = fresh_path("geo-sweep");
    safegpt(&["sweep", SCENARIO, "--quiet", "--out", out.to_str().unwrap()]);
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    // fleet.size = [2, 4] x seed = 1..2
    assert_eq!(runs.lines().count(), 1 + 4, "{runs}");
    assert!(
        runs.lines()
            .nth(1)
            .unwrap()
            .starts_with("run-00000,2,greedy,1,"),
        "{runs}"
    );
}

/// Coordinates rounded to the millimetre, so the snapshot does not hang on the last bits of
/// the platform's trigonometry.
fn rounded(v: serde_json::Value) -> serde_json::Value {
    match v {
        serde_json::Value::Number(n) => {
            let x = n.as_f64().unwrap();
            serde_json::json!((x * 1000.0).round() / 1000.0)
        }
        serde_json::Value::Array(a) => a.into_iter().map(rounded).collect(),
        serde_json::Value::Object(o) => o.into_iter().map(|(k, v)| (k, rounded(v))).collect(),
        other => other,
    }
}

#[test]
fn riverside_lowered_world_is_golden() {
    let loaded = safegpt_dsl::load_file_in(common::root(), std::path::Path::new(SCENARIO), &[])
        .unwrap_or_else(|d| panic!("{}", d.render_human()));
    let s = &loaded.scenario;
    let world = rounded(serde_json::to_value(&s.world).unwrap());
    let customers = rounded(serde_json::to_value(&s.customers.explicit).unwrap());
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("../../golden/geo");
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(|| {
        insta::assert_json_snapshot!("riverside_world", world);
        insta::assert_json_snapshot!("riverside_customers", customers);
    });
    assert_eq!(s.chargers.count, 3);
}
