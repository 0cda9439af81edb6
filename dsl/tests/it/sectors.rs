//! Polygon sectors that tile the bounds and share edges exactly: no gap, no overlap (issue 33's
//! bug: a shared horizontal edge was reported as `scn::geometry::sectors_gap`).

use safegpt_dsl::load_str;

/// A scenario whose world is `world`, everything else minimal.
fn scenario(world: &str, extra: &str) -> String {
    format!(
        "world {{\n{world}\n}}\nfleet {{\n    size = 2\n    aircraft = paper_table\n}}\n\
         chargers {{\n    count = 1\n    power = 360 kW\n}}\n\
         customers {{\n    generate {{\n        count = 10\n    }}\n}}\n\
         horizon = 30 steps of 10 s\n{extra}\n"
    )
}

fn codes(src: &str) -> Vec<String> {
    match load_str("sectors.scn", src, &[]) {
        Ok(_) => Vec::new(),
        Err(d) => d.problems().iter().map(|p| p.code.to_string()).collect(),
    }
}

const SHARED_HORIZONTAL: &str = "    bounds = square(2000 m)
    sector south_half = polygon((-1000 m, -1000 m), (1000 m, -1000 m), (1000 m, 0 m), (-1000 m, 0 m))
    sector north_half = polygon((-1000 m, 0 m), (1000 m, 0 m), (1000 m, 1000 m), (-1000 m, 1000 m))";

const SHARED_VERTICAL: &str = "    bounds = square(2000 m)
    sector west_half = polygon((-1000 m, -1000 m), (0 m, -1000 m), (0 m, 1000 m), (-1000 m, 1000 m))
    sector east_half = polygon((0 m, -1000 m), (1000 m, -1000 m), (1000 m, 1000 m), (0 m, 1000 m))";

const FOUR_QUADRANTS: &str = "    bounds = square(2000 m)
    warehouse = (10 m, 10 m)
    sector sw = polygon((-1000 m, -1000 m), (0 m, -1000 m), (0 m, 0 m), (-1000 m, 0 m))
    sector se = polygon((0 m, -1000 m), (1000 m, -1000 m), (1000 m, 0 m), (0 m, 0 m))
    sector ne = polygon((0 m, 0 m), (1000 m, 0 m), (1000 m, 1000 m), (0 m, 1000 m))
    sector nw = polygon((-1000 m, 0 m), (0 m, 0 m), (0 m, 1000 m), (-1000 m, 1000 m))";

/// The world example of `docs/scn.md` as it was, without its 0.01 m overlap.
const DOCS_EXAMPLE_EXACT: &str = "    bounds = box((-600 m, -400 m), (600 m, 400 m))
    sector west_half = polygon((-600 m, -400 m), (0 m, -400 m), (0 m, 400 m), (-600 m, 400 m))
    sector east_half = polygon((0 m, -400 m), (600 m, -400 m), (600 m, 400 m), (0 m, 400 m))";

#[test]
fn sectors_sharing_a_horizontal_edge_cover_the_square() {
    assert_eq!(
        codes(&scenario(SHARED_HORIZONTAL, "")),
        Vec::<String>::new()
    );
}

#[test]
fn sectors_sharing_a_vertical_edge_cover_the_square() {
    assert_eq!(codes(&scenario(SHARED_VERTICAL, "")), Vec::<String>::new());
}

#[test]
fn four_quadrants_sharing_edges_and_a_corner_cover_the_square() {
    assert_eq!(codes(&scenario(FOUR_QUADRANTS, "")), Vec::<String>::new());
}

#[test]
fn the_docs_example_needs_no_overlap() {
    assert_eq!(
        codes(&scenario(DOCS_EXAMPLE_EXACT, "")),
        Vec::<String>::new()
    );
}

#[test]
fn shared_edges_are_not_an_overlap() {
    for world in [SHARED_HORIZONTAL, SHARED_VERTICAL, FOUR_QUADRANTS] {
        let src = scenario(world, "require sectors_disjoint");
        assert_eq!(codes(&src), Vec::<String>::new(), "{world}");
    }
}

#[test]
fn a_real_gap_is_still_reported() {
    let gap = SHARED_HORIZONTAL.replace(
        "(1000 m, 0 m), (-1000 m, 0 m))",
        "(1000 m, -100 m), (-1000 m, -100 m))",
    );
    assert_ne!(gap, SHARED_HORIZONTAL);
    assert_eq!(
        codes(&scenario(&gap, "")),
        vec!["scn::geometry::sectors_gap"],
        "{gap}"
    );
}

#[test]
fn a_real_overlap_is_still_reported() {
    let overlap = SHARED_HORIZONTAL.replace(
        "(1000 m, 0 m), (-1000 m, 0 m))",
        "(1000 m, 100 m), (-1000 m, 100 m))",
    );
    assert_ne!(overlap, SHARED_HORIZONTAL);
    let src = scenario(&overlap, "require sectors_disjoint");
    assert_eq!(
        codes(&src),
        vec!["scn::geometry::sectors_overlap"],
        "{overlap}"
    );
}

/// A customer exactly on a shared edge belongs to the first sector listed, like every point.
#[test]
fn a_point_on_a_shared_edge_belongs_to_the_first_sector() {
    let l = load_str("sectors.scn", &scenario(SHARED_HORIZONTAL, ""), &[]).unwrap();
    let w = &l.scenario.world;
    let on_edge = safegpt_engine::geometry::point(-972.973, 0.0);
    assert_eq!(w.sector_of(&on_edge), Some(0));
    let corner = safegpt_engine::geometry::point(0.0, 0.0);
    assert_eq!(w.sector_of(&corner), Some(0));
}
