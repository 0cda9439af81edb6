//! `calibrate` recovers the synthetic model's hallucinations from an episode.

use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_lab::calibrate::Calibrator;
use safegpt_llm::synthetic::HallucinationRates;
use safegpt_llm::{BackendKind, LlmConfig};
use safegpt_policies::{PolicyContext, build_gpt_only};

fn calibrate(
    rates: HallucinationRates,
    seed: u64,
) -> (safegpt_lab::calibrate::Calibration, serde_json::Value) {
    let mut s = Scenario::paper();
    s.policy.name = "gpt_only".into();
    s.seed = seed;
    let ctx = PolicyContext::synthetic(rates);
    let mut cal = Calibrator::new(build_gpt_only(&s, &ctx).unwrap());
    let out = Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut cal);
    assert!(cal.failure().is_none());
    (cal.calibration(), out.report.policy_stats)
}

/// `calibrate --fit` recovers the stand-in's own knobs: calibrate it with known rates on ten
/// seeds, fit a stand-in that starts knowing nothing on twenty others, and the fitted knobs
/// are the known ones, within the noise of the sample.
#[test]
fn the_fit_recovers_known_knobs() {
    use safegpt_lab::calibrate::fit::{FitOptions, KNOBS, calibrate_seeds, fit_stand_in};
    let mut s = Scenario::paper();
    s.policy.name = "gpt_only".into();
    let mut truth = LlmConfig {
        backend: BackendKind::Synthetic,
        synthetic: HallucinationRates {
            duplicate_visit: 0.2,
            inefficient_route: 0.3,
            sector_imbalance: 0.5,
            ..HallucinationRates::uniform(0.0)
        },
        ..LlmConfig::default()
    };
    truth.style.premature_return = 0.1;
    let ctx = |llm: &LlmConfig| PolicyContext {
        llm: llm.clone(),
        scenario_dir: Default::default(),
    };
    let seeds: Vec<u64> = (1..=10).collect();
    let target = calibrate_seeds(&s, &ctx(&truth), &seeds).unwrap();
    let mut blank = truth.clone();
    blank.synthetic = HallucinationRates::uniform(0.0);
    blank.style.premature_return = 0.0;
    let fit = fit_stand_in(
        &s,
        &blank,
        std::path::Path::new(""),
        &target,
        &FitOptions::default(),
    )
    .unwrap();
    for (setting, tolerance) in [
        ("llm.synthetic.duplicate_visit", 0.04),
        ("llm.synthetic.inefficient_route", 0.08),
        ("llm.synthetic.sector_imbalance", 0.06),
        ("llm.style.premature_return", 0.04),
        ("llm.synthetic.battery_unsafe", 0.0),
        ("llm.style.mark_blindness", 0.0),
    ] {
        let knob = KNOBS.iter().find(|k| k.setting == setting).unwrap();
        let (want, got) = (knob.value(&truth), knob.value(&fit.config));
        assert!(
            (want - got).abs() <= tolerance,
            "{setting}: true {want}, fitted {got} (rounds {:?})",
            fit.rounds
        );
    }
    // The shares are not the knobs (the habits add detours, competing kinds take turns), so
    // the first round, which sets each knob to its share, is off: the rounds did the fitting.
    let start = fit.rounds[0].settings["llm.synthetic.inefficient_route"];
    assert!((start - 0.3).abs() > 0.08, "route share {start}");
}

#[test]
fn a_faithful_model_shows_no_violations_of_the_hard_kinds() {
    let (c, _) = calibrate(HallucinationRates::uniform(0.0), 1);
    for tier in ["global", "on_device"] {
        let kinds = c.counts.get(tier).cloned().unwrap_or_default();
        for hard in [
            "malformed",
            "duplicate_visit",
            "battery_unsafe",
            "invalid",
            "capacity",
        ] {
            assert_eq!(
                kinds.get(hard).copied().unwrap_or(0),
                0,
                "{tier} {hard}: {kinds:?}"
            );
        }
    }
}

#[test]
fn injected_hallucinations_are_all_found() {
    let rates = HallucinationRates {
        duplicate_visit: 0.2,
        malformed: 0.1,
        ..HallucinationRates::uniform(0.0)
    };
    let (c, stats) = calibrate(rates, 4);
    let injected = |kind: &str| {
        stats["backend_stats"]["hallucinations"][kind]["injected"]
            .as_u64()
            .unwrap_or(0)
    };
    let found = |tier: &str, kind: &str| {
        c.counts
            .get(tier)
            .and_then(|k| k.get(kind))
            .copied()
            .unwrap_or(0)
    };
    assert!(injected("duplicate_visit") > 5);
    assert_eq!(
        found("on_device", "duplicate_visit"),
        injected("duplicate_visit")
    );
    assert_eq!(
        found("global", "malformed") + found("on_device", "malformed"),
        injected("malformed")
    );
    let rate = c.rates["on_device"]["duplicate_visit"];
    assert!(rate > 0.08 && rate < 0.3, "{rate}");
    assert!(
        c.logistic["on_device"].is_ok(),
        "{:?}",
        c.logistic["on_device"]
    );
}

/// The `smollm2` profile (`configs/smollm2_profile.toml`) is `calibrate --fit` of the real
/// model: calibrating the stand-in with it on fresh seeds (201-220, none of the fit's) gives
/// the shares that calibrating the three whole-episode SmolLM2 `gpt_only` cassettes gives,
/// within 3 points either way, for every knob (at its limit of 1 or not).
#[test]
fn the_smollm2_profile_matches_the_real_models_rates() {
    use safegpt_lab::calibrate::fit::{KNOBS, calibrate_seeds, share};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut s = Scenario::paper();
    s.policy.name = "gpt_only".into();
    let ctx = |llm: LlmConfig| PolicyContext {
        llm,
        scenario_dir: root.join("scenarios"),
    };
    let load = |file: &str| safegpt_llm::RunConfig::load(&root.join(file)).unwrap().llm;
    let mut real = load("configs/smollm2_cached.toml");
    real.cassette = Some(root.join("tests/cassettes/paper_{policy}_smollm2_cached_s{seed}.jsonl"));
    real.mode = safegpt_llm::RecordMode::Replay;
    let real = calibrate_seeds(&s, &ctx(real), &[1, 2, 3]).unwrap();
    let profile = load("configs/smollm2_profile.toml");
    let fresh: Vec<u64> = (201..=220).collect();
    let fitted = calibrate_seeds(&s, &ctx(profile.clone()), &fresh).unwrap();
    for k in &KNOBS {
        let (r, f) = (share(&real, k.tier, k.kind), share(&fitted, k.tier, k.kind));
        assert!(
            (r - f).abs() <= 0.03,
            "{} {} ({} = {}): real {r:.3}, profile {f:.3}",
            k.tier,
            k.kind,
            k.setting,
            k.value(&profile)
        );
    }
    assert!(share(&real, "on_device", "duplicate_visit") > 0.5);
}

/// From the command line: the synthetic model is named as such, and a run without any
/// hallucination says so instead of printing an empty table.
#[test]
fn calibrate_names_the_synthetic_model_and_says_when_nothing_was_observed() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_safegpt"))
        .args([
            "calibrate",
            "scenarios/paper.scn",
            "--config",
            "tests/data/no_hallucinations.toml",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("calibration of the synthetic model"),
        "{text}"
    );
    assert!(text.contains("no hallucination observed"), "{text}");
}

/// `calibrate --fit` writes a profile that `--config` reads back: a synthetic backend with the
/// fitted knobs and the recording's prompt settings, headed by the shares it was fitted to.
#[test]
fn calibrate_fit_writes_a_profile_that_loads() {
    let dir = std::env::temp_dir().join(format!("safegpt-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let profile = dir.join("profile.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_safegpt"))
        .args([
            "calibrate",
            "scenarios/paper.scn",
            "--config",
            "configs/smollm2_profile.toml",
            "--seeds",
            "1..2",
            "--fit",
            profile.to_str().unwrap(),
            "--fit-seeds",
            "101..104",
            "--check-seeds",
            "201..202",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("fitted stand-in"), "{text}");
    assert!(text.contains("llm.synthetic.duplicate_visit"), "{text}");
    let written = std::fs::read_to_string(&profile).unwrap();
    assert!(
        written.starts_with("# The synthetic stand-in fitted"),
        "{written}"
    );
    let llm = safegpt_llm::RunConfig::load(&profile).unwrap().llm;
    assert_eq!(llm.backend, BackendKind::Synthetic);
    let source = safegpt_llm::RunConfig::load(std::path::Path::new("configs/smollm2_profile.toml"))
        .unwrap()
        .llm;
    assert_eq!(llm.max_customers, source.max_customers);
    assert!(llm.synthetic.duplicate_visit > 0.0);
    let _ = std::fs::remove_dir_all(dir);
}
