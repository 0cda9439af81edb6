//! GeoJSON import options and the rules that tie imported features to the rest of the
//! scenario (kinds, names, chargers, the warehouse), on files given in memory.

use safegpt_dsl::load_str_with_files;
use safegpt_engine::geometry::Zone;

/// A scenario around `world_extra` (inside `world`) and `chargers` (the chargers block body).
fn scenario(world_extra: &str, chargers: &str) -> String {
    format!(
        "world {{\n    origin = latlon(52.5163, 13.3777)\n    bounds = square(2 km)\n{world_extra}\n}}\n\
         fleet {{\n    size = 2\n    aircraft = paper_table\n}}\n\
         chargers {{\n{chargers}\n}}\n\
         customers {{\n    generate {{\n        count = 5\n    }}\n}}\n\
         horizon = 30 steps of 10 s\n"
    )
}

fn feature(props: &str, geometry: &str) -> String {
    format!(r#"{{"type": "Feature", "properties": {{{props}}}, "geometry": {geometry}}}"#)
}

fn collection(features: &[String]) -> String {
    format!(
        r#"{{"type": "FeatureCollection", "features": [{}]}}"#,
        features.join(",\n")
    )
}

/// A square of about 70 m x 60 m north-east of the origin.
const SQUARE: &str = r#"{"type": "Polygon", "coordinates": [[[13.3790, 52.5170], [13.3800, 52.5170], [13.3800, 52.5175], [13.3790, 52.5175], [13.3790, 52.5170]]]}"#;
const POINT: &str = r#"{"type": "Point", "coordinates": [13.3777, 52.5163]}"#;

fn codes(src: &str, geojson: &str) -> Vec<&'static str> {
    match load_str_with_files("t.scn", src, &[], &[("a.geojson", geojson)]) {
        Ok(_) => Vec::new(),
        Err(d) => d.codes(),
    }
}

#[test]
fn the_kind_argument_overrides_the_property_and_name_key_picks_the_name() {
    let file = collection(&[feature(r#""label": "park", "kind": "sector""#, SQUARE)]);
    let src = scenario(
        r#"    geojson parks = file("a.geojson", kind = no_fly, name_key = "label")"#,
        "    power = 360 kW",
    );
    let l = load_str_with_files("t.scn", &src, &[], &[("a.geojson", &file)])
        .unwrap_or_else(|d| panic!("{}", d.render_human()));
    let w = &l.scenario.world;
    assert_eq!(w.no_fly_zones.len(), 1);
    assert_eq!(w.no_fly_zones[0].name, "park");
    let Zone::Polygon(p) = &w.no_fly_zones[0].zone else {
        panic!("not a polygon")
    };
    // Four corners (the closing position dropped), north-east of the origin.
    assert_eq!(p.vertices.len(), 4);
    assert!(p.vertices.iter().all(|v| v.x > 80.0 && v.y > 70.0), "{p:?}");
    // Without `kind`, the property says sector: compass sectors give way to it.
    let src = scenario(
        r#"    geojson parks = file("a.geojson", name_key = "label")"#,
        "    power = 360 kW",
    );
    assert_eq!(codes(&src, &file), ["scn::geometry::sectors_gap"]);
}

#[test]
fn imported_pads_set_the_charger_count_and_conflict_with_a_written_one() {
    let pads = collection(&[
        feature(r#""name": "p1", "kind": "charger""#, POINT),
        feature(r#""name": "p2", "kind": "charger""#, POINT),
    ]);
    let world = r#"    geojson pads = file("a.geojson")"#;
    let l = load_str_with_files(
        "t.scn",
        &scenario(world, "    power = 360 kW"),
        &[],
        &[("a.geojson", &pads)],
    )
    .unwrap();
    assert_eq!(l.scenario.chargers.count, 2);
    assert_eq!(
        codes(&scenario(world, "    count = 2\n    power = 360 kW"), &pads),
        ["scn::conflict"]
    );
    let far = pads.replace("[13.3777, 52.5163]}}]", "[13.3820, 52.5163]}}]");
    assert_ne!(far, pads);
    assert_eq!(
        codes(&scenario(world, "    power = 360 kW"), &far),
        ["scn::geojson::charger_away"]
    );
}

#[test]
fn one_warehouse_only() {
    let depot = collection(&[feature(r#""name": "depot", "kind": "warehouse""#, POINT)]);
    let import = r#"    geojson depot = file("a.geojson")"#;
    assert!(codes(&scenario(import, "    power = 360 kW"), &depot).is_empty());
    let both = format!("    warehouse = (0 m, 0 m)\n{import}");
    assert_eq!(
        codes(&scenario(&both, "    power = 360 kW"), &depot),
        ["scn::conflict"]
    );
}

#[test]
fn holes_multi_part_sectors_and_duplicate_names_are_errors() {
    let holed = SQUARE.replace(
        "]]]}",
        "]], [[13.3792, 52.5171], [13.3795, 52.5171], [13.3795, 52.5173], [13.3792, 52.5171]]]}",
    );
    let world = r#"    geojson z = file("a.geojson", kind = no_fly)"#;
    let src = scenario(world, "    power = 360 kW");
    let file = collection(&[feature(r#""name": "holed""#, &holed)]);
    assert_eq!(codes(&src, &file), ["scn::geojson::polygon"]);
    let multi = format!(
        r#"{{"type": "MultiPolygon", "coordinates": [{}, {}]}}"#,
        &SQUARE[35..SQUARE.len() - 1],
        &SQUARE[35..SQUARE.len() - 1]
    );
    let sectors = r#"    geojson z = file("a.geojson", kind = sector)"#;
    let file = collection(&[feature(r#""name": "two""#, &multi)]);
    assert_eq!(
        codes(&scenario(sectors, "    power = 360 kW"), &file),
        ["scn::geojson::geometry"]
    );
    let twice = collection(&[
        feature(r#""name": "same""#, SQUARE),
        feature(r#""name": "same""#, SQUARE),
    ]);
    assert_eq!(codes(&src, &twice), ["scn::duplicate"]);
}

#[test]
fn bad_input_is_an_error_never_a_panic() {
    let src = scenario(r#"    geojson z = file("a.geojson")"#, "    power = 360 kW");
    for text in [
        "",
        "[]",
        "null",
        "{\"type\": \"Point\", \"coordinates\": [0, 0]}",
        "{\"type\": \"FeatureCollection\", \"features\": [1, \"x\", null]}",
        "{\"type\": \"FeatureCollection\", \"features\": [{\"type\": \"Feature\"}]}",
        "\u{feff}{\"type\": \"FeatureCollection\", \"features\": []}",
    ] {
        let c = codes(&src, text);
        assert!(!c.is_empty(), "{text:?} loaded");
        assert!(
            c.iter().all(|c| c.starts_with("scn::geojson::")),
            "{text:?}: {c:?}"
        );
    }
}

#[test]
fn the_geojson_file_is_part_of_the_source_hash() {
    let src = scenario(
        r#"    geojson z = file("a.geojson", kind = no_fly)"#,
        "    power = 360 kW",
    );
    let hash = |text: &str| {
        load_str_with_files("t.scn", &src, &[], &[("a.geojson", text)])
            .unwrap_or_else(|d| panic!("{}", d.render_human()))
            .source_hash
    };
    let one = collection(&[feature(r#""name": "park""#, SQUARE)]);
    let other = collection(&[feature(r#""name": "yard""#, SQUARE)]);
    assert_eq!(hash(&one), hash(&one));
    assert_ne!(hash(&one), hash(&other));
}
