//! `safegpt tsp`: runs the built binary on a TSPLIB instance and on malformed input.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_safegpt"))
}

fn berlin52() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("engine/tests/data/tsplib/berlin52.tsp")
}

fn parse_tour(stdout: &[u8]) -> Vec<usize> {
    String::from_utf8(stdout.to_vec())
        .expect("utf-8")
        .split_whitespace()
        .map(|t| t.parse().expect("a node index"))
        .collect()
}

fn is_permutation(order: &[usize], n: usize) -> bool {
    let mut sorted = order.to_vec();
    sorted.sort_unstable();
    sorted == (0..n).collect::<Vec<_>>()
}

#[test]
fn prints_a_permutation_of_the_nodes() {
    for limit in ["0", "20"] {
        let out = bin()
            .arg("tsp")
            .arg(berlin52())
            .args(["--time-limit", limit])
            .output()
            .expect("run safegpt");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let tour = parse_tour(&out.stdout);
        assert!(is_permutation(&tour, 52), "{tour:?}");
        assert_eq!(tour[0], 0);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("length="), "{stderr}");
    }
}

#[test]
fn malformed_files_fail_with_a_located_message() {
    let dir = std::env::temp_dir().join(format!("safegpt-cli-tsp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.tsp");
    std::fs::write(
        &bad,
        "NAME : bad\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 1 oops\n3 2 2\nEOF\n",
    )
    .unwrap();
    let out = bin().arg("tsp").arg(&bad).output().expect("run safegpt");
    assert!(!out.status.success());
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.is_empty());
    // The report may wrap the message; compare without the frame and line breaks.
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let flat = stderr
        .replace('│', " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(
        flat.contains("line 7: y `oops` is not a finite number"),
        "{stderr}"
    );
    assert!(
        stderr.contains("2 1 oops"),
        "the report quotes the line: {stderr}"
    );

    let missing = dir.join("missing.tsp");
    std::fs::write(
        &missing,
        "NAME : m\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\nEOF\n",
    )
    .unwrap();
    let out = bin()
        .arg("tsp")
        .arg(&missing)
        .output()
        .expect("run safegpt");
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("NODE_COORD_SECTION"));

    let out = bin()
        .arg("tsp")
        .arg(dir.join("absent.tsp"))
        .output()
        .expect("run safegpt");
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
    let _ = std::fs::remove_dir_all(&dir);
}
