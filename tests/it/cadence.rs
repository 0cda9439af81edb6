//! `cadence = every_step`: drones in flight are asked again at every step boundary, as in
//! the paper, and may keep or change their course from where they are.
//!
//! - A policy that keeps its course flies exactly the same episode (a leg split at step
//!   boundaries costs the same distance and energy), with more decisions.
//! - The extra decisions are taken mid-leg, at step boundaries, never under `at_events`.
//! - A planner that changes its mind mid-leg (the GPT stand-in) flies a different episode.

use safegpt_engine::ids::{CustomerId, DroneId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::scenario::{Cadence, Scenario};
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_engine::trace::TraceKind;
use safegpt_lab::run::run_episode;
use safegpt_llm::synthetic::HallucinationRates;
use safegpt_policies::PolicyContext;

fn paper(policy: &str, cadence: Cadence) -> Scenario {
    let mut s = Scenario::paper();
    s.policy.name = policy.into();
    s.horizon.cadence = cadence;
    s
}

fn synthetic() -> PolicyContext {
    PolicyContext::synthetic(HallucinationRates::default())
}

/// Greedy, recording where each drone was when it was asked for a stop.
struct Recording {
    inner: Box<dyn Policy>,
    /// (time in µs, drone, whether it was mid-leg: not at a customer nor home).
    asked: Vec<(u64, DroneId, bool)>,
}

impl Policy for Recording {
    fn name(&self) -> &str {
        "recording"
    }
    fn assign_sector(&mut self, obs: &Observation<'_>, d: DroneId) -> SectorDecision {
        self.inner.assign_sector(obs, d)
    }
    fn next_stop(&mut self, obs: &Observation<'_>, d: DroneId) -> StopDecision {
        let me = obs.drone(d).expect("a drone");
        let at_customer = (0u32..)
            .map_while(|i| obs.customer(CustomerId(i)))
            .any(|c| safegpt_engine::geometry::distance(&c.position, &me.position) < 1e-6);
        let home =
            safegpt_engine::geometry::distance(&obs.world().warehouse(), &me.position) < 1e-6;
        self.asked.push((obs.now().0, d, !at_customer && !home));
        self.inner.next_stop(obs, d)
    }
}

fn recorded(
    cadence: Cadence,
) -> (
    safegpt_engine::report::EpisodeReport,
    Vec<(u64, DroneId, bool)>,
) {
    let s = paper("greedy", cadence);
    let inner = safegpt_policies::build(&s, &synthetic()).unwrap();
    let mut p = Recording {
        inner,
        asked: Vec::new(),
    };
    let out = Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut p);
    (out.report, p.asked)
}

#[test]
fn a_policy_that_keeps_its_course_flies_the_same_episode_with_more_decisions() {
    let (events, asked_events) = recorded(Cadence::AtEvents);
    let (steps, asked_steps) = recorded(Cadence::EveryStep);
    assert_eq!(events.delivered, steps.delivered);
    assert_eq!(events.makespan_s, steps.makespan_s);
    let rel = |a: f64, b: f64| (a - b).abs() / a.abs().max(1.0);
    assert!(rel(events.total_distance_m, steps.total_distance_m) < 1e-9);
    assert!(rel(events.total_energy_kwh, steps.total_energy_kwh) < 1e-9);
    assert!(
        steps.decisions > events.decisions + 20,
        "{} vs {}",
        steps.decisions,
        events.decisions
    );
    // Under at_events no stop is chosen mid-leg; under every_step the extra ones are, and
    // always at a step boundary.
    assert!(asked_events.iter().all(|(_, _, mid)| !mid));
    let step_us = (Scenario::paper().horizon.step_s * 1e6) as u64;
    let mid: Vec<_> = asked_steps.iter().filter(|(_, _, mid)| *mid).collect();
    assert!(mid.len() >= 20, "{} mid-leg decisions", mid.len());
    assert!(mid.iter().all(|(t, _, _)| t % step_us == 0), "{mid:?}");
}

#[test]
fn a_planner_that_changes_its_mind_mid_leg_flies_another_episode() {
    let run = |cadence| {
        let ctx = synthetic();
        let s = paper("gpt_only", cadence);
        run_episode(&s, SimOptions { trace: true }, &ctx).unwrap()
    };
    let (a, b) = (run(Cadence::AtEvents), run(Cadence::EveryStep));
    assert!(b.report.decisions > a.report.decisions);
    assert_ne!(a.report.total_distance_m, b.report.total_distance_m);
    // Some departures start mid-leg: a drone turned towards another customer in flight.
    let departs = |t: &[safegpt_engine::trace::TraceRecord]| {
        t.iter()
            .filter(|r| matches!(r.kind, TraceKind::Depart { .. }))
            .count()
    };
    assert!(departs(&b.trace) > departs(&a.trace));
}

#[test]
fn the_cadence_is_read_from_scenario_files() {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.scn"),
    )
    .unwrap();
    let sets = vec!["cadence=every_step".to_string()];
    let loaded = safegpt_dsl::load_file_in(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")),
        std::path::Path::new("scenarios/paper.scn"),
        &sets,
    )
    .unwrap();
    assert_eq!(loaded.scenario.horizon.cadence, Cadence::EveryStep);
    assert!(!text.contains("cadence"), "paper.scn keeps the default");
    let Err(bad) = safegpt_dsl::load_file_in(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")),
        std::path::Path::new("scenarios/paper.scn"),
        &["cadence=every_stpe".to_string()],
    ) else {
        panic!("an unknown cadence is an error");
    };
    assert!(
        bad.render_human().contains("every_step"),
        "{}",
        bad.render_human()
    );
}
