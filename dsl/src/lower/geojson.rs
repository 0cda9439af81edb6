//! `geojson NAME = file("area.geojson", kind = KIND, kind_key = "kind", name_key = "name")` in
//! `world`: features of a GeoJSON file (RFC 7946) become no-fly zones, sectors, the warehouse,
//! charging pads and customers.
//!
//! Each feature's kind is the definition's `kind`, or else the value of its `kind_key`
//! property (default `"kind"`), so one FeatureCollection can hold every kind; its name is its
//! `name_key` property (default `"name"`). Coordinates are longitude, latitude (RFC 7946) and
//! are projected around the world's origin (`projection`). Parsing is `geojson`'s; polygon
//! validity (closed rings, enough points, self-intersections) and area are `geo`'s.
//! Every problem is reported at the feature, in the GeoJSON file, with its index and name.

use super::projection;
use super::values::{Cx, geo_problem, split_args};
use crate::ast::{Ident, Value, ValueKind};
use crate::diagnostics::Diag;
use crate::imports::GeoSource;
use crate::source::{FileId, Span};
use geo::{Area, Validation};
use safegpt_engine::geometry::{Point, Polygon};
use safegpt_engine::scenario::{ExplicitCustomer, GeoOrigin};
use serde::Deserialize;
use serde_json::value::RawValue;

/// What a feature becomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// A no-fly zone (Polygon or MultiPolygon: one zone per part).
    NoFly,
    /// A sector (Polygon, or a MultiPolygon of one part).
    Sector,
    /// The warehouse (Point; at most one in the scenario).
    Warehouse,
    /// A charging pad (Point, at the warehouse): each adds one to `chargers.count`.
    Charger,
    /// An explicit customer (Point), ordering at the start.
    Customer,
}

impl Kind {
    /// Every kind, in the order the docs list them.
    pub(crate) const ALL: [Kind; 5] = [
        Kind::NoFly,
        Kind::Sector,
        Kind::Warehouse,
        Kind::Charger,
        Kind::Customer,
    ];

    /// The kind's name in scenarios and in GeoJSON properties.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Kind::NoFly => "no_fly",
            Kind::Sector => "sector",
            Kind::Warehouse => "warehouse",
            Kind::Charger => "charger",
            Kind::Customer => "customer",
        }
    }

    fn names() -> Vec<&'static str> {
        Kind::ALL.iter().map(|k| k.name()).collect()
    }

    fn from_name(s: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.name() == s)
    }

    fn is_area(self) -> bool {
        matches!(self, Kind::NoFly | Kind::Sector)
    }
}

/// The farthest an imported charging pad may stand from the warehouse, metres: pads are at
/// the warehouse (the engine has no charger positions).
pub(crate) const CHARGER_REACH_M: f64 = 200.0;

/// Imports of the chargers' and customers' blocks, carried from `world` to them.
#[derive(Debug, Default)]
pub(crate) struct Carried {
    /// Charging pads: position and the feature that placed it.
    pub chargers: Vec<(Point, Span)>,
    /// Customers and the feature that placed each.
    pub customers: Vec<(ExplicitCustomer, Span)>,
}

/// What one `geojson` definition brought into the world.
#[derive(Debug, Default)]
pub(super) struct Imported {
    /// Sectors, in feature order.
    pub sectors: Vec<(String, Polygon, Span)>,
    /// No-fly zones, in feature order (a MultiPolygon's parts named `NAME_1`, `NAME_2`, ...).
    pub no_fly: Vec<(String, Polygon, Span)>,
    /// Warehouses (more than one is an error the caller reports).
    pub warehouses: Vec<(Point, Span)>,
}

/// The top of a GeoJSON text: a FeatureCollection's features kept as raw slices of the text,
/// so that each problem can point at its feature.
#[derive(Deserialize)]
struct Top<'a> {
    #[serde(rename = "type")]
    kind: Option<String>,
    #[serde(borrow, default)]
    features: Option<Vec<&'a RawValue>>,
}

/// How features are read: the definition's options.
struct Options {
    kind: Option<Kind>,
    kind_key: String,
    name_key: String,
}

/// Lowers `geojson LABEL = file(...)`.
pub(super) fn import(cx: &mut Cx, label: &Ident, v: &Value) -> Option<Imported> {
    let ValueKind::Call { name, args } = &v.kind else {
        cx.mismatch(v, "geojson", "`file(\"area.geojson\")`");
        return None;
    };
    if name.name != "file" {
        cx.mismatch(v, "geojson", "`file(\"area.geojson\")`");
        return None;
    }
    let (pos, named) = split_args(cx, "file", args, &["kind", "kind_key", "name_key"]);
    let [path] = pos.as_slice() else {
        cx.push(
            Diag::error(
                "scn::call::arity",
                v.span,
                format!("`file` takes one path, found {}", pos.len()),
            )
            .label("wrong number of arguments")
            .help("write `file(\"area.geojson\")`, options by name: `file(\"zones.geojson\", kind = no_fly)`"),
        );
        return None;
    };
    let mut opts = Options {
        kind: None,
        kind_key: "kind".into(),
        name_key: "name".into(),
    };
    for (key, value) in named {
        match key {
            "kind" => {
                let k = cx.symbol(value, "file kind", &Kind::names(), "GeoJSON kind")?;
                opts.kind = Kind::from_name(&k);
            }
            "kind_key" => opts.kind_key = cx.string(value, "kind_key")?,
            _ => opts.name_key = cx.string(value, "name_key")?,
        }
    }
    let ValueKind::Str(path_str) = &path.kind else {
        cx.mismatch(path, "geojson file", "a path in double quotes");
        return None;
    };
    // Files are read with the scenario, before parameters and `--set` apply, so the path
    // must be the string written here; a failed read was reported where it was read.
    let Some(source) = cx.geo_files.get(&path_str.span).cloned() else {
        if !cx.geo_read_failed.contains(&path_str.span) {
            cx.push(
                Diag::error(
                    "scn::geojson::path",
                    path.span,
                    "a GeoJSON file's path must be written here, as a string in the file",
                )
                .label("not read: the path comes from a parameter or `--set`")
                .help("write the path itself, e.g. `file(\"zones.geojson\")`; to switch maps, switch scenario files"),
            );
        }
        return None;
    };
    let Some(origin) = cx.origin else {
        if cx.origin_written {
            return None;
        }
        cx.push(
            Diag::error(
                "scn::geo::no_origin",
                v.span,
                format!(
                    "`geojson {}` imports latitudes and longitudes, but the world has no origin",
                    label.name
                ),
            )
            .label("needs a geographic origin")
            .help("add `origin = latlon(LAT, LON)` to `world`: the point (0 m, 0 m), with x east and y north"),
        );
        return None;
    };
    let file = path_str.value.as_str();
    read(cx, &source, file, &opts, &origin)
}

/// Reads every feature of `source`.
fn read(
    cx: &mut Cx,
    source: &GeoSource,
    file: &str,
    opts: &Options,
    origin: &GeoOrigin,
) -> Option<Imported> {
    let text = source.text.as_str();
    let top: Top = match serde_json::from_str(text) {
        Ok(t) => t,
        Err(e) => {
            let at = offset_of(text, e.line(), e.column());
            let (code, label, help) = if e.is_data() {
                (
                    "scn::geojson::structure",
                    "not GeoJSON",
                    "a GeoJSON file is a FeatureCollection: `{\"type\": \"FeatureCollection\", \"features\": [...]}`",
                )
            } else {
                (
                    "scn::geojson::syntax",
                    "invalid JSON here",
                    "fix the JSON at this line and column (a missing comma or bracket is the usual cause)",
                )
            };
            cx.push(
                Diag::error(
                    code,
                    Span::new(source.id, at, next_boundary(text, at)),
                    format!("`{file}` is not valid JSON: {e}"),
                )
                .label(label)
                .help(help),
            );
            return None;
        }
    };
    let features: Vec<&str> = match (top.kind.as_deref(), top.features) {
        (Some("FeatureCollection"), Some(f)) => f.iter().map(|r| r.get()).collect(),
        (Some("Feature"), _) => vec![text.trim()],
        (Some("FeatureCollection"), None) => {
            cx.push(
                Diag::error(
                    "scn::geojson::structure",
                    feature_start(source.id, text, text.trim_start()),
                    format!("`{file}` is a FeatureCollection without a `features` array"),
                )
                .label("no `features`")
                .help("add `\"features\": [...]`, one Feature per zone, sector or point"),
            );
            return None;
        }
        (other, _) => {
            let what = other.map_or("an object without `type`".to_string(), |t| {
                format!("a `{t}`")
            });
            cx.push(
                Diag::error(
                    "scn::geojson::structure",
                    feature_start(source.id, text, text.trim_start()),
                    format!("`{file}` is {what}, not a FeatureCollection or a Feature"),
                )
                .label("expected a FeatureCollection")
                .help("wrap the geometries in features with a `name` property: `{\"type\": \"FeatureCollection\", \"features\": [{\"type\": \"Feature\", \"properties\": {\"name\": \"...\"}, \"geometry\": ...}]}`"),
            );
            return None;
        }
    };
    let mut out = Imported::default();
    let mut ok = true;
    for (index, raw) in features.iter().enumerate() {
        let at = Feature {
            file,
            index,
            name: None,
            span: feature_start(source.id, text, raw),
        };
        ok &= feature(cx, raw, at, opts, origin, &mut out).is_some();
    }
    ok.then_some(out)
}

/// Where a feature is, for messages.
struct Feature<'a> {
    file: &'a str,
    index: usize,
    name: Option<String>,
    span: Span,
}

impl Feature<'_> {
    /// `` `file` feature 2 (`river`) ``.
    fn describe(&self) -> String {
        match &self.name {
            Some(n) => format!("`{}` feature {} (`{n}`)", self.file, self.index),
            None => format!("`{}` feature {}", self.file, self.index),
        }
    }

    fn error(&self, code: &'static str, what: impl std::fmt::Display) -> Diag {
        Diag::error(code, self.span, format!("{}: {what}", self.describe()))
    }
}

fn feature(
    cx: &mut Cx,
    raw: &str,
    mut at: Feature,
    opts: &Options,
    origin: &GeoOrigin,
    out: &mut Imported,
) -> Option<()> {
    let f: geojson::Feature = match serde_json::from_str(raw) {
        Ok(f) => f,
        Err(e) => {
            cx.push(
                at.error("scn::geojson::structure", format!("not a GeoJSON feature: {e}"))
                    .label("not a feature")
                    .help("a feature is `{\"type\": \"Feature\", \"properties\": {...}, \"geometry\": {...}}` (RFC 7946 §3.2)"),
            );
            return None;
        }
    };
    let props = f.properties.as_ref();
    let name = props.and_then(|p| p.get(&opts.name_key));
    let name = match name {
        Some(serde_json::Value::String(s)) => {
            at.name = Some(s.clone());
            if !is_name(s) {
                cx.push(
                    at.error(
                        "scn::geojson::name",
                        format!("`{s}` is not a name a scenario can refer to"),
                    )
                    .label("not a name")
                    .help(format!(
                        "use letters, digits and `_`, not starting with a digit, e.g. `\"{}\"`",
                        to_name(s)
                    )),
                );
                return None;
            }
            s.clone()
        }
        _ => {
            cx.push(
                at.error("scn::geojson::name", format!("has no string property `{}`", opts.name_key))
                    .label("unnamed feature")
                    .help(format!(
                        "add `\"{}\": \"NAME\"` to the feature's `properties`, or read another property with `file(..., name_key = \"label\")`",
                        opts.name_key
                    )),
            );
            return None;
        }
    };
    let kind = match opts.kind {
        Some(k) => k,
        None => match props.and_then(|p| p.get(&opts.kind_key)) {
            Some(serde_json::Value::String(s)) => match Kind::from_name(s) {
                Some(k) => k,
                None => {
                    cx.push(
                        at.error("scn::geojson::kind", format!("unknown kind `{s}`"))
                            .label("not a kind")
                            .help(crate::suggest::did_you_mean(s, &Kind::names(), "kinds")),
                    );
                    return None;
                }
            },
            _ => {
                cx.push(
                    at.error("scn::geojson::kind", format!("has no string property `{}`", opts.kind_key))
                        .label("no kind")
                        .help(format!(
                            "add `\"{}\": \"no_fly\"` (or `sector`, `warehouse`, `charger`, `customer`) to its properties, or give every feature one kind with `file(..., kind = no_fly)`",
                            opts.kind_key
                        )),
                );
                return None;
            }
        },
    };
    let Some(geometry) = f.geometry.as_ref() else {
        cx.push(
            at.error("scn::geojson::geometry", "has no geometry")
                .label("null geometry")
                .help(if kind.is_area() {
                    "give it a Polygon or MultiPolygon geometry"
                } else {
                    "give it a Point geometry"
                }),
        );
        return None;
    };
    match (&geometry.value, kind.is_area()) {
        (geojson::Value::Point(p), false) => {
            let pt = position(cx, &at, p, origin)?;
            match kind {
                Kind::Warehouse => out.warehouses.push((pt, at.span)),
                Kind::Charger => cx.imported.chargers.push((pt, at.span)),
                _ => cx.imported.customers.push((
                    ExplicitCustomer {
                        label: Some(name),
                        position: pt,
                        arrival_s: 0.0,
                    },
                    at.span,
                )),
            }
        }
        (geojson::Value::Polygon(rings), true) => {
            let poly = polygon(cx, &at, rings, origin)?;
            let list = if kind == Kind::Sector {
                &mut out.sectors
            } else {
                &mut out.no_fly
            };
            list.push((name, poly, at.span));
        }
        (geojson::Value::MultiPolygon(parts), true) => {
            if kind == Kind::Sector && parts.len() != 1 {
                cx.push(
                    at.error(
                        "scn::geojson::geometry",
                        format!(
                            "a sector is one polygon, but this MultiPolygon has {} parts",
                            parts.len()
                        ),
                    )
                    .label("several parts")
                    .help("split it into one sector feature per part, each with its own name"),
                );
                return None;
            }
            let mut polys = Vec::new();
            for rings in parts {
                polys.push(polygon(cx, &at, rings, origin));
            }
            let polys: Vec<Polygon> = polys.into_iter().collect::<Option<_>>()?;
            let single = polys.len() == 1;
            for (i, poly) in polys.into_iter().enumerate() {
                let part = if single {
                    name.clone()
                } else {
                    format!("{name}_{}", i + 1)
                };
                if kind == Kind::Sector {
                    out.sectors.push((part, poly, at.span));
                } else {
                    out.no_fly.push((part, poly, at.span));
                }
            }
        }
        (other, _) => {
            let ty = other.type_name();
            let wanted = if kind.is_area() {
                "a Polygon or MultiPolygon"
            } else {
                "a Point"
            };
            cx.push(
                at.error(
                    "scn::geojson::geometry",
                    format!("a {} needs {wanted}, found a {ty}", kind.name()),
                )
                .label(format!("{ty} geometry"))
                .help(if kind.is_area() {
                    "draw the area as a closed Polygon, or import the feature as another kind"
                } else {
                    "give the feature a Point geometry (a polygon's centre is not guessed)"
                }),
            );
            return None;
        }
    }
    Some(())
}

/// A `[lon, lat]` position on the plane.
fn position(cx: &mut Cx, at: &Feature, p: &[f64], origin: &GeoOrigin) -> Option<Point> {
    let &[lon, lat, ..] = p else {
        cx.push(
            at.error(
                "scn::geojson::structure",
                format!("a position has {} numbers, not 2", p.len()),
            )
            .label("short position")
            .help("write each position as `[longitude, latitude]` in degrees (RFC 7946 §3.1.1)"),
        );
        return None;
    };
    match projection::project(origin, lat, lon) {
        Ok(pt) => Some(pt),
        Err(problem) => {
            let d = geo_problem(at.span, problem, &at.describe()).help(
                "GeoJSON positions are `[longitude, latitude]`, longitude first (RFC 7946 §3.1.1): check the order, or move the origin nearer",
            );
            cx.push(d);
            None
        }
    }
}

/// A Polygon's rings as an engine polygon: one closed exterior ring, no holes, valid as
/// `geo` sees it, with an area.
fn polygon(
    cx: &mut Cx,
    at: &Feature,
    rings: &[Vec<Vec<f64>>],
    origin: &GeoOrigin,
) -> Option<Polygon> {
    let Some(exterior) = rings.first() else {
        cx.push(
            at.error("scn::geojson::polygon", "the polygon has no ring")
                .label("empty polygon")
                .help("give the polygon its boundary: `[[[lon, lat], [lon, lat], [lon, lat], [lon, lat]]]`, first position repeated last"),
        );
        return None;
    };
    if rings.len() > 1 {
        cx.push(
            at.error(
                "scn::geojson::polygon",
                format!(
                    "the polygon has {} holes; areas with holes are not supported",
                    rings.len() - 1
                ),
            )
            .label("polygon with holes")
            .help("split the area into polygons without holes, or drop the inner rings"),
        );
        return None;
    }
    if exterior.len() < 4 {
        cx.push(
            at.error("scn::geojson::polygon", format!("the ring has {} positions; a closed ring needs at least 4 (three corners and the first again)", exterior.len()))
                .label("too few positions")
                .help("list three or more corners and repeat the first position at the end"),
        );
        return None;
    }
    if exterior.first() != exterior.last() {
        cx.push(
            at.error(
                "scn::geojson::polygon",
                "the ring is not closed: its last position differs from its first",
            )
            .label("open ring")
            .help("repeat the first position at the end of the ring (RFC 7946 §3.1.6)"),
        );
        return None;
    }
    let mut pts = Vec::with_capacity(exterior.len());
    for p in exterior {
        pts.push(position(cx, at, p, origin)?);
    }
    let ring: geo::LineString = pts.iter().map(|p| geo::coord! { x: p.x, y: p.y }).collect();
    let shape = geo::Polygon::new(ring, Vec::new());
    if let Some(problem) = shape.validation_errors().first() {
        cx.push(
            at.error(
                "scn::geojson::polygon",
                format!("the polygon is not valid: {problem}"),
            )
            .label("invalid polygon")
            .help("list the corners in order around the boundary, edges crossing nowhere"),
        );
        return None;
    }
    if shape.unsigned_area() < 1.0 {
        cx.push(
            at.error(
                "scn::geojson::polygon",
                "the polygon encloses less than 1 m²",
            )
            .label("degenerate polygon")
            .help("check the positions: are they distinct corners of an area?"),
        );
        return None;
    }
    pts.pop();
    Some(Polygon { vertices: pts })
}

/// Whether `s` is a scenario name: letters, digits and `_`, not starting with a digit.
fn is_name(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// A name made of `s`: other characters become `_`, lower case, a leading digit prefixed.
fn to_name(s: &str) -> String {
    let mut n: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    if !n.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
        n.insert(0, '_');
    }
    n
}

/// The end of the character at byte `at` of `text` (at most the text's end).
fn next_boundary(text: &str, at: usize) -> usize {
    text.get(at..)
        .and_then(|rest| rest.chars().next())
        .map_or(text.len(), |c| at + c.len_utf8())
}

/// The byte offset of 1-based `line` and `column` in `text` (serde_json's error position).
fn offset_of(text: &str, line: usize, column: usize) -> usize {
    let start: usize = text
        .split_inclusive('\n')
        .take(line.saturating_sub(1))
        .map(str::len)
        .sum();
    let line_text = text.get(start..).unwrap_or("");
    // serde_json counts the column in bytes; step back to a character boundary.
    let mut at = (start + column.saturating_sub(1)).min(start + line_text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    at
}

/// The span of the first character of `part`, a slice of `text` (a feature's opening brace:
/// features are often one long line each).
fn feature_start(file: FileId, text: &str, part: &str) -> Span {
    let start = (part.as_ptr() as usize).saturating_sub(text.as_ptr() as usize);
    let start = start.min(text.len());
    Span::new(file, start, (start + 1).min(text.len()))
}

#[cfg(test)]
mod tests {
    use super::{next_boundary, offset_of};

    /// serde_json gives columns in bytes: on a line with `ß` (two bytes) the offset is the
    /// byte it names, not that many characters in, and never inside a character.
    #[test]
    fn json_error_columns_are_bytes() {
        let text = "{\n  \"name\": \"Straße\" x\n}";
        let line2 = "  \"name\": \"Straße\" x";
        let x = line2.find('x').unwrap();
        let at = offset_of(text, 2, x + 1);
        assert_eq!(&text[at..at + 1], "x");
        // A column inside `ß` steps back to its first byte.
        let sz = line2.find('ß').unwrap();
        let inside = offset_of(text, 2, sz + 2);
        assert!(text.is_char_boundary(inside));
        assert_eq!(next_boundary(text, inside) - inside, 'ß'.len_utf8());
        assert_eq!(next_boundary(text, text.len()), text.len());
    }
}
