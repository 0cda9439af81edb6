//! Switching a scenario's policy from the command line (`--set policy=NAME`, `--policy NAME`):
//! parameters of the file's own policy that the new one does not take are left out with a
//! warning on stderr; a parameter the file's own policy does not take either, or one set on
//! the command line for this run, is still an error.

use crate::common::{fresh_path, ok, root, safegpt, words};

const GPT_ONLY: &str = "tests/scn/policy_switch/gpt_only_temperature.scn";

fn stderr(out: &std::process::Output) -> String {
    words(&out.stderr)
}

#[test]
fn a_switched_policy_runs_and_warns_about_what_it_ignored() {
    for switch in [["--set", "policy=greedy"], ["--policy", "greedy"]] {
        let mut args = vec!["run", GPT_ONLY, "--format", "json"];
        args.extend(switch);
        let out = safegpt(&args);
        let report: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
        assert_eq!(report["policy"], "greedy", "{switch:?}");
        let err = stderr(&out);
        assert!(
            err.contains("scn::policy::ignored_param")
                && err.contains("policy parameter `temperature`")
                && err.contains("ignored: a parameter of `gpt_only`")
                && err.contains("not of `greedy`")
                && err.contains("1 warning"),
            "{switch:?}: {err}"
        );
    }
    // Without the switch, nothing is ignored and nothing is said.
    let out = safegpt(&["check", GPT_ONLY]);
    ok(&out);
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
    // `safegpt check` with the switch shows the same warning and passes.
    let out = safegpt(&["check", GPT_ONLY, "--set", "policy=greedy"]);
    ok(&out);
    assert!(stderr(&out).contains("scn::policy::ignored_param"));
}

#[test]
fn a_switched_run_is_the_run_of_the_new_policy_without_the_key() {
    let run = |file: &str| {
        let out = ok(&safegpt(&[
            "run",
            file,
            "--set",
            "policy=greedy",
            "--seed",
            "3",
            "--format",
            "json",
        ]));
        let mut r: serde_json::Value = serde_json::from_str(&out).unwrap();
        r.as_object_mut().unwrap().remove("wall_s");
        r
    };
    // The same file (same name, so the same scenario name) written for greedy, no key.
    let dir = fresh_path("policy_switch");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(root().join(GPT_ONLY)).unwrap();
    let plain = text
        .replace("name = gpt_only", "name = greedy")
        .replace("temperature = 0.2", "");
    assert_ne!(plain, text);
    let copy = dir.join("gpt_only_temperature.scn");
    std::fs::write(&copy, plain).unwrap();
    assert_eq!(run(GPT_ONLY), run(copy.to_str().unwrap()));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_file_that_names_the_policy_with_keys_it_does_not_take_is_still_an_error() {
    let file = "tests/scn/policy_params/param_under_greedy.scn";
    for extra in [
        &[][..],
        &["--set", "policy=greedy"][..],
        &["--policy", "greedy"][..],
    ] {
        let mut args = vec!["run", file];
        args.extend(extra);
        let out = safegpt(&args);
        assert!(!out.status.success(), "{extra:?} ran");
        let err = stderr(&out);
        assert!(
            err.contains("scn::policy::unknown_param") && err.contains("temperature"),
            "{extra:?}: {err}"
        );
        assert!(!err.contains("ignored_param"), "{err}");
    }
}

#[test]
fn a_typo_stays_an_error_after_a_switch() {
    // `temprature` is a parameter of no policy: the file's `gpt_rules` does not take it.
    let out = safegpt(&[
        "run",
        "tests/scn/policy_params/misspelt_top_level.scn",
        "--set",
        "policy=greedy",
    ]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains("scn::policy::unknown_param") && err.contains("temprature"),
        "{err}"
    );
}

#[test]
fn a_key_set_for_this_run_that_the_new_policy_does_not_take_is_an_error() {
    let out = safegpt(&[
        "run",
        GPT_ONLY,
        "--set",
        "policy=greedy",
        "--set",
        "policy.temperature=0.3",
    ]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains("scn::policy::unknown_param") && err.contains("temperature"),
        "{err}"
    );
}
