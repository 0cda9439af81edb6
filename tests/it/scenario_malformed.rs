//! The malformed corpus: every file under `tests/scn/malformed/` fails to load, without a
//! panic, and its rendered diagnostics match `golden/diagnostics/<name>.snap`.

use safegpt_dsl::{Diagnostics, Loaded};
use safegpt_test_support::repo_root;
use std::path::{Path, PathBuf};

/// `rel` loaded from the repository root as every command loads it: with the registry's
/// policy names and parameter check.
fn load_file_in(root: &Path, rel: &Path, sets: &[String]) -> Result<Loaded, Diagnostics> {
    safegpt_dsl::load_file_in_checked(root, rel, sets, safegpt_policies::CATALOG, false)
}

fn corpus() -> Vec<PathBuf> {
    let dir = repo_root().join("tests/scn/malformed");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "scn"))
        .map(|p| p.strip_prefix(repo_root()).unwrap().to_path_buf())
        .collect();
    files.sort();
    files
}

#[test]
fn corpus_is_large_enough() {
    assert!(corpus().len() >= 40, "{}", corpus().len());
}

#[test]
fn every_malformed_file_renders_its_diagnostics() {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("../../golden/diagnostics");
    settings.set_prepend_module_to_snapshot(false);
    settings.set_omit_expression(true);
    let loaded: Vec<PathBuf> = corpus()
        .into_iter()
        .filter(|rel| load_file_in(repo_root(), rel, &[]).is_ok())
        .collect();
    assert!(loaded.is_empty(), "these load without an error: {loaded:?}");
    settings.bind(|| {
        for rel in corpus() {
            let name = rel.file_stem().unwrap().to_string_lossy().into_owned();
            let err = match load_file_in(repo_root(), &rel, &[]) {
                Ok(_) => panic!("{} loaded without an error", rel.display()),
                Err(e) => e,
            };
            assert!(err.has_errors(), "{name}");
            let human = err.render_human();
            assert!(
                !human.contains(&repo_root().display().to_string()),
                "absolute path in {name}"
            );
            for p in err.problems() {
                assert!(p.help.is_some(), "{name}: {} has no help", p.code);
                assert!(p.code.starts_with("scn::"), "{name}");
            }
            insta::assert_snapshot!(name, human);
        }
    });
}

#[test]
fn json_lines_have_every_field() {
    let err = load_file_in(
        repo_root(),
        Path::new("tests/scn/malformed/many_errors.scn"),
        &[],
    )
    .unwrap_err();
    let json = err.to_json();
    let lines: Vec<&str> = json.lines().collect();
    assert!(lines.len() >= 3, "{json}");
    for l in lines {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        for k in [
            "code", "severity", "file", "line", "column", "end", "message", "label", "help",
        ] {
            assert!(v.get(k).is_some(), "{k} missing in {l}");
        }
        assert_eq!(v["file"], "tests/scn/malformed/many_errors.scn");
        assert!(v["line"].as_u64().unwrap() >= 1);
    }
}
