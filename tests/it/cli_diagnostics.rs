//! What the command line says when it is given something wrong that is not inside a scenario
//! file: a folder for a file, a `--set` without a value, a cassette replayed without its
//! configuration, a server that is down, a key that is unset. Each message is a snapshot in
//! `golden/diagnostics/cli/`.

use crate::common;
use common::bin;

/// The command's stderr, with the parts that vary between machines replaced.
fn stderr_of(args: &[&str], unset_key: bool) -> String {
    let mut cmd = bin();
    cmd.args(args).env("NO_COLOR", "1").env("COLUMNS", "100");
    if unset_key {
        cmd.env_remove("OPENAI_API_KEY");
    }
    let out = cmd.output().unwrap();
    assert!(!out.status.success(), "{args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The text without whitespace and miette's margin, so that a message wrapped over lines
/// can be searched.
fn flat(text: &str) -> String {
    text.chars()
        .filter(|c| !c.is_whitespace() && *c != '│')
        .collect()
}

fn snapshot(name: &str, text: &str) {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("../../golden/diagnostics/cli");
    settings.set_prepend_module_to_snapshot(false);
    settings.set_omit_expression(true);
    settings.bind(|| insta::assert_snapshot!(name, text));
}

#[test]
fn a_folder_for_a_scenario_is_named_as_such() {
    let text = stderr_of(&["run", "."], false);
    assert!(text.contains("`.` is a folder"), "{text}");
    assert!(!text.contains("safegpt check ."), "{text}");
    snapshot("run_folder", &text);
}

#[test]
fn a_set_without_a_value_points_where_the_equals_sign_is_missing() {
    let text = stderr_of(
        &["check", "scenarios/paper.scn", "--set", "fleet.size"],
        false,
    );
    assert!(text.contains("has no `=`"), "{text}");
    // The caret sits past `fleet.size` (column 11), not under `fleet`.
    assert!(text.contains("<--set 1>:1:11"), "{text}");
    snapshot("set_without_value", &text);
}

#[test]
fn a_cassette_of_another_model_names_the_config_to_pass() {
    let text = stderr_of(
        &[
            "run",
            "scenarios/paper.scn",
            "--set",
            "policy=gpt_only",
            "--cassette",
            "tests/cassettes/paper_gpt_only_smollm2.jsonl",
        ],
        false,
    );
    let flat = flat(&text);
    assert!(flat.contains("holdsmodel`smollm2`"), "{text}");
    assert!(flat.contains("--configconfigs/smollm2.toml"), "{text}");
    snapshot("cassette_of_another_model", &text);
}

#[test]
fn a_dead_server_names_the_config_file_given_and_the_unset_key() {
    let text = stderr_of(
        &[
            "run",
            "scenarios/paper.scn",
            "--set",
            "policy=gpt_only",
            "--config",
            "tests/data/dead_server.toml",
        ],
        true,
    );
    let flat = flat(&text);
    assert!(flat.contains("tests/data/dead_server.toml"), "{text}");
    assert!(!flat.contains("safegpt.toml"), "{text}");
    assert!(flat.contains("`OPENAI_API_KEY`isnotset"), "{text}");
    snapshot("dead_server", &text);
}

/// The codes of a `check` run's diagnostics, in order.
fn codes(text: &str) -> Vec<String> {
    text.lines()
        .filter(|l| l.starts_with("scn::"))
        .map(|l| l.trim().to_string())
        .collect()
}

/// `check` reports independent stages together: a missing import, a failed requirement, a
/// parameter the policy does not take and a bad sweep value, all in one run (before, the
/// missing import hid the rest, and the failed requirement hid the sweep).
#[test]
fn check_reports_independent_stages_in_one_run() {
    let text = stderr_of(&["check", "tests/data/staged/all_at_once.scn"], false);
    assert_eq!(
        codes(&text),
        [
            "scn::import::not_found",
            "scn::require::failed",
            "scn::policy::unknown_param",
            "scn::range::invalid",
        ],
        "{text}"
    );
    assert!(text.contains("4 errors"), "{text}");
    snapshot("check_staged", &text);
}

/// What a missing import would have defined is not reported missing as well: the world was
/// in it, so there is no "the scenario has no `world`", but the other stages still speak.
#[test]
fn a_missing_import_does_not_report_what_it_would_have_defined() {
    let text = stderr_of(&["check", "tests/data/staged/world_missing.scn"], false);
    assert_eq!(
        codes(&text),
        [
            "scn::import::not_found",
            "scn::import::not_found",
            "scn::policy::unknown_param",
            "scn::range::invalid",
        ],
        "{text}"
    );
    assert!(!text.contains("has no `world`"), "{text}");
}

/// A misspelt group label in `--set` lists the groups' labels, not the keys a group takes.
#[test]
fn a_misspelt_group_label_lists_the_labels() {
    let text = stderr_of(
        &[
            "check",
            "scenarios/rush_hour.scn",
            "--set",
            "customers.generate.rsh.count=5",
        ],
        false,
    );
    let f = flat(&text);
    assert!(f.contains("didyoumean`rush`?"), "{text}");
    assert!(f.contains("`waiting`,`rush`"), "{text}");
    assert!(!f.contains("`per_sector`"), "{text}");
    snapshot("misspelt_group_label", &text);
}

/// A GeoJSON path that does not stand in the file (a parameter here) cannot be read with the
/// scenario: the load says so at the path, instead of failing with no problem at all.
#[test]
fn a_geojson_path_from_a_parameter_is_a_located_error() {
    let dir = common::temp_dir("geojson_param");
    let text = std::fs::read_to_string("scenarios/geo/riverside.scn")
        .unwrap()
        .replace(
            "geojson riverside = file(\"riverside.geojson\")",
            "geojson riverside = file(map)",
        );
    let text = format!("param map = \"riverside.geojson\"\n{text}");
    let scn = dir.join("by_param.scn");
    std::fs::write(&scn, text).unwrap();
    std::fs::copy(
        "scenarios/geo/riverside.geojson",
        dir.join("riverside.geojson"),
    )
    .unwrap();
    let out = bin()
        .args(["check", scn.to_str().unwrap()])
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("scn::geojson::path"), "{err}");
    assert!(!err.contains("0 errors"), "{err}");
    let _ = std::fs::remove_dir_all(dir);
}

/// A misspelt label in `--set` (a resolve error, the scenario itself lowers) does not hide a
/// parameter the policy does not take.
#[test]
fn a_resolve_error_does_not_hide_a_policy_problem() {
    let text = stderr_of(
        &[
            "check",
            "scenarios/rush_hour.scn",
            "--set",
            "customers.generate.rsh.count=5",
            "--set",
            "policy.temperatur=0.2",
        ],
        false,
    );
    let codes = codes(&text);
    assert!(codes.iter().any(|c| c == "scn::name::label"), "{text}");
    assert!(
        codes.iter().any(|c| c == "scn::policy::unknown_param"),
        "{text}"
    );
}
