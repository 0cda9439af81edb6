//! Policy parameters are checked where they are written: every file under
//! `tests/scn/policy_params/` fails `safegpt check`'s load with located diagnostics, snapshot
//! in `golden/diagnostics/policy_params/`, and the shipped scenarios pass the same check.

use crate::common;
use crate::common::root;

use safegpt_dsl::load_file_in_checked;
use safegpt_policies::CATALOG;
use std::path::{Path, PathBuf};

fn corpus() -> Vec<PathBuf> {
    let dir = root().join("tests/scn/policy_params");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "scn"))
        .map(|p| p.strip_prefix(root()).unwrap().to_path_buf())
        .collect();
    files.sort();
    files
}

#[test]
fn every_policy_parameter_mistake_is_located_and_explained() {
    assert!(corpus().len() >= 5);
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("../../golden/diagnostics/policy_params");
    settings.set_prepend_module_to_snapshot(false);
    settings.set_omit_expression(true);
    settings.bind(|| {
        for rel in corpus() {
            let name = rel.file_stem().unwrap().to_string_lossy().into_owned();
            // Without the check the file is a valid scenario: only the parameters are wrong.
            assert!(
                safegpt_dsl::load_file_in(root(), &rel, &[]).is_ok(),
                "{name} has problems besides its policy parameters"
            );
            let err = load_file_in_checked(root(), &rel, &[], CATALOG, false)
                .expect_err(&format!("{name} loaded without an error"));
            for p in err.problems() {
                assert!(p.code.starts_with("scn::policy::"), "{name}: {}", p.code);
                assert!(p.line > 0 && p.column > 0, "{name}: unplaced");
                assert!(p.help.is_some(), "{name}: no help");
            }
            insta::assert_snapshot!(name, err.render_human());
        }
    });
}

#[test]
fn all_three_typos_are_reported_at_once() {
    let rel = Path::new("tests/scn/policy_params/three_typos.scn");
    let err = load_file_in_checked(root(), rel, &[], CATALOG, false).unwrap_err();
    let lines: Vec<usize> = err.problems().iter().map(|p| p.line).collect();
    assert_eq!(lines, [20, 22, 24]);
    let helps: Vec<&str> = err
        .problems()
        .iter()
        .map(|p| p.help.as_deref().unwrap())
        .collect();
    assert!(helps[0].contains("did you mean `temperature`"));
    assert!(helps[1].contains("did you mean `duplicate_visit`"));
    assert!(helps[2].contains("did you mean `override_threshold`"));
}

#[test]
fn a_set_override_is_located_in_its_own_text() {
    let err = load_file_in_checked(
        root(),
        Path::new("scenarios/paper.scn"),
        &[
            "policy=gpt_rules".into(),
            "policy.hallucination.batery_unsafe=1".into(),
        ],
        CATALOG,
        false,
    )
    .unwrap_err();
    let p = &err.problems()[0];
    assert_eq!(p.code, "scn::policy::unknown_param");
    assert_eq!(p.file.as_deref(), Some("<--set 2>"));
    assert!(p.help.as_deref().unwrap().contains("battery_unsafe"));
}

#[test]
fn shared_parameters_serve_every_policy_of_a_comparison() {
    // LLM rates under `greedy` are an error for a run, but not when the scenario serves a
    // comparison of several policies; a typo is an error either way.
    let rates = vec!["policy.hallucination.duplicate_visit=0.5".to_string()];
    let paper = Path::new("scenarios/paper.scn");
    assert!(load_file_in_checked(root(), paper, &rates, CATALOG, false).is_err());
    assert!(load_file_in_checked(root(), paper, &rates, CATALOG, true).is_ok());
    let typo = vec!["policy.hallucination.duplicate_visist=0.5".to_string()];
    assert!(load_file_in_checked(root(), paper, &typo, CATALOG, true).is_err());
}

#[test]
fn the_planner_takes_a_dispatch_hold_and_no_other_policy_does() {
    let paper = Path::new("scenarios/paper.scn");
    let sets = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let planner = sets(&["policy.name=planner", "policy.dispatch.hold=90"]);
    assert!(load_file_in_checked(root(), paper, &planner, CATALOG, false).is_ok());
    // Under `greedy` it is an error for a run, not for a comparison.
    let greedy = sets(&["policy.dispatch.hold=90"]);
    assert!(load_file_in_checked(root(), paper, &greedy, CATALOG, false).is_err());
    assert!(load_file_in_checked(root(), paper, &greedy, CATALOG, true).is_ok());
    for bad in [
        "policy.dispatch.hold=-1",
        "policy.dispatch.hold=7200",
        "policy.dispatch.wait=5",
    ] {
        let v = sets(&["policy.name=planner", bad]);
        assert!(
            load_file_in_checked(root(), paper, &v, CATALOG, false).is_err(),
            "{bad} was accepted"
        );
    }
}

#[test]
fn every_shipped_scenario_passes_the_check() {
    for entry in std::fs::read_dir(root().join("scenarios")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|x| x == "scn") {
            let rel = path.strip_prefix(root()).unwrap();
            if let Err(e) = load_file_in_checked(root(), rel, &[], CATALOG, false) {
                panic!("{}: {}", rel.display(), e.render_human());
            }
        }
    }
}

#[test]
fn check_exits_1_on_a_misspelt_hallucination_key() {
    let out = common::safegpt(&["check", "tests/scn/policy_params/misspelt_rate.scn"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("misspelt_rate.scn:21:9"), "{stderr}");
    assert!(
        stderr.contains("did you mean `duplicate_visit`"),
        "{stderr}"
    );
}
