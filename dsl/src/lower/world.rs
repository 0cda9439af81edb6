//! `world { bounds; warehouse; sector NAME = ...; no_fly NAME = ... }`.

use super::values::{Cx, split_args};
use super::{Fields, missing_key};
use crate::ast::{Stmt, Value, ValueKind};
use crate::diagnostics::Diag;
use crate::schema;
use crate::source::Span;
use crate::units;
use safegpt_engine::geometry::{
    Bounds, Compass, Point, Polygon, SectorShape, Zone, distance, point,
};
use safegpt_engine::scenario::{NoFlyZone, SectorSpec, WorldSpec};
use std::collections::BTreeMap;

const COMPASS: &[&str] = &["east", "north", "west", "south"];

pub(super) fn lower(
    cx: &mut Cx,
    body: &[Stmt],
    spans: &mut BTreeMap<String, Span>,
) -> Option<WorldSpec> {
    let f = Fields::new(cx, "world", body, &schema::WORLD);
    if let Some(v) = f.value("origin") {
        spans.insert("world.origin".into(), v.span);
        cx.origin_written = true;
        cx.origin = cx.degrees(v, "origin");
    }
    let bounds = match f.value("bounds") {
        Some(v) => {
            spans.insert("world.bounds".into(), v.span);
            bounds(cx, v)
        }
        None => {
            cx.push(missing_key(
                body,
                "world",
                "bounds",
                "bounds = square(1000 m)",
            ));
            None
        }
    };
    let warehouse = match f.value("warehouse") {
        Some(v) => {
            spans.insert("world.warehouse".into(), v.span);
            cx.point(v, "warehouse")
        }
        None => Some(point(0.0, 0.0)),
    };
    let mut sectors = Vec::new();
    let mut ok = true;
    for (i, (label, v)) in f.defs("sector").into_iter().enumerate() {
        spans.insert(format!("world.sectors[{i}]"), v.span);
        match sector_shape(cx, v) {
            Some(shape) => sectors.push(SectorSpec {
                name: label.name.clone(),
                shape,
            }),
            None => ok = false,
        }
    }
    let mut no_fly_zones = Vec::new();
    for (i, (label, v)) in f.defs("no_fly").into_iter().enumerate() {
        spans.insert(format!("world.no_fly_zones[{i}]"), v.span);
        match zone(cx, v) {
            Some(zone) => no_fly_zones.push(NoFlyZone {
                name: label.name.clone(),
                zone,
            }),
            None => ok = false,
        }
    }
    let mut imported_warehouses = Vec::new();
    for (label, v) in f.defs("geojson") {
        let Some(imported) = super::geojson::import(cx, label, v) else {
            ok = false;
            continue;
        };
        for (name, polygon, span) in imported.sectors {
            spans.insert(format!("world.sectors[{}]", sectors.len()), span);
            sectors.push(SectorSpec {
                name,
                shape: SectorShape::Polygon { polygon },
            });
        }
        for (name, polygon, span) in imported.no_fly {
            spans.insert(format!("world.no_fly_zones[{}]", no_fly_zones.len()), span);
            no_fly_zones.push(NoFlyZone {
                name,
                zone: Zone::Polygon(polygon),
            });
        }
        imported_warehouses.extend(imported.warehouses);
    }
    if sectors.is_empty() && ok {
        sectors = Compass::ALL
            .iter()
            .map(|&direction| SectorSpec {
                name: direction.name().to_string(),
                shape: SectorShape::Compass { direction },
            })
            .collect();
    }
    let warehouse = match (f.value("warehouse"), imported_warehouses.as_slice()) {
        (_, []) => warehouse,
        (None, [(p, span)]) => {
            spans.insert("world.warehouse".into(), *span);
            Some(*p)
        }
        (_, [.., (_, span)]) => {
            cx.push(
                Diag::error(
                    "scn::conflict",
                    *span,
                    "the warehouse is given more than once (written in `world` or imported from GeoJSON)",
                )
                .label("another warehouse")
                .help("keep one warehouse: one `warehouse` feature, or the `warehouse = ...` key"),
            );
            ok = false;
            None
        }
    };
    ok &= unique_names(cx, "sector", &sectors, |s| &s.name, spans, "world.sectors");
    ok &= unique_names(
        cx,
        "no_fly",
        &no_fly_zones,
        |z| &z.name,
        spans,
        "world.no_fly_zones",
    );
    if let Some(w) = warehouse {
        for (p, span) in &cx.imported.chargers {
            let d = distance(p, &w);
            if d > super::geojson::CHARGER_REACH_M {
                let d = Diag::error(
                    "scn::geojson::charger_away",
                    *span,
                    format!(
                        "this charging pad stands {d:.0} m from the warehouse; pads are at the warehouse (within {} m)",
                        super::geojson::CHARGER_REACH_M
                    ),
                )
                .label("too far from the warehouse")
                .help("move the pad next to the warehouse: drones charge where they land");
                cx.diags.push(d);
                ok = false;
            }
        }
    }
    let world = WorldSpec {
        bounds: bounds?,
        warehouse: warehouse?,
        sectors,
        no_fly_zones,
        origin: cx.origin,
    };
    ok.then_some(world)
}

/// Reports a name that two sectors (or two zones) share, written or imported, at the second.
fn unique_names<T>(
    cx: &mut Cx,
    kind: &str,
    items: &[T],
    name: impl Fn(&T) -> &String,
    spans: &BTreeMap<String, Span>,
    path: &str,
) -> bool {
    let mut seen = std::collections::BTreeSet::new();
    let mut ok = true;
    for (i, item) in items.iter().enumerate() {
        if !seen.insert(name(item).as_str()) {
            let span = spans
                .get(&format!("{path}[{i}]"))
                .copied()
                .unwrap_or_default();
            cx.push(
                Diag::error(
                    "scn::duplicate",
                    span,
                    format!("two {kind} areas are named `{}`", name(item)),
                )
                .label("name used before")
                .help("give every sector and every no-fly zone its own name"),
            );
            ok = false;
        }
    }
    ok
}

/// `square(side)`, `rect(width, height)` (both centred on the origin) or
/// `box((x_min, y_min), (x_max, y_max))`.
fn bounds(cx: &mut Cx, v: &Value) -> Option<Bounds> {
    let ValueKind::Call { name, args } = &v.kind else {
        cx.mismatch(
            v,
            "bounds",
            "`square(1000 m)`, `rect(1200 m, 800 m)` or `box((x0, y0), (x1, y1))`",
        );
        return None;
    };
    let (pos, _) = split_args(cx, &name.name, args, &[]);
    let arity = |cx: &mut Cx, n: usize| {
        if pos.len() != n {
            cx.push(
                Diag::error(
                    "scn::call::arity",
                    v.span,
                    format!(
                        "`{}` takes {n} argument{}, found {}",
                        name.name,
                        if n == 1 { "" } else { "s" },
                        pos.len()
                    ),
                )
                .label("wrong number of arguments")
                .help(
                    "`square(side)`, `rect(width, height)`, `box((x_min, y_min), (x_max, y_max))`",
                ),
            );
            false
        } else {
            true
        }
    };
    let b = match name.name.as_str() {
        "square" => {
            if !arity(cx, 1) {
                return None;
            }
            let side = cx.positive(pos[0], units::LENGTH, "bounds side")?;
            Bounds::square(side / 2.0)
        }
        "rect" => {
            if !arity(cx, 2) {
                return None;
            }
            let w = cx.positive(pos[0], units::LENGTH, "bounds width");
            let h = cx.positive(pos[1], units::LENGTH, "bounds height");
            let (w, h) = (w?, h?);
            Bounds {
                min: point(-w / 2.0, -h / 2.0),
                max: point(w / 2.0, h / 2.0),
            }
        }
        "box" => {
            if !arity(cx, 2) {
                return None;
            }
            let a = cx.point(pos[0], "bounds corner");
            let b = cx.point(pos[1], "bounds corner");
            let (a, b) = (a?, b?);
            if !(b.x > a.x && b.y > a.y) {
                cx.push(
                    Diag::error("scn::geometry::bounds", v.span, "the bounds are empty: the second corner must lie north-east of the first")
                        .label("empty box")
                        .help("write `box((x_min, y_min), (x_max, y_max))` with x_max > x_min and y_max > y_min"),
                );
                return None;
            }
            Bounds { min: a, max: b }
        }
        other => {
            cx.push(
                Diag::error(
                    "scn::name::unknown",
                    name.span,
                    format!("unknown bounds shape `{other}`"),
                )
                .label("not a bounds shape")
                .help(crate::suggest::did_you_mean(
                    other,
                    &["square", "rect", "box"],
                    "shapes",
                )),
            );
            return None;
        }
    };
    Some(b)
}

/// `compass(east)` or `polygon(p1, p2, p3, ...)`.
fn sector_shape(cx: &mut Cx, v: &Value) -> Option<SectorShape> {
    match &v.kind {
        ValueKind::Call { name, args } if name.name == "compass" => {
            let (pos, _) = split_args(cx, "compass", args, &[]);
            match pos.as_slice() {
                [d] => {
                    let dir = cx.symbol(d, "compass direction", COMPASS, "compass direction")?;
                    let direction = *Compass::ALL.iter().find(|c| c.name() == dir)?;
                    Some(SectorShape::Compass { direction })
                }
                _ => {
                    cx.mismatch(v, "sector", "`compass(east)` with one direction");
                    None
                }
            }
        }
        ValueKind::Call { name, .. } if name.name == "polygon" => Some(SectorShape::Polygon {
            polygon: polygon(cx, v)?,
        }),
        _ => {
            cx.mismatch(
                v,
                "sector",
                "`compass(east)` or `polygon((x, y), (x, y), (x, y), ...)`",
            );
            None
        }
    }
}

/// `circle(centre, radius)` or `polygon(p1, p2, p3, ...)`.
fn zone(cx: &mut Cx, v: &Value) -> Option<Zone> {
    match &v.kind {
        ValueKind::Call { name, args } if name.name == "circle" => {
            let (pos, _) = split_args(cx, "circle", args, &[]);
            match pos.as_slice() {
                [c, r] => {
                    let center = cx.point(c, "circle centre");
                    let radius_m = cx.positive(r, units::LENGTH, "circle radius");
                    Some(Zone::Circle {
                        center: center?,
                        radius_m: radius_m?,
                    })
                }
                _ => {
                    cx.mismatch(v, "no_fly", "`circle((x, y), radius)`");
                    None
                }
            }
        }
        ValueKind::Call { name, .. } if name.name == "polygon" => {
            Some(Zone::Polygon(polygon(cx, v)?))
        }
        _ => {
            cx.mismatch(
                v,
                "no_fly",
                "`circle((x, y), radius)` or `polygon((x, y), (x, y), (x, y), ...)`",
            );
            None
        }
    }
}

fn polygon(cx: &mut Cx, v: &Value) -> Option<Polygon> {
    let ValueKind::Call { args, .. } = &v.kind else {
        return None;
    };
    let (pos, _) = split_args(cx, "polygon", args, &[]);
    let pts: Vec<Option<Point>> = pos.iter().map(|p| cx.point(p, "polygon vertex")).collect();
    let vertices: Vec<Point> = pts.into_iter().collect::<Option<_>>()?;
    let poly = Polygon { vertices };
    if poly.vertices.len() > 3 && self_intersects(&poly) {
        cx.push(
            Diag::error(
                "scn::geometry::polygon",
                v.span,
                "the polygon's edges cross each other",
            )
            .label("not a simple polygon")
            .help("list the corners in order around the boundary"),
        );
        return None;
    }
    if poly.vertices.len() < 3 || poly.signed_area_m2().abs() < 1e-9 {
        cx.push(
            Diag::error("scn::geometry::polygon", v.span, "a polygon needs at least three vertices enclosing an area")
                .label("degenerate polygon")
                .help("list three or more corners in order, e.g. `polygon((0 m, 0 m), (100 m, 0 m), (0 m, 100 m))`"),
        );
        return None;
    }
    Some(poly)
}

fn self_intersects(p: &Polygon) -> bool {
    let e: Vec<(Point, Point)> = p.edges().collect();
    let n = e.len();
    let cross =
        |o: &Point, a: &Point, b: &Point| (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
    for i in 0..n {
        for j in i + 1..n {
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            let (a, b) = e[i];
            let (c, d) = e[j];
            let d1 = cross(&c, &d, &a);
            let d2 = cross(&c, &d, &b);
            let d3 = cross(&a, &b, &c);
            let d4 = cross(&a, &b, &d);
            if ((d1 > 0.0) != (d2 > 0.0))
                && ((d3 > 0.0) != (d4 > 0.0))
                && d1 != 0.0
                && d2 != 0.0
                && d3 != 0.0
                && d4 != 0.0
            {
                return true;
            }
        }
    }
    false
}
