//! Helpers shared by every integration-test binary of the workspace (each crate's
//! `tests/it/main.rs` and the root's): the repository's root, temporary folders, property-test
//! sizes, and a scripted fake LLM server on loopback. It depends on no SafeGPT crate, so any
//! crate can take it as a dev-dependency without changing what its library is built with.

pub mod fake_llm;
pub mod fault_server;
pub mod http;

use std::path::{Path, PathBuf};

/// The repository's root folder (where `scenarios/`, `golden/` and `tests/data/` are).
pub fn repo_root() -> &'static Path {
    // This crate is `tests/support/` below the root.
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// `path` below the repository's root.
pub fn repo_path(path: impl AsRef<Path>) -> PathBuf {
    repo_root().join(path)
}

/// Cases per property test unless the `PROPTEST_CASES` variable says otherwise.
pub fn proptest_cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A path called `name` for the running test in the system's temporary folder, with nothing
/// there yet: `safegpt-test-PID/N/name`, where N counts the calls of this process, so tests of
/// one binary running side by side never share a folder even when they pick the same `name`
/// (and paths stay short enough for error messages to fit on a line).
pub fn fresh_path(name: &str) -> PathBuf {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let p = std::env::temp_dir()
        .join(format!("safegpt-test-{}", std::process::id()))
        .join(n.to_string())
        .join(name);
    let _ = std::fs::remove_dir_all(&p);
    if let Some(parent) = p.parent() {
        let _ = std::fs::create_dir_all(parent);
    }
    p
}

/// An empty folder for the test called `name` (see [`fresh_path`]).
pub fn temp_dir(name: &str) -> PathBuf {
    let p = fresh_path(name);
    std::fs::create_dir_all(&p).unwrap_or_else(|e| panic!("cannot create {}: {e}", p.display()));
    p
}
