//! The learned layer: checkpoints, the override rule, determinism of training at any thread
//! count, and that updates actually fit the critics.

use crate::common;
use common::synthetic as ctx;

use rand_pcg::Pcg64Mcg;
use safegpt_engine::policy::StopDecision;
use safegpt_engine::scenario::Scenario;
use safegpt_lab::train::{TrainOptions, train};
use safegpt_shield::learned::agent::{Agent, AgentConfig, OverrideRule, Picked};
use safegpt_shield::learned::buffer::Transition;
use safegpt_shield::learned::checkpoint::Checkpoint;
use safegpt_shield::learned::features::{
    Action, COST_CHANNELS, Candidate, FEATURES, LATENESS, RewardSpec,
};

fn small() -> Scenario {
    let mut s = Scenario::paper();
    s.fleet[0].count = 3;
    s.customers.generated[0].count = Some(20);
    s
}

fn options(episodes: u64, policy: &str) -> TrainOptions {
    TrainOptions {
        episodes,
        seed: Some(7),
        policy: policy.into(),
        config: AgentConfig {
            episodes_per_iteration: 4,
            ..AgentConfig::default()
        },
        reward: RewardSpec::default(),
        init: None,
    }
}

fn train_with_threads(threads: usize, policy: &str) -> (Checkpoint, String) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let (c, logs) = pool
        .install(|| train(&small(), &ctx(0.1), &options(12, policy), |_| {}))
        .unwrap();
    assert_eq!(logs.len(), 3, "12 episodes in iterations of 4");
    let log = serde_json::to_string(&logs).unwrap();
    (c, log)
}

#[test]
fn training_is_identical_at_any_thread_count() {
    for policy in ["safegpt", "rl_only"] {
        let (a, log_a) = train_with_threads(1, policy);
        let (b, log_b) = train_with_threads(2, policy);
        assert_eq!(a.to_json(), b.to_json(), "{policy}");
        assert_eq!(log_a, log_b, "{policy}");
        // The agent training started from: the same run with no episode.
        let (start, _) = train(&small(), &ctx(0.1), &options(0, policy), |_| {}).unwrap();
        assert_eq!(start.episodes, 0);
        assert_ne!(
            a.agent.actor.flat(),
            start.agent.actor.flat(),
            "{policy}: training moved the actor"
        );
        assert_ne!(
            a.agent.q_reward.flat(),
            start.agent.q_reward.flat(),
            "{policy}: training moved the reward critic"
        );
    }
}

#[test]
fn checkpoints_round_trip_bit_for_bit_and_bad_ones_are_refused() {
    let (c, _) = train_with_threads(2, "safegpt");
    let dir = std::env::temp_dir().join(format!("safegpt-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("c.json");
    safegpt_policies::checkpoint_file::save(&c, &path).unwrap();
    let back = safegpt_policies::checkpoint_file::load(&path).unwrap();
    assert_eq!(back, c);
    assert_eq!(back.agent.actor.flat(), c.agent.actor.flat());

    std::fs::write(&path, "{ not json").unwrap();
    let e = safegpt_policies::checkpoint_file::load(&path)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("c.json") && e.contains("not a valid checkpoint"),
        "{e}"
    );

    let wrong = c
        .to_json()
        .replace(safegpt_shield::learned::checkpoint::FORMAT, "other/9");
    let e = Checkpoint::from_json(&wrong, "x").unwrap_err().to_string();
    assert!(e.contains("other/9"), "{e}");

    let missing = safegpt_policies::checkpoint_file::load(&dir.join("missing.json"))
        .unwrap_err()
        .to_string();
    assert!(missing.contains("missing.json"), "{missing}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_built_in_checkpoints_load() {
    for p in ["safegpt", "rl_only"] {
        let c = safegpt_policies::registry::built_in_checkpoint(p)
            .unwrap()
            .unwrap();
        assert_eq!(c.policy, p);
        assert_eq!(c.episodes, 10_000);
    }
    assert!(safegpt_policies::registry::built_in_checkpoint("greedy").is_none());
}

fn candidate(action: StopDecision, cost: f64, is_proposal: bool) -> Candidate {
    let mut features = [0.0; FEATURES];
    features[12] = f64::from(u8::from(is_proposal));
    features[18] = cost;
    Candidate {
        action: Action::Stop(action),
        features,
        reward: 0.0,
        costs: [cost, 0.0, 0.0, 0.0, 0.0],
        is_proposal,
    }
}

#[test]
fn the_safety_critic_overrides_choices_above_b_and_only_those() {
    let mut agent = Agent::new(AgentConfig::default(), &mut Pcg64Mcg::new(3));
    // A neutral actor: only the trust prior speaks, so it picks the GPT's proposal.
    agent.actor.w2.fill(0.0);
    agent.q_cost.w2.fill(0.0);
    let cands = [
        candidate(
            StopDecision::MoveToCustomer(safegpt_engine::ids::CustomerId(4)),
            1.0,
            true,
        ),
        candidate(StopDecision::ReturnToBase, 0.0, false),
    ];
    // The paper's absolute rule `Q_c > b`.
    agent.config.override_rule = OverrideRule::Absolute;
    agent.config.override_threshold = 0.8;
    let c = agent.choose(&cands, None);
    assert_eq!((c.index, c.picked), (1, Picked::CriticOverride));
    assert!((c.actor_qc - 1.0).abs() < 1e-12);
    agent.config.override_threshold = 1.5;
    let c = agent.choose(&cands, None);
    assert_eq!((c.index, c.picked), (0, Picked::Actor));
    // A learned future cost on every candidate: none is within b, the cheapest is taken.
    agent.q_cost.b2[0] = 5.0;
    let c = agent.choose(&cands, None);
    assert_eq!((c.index, c.picked), (1, Picked::CriticOverride));
    // The default rule compares with the cheapest productive candidate: a cost-to-go shared
    // by every candidate no longer overrides, the immediate excess of 1 still does.
    agent.config.override_rule = OverrideRule::Excess;
    agent.config.override_threshold = 0.8;
    // Returning home is not productive, so it does not set the bar: the proposal stands.
    let mut more = cands.to_vec();
    more[0].features[8] = 1.0;
    let c = agent.choose(&more, None);
    assert_eq!((c.index, c.picked), (0, Picked::Actor));
    // Another customer at no cost does: the proposal's excess of 1 overrides.
    let mut other = candidate(
        StopDecision::MoveToCustomer(safegpt_engine::ids::CustomerId(5)),
        0.0,
        false,
    );
    other.features[8] = 1.0;
    more.push(other);
    let c = agent.choose(&more, None);
    assert_eq!(c.picked, Picked::CriticOverride);
    assert_ne!(c.index, 0);
    agent.config.override_threshold = 1.5;
    let c = agent.choose(&more, None);
    assert_eq!((c.index, c.picked), (0, Picked::Actor));
}

/// A candidate whose only distinctive feature is column `tag` (0-7 are the drone's state).
fn tagged(action: StopDecision, tag: usize, cost: f64, is_proposal: bool) -> Candidate {
    let mut c = candidate(action, cost, is_proposal);
    c.features[tag] = 1.0;
    c
}

#[test]
fn updates_fit_the_reward_critic_to_a_fixed_batch() {
    let mut agent = Agent::new(AgentConfig::default(), &mut Pcg64Mcg::new(5));
    let mut batch = Vec::new();
    for i in 0..32 {
        let cands = [
            candidate(StopDecision::ReturnToBase, 0.0, false),
            candidate(StopDecision::Idle, f64::from(i % 2), true),
        ];
        let mut t = Transition::open(&cands, (i % 2) as usize);
        t.reward = if i % 2 == 0 { 1.0 } else { -1.0 };
        t.done = true;
        batch.push(t);
    }
    let refs: Vec<&Transition> = batch.iter().collect();
    let first = agent.update(&refs);
    let mut last = first;
    for _ in 0..400 {
        last = agent.update(&refs);
    }
    assert!(
        last[0] < 0.1 * first[0],
        "reward critic {first:?} -> {last:?}"
    );
    assert_eq!(COST_CHANNELS, 5);
}

/// The cost critic learns the cost-to-go `G`: a stop that costs nothing now but leads to a
/// state whose only action costs 1 gets `G ≈ γ_c`, and that learned `G` alone, with zero
/// immediate cost, makes the override replace the GPT's proposal; with `G` switched off in the
/// trained agent the proposal stands. Without the updates (the mechanism switched off) `G`
/// stays near its initial value and the proposal stands.
#[test]
fn a_learned_cost_to_go_alone_triggers_the_override() {
    use safegpt_engine::ids::CustomerId;
    // The summed rule, whose one threshold b = 0.5 is set below.
    let config = AgentConfig {
        override_rule: OverrideRule::Excess,
        ..AgentConfig::default()
    };
    let fresh = Agent::new(config, &mut Pcg64Mcg::new(11));
    let mut agent = fresh.clone();
    let risky = tagged(StopDecision::MoveToCustomer(CustomerId(1)), 0, 0.0, true);
    let calm = tagged(StopDecision::MoveToCustomer(CustomerId(2)), 1, 0.0, false);
    let trap = tagged(StopDecision::ReturnToBase, 2, 1.0, false);
    let mut batch = Vec::new();
    for _ in 0..8 {
        // risky -> a state whose only action costs 1.
        let mut t = Transition::open(&[risky.clone(), calm.clone()], 0);
        t.next_features = safegpt_shield::learned::buffer::rows(std::slice::from_ref(&trap));
        batch.push(t);
        // calm and the trap end the episode.
        let mut t = Transition::open(&[risky.clone(), calm.clone()], 1);
        t.done = true;
        batch.push(t);
        let mut t = Transition::open(std::slice::from_ref(&trap), 0);
        t.done = true;
        batch.push(t);
    }
    let refs: Vec<&Transition> = batch.iter().collect();
    for _ in 0..600 {
        agent.update(&refs);
    }
    let g = |a: &Agent, c: &Candidate| {
        let x = ndarray::Array2::from_shape_vec((1, FEATURES), c.features.to_vec()).unwrap();
        a.cost_values(x.view()).row(0).sum()
    };
    let gamma = agent.config.cost_gamma;
    assert!(
        (g(&agent, &risky) - gamma).abs() < 0.1,
        "Q_c(risky) = {} should approach γ_c = {gamma}",
        g(&agent, &risky)
    );
    assert!(g(&agent, &calm) < 0.2, "Q_c(calm) = {}", g(&agent, &calm));
    // Only the trust prior speaks for the actor: it picks the GPT's proposal.
    let mut trained = agent.clone();
    trained.actor.w2.fill(0.0);
    trained.config.override_threshold = 0.5;
    let cands = [risky.clone(), calm.clone()];
    let c = trained.choose(&cands, None);
    assert_eq!(risky.costs, [0.0; COST_CHANNELS], "no immediate cost");
    assert_eq!(
        (c.index, c.picked),
        (1, Picked::CriticOverride),
        "G alone overrides"
    );
    // The same trained agent with G switched off (`future_cost = false`): Q_c is the
    // immediate cost, 0, and the proposal stands.
    let mut g_off = trained.clone();
    g_off.set_future_cost(false);
    assert!(g(&g_off, &risky).abs() < 1e-12, "Q_c = c = 0 without G");
    let c = g_off.choose(&cands, None);
    assert_eq!((c.index, c.picked), (0, Picked::Actor), "no G, no override");
    let mut untrained = fresh;
    untrained.actor.w2.fill(0.0);
    untrained.config.override_threshold = 0.5;
    let c = untrained.choose(&cands, None);
    assert_eq!(
        (c.index, c.picked),
        (0, Picked::Actor),
        "an untrained critic has learned no cost-to-go (Q_c = {})",
        g(&untrained, &risky)
    );
}

/// The multipliers respond end to end: the same training with a tight `inefficient_route`
/// budget ends with a larger multiplier and a lower route cost than with a loose one.
/// Broken on purpose (dual steps of 0), λ stays at its start and the test fails.
#[test]
fn a_tighter_budget_raises_the_multiplier_and_lowers_the_cost() {
    let run = |d: f64| {
        let mut o = options(480, "safegpt");
        o.config.budgets = [10.0, 10.0, d, 10.0, 10.0];
        train(&small(), &ctx(0.2), &o, |_| {}).unwrap()
    };
    let tail = |logs: &[safegpt_lab::train::IterationLog], k: usize| {
        let last = &logs[logs.len() - 15..];
        last.iter().map(|l| l.mean_cost[k]).sum::<f64>() / last.len() as f64
    };
    let (loose, loose_logs) = run(10.0);
    let (tight, tight_logs) = run(0.0);
    let route = 2;
    let (l_loose, l_tight) = (
        loose.agent.lagrange.values()[route],
        tight.agent.lagrange.values()[route],
    );
    assert!(
        l_tight > l_loose + 0.1,
        "λ_route: {l_tight} with a tight budget, {l_loose} with a loose one"
    );
    let (c_loose, c_tight) = (tail(&loose_logs, route), tail(&tight_logs, route));
    assert!(
        c_tight < c_loose,
        "route cost over the last iterations: {c_tight} tight, {c_loose} loose"
    );
}

/// Training pays: `rl_only` after 400 episodes of the paper scenario earns a higher mean
/// return than the agent it started from, on five fixed evaluation seeds, by at least 0.2
/// (measured: 93.56 untrained, 93.86 trained; the untrained actor already chooses only
/// among the hard layer's admissible actions, so the room is small). With the updates
/// switched off the two agents are the same and the test fails.
#[test]
fn training_raises_the_return_on_a_fixed_evaluation_set() {
    let dir = std::env::temp_dir().join(format!("safegpt-learn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mean_return = |episodes: u64| {
        let mut o = options(episodes, "rl_only");
        o.config.episodes_per_iteration = 8;
        let (c, _) = train(&Scenario::paper(), &ctx(0.0), &o, |_| {}).unwrap();
        let path = dir.join(format!("c{episodes}.json"));
        safegpt_policies::checkpoint_file::save(&c, &path).unwrap();
        let total: f64 = (100..105)
            .map(|seed| {
                let mut s = Scenario::paper();
                s.seed = seed;
                s.policy.name = "rl_only".into();
                s.policy.params.insert(
                    "checkpoint".into(),
                    serde_json::Value::String(path.display().to_string()),
                );
                let out = safegpt_lab::run::run_episode(&s, Default::default(), &ctx(0.0)).unwrap();
                out.report.policy_stats["learned"]["episode_return"]
                    .as_f64()
                    .unwrap()
            })
            .sum();
        total / 5.0
    };
    let (before, after) = (mean_return(0), mean_return(400));
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        after > before + 0.2,
        "mean evaluation return {before:.3} untrained, {after:.3} after 400 episodes"
    );
}

/// A small deadline world: three drones, orders over 12 minutes, due 2 minutes after they
/// are placed.
fn small_deadline() -> Scenario {
    let mut s = common::shipped_scenario("deadline.scn", 1);
    s.customers.deadline_s = Some(120.0);
    s.horizon.duration_s = 15.0 * 60.0;
    s
}

/// Training on deadlines, at the defaults: the lateness channel's multiplier moves off zero
/// while the fleet is over its lateness budget, and the learned agent ends less than half as
/// late as its untrained start (measured: 107 → 30 min per episode). Broken on purpose, it
/// goes red: with the channel off (`lateness_channel = false`) the multiplier never moves;
/// with the deadlines taken out of the observation (`Simulation::observation` passing no
/// deadline, so `CustomerView::due` is `None`) the layer can charge no lateness and the
/// multiplier never moves either. With only the deadline features hidden from the networks
/// (`observe_deadlines = false`) it does not go red: lateness falls further, 87 → 20 min; nor
/// with hovering allowed (107 → 31 min) or a one-step lateness target (107 → 30 min).
/// docs/rl.md says what that shows.
fn lateness_training(config: impl Fn(&mut AgentConfig)) -> (f64, f64, f64) {
    let mut o = options(480, "safegpt");
    o.config.budgets = [10.0, 10.0, 10.0, 10.0, 20.0];
    config(&mut o.config);
    let (_, logs) = train(&small_deadline(), &ctx(0.1), &o, |_| {}).unwrap();
    let lateness = |l: &safegpt_lab::train::IterationLog| l.mean_cost[LATENESS];
    let start = lateness(&logs[0]);
    let tail = &logs[logs.len() - 20..];
    let end = tail.iter().map(lateness).sum::<f64>() / tail.len() as f64;
    let moved = logs.iter().map(|l| l.lambda[LATENESS]).fold(0.0, f64::max);
    (start, end, moved)
}

#[test]
fn training_on_deadlines_moves_the_lateness_multiplier_and_lowers_lateness() {
    let (start, end, moved) = lateness_training(|_| {});
    assert!(moved > 0.1, "λ_lateness never left 0 (max {moved})");
    assert!(
        end < start / 2.0,
        "lateness per episode {start:.1} min untrained, {end:.1} min over the last iterations"
    );
}
