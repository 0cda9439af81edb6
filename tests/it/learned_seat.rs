//! The learned layer's seat (`shield::learned::seat`), which the Python environments take:
//! a seat that asks the layer's own agent gives exactly the episode `safegpt run` flies, a
//! seat that picks otherwise changes it, and the hard layer's screen holds whatever is picked.

use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_lab::run::run_episode;
use safegpt_policies::{PolicyContext, build_learned, build_with_seat};
use safegpt_shield::learned::Agent;
use safegpt_shield::learned::agent::Choice;
use safegpt_shield::learned::features::Screen;
use safegpt_shield::learned::seat::{Seat, SeatDecision, outside_choice};
use std::sync::{Arc, Mutex};

fn paper(policy: &str, seed: u64) -> Scenario {
    let mut s = safegpt_lab::load::load_scenario(
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper.scn")),
        &[],
        &[],
        false,
    )
    .unwrap()
    .scenario;
    s.policy.name = policy.into();
    s.seed = seed;
    s
}

/// Asks the layer's agent, as the layer would, and counts the decisions it was shown.
struct AgentSeat {
    agent: Arc<Agent>,
    seen: Arc<Mutex<u64>>,
}

impl Seat for AgentSeat {
    fn choose(&mut self, d: &SeatDecision<'_>) -> Choice {
        *self.seen.lock().unwrap() += 1;
        assert!(
            d.candidates.len() >= 2,
            "a seat is shown real decisions only"
        );
        self.agent.choose(d.candidates, None)
    }
}

/// Always the last candidate.
struct LastSeat;

impl Seat for LastSeat {
    fn choose(&mut self, d: &SeatDecision<'_>) -> Choice {
        outside_choice(d.candidates.len() - 1, d.candidates)
    }
}

fn seated(
    s: &Scenario,
    seat: Box<dyn Seat>,
    screen: Screen,
) -> safegpt_engine::report::EpisodeReport {
    let ctx = PolicyContext::default();
    let mut policy = build_with_seat(s, &ctx, seat, screen).unwrap();
    Simulation::new(s, SimOptions::default())
        .unwrap()
        .run_to_end(policy.as_mut())
        .report
}

#[test]
fn a_seat_asking_the_layers_agent_flies_safegpt_runs_episode() {
    for policy in ["safegpt", "rl_only"] {
        for seed in [1, 4] {
            let s = paper(policy, seed);
            let ctx = PolicyContext::default();
            let agent = build_learned(&s, &ctx).unwrap().agent().clone();
            let seen = Arc::new(Mutex::new(0));
            let report = seated(
                &s,
                Box::new(AgentSeat {
                    agent,
                    seen: seen.clone(),
                }),
                Screen::HardLayer,
            );
            let reference = run_episode(&s, SimOptions::default(), &ctx).unwrap().report;
            assert_eq!(report, reference, "{policy} seed {seed}");
            let seen = *seen.lock().unwrap();
            assert!(
                seen > 100 && seen <= report.decisions,
                "{seen} seated decisions"
            );
        }
    }
}

#[test]
fn another_seat_changes_the_episode_and_the_screen_keeps_it_safe() {
    let s = paper("safegpt", 1);
    let reference = run_episode(&s, SimOptions::default(), &PolicyContext::default())
        .unwrap()
        .report;
    let report = seated(&s, Box::new(LastSeat), Screen::HardLayer);
    assert_ne!(report.total_distance_m, reference.total_distance_m);
    assert_eq!(report.safety.total(), 0, "{:?}", report.safety);
}

#[test]
fn only_learned_policies_take_a_seat_and_only_rl_only_goes_unscreened() {
    let ctx = PolicyContext::default();
    for (policy, screen) in [
        ("greedy", Screen::HardLayer),
        ("gpt_rules", Screen::HardLayer),
        ("safegpt", Screen::Unscreened),
    ] {
        let err = build_with_seat(&paper(policy, 1), &ctx, Box::new(LastSeat), screen)
            .err()
            .unwrap_or_else(|| panic!("{policy} {screen:?} was accepted"));
        assert!(err.to_string().contains("rl_only"), "{err}");
    }
    assert!(
        build_with_seat(
            &paper("rl_only", 1),
            &ctx,
            Box::new(LastSeat),
            Screen::Unscreened
        )
        .is_ok()
    );
}
