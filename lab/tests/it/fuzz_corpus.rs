//! The fuzz corpora on stable Rust: every file under `fuzz/corpus/<target>/` (the seeds and
//! the inputs the fuzzers kept) and `fuzz/regressions/<target>/` (every crash the fuzzers
//! found, fixed since) goes through the same entry points as the cargo-fuzz targets
//! (`safegpt_lab::fuzzing`), so a fixed crash cannot come back unnoticed. See
//! `docs/reliability.md` for running the fuzzers themselves.

use std::path::{Path, PathBuf};

fn files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.file_name().is_none_or(|n| n != ".gitkeep"))
        .collect();
    out.sort();
    out
}

fn replay(kind: &str, min_files: usize) {
    let root = safegpt_test_support::repo_path("fuzz");
    let mut total = 0;
    for (name, target) in safegpt_lab::fuzzing::TARGETS {
        let inputs = files(&root.join(kind).join(name));
        assert!(
            inputs.len() >= min_files,
            "fuzz/{kind}/{name} holds {} files, expected at least {min_files}",
            inputs.len()
        );
        for path in inputs {
            let data = std::fs::read(&path).unwrap();
            let outcome = std::panic::catch_unwind(|| target(&data));
            assert!(
                outcome.is_ok(),
                "{name} panics on {} (run `cargo +nightly fuzz run {name} {}` to debug)",
                path.display(),
                path.display()
            );
            total += 1;
        }
    }
    assert!(total >= min_files);
}

#[test]
fn every_corpus_input_is_handled() {
    replay("corpus", 5);
}

#[test]
fn every_regression_stays_fixed() {
    replay("regressions", 0);
}

#[test]
fn the_fuzz_targets_and_the_corpus_folders_agree() {
    let root = safegpt_test_support::repo_path("fuzz");
    for (name, _) in safegpt_lab::fuzzing::TARGETS {
        let target = root.join("fuzz_targets").join(format!("{name}.rs"));
        let text = std::fs::read_to_string(&target)
            .unwrap_or_else(|e| panic!("{}: {e}", target.display()));
        assert!(
            text.contains(&format!("safegpt_lab::fuzzing::{name}(")),
            "{} does not call safegpt_lab::fuzzing::{name}",
            target.display()
        );
        let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
        assert!(
            manifest.contains(&format!("name = \"{name}\"")),
            "fuzz/Cargo.toml lacks {name}"
        );
    }
}
