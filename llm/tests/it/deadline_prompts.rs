//! With a deadline, both tiers' prompts say how long the listed orders have left; without
//! one they carry no trace of it (so recorded cassettes still replay: the golden episodes
//! check their bytes).

use safegpt_engine::ids::{DroneId, SectorId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_llm::prompt::PromptSet;
use safegpt_llm::state::{global_state, on_device_state};

/// Sends every drone to sector 0 and straight back, rendering both tiers' prompts on the way.
struct Render {
    prompts: PromptSet,
    global: Vec<String>,
    on_device: Vec<String>,
}

impl Policy for Render {
    fn name(&self) -> &str {
        "render"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        let state = global_state(obs, drone, Vec::new()).unwrap();
        self.global
            .push(self.prompts.render("global", &state).unwrap());
        SectorDecision::Sector(SectorId(0))
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let state = on_device_state(obs, drone, 16, Vec::new()).unwrap();
        self.on_device
            .push(self.prompts.render("on_device", &state).unwrap());
        StopDecision::ReturnToBase
    }
}

fn prompts(deadline_s: Option<f64>) -> (String, String) {
    let mut s = Scenario::paper();
    s.customers.deadline_s = deadline_s;
    let mut r = Render {
        prompts: PromptSet::builtin(),
        global: Vec::new(),
        on_device: Vec::new(),
    };
    Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut r);
    (r.global.join("\n"), r.on_device.join("\n"))
}

#[test]
fn with_a_deadline_both_tiers_see_the_time_left() {
    let (global, on_device) = prompts(Some(600.0));
    assert!(global.contains("most urgent order due in "), "{global}");
    assert!(on_device.contains(", due in "), "{on_device}");
}

#[test]
fn an_order_past_its_deadline_is_shown_late() {
    let (global, on_device) = prompts(Some(1.0));
    assert!(global.contains(" s late"), "{global}");
    assert!(on_device.contains(" s late"), "{on_device}");
}

#[test]
fn without_a_deadline_the_prompts_say_nothing_of_one() {
    let (global, on_device) = prompts(None);
    for p in [&global, &on_device] {
        assert!(!p.contains("due in") && !p.contains(" s late"), "{p}");
    }
}
