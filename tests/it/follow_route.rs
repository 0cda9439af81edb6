//! `follow_route = true`: the GPT policies keep the fleet's route plan, the On-Device prompt
//! offers its next stop as `follow_route()`, the hard layer's fallback follows it and the
//! learned layer measures its detour cost against it. On the paper's set-up this shortens the
//! closed trips of `gpt_only`, `gpt_rules` and `safegpt`; off, nothing changes (the golden
//! episodes and the committed cassettes replay unchanged).

use crate::common;

use common::fresh_path;
use safegpt_engine::report::EpisodeReport;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::run_episode;
use safegpt_llm::{BackendKind, LlmConfig, RecordMode};
use safegpt_policies::PolicyContext;
use std::path::PathBuf;

fn paper(sets: &[&str], seed: u64) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.scn");
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let mut s = safegpt_dsl::load_file(&path, &sets)
        .unwrap_or_else(|d| panic!("{}", d.render_human()))
        .scenario;
    s.seed = seed;
    s
}

fn report(s: &Scenario, ctx: &PolicyContext) -> EpisodeReport {
    run_episode(s, SimOptions::default(), ctx)
        .expect("runs")
        .report
}

fn on_device(report: &EpisodeReport, key: &str) -> u64 {
    report.policy_stats["tiers"]["on_device"][key]
        .as_u64()
        .unwrap_or(0)
}

/// Closed-trip metres over seeds 1-5 of `policy` on `paper.scn` with `sets`.
fn closed_m(policy: &str, sets: &[&str]) -> f64 {
    let mut all = vec![format!("policy={policy}")];
    all.extend(sets.iter().map(|s| s.to_string()));
    let all: Vec<&str> = all.iter().map(String::as_str).collect();
    (1..=5)
        .map(|seed| {
            let r = report(&paper(&all, seed), &PolicyContext::default());
            assert_eq!(r.delivered, 100, "{policy} {sets:?} seed {seed}");
            if policy != "gpt_only" {
                assert_eq!(r.safety.total(), 0, "{policy} {sets:?} seed {seed}");
            }
            r.closed_trip_distance_m
        })
        .sum()
}

#[test]
fn following_the_fleet_plan_shortens_every_gpt_policy_s_trips() {
    // Measured over seeds 1-20 (docs/results.md): gpt_only 30.93 -> 28.14 km, gpt_rules
    // 29.30 -> 26.48, safegpt 29.56 -> 27.12. Checked here at 4 % over seeds 1-5.
    for policy in ["gpt_only", "gpt_rules", "safegpt"] {
        let off = closed_m(policy, &[]);
        let on = closed_m(policy, &["policy.follow_route=true"]);
        assert!(
            on <= 0.96 * off,
            "{policy}: {on:.0} m with the plan vs {off:.0} m without"
        );
    }
}

#[test]
fn safegpt_s_learned_layer_does_not_undo_the_plan() {
    // With the detour cost measured against the sector's own tour, the critic overrode the
    // plan's cross-sector stops and safegpt flew as far as without it (29.56 km over 20
    // seeds); measured against the plan it stays within 3 % of gpt_rules.
    let rules = closed_m("gpt_rules", &["policy.follow_route=true"]);
    let safe = closed_m("safegpt", &["policy.follow_route=true"]);
    assert!(
        safe <= 1.03 * rules,
        "safegpt {safe:.0} m vs gpt_rules {rules:.0} m"
    );
    let s = paper(&["policy=safegpt", "policy.follow_route=true"], 1);
    let r = report(&s, &PolicyContext::default());
    let decisions = r.policy_stats["learned"]["decisions"].as_u64().unwrap();
    let critic = r.policy_stats["overrides"]["critic"].as_u64().unwrap();
    assert!(
        critic * 20 < decisions,
        "{critic} critic overrides in {decisions} decisions"
    );
}

#[test]
fn the_stand_in_takes_the_offer_at_its_rate_and_never_without_a_plan() {
    let on = report(
        &paper(&["policy=gpt_rules", "policy.follow_route=true"], 1),
        &PolicyContext::default(),
    );
    let (taken, calls) = (on_device(&on, "follow_route"), on_device(&on, "calls"));
    // 0.9 of the offers; the offer is missing when the trip is done or its next stop would
    // break the reserve, so the share of all calls is lower.
    assert!(
        taken * 10 >= calls * 5 && taken < calls,
        "{taken} of {calls}"
    );
    assert!(on.policy_stats["sortie_plans"].as_u64().unwrap() >= 1);
    // Most take-offs board a trip of the plan (25 of 26 on this seed).
    let boarded = on.policy_stats["boarded"].as_u64().unwrap();
    let trips: u64 = on.drones.iter().map(|d| u64::from(d.trips)).sum();
    assert!(
        boarded <= trips && boarded * 10 >= trips * 8,
        "{boarded} of {trips}"
    );
    let never = report(
        &paper(
            &[
                "policy=gpt_rules",
                "policy.follow_route=true",
                "policy.stand_in.follow_route=0",
            ],
            1,
        ),
        &PolicyContext::default(),
    );
    assert_eq!(on_device(&never, "follow_route"), 0);
    let off = report(&paper(&["policy=gpt_rules"], 1), &PolicyContext::default());
    assert_eq!(on_device(&off, "follow_route"), 0);
    assert!(
        off.policy_stats
            .get("sortie_plans")
            .is_none_or(|v| v.is_null())
    );
}

/// The On-Device prompts of a small recorded episode.
fn recorded(sets: &[&str], name: &str) -> Vec<(String, String)> {
    let mut s = paper(sets, 1);
    s.fleet[0].count = 3;
    s.customers.generated[0].count = Some(12);
    let path = fresh_path(name);
    let ctx = PolicyContext {
        llm: LlmConfig {
            backend: BackendKind::Synthetic,
            cassette: Some(path.clone()),
            mode: RecordMode::Record,
            ..LlmConfig::default()
        },
        scenario_dir: PathBuf::new(),
    };
    report(&s, &ctx);
    let text = std::fs::read_to_string(&path).expect("cassette written");
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).expect("JSON line");
            let req = &v["request"];
            (req["model"] == "gpt-4o-mini").then(|| {
                let prompt = req["messages"].as_array().unwrap().last().unwrap()["content"]
                    .as_str()
                    .unwrap()
                    .to_string();
                let reply = v["response"]["content"]
                    .as_str()
                    .unwrap_or_default()
                    .to_string();
                (prompt, reply)
            })
        })
        .collect()
}

#[test]
fn the_prompt_offers_the_route_only_when_a_plan_is_kept() {
    let with = recorded(
        &["policy=gpt_rules", "policy.follow_route=true"],
        "follow_route_on.jsonl",
    );
    let offered = with
        .iter()
        .filter(|(p, _)| p.contains("follow_route()") && p.contains("has routed this trip"))
        .count();
    assert!(offered * 2 >= with.len(), "{offered} of {}", with.len());
    assert!(
        with.iter().any(|(_, r)| r.contains("follow_route()")),
        "no reply took the offer"
    );
    let without = recorded(&["policy=gpt_rules"], "follow_route_off.jsonl");
    assert!(!without.is_empty());
    assert!(
        without
            .iter()
            .all(|(p, r)| !p.contains("follow_route") && !r.contains("follow_route"))
    );
}

#[test]
fn the_shielded_policies_fly_clean_on_the_plan_in_every_kind_of_world() {
    // No-fly zones, a mixed fleet, orders over time, unbalanced sectors: the plan's stops
    // pass the same checks as any other, so the engine's ledger stays clean.
    for file in [
        "downtown_nofly.scn",
        "mixed_fleet.scn",
        "rush_hour.scn",
        "unbalanced_sectors.scn",
    ] {
        for policy in ["gpt_rules", "safegpt"] {
            let sets = [
                format!("policy={policy}"),
                "policy.follow_route=true".into(),
            ];
            let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
            let r = common::shipped_report(file, &sets);
            assert_eq!(r.safety.total(), 0, "{file} {policy}: {:?}", r.safety);
            assert!(
                r.success_rate >= 0.99,
                "{file} {policy}: {}",
                r.success_rate
            );
            assert!(on_device(&r, "follow_route") > 0, "{file} {policy}");
        }
    }
}
