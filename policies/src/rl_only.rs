//! `rl_only`: the learned layer alone, with no GPT: the actor picks among the admissible
//! candidates (so the hard layer's guarantee holds), the safety critic overrides `Q_c > b`.

use crate::note::{LearnedNote, rounded_cost};
use crate::parts::learned_layer;
use crate::registry::{Family, PolicyDescriptor};
use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, Policy, PolicyData, SectorDecision, StopDecision};
use safegpt_shield::learned::LearnedLayer;
use safegpt_shield::learned::features::Action;

/// `rl_only`'s registry entry.
pub(crate) const DESCRIPTOR: PolicyDescriptor = PolicyDescriptor {
    name: "rl_only",
    summary: "the learned layer alone behind the hard layer; no LLM",
    family: Family::Learned {
        over_llm: false,
        built_in_checkpoint: include_str!("../../checkpoints/paper_rl_only.json"),
        seat: |b, seat, screen| {
            let layer = learned_layer(b)?.with_seat(seat).with_screen(screen);
            Ok(Box::new(RlOnly::new(layer)))
        },
    },
    colour: (204, 121, 167),
    build: |b| Ok(Box::new(RlOnly::new(learned_layer(b)?))),
};

/// The learned layer as the whole policy.
pub struct RlOnly {
    layer: LearnedLayer,
    note: Option<LearnedNote>,
}

impl RlOnly {
    /// `rl_only` over a learned layer.
    pub fn new(layer: LearnedLayer) -> RlOnly {
        RlOnly { layer, note: None }
    }

    /// The learned layer (for training loops that collect its transitions).
    pub fn layer_mut(&mut self) -> &mut LearnedLayer {
        &mut self.layer
    }
}

impl Policy for RlOnly {
    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        let d = self.layer.sector(obs, drone, None);
        self.note = Some(LearnedNote {
            picked: d.picked,
            q_cost: rounded_cost(d.actor_qc),
        });
        match d.action {
            Action::Sector(a) => a,
            Action::Stop(_) => SectorDecision::Idle,
        }
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let d = self.layer.stop(obs, drone, None);
        self.note = Some(LearnedNote {
            picked: d.picked,
            q_cost: rounded_cost(d.actor_qc),
        });
        match d.action {
            Action::Stop(a) => a,
            Action::Sector(_) => StopDecision::ReturnToBase,
        }
    }

    fn decision_note(&mut self) -> Option<PolicyData> {
        self.note.take().map(PolicyData::new)
    }

    fn episode_end(&mut self) {
        self.layer.end();
    }

    fn episode_stats(&self) -> Option<PolicyData> {
        Some(PolicyData::new(crate::PolicyStats {
            learned: Some(self.layer.stats.clone()),
            ..Default::default()
        }))
    }
}
