//! The parts several policies are built from, out of typed parameters: the two GPT tiers
//! (`gpt_only`, `gpt_rules`, `safegpt`) and the learned layer (`safegpt`, `rl_only`).

use crate::registry::Build;
use crate::{GptPlanner, PolicyError, checkpoint_file, make_backend, registry};
use safegpt_llm::prompt::PromptSet;
use safegpt_shield::learned::{LearnedLayer, TrainedOn};

/// The two GPT tiers: the context's LLM settings with the scenario's LLM parameters applied,
/// their templates and their backend.
pub(crate) fn gpt_tiers(b: &Build<'_>) -> Result<GptPlanner, PolicyError> {
    let mut cfg = b.ctx.llm.clone();
    cfg.apply_params(&b.params.llm, &b.ctx.scenario_dir);
    let prompts = PromptSet::with_files(
        cfg.global_template.as_deref(),
        cfg.on_device_template.as_deref(),
    )?;
    let backend = make_backend(&cfg, b.scenario, &prompts)?;
    let planner = GptPlanner::new(
        backend,
        prompts,
        cfg.global.clone(),
        cfg.on_device.clone(),
        cfg.memory_in_prompt,
        cfg.max_customers,
    );
    Ok(if cfg.follow_route {
        planner.with_fleet_plan()
    } else {
        planner
    })
}

/// The learned layer of the policy the scenario names: the checkpoint its parameters name
/// (relative to the scenario's folder), else the policy's built-in one; `override_threshold`
/// replaces the checkpoint's `b`. A checkpoint trained for another policy is refused; one
/// trained on another scenario is used, and what differs is recorded in the layer's stats.
pub(crate) fn learned_layer(b: &Build<'_>) -> Result<LearnedLayer, PolicyError> {
    let name = b.scenario.policy.name.as_str();
    let typed = &b.params.learned;
    let mut checkpoint = match &typed.checkpoint {
        Some(path) => checkpoint_file::load(&b.ctx.scenario_dir.join(path))?,
        None => registry::built_in_checkpoint(name).ok_or_else(|| {
            PolicyError::CheckpointKind(format!(
                "`{name}` has no built-in checkpoint; name one with `checkpoint = \"file.json\"`"
            ))
        })??,
    };
    if checkpoint.policy != name {
        return Err(PolicyError::CheckpointKind(format!(
            "the checkpoint {} was trained for `{}`, not `{name}`; train one with `safegpt train --policy {name}`",
            typed.checkpoint.as_deref().unwrap_or("(built-in)"),
            checkpoint.policy
        )));
    }
    if let Some(threshold) = typed.override_threshold {
        checkpoint.agent.config.override_threshold = threshold;
    }
    if let Some(on) = typed.future_cost {
        checkpoint.agent.set_future_cost(on);
    }
    if let Some(share) = typed.late_reward {
        checkpoint.reward.late_delivery = share;
    }
    let differs = checkpoint
        .trained_on
        .differences(&safegpt_engine::scenario::Fingerprint::of(b.scenario))
        .into_iter()
        .map(String::from)
        .collect();
    let trained_on = TrainedOn {
        scenario: checkpoint.scenario.clone(),
        differs,
        upgraded_from: checkpoint.upgraded_from.clone(),
    };
    Ok(LearnedLayer::new(
        std::sync::Arc::new(checkpoint.agent),
        checkpoint.reward,
        safegpt_shield::learned::features::Scale::of(b.scenario),
    )
    .trained_on(trained_on))
}
