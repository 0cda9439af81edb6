//! The invariants of `docs/architecture.md` that can be checked by reading the tree: which
//! crate may depend on which library, which crates touch files or the clock, and where floats
//! become ticks, and what crosses the `Policy` trait. Each test names the invariant it keeps.

use crate::common::{ok, root};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The workspace's packages: (folder, package name).
const CRATES: &[(&str, &str)] = &[
    ("engine", "safegpt-engine"),
    ("dsl", "safegpt-dsl"),
    ("llm", "safegpt-llm"),
    ("shield", "safegpt-shield"),
    ("policies", "safegpt-policies"),
    ("lab", "safegpt-lab"),
    ("lsp", "safegpt-lsp"),
    ("python", "safegpt-python"),
    ("", "safegpt"),
];

/// The normal (not dev, not build) dependencies a crate's manifest names.
fn normal_dependencies(folder: &str) -> BTreeSet<String> {
    let path = root().join(folder).join("Cargo.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let manifest: toml::Table = text.parse().unwrap();
    manifest
        .get("dependencies")
        .and_then(|d| d.as_table())
        .map(|d| d.keys().cloned().collect())
        .unwrap_or_default()
}

/// "The only crate with …": each library is a normal dependency of exactly these crates.
#[test]
fn each_library_is_held_by_the_crates_the_table_names() {
    let owners: &[(&str, &[&str])] = &[
        ("pest", &["safegpt-dsl"]),
        ("pest_derive", &["safegpt-dsl"]),
        ("ureq", &["safegpt-llm"]),
        ("minijinja", &["safegpt-llm"]),
        ("clap", &["safegpt"]),
        ("miette", &["safegpt-dsl", "safegpt"]),
        ("pyo3", &["safegpt-python"]),
        ("plotters", &["safegpt-lab"]),
        ("linfa", &["safegpt-lab"]),
        ("lsp-server", &["safegpt-lsp"]),
        ("lsp-types", &["safegpt-lsp"]),
    ];
    for (library, expected) in owners {
        let held: Vec<&str> = CRATES
            .iter()
            .filter(|(folder, _)| normal_dependencies(folder).contains(*library))
            .map(|(_, name)| *name)
            .collect();
        assert_eq!(
            &held, expected,
            "`{library}` is a dependency of {held:?}; docs/architecture.md says {expected:?}"
        );
    }
}

/// Every `.rs` file under `dir`, sorted.
fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// The lines of a source file before its unit tests, with comment lines left out.
fn code_lines(path: &Path) -> Vec<(usize, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    let code = text
        .split("\n#[cfg(test)]")
        .next()
        .unwrap_or(&text)
        .to_string();
    code.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with("//"))
        .map(|(i, l)| (i + 1, l.to_string()))
        .collect()
}

/// Lines of `crate_dir/src` that contain any of `needles`.
fn lines_naming(crate_dir: &str, needles: &[&str]) -> Vec<String> {
    let mut hits = Vec::new();
    for path in sources(&root().join(crate_dir).join("src")) {
        for (n, line) in code_lines(&path) {
            if needles.iter().any(|needle| line.contains(needle)) {
                let rel = path.strip_prefix(root()).unwrap().display().to_string();
                hits.push(format!("{rel}:{n}: {}", line.trim()));
            }
        }
    }
    hits
}

/// "The engine never sees … file paths", "the shield: no IO, no clock"; the engine reads the
/// wall clock only in `routing` (a solver's optional time budget and its reported solve time).
#[test]
fn the_engine_and_the_shield_touch_no_files_network_or_clock() {
    let io = [
        "std::fs",
        "fs::read",
        "fs::write",
        "File::",
        "std::net",
        "std::env::var",
        "SystemTime",
    ];
    for krate in ["engine", "shield"] {
        let hits = lines_naming(krate, &io);
        assert!(hits.is_empty(), "{krate} does IO:\n{}", hits.join("\n"));
    }
    assert_eq!(lines_naming("shield", &["Instant"]), Vec::<String>::new());
    let clock: Vec<String> = lines_naming("engine", &["Instant::now"])
        .into_iter()
        .filter(|hit| !hit.starts_with("engine/src/routing"))
        .collect();
    assert!(
        clock.is_empty(),
        "the engine reads the clock:\n{}",
        clock.join("\n")
    );
}

/// "Floats become ticks in one module": outside `engine/src/time.rs` nothing builds a
/// `SimDuration` or `SimTime` from a cast.
#[test]
fn floats_become_ticks_only_in_the_time_module() {
    let mut hits = Vec::new();
    for path in sources(&root().join("engine/src")) {
        if path.ends_with("time.rs") {
            continue;
        }
        for (n, line) in code_lines(&path) {
            let builds = line.contains("SimDuration(") || line.contains("SimTime(");
            if builds && line.contains(" as u64") {
                hits.push(format!("{}:{n}: {}", path.display(), line.trim()));
            }
        }
    }
    assert!(
        hits.is_empty(),
        "ticks made outside engine/src/time.rs (add a rule there):\n{}",
        hits.join("\n")
    );
}

/// "What crosses the `Policy` trait is typed": the trait's file names no JSON value, so a
/// policy's notes and statistics reach the engine as `PolicyData` and its failure as
/// `PolicyFailure`, and become JSON only where the engine writes them.
#[test]
fn no_json_value_crosses_the_policy_trait() {
    let path = root().join("engine/src/policy.rs");
    let hits: Vec<String> = code_lines(&path)
        .into_iter()
        .filter(|(_, line)| line.contains("serde_json") || line.contains("Value"))
        .map(|(n, line)| format!("engine/src/policy.rs:{n}: {}", line.trim()))
        .collect();
    assert!(
        hits.is_empty(),
        "JSON at the policy boundary (use `PolicyData`):\n{}",
        hits.join("\n")
    );
}

/// The packages `cargo tree` lists for `package`'s normal build, by name.
fn built_packages(package: &str) -> BTreeSet<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .current_dir(root())
        .args([
            "tree",
            "--offline",
            "-e",
            "normal",
            "--prefix",
            "none",
            "-p",
            package,
        ])
        .output()
        .unwrap();
    ok(&out)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_string)
        .collect()
}

/// "Plotting and calibration are lab features the CLI turns on": the Python extension builds
/// neither plotters nor linfa, and the CLI builds both.
#[test]
fn the_python_extension_builds_no_plotting_or_calibration() {
    let heavy = ["plotters", "png", "linfa", "linfa-logistic"];
    let python = built_packages("safegpt-python");
    let found: Vec<&str> = heavy.into_iter().filter(|p| python.contains(*p)).collect();
    assert!(found.is_empty(), "the Python extension builds {found:?}");
    let cli = built_packages("safegpt");
    assert!(heavy.iter().all(|p| cli.contains(*p)), "{cli:?}");
}

/// "Remove what is unused, move test-only crates to dev-dependencies": every normal
/// dependency of a crate is named by the code of its library or binary (before the unit
/// tests), as a path (`name::`) or in a `use`.
#[test]
fn every_normal_dependency_is_used_outside_the_tests() {
    let mut unused = Vec::new();
    for (folder, package) in CRATES {
        let code: String = sources(&root().join(folder).join("src"))
            .iter()
            .flat_map(|p| code_lines(p).into_iter().map(|(_, line)| line))
            .collect::<Vec<_>>()
            .join("\n");
        for dep in normal_dependencies(folder) {
            let ident = dep.replace('-', "_");
            if !code.contains(&format!("{ident}::")) && !code.contains(&format!("use {ident}")) {
                unused.push(format!("{package}: {dep}"));
            }
        }
    }
    assert!(
        unused.is_empty(),
        "dependencies no library or binary code names (move them to [dev-dependencies] or drop them):\n{}",
        unused.join("\n")
    );
}
