//! The registry is the one list of policies: the scenario language accepts exactly its names,
//! `docs/scn.md` documents each, its rows are consistent with one another, and no source file
//! outside the places `docs/architecture.md` ("Adding a policy") lists names a policy.

use safegpt_engine::scenario::PolicySpec;
use safegpt_policies::registry::{Family, POLICIES, built_in_checkpoint, descriptor, names};
use safegpt_policies::{CATALOG, params::ParamFamilies};
use safegpt_test_support::repo_path;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn load_naming(policy: &str) -> Result<safegpt_dsl::Loaded, safegpt_dsl::Diagnostics> {
    let sets = [format!("policy={policy}")];
    let paper = repo_path("scenarios/paper.scn");
    safegpt_dsl::load_file_checked(&paper, &sets, &[], Some(CATALOG), false)
}

#[test]
fn the_scenario_language_accepts_exactly_the_registered_policies() {
    assert_eq!(CATALOG.names, names().as_slice());
    for name in names() {
        let loaded = load_naming(name).unwrap_or_else(|e| panic!("`{name}` refused: {e:?}"));
        assert_eq!(loaded.scenario.policy.name, name);
    }
    let err = load_naming("safe_gpt").expect_err("an unregistered name must be refused");
    let shown = format!("{err:?}");
    assert!(
        shown.contains("safe_gpt") && shown.contains("`safegpt`"),
        "{shown}"
    );
}

#[test]
fn the_default_policy_is_a_registered_baseline() {
    let d = descriptor(PolicySpec::DEFAULT_NAME).expect("the engine's default is registered");
    assert!(
        matches!(d.family, Family::Baseline { .. }),
        "the default must need no LLM and no checkpoint"
    );
}

#[test]
fn every_registered_policy_is_documented() {
    let doc = include_str!("../../../docs/scn.md");
    for p in POLICIES {
        assert!(
            doc.contains(&format!("| `{}` |", p.name)),
            "`{}` has no row in docs/scn.md's policy table",
            p.name
        );
    }
}

#[test]
fn rows_agree_with_themselves() {
    let mut seen = BTreeSet::new();
    for p in POLICIES {
        assert!(seen.insert(p.name), "{} listed twice", p.name);
        let learned = matches!(
            p.params(),
            ParamFamilies::Learned | ParamFamilies::LlmAndLearned
        );
        assert_eq!(
            learned,
            p.learned(),
            "{}: parameters and learned layer",
            p.name
        );
        let llm = matches!(
            p.params(),
            ParamFamilies::Llm | ParamFamilies::LlmAndLearned
        );
        assert_eq!(llm, p.uses_llm(), "{}: parameters and LLM use", p.name);
        assert_eq!(p.seat().is_some(), p.learned(), "{}: seat", p.name);
        assert!(!p.trainable() || p.learned(), "{}: trainable", p.name);
        if p.learned() {
            let c = built_in_checkpoint(p.name).expect("a learned policy ships a checkpoint");
            assert_eq!(c.unwrap().policy, p.name);
        }
    }
    let colours: BTreeSet<_> = POLICIES.iter().map(|p| p.colour).collect();
    assert_eq!(colours.len(), POLICIES.len(), "two policies share a colour");
}

/// Where a policy's name may be written as a string literal in library code, beside the
/// policy's own file: (file, name, why).
const ALLOWED: &[(&str, &str, &str)] = &[
    (
        "engine/src/scenario.rs",
        "greedy",
        "PolicySpec::DEFAULT_NAME, the policy of a scenario without a `policy` line",
    ),
    (
        "src/cli.rs",
        "safegpt",
        "the program's name, which the policy shares",
    ),
    (
        "llm/src/cassette.rs",
        "safegpt",
        "the cassette format's tag (the project's name), which the policy shares",
    ),
];

/// The file that holds each policy's descriptor.
fn own_file(name: &str) -> &'static str {
    match name {
        "gpt_only" => "policies/src/gpt.rs",
        "greedy" => "policies/src/greedy.rs",
        "classical" => "policies/src/classical.rs",
        "planner" => "policies/src/planner.rs",
        "gpt_rules" => "policies/src/gpt_rules.rs",
        "safegpt" => "policies/src/safegpt.rs",
        "rl_only" => "policies/src/rl_only.rs",
        _ => "",
    }
}

/// The string literals of Rust source `text` outside comments, with their 1-based lines.
/// Code after the first `#[cfg(test)]` (the unit tests) is left out.
fn string_literals(text: &str) -> Vec<(usize, String)> {
    let code = text.split("\n#[cfg(test)]").next().unwrap_or(text);
    let bytes = code.as_bytes();
    let (mut i, mut line, mut out) = (0, 1, Vec::new());
    while i < bytes.len() {
        match bytes[i] {
            b'\n' => line += 1,
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'\'' => {
                // A char literal ('x', '\n', '"'); otherwise a lifetime.
                if bytes.get(i + 1) == Some(&b'\\') {
                    i += 2;
                    while i < bytes.len() && bytes[i] != b'\'' {
                        i += 1;
                    }
                } else if bytes.get(i + 2) == Some(&b'\'') {
                    i += 2;
                }
            }
            b'r' if matches!(bytes.get(i + 1), Some(b'#' | b'"'))
                && !bytes[i.saturating_sub(1)].is_ascii_alphanumeric() =>
            {
                let hashes = bytes[i + 1..].iter().take_while(|&&b| b == b'#').count();
                if bytes.get(i + 1 + hashes) == Some(&b'"') {
                    let start = i + 2 + hashes;
                    let close = format!("\"{}", "#".repeat(hashes));
                    let end = code[start..].find(&close).map_or(code.len(), |e| start + e);
                    out.push((line, code[start..end].to_string()));
                    line += code[start..end].matches('\n').count();
                    i = end + close.len();
                    continue;
                }
            }
            b'"' => {
                let (start, at_line) = (i + 1, line);
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' {
                    if bytes[i] == b'\\' {
                        i += 1;
                    }
                    if bytes.get(i) == Some(&b'\n') {
                        line += 1;
                    }
                    i += 1;
                }
                out.push((at_line, code[start..i.min(code.len())].to_string()));
            }
            _ => {}
        }
        i += 1;
    }
    out
}

fn library_sources(root: &Path) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
        entries.sort();
        for path in entries {
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    let mut out = Vec::new();
    for krate in [
        "src", "engine", "dsl", "llm", "shield", "policies", "lab", "lsp", "python",
    ] {
        let dir = if krate == "src" {
            root.join("src")
        } else {
            root.join(krate).join("src")
        };
        walk(&dir, &mut out);
    }
    out
}

/// Every place in library code that writes a policy's name as a whole string literal,
/// outside the policy's own file and [`ALLOWED`].
#[test]
fn no_source_outside_the_registry_names_a_policy() {
    let root = repo_path("");
    let names: BTreeSet<&str> = names().into_iter().collect();
    let mut used: BTreeMap<(&str, &str), usize> = BTreeMap::new();
    let mut stray = Vec::new();
    let sources = library_sources(&root);
    assert!(sources.len() > 50, "found only {} sources", sources.len());
    for path in sources {
        let rel = path
            .strip_prefix(&root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let text = std::fs::read_to_string(&path).unwrap();
        for (line, literal) in string_literals(&text) {
            let Some(&name) = names.get(literal.as_str()) else {
                continue;
            };
            if own_file(name) == rel {
                continue;
            }
            match ALLOWED.iter().find(|(f, n, _)| *f == rel && *n == name) {
                Some((f, n, _)) => *used.entry((f, n)).or_default() += 1,
                None => stray.push(format!("{rel}:{line}: \"{name}\"")),
            }
        }
    }
    assert!(
        stray.is_empty(),
        "policy names outside the registry (read them from `safegpt_policies::registry`, or \
         list the place in ALLOWED and in docs/architecture.md with its reason):\n{}",
        stray.join("\n")
    );
    for (file, name, why) in ALLOWED {
        assert!(
            used.contains_key(&(file, name)),
            "ALLOWED lists {file} \"{name}\" ({why}) but the file no longer names it"
        );
    }
}

#[test]
fn the_literal_scanner_sees_code_and_skips_comments_and_tests() {
    let text = "// \"greedy\" in a comment\nlet a = 'x'; let b = \"rl_only\";\n\
                fn f<'a>() {} let c = r#\"planner\"#;\n#[cfg(test)]\nlet d = \"safegpt\";";
    let found: Vec<_> = string_literals(text)
        .into_iter()
        .map(|(line, s)| format!("{line}:{s}"))
        .collect();
    assert_eq!(found, ["2:rl_only", "3:planner"]);
}
