//! `safegpt`: the GPT tiers behind both layers of the shield, as in the paper.
//!
//! 1. The GPT proposes.
//! 2. The hard layer checks the proposal against the safety constraints (validity, battery,
//!    duplicate visit, capacity); a proposal that breaks one is rejected (`rule` override).
//! 3. The learned layer picks among the admissible candidates (the proposal among them when
//!    it survived), trading reward, the Lagrangian-weighted soft costs and the deviation
//!    penalty `η`; if its choice has `Q_c > b` the safety critic replaces it (`critic`
//!    override). Choosing other than a surviving proposal is an `actor` override.
//!
//! With `follow_route` the hard layer's fallback tries the fleet plan's next stop first and
//! the learned layer measures its detour cost against the drone's trip in the plan
//! ([`LearnedLayer::stop_on_route`]).
//!
//! Every candidate is admissible, so whatever the learned layer does the hard layer's
//! guarantee holds. Overrides and their reasons enter the GPT replay buffer.

use super::gpt::{GptPlanner, Proposal, describe};
use crate::PolicyStats;
use crate::note::{SafeGptNote, rounded_cost};
use crate::parts::{gpt_tiers, learned_layer};
use crate::registry::{Family, PolicyDescriptor};
use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, SectorDecision, StopDecision};
use safegpt_engine::policy::{PolicyData, Wrapper};
use safegpt_llm::request::Tier;
use safegpt_shield::hard::{HardShield, RuleSet};
use safegpt_shield::learned::agent::Picked;
use safegpt_shield::learned::features::Action;
use safegpt_shield::learned::{Decided, LearnedLayer};
use serde::Serialize;

/// Overrides by the layer that made them.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(default)]
pub struct OverrideCounts {
    /// The proposal broke a safety constraint.
    pub rule: u64,
    /// The learned layer's choice had `Q_c > b` and the critic replaced it.
    pub critic: u64,
    /// The actor preferred another admissible candidate.
    pub actor: u64,
}

/// `safegpt`'s registry entry.
pub(crate) const DESCRIPTOR: PolicyDescriptor = PolicyDescriptor {
    name: "safegpt",
    summary: "the GPT tiers behind both shield layers (hard rules and the learned layer)",
    family: Family::Learned {
        over_llm: true,
        built_in_checkpoint: include_str!("../../checkpoints/paper_safegpt.json"),
        seat: |b, seat, screen| {
            let layer = learned_layer(b)?.with_seat(seat).with_screen(screen);
            Ok(Box::new(SafeGpt::new(gpt_tiers(b)?, layer)))
        },
    },
    colour: (0, 114, 178),
    build: |b| Ok(Box::new(SafeGpt::new(gpt_tiers(b)?, learned_layer(b)?))),
};

/// GPT + hard layer + learned layer.
pub struct SafeGpt {
    planner: GptPlanner,
    shield: HardShield,
    layer: LearnedLayer,
    overrides: OverrideCounts,
    note: Option<SafeGptNote>,
}

impl SafeGpt {
    /// `safegpt` over a planner and a learned layer.
    pub fn new(planner: GptPlanner, layer: LearnedLayer) -> SafeGpt {
        SafeGpt {
            planner,
            shield: HardShield::new(RuleSet::safety_only()),
            layer,
            overrides: OverrideCounts::default(),
            note: None,
        }
    }

    /// The learned layer (for training loops that collect its transitions).
    pub fn layer_mut(&mut self) -> &mut LearnedLayer {
        &mut self.layer
    }

    #[allow(clippy::too_many_arguments)]
    fn settle<T: std::fmt::Display + PartialEq + Copy>(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        tier: Tier,
        proposal: &Proposal<T>,
        rule_reasons: Vec<&'static str>,
        rule_override: bool,
        decided: &Decided,
        executed: String,
    ) {
        let layer = if rule_override {
            self.overrides.rule += 1;
            Some("rule")
        } else if matches!(proposal, Proposal::Action(_)) && !decided.is_proposal {
            if decided.picked == Picked::CriticOverride {
                self.overrides.critic += 1;
                Some("critic")
            } else {
                self.overrides.actor += 1;
                Some("actor")
            }
        } else {
            None
        };
        let reason = match layer {
            Some("rule") => Some(rule_reasons.join(", ")),
            Some("critic") => Some(format!(
                "safety critic: expected cost {:.2} above b = {:.2}",
                decided.actor_qc,
                self.layer.threshold()
            )),
            Some(_) => Some(format!("learned layer preferred {executed}")),
            None => None,
        };
        let proposal = describe(proposal);
        self.planner
            .remember(obs, drone, tier, proposal.clone(), reason);
        self.note = Some(SafeGptNote {
            tier,
            raw: String::new(),
            stand_in: false,
            proposal,
            violations: rule_reasons,
            layer,
            executed,
            q_cost: rounded_cost(decided.actor_qc),
        });
    }
}

impl Wrapper for SafeGpt {
    type Inner = GptPlanner;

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
        let admissible = match p {
            Proposal::Action(a) if !f.overridden => Some(a),
            _ => None,
        };
        self.layer.set_hard_override(f.overridden);
        let d = self.layer.sector(obs, drone, admissible);
        let action = match d.action {
            Action::Sector(a) => a,
            Action::Stop(_) => SectorDecision::Idle,
        };
        let reasons = f.violations.iter().map(|v| v.name()).collect();
        self.settle(
            obs,
            drone,
            Tier::Global,
            &p,
            reasons,
            f.overridden,
            &d,
            action.to_string(),
        );
        self.planner.took_off(obs, drone, action);
        action
    }

    fn wrap_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let p = self.planner.propose_stop(obs, drone);
        let planned = self.planner.route_next(obs, drone);
        let f = self.shield.filter_stop_on_route(obs, drone, &p, planned);
        let admissible = match p {
            Proposal::Action(a) if !f.overridden => Some(a),
            _ => None,
        };
        let trip = self.planner.route_trip(drone);
        self.layer.set_hard_override(f.overridden);
        let d =
            self.layer
                .stop_on_route_with(obs, drone, admissible, trip, &mut self.shield.routes);
        let action = match d.action {
            Action::Stop(a) => a,
            Action::Sector(_) => StopDecision::ReturnToBase,
        };
        let reasons = f.violations.iter().map(|v| v.name()).collect();
        self.settle(
            obs,
            drone,
            Tier::OnDevice,
            &p,
            reasons,
            f.overridden,
            &d,
            action.to_string(),
        );
        action
    }

    fn wrap_note(&mut self) -> Option<PolicyData> {
        let mut note = self.note.take()?;
        note.raw.clone_from(&self.planner.last_raw);
        note.stand_in = self.planner.last_stand_in;
        Some(PolicyData::new(note))
    }

    fn wrap_stats(&self) -> Option<PolicyData> {
        let mut shield = self.shield.stats.clone();
        shield.executed_violations = self.layer.stats.executed_safety_violations;
        Some(PolicyData::new(PolicyStats {
            shield: Some(shield),
            learned: Some(self.layer.stats.clone()),
            overrides: Some(self.overrides.clone()),
            ..self.planner.stats()
        }))
    }

    fn wrapper_end(&mut self) {
        self.layer.end();
        self.shield.end_episode();
    }
}
