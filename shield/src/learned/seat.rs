//! The learned layer's seat: who picks among a decision's candidates.
//!
//! By default the layer's own [`super::Agent`] picks. A [`Seat`] put in its place (the
//! Python environments' agent, a test's scripted chooser) sees every real decision (two or
//! more admissible candidates) with the context an outside agent needs, and is told of every
//! executed candidate, forced moves included, so it can meter reward and cost exactly as the
//! layer does. Everything else stays as it is: the GPT proposes, the hard layer filters, the
//! candidates are the admissible ones, so whatever the seat picks the hard layer's guarantee
//! holds.

use super::agent::{Choice, Picked};
use super::features::Candidate;
use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::DecisionKind;
use safegpt_engine::report::SafetyLedger;

/// One decision as a seat sees it.
#[derive(Clone, Debug)]
pub struct SeatDecision<'a> {
    /// The drone that decides.
    pub drone: DroneId,
    /// At the warehouse or at a stop.
    pub kind: DecisionKind,
    /// Simulated time of the decision, seconds.
    pub now_s: f64,
    /// The admissible candidates (at least two), in the layer's order.
    pub candidates: &'a [Candidate],
    /// Whether the hard layer rejected the GPT's proposal at this decision.
    pub hard_override: bool,
    /// The engine's safety ledger so far (see `Observation::safety_so_far`).
    pub safety: SafetyLedger,
}

/// Picks among the candidates in the layer's place.
pub trait Seat: Send {
    /// The pick for `decision`. An index out of range is clamped to the last candidate.
    fn choose(&mut self, decision: &SeatDecision<'_>) -> Choice;

    /// Told of every executed candidate and whose it is, in order, right after it is picked
    /// (forced moves, with a single candidate, included).
    fn executed(&mut self, _drone: DroneId, _chosen: &Candidate) {}

    /// Told once when the episode ends.
    fn end(&mut self) {}
}

/// A choice made outside the layer's agent: index `index`, kept as the actor's own.
pub fn outside_choice(index: usize, cands: &[Candidate]) -> Choice {
    Choice {
        index,
        picked: Picked::Actor,
        actor_qc: 0.0,
        actor_immediate: cands
            .get(index)
            .map_or(0.0, |c| c.costs.iter().sum::<f64>()),
        by_future_cost: false,
    }
}
