//! Hover text for every name the checker accepts, and for every key the shipped scenarios use.

use safegpt_dsl::ast::{Stmt, StmtKind};
use safegpt_dsl::schema::{self, BlockDoc, Form};

/// Every documented block with the path of block kinds that reaches it.
fn tables() -> Vec<(Vec<&'static str>, &'static BlockDoc)> {
    let mut out = vec![(Vec::new(), &schema::TOP)];
    let mut i = 0;
    while i < out.len() {
        let (path, block) = out[i].clone();
        for name in block.names(Form::Block) {
            let child = block
                .child(name)
                .unwrap_or_else(|| panic!("`{name}` has no table"));
            let mut p = path.clone();
            p.push(name);
            out.push((p, child));
        }
        i += 1;
    }
    out
}

#[test]
fn every_accepted_name_has_hover_text() {
    let tables = tables();
    // Every table is reached from the top level, so the checker can read it.
    assert_eq!(tables.len(), schema::BLOCKS.len());
    for (path, block) in &tables {
        for e in block.entries {
            let hover = safegpt_lsp::head_hover(path, e.name)
                .unwrap_or_else(|| panic!("no hover for `{}` in {path:?}", e.name));
            assert!(
                hover.contains(e.meaning) && !e.meaning.trim().is_empty(),
                "`{}`: {hover}",
                e.name
            );
        }
    }
}

#[test]
fn every_key_of_the_shipped_scenarios_has_hover_text() {
    let root = safegpt_test_support::repo_path("scenarios");
    let mut files = Vec::new();
    let mut todo = vec![root];
    while let Some(dir) = todo.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|e| e == "scn") {
                files.push(p);
            }
        }
    }
    files.sort();
    assert!(files.len() > 10, "{files:?}");
    let mut checked = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let tree =
            safegpt_dsl::parse_tree(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        walk(&tree.stmts, &mut Vec::new(), f, &mut checked);
    }
    assert!(checked > 100, "only {checked} keys");
}

fn walk(stmts: &[Stmt], path: &mut Vec<String>, file: &std::path::Path, checked: &mut usize) {
    let owned = path.clone();
    let blocks: Vec<&str> = owned.iter().map(String::as_str).collect();
    for s in stmts {
        let name = match &s.kind {
            StmtKind::Assignment { key, .. } => &key.name,
            StmtKind::Block { kind, .. } | StmtKind::Definition { kind, .. } => &kind.name,
            _ => continue,
        };
        let hover = safegpt_lsp::head_hover(&blocks, name);
        assert!(
            hover.as_ref().is_some_and(|h| !h.trim().is_empty()),
            "{}: `{name}` in {blocks:?} has no hover text",
            file.display()
        );
        // A policy parameter of a shipped scenario is one some registered policy takes.
        assert!(
            !hover.unwrap_or_default().contains("not a parameter of any"),
            "{}: `{name}` in {blocks:?}",
            file.display()
        );
        *checked += 1;
        if let StmtKind::Block { kind, body, .. } = &s.kind {
            path.push(kind.name.clone());
            walk(body, path, file, checked);
            path.pop();
        }
    }
}

#[test]
fn policy_parameters_name_the_policies_that_take_them() {
    let t = safegpt_lsp::head_hover(&["policy"], "temperature").unwrap();
    assert!(t.contains("`gpt_only`") && t.contains("`safegpt`"), "{t}");
    assert!(!t.contains("`greedy`") && !t.contains("`rl_only`"), "{t}");
    let t = safegpt_lsp::head_hover(&["policy", "hallucination"], "battery_unsafe").unwrap();
    assert!(t.contains("`gpt_only`") && !t.contains("`greedy`"), "{t}");
    let t = safegpt_lsp::head_hover(&["policy"], "override_threshold").unwrap();
    assert!(t.contains("`rl_only`") && !t.contains("`gpt_only`"), "{t}");
    let t = safegpt_lsp::head_hover(&["policy"], "temperatur").unwrap();
    assert!(
        t.contains("not a parameter of any registered policy"),
        "{t}"
    );
    // `name` is the dsl's own key.
    let t = safegpt_lsp::head_hover(&["policy"], "name").unwrap();
    assert!(
        t.contains(safegpt_dsl::schema::POLICY.any("name").unwrap().meaning),
        "{t}"
    );
}

/// Every parameter the registry's check accepts inside `policy { }`, nested blocks included,
/// has its meaning, values and default on hover (`policies::param_docs`): a parameter added to
/// a policy's types without an entry there fails here.
#[test]
fn every_policy_parameter_has_its_meaning_on_hover() {
    fn walk(path: &[String], seen: &mut Vec<String>) {
        let at: Vec<&str> = path.iter().map(String::as_str).collect();
        for name in safegpt_lsp::policy_parameter_names(&at) {
            let mut full = at.clone();
            full.push(&name);
            let dotted = full.join(".");
            let doc = safegpt_policies::param_docs::param_doc(&dotted).unwrap_or_else(|| {
                panic!("policy parameter `{dotted}` has no entry in policies::param_docs")
            });
            assert!(
                !doc.meaning.is_empty() && !doc.values.is_empty(),
                "{dotted}"
            );
            let mut blocks = vec!["policy"];
            blocks.extend(at.iter().copied());
            let hover = safegpt_lsp::head_hover(&blocks, &name).unwrap();
            assert!(hover.contains(doc.meaning), "{dotted}: {hover}");
            assert!(hover.contains(doc.default), "{dotted}: {hover}");
            seen.push(dotted);
            let mut child = path.to_vec();
            child.push(name);
            walk(&child, seen);
        }
    }
    let mut seen = Vec::new();
    walk(&[], &mut seen);
    // The walk reached the nested blocks, not only the top level.
    for nested in [
        "global.model",
        "hallucination.no_fly",
        "stand_in.urgency",
        "dispatch.hold",
    ] {
        assert!(
            seen.iter().any(|s| s == nested),
            "{nested} not reached: {seen:?}"
        );
    }
    // Every entry is a parameter some policy takes (no stale documentation).
    for d in safegpt_policies::param_docs::PARAM_DOCS {
        assert!(
            seen.iter().any(|s| s == d.path),
            "`{}` is documented but taken by no policy",
            d.path
        );
    }
}
