//! An episode of a shipped scenario as an insta snapshot: any change in behaviour is a diff.

use safegpt_lab::run::episode_snapshot;
use safegpt_policies::PolicyContext;

#[test]
fn paper_episode_snapshot() {
    let scenario = safegpt_dsl::load_file("scenarios/paper.scn".as_ref(), &[])
        .unwrap()
        .scenario;
    let text = episode_snapshot(&scenario, &PolicyContext::default()).unwrap();
    insta::assert_snapshot!(text);
}

#[test]
fn this_file_is_the_example_in_the_docs() {
    let docs = std::fs::read_to_string("docs/snapshots.md").unwrap();
    let block = docs
        .split("```rust\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .unwrap();
    let this = std::fs::read_to_string("tests/it/user_snapshot_example.rs").unwrap();
    assert!(
        this.starts_with(block),
        "docs/snapshots.md and this test differ"
    );
}
