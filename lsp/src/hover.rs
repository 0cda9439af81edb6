//! Hover: what the name under the cursor means, from the tables the checker uses (the
//! dsl's block tables, its units, the policy registry, the aircraft presets) and the labels
//! the document and its imports define.

use crate::documents::Documents;
use crate::position::LineIndex;
use crate::syntax::{self, Role};
use crate::vocabulary;
use lsp_types::{Hover, HoverContents, MarkupContent, MarkupKind, Position, Url};
use safegpt_dsl::schema::{self, BlockDoc, Form, KeyDoc};
use safegpt_dsl::units;

/// The hover text at `position` of the document `uri` with text `text`.
pub(crate) fn hover(docs: &Documents, uri: &Url, text: &str, position: Position) -> Option<Hover> {
    let index = LineIndex::new(text);
    let offset = index.offset(position);
    let cx = syntax::context(text, offset);
    let token = cx.token?;
    let markdown = match &cx.role {
        Role::Head => head_doc(&cx.blocks, cx.word)?,
        Role::Label => {
            let kind = head_of(text, token.start)?;
            let block = schema::at_path(cx.blocks.iter().map(String::as_str));
            let entry = block.and_then(|b| b.any(&kind));
            let what = vocabulary::label_kind_text(&kind);
            match entry {
                Some(e) => format!("**{what} `{}`**\n\n{}", cx.word, entry_doc(block?, e)),
                None => format!("**{what} `{}`**", cx.word),
            }
        }
        Role::Unit { .. } => schema::unit_doc(cx.word)?,
        Role::Value { key } => value_doc(docs, uri, text, key, cx.word)?,
        Role::Import => {
            let imp = syntax::imports(text)
                .into_iter()
                .find(|i| i.start == token.start)?;
            let target = crate::documents::import_target(uri, &imp.path)?;
            format!("imports `{}`", target.display())
        }
        Role::Require if safegpt_dsl::CHECKS.contains(&cx.word) => format!(
            "**built-in check `{}`**: checked by `require {}` (`docs/scn.md`, \"Requirements\")",
            cx.word, cx.word
        ),
        Role::Require | Role::Other => value_doc(docs, uri, text, "", cx.word)?,
    };
    Some(Hover {
        contents: HoverContents::Markup(MarkupContent {
            kind: MarkupKind::Markdown,
            value: markdown,
        }),
        range: Some(index.range(token.start, token.end)),
    })
}

/// The first word of the statement the byte `at` is in.
fn head_of(text: &str, at: usize) -> Option<String> {
    let line_start = text[..at].rfind(['\n', ';', '{']).map_or(0, |i| i + 1);
    let t = syntax::tokens(&text[line_start..at]).into_iter().next()?;
    Some(text[line_start + t.start..line_start + t.end].to_string())
}

/// The doc of a statement's first word inside the blocks `blocks`.
pub(crate) fn head_doc(blocks: &[String], word: &str) -> Option<String> {
    if blocks.is_empty() {
        if let Some((_, help)) = vocabulary::KEYWORDS.iter().find(|(k, _)| *k == word) {
            return Some(format!("**keyword `{word}`**\n\n{help}"));
        }
    }
    if blocks.first().is_some_and(|b| b == "policy")
        && !(blocks.len() == 1 && schema::POLICY.any(word).is_some())
    {
        return Some(policy_param_doc(&blocks[1..], word));
    }
    let block = schema::at_path(blocks.iter().map(String::as_str))?;
    block.any(word).map(|e| entry_doc(block, e))
}

/// The hover text of a policy parameter: its meaning, values and default
/// (`policies::param_docs`), and which registered policies take it, asked of the registry's
/// check.
fn policy_param_doc(outer: &[String], word: &str) -> String {
    let mut path: Vec<&str> = outer.iter().map(String::as_str).collect();
    path.push(word);
    let takers = vocabulary::policies_taking(&path);
    let dotted = path.join(".");
    if takers.is_empty() {
        return format!("**`{dotted}`**: {NOT_A_PARAMETER}");
    }
    let names: Vec<String> = takers.iter().map(|t| format!("`{t}`")).collect();
    match safegpt_policies::param_docs::param_doc(&dotted) {
        Some(d) => format!(
            "**policy parameter `{dotted}`**: {}\n\nvalues: {}\n\ndefault: {}\n\ntaken by {}",
            d.meaning,
            d.values,
            d.default,
            names.join(", ")
        ),
        None => format!(
            "**policy parameter `{dotted}`**, taken by {}; its type and range are checked against the chosen policy (the policy tables of `docs/scn.md`)",
            names.join(", ")
        ),
    }
}

/// What the hover says of a key inside `policy { }` that no registered policy takes.
pub(crate) const NOT_A_PARAMETER: &str = "not a parameter of any registered policy";

/// The hover text of one documented entry: its form, meaning, unit, valid values and default;
/// a nested block also shows what it holds.
pub(crate) fn entry_doc(block: &BlockDoc, e: &KeyDoc) -> String {
    let place = if block.kind.is_empty() {
        "at the top level".to_string()
    } else {
        format!("in `{}`", block.kind)
    };
    let mut s = format!(
        "**`{}`** {place}: `{}`\n\n{}",
        e.name,
        e.form.template(e.name),
        e.meaning
    );
    if let Some(d) = e.dim {
        s.push_str(&format!(
            "\n\n- unit: {} ({})",
            units::dim_name(d),
            units::symbols_for(d)
        ));
    }
    if !e.range.is_empty() {
        s.push_str(&format!("\n- valid: {}", e.range));
    }
    if !e.default.is_empty() {
        s.push_str(&format!("\n- default: {}", e.default));
    }
    if e.form == Form::Block {
        if let Some(child) = block.child(e.name) {
            let names: Vec<String> = child
                .entries
                .iter()
                .map(|c| format!("`{}`", c.name))
                .collect();
            s.push_str(&format!(
                "\n\n{}\n\nholds {}",
                child.meaning,
                names.join(", ")
            ));
        }
    }
    s
}

/// The doc of a name written as (part of) a value.
fn value_doc(docs: &Documents, uri: &Url, text: &str, key: &str, word: &str) -> Option<String> {
    if let Some(p) = vocabulary::policy(word) {
        return Some(vocabulary::policy_doc(p));
    }
    if let Some(d) = vocabulary::preset_doc(word) {
        return Some(d);
    }
    let files = docs.closure(uri, text);
    if let Some(d) = vocabulary::defined(&files)
        .into_iter()
        .find(|d| d.label.name == word)
    {
        let line = LineIndex::new(&d.file.text).position(d.label.start).line + 1;
        let file = d
            .file
            .path
            .as_ref()
            .and_then(|p| p.file_name())
            .map_or_else(
                || d.file.uri.to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
        return Some(format!(
            "**{} `{word}`**, defined in `{file}` line {line}",
            vocabulary::label_kind_text(&d.label.kind)
        ));
    }
    if vocabulary::symbols(key).contains(&word) {
        return Some(format!("`{word}`: a value of `{key}`"));
    }
    None
}
