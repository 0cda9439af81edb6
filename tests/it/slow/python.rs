//! The Python package (`python/`): built from this clone into a fresh virtual environment with
//! `pip install "./python[test]"` (maturin, numpy, gymnasium, pettingzoo and pytest from PyPI),
//! then its pytest suite (`python/tests`: the Gymnasium and PettingZoo checkers, seeding,
//! determinism, the report against `safegpt run`, bad input) runs against the CLI binary of
//! this build. The extension is compiled in the workspace's own target folder and release
//! profile, so after `cargo test --release` only the crates whose features differ are built
//! again. Where `python3` is missing the test prints a skip line and passes;
//! `SAFEGPT_PYTHON_TESTS=0` skips it too.

use std::path::Path;
use std::process::Command;

/// Runs `cmd`, printing its output; panics with it when the command fails.
fn run(what: &str, cmd: &mut Command) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("== {what}\n{text}");
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{text}",
        out.status
    );
}

#[test]
fn the_python_package_installs_from_the_clone_and_its_tests_pass() {
    if std::env::var("SAFEGPT_PYTHON_TESTS").as_deref() == Ok("0") {
        println!("skipped: SAFEGPT_PYTHON_TESTS=0");
        return;
    }
    let python = std::env::var("SAFEGPT_PYTHON").unwrap_or_else(|_| "python3".to_string());
    if Command::new(&python).arg("--version").output().is_err() {
        println!("skipped: `{python}` not found, the Python package was not tested");
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("python-venv");
    let _ = std::fs::remove_dir_all(&venv);
    run(
        "python3 -m venv",
        Command::new(&python).arg("-m").arg("venv").arg(&venv),
    );
    let bin = venv.join("bin");
    // maturin builds the extension with cargo's release profile; pointed at this workspace's
    // target folder it reuses the crates `cargo test --release` (or `cargo build --release`)
    // already compiled instead of building all of them again in a temporary folder.
    let target = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .expect("CARGO_TARGET_TMPDIR is target/tmp")
        .to_path_buf();
    run(
        "pip install ./python[test]",
        Command::new(bin.join("pip"))
            .args(["install", "--quiet", "./python[test]"])
            .env("CARGO_TARGET_DIR", &target)
            .current_dir(root),
    );
    run(
        "pytest python/tests",
        Command::new(bin.join("python"))
            .args(["-m", "pytest", "-q", "python/tests"])
            .env("SAFEGPT_BIN", env!("CARGO_BIN_EXE_safegpt"))
            .current_dir(root),
    );
}
