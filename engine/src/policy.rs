//! The interface between the world and whatever flies the fleet.
//!
//! The engine calls a [`Policy`] at two kinds of decision point: when a drone is ready at the
//! warehouse ([`Policy::assign_sector`]) and whenever an airborne drone needs its next stop
//! ([`Policy::next_stop`]). The policy sees a read-only [`Observation`]. The engine executes
//! whatever it is told, as the paper's GPT-only set-up does; a decision that cannot be carried
//! out (an unknown sector or customer) is recorded as an invalid action and the drone idles.
//!
//! When several decisions fall at one simulated instant, the engine first announces them with
//! [`Policy::prepare`], so a policy that waits on something slow (an LLM server) can work on
//! them together. It still asks for them one at a time, in its fixed event order, and applies
//! each answer before asking the next, so the outcome never depends on how the policy
//! overlapped its work.

use crate::ids::{CustomerId, DroneId, SectorId};
pub use crate::observation::{CustomerView, DroneView, Observation};
pub use data::PolicyData;
pub use failure::PolicyFailure;

mod data;
mod failure;
use serde::{Deserialize, Serialize};
use std::fmt;

/// The answer at the warehouse: a sector to serve, or stay on the ground for one step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SectorDecision {
    /// Load packages, take off and serve this sector.
    Sector(SectorId),
    /// Stay on the ground for one decision step.
    Idle,
}

/// The answer at a stop: where to go next.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopDecision {
    /// Fly to this customer and drop a package there.
    MoveToCustomer(CustomerId),
    /// Fly back to the warehouse, land and recharge.
    ReturnToBase,
    /// Hover in place for one decision step.
    Idle,
}

/// Which question a drone is going to be asked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DecisionKind {
    /// [`Policy::assign_sector`]: the drone is ready at the warehouse.
    Sector,
    /// [`Policy::next_stop`]: the airborne drone needs its next stop.
    Stop,
}

/// A decision the engine will ask for later at the current instant (see [`Policy::prepare`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct PendingDecision {
    /// The drone that will be asked.
    pub drone: DroneId,
    /// What it will be asked.
    pub kind: DecisionKind,
}

impl fmt::Display for SectorDecision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SectorDecision::Sector(s) => write!(f, "go_to_sector({})", s.0),
            SectorDecision::Idle => f.write_str("idle"),
        }
    }
}

impl fmt::Display for StopDecision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopDecision::MoveToCustomer(c) => write!(f, "move_to_customer({})", c.0),
            StopDecision::ReturnToBase => f.write_str("return_to_base()"),
            StopDecision::Idle => f.write_str("idle()"),
        }
    }
}

/// Decides for the fleet. Implementations must be deterministic given their own state and the
/// observations they are shown, or replays will differ.
pub trait Policy {
    /// A short name for reports (e.g. `greedy`).
    fn name(&self) -> &str;

    /// Called when `drone` is on the ground at the warehouse, charged and ready.
    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision;

    /// Called when airborne `drone` needs its next stop: after take-off, after each drop (or
    /// wasted visit) and after hovering.
    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision;

    /// Announces decisions that fall at the current instant, before the first of them is asked
    /// for. Called only when two or more are due; the default does nothing.
    ///
    /// `pending` lists, in the order the engine will ask, every drone that is ready at the
    /// warehouse or has just finished a take-off or a hover at this instant, as seen before any
    /// of them is asked. Each listed decision is then asked for exactly once, in this order and
    /// with an observation of its own time, unless the episode ends first (every customer
    /// served, or a [`Policy::failure`]). A listed drone's own state does not change before it
    /// is asked; the rest of the world may (earlier answers are applied first, and other events
    /// of the instant, such as a drop completing, can come in between). Decisions that follow
    /// other events (a drop, a wasted visit) or become due later in the instant are not listed;
    /// they are asked for as usual, and a later group of two or more is announced on its own.
    ///
    /// A policy may use this to plan the listed decisions together from `obs` (the GPT planner
    /// sends their requests concurrently). Whatever it does, it must stay deterministic. A
    /// policy that wraps another should forward the call, or the inner one never batches.
    fn prepare(&mut self, _obs: &Observation<'_>, _pending: &[PendingDecision]) {}

    /// Details of the decision just returned, for the trace (for example the raw LLM text,
    /// how it parsed, and whether a shield replaced it). The engine asks right after each
    /// decision when it records a trace, and writes the note as JSON there; policies should
    /// drop any older note then.
    fn decision_note(&mut self) -> Option<PolicyData> {
        None
    }

    /// A fatal problem (for example a strict cassette replay that found no recorded reply),
    /// with its error's type kept. The engine stops the episode as soon as this returns
    /// `Some`; the caller reports it.
    fn failure(&self) -> Option<PolicyFailure> {
        None
    }

    /// Called once when the episode ends, before [`Policy::episode_stats`] (flush buffers,
    /// close cassettes). Problems go to [`Policy::failure`].
    fn episode_end(&mut self) {}

    /// Policy-specific totals for the episode report (calls, tokens, hallucinations, ...).
    /// Must be deterministic: use sorted maps. The engine keeps the value typed in
    /// [`crate::sim::EpisodeOutcome::policy_stats`] and writes it as JSON into the report.
    fn episode_stats(&self) -> Option<PolicyData> {
        None
    }
}

/// The calls a wrapper hands on to what it wraps: batching announcements, failures and the
/// episode's end. Implemented by every `dyn Policy`, and by planners that are not policies
/// themselves (the GPT tiers).
pub trait Lifecycle {
    /// See [`Policy::prepare`].
    fn prepare(&mut self, obs: &Observation<'_>, pending: &[PendingDecision]);
    /// See [`Policy::failure`].
    fn failure(&self) -> Option<PolicyFailure>;
    /// See [`Policy::episode_end`].
    fn episode_end(&mut self);
}

impl Lifecycle for dyn Policy + '_ {
    fn prepare(&mut self, obs: &Observation<'_>, pending: &[PendingDecision]) {
        Policy::prepare(self, obs, pending);
    }

    fn failure(&self) -> Option<PolicyFailure> {
        Policy::failure(self)
    }

    fn episode_end(&mut self) {
        Policy::episode_end(self);
    }
}

/// A policy built around another decision maker (a shield around a planner, a meter around a
/// policy). Implementing this instead of [`Policy`] gives a [`Policy`] whose `prepare`,
/// `failure` and `episode_end` always reach the wrapped one, so a new wrapper cannot forget to
/// forward them (a forgotten `prepare` silently stops the GPT planner from batching).
pub trait Wrapper {
    /// What is wrapped.
    type Inner: Lifecycle + ?Sized;
    /// The wrapped decision maker.
    fn inner(&self) -> &Self::Inner;
    /// The wrapped decision maker, mutably.
    fn inner_mut(&mut self) -> &mut Self::Inner;
    /// See [`Policy::name`].
    fn wrapper_name(&self) -> &str;
    /// See [`Policy::assign_sector`].
    fn wrap_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision;
    /// See [`Policy::next_stop`].
    fn wrap_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision;
    /// See [`Policy::decision_note`].
    fn wrap_note(&mut self) -> Option<PolicyData>;
    /// See [`Policy::episode_stats`].
    fn wrap_stats(&self) -> Option<PolicyData>;
    /// The wrapper's own work at the episode's end, done before the wrapped one's.
    fn wrapper_end(&mut self) {}
}

impl<W: Wrapper> Policy for W {
    fn name(&self) -> &str {
        self.wrapper_name()
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        self.wrap_sector(obs, drone)
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        self.wrap_stop(obs, drone)
    }

    fn prepare(&mut self, obs: &Observation<'_>, pending: &[PendingDecision]) {
        self.inner_mut().prepare(obs, pending);
    }

    fn decision_note(&mut self) -> Option<PolicyData> {
        self.wrap_note()
    }

    fn failure(&self) -> Option<PolicyFailure> {
        self.inner().failure()
    }

    fn episode_end(&mut self) {
        self.wrapper_end();
        self.inner_mut().episode_end();
    }

    fn episode_stats(&self) -> Option<PolicyData> {
        self.wrap_stats()
    }
}
