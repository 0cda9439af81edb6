//! The editors' TextMate grammar (`editors/scn.tmLanguage.json`) against the language: valid
//! JSON with the expected scopes, the grammar's keywords, and the dsl's block names.

use safegpt_dsl::schema::{BLOCKS, Form};
use serde_json::Value;
use std::collections::BTreeSet;

fn grammar() -> Value {
    let path = safegpt_test_support::repo_path("editors/scn.tmLanguage.json");
    let text = std::fs::read_to_string(&path).unwrap();
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The words between `\\b(` and `)\\b` of a rule's `match`.
fn alternatives(rule: &Value) -> BTreeSet<String> {
    let m = rule["match"]
        .as_str()
        .unwrap_or_else(|| panic!("no match in {rule}"));
    let start = m.find("\\b(").expect("a group of words") + 3;
    let end = start + m[start..].find(")\\b").expect("closed");
    m[start..end].split('|').map(str::to_string).collect()
}

#[test]
fn the_grammar_is_json_with_the_expected_scopes() {
    let g = grammar();
    assert_eq!(g["scopeName"], "source.scn");
    let text = g.to_string();
    for scope in [
        "comment.line.number-sign.scn",
        "string.quoted.double.scn",
        "constant.character.escape.scn",
        "keyword.control.scn",
        "constant.numeric.scn",
        "keyword.other.unit.scn",
        "entity.name.type.block.scn",
        "entity.name.label.scn",
        "entity.name.function.call.scn",
    ] {
        assert!(text.contains(scope), "no scope `{scope}`");
    }
    // Every included rule exists.
    let repo = g["repository"].as_object().unwrap();
    for p in g["patterns"].as_array().unwrap() {
        let name = p["include"].as_str().unwrap().trim_start_matches('#');
        assert!(
            repo.contains_key(name),
            "`{name}` is included but not defined"
        );
    }
}

#[test]
fn its_keywords_are_the_grammar_s_keywords() {
    // `kw_NAME = @{ "word" ~ !ident_char }` in scn.pest.
    let mut statement = BTreeSet::new();
    let mut horizon = BTreeSet::new();
    for line in safegpt_dsl::GRAMMAR.lines() {
        let Some(rest) = line.trim().strip_prefix("kw_") else {
            continue;
        };
        let word = rest
            .split('"')
            .nth(1)
            .expect("a quoted keyword")
            .to_string();
        if ["steps", "of", "in"].contains(&word.as_str()) {
            horizon.insert(word);
        } else {
            statement.insert(word);
        }
    }
    assert_eq!(statement.len(), 4, "{statement:?}");
    let g = grammar();
    assert_eq!(alternatives(&g["repository"]["keyword"]), statement);
    assert_eq!(alternatives(&g["repository"]["horizon"]), horizon);
}

#[test]
fn its_block_names_are_the_checker_s() {
    let names: BTreeSet<String> = BLOCKS
        .iter()
        .flat_map(|b| b.names(Form::Block))
        .map(str::to_string)
        .collect();
    assert_eq!(alternatives(&grammar()["repository"]["block"]), names);
}
