//! The names a value may be, each from the table that owns it: the policy registry, the
//! aircraft presets, the units, the symbols of the top-level keys, and the labels the open
//! document and its imports define.

use crate::documents::SourceFile;
use crate::syntax::{self, Label};
use safegpt_engine::scenario::{AircraftSpec, Cadence, EpisodeEnd, PolicySpec};
use safegpt_policies::registry::{POLICIES, PolicyDescriptor};
use std::collections::BTreeMap;

/// The registered policy called `name`.
pub(crate) fn policy(name: &str) -> Option<&'static PolicyDescriptor> {
    POLICIES.iter().find(|p| p.name == name)
}

/// A policy's hover text: its summary from the registry.
pub(crate) fn policy_doc(p: &PolicyDescriptor) -> String {
    format!("**policy `{}`**\n\n{}", p.name, p.summary)
}

/// The aircraft presets' names.
pub(crate) fn presets() -> &'static [&'static str] {
    &AircraftSpec::PRESETS
}

/// A preset's hover text: its main figures, read from the preset itself.
pub(crate) fn preset_doc(name: &str) -> Option<String> {
    let a = AircraftSpec::preset(name)?;
    Some(format!(
        "**aircraft preset `{name}`**\n\n- cruise speed: {} m/s\n- capacity: {} package(s) per trip\n- battery: {} Wh, reserve {} %, at most {} Wh per charging visit\n- hover phases: take-off {} s, landing {} s, drop {} s",
        a.cruise_speed_m_s,
        a.capacity_packages,
        a.battery.capacity_j / 3600.0,
        a.battery.reserve_fraction * 100.0,
        a.battery.charge_cap_per_visit_j / 3600.0,
        a.phases.takeoff_s,
        a.phases.landing_s,
        a.phases.drop_s,
    ))
}

/// The symbols a key of the top level takes, from the engine's enums.
pub(crate) fn symbols(key: &str) -> Vec<&'static str> {
    match key {
        "end" => [EpisodeEnd::LastDelivery, EpisodeEnd::AllHome]
            .map(EpisodeEnd::name)
            .to_vec(),
        "cadence" => [Cadence::AtEvents, Cadence::EveryStep]
            .map(Cadence::name)
            .to_vec(),
        "formats" => safegpt_dsl::OutputFormat::NAMES.to_vec(),
        "trace" | "follow_route" | "future_cost" | "no_progress" => vec!["true", "false"],
        "placement" => vec!["uniform", "clustered", "weights"],
        "arrivals" => vec!["at_start", "poisson"],
        _ => Vec::new(),
    }
}

/// A label and the file that defines it.
#[derive(Clone, Debug)]
pub(crate) struct Defined<'f> {
    /// The label.
    pub(crate) label: Label,
    /// Its file.
    pub(crate) file: &'f SourceFile,
}

/// Every label the files define, in file order.
pub(crate) fn defined(files: &[SourceFile]) -> Vec<Defined<'_>> {
    files
        .iter()
        .flat_map(|f| {
            syntax::labels(&f.text)
                .into_iter()
                .map(move |label| Defined { label, file: f })
        })
        .collect()
}

/// What a label's kind makes it, for hover and completion details.
pub(crate) fn label_kind_text(kind: &str) -> &'static str {
    match kind {
        "sector" => "sector",
        "no_fly" => "no-fly zone",
        "customer" => "customer",
        "aircraft" => "aircraft type",
        "group" => "fleet group",
        "generate" => "customer group",
        "param" => "parameter",
        _ => "label",
    }
}

/// The keywords of the top level, each with a line of help.
pub(crate) const KEYWORDS: &[(&str, &str)] = &[
    (
        "import",
        "`import \"file.scn\"` reads another file, relative to this one; its settings are defaults this file may override.",
    ),
    (
        "param",
        "`param NAME = value` declares a file-scoped parameter; a bare name in a value refers to it, and `--set NAME=value` overrides it.",
    ),
    (
        "require",
        "`require condition \"message\"` is a static check on the scenario: a built-in check by name or a comparison of fields.",
    ),
    (
        "sweep",
        "`sweep { path = values ... }` declares the axes of a sweep; the runs are their cross product, the first axis varying slowest.",
    ),
];

/// `path` inside `policy { }` as the parameters the registry checks: `["global", "model"]`
/// becomes `{"global": {"model": null}}`.
fn nested_params(path: &[&str]) -> BTreeMap<String, serde_json::Value> {
    let Some((first, rest)) = path.split_first() else {
        return BTreeMap::new();
    };
    let mut value = serde_json::Value::Null;
    for key in rest.iter().rev() {
        let mut m = serde_json::Map::new();
        m.insert(key.to_string(), value);
        value = serde_json::Value::Object(m);
    }
    BTreeMap::from([(first.to_string(), value)])
}

/// The problems the registry's check reports for `policy`'s block holding only `path`.
fn probe(policy: &str, path: &[&str]) -> Vec<safegpt_engine::scenario::ParamProblem> {
    let spec = PolicySpec {
        name: policy.to_string(),
        params: nested_params(path),
    };
    (safegpt_policies::CATALOG.check)(&spec, false)
}

/// The registered policies that take the parameter at `path` inside `policy { }`, asked of
/// the registry's own check: a policy takes it when a block holding only that key has no
/// unknown key (its value may still be of the wrong type: that is not asked here).
pub(crate) fn policies_taking(path: &[&str]) -> Vec<&'static str> {
    POLICIES
        .iter()
        .filter(|p| !path.is_empty() && !probe(p.name, path).iter().any(|x| x.unknown_key))
        .map(|p| p.name)
        .collect()
}

/// The parameter names some registered policy takes inside `policy { }` at `path` (empty:
/// the block itself), from the "expected" list of the registry's check of an unknown key
/// there; each name once, in the order first met.
pub(crate) fn parameter_names(path: &[&str]) -> Vec<String> {
    const PROBE: &str = "\u{1}unknown";
    let mut at: Vec<&str> = path.to_vec();
    at.push(PROBE);
    let mut out: Vec<String> = Vec::new();
    for p in POLICIES {
        for problem in probe(p.name, &at) {
            // Only the probe itself: a policy that does not take the block around it reports
            // that block as unknown, with the names of the level above.
            if problem.unknown_key
                && problem
                    .path
                    .iter()
                    .map(String::as_str)
                    .eq(at.iter().copied())
            {
                for e in problem.expected {
                    if !out.contains(&e) {
                        out.push(e);
                    }
                }
            }
        }
    }
    out
}
