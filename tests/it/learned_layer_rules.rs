//! The learned layer's own rules on real episodes: a work-conserving agent never hovers a
//! drone while a customer is admissible for it, however much its actor wants to.

use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_shield::learned::agent::Choice;
use safegpt_shield::learned::features::{Action, RewardSpec, Scale};
use safegpt_shield::learned::seat::{Seat, SeatDecision, outside_choice};
use safegpt_shield::learned::{Agent, AgentConfig, LearnedLayer};
use std::sync::Arc;

/// The learned layer alone, with the GPT's proposal always "hover" and an actor that follows
/// proposals almost surely (trust prior 50). Counts the hovers executed while the drone had
/// packages aboard and an unclaimed order waited in its sector.
struct Hoverer {
    layer: LearnedLayer,
    hovers_while_work_waits: u32,
    hovers: u32,
}

impl Policy for Hoverer {
    fn name(&self) -> &str {
        "hoverer"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        match self.layer.sector(obs, drone, None).action {
            Action::Sector(d) => d,
            Action::Stop(_) => SectorDecision::Idle,
        }
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let me = obs.drone(drone).unwrap();
        let work_waits = me.packages > 0
            && me
                .sector
                .and_then(|s| obs.nearest_unclaimed(s, &me.position))
                .is_some();
        let d = match self.layer.stop(obs, drone, Some(StopDecision::Idle)).action {
            Action::Stop(d) => d,
            Action::Sector(_) => StopDecision::ReturnToBase,
        };
        if d == StopDecision::Idle {
            self.hovers += 1;
            self.hovers_while_work_waits += u32::from(work_waits);
        }
        d
    }
}

fn hovers(work_conserving: bool) -> (u32, u32, u32) {
    let mut s = safegpt_engine::scenario::Scenario::paper();
    s.customers.deadline_s = Some(180.0);
    let config = AgentConfig {
        trust_prior: 50.0,
        work_conserving,
        ..AgentConfig::default()
    };
    let agent = Agent::new(config, &mut rand_pcg::Pcg64Mcg::new(3));
    let mut p = Hoverer {
        layer: LearnedLayer::new(Arc::new(agent), RewardSpec::default(), Scale::of(&s)),
        hovers_while_work_waits: 0,
        hovers: 0,
    };
    let out = safegpt_engine::sim::Simulation::new(&s, Default::default())
        .unwrap()
        .run_to_end(&mut p);
    (p.hovers_while_work_waits, p.hovers, out.report.delivered)
}

/// Broken on purpose (`work_conserving = false`), the same actor hovers while work waits and
/// the fleet delivers less: the test shows both runs.
#[test]
fn a_work_conserving_layer_never_hovers_while_a_customer_waits() {
    let (waiting, _, delivered) = hovers(true);
    assert_eq!(waiting, 0, "hovers while a customer was admissible");
    let (waiting_off, hovers_off, delivered_off) = hovers(false);
    assert!(
        waiting_off > 0 && hovers_off > 0,
        "without the rule the actor does hover ({waiting_off} of {hovers_off})"
    );
    assert!(
        delivered > delivered_off,
        "{delivered} delivered with the rule, {delivered_off} without"
    );
}

/// A seat that picks `prefer` whenever it is offered and otherwise the first candidate: the
/// agent that meets its cost budgets by not flying (issue 31), made certain. `StayDown(ground)`
/// keeps drones on the ground; `StayDown(home)` flies them straight back.
struct StayDown(Action);

impl Seat for StayDown {
    fn choose(&mut self, d: &SeatDecision<'_>) -> Choice {
        let index = d
            .candidates
            .iter()
            .position(|c| c.action == self.0)
            .unwrap_or(0);
        outside_choice(index, d.candidates)
    }
}

/// The learned layer alone with [`StayDown`] in its seat.
struct Grounder {
    layer: LearnedLayer,
}

impl Policy for Grounder {
    fn name(&self) -> &str {
        "grounder"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        match self.layer.sector(obs, drone, None).action {
            Action::Sector(d) => d,
            Action::Stop(_) => SectorDecision::Idle,
        }
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        match self.layer.stop(obs, drone, None).action {
            Action::Stop(d) => d,
            Action::Sector(_) => StopDecision::ReturnToBase,
        }
    }
}

/// Deliveries on `paper.scn` with `seat` in the layer's seat under `config`, and the layer's
/// stats.
fn seated(config: AgentConfig, seat: StayDown) -> (u32, safegpt_shield::learned::LearnedStats) {
    let s = safegpt_engine::scenario::Scenario::paper();
    let agent = Agent::new(config, &mut rand_pcg::Pcg64Mcg::new(3));
    let layer = LearnedLayer::new(Arc::new(agent), RewardSpec::default(), Scale::of(&s))
        .with_seat(Box::new(seat));
    let mut p = Grounder { layer };
    let out = safegpt_engine::sim::Simulation::new(&s, Default::default())
        .unwrap()
        .run_to_end(&mut p);
    (out.report.delivered, p.layer.stats)
}

fn grounded(max_ground_hold_s: Option<f64>) -> (u32, u64) {
    let config = AgentConfig {
        max_ground_hold_s,
        ..AgentConfig::default()
    };
    let (delivered, stats) = seated(config, StayDown(Action::Sector(SectorDecision::Idle)));
    (delivered, stats.hold_releases)
}

/// Broken on purpose (`work_conserving = false`), a seat that returns to base whenever it may
/// flies every drone out and straight back and delivers nothing; with the rule each sortie
/// delivers before the drone may turn home.
#[test]
fn a_sortie_delivers_before_the_layer_may_send_the_drone_home() {
    let home = Action::Stop(StopDecision::ReturnToBase);
    let config = |work_conserving| AgentConfig {
        work_conserving,
        ..AgentConfig::default()
    };
    let (delivered, stats) = seated(config(true), StayDown(home));
    let (delivered_off, stats_off) = seated(config(false), StayDown(home));
    assert_eq!(delivered_off, 0, "without the rule no sortie delivers");
    assert_eq!(stats_off.empty_returns_withheld, 0);
    assert!(stats.empty_returns_withheld > 0);
    assert!(
        delivered >= 90,
        "{delivered} of 100 delivered with the rule"
    );
}

/// Broken on purpose (no bound), the seat keeps every drone on the ground and the fleet
/// delivers nothing; with the default two-minute bound each drone is sent out after two
/// minutes and the fleet serves nearly every order of `paper.scn`.
#[test]
fn a_drone_is_not_kept_on_the_ground_past_the_hold_bound_while_a_sector_is_open() {
    let (delivered, releases) = grounded(Some(120.0));
    let (delivered_off, releases_off) = grounded(None);
    assert_eq!(
        (delivered_off, releases_off),
        (0, 0),
        "without the bound the fleet never flies"
    );
    assert!(releases > 0);
    assert!(
        delivered >= 90,
        "{delivered} of 100 delivered with the bound"
    );
}
