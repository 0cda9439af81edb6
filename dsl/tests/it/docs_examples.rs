//! `docs/scn.md` cannot drift: every ```scn block parses (and `# complete` ones load), and
//! every grammar rule, keyword and unit is named in it.

use safegpt_dsl::{GRAMMAR, load_str, parse_tree, units::UNITS};

const DOC: &str = include_str!("../../../docs/scn.md");

fn blocks() -> Vec<String> {
    let mut out = Vec::new();
    let mut cur: Option<String> = None;
    for line in DOC.lines() {
        match &mut cur {
            None if line.trim() == "```scn" => cur = Some(String::new()),
            Some(b) if line.trim() == "```" => {
                out.push(std::mem::take(b));
                cur = None;
            }
            Some(b) => {
                b.push_str(line);
                b.push('\n');
            }
            None => {}
        }
    }
    out
}

#[test]
fn every_example_parses() {
    let bs = blocks();
    assert!(bs.len() >= 14, "{}", bs.len());
    for b in &bs {
        if let Err(d) = parse_tree(b) {
            panic!("example does not parse:\n{b}\n{}", d.render_human());
        }
    }
}

#[test]
fn complete_examples_load() {
    let complete: Vec<String> = blocks()
        .into_iter()
        .filter(|b| b.starts_with("# complete"))
        .collect();
    assert!(!complete.is_empty());
    for b in complete {
        if let Err(d) = load_str("docs.scn", &b, &[]) {
            panic!("example does not load:\n{b}\n{}", d.render_human());
        }
    }
}

#[test]
fn every_rule_keyword_and_unit_is_documented() {
    for line in GRAMMAR.lines() {
        let line = line.trim();
        if line.starts_with("//") || line.is_empty() {
            continue;
        }
        let Some((name, rest)) = line.split_once('=') else {
            continue;
        };
        let name = name.trim();
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            continue;
        }
        assert!(
            DOC.contains(&format!("`{name}`")),
            "grammar rule `{name}` is not in docs/scn.md"
        );
        if let Some(kw) = name.strip_prefix("kw_") {
            assert!(rest.contains(&format!("\"{kw}\"")), "{name}");
            assert!(
                DOC.contains(&format!("`{kw}`")),
                "keyword `{kw}` is not in docs/scn.md"
            );
        }
    }
    for u in UNITS {
        assert!(
            DOC.contains(&format!("`{}`", u.symbol)),
            "unit `{}` is not in docs/scn.md",
            u.symbol
        );
    }
    for p in safegpt_dsl::CHECKS {
        assert!(
            DOC.contains(&format!("`{p}`")),
            "`{p}` is not in docs/scn.md"
        );
    }
}
