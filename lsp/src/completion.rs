//! Completion: the keys and blocks of the enclosing block (from the dsl's block tables),
//! keywords at the top level, units after a number, and for values the policy names, the
//! aircraft presets, the symbols a key takes and the labels of the document and its imports.

use crate::documents::Documents;
use crate::hover;
use crate::position::LineIndex;
use crate::syntax::{self, Role};
use crate::vocabulary;
use lsp_types::{
    CompletionItem, CompletionItemKind, Documentation, MarkupContent, MarkupKind, Position, Url,
};
use safegpt_dsl::schema::{self, Form};
use safegpt_dsl::units;

/// The completions at `position` of the document `uri` with text `text`, in a stable order.
pub(crate) fn complete(
    docs: &Documents,
    uri: &Url,
    text: &str,
    position: Position,
) -> Vec<CompletionItem> {
    let offset = LineIndex::new(text).offset(position);
    let cx = syntax::context(text, offset);
    let mut items = match &cx.role {
        Role::Head => heads(&cx.blocks),
        Role::Unit { key } => unit_items(&cx.blocks, key),
        Role::Value { key } => value_items(docs, uri, text, &cx.blocks, key),
        Role::Require => safegpt_dsl::CHECKS
            .iter()
            .map(|c| CompletionItem {
                label: c.to_string(),
                kind: Some(CompletionItemKind::FUNCTION),
                detail: Some("built-in check".into()),
                ..Default::default()
            })
            .collect(),
        Role::Label | Role::Import | Role::Other => Vec::new(),
    };
    // What was typed of the word before the cursor.
    let typed = cx
        .token
        .and_then(|t| cx.word.get(..offset.saturating_sub(t.start)))
        .unwrap_or("");
    if !typed.is_empty() {
        items.retain(|i| i.label.starts_with(typed) || i.label.contains(typed));
    }
    let mut seen = std::collections::BTreeSet::new();
    items.retain(|i| seen.insert(i.label.clone()));
    items
}

fn markdown(text: String) -> Option<Documentation> {
    Some(Documentation::MarkupContent(MarkupContent {
        kind: MarkupKind::Markdown,
        value: text,
    }))
}

/// Statement heads: the enclosing block's entries (and the keywords at the top level).
fn heads(blocks: &[String]) -> Vec<CompletionItem> {
    let mut out = Vec::new();
    if blocks.first().is_some_and(|b| b == "policy") && blocks.len() > 1 {
        let path: Vec<&str> = blocks[1..].iter().map(String::as_str).collect();
        return parameter_items(&path);
    }
    let Some(block) = schema::at_path(blocks.iter().map(String::as_str)) else {
        return out;
    };
    for e in block.entries {
        out.push(CompletionItem {
            label: e.name.to_string(),
            kind: Some(match e.form {
                Form::Key => CompletionItemKind::PROPERTY,
                Form::Block => CompletionItemKind::MODULE,
                Form::Definition => CompletionItemKind::CLASS,
            }),
            detail: Some(e.form.template(e.name)),
            documentation: markdown(hover::entry_doc(block, e)),
            ..Default::default()
        });
    }
    if block.kind == "policy" {
        out.extend(parameter_items(&[]));
    }
    if blocks.is_empty() {
        for (k, help) in vocabulary::KEYWORDS {
            out.push(CompletionItem {
                label: k.to_string(),
                kind: Some(CompletionItemKind::KEYWORD),
                documentation: markdown(help.to_string()),
                ..Default::default()
            });
        }
    }
    out
}

/// The policy parameters some registered policy takes at `path` inside `policy { }`.
fn parameter_items(path: &[&str]) -> Vec<CompletionItem> {
    vocabulary::parameter_names(path)
        .into_iter()
        .map(|name| CompletionItem {
            label: name,
            kind: Some(CompletionItemKind::PROPERTY),
            detail: Some("policy parameter".into()),
            ..Default::default()
        })
        .collect()
}

/// Units after a number: those of the key's dimension when the table gives one, else all.
fn unit_items(blocks: &[String], key: &str) -> Vec<CompletionItem> {
    let dim = schema::at_path(blocks.iter().map(String::as_str))
        .and_then(|b| b.entry(key, Form::Key))
        .and_then(|e| e.dim);
    units::UNITS
        .iter()
        .filter(|u| dim.is_none_or(|d| u.dim == d))
        .map(|u| CompletionItem {
            label: u.symbol.to_string(),
            kind: Some(CompletionItemKind::UNIT),
            detail: Some(units::dim_name(u.dim).to_string()),
            documentation: schema::unit_doc(u.symbol).and_then(markdown),
            ..Default::default()
        })
        .collect()
}

/// Names a value of `key` may be.
fn value_items(
    docs: &Documents,
    uri: &Url,
    text: &str,
    blocks: &[String],
    key: &str,
) -> Vec<CompletionItem> {
    let mut out = Vec::new();
    let inner = blocks.last().map(String::as_str).unwrap_or("");
    if key == "name" && inner == "policy" {
        for p in safegpt_policies::registry::POLICIES {
            out.push(CompletionItem {
                label: p.name.to_string(),
                kind: Some(CompletionItemKind::ENUM_MEMBER),
                detail: Some(p.summary.to_string()),
                documentation: markdown(vocabulary::policy_doc(p)),
                ..Default::default()
            });
        }
        return out;
    }
    let files = docs.closure(uri, text);
    let defined = vocabulary::defined(&files);
    let label_item = |d: &vocabulary::Defined<'_>| CompletionItem {
        label: d.label.name.clone(),
        kind: Some(CompletionItemKind::REFERENCE),
        detail: Some(vocabulary::label_kind_text(&d.label.kind).to_string()),
        ..Default::default()
    };
    let preset_items = || {
        vocabulary::presets().iter().map(|p| CompletionItem {
            label: p.to_string(),
            kind: Some(CompletionItemKind::CONSTANT),
            detail: Some("aircraft preset".into()),
            documentation: vocabulary::preset_doc(p).and_then(markdown),
            ..Default::default()
        })
    };
    match key {
        "preset" => out.extend(preset_items()),
        "aircraft" => {
            out.extend(
                defined
                    .iter()
                    .filter(|d| d.label.kind == "aircraft")
                    .map(label_item),
            );
            out.extend(preset_items());
        }
        _ => {
            out.extend(
                vocabulary::symbols(key)
                    .into_iter()
                    .map(|s| CompletionItem {
                        label: s.to_string(),
                        kind: Some(CompletionItemKind::ENUM_MEMBER),
                        detail: Some(format!("a value of `{key}`")),
                        ..Default::default()
                    }),
            );
            out.extend(
                defined
                    .iter()
                    .filter(|d| {
                        matches!(
                            d.label.kind.as_str(),
                            "sector" | "no_fly" | "customer" | "group" | "generate" | "param"
                        )
                    })
                    .map(label_item),
            );
        }
    }
    out
}
