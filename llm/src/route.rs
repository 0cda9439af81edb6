//! One server per tier: the Global tier's calls go to one backend and the On-Device tier's to
//! another, so each server keeps its own tier's prompt prefix cached (the two tiers alternate,
//! and a llama.cpp server holds one prompt state). Set by `[llm.global] base_url` or
//! `[llm.on_device] base_url` (`docs/llm.md`).

use super::LlmError;
use super::backend::{Backend, Call, Completion};
use super::request::Tier;

/// Sends each call to its tier's backend; answers keep the calls' order.
pub struct TierRouter {
    global: Box<dyn Backend>,
    on_device: Box<dyn Backend>,
}

impl TierRouter {
    /// `global` answers the Global tier, `on_device` the On-Device tier.
    pub fn new(global: Box<dyn Backend>, on_device: Box<dyn Backend>) -> TierRouter {
        TierRouter { global, on_device }
    }

    fn of(&mut self, tier: Tier) -> &mut Box<dyn Backend> {
        match tier {
            Tier::Global => &mut self.global,
            Tier::OnDevice => &mut self.on_device,
        }
    }
}

impl Backend for TierRouter {
    fn describe(&self) -> String {
        format!(
            "global {}, on_device {}",
            self.global.describe(),
            self.on_device.describe()
        )
    }

    fn complete(&mut self, call: &Call<'_>) -> Result<Completion, LlmError> {
        self.of(call.state.tier()).complete(call)
    }

    fn concurrency(&self) -> usize {
        self.global.concurrency().min(self.on_device.concurrency())
    }

    fn complete_many(&mut self, calls: &[Call<'_>]) -> Vec<Result<Completion, LlmError>> {
        let mut answers: Vec<Option<Result<Completion, LlmError>>> =
            (0..calls.len()).map(|_| None).collect();
        for tier in [Tier::Global, Tier::OnDevice] {
            let idx: Vec<usize> = (0..calls.len())
                .filter(|&i| calls[i].state.tier() == tier)
                .collect();
            if idx.is_empty() {
                continue;
            }
            let mine: Vec<Call<'_>> = idx.iter().map(|&i| calls[i]).collect();
            for (i, a) in idx.into_iter().zip(self.of(tier).complete_many(&mine)) {
                answers[i] = Some(a);
            }
        }
        answers
            .into_iter()
            .map(|a| {
                a.unwrap_or_else(|| {
                    Err(LlmError::BadReply {
                        url: "tier router".into(),
                        detail: "a call went unanswered".into(),
                    })
                })
            })
            .collect()
    }

    fn finish(&mut self) -> Result<(), LlmError> {
        let g = self.global.finish();
        let d = self.on_device.finish();
        g.and(d)
    }

    fn stats(&self) -> serde_json::Value {
        serde_json::json!({ "global": self.global.stats(), "on_device": self.on_device.stats() })
    }
}
