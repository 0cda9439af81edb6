//! The learned layer's own rules on real episodes: a work-conserving agent never hovers a
//! drone while a customer is admissible for it, however much its actor wants to.

use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_shield::learned::features::{Action, RewardSpec, Scale};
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
