//! The event log of an episode: one record per thing that happened, in processing order.

use crate::ids::{CustomerId, DroneId, SectorId};
use crate::policy::{SectorDecision, StopDecision};
use crate::rng::fnv1a64;
use serde::{Deserialize, Serialize};

/// Why an action could not be carried out as asked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InvalidReason {
    /// The sector id does not exist.
    UnknownSector,
    /// The customer id does not exist.
    UnknownCustomer,
    /// The customer exists but has not ordered yet (it is invisible).
    NotYetOrdered,
    /// No path around the no-fly zones reaches the customer.
    Unreachable,
}

/// What happened.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum TraceKind {
    /// The policy answered at the warehouse.
    SectorDecision {
        /// The answer.
        decision: SectorDecision,
        /// What the policy said about it (raw LLM text, overrides), if anything.
        #[serde(skip_serializing_if = "Option::is_none", default)]
        note: Option<serde_json::Value>,
    },
    /// The policy answered at a stop.
    StopDecision {
        /// The answer.
        decision: StopDecision,
        /// What the policy said about it, if anything.
        #[serde(skip_serializing_if = "Option::is_none", default)]
        note: Option<serde_json::Value>,
    },
    /// A decision could not be carried out; the drone idles instead.
    InvalidAction {
        /// Why.
        reason: InvalidReason,
    },
    /// Loaded and taking off for a sector.
    TakeOff {
        /// The sector.
        sector: SectorId,
        /// Packages loaded.
        packages: u32,
    },
    /// Left for a customer.
    Depart {
        /// Where to.
        customer: CustomerId,
        /// Leg length, metres.
        distance_m: f64,
    },
    /// Left for the warehouse.
    ReturnHome {
        /// Leg length, metres.
        distance_m: f64,
    },
    /// Package delivered.
    Delivered {
        /// To whom.
        customer: CustomerId,
    },
    /// Arrived at (or finished hovering over) a customer who was already served: wasted.
    DuplicateVisit {
        /// The customer.
        customer: CustomerId,
    },
    /// Arrived at a customer with no package on board: wasted.
    NoPackage {
        /// The customer.
        customer: CustomerId,
    },
    /// Hovering in place for a step.
    HoverIdle,
    /// Staying on the ground for a step.
    GroundIdle,
    /// Touched down at the warehouse.
    Landed,
    /// All chargers busy: waiting.
    ChargeQueued,
    /// On a charger.
    ChargeStart {
        /// Energy to be added, joules.
        energy_j: f64,
    },
    /// Off the charger.
    ChargeDone,
    /// Battery empty away from the warehouse: lost.
    Lost,
    /// Battery empty while landing at the warehouse: grounded.
    Inactive,
    /// A new order.
    OrderArrived {
        /// The customer.
        customer: CustomerId,
    },
    /// The episode ended.
    EpisodeEnd {
        /// `all_served` or `horizon`.
        reason: String,
    },
}

/// One line of the trace.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceRecord {
    /// Simulated time, microseconds.
    pub t_us: u64,
    /// The drone concerned, if any.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub drone: Option<DroneId>,
    /// What happened.
    #[serde(flatten)]
    pub kind: TraceKind,
    /// The drone's state of charge right after, joules.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub battery_j: Option<f64>,
}

/// Renders records as JSON lines (one object per line, trailing newline).
pub fn to_json_lines(records: &[TraceRecord]) -> String {
    let mut out = String::with_capacity(records.len() * 96);
    for r in records {
        // Serialising plain data into a String cannot fail.
        out.push_str(&serde_json::to_string(r).unwrap_or_default());
        out.push('\n');
    }
    out
}

/// A stable 64-bit hash of the JSON-lines rendering, as 16 hex digits.
pub fn trace_hash(records: &[TraceRecord]) -> String {
    format!("{:016x}", fnv1a64(to_json_lines(records).as_bytes()))
}
