//! Resolution: parameters, imports merged into one statement tree, and overrides (`--set` and
//! sweep axes) applied.
//!
//! Rules, in the order they apply:
//!
//! 1. **Parameters are file-scoped.** `param x = ...` is visible only in the file that declares
//!    it; an imported file never sees the importer's names (no hidden outer-scope capture).
//!    A parameter may use parameters declared above it. `--set x=...` and sweep axes named `x`
//!    set the main file's parameter `x`, type-checked against its default.
//! 2. **Imports merge.** The imported file's blocks merge key by key into the importer's. A key
//!    set twice in one file is an error; a key set by a file *and* by a file it imports takes
//!    the importer's value (imports supply defaults); a key set by two unrelated imports is an
//!    error. Unlabelled `generate` and `group` blocks never merge: each is one more group.
//! 3. **Overrides** (`--set a.b=v`, sweep axes) replace or add `b` inside block `a` after the
//!    merge. Labelled blocks are addressed by kind then label: `aircraft.quad.cruise_speed`,
//!    `fleet.group.heavy.size`. `policy` alone means `policy.name`.

use crate::ast::*;
use crate::diagnostics::Diag;
use crate::imports::Workspace;
use crate::source::{FileId, Span};
use crate::units;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// An override: set `path` to `value`.
#[derive(Clone, Debug)]
pub(crate) struct Override {
    pub path: Path,
    pub value: Value,
}

/// Blocks that repeat instead of merging when they have no label.
const REPEATABLE: &[&str] = &["generate", "group"];

/// Names a parameter may not take: symbols that values use (`policy_names` among them).
fn reserved(policy_names: &[&'static str]) -> BTreeSet<&'static str> {
    let mut r: BTreeSet<&str> = [
        "true",
        "false",
        "at_start",
        "uniform",
        "east",
        "north",
        "west",
        "south",
        "last_delivery",
        "all_home",
        "at_events",
        "every_step",
    ]
    .into_iter()
    .collect();
    r.extend(policy_names);
    r.extend(safegpt_engine::scenario::AircraftSpec::PRESETS);
    r.extend(crate::lower::OutputFormat::NAMES);
    r
}

/// The merged tree and the main file's sweep axes.
pub(crate) struct Resolved {
    pub tree: Vec<Stmt>,
    pub axes: Vec<Axis>,
    /// Span of the `sweep` statement, if any.
    pub sweep_span: Option<Span>,
}

/// Resolves `ws` with `overrides` applied. Diagnostics go to `diags`.
pub(crate) fn resolve(
    ws: &Workspace,
    overrides: &[Override],
    policy_names: &[&'static str],
    diags: &mut Vec<Diag>,
) -> Resolved {
    let main = ws.units.first().map(|u| u.id).unwrap_or_default();
    let order = ws.post_order();
    let importers: HashMap<FileId, BTreeSet<FileId>> =
        order.iter().map(|&f| (f, ws.imported_by(f))).collect();
    let reserved = reserved(policy_names);
    let labels = all_labels(ws);
    let mut tree: Vec<Stmt> = Vec::new();
    let mut axes = Vec::new();
    let mut sweep_span: Option<Span> = None;
    let mut param_overrides: Vec<&Override> = Vec::new();
    let mut tree_overrides: Vec<&Override> = Vec::new();
    let main_params: BTreeSet<&str> = ws
        .unit(main)
        .and_then(|u| u.ast.as_ref())
        .map(|f| {
            f.stmts
                .iter()
                .filter_map(|s| match &s.kind {
                    StmtKind::Param { name, .. } => Some(name.name.as_str()),
                    _ => None,
                })
                .collect()
        })
        .unwrap_or_default();
    for o in overrides {
        if o.path.segments.len() == 1 && main_params.contains(o.path.segments[0].as_str()) {
            param_overrides.push(o);
        } else {
            tree_overrides.push(o);
        }
    }
    for &fid in &order {
        let Some(ast) = ws.unit(fid).and_then(|u| u.ast.as_ref()) else {
            continue;
        };
        let mut params: BTreeMap<String, (Span, Value)> = BTreeMap::new();
        for s in &ast.stmts {
            let StmtKind::Param { name, value } = &s.kind else {
                continue;
            };
            if let Some((first, _)) = params.get(&name.name) {
                diags.push(
                    Diag::error(
                        "scn::duplicate",
                        name.span,
                        format!("parameter `{}` is declared twice", name.name),
                    )
                    .label("second declaration")
                    .note(*first, "first declared here")
                    .help("remove one declaration, or rename it"),
                );
                continue;
            }
            if reserved.contains(name.name.as_str()) || labels.contains(&name.name) {
                diags.push(
                    Diag::error(
                        "scn::param::shadows",
                        name.span,
                        format!(
                            "parameter `{}` would hide the name `{}`",
                            name.name, name.name
                        ),
                    )
                    .label("this name is already used in values")
                    .help(format!("rename the parameter, e.g. `{}_value`", name.name)),
                );
                continue;
            }
            let mut value = value.clone();
            if fid == main {
                if let Some(o) = param_overrides
                    .iter()
                    .rev()
                    .find(|o| o.path.segments[0] == name.name)
                {
                    if check_same_kind(&value, &o.value, &name.name, diags) {
                        value = o.value.clone();
                    }
                }
            }
            substitute(&mut value, &params);
            params.insert(name.name.clone(), (name.span, value));
        }
        let values: BTreeMap<String, (Span, Value)> = params;
        let mut own: Vec<Stmt> = Vec::new();
        for s in &ast.stmts {
            match &s.kind {
                StmtKind::Import { .. } | StmtKind::Param { .. } => {}
                StmtKind::Sweep { axes: a } => {
                    if fid != main {
                        diags.push(
                            Diag::error(
                                "scn::sweep::imported",
                                s.span,
                                "a sweep belongs in the main scenario file, not in an imported one",
                            )
                            .label("in an imported file")
                            .help("move this `sweep` into the file you run"),
                        );
                    } else if let Some(first) = sweep_span {
                        diags.push(
                            Diag::error(
                                "scn::duplicate",
                                s.span,
                                "a scenario has at most one `sweep` block",
                            )
                            .label("second sweep")
                            .note(first, "first sweep here")
                            .help("put every axis into one `sweep { ... }`"),
                        );
                    } else {
                        sweep_span = Some(s.span);
                        for axis in a {
                            let mut axis = axis.clone();
                            substitute(&mut axis.values, &values);
                            axes.push(axis);
                        }
                    }
                }
                _ => {
                    let mut s = s.clone();
                    substitute_stmt(&mut s, &values);
                    own.push(s);
                }
            }
        }
        let mut m = Merger {
            importers: &importers,
            diags,
        };
        m.merge_all(&mut tree, own);
    }
    for o in tree_overrides {
        if let Some(d) = apply_override(&mut tree, o) {
            diags.push(d);
        }
    }
    Resolved {
        tree,
        axes,
        sweep_span,
    }
}

/// Labels of every definition and labelled block in the load (parameters must not take them).
fn all_labels(ws: &Workspace) -> BTreeSet<String> {
    fn walk(stmts: &[Stmt], out: &mut BTreeSet<String>) {
        for s in stmts {
            match &s.kind {
                StmtKind::Definition { label, .. } => {
                    out.insert(label.name.clone());
                }
                StmtKind::Block { label, body, .. } => {
                    if let Some(l) = label {
                        out.insert(l.name.clone());
                    }
                    walk(body, out);
                }
                _ => {}
            }
        }
    }
    let mut out = BTreeSet::new();
    for u in &ws.units {
        if let Some(a) = &u.ast {
            walk(&a.stmts, &mut out);
        }
    }
    out
}

/// Whether an override value has the same form as the parameter's default (reported if not).
fn check_same_kind(old: &Value, new: &Value, name: &str, diags: &mut Vec<Diag>) -> bool {
    fn kind(v: &Value) -> String {
        match &v.kind {
            ValueKind::Number(n) if n.is_integer_literal() => "a whole number".into(),
            ValueKind::Number(_) => "a number".into(),
            ValueKind::Quantity { unit, .. } => match units::lookup(unit) {
                Some(u) => crate::lower::values::an(units::dim_name(u.dim)),
                None => format!("a quantity in `{unit}`"),
            },
            ValueKind::Str(_) => "a string".into(),
            ValueKind::Ident(_) => "a name".into(),
            ValueKind::Tuple(items) => format!("a {}-tuple", items.len()),
            ValueKind::List(_) => "a list".into(),
            ValueKind::Range(..) => "a range".into(),
            ValueKind::Call { .. } => "a call".into(),
            ValueKind::StepsOf { .. } | ValueKind::DurationInSteps { .. } => "a horizon".into(),
        }
    }
    let (a, b) = (kind(old), kind(new));
    let compatible = a == b
        || (a == "a whole number" && b == "a number")
        || (a == "a number" && b == "a whole number");
    if !compatible {
        diags.push(
            Diag::error(
                "scn::set::type",
                new.span,
                format!("parameter `{name}` is {a}, but the override is {b}"),
            )
            .label(format!("expected {a}"))
            .help(format!(
                "give `{name}` a value of the same kind as its default"
            )),
        );
    }
    compatible
}

/// Replaces parameter references (bare names) in a value by the parameters' values.
fn substitute(v: &mut Value, params: &BTreeMap<String, (Span, Value)>) {
    match &mut v.kind {
        ValueKind::Ident(name) => {
            if let Some((_, p)) = params.get(name.as_str()) {
                *v = p.clone();
            }
        }
        ValueKind::Tuple(items) | ValueKind::List(items) => {
            items.iter_mut().for_each(|i| substitute(i, params))
        }
        ValueKind::Range(a, b) => {
            substitute(a, params);
            substitute(b, params);
        }
        ValueKind::Call { args, .. } => args
            .iter_mut()
            .for_each(|a| substitute(&mut a.value, params)),
        ValueKind::StepsOf { step, .. } => substitute(step, params),
        ValueKind::DurationInSteps { duration, step } => {
            substitute(duration, params);
            substitute(step, params);
        }
        ValueKind::Number(_) | ValueKind::Quantity { .. } | ValueKind::Str(_) => {}
    }
}

fn substitute_stmt(s: &mut Stmt, params: &BTreeMap<String, (Span, Value)>) {
    match &mut s.kind {
        StmtKind::Block { body, .. } => body.iter_mut().for_each(|b| substitute_stmt(b, params)),
        StmtKind::Definition { value, .. } | StmtKind::Assignment { value, .. } => {
            substitute(value, params)
        }
        StmtKind::Require {
            condition: Condition::Compare { lhs, rhs, .. },
            ..
        } => {
            for o in [lhs, rhs] {
                if let Operand::Path(p) = o {
                    if p.segments.len() == 1 {
                        if let Some((_, v)) = params.get(&p.segments[0]) {
                            *o = Operand::Value(v.clone());
                        }
                    }
                }
            }
        }
        _ => {}
    }
}

struct Merger<'a> {
    importers: &'a HashMap<FileId, BTreeSet<FileId>>,
    diags: &'a mut Vec<Diag>,
}

#[derive(Clone, PartialEq, Eq, Hash)]
enum Key {
    Block(String, Option<String>),
    Def(String, String),
    Assign(String),
}

fn key_of(s: &Stmt) -> Option<Key> {
    match &s.kind {
        StmtKind::Block { kind, label, .. } => {
            if label.is_none() && REPEATABLE.contains(&kind.name.as_str()) {
                None
            } else {
                Some(Key::Block(
                    kind.name.clone(),
                    label.as_ref().map(|l| l.name.clone()),
                ))
            }
        }
        StmtKind::Definition { kind, label, .. } => {
            Some(Key::Def(kind.name.clone(), label.name.clone()))
        }
        StmtKind::Assignment { key, .. } => Some(Key::Assign(key.name.clone())),
        _ => None,
    }
}

impl Merger<'_> {
    fn merge_all(&mut self, dst: &mut Vec<Stmt>, incoming: Vec<Stmt>) {
        let mut index: HashMap<Key, usize> = HashMap::new();
        for (i, s) in dst.iter().enumerate() {
            if let Some(k) = key_of(s) {
                index.entry(k).or_insert(i);
            }
        }
        for s in incoming {
            let Some(k) = key_of(&s) else {
                let mut s = s;
                if let StmtKind::Block { body, .. } = &mut s.kind {
                    let inner = std::mem::take(body);
                    self.merge_all(body, inner);
                }
                dst.push(s);
                continue;
            };
            let Some(&i) = index.get(&k) else {
                index.insert(k, dst.len());
                let mut s = s;
                if let StmtKind::Block { body, .. } = &mut s.kind {
                    let inner = std::mem::take(body);
                    self.merge_all(body, inner);
                }
                dst.push(s);
                continue;
            };
            if let StmtKind::Block { body, kind, .. } = s.kind {
                if dst[i].span.file == s.span.file {
                    self.diags.push(
                        Diag::error(
                            "scn::duplicate",
                            kind.span,
                            format!("block `{}` appears twice in this file", kind.name),
                        )
                        .label("second block")
                        .note(dst[i].span, "first block")
                        .help("merge the two blocks into one"),
                    );
                }
                if let StmtKind::Block { body: existing, .. } = &mut dst[i].kind {
                    self.merge_all(existing, body);
                }
                continue;
            }
            let old = dst[i].span.file;
            let new = s.span.file;
            let (name_span, name) = match &s.kind {
                StmtKind::Definition { label, .. } => (label.span, label.name.clone()),
                StmtKind::Assignment { key, .. } => (key.span, key.name.clone()),
                _ => (s.span, String::new()),
            };
            if old == new {
                self.diags.push(
                    Diag::error(
                        "scn::duplicate",
                        name_span,
                        format!("`{name}` is set twice"),
                    )
                    .label("set again here")
                    .note(dst[i].span, "first set here")
                    .help("keep one of the two"),
                );
            } else if self
                .importers
                .get(&new)
                .is_some_and(|imp| imp.contains(&old))
            {
                dst[i] = s;
            } else {
                self.diags.push(
                    Diag::error(
                        "scn::import::conflict",
                        name_span,
                        format!("`{name}` is set by two imported files"),
                    )
                    .label("set again here")
                    .help("set it in the file that imports both, or in only one of them"),
                );
            }
        }
    }
}

/// Sets `o.path` to `o.value` in the tree, creating blocks and keys as needed, or explains
/// why not: a path that names a labelled block by a label
/// no such block has (`customers.generate.rsh.count` where the groups are `waiting` and
/// `rush`) is a misspelt label, and the labels are what the user needs to see.
pub(crate) fn apply_override(tree: &mut Vec<Stmt>, o: &Override) -> Option<Diag> {
    let mut segs: Vec<String> = o.path.segments.clone();
    if segs.len() == 1 && segs[0] == "policy" {
        segs.push("name".into());
    }
    let span = o.path.span;
    let ident = |name: &str| Ident {
        name: name.to_string(),
        span,
    };
    let mut level: &mut Vec<Stmt> = tree;
    let mut i = 0;
    while i + 1 < segs.len() {
        let kind = &segs[i];
        let label = segs.get(i + 1);
        let labelled = level.iter().position(|s| {
            matches!(&s.kind, StmtKind::Block { kind: k, label: Some(l), .. } if k.name == *kind && Some(&l.name) == label)
        });
        if let (None, Some(label)) = (labelled, label.filter(|_| i + 2 < segs.len())) {
            if let Some(d) = unknown_label(level, kind, label, o) {
                return Some(d);
            }
        }
        if i + 2 == segs.len() {
            if let Some(label) = label {
                if let Some(d) = level.iter_mut().find(|s| matches!(&s.kind, StmtKind::Definition { kind: k, label: l, .. } if k.name == *kind && l.name == *label)) {
                    if let StmtKind::Definition { value, .. } = &mut d.kind {
                        *value = o.value.clone();
                    }
                    return None;
                }
            }
        }
        let (pos, step) = match labelled {
            Some(p) if i + 2 < segs.len() => (Some(p), 2),
            _ => (
                level.iter().position(|s| matches!(&s.kind, StmtKind::Block { kind: k, label: None, .. } if k.name == *kind)),
                1,
            ),
        };
        let pos = match pos {
            Some(p) => p,
            None => {
                // A file without a `policy` block flies the default policy; an override inside the
                // absent block edits that default rather than asking for a name.
                let body = if i == 0 && kind == "policy" && segs[1] != "name" {
                    vec![Stmt {
                        kind: StmtKind::Assignment {
                            key: ident("name"),
                            value: Value {
                                kind: ValueKind::Ident(
                                    safegpt_engine::scenario::PolicySpec::DEFAULT_NAME.into(),
                                ),
                                span,
                            },
                        },
                        span,
                    }]
                } else {
                    Vec::new()
                };
                level.push(Stmt {
                    kind: StmtKind::Block {
                        kind: ident(kind),
                        label: None,
                        body,
                    },
                    span,
                });
                level.len() - 1
            }
        };
        let StmtKind::Block { body, .. } = &mut level[pos].kind else {
            return None;
        };
        level = body;
        i += step;
    }
    let key = &segs[segs.len() - 1];
    if let Some(s) = level
        .iter_mut()
        .find(|s| matches!(&s.kind, StmtKind::Assignment { key: k, .. } if k.name == *key))
    {
        if let StmtKind::Assignment { value, .. } = &mut s.kind {
            *value = o.value.clone();
        }
        return None;
    }
    level.push(Stmt {
        kind: StmtKind::Assignment {
            key: ident(key),
            value: o.value.clone(),
        },
        span: span.to(o.value.span),
    });
    None
}

/// When `level` holds `kind` blocks only with labels, none of them `label`: the error that
/// lists those labels (with the closest as a suggestion).
fn unknown_label(level: &[Stmt], kind: &str, label: &str, o: &Override) -> Option<Diag> {
    let mut labels: Vec<&str> = Vec::new();
    for s in level {
        if let StmtKind::Block {
            kind: k, label: l, ..
        } = &s.kind
        {
            if k.name == kind {
                match l {
                    Some(l) => labels.push(&l.name),
                    // An unlabelled block of that kind takes the rest of the path as keys.
                    None => return None,
                }
            }
        }
    }
    if labels.is_empty() {
        return None;
    }
    let path = o.path.segments.join(".");
    Some(
        Diag::error(
            "scn::name::label",
            o.path.span,
            format!("`{path}`: there is no `{kind} {label}`"),
        )
        .label("no block has this label")
        .help(crate::suggest::did_you_mean(
            label,
            &labels,
            &format!("`{kind}` labels"),
        )),
    )
}
