//! The CMDP actor-critic: an actor over the admissible candidates, a reward critic `Q`, a
//! safety critic `Q_c` with one output per soft cost channel, Lagrange multipliers, the
//! deviation penalty `η` and the learned override `Q_c(s, a) > b`.
//!
//! The update is the discrete off-policy kind (soft actor-critic with an expectation over every
//! candidate, as in SAC-Lag): critics regress on one-step TD targets that bootstrap through the
//! actor's distribution and slowly tracking target networks; the actor minimises
//!
//! ```text
//! L(θ) = Σ_a π_θ(a|s) · (−A(s,a)) − α·H(π_θ(·|s)),
//! A(s,a) = (Q(s,a) − Σ_k λ_k Q_c,k(s,a) − η·dev(a)) / (1 + Σ_k λ_k)
//! ```
//!
//! The safety critic is split as `Q_c(s, a) = c(s, a) + G(s, a)`: the immediate soft cost `c`
//! is known exactly (it is computed from the energy model and stored in the features), and
//! the network `G ≥ 0` learns only the discounted cost still to come. Without the split an
//! untrained `Q_c` drifts on actions that are rarely executed and the override fires at
//! random; with it, `Q_c > b` fires at least whenever the action itself breaks a soft
//! constraint (for `b < 1`), and earlier when the critic has learned that it leads to one.
//!
//! `dev(a)` is 1 when `a` differs from the GPT's admissible proposal (0 when there is
//! none). `b` is the per-decision override threshold on the summed `Q_c`; `d` (the budgets in
//! [`AgentConfig::budgets`]) is the per-episode cost limit that drives `λ`. They are separate
//! parameters on purpose.

use super::buffer::Transition;
use super::features::{COST_CHANNELS, Candidate, FEATURES, LATENESS, immediate_cost_column};

/// The default per-channel threshold of `lateness`, minutes: so large that lateness never
/// fires the override. Its `G` is learned from the whole fleet's charges and is too noisy to
/// veto one drone's action (measured on `deadline.scn`, `docs/rl.md`); it acts through the
/// actor's `λ·Q_c` objective instead.
pub const LATENESS_NEVER_OVERRIDES: f64 = 1e9;

/// The `lateness` channel's cost discount applies `cost_gamma` once per this many simulated
/// seconds between a drone's decisions (per decision for the other channels).
pub const LATENESS_DISCOUNT_S: f64 = 60.0;

/// The default of [`AgentConfig::max_ground_hold_s`], seconds: two minutes, as long as the
/// `planner` baseline lets an underfull trip wait at the warehouse by default.
pub const DEFAULT_MAX_GROUND_HOLD_S: f64 = 120.0;

/// The `lateness` channel's discount over `elapsed_s` seconds between two decisions.
pub fn lateness_discount(cost_gamma: f64, elapsed_s: f64) -> f64 {
    cost_gamma.powf(elapsed_s / LATENESS_DISCOUNT_S)
}
use super::lagrange::{DualUpdate, Lagrange};
use super::mlp::{Adam, Mlp};
use ndarray::{Array2, ArrayView2};
use rand_pcg::Pcg64Mcg;
use safegpt_engine::rng::{StreamRng, unit_f64};
use serde::{Deserialize, Serialize};

/// Hyper-parameters of the learned layer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AgentConfig {
    /// Hidden units per network.
    pub hidden: usize,
    /// Discount per decision of the reward.
    pub gamma: f64,
    /// Discount per decision of the costs.
    pub cost_gamma: f64,
    /// Actor learning rate (Adam).
    pub actor_lr: f64,
    /// Critic learning rate (Adam).
    pub critic_lr: f64,
    /// Gradient norm clip.
    pub clip_norm: f64,
    /// Entropy bonus α.
    pub entropy: f64,
    /// Deviation penalty η for choosing other than the GPT's admissible proposal.
    pub eta: f64,
    /// Trust prior κ: the actor's logits are `f_θ(φ(s, a)) + κ·[a is the GPT's proposal]`,
    /// so an untrained actor already follows the GPT (π ∝ π_GPT^κ · exp f_θ, a residual
    /// policy); learning moves it away where that pays. 0 for none.
    pub trust_prior: f64,
    /// Override threshold `b` on the summed `Q_c(s, a)` of the chosen action (see
    /// [`OverrideRule`] for what it is compared with).
    pub override_threshold: f64,
    /// What `Q_c(s, a)` is compared with (see [`OverrideRule`]).
    pub override_rule: OverrideRule,
    /// Per-channel thresholds `b_k` of [`OverrideRule::PerChannel`], in each channel's own
    /// unit (shares, loads, km, shares, minutes).
    pub channel_thresholds: [f64; COST_CHANNELS],
    /// Per-episode cost budgets `d`, one per soft cost channel.
    pub budgets: [f64; COST_CHANNELS],
    /// Whether the `lateness` channel is charged. Off for format-2 checkpoints, which were
    /// trained without it: their multiplier stays 0 and their decisions are unchanged.
    pub lateness_channel: bool,
    /// Whether `G_lateness` learns from the Monte Carlo lateness still to come along the
    /// drone's trajectory (default) instead of a bootstrapped one-step target.
    pub lateness_monte_carlo: bool,
    /// Whether hovering is withheld while the hard layer admits a customer for the drone:
    /// without it, a multiplier on a cost that hovering defers (lateness) drove the actor to
    /// hover every drone (`docs/rl.md`). On for new agents, off for upgraded format-2
    /// checkpoints, whose decisions stay unchanged.
    pub work_conserving: bool,
    /// Longest the layer may keep a ready drone on the ground while the hard layer admits a
    /// sector for it, seconds: once a drone has been held this long, staying on the ground is
    /// withheld until it takes off. Waiting for orders to gather stays possible; keeping the
    /// fleet grounded for good (how a Lagrangian agent meets its cost budgets by not flying)
    /// does not. `None`: no bound. Default [`DEFAULT_MAX_GROUND_HOLD_S`], also for checkpoints
    /// written before the bound existed.
    pub max_ground_hold_s: Option<f64>,
    /// Whether the deadline features (`features::DEADLINE_FEATURES`) are shown to the
    /// networks; off, they read 0, the ablation of a layer blind to due times.
    pub observe_deadlines: bool,
    /// Initial multiplier.
    pub lambda_init: f64,
    /// Upper bound on each multiplier.
    pub lambda_max: f64,
    /// Dual update rule.
    pub dual: DualUpdate,
    /// Target-network tracking rate.
    pub polyak: f64,
    /// Minibatch size.
    pub batch: usize,
    /// Gradient steps per training iteration.
    pub updates_per_iteration: usize,
    /// Episodes collected per iteration (in parallel, with the same frozen agent).
    pub episodes_per_iteration: usize,
    /// RL replay buffer capacity, transitions.
    pub buffer_capacity: usize,
    /// Episodes averaged for the multipliers' cost estimate.
    pub cost_window: usize,
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig {
            hidden: 16,
            gamma: 0.95,
            cost_gamma: 0.95,
            actor_lr: 1e-3,
            critic_lr: 2e-3,
            clip_norm: 10.0,
            entropy: 0.01,
            eta: 1.0,
            trust_prior: 3.0,
            override_threshold: 0.15,
            override_rule: OverrideRule::PerChannel,
            channel_thresholds: [0.15, 0.15, 0.15, 0.15, LATENESS_NEVER_OVERRIDES],
            budgets: [2.0, 1.0, 1.0, 1.0, 30.0],
            lateness_channel: true,
            lateness_monte_carlo: true,
            work_conserving: true,
            max_ground_hold_s: Some(DEFAULT_MAX_GROUND_HOLD_S),
            observe_deadlines: true,
            lambda_init: 0.001,
            lambda_max: 100.0,
            dual: DualUpdate::Gradient { lr: 0.035 },
            polyak: 0.02,
            batch: 64,
            updates_per_iteration: 16,
            episodes_per_iteration: 8,
            buffer_capacity: 20_000,
            cost_window: 50,
        }
    }
}

/// When the learned override fires.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OverrideRule {
    /// `Σ_k Q_c,k(s, a) > min_a' Σ_k Q_c,k(s, a') + b`, the minimum over the candidates that
    /// make progress (a customer, a sector; all candidates if there is none): the chosen
    /// action is expected to cost more than `b` above the cheapest productive one. A
    /// cost-to-go that every action shares (the drone's situation, not its choice) then never
    /// triggers it, and idling, which defers every cost, cannot set the bar.
    Excess,
    /// `Σ_k Q_c,k(s, a) > b`, the paper's form. With graded costs the learned `G` of every
    /// action drifts above any small `b` during training and the override takes over every
    /// decision (measured: 98 % overrides, no delivery, `docs/rl.md`).
    Absolute,
    /// Channel by channel, in each channel's unit: `Q_c,k(s, a) > min_a' Q_c,k(s, a') + b_k`
    /// for some `k` (the minimum as in `Excess`, `b_k` from
    /// [`AgentConfig::channel_thresholds`]). Kilometres, shares and minutes are compared each
    /// against their own threshold. The channel minima may come from different candidates, so
    /// every productive candidate can be over; then the least-over one stays acceptable (see
    /// [`with_override`]).
    /// The default since issue 30 (every checkpoint before it stores `excess`).
    #[default]
    PerChannel,
    /// `Σ_k λ_k Q_c,k(s, a) / (1 + Σ_k λ_k)` against its productive minimum plus `b`: the
    /// channels weighed as the actor weighs them, so a channel within its budget (λ = 0)
    /// never triggers the override.
    LambdaWeighted,
}

impl OverrideRule {
    /// Every rule, with its name in checkpoints, scenarios and on the command line.
    pub const ALL: [(&'static str, OverrideRule); 4] = [
        ("excess", OverrideRule::Excess),
        ("absolute", OverrideRule::Absolute),
        ("per_channel", OverrideRule::PerChannel),
        ("lambda_weighted", OverrideRule::LambdaWeighted),
    ];

    /// The rule named `name`, or what the names are.
    pub fn parse(name: &str) -> Result<OverrideRule, String> {
        Self::ALL
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, r)| *r)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|(n, _)| *n).collect();
                format!(
                    "unknown override rule `{name}`; one of {}",
                    names.join(", ")
                )
            })
    }

    /// How far each candidate is over the rule's limit (≤ 0: acceptable), from every
    /// candidate's `Q_c` per channel (`qc`, candidates × channels), which of them make
    /// progress, the thresholds and the multipliers.
    pub fn margins(
        self,
        qc: ArrayView2<'_, f64>,
        productive: &[bool],
        config: &AgentConfig,
        lambdas: &[f64],
    ) -> Vec<f64> {
        let b = config.override_threshold;
        let floor = |score: &[f64]| {
            let min = |only: bool| {
                score
                    .iter()
                    .zip(productive)
                    .filter(|(_, p)| **p || !only)
                    .map(|(q, _)| *q)
                    .fold(f64::INFINITY, f64::min)
            };
            let f = min(true);
            if f.is_finite() { f } else { min(false) }
        };
        if qc.nrows() == 0 {
            return Vec::new();
        }
        let summed: Vec<f64> = qc.rows().into_iter().map(|r| r.sum()).collect();
        match self {
            OverrideRule::Absolute => summed.iter().map(|q| q - b).collect(),
            OverrideRule::Excess => {
                let limit = floor(&summed) + b;
                summed.iter().map(|q| q - limit).collect()
            }
            OverrideRule::PerChannel => {
                let mut margin = vec![f64::NEG_INFINITY; qc.nrows()];
                for (k, column) in qc.columns().into_iter().enumerate() {
                    let column = column.to_vec();
                    let limit = floor(&column) + config.channel_thresholds[k];
                    for (m, q) in margin.iter_mut().zip(&column) {
                        *m = m.max(q - limit);
                    }
                }
                margin
            }
            OverrideRule::LambdaWeighted => {
                let norm = 1.0 + lambdas.iter().sum::<f64>();
                let weighted: Vec<f64> = qc
                    .rows()
                    .into_iter()
                    .map(|r| r.iter().zip(lambdas).map(|(q, l)| q * l).sum::<f64>() / norm)
                    .collect();
                let limit = floor(&weighted) + b;
                weighted.iter().map(|q| q - limit).collect()
            }
        }
    }
}

/// Whether a feature row is a productive candidate: a flight to a customer or a dispatch to
/// a sector (features 8 and 11).
fn productive(row: ndarray::ArrayView1<'_, f64>) -> bool {
    row[8] > 0.5 || row[11] > 0.5
}

/// Which part of the learned layer picked the executed action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Picked {
    /// The actor's choice, kept.
    Actor,
    /// The actor's choice had `Q_c > b`; the safest acceptable candidate replaced it.
    CriticOverride,
}

/// A decision of the learned layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// Index of the executed candidate.
    pub index: usize,
    /// Who picked it.
    pub picked: Picked,
    /// Summed `Q_c` of the actor's choice before any override.
    pub actor_qc: f64,
    /// Summed immediate cost of the actor's choice (the part of `actor_qc` that is not the
    /// learned cost-to-go `G`).
    pub actor_immediate: f64,
    /// Whether an override was decided by the learned cost-to-go: the same rule applied to
    /// the immediate costs alone would have kept the actor's choice.
    pub by_future_cost: bool,
}

/// The networks, their optimisers and the multipliers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Agent {
    /// Hyper-parameters.
    pub config: AgentConfig,
    /// Actor scores (one output: the logit of a candidate).
    pub actor: Mlp,
    /// Reward critic Q(s, a).
    pub q_reward: Mlp,
    /// The learned part `G` of the safety critic `Q_c = c + max(0, G)`, one output per cost
    /// channel.
    pub q_cost: Mlp,
    /// Lagrange multipliers.
    pub lagrange: Lagrange,
    /// Whether decisions use the learned cost-to-go `G` (`Q_c = c + max(0, G)`); off, the
    /// safety critic is the immediate cost alone (`Q_c = c`), the ablation that measures what
    /// `G` changes. Set per run ([`Agent::set_future_cost`]); never written to a checkpoint.
    #[serde(skip, default = "future_cost_on")]
    future_cost: bool,
    #[serde(skip)]
    targets: Option<Targets>,
}

fn future_cost_on() -> bool {
    true
}

#[derive(Clone, Debug, PartialEq)]
struct Targets {
    q_reward: Mlp,
    q_cost: Mlp,
    actor_opt: Adam,
    reward_opt: Adam,
    cost_opt: Adam,
}

/// Stacks the feature rows of `cands` into a matrix.
pub fn feature_matrix(cands: &[Candidate]) -> Array2<f64> {
    let mut x = Array2::zeros((cands.len(), FEATURES));
    for (mut row, c) in x.rows_mut().into_iter().zip(cands) {
        for (dst, src) in row.iter_mut().zip(&c.features) {
            *dst = *src;
        }
    }
    x
}

/// Softmax of each segment of `logits` (segments are consecutive row ranges).
pub fn segment_softmax(logits: &[f64], segments: &[(usize, usize)]) -> Vec<f64> {
    let mut p = vec![0.0; logits.len()];
    for &(start, end) in segments {
        let max = logits[start..end]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let mut sum = 0.0;
        for i in start..end {
            p[i] = (logits[i] - max).exp();
            sum += p[i];
        }
        for v in &mut p[start..end] {
            *v /= sum;
        }
    }
    p
}

/// Mean squared TD error `½ mean (Q(x) − y)²` over every output, and its gradient.
pub fn critic_loss(net: &Mlp, x: ArrayView2<'_, f64>, targets: ArrayView2<'_, f64>) -> (f64, Mlp) {
    let act = net.forward(x);
    let n = x.nrows().max(1) as f64;
    let diff = &act.output - &targets;
    let loss = 0.5 * diff.iter().map(|d| d * d).sum::<f64>() / n;
    let grad = net.backward(x, &act, (&diff / n).view());
    (loss, grad)
}

/// The actor loss of the module docs, averaged over the segments, and its gradient.
/// `scores[i]` is `A(s, a_i)` for row `i` of `x`.
pub fn actor_loss(
    actor: &Mlp,
    x: ArrayView2<'_, f64>,
    segments: &[(usize, usize)],
    scores: &[f64],
    entropy: f64,
    trust_prior: f64,
) -> (f64, Mlp) {
    let act = actor.forward(x);
    let logits = with_prior(act.output.column(0).to_vec(), x, trust_prior);
    let p = segment_softmax(&logits, segments);
    let n = segments.len().max(1) as f64;
    let mut loss = 0.0;
    let mut d = Array2::zeros((x.nrows(), 1));
    for &(start, end) in segments {
        // g_i = ∂L/∂p_i; ∂L/∂l_j = p_j (g_j − Σ_i p_i g_i).
        let g: Vec<f64> = (start..end)
            .map(|i| -scores[i] + entropy * (p[i].max(1e-300).ln() + 1.0))
            .collect();
        let mean: f64 = (start..end).zip(&g).map(|(i, gi)| p[i] * gi).sum();
        for (k, i) in (start..end).enumerate() {
            loss += p[i] * (-scores[i] + entropy * p[i].max(1e-300).ln());
            d[[i, 0]] = p[i] * (g[k] - mean) / n;
        }
    }
    (loss / n, actor.backward(x, &act, d.view()))
}

/// Adds the trust prior to raw actor outputs (column 12 of the features marks the proposal).
fn with_prior(mut logits: Vec<f64>, x: ArrayView2<'_, f64>, trust_prior: f64) -> Vec<f64> {
    if trust_prior != 0.0 {
        for (l, row) in logits.iter_mut().zip(x.rows()) {
            *l += trust_prior * row[PROPOSAL_FEATURE];
        }
    }
    logits
}

/// Index of the feature that marks the GPT's proposal.
pub const PROPOSAL_FEATURE: usize = 12;

/// The distribution of the executed action: `p` with the override applied. The mass of
/// every candidate that is not acceptable ([`acceptable`]) moves to the most likely acceptable
/// one; ties by summed `Q_c`, then by index.
pub fn with_override(p: &[f64], margin: &[f64], qc: &[f64], productive: &[bool]) -> Vec<f64> {
    let ok = acceptable(margin, qc, productive);
    let mut out = p.to_vec();
    if let Some(t) = override_target(p, margin, qc, &ok) {
        for i in 0..p.len() {
            if !ok[i] && i != t {
                out[t] += out[i];
                out[i] = 0.0;
            }
        }
    }
    out
}

/// Which candidates an override accepts: those within the rule's limit (`margin ≤ 0`), and,
/// when no productive candidate (a customer, a sector) is within it, the least-over productive
/// one, so that the critic alone never keeps a drone from work (issue 31's starvation: with
/// noisy critics every productive candidate was over some channel and the override sent the
/// drone to wait).
pub fn acceptable(margin: &[f64], qc: &[f64], productive: &[bool]) -> Vec<bool> {
    let mut ok: Vec<bool> = margin.iter().map(|m| *m <= 0.0).collect();
    let any_productive_ok = (0..ok.len()).any(|i| ok[i] && productive[i]);
    if !any_productive_ok {
        let rescue = (0..ok.len()).filter(|&i| productive[i]).min_by(|&a, &c| {
            margin[a]
                .total_cmp(&margin[c])
                .then(qc[a].total_cmp(&qc[c]))
                .then(a.cmp(&c))
        });
        if let Some(r) = rescue {
            ok[r] = true;
        }
    }
    ok
}

/// Where an override sends the decision: the most likely acceptable candidate, else the one
/// least over the limit.
fn override_target(p: &[f64], margin: &[f64], qc: &[f64], ok: &[bool]) -> Option<usize> {
    let by_probability = |a: &usize, c: &usize| p[*a].total_cmp(&p[*c]).then(c.cmp(a));
    (0..p.len())
        .filter(|&i| ok[i])
        .max_by(by_probability)
        .or_else(|| {
            (0..p.len()).min_by(|&a, &c| {
                margin[a]
                    .total_cmp(&margin[c])
                    .then(qc[a].total_cmp(&qc[c]))
                    .then(a.cmp(&c))
            })
        })
}

/// `Q_c` per channel for every row of `x`, from the learned future part `g` (raw outputs of
/// the cost network on the same rows).
fn cost_q(x: ArrayView2<'_, f64>, g: &Array2<f64>) -> Array2<f64> {
    let mut q = Array2::zeros(g.raw_dim());
    for ((i, k), v) in q.indexed_iter_mut() {
        let immediate = immediate_cost_column(k).map_or(0.0, |col| x[[i, col]]);
        *v = immediate + g[[i, k]].max(0.0);
    }
    q
}

/// The immediate soft costs of every row of `x`, per channel.
fn immediate_costs(x: ArrayView2<'_, f64>) -> Array2<f64> {
    cost_q(x, &Array2::zeros((x.nrows(), COST_CHANNELS)))
}

impl Agent {
    /// `Q_c` per channel for every row of `x` (the immediate cost alone when the future cost
    /// is switched off).
    pub fn cost_values(&self, x: ArrayView2<'_, f64>) -> Array2<f64> {
        let g = self.q_cost.predict(x);
        if self.future_cost {
            cost_q(x, &g)
        } else {
            immediate_costs(x)
        }
    }

    /// Switches the learned cost-to-go `G` on (the default) or off in this agent's decisions.
    pub fn set_future_cost(&mut self, on: bool) {
        self.future_cost = on;
    }

    /// Whether decisions use the learned cost-to-go `G`.
    pub fn future_cost(&self) -> bool {
        self.future_cost
    }

    /// A fresh agent with weights drawn from `rng`.
    pub fn new(config: AgentConfig, rng: &mut Pcg64Mcg) -> Agent {
        let actor = Mlp::new(FEATURES, config.hidden, 1, rng);
        let q_reward = Mlp::new(FEATURES, config.hidden, 1, rng);
        let q_cost = Mlp::new(FEATURES, config.hidden, COST_CHANNELS, rng);
        let lagrange = Lagrange::new(
            config.dual,
            &config.budgets,
            config.lambda_init,
            config.lambda_max,
        );
        Agent {
            config,
            actor,
            q_reward,
            q_cost,
            lagrange,
            future_cost: true,
            targets: None,
        }
    }

    /// Action probabilities over `cands`.
    pub fn probabilities(&self, x: ArrayView2<'_, f64>) -> Vec<f64> {
        let logits = with_prior(
            self.actor.predict(x).column(0).to_vec(),
            x,
            self.config.trust_prior,
        );
        segment_softmax(&logits, &[(0, logits.len())])
    }

    /// Picks among `cands` (never empty): the actor's most likely candidate, or a sample when
    /// `explore` is given; then the override `Q_c > b` replaces it by the most likely candidate
    /// whose `Q_c` is within `b`, or the one with the smallest `Q_c` if none is.
    pub fn choose(&self, cands: &[Candidate], explore: Option<&mut StreamRng>) -> Choice {
        if cands.len() <= 1 {
            return Choice {
                index: 0,
                picked: Picked::Actor,
                actor_qc: 0.0,
                actor_immediate: 0.0,
                by_future_cost: false,
            };
        }
        let x = feature_matrix(cands);
        let p = self.probabilities(x.view());
        let per_channel = self.cost_values(x.view());
        let qc: Vec<f64> = per_channel.rows().into_iter().map(|r| r.sum()).collect();
        let by_probability = |a: &usize, b: &usize| p[*a].total_cmp(&p[*b]).then(b.cmp(a));
        let index = match explore {
            Some(rng) => {
                let u = unit_f64(rng);
                let mut acc = 0.0;
                let mut pick = p.len() - 1;
                for (i, pi) in p.iter().enumerate() {
                    acc += pi;
                    if u < acc {
                        pick = i;
                        break;
                    }
                }
                pick
            }
            None => (0..p.len()).max_by(by_probability).unwrap_or(0),
        };
        let useful: Vec<bool> = x.rows().into_iter().map(productive).collect();
        let lambdas = self.lagrange.values();
        let rule = self.config.override_rule;
        let margin = rule.margins(per_channel.view(), &useful, &self.config, &lambdas);
        let actor_immediate: f64 = cands[index].costs.iter().sum();
        let ok = acceptable(&margin, &qc, &useful);
        if ok[index] {
            return Choice {
                index,
                picked: Picked::Actor,
                actor_qc: qc[index],
                actor_immediate,
                by_future_cost: false,
            };
        }
        let immediate = immediate_costs(x.view());
        let immediate_margin = rule.margins(immediate.view(), &useful, &self.config, &lambdas);
        let immediate_qc: Vec<f64> = immediate.rows().into_iter().map(|r| r.sum()).collect();
        let by_future_cost = acceptable(&immediate_margin, &immediate_qc, &useful)[index];
        Choice {
            index: override_target(&p, &margin, &qc, &ok).unwrap_or(0),
            picked: Picked::CriticOverride,
            actor_qc: qc[index],
            actor_immediate,
            by_future_cost,
        }
    }

    fn targets(&mut self) -> &mut Targets {
        let c = &self.config;
        let (actor, q_reward, q_cost) = (&self.actor, &self.q_reward, &self.q_cost);
        self.targets.get_or_insert_with(|| Targets {
            q_reward: q_reward.clone(),
            q_cost: q_cost.clone(),
            actor_opt: Adam::new(actor, c.actor_lr, c.clip_norm),
            reward_opt: Adam::new(q_reward, c.critic_lr, c.clip_norm),
            cost_opt: Adam::new(q_cost, c.critic_lr, c.clip_norm),
        })
    }

    /// One gradient step of both critics and the actor on a minibatch. Returns the reward
    /// critic's, the cost critic's and the actor's loss.
    pub fn update(&mut self, batch: &[&Transition]) -> [f64; 3] {
        if batch.is_empty() {
            return [0.0; 3];
        }
        self.targets();
        let Some(t) = self.targets.as_ref() else {
            return [0.0; 3];
        };
        let cfg = self.config.clone();
        let n = batch.len();
        // Chosen rows, every current row and every next row.
        let mut chosen = Array2::zeros((n, FEATURES));
        let mut current = Vec::new();
        let mut current_segments = Vec::with_capacity(n);
        let mut next = Vec::new();
        let mut next_segments = Vec::with_capacity(n);
        for (i, tr) in batch.iter().enumerate() {
            for (dst, src) in chosen.row_mut(i).iter_mut().zip(tr.row(tr.chosen)) {
                *dst = f64::from(*src);
            }
            let start = current.len() / FEATURES;
            current.extend(tr.features.iter().map(|&v| f64::from(v)));
            current_segments.push((start, current.len() / FEATURES));
            let start = next.len() / FEATURES;
            next.extend(tr.next_features.iter().map(|&v| f64::from(v)));
            next_segments.push((start, next.len() / FEATURES));
        }
        let current = Array2::from_shape_vec((current.len() / FEATURES, FEATURES), current)
            .unwrap_or_else(|_| Array2::zeros((0, FEATURES)));
        let next = Array2::from_shape_vec((next.len() / FEATURES, FEATURES), next)
            .unwrap_or_else(|_| Array2::zeros((0, FEATURES)));

        // TD targets through the executed policy at s' (the actor's distribution with the
        // override applied, which is part of the policy) and the target critics.
        // The three networks are independent here and below, so they run side by side on the
        // rayon pool; each computes exactly what it would alone, so the result does not
        // depend on the number of threads.
        let (next_p, (next_r, next_c)) = rayon::join(
            || {
                let logits = with_prior(
                    self.actor.predict(next.view()).column(0).to_vec(),
                    next.view(),
                    cfg.trust_prior,
                );
                segment_softmax(&logits, &next_segments)
            },
            || {
                rayon::join(
                    || t.q_reward.predict(next.view()),
                    || cost_q(next.view(), &t.q_cost.predict(next.view())),
                )
            },
        );
        let lambdas = self.lagrange.values();
        let mut y_r = Array2::zeros((n, 1));
        let mut y_c = Array2::zeros((n, COST_CHANNELS));
        for (i, tr) in batch.iter().enumerate() {
            let (start, end) = next_segments[i];
            let live = if tr.done { 0.0 } else { 1.0 };
            let block = next_c.slice(ndarray::s![start..end, ..]);
            let totals: Vec<f64> = block.rows().into_iter().map(|r| r.sum()).collect();
            let useful: Vec<bool> = (start..end).map(|j| productive(next.row(j))).collect();
            let margin = cfg.override_rule.margins(block, &useful, &cfg, &lambdas);
            let executed = with_override(&next_p[start..end], &margin, &totals, &useful);
            let v_r: f64 = (start..end)
                .zip(&executed)
                .map(|(j, p)| p * next_r[[j, 0]])
                .sum();
            y_r[[i, 0]] = tr.reward + cfg.gamma * live * v_r;
            for k in 0..COST_CHANNELS {
                let v_c: f64 = (start..end)
                    .zip(&executed)
                    .map(|(j, p)| p * next_c[[j, k]])
                    .sum();
                // G learns only the future part: the costs that arrived before the drone's
                // next decision (lateness) and the discounted value from there; the immediate
                // cost is exact.
                y_c[[i, k]] = match tr.lateness_to_go {
                    // Lateness is fleet-wide and arrives over many short decisions: its
                    // bootstrapped target under-estimated hovering, which the actor then
                    // chose; the Monte Carlo return along the drone's trajectory does not.
                    Some(to_go) if k == LATENESS && cfg.lateness_monte_carlo => to_go,
                    _ => {
                        let discount = if k == LATENESS {
                            lateness_discount(cfg.cost_gamma, tr.elapsed_s)
                        } else {
                            cfg.cost_gamma
                        };
                        tr.later_costs[k] + discount * live * v_c
                    }
                };
            }
        }
        let actor_step = || {
            // Actor scores from the current critics.
            let q_r = self.q_reward.predict(current.view());
            let q_c = self.cost_values(current.view());
            let norm = 1.0 + self.lagrange.sum();
            let mut scores = vec![0.0; current.nrows()];
            for (i, tr) in batch.iter().enumerate() {
                let (start, _) = current_segments[i];
                for (k, s) in scores[start..start + tr.len()].iter_mut().enumerate() {
                    let row = start + k;
                    let penalty: f64 = (0..COST_CHANNELS).map(|c| lambdas[c] * q_c[[row, c]]).sum();
                    let dev = match tr.proposal {
                        Some(p) if p != k => cfg.eta,
                        _ => 0.0,
                    };
                    *s = (q_r[[row, 0]] - penalty - dev) / norm;
                }
            }
            actor_loss(
                &self.actor,
                current.view(),
                &current_segments,
                &scores,
                cfg.entropy,
                cfg.trust_prior,
            )
        };
        let (((loss_r, grad_r), (loss_c, grad_c)), (loss_a, grad_a)) = rayon::join(
            || {
                rayon::join(
                    || critic_loss(&self.q_reward, chosen.view(), y_r.view()),
                    || critic_loss(&self.q_cost, chosen.view(), y_c.view()),
                )
            },
            actor_step,
        );

        let Some(t) = self.targets.as_mut() else {
            return [0.0; 3];
        };
        t.reward_opt.step(&mut self.q_reward, &grad_r);
        t.cost_opt.step(&mut self.q_cost, &grad_c);
        t.actor_opt.step(&mut self.actor, &grad_a);
        t.q_reward.track(&self.q_reward, cfg.polyak);
        t.q_cost.track(&self.q_cost, cfg.polyak);
        [loss_r, loss_c, loss_a]
    }

    /// Drops the target networks and optimiser moments (they are not part of a checkpoint).
    pub fn clear_training_state(&mut self) {
        self.targets = None;
    }

    /// Whether every weight is finite.
    pub fn is_finite(&self) -> bool {
        self.actor.is_finite() && self.q_reward.is_finite() && self.q_cost.is_finite()
    }
}
