//! `aircraft NAME { preset; overrides }` and `fleet { size; aircraft }` or
//! `fleet { group NAME { size; aircraft } ... }`.

use super::values::Cx;
use super::{Fields, missing_key};
use crate::ast::{Ident, Stmt, Value, ValueKind};
use crate::diagnostics::Diag;
use crate::schema;
use crate::source::Span;
use crate::suggest;
use crate::units::{self, Dim};
use safegpt_engine::scenario::{AircraftSpec, FleetGroup};
use std::collections::BTreeMap;

/// Standard gravity, m/s², for `mass = ... kg`.
const G: f64 = 9.80665;

/// An aircraft declared in the file (or `None` if it had errors), with its label.
pub(super) struct Declared {
    name: String,
    spec: Option<AircraftSpec>,
}

/// Rotor parameters: key, dimension (`None`: a plain number), and the setter.
type RotorSetter = fn(&mut safegpt_engine::energy::RotorParams, f64);
const ROTOR: &[(&str, Option<Dim>, RotorSetter)] = &[
    ("weight", Some(units::FORCE), |r, x| r.weight_n = x),
    ("air_density", Some(units::DENSITY), |r, x| {
        r.air_density_kg_m3 = x
    }),
    ("disc_area", Some(units::AREA), |r, x| r.disc_area_m2 = x),
    ("solidity", None, |r, x| r.solidity = x),
    (
        "blade_angular_velocity",
        Some(units::ANGULAR_VELOCITY),
        |r, x| r.blade_angular_velocity_rad_s = x,
    ),
    ("rotor_radius", Some(units::LENGTH), |r, x| {
        r.rotor_radius_m = x
    }),
    ("tip_speed", Some(units::SPEED), |r, x| r.tip_speed_m_s = x),
    ("induced_velocity_hover", Some(units::SPEED), |r, x| {
        r.induced_velocity_hover_m_s = x
    }),
    ("fuselage_drag_ratio", None, |r, x| {
        r.fuselage_drag_ratio = x
    }),
    ("profile_drag_coefficient", None, |r, x| {
        r.profile_drag_coefficient = x
    }),
    ("induced_power_correction", None, |r, x| {
        r.induced_power_correction = x
    }),
];

pub(super) fn lower_declared(
    cx: &mut Cx,
    blocks: &[(Option<&Ident>, &[Stmt], Span)],
    spans: &mut BTreeMap<String, Span>,
) -> Vec<Declared> {
    let mut out = Vec::new();
    for (i, (label, body, span)) in blocks.iter().enumerate() {
        let Some(label) = label else {
            cx.push(
                Diag::error("scn::aircraft::unnamed", *span, "an aircraft needs a name")
                    .label("no name")
                    .help("write `aircraft quad { preset = small_quadrotor }`; fleets refer to it by name"),
            );
            continue;
        };
        spans.insert(format!("aircraft[{i}]"), label.span);
        out.push(Declared {
            name: label.name.clone(),
            spec: aircraft(cx, &label.name, body, i, spans),
        });
    }
    out
}

fn aircraft(
    cx: &mut Cx,
    name: &str,
    body: &[Stmt],
    i: usize,
    spans: &mut BTreeMap<String, Span>,
) -> Option<AircraftSpec> {
    let place = format!("aircraft {name}");
    let f = Fields::new(cx, &place, body, &schema::AIRCRAFT);
    let Some(preset_v) = f.value("preset") else {
        cx.push(missing_key(body, &place, "preset", "preset = paper_table"));
        return None;
    };
    let preset = cx.symbol(
        preset_v,
        "preset",
        &AircraftSpec::PRESETS,
        "aircraft preset",
    )?;
    let mut a = AircraftSpec::preset(&preset)?;
    a.name = name.to_string();
    let mut ok = true;
    let field = |k: &str| format!("aircraft[{i}].{k}");
    if let Some(v) = f.value("cruise_speed") {
        spans.insert(field("cruise_speed_m_s"), v.span);
        let x = cx.positive(v, units::SPEED, "cruise_speed");
        set(&mut ok, x, &mut a.cruise_speed_m_s);
    }
    if let Some(v) = f.value("capacity") {
        spans.insert(field("capacity_packages"), v.span);
        match cx
            .count(v, "capacity", 1)
            .and_then(|c| u32::try_from(c).ok())
        {
            Some(c) => a.capacity_packages = c,
            None => ok = false,
        }
    }
    if let Some(b) = f.block("battery") {
        let bf = Fields::new(cx, "battery", b, &schema::BATTERY);
        let bt = &mut a.battery;
        if let Some(v) = bf.value("capacity") {
            spans.insert(field("battery.capacity_j"), v.span);
            let x = cx.positive(v, units::ENERGY, "battery.capacity");
            set(&mut ok, x, &mut bt.capacity_j);
        }
        if let Some(v) = bf.value("initial") {
            spans.insert(field("battery.initial_fraction"), v.span);
            let x = match cx.percent(v, "battery.initial", 0.0, 1.0, false) {
                Some(x) if x <= 0.0 => {
                    cx.out_of_range(v, "battery.initial", "must be in (0 %, 100 %]");
                    None
                }
                other => other,
            };
            set(&mut ok, x, &mut bt.initial_fraction);
        }
        if let Some(v) = bf.value("reserve") {
            spans.insert(field("battery.reserve_fraction"), v.span);
            let x = cx.percent(v, "battery.reserve", 0.0, 1.0, true);
            set(&mut ok, x, &mut bt.reserve_fraction);
        }
        if let Some(v) = bf.value("charge_cap") {
            spans.insert(field("battery.charge_cap_per_visit_j"), v.span);
            let x = cx.positive(v, units::ENERGY, "battery.charge_cap");
            set(&mut ok, x, &mut bt.charge_cap_per_visit_j);
        }
    }
    if let Some(p) = f.block("phases") {
        let pf = Fields::new(cx, "phases", p, &schema::PHASES);
        let targets = [
            ("takeoff", &mut a.phases.takeoff_s),
            ("landing", &mut a.phases.landing_s),
            ("drop", &mut a.phases.drop_s),
        ];
        for (k, target) in targets {
            if let Some(v) = pf.value(k) {
                spans.insert(field(&format!("phases.{k}_s")), v.span);
                let x = cx.non_negative(v, units::TIME, &format!("phases.{k}"));
                set(&mut ok, x, target);
            }
        }
    }
    if let Some(r) = f.block("rotor") {
        let rf = Fields::new(cx, "rotor", r, &schema::ROTOR);
        for (k, dim, setter) in ROTOR {
            let Some(v) = rf.value(k) else { continue };
            spans.insert(field(&format!("rotor.{k}")), v.span);
            let x = match dim {
                Some(d) => {
                    if *k == "weight" && is_mass(v) {
                        cx.push(
                            Diag::error("scn::unit::dimension", v.span, "`rotor.weight` is a force, not a mass")
                                .label("this is a mass")
                                .help("write the weight in newtons (`17799 N`), or set `mass = 1815 kg` instead"),
                        );
                        None
                    } else {
                        cx.positive(v, *d, &format!("rotor.{k}"))
                    }
                }
                None => cx.real(v, &format!("rotor.{k}")).filter(|x| {
                    let fine = *x >= 0.0;
                    if !fine {
                        cx.out_of_range(v, &format!("rotor.{k}"), "must not be negative");
                    }
                    fine
                }),
            };
            match x {
                Some(x) => setter(&mut a.rotor, x),
                None => ok = false,
            }
        }
        if let Some(v) = rf.value("mass") {
            if let Some((wk, _)) = rf.get("weight") {
                cx.push(
                    Diag::error(
                        "scn::conflict",
                        v.span,
                        "set either `mass` or `weight`, not both",
                    )
                    .label("mass given here")
                    .note(wk.span, "weight given here")
                    .help("remove one of them"),
                );
                ok = false;
            } else {
                match cx.positive(v, units::MASS, "rotor.mass") {
                    Some(m) => a.rotor.weight_n = m * G,
                    None => ok = false,
                }
            }
        }
    }
    ok.then_some(a)
}

fn is_mass(v: &Value) -> bool {
    matches!(&v.kind, ValueKind::Quantity { unit, .. } if units::lookup(unit).is_some_and(|u| u.dim == units::MASS))
}

/// The fleet; returns the aircraft list (declared ones first, then presets used by name) and
/// the groups.
pub(super) fn lower_fleet(
    cx: &mut Cx,
    body: &[Stmt],
    declared: Vec<Declared>,
    spans: &mut BTreeMap<String, Span>,
) -> Option<(Vec<AircraftSpec>, Vec<FleetGroup>)> {
    let f = Fields::new(cx, "fleet", body, &schema::FLEET);
    let mut names: Vec<String> = declared.iter().map(|d| d.name.clone()).collect();
    let mut specs: Vec<Option<AircraftSpec>> = declared.iter().map(|d| d.spec.clone()).collect();
    let mut groups = Vec::new();
    let mut ok = true;
    let mut one = |cx: &mut Cx,
                   fields: &Fields,
                   place: &str,
                   body: &[Stmt],
                   index: usize|
     -> Option<FleetGroup> {
        let size = match fields.value("size") {
            Some(v) => {
                spans.insert(format!("fleet[{index}].count"), v.span);
                cx.count(v, &format!("{place}.size"), 1).and_then(|c| {
                    u32::try_from(c).ok().or_else(|| {
                        cx.out_of_range(v, &format!("{place}.size"), "must be at most 4294967295");
                        None
                    })
                })
            }
            None => {
                cx.push(missing_key(body, place, "size", "size = 10"));
                None
            }
        };
        let aircraft = match fields.value("aircraft") {
            Some(v) => {
                spans.insert(format!("fleet[{index}].aircraft"), v.span);
                resolve_aircraft(cx, v, &mut names, &mut specs)
            }
            None if names.len() == 1 => Some(0),
            None => {
                let mut d = missing_key(body, place, "aircraft", "aircraft = paper_table");
                if names.len() > 1 {
                    d = d.help(format!(
                        "several aircraft are declared; name one: {}",
                        quoted(&names)
                    ));
                }
                cx.push(d);
                None
            }
        };
        Some(FleetGroup {
            count: size?,
            aircraft: aircraft?,
        })
    };
    let group_blocks = f.blocks("group");
    if group_blocks.is_empty() {
        match one(cx, &f, "fleet", body, 0) {
            Some(g) => groups.push(g),
            None => ok = false,
        }
    } else {
        if let Some((k, _)) = f.get("size").or(f.get("aircraft")) {
            cx.push(
                Diag::error(
                    "scn::conflict",
                    k.span,
                    "a fleet has either `size`/`aircraft` or `group` blocks, not both",
                )
                .label("set at the fleet level")
                .help("move it into a `group NAME { size = ...; aircraft = ... }`"),
            );
            ok = false;
        }
        for (i, (label, gbody, _)) in group_blocks.iter().enumerate() {
            let place = match label {
                Some(l) => format!("group {}", l.name),
                None => "group".to_string(),
            };
            let gf = Fields::new(cx, &place, gbody, &schema::GROUP);
            match one(cx, &gf, &place, gbody, i) {
                Some(g) => groups.push(g),
                None => ok = false,
            }
        }
    }
    let specs: Option<Vec<AircraftSpec>> = specs.into_iter().collect();
    if !ok {
        return None;
    }
    Some((specs?, groups))
}

fn quoted(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A declared aircraft by name, or else a preset (added to the list on first use).
fn resolve_aircraft(
    cx: &mut Cx,
    v: &Value,
    names: &mut Vec<String>,
    specs: &mut Vec<Option<AircraftSpec>>,
) -> Option<usize> {
    let ValueKind::Ident(name) = &v.kind else {
        cx.mismatch(v, "aircraft", "the name of an aircraft or a preset");
        return None;
    };
    if let Some(i) = names.iter().position(|n| n == name) {
        return Some(i);
    }
    if let Some(spec) = AircraftSpec::preset(name) {
        names.push(name.clone());
        specs.push(Some(spec));
        return Some(names.len() - 1);
    }
    let mut all: Vec<&str> = names.iter().map(String::as_str).collect();
    all.extend(AircraftSpec::PRESETS);
    cx.push(
        Diag::error(
            "scn::name::aircraft",
            v.span,
            format!("unknown aircraft `{name}`"),
        )
        .label("no aircraft or preset has this name")
        .help(suggest::did_you_mean(name, &all, "aircraft and presets")),
    );
    None
}

fn set(ok: &mut bool, v: Option<f64>, target: &mut f64) {
    match v {
        Some(x) => *target = x,
        None => *ok = false,
    }
}

#[cfg(test)]
mod schema_tests {
    use super::*;

    /// The rotor keys the lowering sets are exactly the documented ones (with `mass`).
    #[test]
    fn rotor_table_matches_its_documentation() {
        let mut set: Vec<&str> = ROTOR.iter().map(|(k, _, _)| *k).collect();
        set.push("mass");
        set.sort_unstable();
        let mut documented: Vec<&str> = schema::ROTOR.names(schema::Form::Key).collect();
        documented.sort_unstable();
        assert_eq!(set, documented);
        for (k, dim, _) in ROTOR {
            let doc = schema::ROTOR.entry(k, schema::Form::Key).map(|e| e.dim);
            assert_eq!(doc, Some(*dim), "{k}");
        }
    }
}
