//! `policy { name = safegpt; temperature = 0.2; hallucination { ... } }` and `outputs { ... }`.

use super::Fields;
use super::values::Cx;
use crate::ast::{Stmt, StmtKind, Value, ValueKind};
use crate::diagnostics::Diag;
use crate::source::Span;
use crate::units;
use safegpt_engine::scenario::PolicySpec;
use serde_json::Value as Json;
use std::collections::BTreeMap;

/// Output formats a run can write.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum OutputFormat {
    /// `run` writes `report.json`.
    Json,
    /// `run` writes the event trace as JSON lines (`trace.jsonl`; implies `trace`).
    Jsonl,
    /// `run` writes one row per drone (`drones.csv`).
    Csv,
}

impl OutputFormat {
    /// The names accepted in `formats = [...]`.
    pub const NAMES: [&'static str; 3] = ["json", "jsonl", "csv"];

    fn from_name(s: &str) -> Option<OutputFormat> {
        match s {
            "json" => Some(OutputFormat::Json),
            "jsonl" => Some(OutputFormat::Jsonl),
            "csv" => Some(OutputFormat::Csv),
            _ => None,
        }
    }
}

/// What a run should write. Defaults: no trace, `[json]`, no fixed directory, every metric.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSpec {
    /// Whether to record the event trace (`trace = true`).
    pub trace: bool,
    /// File formats, in the order given, without repeats.
    pub formats: Vec<OutputFormat>,
    /// Output folder of `run` and `sweep` when `--out` is not given, relative to the folder
    /// of the scenario file, as imports are (`dir = "../runs/paper"`).
    pub dir: Option<String>,
}

impl Default for OutputSpec {
    fn default() -> OutputSpec {
        OutputSpec {
            trace: false,
            formats: vec![OutputFormat::Json],
            dir: None,
        }
    }
}

pub(super) fn lower_policy(
    cx: &mut Cx,
    body: Option<&[Stmt]>,
    spans: &mut BTreeMap<String, Span>,
) -> Option<PolicySpec> {
    let Some(body) = body else {
        return Some(PolicySpec::default_policy());
    };
    let mut name = None;
    let mut params = BTreeMap::new();
    let mut ok = true;
    for s in body {
        match &s.kind {
            StmtKind::Assignment { key, value } if key.name == "name" => {
                spans.insert("policy.name".into(), value.span);
                name = match cx.policy_names {
                    Some(names) => cx.symbol(value, "policy.name", names, "policy"),
                    // Without a catalog any name is taken; the layer that builds the policy
                    // refuses one it does not know.
                    None => cx.ident(value, "policy.name"),
                };
                ok &= name.is_some();
            }
            StmtKind::Assignment { key, value } => {
                spans.insert(format!("policy.params.{}", key.name), value.span);
                spans.insert(format!("policy.keys.{}", key.name), key.span);
                match param(cx, &key.name, value) {
                    Some(j) => {
                        params.insert(key.name.clone(), j);
                    }
                    None => ok = false,
                }
            }
            StmtKind::Block {
                kind,
                label: None,
                body,
            } => {
                spans.insert(format!("policy.params.{}", kind.name), s.span);
                spans.insert(format!("policy.keys.{}", kind.name), kind.span);
                match object(cx, &kind.name, body, spans) {
                    Some(j) => {
                        params.insert(kind.name.clone(), j);
                    }
                    None => ok = false,
                }
            }
            _ => {
                cx.push(
                    Diag::error(
                        "scn::misplaced",
                        s.span,
                        "a policy holds `key = value` parameters and unnamed blocks",
                    )
                    .label("not a policy parameter")
                    .help("write e.g. `temperature = 0.2` or `hallucination { malformed = 5 % }`"),
                );
                ok = false;
            }
        }
    }
    if name.is_none() && ok {
        cx.push(super::missing_key(body, "policy", "name", "name = greedy"));
        return None;
    }
    ok.then(|| PolicySpec {
        name: name.unwrap_or_default(),
        params,
    })
}

/// A nested block of parameters, as a JSON object. The spans of its keys and values are
/// recorded as `policy.keys.<place>.<key>` and `policy.params.<place>.<key>`.
fn object(
    cx: &mut Cx,
    place: &str,
    body: &[Stmt],
    spans: &mut BTreeMap<String, Span>,
) -> Option<Json> {
    let mut map = serde_json::Map::new();
    let mut ok = true;
    for s in body {
        match &s.kind {
            StmtKind::Assignment { key, value } => {
                spans.insert(format!("policy.params.{place}.{}", key.name), value.span);
                spans.insert(format!("policy.keys.{place}.{}", key.name), key.span);
                match param(cx, &format!("{place}.{}", key.name), value) {
                    Some(j) => {
                        map.insert(key.name.clone(), j);
                    }
                    None => ok = false,
                }
            }
            StmtKind::Block {
                kind,
                label: None,
                body,
            } => {
                let inner = format!("{place}.{}", kind.name);
                spans.insert(format!("policy.params.{inner}"), s.span);
                spans.insert(format!("policy.keys.{inner}"), kind.span);
                match object(cx, &inner, body, spans) {
                    Some(j) => {
                        map.insert(kind.name.clone(), j);
                    }
                    None => ok = false,
                }
            }
            _ => {
                cx.push(
                    Diag::error(
                        "scn::misplaced",
                        s.span,
                        format!("`{place}` holds `key = value` parameters"),
                    )
                    .label("not a parameter")
                    .help("write `key = value`"),
                );
                ok = false;
            }
        }
    }
    ok.then_some(Json::Object(map))
}

/// A policy parameter as JSON: quantities in SI, percentages as fractions.
fn param(cx: &mut Cx, what: &str, v: &Value) -> Option<Json> {
    match &v.kind {
        ValueKind::Number(n) => {
            if n.is_integer_literal() && n.value.abs() < 9.0e15 {
                Some(Json::from(n.value as i64))
            } else {
                serde_json::Number::from_f64(n.value).map(Json::Number)
            }
        }
        ValueKind::Quantity {
            unit, unit_span, ..
        } => {
            let Some(u) = units::lookup(unit) else {
                let help = match units::suggest(unit) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => "see docs/scn.md for the unit table".to_string(),
                };
                cx.push(
                    Diag::error(
                        "scn::unit::unknown",
                        *unit_span,
                        format!("unknown unit `{unit}`"),
                    )
                    .label("not a unit the language knows")
                    .help(help),
                );
                return None;
            };
            let si = cx.quantity(v, u.dim, what)?;
            if u.dim != units::FRACTION {
                cx.param_units
                    .insert(what.to_string(), (unit.clone(), units::dim_name(u.dim)));
            }
            serde_json::Number::from_f64(si).map(Json::Number)
        }
        ValueKind::Str(s) => Some(Json::String(s.value.clone())),
        ValueKind::Ident(s) if s == "true" => Some(Json::Bool(true)),
        ValueKind::Ident(s) if s == "false" => Some(Json::Bool(false)),
        ValueKind::Ident(s) => Some(Json::String(s.clone())),
        ValueKind::List(items) | ValueKind::Tuple(items) => {
            let parts: Vec<Option<Json>> = items.iter().map(|i| param(cx, what, i)).collect();
            Some(Json::Array(parts.into_iter().collect::<Option<_>>()?))
        }
        _ => {
            cx.mismatch(v, what, "a number, a quantity, a string, a name or a list");
            None
        }
    }
}

pub(super) fn lower_outputs(cx: &mut Cx, body: Option<&[Stmt]>) -> Option<OutputSpec> {
    let mut out = OutputSpec::default();
    let Some(body) = body else { return Some(out) };
    let f = Fields::new(cx, "outputs", body, &crate::schema::OUTPUTS);
    let mut ok = true;
    if let Some(v) = f.value("trace") {
        match cx.boolean(v, "outputs.trace") {
            Some(b) => out.trace = b,
            None => ok = false,
        }
    }
    if let Some(v) = f.value("formats") {
        out.formats.clear();
        for item in cx.list(v, "outputs.formats").unwrap_or_default() {
            match cx.symbol(
                item,
                "outputs.formats",
                &OutputFormat::NAMES,
                "output format",
            ) {
                Some(s) => {
                    let fmt = OutputFormat::from_name(&s).unwrap_or(OutputFormat::Json);
                    if !out.formats.contains(&fmt) {
                        out.formats.push(fmt);
                    }
                }
                None => ok = false,
            }
        }
    }
    if let Some(v) = f.value("dir") {
        out.dir = cx.string(v, "outputs.dir");
        ok &= out.dir.is_some();
    }
    if let Some((key, _)) = f.get("metrics") {
        cx.push(
            Diag::error(
                "scn::outputs::removed",
                key.span,
                "`outputs.metrics` was removed from the language: no command read it",
            )
            .label("not read by any command")
            .help(
                "delete this line; choose figures with `safegpt plot --metrics` and read \
                 every metric in `safegpt report`",
            ),
        );
        ok = false;
    }
    ok.then_some(out)
}
