//! The synthetic GPT stand-in behaves like a planner, not like greedy plus noise, and every
//! policy meets the same one:
//! - its draws are paired across policies: drone `i`'s `k`-th call at a tier draws the same
//!   numbers under `gpt_only`, `gpt_rules` and `safegpt` on the same seed, before and after
//!   the policies' flights diverge (broken on purpose, one stream for every call as before
//!   issue 17, the test fails);
//! - it reads its memory: overrides it is shown lower the rate of that kind of mistake, and
//!   showing no memory switches that off (broken on purpose, the memory unread, it fails);
//! - its habits change what is flown: without them and without hallucinations it flies as
//!   `greedy` does, with them it does not.

use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_llm::prompt::PromptSet;
use safegpt_llm::synthetic::{HallucinationRates, PlannerStyle, Synthetic};
use safegpt_llm::{Backend, Call, Completion, LlmConfig, LlmError, TierState};
use safegpt_policies::{GptOnly, GptPlanner, GptRules, PolicyContext, SafeGpt, build_learned};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// (tier, drone, k) -> the draws of that call, and the answers in call order.
#[derive(Default)]
struct Log {
    draws: BTreeMap<(&'static str, u32, u64), Vec<f64>>,
    answers: Vec<((&'static str, u32, u64), String)>,
}

/// The synthetic model, logging every call's draws.
struct Logged {
    inner: Synthetic,
    calls: BTreeMap<(&'static str, u32), u64>,
    log: Arc<Mutex<Log>>,
}

impl Backend for Logged {
    fn describe(&self) -> String {
        "logged synthetic".into()
    }

    fn complete(&mut self, call: &Call<'_>) -> Result<Completion, LlmError> {
        let (tier, drone) = match call.state {
            TierState::Global(s) => ("global", s.drone.id),
            TierState::OnDevice(s) => ("on_device", s.drone.id),
        };
        let k = self.calls.entry((tier, drone)).or_insert(0);
        let key = (tier, drone, *k);
        *k += 1;
        let out = self.inner.complete(call)?;
        let mut log = self.log.lock().unwrap();
        log.draws.insert(key, self.inner.last_draws().to_vec());
        log.answers.push((key, out.content.clone()));
        Ok(out)
    }
}

fn run(s: &Scenario, policy: &str, rates: &HallucinationRates) -> Log {
    let log = Arc::new(Mutex::new(Log::default()));
    let cfg = LlmConfig::default();
    let planner = GptPlanner::new(
        Box::new(Logged {
            inner: Synthetic::new(s.seed, rates.clone(), PlannerStyle::default()),
            calls: BTreeMap::new(),
            log: log.clone(),
        }),
        PromptSet::builtin(),
        cfg.global,
        cfg.on_device,
        cfg.memory_in_prompt,
        cfg.max_customers,
    );
    let mut p: Box<dyn Policy> = match policy {
        "gpt_only" => Box::new(GptOnly::new(planner)),
        "gpt_rules" => Box::new(GptRules::new(planner)),
        "safegpt" => {
            let mut s = s.clone();
            s.policy.name = "safegpt".into();
            let layer = build_learned(&s, &PolicyContext::default()).unwrap();
            Box::new(SafeGpt::new(planner, layer))
        }
        other => panic!("{other}"),
    };
    let _ = Simulation::new(s, SimOptions::default())
        .unwrap()
        .run_to_end(p.as_mut());
    drop(p);
    Arc::try_unwrap(log).ok().unwrap().into_inner().unwrap()
}

#[test]
fn every_policy_sees_the_same_draws_at_the_same_decision_of_the_same_drone() {
    let mut rates = HallucinationRates::uniform(0.1);
    rates.malformed = 0.02;
    for seed in [1, 4] {
        let mut s = Scenario::paper();
        s.seed = seed;
        let logs: Vec<(&str, Log)> = ["gpt_only", "gpt_rules", "safegpt"]
            .into_iter()
            .map(|p| (p, run(&s, p, &rates)))
            .collect();
        let (base_name, base) = &logs[0];
        for (name, other) in &logs[1..] {
            // The policies fly differently: their call sequences part somewhere.
            let parted = base
                .answers
                .iter()
                .zip(&other.answers)
                .position(|(a, b)| a != b)
                .expect("the shield changes what is flown");
            let common: Vec<_> = base
                .draws
                .keys()
                .filter(|k| other.draws.contains_key(k))
                .collect();
            assert!(
                common.len() > parted + 50,
                "seed {seed}: {name} shares {} calls with {base_name}, parted at {parted}",
                common.len()
            );
            for key in common {
                assert_eq!(
                    base.draws[key], other.draws[key],
                    "seed {seed}: {base_name} and {name} drew differently at {key:?} (parted at call {parted})"
                );
            }
        }
    }
}

fn report(
    policy: &str,
    rates: HallucinationRates,
    style: PlannerStyle,
    memory: usize,
) -> safegpt_engine::report::EpisodeReport {
    let mut s = Scenario::paper();
    s.policy.name = policy.into();
    let mut ctx = PolicyContext::default();
    ctx.llm.synthetic = rates;
    ctx.llm.style = style;
    ctx.llm.memory_in_prompt = memory;
    safegpt_lab::run::run_episode(&s, SimOptions::default(), &ctx)
        .expect("runs")
        .report
}

fn injected(r: &safegpt_engine::report::EpisodeReport, kind: &str) -> u64 {
    r.policy_stats["backend_stats"]["hallucinations"][kind]["injected"]
        .as_u64()
        .unwrap_or(0)
}

#[test]
fn overrides_it_remembers_make_the_same_mistake_rarer() {
    let mut rates = HallucinationRates::uniform(0.0);
    rates.duplicate_visit = 0.3;
    let with = |factor: f64, memory: usize| {
        let style = PlannerStyle {
            memory_factor: factor,
            ..PlannerStyle::default()
        };
        injected(
            &report("gpt_rules", rates.clone(), style, memory),
            "duplicate_visit",
        )
    };
    let unread = with(1.0, 5);
    let read = with(0.0, 5);
    let hidden = with(0.0, 0);
    assert!(
        read * 10 < unread * 8,
        "remembered overrides should cut duplicate visits: {read} with the memory read, {unread} unread"
    );
    assert!(
        hidden * 10 > unread * 8,
        "with no memory shown the factor has nothing to act on: {hidden} vs {unread}"
    );
}

#[test]
fn its_habits_change_what_is_flown() {
    let none = HallucinationRates::uniform(0.0);
    let greedy = report("greedy", none.clone(), PlannerStyle::default(), 5);
    let argmin = report("gpt_only", none.clone(), PlannerStyle::argmin(), 5);
    let habits = report("gpt_only", none, PlannerStyle::default(), 5);
    // Without habits the stand-in's choices are greedy's up to rounding in its state (whole
    // metres, the listed customers): within 0.1 %.
    let gap = |r: &safegpt_engine::report::EpisodeReport| {
        (r.total_distance_m - greedy.total_distance_m).abs() / greedy.total_distance_m
    };
    assert!(gap(&argmin) < 0.001, "argmin: {}", argmin.total_distance_m);
    assert_eq!(argmin.delivered, greedy.delivered);
    assert!(
        gap(&habits) > 0.02,
        "habits: {} m, greedy: {} m",
        habits.total_distance_m,
        greedy.total_distance_m
    );
}
