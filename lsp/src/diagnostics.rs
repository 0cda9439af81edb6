//! The diagnostics of the open documents: each one loaded the way `safegpt check` loads a file
//! (`safegpt_lab::load`, with the registry's policy-parameter check), from the editor's
//! unsaved text, with the same codes, spans, messages and help.
//!
//! A problem in an imported file is published for that file's URI, and also on the `import`
//! statement of the open document through which the file is reached.

use crate::documents::{Documents, import_target};
use crate::position::LineIndex;
use crate::syntax;
use lsp_types::{Diagnostic, DiagnosticSeverity, NumberOrString, Range, Url};
use safegpt_dsl::{Problem, Severity};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A diagnostic's `source`: the language's name (the program's, `safegpt`, is kept out of
/// library code by the registry's test of policy names).
pub(crate) const SOURCE: &str = "scn";

/// Every diagnostic of every open document, by the URI it is shown in (the open documents'
/// own, and the files they import). Open documents without problems map to an empty list.
pub(crate) fn collect(docs: &Documents) -> BTreeMap<Url, Vec<Diagnostic>> {
    let mut out: BTreeMap<Url, Vec<Diagnostic>> = BTreeMap::new();
    let overlay = docs.overlay();
    for uri in docs.uris() {
        let Some(text) = docs.get(&uri) else { continue };
        out.entry(uri.clone()).or_default();
        for (target, d) in check(docs, &uri, text, &overlay) {
            let list = out.entry(target).or_default();
            if !list.contains(&d) {
                list.push(d);
            }
        }
    }
    out
}

/// The diagnostics of one document, each with the URI it belongs to.
fn check(
    docs: &Documents,
    uri: &Url,
    text: &str,
    overlay: &safegpt_dsl::Overlay,
) -> Vec<(Url, Diagnostic)> {
    let path = uri
        .to_file_path()
        .unwrap_or_else(|_| PathBuf::from(uri.path()));
    let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        safegpt_lab::load::load_scenario_text(&path, text, overlay)
    }));
    let problems = match loaded {
        Ok(Ok(_)) => return Vec::new(),
        Ok(Err(d)) => d.problems().to_vec(),
        Err(_) => {
            return vec![(
                uri.clone(),
                Diagnostic {
                    range: Range::default(),
                    severity: Some(DiagnosticSeverity::ERROR),
                    source: Some(SOURCE.into()),
                    message: "internal error while checking this file (please report it)".into(),
                    ..Default::default()
                },
            )];
        }
    };
    let main = path.to_string_lossy().into_owned();
    let mut out = Vec::new();
    for p in &problems {
        let d = diagnostic(p);
        match p.file.as_deref() {
            None => out.push((uri.clone(), d)),
            Some(f) if f == main => out.push((uri.clone(), d)),
            Some(f) => {
                if let Ok(other) = Url::from_file_path(f) {
                    out.push((other, d.clone()));
                }
                if let Some(range) = import_reaching(docs, uri, text, Path::new(f)) {
                    let shown = Path::new(f)
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_else(|| f.to_string());
                    out.push((
                        uri.clone(),
                        Diagnostic {
                            range,
                            message: format!(
                                "in the imported file `{shown}` (line {}): {}",
                                p.line, d.message
                            ),
                            ..d
                        },
                    ));
                }
            }
        }
    }
    out
}

/// The LSP form of a problem: same code, range (in its own file) and message, the help
/// on a line of its own.
pub(crate) fn diagnostic(p: &Problem) -> Diagnostic {
    let range = match (p.byte_range(), p.source_text()) {
        (Some(bytes), Some(text)) => LineIndex::new(text).range(bytes.start, bytes.end),
        _ => Range::default(),
    };
    let mut message = p.message.clone();
    if !p.label.is_empty() {
        message.push_str(&format!(" ({})", p.label));
    }
    if let Some(h) = &p.help {
        message.push_str(&format!("\nhelp: {h}"));
    }
    Diagnostic {
        range,
        severity: Some(match p.severity {
            Severity::Error => DiagnosticSeverity::ERROR,
            Severity::Warning => DiagnosticSeverity::WARNING,
        }),
        code: Some(NumberOrString::String(p.code.to_string())),
        source: Some(SOURCE.into()),
        message,
        ..Default::default()
    }
}

/// The range of the `import` statement of `text` through which `file` is reached (directly
/// or through further imports).
fn import_reaching(docs: &Documents, uri: &Url, text: &str, file: &Path) -> Option<Range> {
    let want = std::fs::canonicalize(file).ok()?;
    let index = LineIndex::new(text);
    for imp in syntax::imports(text) {
        let Some(target) = import_target(uri, &imp.path) else {
            continue;
        };
        let Ok(first) = Url::from_file_path(&target) else {
            continue;
        };
        let Some(first_text) = docs.read(&target) else {
            continue;
        };
        let reached: BTreeSet<PathBuf> = docs
            .closure(&first, &first_text)
            .iter()
            .filter_map(|f| f.path.as_ref().and_then(|p| std::fs::canonicalize(p).ok()))
            .collect();
        if reached.contains(&want) {
            return Some(index.range(imp.start, imp.end));
        }
    }
    None
}
