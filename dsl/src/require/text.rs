//! How numbers, points and rectangles read in `require` diagnostics.

use safegpt_engine::geometry::Point;

/// A number with at most three decimals and no trailing zeros.
pub(crate) fn trim(x: f64) -> String {
    let s = format!("{x:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// A point as `(x m, y m)`.
pub(super) fn pt(p: &Point) -> String {
    format!("({} m, {} m)", trim(p.x), trim(p.y))
}

/// A rectangle from corner `a` to corner `b`, as `a..b`.
pub(super) fn rect(a: &Point, b: &Point) -> String {
    format!("{}..{}", pt(a), pt(b))
}
