//! Lowering: the resolved statement tree (imports merged, parameters substituted, overrides
//! applied) becomes an engine [`Scenario`] in SI units, with every problem collected.
//!
//! Each block kind has its own file under `lower/`; this file holds the top level and
//! [`Fields`], the reader that checks which keys a block may contain.

mod aircraft;
mod customers;
mod geojson;
mod policy;
pub(crate) mod projection;
pub(crate) mod values;
mod world;

use crate::ast::{Ident, Stmt, StmtKind, Value, ValueKind};
use crate::diagnostics::Diag;
use crate::schema::{self, BlockDoc, Form};
use crate::source::Span;
use crate::suggest;
use crate::units;
use safegpt_engine::scenario::{Cadence, ChargerSpec, EpisodeEnd, Horizon, Scenario};
use std::collections::BTreeMap;
use values::Cx;

pub use policy::{OutputFormat, OutputSpec};

/// The result of lowering: the scenario and where its parts were written.
pub(crate) struct Lowered {
    pub scenario: Scenario,
    pub outputs: OutputSpec,
    /// Engine field paths (`chargers.count`, `aircraft[0].battery.capacity_j`, `world.warehouse`)
    /// mapped to the span that set them, for placing later diagnostics.
    pub spans: BTreeMap<String, Span>,
    /// Where each explicit customer was written, by index.
    pub customer_spans: Vec<Span>,
}

/// The statements of one block, checked against the keys it may hold.
pub(crate) struct Fields<'t> {
    stmts: Vec<&'t Stmt>,
}

impl<'t> Fields<'t> {
    /// Reads `body`, reporting every statement that `schema` (the block's documented table)
    /// does not accept, with a suggestion.
    pub(crate) fn new(cx: &mut Cx, place: &str, body: &'t [Stmt], schema: &BlockDoc) -> Fields<'t> {
        let mut stmts = Vec::new();
        for s in body {
            let (name, form, what): (&Ident, Form, &str) = match &s.kind {
                StmtKind::Assignment { key, .. } => (key, Form::Key, "setting"),
                StmtKind::Block { kind, .. } => (kind, Form::Block, "block"),
                StmtKind::Definition { kind, .. } => (kind, Form::Definition, "definition"),
                StmtKind::Require { .. } if place.is_empty() => {
                    stmts.push(s);
                    continue;
                }
                _ => {
                    cx.push(
                        Diag::error("scn::misplaced", s.span, format!("this statement is not allowed inside `{place}`"))
                            .label("misplaced")
                            .help("`import`, `param`, `require` and `sweep` belong at the top level of a file"),
                    );
                    continue;
                }
            };
            if schema.accepts(&name.name, form) {
                stmts.push(s);
                continue;
            }
            let mut all: Vec<&str> = schema.entries.iter().map(|e| e.name).collect();
            all.sort_unstable();
            let place_text = if place.is_empty() {
                "the top level".to_string()
            } else {
                format!("`{place}`")
            };
            let d = if let Some(entry) = schema.any(&name.name) {
                let form = format!("`{}`", entry.form.template(&name.name));
                Diag::error(
                    "scn::form",
                    name.span,
                    format!("`{}` is written as {form} in {place_text}", name.name),
                )
                .label("wrong form")
                .help(format!("write {form}"))
            } else {
                Diag::error(
                    "scn::name::key",
                    name.span,
                    format!("unknown {what} `{}` in {place_text}", name.name),
                )
                .label(format!("not a {what} of {place_text}"))
                .help(suggest::did_you_mean(
                    &name.name,
                    &all,
                    &format!("names in {place_text}"),
                ))
            };
            cx.push(d);
        }
        Fields { stmts }
    }

    /// The value assigned to `key`, with the key.
    pub(crate) fn get(&self, key: &str) -> Option<(&'t Ident, &'t Value)> {
        self.stmts.iter().find_map(|s| match &s.kind {
            StmtKind::Assignment { key: k, value } if k.name == key => Some((k, value)),
            _ => None,
        })
    }

    /// The value assigned to `key`.
    pub(crate) fn value(&self, key: &str) -> Option<&'t Value> {
        self.get(key).map(|(_, v)| v)
    }

    /// The blocks of kind `kind`: `(label, body, span)`.
    pub(crate) fn blocks(&self, kind: &str) -> Vec<(Option<&'t Ident>, &'t [Stmt], Span)> {
        self.stmts
            .iter()
            .filter_map(|s| match &s.kind {
                StmtKind::Block {
                    kind: k,
                    label,
                    body,
                } if k.name == kind => Some((label.as_ref(), body.as_slice(), s.span)),
                _ => None,
            })
            .collect()
    }

    /// The body of the first block of kind `kind`.
    pub(crate) fn block(&self, kind: &str) -> Option<&'t [Stmt]> {
        self.blocks(kind).first().map(|(_, b, _)| *b)
    }

    /// The definitions of kind `kind`: `(label, value)`.
    pub(crate) fn defs(&self, kind: &str) -> Vec<(&'t Ident, &'t Value)> {
        self.stmts
            .iter()
            .filter_map(|s| match &s.kind {
                StmtKind::Definition {
                    kind: k,
                    label,
                    value,
                } if k.name == kind => Some((label, value)),
                _ => None,
            })
            .collect()
    }
}

/// Lowers the resolved top-level statements. `default_name` is used without `name = "..."`.
pub(crate) fn lower(
    cx: &mut Cx,
    tree: &[Stmt],
    default_name: &str,
    anchor: Span,
) -> Option<Lowered> {
    let errors_before = cx.diags.len();
    let top = Fields::new(cx, "", tree, &schema::TOP);
    let mut spans = BTreeMap::new();
    let name = match top.value("name") {
        Some(v) => cx.string(v, "name").unwrap_or_default(),
        None => default_name.to_string(),
    };
    let seed = match top.value("seed") {
        Some(v) => {
            spans.insert("seed".to_string(), v.span);
            cx.count(v, "seed", 0)
        }
        None => Some(1),
    };
    let horizon = match top.value("horizon") {
        Some(v) => {
            spans.insert("horizon".to_string(), v.span);
            horizon(cx, v)
        }
        None => {
            push_missing(cx, tree, anchor, "horizon", "horizon = 300 steps of 10 s");
            None
        }
    };
    let end = match top.value("end") {
        Some(v) => {
            spans.insert("end".to_string(), v.span);
            let names = [EpisodeEnd::LastDelivery, EpisodeEnd::AllHome];
            let allowed: Vec<&str> = names.iter().map(|e| e.name()).collect();
            cx.symbol(v, "end", &allowed, "episode end")
                .and_then(|n| names.into_iter().find(|e| e.name() == n))
        }
        None => Some(EpisodeEnd::default()),
    };
    let cadence = match top.value("cadence") {
        Some(v) => {
            spans.insert("cadence".to_string(), v.span);
            let names = [Cadence::AtEvents, Cadence::EveryStep];
            let allowed: Vec<&str> = names.iter().map(|c| c.name()).collect();
            cx.symbol(v, "cadence", &allowed, "decision cadence")
                .and_then(|n| names.into_iter().find(|c| c.name() == n))
        }
        None => Some(Cadence::default()),
    };
    let horizon = horizon.map(|h| Horizon {
        end: end.unwrap_or_default(),
        cadence: cadence.unwrap_or_default(),
        ..h
    });
    let world = match top.block("world") {
        Some(body) => world::lower(cx, body, &mut spans),
        None => {
            push_missing(
                cx,
                tree,
                anchor,
                "world",
                "world { bounds = square(1000 m) }",
            );
            None
        }
    };
    let sector_names: Vec<String> = world
        .as_ref()
        .map(|w| w.sectors.iter().map(|s| s.name.clone()).collect())
        .unwrap_or_default();
    let declared = aircraft::lower_declared(cx, &top.blocks("aircraft"), &mut spans);
    let fleet = match top.block("fleet") {
        Some(body) => aircraft::lower_fleet(cx, body, declared, &mut spans),
        None => {
            push_missing(
                cx,
                tree,
                anchor,
                "fleet",
                "fleet { size = 10; aircraft = paper_table }",
            );
            None
        }
    };
    let chargers = match top.block("chargers") {
        Some(body) => chargers(cx, body, &mut spans),
        None => {
            push_missing(
                cx,
                tree,
                anchor,
                "chargers",
                "chargers { count = 10; power = 360 kW }",
            );
            None
        }
    };
    let mut customer_spans = Vec::new();
    let customers = match top.block("customers") {
        Some(body) => customers::lower(cx, body, &sector_names, &mut spans, &mut customer_spans),
        None => {
            push_missing(
                cx,
                tree,
                anchor,
                "customers",
                "customers { generate { count = 100 } }",
            );
            None
        }
    };
    let policy_errors_before = cx.diags.len();
    let policy = policy::lower_policy(cx, top.block("policy"), &mut spans);
    let policy_clean = !has_error(&cx.diags[policy_errors_before..]);
    let outputs = policy::lower_outputs(cx, top.block("outputs"));
    if has_error(&cx.diags[errors_before..]) {
        if let Some(p) = policy.filter(|_| policy_clean) {
            cx.policy_alone = Some((p, spans));
        }
        return None;
    }
    let (aircraft, fleet) = fleet?;
    Some(Lowered {
        scenario: Scenario {
            name,
            world: world?,
            aircraft,
            fleet,
            chargers: chargers?,
            customers: customers?,
            horizon: horizon?,
            seed: seed?,
            policy: policy?,
        },
        outputs: outputs?,
        spans,
        customer_spans,
    })
}

fn has_error(diags: &[crate::diagnostics::Diag]) -> bool {
    diags
        .iter()
        .any(|d| d.severity == crate::diagnostics::Severity::Error)
}

/// Reports that the scenario lacks `what`, unless a statement of the top level is a
/// misspelling of it: its "unknown name, did you mean `what`?" error already says it all.
fn push_missing(cx: &mut Cx, tree: &[Stmt], anchor: Span, what: &str, example: &str) {
    let misspelt = tree.iter().any(|s| {
        let name = match &s.kind {
            StmtKind::Block { kind, .. } => &kind.name,
            StmtKind::Assignment { key, .. } => &key.name,
            _ => return false,
        };
        schema::TOP.any(name).is_none()
            && suggest::closest(name, schema::TOP.entries.iter().map(|e| e.name)) == Some(what)
    });
    if !misspelt {
        cx.push(missing(anchor, what, example));
    }
}

fn missing(anchor: Span, what: &str, example: &str) -> Diag {
    Diag::error(
        "scn::missing",
        anchor,
        format!("the scenario has no `{what}`"),
    )
    .label("in this scenario")
    .help(format!("add `{example}`"))
}

fn chargers(cx: &mut Cx, body: &[Stmt], spans: &mut BTreeMap<String, Span>) -> Option<ChargerSpec> {
    let f = Fields::new(cx, "chargers", body, &schema::CHARGERS);
    let pads = &cx.imported.chargers;
    let count = match (f.value("count"), pads.first()) {
        (Some(v), Some((_, pad))) => {
            let pad = *pad;
            cx.push(
                Diag::error(
                    "scn::conflict",
                    v.span,
                    "`chargers.count` is written here and the chargers are also imported from GeoJSON",
                )
                .label("count given twice")
                .note(pad, "an imported pad")
                .help("drop `count`: each imported `charger` feature is one pad"),
            );
            None
        }
        (Some(v), None) => {
            spans.insert("chargers.count".into(), v.span);
            cx.count(v, "chargers.count", 1)
        }
        (None, Some((_, pad))) => {
            spans.insert("chargers.count".into(), *pad);
            Some(pads.len() as u64)
        }
        (None, None) => Some(1),
    };
    let power = match f.value("power") {
        Some(v) => {
            spans.insert("chargers.power_w".into(), v.span);
            cx.positive(v, units::POWER, "chargers.power")
        }
        None => {
            cx.push(missing_key(body, "chargers", "power", "power = 360 kW"));
            None
        }
    };
    let count = u32::try_from(count?).ok().or_else(|| {
        if let Some(v) = f.value("count") {
            cx.out_of_range(v, "chargers.count", "must be at most 4294967295");
        }
        None
    })?;
    Some(ChargerSpec {
        count,
        power_w: power?,
    })
}

/// A "required key missing" diagnostic placed on the block.
pub(crate) fn missing_key(body: &[Stmt], place: &str, key: &str, example: &str) -> Diag {
    let span = match (body.first(), body.last()) {
        (Some(a), Some(b)) => a.span.to(b.span),
        _ => Span::default(),
    };
    Diag::error("scn::missing", span, format!("`{place}` has no `{key}`"))
        .label(format!("`{key}` is required here"))
        .help(format!("add `{example}` to `{place}`"))
}

/// `300 steps of 10 s`, `50 min in steps of 10 s`, or a duration (steps of 10 s).
fn horizon(cx: &mut Cx, v: &Value) -> Option<Horizon> {
    match &v.kind {
        ValueKind::StepsOf { steps, unit, step } => {
            if unit != "steps" || !steps.is_integer_literal() {
                cx.push(
                    Diag::error(
                        "scn::horizon::form",
                        v.span,
                        "a horizon counts whole steps: `N steps of T`",
                    )
                    .label("not `N steps of T`")
                    .help(
                        "write e.g. `300 steps of 10 s`, or a duration `50 min in steps of 10 s`",
                    ),
                );
                return None;
            }
            let step_s = cx.positive(step, units::TIME, "horizon step")?;
            if steps.value < 1.0 {
                cx.out_of_range(v, "horizon", "must have at least one step");
                return None;
            }
            Some(Horizon::steps(steps.value as u64, step_s))
        }
        ValueKind::DurationInSteps { duration, step } => {
            let d = cx.positive(duration, units::TIME, "horizon");
            let s = cx.positive(step, units::TIME, "horizon step");
            Some(Horizon {
                step_s: s?,
                duration_s: d?,
                end: EpisodeEnd::default(),
                cadence: Cadence::default(),
            })
        }
        ValueKind::Quantity { .. } | ValueKind::Number(_) => {
            let d = cx.positive(v, units::TIME, "horizon")?;
            Some(Horizon {
                step_s: 10.0,
                duration_s: d,
                end: EpisodeEnd::default(),
                cadence: Cadence::default(),
            })
        }
        _ => {
            cx.mismatch(
                v,
                "horizon",
                "`300 steps of 10 s`, `50 min in steps of 10 s` or a duration",
            );
            None
        }
    }
}
