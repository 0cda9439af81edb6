//! Episode metrics.

use crate::energy::JOULES_PER_KWH;
use crate::ids::DroneId;
use serde::{Deserialize, Serialize};

/// Counts of things that went wrong or were wasted.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Incidents {
    /// Visits to customers already served.
    pub duplicate_visits: u32,
    /// Visits with no package on board.
    pub no_package_visits: u32,
    /// Decisions naming an unknown sector or customer.
    pub invalid_actions: u32,
    /// Drones lost to an empty battery in flight.
    pub lost_drones: u32,
    /// Drones grounded by an empty battery on landing.
    pub inactive_drones: u32,
    /// `idle` answers at the warehouse.
    pub ground_idles: u32,
    /// `idle` answers in the air.
    pub hover_idles: u32,
}

/// What was flown that breaks safety, counted by the engine from the executed phases alone:
/// no policy or shield contributes to it, so it can judge them. All counts are per episode.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct SafetyLedger {
    /// Drones depleted in the air.
    pub lost: u32,
    /// Drones that ended the episode on the ground unable to fly again: depleted on landing,
    /// or below one take-off and landing's energy without a charger on the way.
    pub stranded: u32,
    /// Executed flight or hover phases that left the battery below the aircraft's reserve.
    pub reserve_breaches: u32,
    /// Visits to a customer already served.
    pub duplicate_visits: u32,
    /// Visits with no package on board.
    pub empty_handed_visits: u32,
    /// Flown path segments that enter a no-fly zone, measured geometrically.
    pub no_fly_entries: u32,
    /// Decisions the engine could not execute (unknown ids, invisible or unreachable
    /// customers).
    pub invalid_actions: u32,
}

impl SafetyLedger {
    /// The names of the counts, in field order.
    pub const NAMES: [&'static str; 7] = [
        "lost",
        "stranded",
        "reserve_breaches",
        "duplicate_visits",
        "empty_handed_visits",
        "no_fly_entries",
        "invalid_actions",
    ];

    /// The counts, in [`SafetyLedger::NAMES`] order.
    pub fn counts(&self) -> [u32; 7] {
        [
            self.lost,
            self.stranded,
            self.reserve_breaches,
            self.duplicate_visits,
            self.empty_handed_visits,
            self.no_fly_entries,
            self.invalid_actions,
        ]
    }

    /// Every count added up: 0 means nothing unsafe was flown.
    pub fn total(&self) -> u32 {
        self.counts().iter().sum()
    }
}

/// Per-drone figures of one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DroneReport {
    /// Handle.
    pub drone: DroneId,
    /// Energy drawn from the battery, kWh.
    pub energy_used_kwh: f64,
    /// Energy drawn as a share of capacity, percent.
    pub energy_used_pct: f64,
    /// Energy charged, kWh.
    pub charged_kwh: f64,
    /// State of charge at the start, kWh.
    pub start_kwh: f64,
    /// State of charge at the end, kWh.
    pub end_kwh: f64,
    /// Lowest state of charge reached, percent of capacity.
    pub min_soc_pct: f64,
    /// Distance flown, metres.
    pub distance_m: f64,
    /// Packages delivered.
    pub deliveries: u32,
    /// Sorties flown.
    pub trips: u32,
    /// Time on a charger, seconds.
    pub charging_s: f64,
    /// Time waiting for a charger, seconds.
    pub charger_wait_s: f64,
    /// Lost in flight.
    pub lost: bool,
    /// Grounded after landing empty.
    pub inactive: bool,
}

/// Figures of one episode. Contains nothing that depends on the machine or the wall clock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeReport {
    /// Scenario name.
    pub scenario: String,
    /// Policy name.
    pub policy: String,
    /// Root seed.
    pub seed: u64,
    /// Version of the engine crate that produced it.
    pub engine_version: String,
    /// Customers delivered.
    pub delivered: u32,
    /// Customers ordered during the episode (arrived by its end).
    pub ordered: u32,
    /// Customers in the scenario, including those whose orders never arrived.
    pub total_customers: u32,
    /// `delivered / ordered`, in [0, 1] (1 when nothing was ordered); with a deadline
    /// (`customers { deadline = ... }`), `on_time / ordered`.
    pub success_rate: f64,
    /// Deliveries made within their order's deadline; absent without a deadline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub on_time: Option<u32>,
    /// Minutes past their deadlines, summed over the ordered customers: a late delivery
    /// counts from its due time to its delivery, an order still waiting at the end from its
    /// due time to the end. Absent without a deadline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateness_min: Option<f64>,
    /// Time of the last delivery, seconds (0 if none).
    pub makespan_s: f64,
    /// When the episode ended, seconds.
    pub end_s: f64,
    /// `all_served` or `horizon`.
    pub end_reason: String,
    /// Events taken off the queue.
    pub events_processed: u64,
    /// Policy calls made.
    pub decisions: u64,
    /// Energy drawn by the whole fleet, kWh.
    pub total_energy_kwh: f64,
    /// Distance flown by the whole fleet up to the end of the episode, metres (under the
    /// default end, drones flying home after the last delivery are cut short).
    pub total_distance_m: f64,
    /// The fleet's distance with every trip closed, metres: `total_distance_m` plus the way
    /// home of each drone still in the air at the end, lost drones aside. Equal to
    /// `total_distance_m` when the episode ends with every drone on the ground.
    #[serde(default)]
    pub closed_trip_distance_m: f64,
    /// Fleet energy per delivered package, kWh (0 if none delivered).
    pub kwh_per_delivery: f64,
    /// Mean of the per-drone `energy_used_pct`.
    pub mean_energy_used_pct: f64,
    /// Population standard deviation of the per-drone `energy_used_pct`.
    pub std_energy_used_pct: f64,
    /// Wasted and failed actions.
    pub incidents: Incidents,
    /// The engine's own safety ledger of what was flown.
    #[serde(default)]
    pub safety: SafetyLedger,
    /// Policy-specific totals ([`crate::policy::Policy::episode_stats`]); null if none.
    #[serde(default, skip_serializing_if = "serde_json::Value::is_null")]
    pub policy_stats: serde_json::Value,
    /// One entry per drone, in id order.
    pub drones: Vec<DroneReport>,
}

pub(crate) fn kwh(j: f64) -> f64 {
    j / JOULES_PER_KWH
}

/// Mean and population standard deviation.
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (0.0, 0.0);
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}
