//! The learned layer as a policy component: picks among the admissible candidates with the
//! agent, applies the `Q_c > b` override, meters reward and cost, and (when training) records
//! transitions for the RL replay buffer.
//!
//! Each drone's decisions form its own trajectory (a semi-MDP: a forced move, where only one
//! candidate is admissible, is not a decision and adds its reward to the open transition); all drones share one agent (parameter
//! sharing), and the other drones are part of the environment. A drone's transition closes at
//! its next decision; the episode's end closes it as terminal (the state carries the time
//! left, so treating the horizon as terminal is consistent).
//!
//! The `lateness` cost is the fleet's: at each decision of a drone, the minutes its orders
//! went on being late since that drone's previous decision (the engine's count,
//! [`Observation::lateness_so_far_s`]) are charged to the drone's open transition, divided by
//! the number of drones, so that the charges of all drones add up to the fleet's lateness.
//! What accrues after a drone's last decision is not charged (the engine's report counts it).
//!
//! The submodules are the layer's parts: [`features`] (candidates, feature rows, costs),
//! [`mlp`] (the networks), [`agent`] (actor, reward and cost critics), [`lagrange`] (the
//! multipliers), [`buffer`] (the RL replay buffer) and [`checkpoint`] (the JSON format).

pub mod agent;
pub mod buffer;
pub mod checkpoint;
mod detour;
pub mod features;
pub mod lagrange;
pub mod mlp;
pub mod seat;

pub use agent::{Agent, AgentConfig};
pub use checkpoint::Checkpoint;

use crate::constraints::{check_sector, check_stop};
use crate::hard::{RuleSet, can_hover};
use crate::route::Routes;
use agent::Picked;
use buffer::{Transition, rows};
use features::{
    Action, COST_CHANNELS, COSTS, Candidate, LATENESS, RewardSpec, Scale, Screen,
    sector_candidates, stop_candidates,
};
use safegpt_engine::ids::{CustomerId, DroneId};
use safegpt_engine::policy::{DecisionKind, Observation, SectorDecision, StopDecision};
use safegpt_engine::rng::StreamRng;
use seat::{Seat, SeatDecision};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Totals of the learned layer over an episode.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LearnedStats {
    /// Decisions taken.
    pub decisions: u64,
    /// Decisions where the actor's choice had `Q_c > b` and was replaced.
    pub critic_overrides: u64,
    /// Of those, the ones decided by the learned cost-to-go `G`: on its immediate cost alone
    /// the actor's choice would have stood.
    pub critic_overrides_by_future_cost: u64,
    /// Of those, the ones where the actor's choice had no immediate cost at all.
    pub critic_overrides_at_zero_cost: u64,
    /// Decisions where an admissible GPT proposal was not executed (actor or critic).
    pub deviations: u64,
    /// Undiscounted sum of rewards.
    pub episode_return: f64,
    /// Undiscounted sum of each soft cost (`lateness` only where it applies: a deadline and
    /// a checkpoint that has the channel).
    pub episode_cost: BTreeMap<String, f64>,
    /// Executed actions that broke a safety constraint (must stay 0).
    pub executed_safety_violations: u64,
    /// Ground decisions where staying on the ground was withheld: the drone had been held
    /// for [`AgentConfig::max_ground_hold_s`] while a sector was open to it.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub hold_releases: u64,
    /// Stop decisions where returning to base was withheld: the drone still had every
    /// package it took off with and a customer was admissible.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub empty_returns_withheld: u64,
    /// What the checkpoint was trained on, and how this scenario differs from it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub checkpoint_trained_on: Option<TrainedOn>,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// The scenario a checkpoint was trained on, against the one it flies.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrainedOn {
    /// The training scenario's name.
    pub scenario: String,
    /// The parts of this scenario that differ from the training one (`world`, `aircraft`,
    /// `fleet`, `customers`, `horizon`); empty when the fingerprints agree.
    pub differs: Vec<String>,
    /// The older format the checkpoint was upgraded from on loading, if it was (see
    /// [`checkpoint`]): it has no lateness channel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upgraded_from: Option<String>,
}

/// The outcome of one learned decision.
#[derive(Clone, Debug, PartialEq)]
pub struct Decided {
    /// The executed action.
    pub action: Action,
    /// Who picked it.
    pub picked: Picked,
    /// Summed `Q_c` of the actor's own choice.
    pub actor_qc: f64,
    /// Whether the executed action is the GPT's proposal.
    pub is_proposal: bool,
}

/// The learned layer of one episode.
pub struct LearnedLayer {
    agent: Arc<Agent>,
    reward: RewardSpec,
    scale: Scale,
    explore: Option<StreamRng>,
    record: bool,
    pending: Vec<Option<Transition>>,
    finished: Vec<Transition>,
    costs: [f64; COST_CHANNELS],
    /// The fleet's lateness at each drone's previous decision, seconds.
    lateness_seen_s: Vec<f64>,
    seat: Option<Box<dyn Seat>>,
    hard_override: bool,
    screen: Screen,
    /// When the layer began keeping each drone on the ground while a sector was open to it,
    /// seconds (see [`AgentConfig::max_ground_hold_s`]).
    held_since: BTreeMap<DroneId, f64>,
    /// Planned tours, when the layer decides without a hard layer's cache to share.
    routes: Routes,
    /// Running totals.
    pub stats: LearnedStats,
}

impl LearnedLayer {
    /// This layer, recording that its checkpoint was trained on `trained_on`.
    pub fn trained_on(mut self, trained_on: TrainedOn) -> LearnedLayer {
        self.stats.checkpoint_trained_on = Some(trained_on);
        self
    }

    /// A layer that acts greedily with `agent` (evaluation).
    pub fn new(agent: Arc<Agent>, reward: RewardSpec, scale: Scale) -> LearnedLayer {
        LearnedLayer {
            agent,
            reward,
            scale,
            explore: None,
            record: false,
            pending: Vec::new(),
            finished: Vec::new(),
            costs: [0.0; COST_CHANNELS],
            lateness_seen_s: Vec::new(),
            seat: None,
            hard_override: false,
            screen: Screen::HardLayer,
            held_since: BTreeMap::new(),
            routes: Routes::default(),
            stats: LearnedStats::default(),
        }
    }

    /// Samples actions from the actor with `rng` and records transitions (training).
    pub fn training(mut self, rng: StreamRng) -> LearnedLayer {
        self.explore = Some(rng);
        self.record = true;
        self
    }

    /// This layer with `seat` picking in its agent's place (see [`seat`]).
    pub fn with_seat(mut self, seat: Box<dyn Seat>) -> LearnedLayer {
        self.seat = Some(seat);
        self
    }

    /// This layer offering candidates as `screen` says (default: only what the hard layer
    /// admits).
    pub fn with_screen(mut self, screen: Screen) -> LearnedLayer {
        self.screen = screen;
        self
    }

    /// Says whether the hard layer rejected the GPT's proposal at the next decision (shown
    /// to a [`Seat`]; the layer's own agent does not read it).
    pub fn set_hard_override(&mut self, overridden: bool) {
        self.hard_override = overridden;
    }

    /// Decides at the warehouse.
    pub fn sector(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        proposal: Option<SectorDecision>,
    ) -> Decided {
        let cands = sector_candidates(obs, drone, proposal, &self.reward, &self.scale, self.screen);
        let cands = self.agent_view(cands);
        let now_s = obs.now().as_secs_f64();
        let cands = self.bounded_hold(drone, now_s, cands);
        let d = self.decide(obs, drone, DecisionKind::Sector, &cands);
        if d.action == Action::Sector(SectorDecision::Idle)
            && cands.iter().any(Candidate::is_productive)
        {
            self.held_since.entry(drone).or_insert(now_s);
        } else {
            self.held_since.remove(&drone);
        }
        if let Action::Sector(a) = d.action {
            let unsafe_action = check_sector(obs, drone, a)
                .iter()
                .any(|&v| RuleSet::safety_only().overrides(v));
            self.stats.executed_safety_violations += u64::from(unsafe_action);
        }
        d
    }

    /// Decides at a stop.
    pub fn stop(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        proposal: Option<StopDecision>,
    ) -> Decided {
        self.stop_on_route(obs, drone, proposal, None)
    }

    /// Decides at a stop of a drone whose trip in the fleet plan is `trip` (what is left of
    /// it, in order): its soft `inefficient_route` cost is measured against that trip.
    pub fn stop_on_route(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        proposal: Option<StopDecision>,
        trip: Option<&[CustomerId]>,
    ) -> Decided {
        let mut routes = std::mem::take(&mut self.routes);
        let d = self.stop_on_route_with(obs, drone, proposal, trip, &mut routes);
        self.routes = routes;
        d
    }

    /// [`LearnedLayer::stop_on_route`] with the planned tours taken from `routes`, the hard
    /// layer's cache when a policy runs both layers, so the two share one solve per drone
    /// and decision.
    pub fn stop_on_route_with(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        proposal: Option<StopDecision>,
        trip: Option<&[CustomerId]>,
        routes: &mut Routes,
    ) -> Decided {
        let cands = stop_candidates(
            obs,
            drone,
            proposal,
            trip,
            &self.reward,
            &self.scale,
            self.screen,
            routes,
        );
        let cands = self.agent_view(cands);
        let cands = self.no_empty_sortie(obs, drone, cands);
        let d = self.decide(obs, drone, DecisionKind::Stop, &cands);
        if let Action::Stop(a) = d.action {
            let unsafe_action = match a {
                StopDecision::Idle => !can_hover(obs, drone),
                other => check_stop(obs, drone, other)
                    .iter()
                    .any(|&v| RuleSet::safety_only().overrides(v)),
            };
            self.stats.executed_safety_violations += u64::from(unsafe_action);
        }
        d
    }

    /// `cands` as this agent sees them. Without hovering when the agent is work-conserving
    /// ([`AgentConfig::work_conserving`]) and a customer is admissible: the layer may not keep
    /// a drone in the air doing nothing while the hard layer lets it serve a waiting order.
    /// Staying on the ground stays offered: waiting for orders to gather is a plan, and on
    /// `drain.scn` the one that saves the batteries. With the deadline features zeroed when
    /// the agent is blind to them ([`AgentConfig::observe_deadlines`]).
    fn agent_view(&self, mut cands: Vec<Candidate>) -> Vec<Candidate> {
        if self.agent.config.work_conserving && cands.iter().any(Candidate::is_productive) {
            cands.retain(|c| !c.is_hover());
        }
        if !self.agent.config.observe_deadlines {
            for c in &mut cands {
                c.features[features::DEADLINE_FEATURES].fill(0.0);
            }
        }
        cands
    }

    /// `cands` without returning to base while `drone` still carries every package it took
    /// off with and the hard layer admits a customer for it, when the agent is
    /// work-conserving: a sortie delivers at least one order if it can. Without it, a layer
    /// that accepts the GPT's premature returns (a soft `no_progress` cost under `safegpt`)
    /// flew drones out and straight back, about twenty times each on a map with long walls
    /// (issue 31).
    fn no_empty_sortie(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        mut cands: Vec<Candidate>,
    ) -> Vec<Candidate> {
        let full = match (obs.drone(drone), obs.aircraft(drone)) {
            (Some(me), Some(model)) => me.packages >= model.spec.capacity_packages,
            _ => false,
        };
        let home = Action::Stop(StopDecision::ReturnToBase);
        if self.agent.config.work_conserving
            && full
            && cands.iter().any(Candidate::is_productive)
            && cands.iter().any(|c| c.action == home)
        {
            cands.retain(|c| c.action != home);
            self.stats.empty_returns_withheld += 1;
        }
        cands
    }

    /// `cands` without staying on the ground once the layer has held `drone` there for
    /// [`AgentConfig::max_ground_hold_s`] while a sector was open to it.
    fn bounded_hold(
        &mut self,
        drone: DroneId,
        now_s: f64,
        mut cands: Vec<Candidate>,
    ) -> Vec<Candidate> {
        let (Some(limit), Some(&since)) = (
            self.agent.config.max_ground_hold_s,
            self.held_since.get(&drone),
        ) else {
            return cands;
        };
        if now_s - since >= limit && cands.iter().any(Candidate::is_productive) {
            cands.retain(|c| c.action != Action::Sector(SectorDecision::Idle));
            self.stats.hold_releases += 1;
        }
        cands
    }

    fn decide(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        kind: DecisionKind,
        cands: &[Candidate],
    ) -> Decided {
        // The hard layer's verdict holds for this decision only.
        let hard_override = std::mem::take(&mut self.hard_override);
        let choice = match self.seat.as_mut() {
            Some(seat) if cands.len() > 1 => seat.choose(&SeatDecision {
                drone,
                kind,
                now_s: obs.now().as_secs_f64(),
                candidates: cands,
                hard_override,
                safety: obs.safety_so_far(),
            }),
            _ => self.agent.choose(cands, self.explore.as_mut()),
        };
        let chosen = &cands[choice.index.min(cands.len() - 1)];
        if let Some(seat) = self.seat.as_mut() {
            seat.executed(drone, chosen);
        }
        let has_proposal = cands.iter().any(|c| c.is_proposal);
        self.stats.decisions += 1;
        if choice.picked == Picked::CriticOverride {
            self.stats.critic_overrides += 1;
            if choice.by_future_cost {
                self.stats.critic_overrides_by_future_cost += 1;
            }
            if choice.actor_immediate <= 0.0 {
                self.stats.critic_overrides_at_zero_cost += 1;
            }
        }
        if has_proposal && !chosen.is_proposal {
            self.stats.deviations += 1;
        }
        self.stats.episode_return += chosen.reward;
        for (total, c) in self.costs.iter_mut().zip(&chosen.costs) {
            *total += c;
        }
        let late_min = self.lateness_since_last_decision(obs, drone);
        self.costs[LATENESS] += late_min;
        if self.record {
            let slot = drone.index();
            if self.pending.len() <= slot {
                self.pending.resize(slot + 1, None);
            }
            if let Some(open) = self.pending[slot].as_mut() {
                open.later_costs[LATENESS] += late_min;
            }
            if cands.len() == 1 {
                // A forced move is not a decision: its reward and cost go to the open
                // transition, which stays open until the drone has a choice again.
                if let Some(open) = self.pending[slot].as_mut() {
                    open.reward += chosen.reward;
                    for (t, c) in open.costs.iter_mut().zip(&chosen.costs) {
                        *t += c;
                    }
                }
            } else {
                let now_s = obs.now().as_secs_f64();
                if let Some(mut done) = self.pending[slot].take() {
                    done.next_features = rows(cands);
                    done.elapsed_s = now_s - done.decided_at_s;
                    self.finished.push(done);
                }
                let mut open = Transition::open(cands, choice.index);
                open.decided_at_s = now_s;
                open.drone = drone.0;
                self.pending[slot] = Some(open);
            }
        }
        Decided {
            action: chosen.action,
            picked: choice.picked,
            actor_qc: choice.actor_qc,
            is_proposal: chosen.is_proposal,
        }
    }

    /// `drone`'s share of the fleet's lateness since its previous decision, minutes (0 when
    /// the agent's channel is off or the scenario has no deadline).
    fn lateness_since_last_decision(&mut self, obs: &Observation<'_>, drone: DroneId) -> f64 {
        if !self.agent.config.lateness_channel || obs.deadline().is_none() {
            return 0.0;
        }
        let slot = drone.index();
        if self.lateness_seen_s.len() <= slot {
            self.lateness_seen_s.resize(slot + 1, 0.0);
        }
        let now_s = obs.lateness_so_far_s();
        let since_s = now_s - std::mem::replace(&mut self.lateness_seen_s[slot], now_s);
        since_s.max(0.0) / 60.0 / obs.drone_count().max(1) as f64
    }

    /// Closes every open transition as terminal and fills in the cost totals.
    pub fn end(&mut self) {
        if let Some(seat) = self.seat.as_mut() {
            seat.end();
        }
        // Hold times are of this episode's clock.
        self.held_since.clear();
        self.routes = Routes::default();
        for slot in &mut self.pending {
            if let Some(mut t) = slot.take() {
                t.done = true;
                self.finished.push(t);
            }
        }
        let charged = !self.lateness_seen_s.is_empty();
        if charged {
            lateness_to_go(&mut self.finished, self.agent.config.cost_gamma);
        }
        self.stats.episode_cost = COSTS
            .iter()
            .map(|c| c.to_string())
            .zip(self.costs)
            .enumerate()
            .filter(|(k, _)| *k != LATENESS || charged)
            .map(|(_, kv)| kv)
            .collect();
    }

    /// The transitions recorded so far (training only), in decision order.
    pub fn take_transitions(&mut self) -> Vec<Transition> {
        std::mem::take(&mut self.finished)
    }

    /// The agent that picks when no [`Seat`] is set.
    pub fn agent(&self) -> &Arc<Agent> {
        &self.agent
    }

    /// The override threshold `b` in use.
    pub fn threshold(&self) -> f64 {
        self.agent.config.override_threshold
    }
}

/// Fills in each transition's Monte Carlo `lateness_to_go` along its drone's trajectory, from
/// the episode's end backwards: its own later lateness plus the next one's, discounted by
/// [`agent::lateness_discount`] over the time between them.
fn lateness_to_go(transitions: &mut [Transition], cost_gamma: f64) {
    let mut ahead: BTreeMap<u32, f64> = BTreeMap::new();
    for t in transitions.iter_mut().rev() {
        let next = if t.done {
            0.0
        } else {
            ahead.get(&t.drone).copied().unwrap_or(0.0)
        };
        let to_go =
            t.later_costs[LATENESS] + agent::lateness_discount(cost_gamma, t.elapsed_s) * next;
        t.lateness_to_go = Some(to_go);
        ahead.insert(t.drone, to_go);
    }
}
