//! `gpt_only`: both GPT tiers decide and the engine executes, as in the paper's baseline.
//!
//! Each decision renders the tier's state, asks the backend, and parses the reply. A reply
//! that does not parse, is truncated, or is `<pass>` is counted and replaced by the tier's
//! fallback: stay on the ground at the warehouse, return to base in the air. So is a failed
//! call under `[llm] on_error = "fallback"` (counted as `backend_errors` too; see
//! [`safegpt_llm::on_error`]). Every proposal enters the GPT replay buffer, which later
//! prompts show.
//!
//! When the backend can have several calls in flight ([`Backend::concurrency`] above 1), the
//! decisions the engine announces for one instant ([`Policy::prepare`]) are planned from that
//! one observation: their states are built together, sent with [`Backend::complete_many`],
//! and each reply is kept for its drone until the engine asks for that decision. Parsing,
//! fallbacks, counts and memory then happen as the engine asks, in its fixed order.
//!
//! With `follow_route = true` the planner keeps the fleet's route plan
//! ([`safegpt_shield::fleet_plan`], the `planner` baseline's): a drone that takes off for a
//! sector boards the first queued trip that starts there and fits its charge, and each
//! On-Device prompt offers `follow_route()`, the trip's next stop, before the other commands.
//! The reply `follow_route()` becomes a move to that stop; without a route on offer it is
//! malformed. The wrappers ask [`GptPlanner::route_next`] for the same stop, for the learned
//! layer's candidates and the hard layer's fallback.

use crate::note::GptNote;
use crate::registry::{Family, PolicyDescriptor};
use safegpt_engine::ids::{CustomerId, DroneId, SectorId};
use safegpt_engine::policy::{
    DecisionKind, Observation, PendingDecision, SectorDecision, StopDecision,
};
use safegpt_engine::policy::{Lifecycle, PolicyData, PolicyFailure, Wrapper};
use safegpt_engine::time::SimTime;
use safegpt_llm::memory::{GptBuffer, MemoryEntry};
use safegpt_llm::miss::is_stand_in_reply;
use safegpt_llm::on_error::is_error_reply;
use safegpt_llm::parse::{GlobalReply, OnDeviceReply, parse_global, parse_on_device};
use safegpt_llm::prompt::PromptSet;
use safegpt_llm::request::Tier;
use safegpt_llm::state::{OnDeviceState, global_state, on_device_state, sector_names};
use safegpt_llm::{Backend, Call, Completion, LlmError, TierSettings, TierState};
pub use safegpt_shield::Proposal;
use safegpt_shield::fleet_plan::FleetPlan;
use serde::Serialize;
use std::collections::BTreeMap;

/// Counts per tier.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(default)]
pub struct TierCounts {
    /// Calls made.
    pub calls: u64,
    /// Replies that parsed to an action.
    pub parsed: u64,
    /// `<pass>` replies.
    pub passes: u64,
    /// Malformed or truncated replies (including failed calls under `on_error = "fallback"`).
    pub malformed: u64,
    /// Calls that failed after the client's retries and became malformed proposals
    /// (`on_error = "fallback"`); left out of the report when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub backend_errors: u64,
    /// Replies `follow_route()` that became a move to the route's next stop; left out of the
    /// report when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub follow_route: u64,
    /// Prompt tokens reported.
    pub prompt_tokens: u64,
    /// Completion tokens reported.
    pub completion_tokens: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// The GPT planner: two tiers over one backend.
pub struct GptPlanner {
    backend: Box<dyn Backend>,
    prompts: PromptSet,
    global: TierSettings,
    on_device: TierSettings,
    /// The GPT replay buffer.
    pub memory: GptBuffer,
    memory_in_prompt: usize,
    max_customers: usize,
    counts: BTreeMap<&'static str, TierCounts>,
    failure: Option<PolicyFailure>,
    /// The raw reply of the last call.
    pub last_raw: String,
    /// Whether the last reply was the stand-in's answer to a cassette miss
    /// (`on_cassette_miss = "stand_in"`).
    pub last_stand_in: bool,
    /// Whether announced same-instant decisions are asked for together.
    batch: bool,
    /// Replies fetched by [`GptPlanner::prepare`], until their decision is asked for.
    prefetched: BTreeMap<PendingDecision, Prefetched>,
    /// The fleet's route plan, when `follow_route` is on.
    route: Option<FleetPlan>,
}

/// A reply fetched ahead of its decision.
struct Prefetched {
    /// The instant it was planned for.
    at: SimTime,
    result: Result<Completion, LlmError>,
}

impl GptPlanner {
    /// A planner over `backend`.
    pub fn new(
        backend: Box<dyn Backend>,
        prompts: PromptSet,
        global: TierSettings,
        on_device: TierSettings,
        memory_in_prompt: usize,
        max_customers: usize,
    ) -> GptPlanner {
        let batch = backend.concurrency() > 1;
        GptPlanner {
            batch,
            prefetched: BTreeMap::new(),
            backend,
            prompts,
            global,
            on_device,
            memory: GptBuffer::new(256),
            memory_in_prompt,
            max_customers,
            counts: BTreeMap::new(),
            failure: None,
            last_raw: String::new(),
            last_stand_in: false,
            route: None,
        }
    }

    /// This planner with a fleet route plan: On-Device prompts offer `follow_route()`.
    pub fn with_fleet_plan(mut self) -> GptPlanner {
        self.route = Some(FleetPlan::new());
        self
    }

    /// The next stop of `drone`'s planned route (the plan brought up to date first), when the
    /// fleet plan is on and the stop keeps the reserve.
    pub fn route_next(&mut self, obs: &Observation<'_>, drone: DroneId) -> Option<CustomerId> {
        let plan = self.route.as_mut()?;
        plan.refresh(obs);
        plan.next_stop(obs, drone)
    }

    /// What is left of `drone`'s planned trip, in order (`None` without a fleet plan).
    pub fn route_trip(&self, drone: DroneId) -> Option<&[CustomerId]> {
        self.route.as_ref().map(|p| p.trip(drone))
    }

    /// `drone` leaves the warehouse with `decision`: it boards the first queued trip that
    /// starts in that sector and fits its charge, if any (fleet plan only).
    pub fn took_off(&mut self, obs: &Observation<'_>, drone: DroneId, decision: SectorDecision) {
        if let (Some(plan), SectorDecision::Sector(s)) = (self.route.as_mut(), decision) {
            plan.board(obs, drone, Some(s));
        }
    }

    /// `drone` is at the warehouse: its trip's unreached customers go back to the plan.
    fn route_landed(&mut self, obs: &Observation<'_>, drone: DroneId) {
        if let Some(plan) = self.route.as_mut() {
            plan.landed(drone);
            plan.refresh(obs);
        }
    }

    /// The On-Device state of `drone`, with `follow_route()` offered when the plan has a
    /// next stop for it.
    fn stop_state(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        memory: Vec<MemoryEntry>,
    ) -> Option<OnDeviceState> {
        let next = self.route_next(obs, drone);
        let mut state = on_device_state(obs, drone, self.max_customers, memory)?;
        if let Some(c) = next {
            state.offer_route(obs, drone, c);
        }
        Some(state)
    }

    /// Plans the announced decisions `pending` together from `obs`: builds each one's state,
    /// sends them with [`Backend::complete_many`], and keeps each reply until
    /// [`GptPlanner::propose_sector`] or [`GptPlanner::propose_stop`] asks for that decision.
    /// Does nothing unless the backend's concurrency is above 1.
    pub fn prepare(&mut self, obs: &Observation<'_>, pending: &[PendingDecision]) {
        self.prefetched.clear();
        if !self.batch || self.failure.is_some() {
            return;
        }
        let mut planned = Vec::with_capacity(pending.len());
        for &p in pending {
            let state = match p.kind {
                DecisionKind::Sector => {
                    let memory = self.memory.recent(self.memory_in_prompt, None);
                    global_state(obs, p.drone, memory).map(TierState::Global)
                }
                DecisionKind::Stop => {
                    let memory = self.memory.recent(self.memory_in_prompt, Some(p.drone.0));
                    self.stop_state(obs, p.drone, memory)
                        .map(TierState::OnDevice)
                }
            };
            // No state (an unknown drone): the decision falls back when it is asked for.
            if let Some(state) = state {
                planned.push((p, state));
            }
        }
        let calls: Vec<Call<'_>> = planned
            .iter()
            .map(|(_, state)| Call {
                state,
                prompts: &self.prompts,
                settings: match state {
                    TierState::Global(_) => &self.global,
                    TierState::OnDevice(_) => &self.on_device,
                },
            })
            .collect();
        let results = self.backend.complete_many(&calls);
        let at = obs.now();
        for ((p, _), result) in planned.into_iter().zip(results) {
            self.prefetched.insert(p, Prefetched { at, result });
        }
    }

    /// The reply [`GptPlanner::prepare`] fetched for this decision, if any.
    fn take_prefetched(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        kind: DecisionKind,
    ) -> Option<Result<Completion, LlmError>> {
        let p = self.prefetched.remove(&PendingDecision { drone, kind })?;
        (p.at == obs.now()).then_some(p.result)
    }

    fn ask(&mut self, tier: Tier, state: TierState) -> Option<Completion> {
        if self.failure.is_some() {
            return None;
        }
        let settings = match state {
            TierState::Global(_) => &self.global,
            TierState::OnDevice(_) => &self.on_device,
        };
        let call = Call {
            state: &state,
            prompts: &self.prompts,
            settings,
        };
        let result = self.backend.complete(&call);
        self.account(tier, result)
    }

    /// Counts one answered call; a backend error becomes the planner's failure.
    fn account(&mut self, tier: Tier, result: Result<Completion, LlmError>) -> Option<Completion> {
        if self.failure.is_some() {
            return None;
        }
        let counts = self.counts.entry(tier.name()).or_default();
        counts.calls += 1;
        match result {
            Ok(c) => {
                if is_error_reply(&c) {
                    counts.backend_errors += 1;
                }
                counts.prompt_tokens += c.prompt_tokens;
                counts.completion_tokens += c.completion_tokens;
                Some(c)
            }
            Err(e) => {
                self.failure = Some(PolicyFailure::new(e));
                None
            }
        }
    }

    fn tally(&mut self, tier: Tier, parsed: bool, pass: bool) {
        let c = self.counts.entry(tier.name()).or_default();
        if pass {
            c.passes += 1;
        } else if parsed {
            c.parsed += 1;
        } else {
            c.malformed += 1;
        }
    }

    /// Asks the Global GPT about `drone`.
    pub fn propose_sector(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
    ) -> Proposal<SectorDecision> {
        self.route_landed(obs, drone);
        let reply = match self.take_prefetched(obs, drone, DecisionKind::Sector) {
            Some(result) => self.account(Tier::Global, result),
            None => {
                let memory = self.memory.recent(self.memory_in_prompt, None);
                let Some(state) = global_state(obs, drone, memory) else {
                    return Proposal::Malformed;
                };
                self.ask(Tier::Global, TierState::Global(state))
            }
        };
        let Some(reply) = reply else {
            return Proposal::Malformed;
        };
        self.last_raw = raw_text(&reply);
        self.last_stand_in = is_stand_in_reply(&reply);
        let parsed = if reply.finish_reason == "length" || is_error_reply(&reply) {
            GlobalReply::Malformed(reply.content)
        } else {
            parse_global(&reply.content, &sector_names(obs))
        };
        let p = match parsed {
            GlobalReply::Sector(i) => Proposal::Action(SectorDecision::Sector(SectorId(i as u32))),
            GlobalReply::Idle => Proposal::Action(SectorDecision::Idle),
            GlobalReply::Pass => Proposal::Pass,
            GlobalReply::Malformed(_) => Proposal::Malformed,
        };
        self.tally(
            Tier::Global,
            matches!(p, Proposal::Action(_)),
            p == Proposal::Pass,
        );
        p
    }

    /// Asks the On-Device GPT about `drone`.
    pub fn propose_stop(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
    ) -> Proposal<StopDecision> {
        let reply = match self.take_prefetched(obs, drone, DecisionKind::Stop) {
            Some(result) => self.account(Tier::OnDevice, result),
            None => {
                let memory = self.memory.recent(self.memory_in_prompt, Some(drone.0));
                let Some(state) = self.stop_state(obs, drone, memory) else {
                    return Proposal::Malformed;
                };
                self.ask(Tier::OnDevice, TierState::OnDevice(state))
            }
        };
        let Some(reply) = reply else {
            return Proposal::Malformed;
        };
        self.last_raw = raw_text(&reply);
        self.last_stand_in = is_stand_in_reply(&reply);
        let parsed = if reply.finish_reason == "length" || is_error_reply(&reply) {
            OnDeviceReply::Malformed(reply.content)
        } else {
            parse_on_device(&reply.content)
        };
        let p = match parsed {
            OnDeviceReply::MoveTo(id) => {
                Proposal::Action(StopDecision::MoveToCustomer(CustomerId(id)))
            }
            OnDeviceReply::ReturnToBase => Proposal::Action(StopDecision::ReturnToBase),
            OnDeviceReply::Idle => Proposal::Action(StopDecision::Idle),
            OnDeviceReply::FollowRoute => match self.route_next(obs, drone) {
                Some(c) => {
                    self.counts
                        .entry(Tier::OnDevice.name())
                        .or_default()
                        .follow_route += 1;
                    Proposal::Action(StopDecision::MoveToCustomer(c))
                }
                None => Proposal::Malformed,
            },
            OnDeviceReply::Pass => Proposal::Pass,
            OnDeviceReply::Malformed(_) => Proposal::Malformed,
        };
        self.tally(
            Tier::OnDevice,
            matches!(p, Proposal::Action(_)),
            p == Proposal::Pass,
        );
        p
    }

    /// Remembers a proposal and its fate for later prompts.
    pub fn remember(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        tier: Tier,
        proposal: String,
        reason: Option<String>,
    ) {
        self.memory.push(MemoryEntry {
            time_s: obs.now().0 / 1_000_000,
            drone: drone.0,
            tier: tier.name().into(),
            proposal,
            overridden: reason.is_some(),
            reason,
        });
    }

    /// The first fatal backend error, if any.
    pub fn failure(&self) -> Option<PolicyFailure> {
        self.failure.clone()
    }

    /// Flushes the backend.
    pub fn finish(&mut self) {
        if let Err(e) = self.backend.finish() {
            self.failure.get_or_insert(PolicyFailure::new(e));
        }
    }

    /// Counts per tier and the backend's own totals.
    pub fn stats(&self) -> crate::PolicyStats {
        crate::PolicyStats {
            backend: Some(self.backend.describe()),
            tiers: Some(
                self.counts
                    .iter()
                    .map(|(k, v)| (k.to_string(), v.clone()))
                    .collect(),
            ),
            backend_stats: Some(self.backend.stats()),
            replans: self.route.as_ref().map(|p| p.stats.replans),
            sortie_plans: self.route.as_ref().map(|p| p.stats.plans),
            absorbed: self.route.as_ref().map(|p| p.stats.absorbed),
            boarded: self.route.as_ref().map(|p| p.stats.boarded),
            split: self.route.as_ref().map(|p| p.stats.split),
            ..Default::default()
        }
    }
}

impl Lifecycle for GptPlanner {
    fn prepare(&mut self, obs: &Observation<'_>, pending: &[PendingDecision]) {
        GptPlanner::prepare(self, obs, pending);
    }

    fn failure(&self) -> Option<PolicyFailure> {
        GptPlanner::failure(self)
    }

    fn episode_end(&mut self) {
        self.finish();
    }
}

/// The reply text kept for the trace note; a failed call (`on_error = "fallback"`) shows as
/// `<error: KIND>`.
fn raw_text(reply: &Completion) -> String {
    if is_error_reply(reply) {
        format!("<{}>", reply.finish_reason)
    } else {
        reply.content.clone()
    }
}

/// A proposal's text for traces and memory.
pub(crate) fn describe<T: std::fmt::Display>(p: &Proposal<T>) -> String {
    match p {
        Proposal::Action(a) => a.to_string(),
        Proposal::Pass => "<pass>".into(),
        Proposal::Malformed => "malformed".into(),
    }
}

/// The last proposal a [`GptOnly`] received, before its fallback.
#[derive(Clone, Debug, PartialEq)]
pub enum LastProposal {
    /// From the Global tier.
    Sector(Proposal<SectorDecision>),
    /// From the On-Device tier.
    Stop(Proposal<StopDecision>),
}

/// `gpt_only`'s registry entry.
pub(crate) const DESCRIPTOR: PolicyDescriptor = PolicyDescriptor {
    name: "gpt_only",
    summary: "both GPT tiers decide and the engine executes, unshielded",
    family: Family::Llm { hard_layer: false },
    colour: (213, 94, 0),
    build: |b| Ok(Box::new(GptOnly::new(crate::parts::gpt_tiers(b)?))),
};

/// The `gpt_only` policy.
pub struct GptOnly {
    planner: GptPlanner,
    note: Option<GptNote>,
    /// The last proposal, as parsed.
    pub last: Option<LastProposal>,
}

impl GptOnly {
    /// `gpt_only` over a planner.
    pub fn new(planner: GptPlanner) -> GptOnly {
        GptOnly {
            planner,
            note: None,
            last: None,
        }
    }

    fn note(&mut self, tier: Tier, proposal: String, fallback: bool) {
        self.note = Some(GptNote {
            tier,
            raw: self.planner.last_raw.clone(),
            stand_in: self.planner.last_stand_in,
            proposal,
            fallback,
        });
    }
}

impl Wrapper for GptOnly {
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
        self.last = Some(LastProposal::Sector(p.clone()));
        let text = describe(&p);
        let (decision, reason) = match p {
            Proposal::Action(a) => (a, None),
            Proposal::Pass => (SectorDecision::Idle, Some("pass".to_string())),
            Proposal::Malformed => (SectorDecision::Idle, Some("malformed".to_string())),
        };
        self.note(Tier::Global, text.clone(), reason.is_some());
        self.planner
            .remember(obs, drone, Tier::Global, text, reason);
        self.planner.took_off(obs, drone, decision);
        decision
    }

    fn wrap_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let p = self.planner.propose_stop(obs, drone);
        self.last = Some(LastProposal::Stop(p.clone()));
        let text = describe(&p);
        let (decision, reason) = match p {
            Proposal::Action(a) => (a, None),
            Proposal::Pass => (StopDecision::ReturnToBase, Some("pass".to_string())),
            Proposal::Malformed => (StopDecision::ReturnToBase, Some("malformed".to_string())),
        };
        self.note(Tier::OnDevice, text.clone(), reason.is_some());
        self.planner
            .remember(obs, drone, Tier::OnDevice, text, reason);
        decision
    }

    fn wrap_note(&mut self) -> Option<PolicyData> {
        self.note.take().map(PolicyData::new)
    }

    fn wrap_stats(&self) -> Option<PolicyData> {
        Some(PolicyData::new(self.planner.stats()))
    }
}
