//! The stand-in's `urgency` knob: on the same states and draws, a stand-in that weighs
//! urgency picks customers due sooner than one that does not; at 0 it picks as before.

use safegpt_engine::ids::{DroneId, SectorId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::scenario::{Arrivals, Scenario};
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_llm::backend::{Backend, Call, TierSettings, TierState};
use safegpt_llm::prompt::PromptSet;
use safegpt_llm::state::on_device_state;
use safegpt_llm::synthetic::{HallucinationRates, PlannerStyle, Synthetic};

/// Flies the nearest order each time, and at each stop asks two stand-ins, one calm and one
/// urgent, with the same seed, which customer they would pick; records how long the picked
/// orders had left.
struct Ask {
    calm: Synthetic,
    urgent: Synthetic,
    plain: Synthetic,
    prompts: PromptSet,
    left_s: [Vec<i64>; 2],
    same_as_plain: bool,
}

fn picked(reply: &str) -> Option<u32> {
    let start = reply.find("move_to_customer(")? + "move_to_customer(".len();
    reply[start..].split(')').next()?.parse().ok()
}

impl Policy for Ask {
    fn name(&self) -> &str {
        "ask"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, _: DroneId) -> SectorDecision {
        (0..obs.sector_count())
            .map(|s| SectorId(s as u32))
            .find(|&s| obs.unclaimed_count(s) > 0)
            .map_or(SectorDecision::Idle, SectorDecision::Sector)
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let state = on_device_state(obs, drone, 16, Vec::new()).unwrap();
        let tier = TierState::OnDevice(state.clone());
        let settings = TierSettings::default();
        let call = Call {
            state: &tier,
            prompts: &self.prompts,
            settings: &settings,
        };
        let replies = [&mut self.calm, &mut self.urgent, &mut self.plain]
            .map(|m| m.complete(&call).unwrap().content);
        self.same_as_plain &= replies[0] == replies[2];
        for (k, reply) in replies[..2].iter().enumerate() {
            let left = picked(reply)
                .and_then(|id| state.customers.iter().find(|c| c.id == id))
                .and_then(|c| c.left_s);
            self.left_s[k].extend(left);
        }
        let me = obs.drone(drone).unwrap();
        match me
            .sector
            .and_then(|s| obs.nearest_unclaimed(s, &me.position))
        {
            Some((_, c)) if me.packages > 0 => StopDecision::MoveToCustomer(c.id),
            _ => StopDecision::ReturnToBase,
        }
    }
}

fn mean(v: &[i64]) -> f64 {
    v.iter().sum::<i64>() as f64 / v.len().max(1) as f64
}

#[test]
fn an_urgent_stand_in_picks_orders_due_sooner() {
    // Orders arrive over the episode, so that they fall due at different times.
    let mut s = Scenario::paper();
    s.customers.deadline_s = Some(300.0);
    s.customers.generated[0].arrivals = Arrivals::Poisson {
        rate_per_s: 0.1,
        start_s: 0.0,
        end_s: 2000.0,
    };
    s.customers.generated[0].count = Some(150);
    let style = |urgency| PlannerStyle {
        urgency,
        ..PlannerStyle::default()
    };
    let none = HallucinationRates::uniform(0.0);
    let mut ask = Ask {
        calm: Synthetic::new(5, none.clone(), style(0.0)),
        urgent: Synthetic::new(5, none.clone(), style(3.0)),
        plain: Synthetic::new(5, none, PlannerStyle::default()),
        prompts: PromptSet::builtin(),
        left_s: [Vec::new(), Vec::new()],
        same_as_plain: true,
    };
    Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut ask);
    let [calm, urgent] = &ask.left_s;
    assert!(
        calm.len() > 50 && urgent.len() > 50,
        "{} and {} picks",
        calm.len(),
        urgent.len()
    );
    assert!(
        mean(urgent) + 10.0 < mean(calm),
        "orders picked had {:.0} s left when urgent, {:.0} s when calm",
        mean(urgent),
        mean(calm)
    );
    assert!(ask.same_as_plain, "urgency 0 is the default stand-in");
}
