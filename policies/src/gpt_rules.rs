//! `gpt_rules`: the GPT tiers behind the shield's hard layer (no learned layer).
//!
//! Every proposal is checked; one that breaks a constraint is replaced by the hard layer's
//! fallback, and the override and its reasons enter the GPT replay buffer, so the next prompts
//! show the model what was replaced and why.

use super::gpt::{GptPlanner, describe};
use crate::PolicyStats;
use crate::note::RulesNote;
use crate::registry::{Family, PolicyDescriptor};
use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, SectorDecision, StopDecision};
use safegpt_engine::policy::{PolicyData, Wrapper};
use safegpt_llm::request::Tier;
use safegpt_shield::hard::{Filtered, HardShield, RuleSet};

/// `gpt_rules`'s registry entry.
pub(crate) const DESCRIPTOR: PolicyDescriptor = PolicyDescriptor {
    name: "gpt_rules",
    summary: "the GPT tiers behind the shield's hard layer",
    family: Family::Llm { hard_layer: true },
    colour: (0, 158, 115),
    build: |b| {
        let mut rules = RuleSet::default();
        if let Some(on) = b.params.shield.no_progress {
            rules.no_progress = on;
        }
        Ok(Box::new(GptRules::with_rules(
            crate::parts::gpt_tiers(b)?,
            rules,
        )))
    },
};

/// GPT + hard shield.
pub struct GptRules {
    planner: GptPlanner,
    shield: HardShield,
    note: Option<RulesNote>,
}

impl GptRules {
    /// `gpt_rules` over a planner, every rule on.
    pub fn new(planner: GptPlanner) -> GptRules {
        GptRules::with_rules(planner, RuleSet::default())
    }

    /// `gpt_rules` over a planner with the hard layer's `rules`.
    pub fn with_rules(planner: GptPlanner, rules: RuleSet) -> GptRules {
        GptRules {
            planner,
            shield: HardShield::new(rules),
            note: None,
        }
    }

    fn finish<T: std::fmt::Display + Copy>(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        tier: Tier,
        proposal: String,
        f: &Filtered<T>,
    ) -> T {
        let reasons: Vec<&'static str> = f.violations.iter().map(|v| v.name()).collect();
        let reason = f.overridden.then(|| reasons.join(", "));
        self.note = Some(RulesNote {
            tier,
            raw: self.planner.last_raw.clone(),
            stand_in: self.planner.last_stand_in,
            proposal: proposal.clone(),
            violations: reasons,
            overridden: f.overridden,
            executed: f.action.to_string(),
        });
        self.planner.remember(obs, drone, tier, proposal, reason);
        f.action
    }
}

impl Wrapper for GptRules {
    type Inner = GptPlanner;

    fn wrapper_end(&mut self) {
        self.shield.end_episode();
    }

    fn inner(&self) -> &Self::Inner {
        &self.planner
    }

    fn inner_mut(&mut self) -> &mut Self::Inner {
        &mut self.planner
    }

    fn wrapper_name(&self) -> &str {
        DESCRIPTOR.name
    }

    fn wrap_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        let p = self.planner.propose_sector(obs, drone);
        let f = self.shield.filter_sector(obs, drone, &p);
        let action = self.finish(obs, drone, Tier::Global, describe(&p), &f);
        self.planner.took_off(obs, drone, action);
        action
    }

    fn wrap_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let p = self.planner.propose_stop(obs, drone);
        let planned = self.planner.route_next(obs, drone);
        let f = self.shield.filter_stop_on_route(obs, drone, &p, planned);
        self.finish(obs, drone, Tier::OnDevice, describe(&p), &f)
    }

    fn wrap_note(&mut self) -> Option<PolicyData> {
        self.note.take().map(PolicyData::new)
    }

    fn wrap_stats(&self) -> Option<PolicyData> {
        Some(PolicyData::new(PolicyStats {
            shield: Some(self.shield.stats.clone()),
            ..self.planner.stats()
        }))
    }
}
