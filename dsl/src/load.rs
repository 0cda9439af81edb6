//! The load pipeline: read (with imports) -> parse `--set` -> resolve -> lower -> checks ->
//! engine validation -> sweep.

use crate::ast::Axis;
use crate::diagnostics::{Diag, Diagnostics, Severity};
use crate::grammar;
use crate::hash::sha256_hex;
use crate::imports::{Overlay, Workspace, normalize};
use crate::lower::{self, OutputSpec, values::Cx};
use crate::require::Checker;
use crate::resolve::{Override, Resolved, resolve};
use crate::source::Span;
use crate::sweep::{Sweep, build_sweep};
use safegpt_engine::scenario::{ParamProblem, PolicyCatalog, PolicySpec, Scenario};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A loaded, validated scenario.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The scenario, lowered to SI and validated (the engine's `Scenario::validate` passes).
    pub scenario: Scenario,
    /// The sweep declared in the main file, if any.
    pub sweep: Option<Sweep>,
    /// The outputs the scenario asks for.
    pub outputs: OutputSpec,
    /// SHA-256 (hex) over every file read, main file first, then imports in the order they
    /// were first read (depth first, in statement order), each file's GeoJSON files after its
    /// imports; each file's bytes are preceded by
    /// their length as a little-endian `u64`. `--set` strings are not included.
    pub source_hash: String,
    /// The load's warnings (e.g. policy parameters ignored because `--set policy=...`
    /// switched the policy), to be shown to the user; empty when there are none.
    pub warnings: Diagnostics,
    pub(crate) ctx: Arc<Ctx>,
}

/// What a sweep expansion needs to rebuild runs.
pub(crate) struct Ctx {
    pub ws: Workspace,
    pub overrides: Vec<Override>,
    pub default_name: String,
    /// The policy names and the check of the policy parameters of every built scenario (the
    /// sweep's runs too).
    pub policy_check: Option<PolicyCatalog>,
    /// Whether the policy parameters serve several policies (see
    /// [`safegpt_engine::scenario::ParamCheck`]); a sweep axis
    /// over the policy makes them shared too.
    pub shared_policies: bool,
}

impl std::fmt::Debug for Ctx {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Ctx")
    }
}

/// Reads `path` and its imports. The path is shown in diagnostics as given (an absolute path
/// under the current directory is shown relative to it).
pub fn load_file(path: &Path, sets: &[String]) -> Result<Loaded, Diagnostics> {
    load_file_sweeping(path, sets, &[])
}

/// [`load_file`] with sweep axes from the command line (`--sweep fleet.size=5,10,20`, also
/// `path=[a, b]` or `path=1..10`). Each replaces the file's axis of the same path or is added
/// after the file's axes.
pub fn load_file_sweeping(
    path: &Path,
    sets: &[String],
    axes: &[String],
) -> Result<Loaded, Diagnostics> {
    load_file_checked(path, sets, axes, None, false)
}

/// [`load_file_sweeping`] that also checks the policy names and parameters of the scenario and
/// of every sweep run against `policy_check` (the layer that owns the policies supplies it:
/// without it any policy name is taken, and nothing checks the parameters), reporting
/// each problem at the key or value it concerns. `shared_policies` says the parameters will
/// serve several policies (a comparison), as a sweep axis over the policy also does.
pub fn load_file_checked(
    path: &Path,
    sets: &[String],
    axes: &[String],
    policy_check: Option<PolicyCatalog>,
    shared_policies: bool,
) -> Result<Loaded, Diagnostics> {
    let display = match std::env::current_dir() {
        Ok(cwd) if path.is_absolute() => path
            .strip_prefix(&cwd)
            .map(Path::to_path_buf)
            .unwrap_or_else(|_| path.to_path_buf()),
        _ => path.to_path_buf(),
    };
    let check = policy_check.map(|c| (c, shared_policies));
    load_disk(path, &normalize(&display), sets, axes, check)
}

/// Reads `root/path` and its imports, showing paths relative to `root` in diagnostics (so
/// rendered reports do not depend on where the checkout is).
pub fn load_file_in(root: &Path, path: &Path, sets: &[String]) -> Result<Loaded, Diagnostics> {
    load_disk(&root.join(path), &normalize(path), sets, &[], None)
}

/// [`load_file_in`] with the policy parameters checked (see [`load_file_checked`]).
pub fn load_file_in_checked(
    root: &Path,
    path: &Path,
    sets: &[String],
    policy_check: PolicyCatalog,
    shared_policies: bool,
) -> Result<Loaded, Diagnostics> {
    load_disk(
        &root.join(path),
        &normalize(path),
        sets,
        &[],
        Some((policy_check, shared_policies)),
    )
}

fn load_disk(
    disk: &Path,
    display: &str,
    sets: &[String],
    axes: &[String],
    policy_check: Option<(PolicyCatalog, bool)>,
) -> Result<Loaded, Diagnostics> {
    let shown = if display.is_empty() { "." } else { display };
    if disk.is_dir() {
        return Err(io_error(
            shown,
            "is a folder, not a scenario file",
            "name a `.scn` file, e.g. `scenarios/paper.scn`",
        ));
    }
    match std::fs::read(disk) {
        Ok(bytes) => match String::from_utf8(bytes) {
            Ok(text) => load_text(display, text, disk, sets, axes, policy_check),
            Err(_) => Err(io_error(
                display,
                "is not UTF-8 text",
                "save the file as UTF-8",
            )),
        },
        Err(e) => Err(io_error(
            shown,
            &format!("cannot be read: {e}"),
            "check the path",
        )),
    }
}

fn io_error(display: &str, what: &str, help: &str) -> Diagnostics {
    let map = crate::source::SourceMap::default();
    Diagnostics::new(
        &map,
        vec![Diag::unplaced("scn::io", format!("`{display}` {what}")).help(help)],
    )
}

/// Loads a scenario from a string called `name`. Imports are resolved relative to the
/// directory part of `name`, taken as a path from the current directory (so a bare name
/// resolves imports in the current directory).
pub fn load_str(name: &str, source: &str, sets: &[String]) -> Result<Loaded, Diagnostics> {
    load_text(
        name,
        source.to_string(),
        &PathBuf::from(name),
        sets,
        &[],
        None,
    )
}

/// [`load_str`] with the policy parameters checked by `policy_check` (see
/// [`load_file_checked`]).
pub fn load_str_checked(
    name: &str,
    source: &str,
    sets: &[String],
    policy_check: PolicyCatalog,
) -> Result<Loaded, Diagnostics> {
    load_text(
        name,
        source.to_string(),
        &PathBuf::from(name),
        sets,
        &[],
        Some((policy_check, false)),
    )
}

/// [`load_str`] with files in memory: a GeoJSON file that the scenario names by the path
/// `files[i].0` (as written in `file("...")`) has the text `files[i].1` and is not read from
/// disk. For tools that hold unsaved text, and the fuzz targets.
pub fn load_str_with_files(
    name: &str,
    source: &str,
    sets: &[String],
    files: &[(&str, &str)],
) -> Result<Loaded, Diagnostics> {
    let memory = files
        .iter()
        .map(|(p, t)| (p.to_string(), t.to_string()))
        .collect();
    load_text_over(
        name,
        source.to_string(),
        &PathBuf::from(name),
        sets,
        &[],
        None,
        Unsaved {
            scenarios: &Overlay::new(),
            geojson: memory,
        },
    )
}

/// `path=a,b,c` as a list value (`path=[a, b, c]`); lists and ranges pass as they are.
fn axis_text(spec: &str) -> String {
    match spec.split_once('=') {
        Some((path, values)) => {
            let v = values.trim();
            if v.starts_with('[') || v.contains("..") {
                spec.to_string()
            } else {
                format!("{path}=[{v}]")
            }
        }
        None => spec.to_string(),
    }
}

fn load_text(
    display: &str,
    text: String,
    disk: &Path,
    sets: &[String],
    axis_specs: &[String],
    policy_check: Option<(PolicyCatalog, bool)>,
) -> Result<Loaded, Diagnostics> {
    load_text_over(
        display,
        text,
        disk,
        sets,
        axis_specs,
        policy_check,
        Unsaved {
            scenarios: &Overlay::new(),
            geojson: Default::default(),
        },
    )
}

/// Loads `text` as the file at `disk` (shown as `display`), reading an import from `overlay`
/// when its canonical path is there and from disk otherwise, with the policy parameters
/// checked as [`load_file_checked`] does. This is the load of an editor's unsaved buffers.
pub fn load_text_checked(
    display: &str,
    text: &str,
    disk: &Path,
    overlay: &Overlay,
    policy_check: Option<PolicyCatalog>,
) -> Result<Loaded, Diagnostics> {
    let check = policy_check.map(|c| (c, false));
    load_text_over(
        display,
        text.to_string(),
        disk,
        &[],
        &[],
        check,
        Unsaved {
            scenarios: overlay,
            geojson: Default::default(),
        },
    )
}

/// Text that stands in for files on disk: imported scenario files by canonical path (an
/// editor's unsaved buffers) and GeoJSON files by the path as written.
struct Unsaved<'a> {
    scenarios: &'a Overlay,
    geojson: std::collections::BTreeMap<String, String>,
}

fn load_text_over(
    display: &str,
    text: String,
    disk: &Path,
    sets: &[String],
    axis_specs: &[String],
    policy_check: Option<(PolicyCatalog, bool)>,
    unsaved: Unsaved<'_>,
) -> Result<Loaded, Diagnostics> {
    let mut ws = Workspace::load(display, text, disk, unsaved.scenarios, unsaved.geojson);
    let file_errors = has_errors(&ws.diags);
    let mut overrides = Vec::new();
    for (i, s) in sets.iter().enumerate() {
        let id = ws.map.add(format!("<--set {}>", i + 1), s.clone());
        match grammar::parse_override(id, s) {
            Ok((path, value)) => overrides.push(Override { path, value }),
            Err(_) if !s.contains('=') => {
                // Point just past the path, where the `=` and the value are missing: shown
                // on a copy with one space added, since an empty span at the very end of a
                // text is not drawn.
                let shown = ws
                    .map
                    .add(format!("<--set {}>", i + 1), format!("{} ", s.trim_end()));
                let end = s.trim_end().len();
                ws.diags.push(
                    Diag::error(
                        "scn::set::syntax",
                        Span::new(shown, end, end + 1),
                        format!("`--set {}` has no `=` and no value", s.trim()),
                    )
                    .label("`=VALUE` goes here")
                    .help(format!(
                        "write `--set {}=VALUE`, e.g. `--set fleet.size=20`",
                        s.trim()
                    )),
                );
            }
            Err(d) => {
                let mut d = *d;
                d.code = "scn::set::syntax";
                d.help = Some("write `--set path=value`, e.g. `--set fleet.size=20` or `--set horizon=\"600 steps of 10 s\"`".into());
                ws.diags.push(d);
            }
        }
    }
    let mut cli_axes = Vec::new();
    for (i, spec) in axis_specs.iter().enumerate() {
        let text = axis_text(spec);
        let id = ws.map.add(format!("<--sweep {}>", i + 1), text.clone());
        match grammar::parse_override(id, &text) {
            Ok((path, values)) => cli_axes.push(Axis {
                path,
                values,
                span: Span::new(id, 0, text.len()),
            }),
            Err(d) => {
                let mut d = *d;
                d.code = "scn::sweep::syntax";
                d.help = Some(
                    "write `--sweep path=a,b,c` or `--sweep path=1..10`, e.g. `--sweep fleet.size=5,10,20`"
                        .into(),
                );
                ws.diags.push(d);
            }
        }
    }
    let mut diags = std::mem::take(&mut ws.diags);
    let hash = source_hash(&ws);
    let stem = Path::new(display)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ctx = Ctx {
        ws,
        overrides,
        default_name: stem,
        policy_check: policy_check.map(|(c, _)| c),
        shared_policies: policy_check.is_some_and(|(_, shared)| shared)
            || cli_axes.iter().any(|a| is_policy_axis(&a.path.dotted())),
    };
    // The stages after reading (names, values, geometry, requirements, policy, sweep) run
    // even when a file failed to read or parse, so one `check` shows every problem that does
    // not depend on another; what a missing file would have defined is not reported missing.
    let failed = |mut diags: Vec<Diag>| {
        if file_errors {
            diags.retain(|d| !caused_by_a_missing_file(d));
        }
        if !has_errors(&diags) {
            // A stage that gives up must have said why; if one ever does not, the load still
            // fails with a message rather than with no problem at all.
            diags.push(
                Diag::unplaced(
                    "scn::internal",
                    "the scenario could not be built and no problem was reported",
                )
                .help("this is a bug in safegpt's scenario loader: please report it with the file"),
            );
        }
        Err(Diagnostics::new(&ctx.ws.map, diags))
    };
    let built = build(&ctx, &[]);
    let (base, resolved) = match built {
        Ok((scenario, outputs, resolved, warnings)) => {
            (Some((scenario, outputs, warnings)), resolved)
        }
        Err(d) => {
            add_new(&mut diags, d);
            let mut scratch = Vec::new();
            let names = ctx.policy_check.map(|c| c.names).unwrap_or_default();
            let resolved = resolve(&ctx.ws, &ctx.overrides, names, &mut scratch);
            (None, resolved)
        }
    };
    let mut axes = resolved.axes.clone();
    for a in cli_axes {
        match axes.iter_mut().find(|x| x.path.dotted() == a.path.dotted()) {
            Some(x) => *x = a,
            None => axes.push(a),
        }
    }
    // A sweep's values are checked whatever became of the scenario itself: each value is
    // built on its own, and problems the scenario already has are listed once.
    let sweep = match build_sweep(&ctx, &axes, resolved.sweep_span) {
        Ok(s) => s,
        Err(d) => {
            add_new(&mut diags, d);
            None
        }
    };
    let Some((scenario, outputs, warnings)) = base.filter(|_| !has_errors(&diags)) else {
        return failed(diags);
    };
    diags.extend(warnings);
    Ok(Loaded {
        scenario,
        sweep,
        outputs,
        source_hash: hash,
        warnings: Diagnostics::new(&ctx.ws.map, diags),
        ctx: Arc::new(ctx),
    })
}

/// Appends the diagnostics of `more` not already in `diags`.
fn add_new(diags: &mut Vec<Diag>, more: Vec<Diag>) {
    for d in more {
        if !diags.contains(&d) {
            diags.push(d);
        }
    }
}

/// Whether `d` reports something absent (a block, a key, a name), which a file that failed
/// to read or parse may have defined.
fn caused_by_a_missing_file(d: &Diag) -> bool {
    // Absent blocks and keys, and references to labels another file may define; a misspelt
    // symbol or check name (`scn::name::unknown`, `scn::require::unknown`) is reported still.
    matches!(
        d.code,
        "scn::missing"
            | "scn::name::sector"
            | "scn::name::aircraft"
            | "scn::require::field"
            | "scn::engine::reference"
    )
}

fn has_errors(d: &[Diag]) -> bool {
    d.iter().any(|d| d.severity == Severity::Error)
}

fn source_hash(ws: &Workspace) -> String {
    let mut bytes = Vec::new();
    for id in &ws.read_order {
        let t = ws.map.get(*id).text.as_bytes();
        bytes.extend_from_slice(&(t.len() as u64).to_le_bytes());
        bytes.extend_from_slice(t);
    }
    sha256_hex(&bytes)
}

/// What [`build`] makes: the scenario, its outputs, the resolved tree and the warnings.
pub(crate) type Built = (Scenario, OutputSpec, Resolved, Vec<Diag>);

/// Resolves, lowers and checks with `extra` overrides applied after the load's own.
pub(crate) fn build(ctx: &Ctx, extra: &[Override]) -> Result<Built, Vec<Diag>> {
    let mut diags = Vec::new();
    let mut all = ctx.overrides.clone();
    all.extend_from_slice(extra);
    let names = ctx.policy_check.map(|c| c.names);
    let resolved = resolve(&ctx.ws, &all, names.unwrap_or_default(), &mut diags);
    let anchor = anchor(ctx);
    let mut cx = Cx::new(names);
    cx.geo_files = ctx.ws.geo_files.clone();
    cx.geo_read_failed = ctx.ws.geo_read_failed.clone();
    let lowered = lower::lower(&mut cx, &resolved.tree, &ctx.default_name, anchor);
    diags.append(&mut cx.diags);
    let param_units = std::mem::take(&mut cx.param_units);
    let mut lowered = match lowered {
        Some(l) if !has_errors(&diags) => l,
        whole => {
            // Something else failed (a block, a name, an override); the policy's parameters
            // depend on none of it, so they are checked anyway.
            let alone = cx
                .policy_alone
                .take()
                .or_else(|| whole.map(|l| (l.scenario.policy, l.spans)));
            if let Some((mut policy, spans)) = alone {
                let mut ignored = Vec::new();
                let policy_cx = PolicyCheck {
                    ctx,
                    extra,
                    resolved: &resolved,
                    spans: &spans,
                    param_units: &param_units,
                    anchor,
                };
                policy_cx.run(&mut policy, &mut diags, &mut ignored);
            }
            return Err(diags);
        }
    };
    let mut checker = Checker {
        scenario: &lowered.scenario,
        spans: &lowered.spans,
        customer_spans: &lowered.customer_spans,
        anchor,
        diags: Vec::new(),
    };
    checker.run(&resolved.tree);
    if checker.diags.is_empty() {
        if let Err(errors) = lowered.scenario.validate() {
            checker.engine_errors(errors);
        }
    }
    diags.append(&mut checker.diags);
    let mut warnings = Vec::new();
    let policy_cx = PolicyCheck {
        ctx,
        extra,
        resolved: &resolved,
        spans: &lowered.spans,
        param_units: &param_units,
        anchor,
    };
    let mut policy = lowered.scenario.policy.clone();
    policy_cx.run(&mut policy, &mut diags, &mut warnings);
    lowered.scenario.policy = policy;
    if has_errors(&diags) {
        return Err(diags);
    }
    Ok((lowered.scenario, lowered.outputs, resolved, warnings))
}

/// The policy the file itself names (its imports included, every `--set` but the policy's
/// name applied), when a `--set policy=...` names another one for this run; `None` when no
/// override sets the name.
fn switched_from(ctx: &Ctx, extra: &[Override]) -> Option<String> {
    let is_name = |o: &&Override| is_policy_axis(&o.path.dotted());
    if !ctx.overrides.iter().chain(extra).any(|o| is_name(&o)) {
        return None;
    }
    let others: Vec<Override> = ctx
        .overrides
        .iter()
        .chain(extra)
        .filter(|o| !is_name(o))
        .cloned()
        .collect();
    let names = ctx.policy_check.map(|c| c.names).unwrap_or_default();
    let resolved = resolve(&ctx.ws, &others, names, &mut Vec::new());
    let block = resolved.tree.iter().find_map(|s| match &s.kind {
        crate::ast::StmtKind::Block {
            kind,
            label: None,
            body,
        } if kind.name == "policy" => Some(body),
        _ => None,
    });
    let Some(body) = block else {
        return Some(PolicySpec::DEFAULT_NAME.to_string());
    };
    body.iter().find_map(|s| match &s.kind {
        crate::ast::StmtKind::Assignment { key, value } if key.name == "name" => {
            match &value.kind {
                crate::ast::ValueKind::Ident(n) => Some(n.clone()),
                crate::ast::ValueKind::Str(t) => Some(t.value.clone()),
                _ => None,
            }
        }
        _ => None,
    })
}

/// The files `--set` and sweep values live in: a key whose value comes from one was set for
/// this run, not written in the scenario.
fn set_files(ctx: &Ctx, extra: &[Override]) -> Vec<crate::source::FileId> {
    ctx.overrides
        .iter()
        .chain(extra)
        .flat_map(|o| [o.path.span.file, o.value.span.file])
        .collect()
}

/// What checking the policy block needs: the load, this build's extra overrides, and where
/// the block's keys were written.
struct PolicyCheck<'a> {
    ctx: &'a Ctx,
    extra: &'a [Override],
    resolved: &'a Resolved,
    spans: &'a std::collections::BTreeMap<String, Span>,
    param_units: &'a std::collections::BTreeMap<String, (String, &'static str)>,
    anchor: Span,
}

impl PolicyCheck<'_> {
    /// Checks `spec`'s parameters against the catalog. When the command line switched the
    /// policy, keys of the file's own policy that the new one does not take are dropped from
    /// `spec` with a warning into `warnings`; every other problem goes into `diags`.
    fn run(&self, spec: &mut PolicySpec, diags: &mut Vec<Diag>, warnings: &mut Vec<Diag>) {
        let Some(catalog) = self.ctx.policy_check else {
            return;
        };
        let shared = self.ctx.shared_policies
            || self
                .resolved
                .axes
                .iter()
                .any(|a| is_policy_axis(&a.path.dotted()));
        let from = (!shared)
            .then(|| switched_from(self.ctx, self.extra))
            .flatten()
            .filter(|f| *f != spec.name);
        let (spans, units, anchor) = (self.spans, self.param_units, self.anchor);
        match from {
            Some(from) => {
                let written = PolicySpec {
                    name: from,
                    params: spec.params.clone(),
                };
                let set_here = set_files(self.ctx, self.extra);
                let pinned = |path: &[String]| {
                    let key = format!("policy.params.{}", path.join("."));
                    spans
                        .range(key.clone()..)
                        .take_while(|(k, _)| k.starts_with(&key))
                        .filter(|(k, _)| k.len() == key.len() || k[key.len()..].starts_with('.'))
                        .any(|(_, s)| set_here.contains(&s.file))
                };
                let switched = catalog.switch(&written, &spec.name.clone(), &pinned);
                for p in &switched.problems {
                    diags.push(policy_problem(p, spans, units, anchor));
                }
                for p in &switched.ignored {
                    let mut d = policy_problem(p, spans, units, anchor);
                    d.code = "scn::policy::ignored_param";
                    d.severity = Severity::Warning;
                    d.label = "ignored under the policy chosen for this run".into();
                    warnings.push(d);
                }
                *spec = switched.spec;
            }
            None => {
                for p in (catalog.check)(spec, shared) {
                    diags.push(policy_problem(&p, spans, units, anchor));
                }
            }
        }
    }
}

/// Whether a sweep axis chooses the policy.
fn is_policy_axis(path: &str) -> bool {
    matches!(path, "policy" | "policy.name")
}

/// A policy parameter problem at the key (unknown keys) or the value it concerns; else at
/// the nearest enclosing parameter that has a position, else at the policy's name.
/// A value written with a unit (`20 kWh`) reaches the policy in SI units; a range problem
/// there is explained with the unit as written (`param_units`).
fn policy_problem(
    p: &ParamProblem,
    spans: &std::collections::BTreeMap<String, Span>,
    param_units: &std::collections::BTreeMap<String, (String, &'static str)>,
    anchor: Span,
) -> Diag {
    if let Some((unit, dim)) = param_units.get(&p.dotted()).filter(|_| !p.unknown_key) {
        let mut fixed = p.clone();
        if p.message.starts_with("rate ") {
            fixed.message = format!(
                "a rate is a fraction or a percentage, but `{unit}` measures {}",
                crate::lower::values::an(dim)
            );
            fixed.help =
                Some("write a fraction such as `0.2` or a percentage such as `20 %`".into());
        } else {
            fixed.message = format!(
                "{} (it was written in `{unit}`, which measures {}, and read in SI units)",
                p.message,
                crate::lower::values::an(dim)
            );
        }
        return policy_problem(&fixed, spans, &Default::default(), anchor);
    }
    let kind = if p.unknown_key { "keys" } else { "params" };
    let span = (0..=p.path.len())
        .rev()
        .find_map(|n| {
            let prefix = p.path[..n].join(".");
            let exact = n == p.path.len();
            let key = if n == 0 {
                "policy.name".to_string()
            } else if exact {
                format!("policy.{kind}.{prefix}")
            } else {
                format!("policy.keys.{prefix}")
            };
            spans.get(&key).copied()
        })
        .unwrap_or(anchor);
    let code = if p.unknown_key {
        "scn::policy::unknown_param"
    } else {
        "scn::policy::invalid_param"
    };
    let label = if p.unknown_key {
        "not a parameter of this policy"
    } else {
        "not a valid value here"
    };
    let what = if p.path.is_empty() {
        p.message.clone()
    } else {
        format!("policy parameter `{}`: {}", p.dotted(), p.message)
    };
    let mut d = Diag::error(code, span, what).label(label);
    let help = if p.unknown_key && (!p.expected.is_empty() || p.help.is_none()) {
        let last = p.path.last().map(String::as_str).unwrap_or_default();
        let expected: Vec<&str> = p.expected.iter().map(String::as_str).collect();
        Some(crate::suggest::did_you_mean(
            last,
            &expected,
            "parameters here",
        ))
    } else {
        p.help.clone()
    };
    if let Some(h) = help {
        d = d.help(h);
    }
    d
}

/// Where scenario-wide problems are shown: the first statement of the main file.
fn anchor(ctx: &Ctx) -> Span {
    ctx.ws
        .units
        .first()
        .and_then(|u| u.ast.as_ref())
        .and_then(|f| f.stmts.first())
        .map(|s| match &s.kind {
            crate::ast::StmtKind::Block { kind, label, .. } => label
                .as_ref()
                .map(|l| kind.span.to(l.span))
                .unwrap_or(kind.span),
            _ => s.span,
        })
        .unwrap_or_default()
}
