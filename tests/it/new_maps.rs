//! `safegpt` on maps it was not trained for (issue 31): the six worlds of
//! `scenarios/new_maps/` (three from the report, three more), flown with the built-in
//! checkpoint on seeds 1-10, deliver at least 95 % of what `gpt_rules` delivers on the same
//! seeds, in total and on every seed. Before the learned layer's two work rules (the ground
//! hold bound and no empty sortie, `docs/rl.md`) `long_walls.scn` delivered 52 and 56 of 67
//! on seeds 4 and 10, against 67 under `gpt_rules`: drones flew out and straight back. The
//! trained checkpoints are measured by `scripts/new_maps.sh` (docs/results.md).

use crate::common::shipped_scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::run_episode;
use safegpt_policies::PolicyContext;

const WORLDS: [&str; 6] = [
    "long_walls",
    "range_edge",
    "zero_reserve",
    "corner_depot",
    "swarm_one_charger",
    "bursts",
];

fn delivered(world: &str, policy: &str, seed: u64) -> u32 {
    let mut s = shipped_scenario(&format!("new_maps/{world}.scn"), seed);
    s = safegpt_lab::compare::for_policy(&s, policy, &Default::default());
    let out = run_episode(&s, SimOptions::default(), &PolicyContext::default())
        .unwrap_or_else(|e| panic!("{world} {policy} seed {seed}: {e}"));
    assert_eq!(out.report.safety.total(), 0, "{world} {policy} seed {seed}");
    out.report.delivered
}

#[test]
fn safegpt_delivers_at_least_95_percent_of_gpt_rules_on_new_maps() {
    for world in WORLDS {
        let (mut rules, mut safe) = (0, 0);
        for seed in 1..=10 {
            let (r, s) = (
                delivered(world, "gpt_rules", seed),
                delivered(world, "safegpt", seed),
            );
            assert!(r > 0, "{world} seed {seed}: gpt_rules delivered nothing");
            assert!(
                f64::from(s) >= 0.95 * f64::from(r),
                "{world} seed {seed}: safegpt {s}, gpt_rules {r}"
            );
            rules += r;
            safe += s;
        }
        assert!(
            f64::from(safe) >= 0.95 * f64::from(rules),
            "{world}: {safe} vs {rules}"
        );
    }
}
