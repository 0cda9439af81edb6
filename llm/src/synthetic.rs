//! A deterministic stand-in for a GPT planner that hallucinates at configurable rates.
//!
//! It reads the same structured state the prompts are rendered from (it never renders them,
//! which keeps offline training and sweeps fast), answers mostly sensibly, and replies in the
//! same text format a real model uses, so every reply goes through the real parsers.
//!
//! Sensible answers: the Global tier picks the sector with the most unclaimed orders per drone
//! already there (idle if none is left or the battery is near its reserve); the On-Device tier
//! picks the nearest unclaimed listed customer whose round trip keeps the reserve, else
//! returns to base.
//!
//! Hallucinations: before answering, the model draws one uniform number per kind of its tier
//! from the `("policy", 0)` stream. A kind fires when its draw is below its rate *and* the
//! state admits a wrong answer of that kind (for example, a duplicate visit needs a served or
//! claimed customer); otherwise the answer stays sensible and the attempt is counted as not
//! applicable. Rates are per decision of the tier the kind belongs to.

use super::backend::{Backend, Call, Completion, LlmError, TierState};
use super::state::{GlobalState, OnDeviceState};
use safegpt_engine::rng::{self, StreamRng, unit_f64};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Per-decision probabilities of each kind of hallucination.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct HallucinationRates {
    /// On-Device: a customer already served or claimed by another drone. Paper: 0.0064.
    pub duplicate_visit: f64,
    /// On-Device: a customer whose round trip breaks the reserve; Global: dispatch on a
    /// battery near its reserve. Paper: 0.0024.
    pub battery_unsafe: f64,
    /// On-Device: a listed customer other than the nearest. Paper: 0.0008.
    pub inefficient_route: f64,
    /// Global: the sector with the fewest unclaimed orders instead of the most. Paper: 0.0004.
    pub sector_imbalance: f64,
    /// Both tiers: a reply that does not parse. Not in the paper's table; default 0.
    pub malformed: f64,
    /// On-Device: a customer whose straight leg crosses a no-fly zone. Default 0.
    pub no_fly: f64,
}

impl Default for HallucinationRates {
    /// The paper's Table V.
    fn default() -> Self {
        HallucinationRates {
            duplicate_visit: 0.0064,
            battery_unsafe: 0.0024,
            inefficient_route: 0.0008,
            sector_imbalance: 0.0004,
            malformed: 0.0,
            no_fly: 0.0,
        }
    }
}

impl HallucinationRates {
    /// Every rate set to `p` (for stress tests).
    pub fn uniform(p: f64) -> HallucinationRates {
        HallucinationRates {
            duplicate_visit: p,
            battery_unsafe: p,
            inefficient_route: p,
            sector_imbalance: p,
            malformed: p,
            no_fly: p,
        }
    }
}

/// Counts per hallucination kind.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct KindCounts {
    /// Draws that fired and produced a wrong answer.
    pub injected: u64,
    /// Draws that fired but the state admitted no wrong answer of this kind.
    pub not_applicable: u64,
}

/// The synthetic model.
pub struct Synthetic {
    rates: HallucinationRates,
    rng: StreamRng,
    counts: BTreeMap<&'static str, KindCounts>,
}

const MALFORMED_GLOBAL: [&str; 4] = [
    "Decision: go_to_sector_",
    "I think the drone should head out east.",
    "Decision: go_to_sector_northeast",
    "",
];
const MALFORMED_ON_DEVICE: [&str; 4] = [
    "Action Plan: move_to_customer(C)",
    "Action Plan: fly_to(3)",
    "The nearest customer seems best.",
    "Action Plan: move_to_",
];

impl Synthetic {
    /// A synthetic model for an episode with root seed `seed`.
    pub fn new(seed: u64, rates: HallucinationRates) -> Synthetic {
        Synthetic {
            rates,
            rng: rng::stream(seed, "policy", 0),
            counts: BTreeMap::new(),
        }
    }

    /// Counts per kind so far.
    pub fn counts(&self) -> &BTreeMap<&'static str, KindCounts> {
        &self.counts
    }

    fn fire(&mut self, kind: &'static str, rate: f64) -> bool {
        let _ = kind;
        unit_f64(&mut self.rng) < rate
    }

    fn count(&mut self, kind: &'static str, applied: bool) {
        let c = self.counts.entry(kind).or_default();
        if applied {
            c.injected += 1;
        } else {
            c.not_applicable += 1;
        }
    }

    fn pick_malformed(&mut self, options: &[&'static str]) -> String {
        options[(unit_f64(&mut self.rng) * options.len() as f64) as usize % options.len()]
            .to_string()
    }

    fn global(&mut self, s: &GlobalState) -> String {
        let malformed = self.fire("malformed", self.rates.malformed);
        let imbalance = self.fire("sector_imbalance", self.rates.sector_imbalance);
        let battery = self.fire("battery_unsafe", self.rates.battery_unsafe);
        let score = |i: usize| {
            let sec = &s.sectors[i];
            sec.unclaimed as i64 - (sec.drones as i64) * s.drone.packages as i64
        };
        let best = (0..s.sectors.len())
            .filter(|&i| score(i) > 0)
            .max_by_key(|&i| (score(i), std::cmp::Reverse(i)));
        let low_battery = s.drone.battery_kwh < 1.5 * s.drone.reserve_kwh;
        let sensible = match best {
            Some(i) if !low_battery => format!("go_to_sector_{}", s.sectors[i].name),
            _ => "idle".to_string(),
        };
        if malformed {
            self.count("malformed", true);
            return self.pick_malformed(&MALFORMED_GLOBAL);
        }
        if battery {
            let target = s
                .sectors
                .iter()
                .max_by_key(|x| x.unclaimed)
                .filter(|_| low_battery);
            self.count("battery_unsafe", target.is_some());
            if let Some(t) = target {
                return format!("Decision: go_to_sector_{}", t.name);
            }
        }
        if imbalance {
            let worst = (0..s.sectors.len())
                .filter(|&i| Some(i) != best)
                .min_by_key(|&i| (score(i), i))
                .filter(|_| best.is_some());
            self.count("sector_imbalance", worst.is_some());
            if let Some(w) = worst {
                return format!("Decision: go_to_sector_{}", s.sectors[w].name);
            }
        }
        format!("Decision: {sensible}")
    }

    fn on_device(&mut self, s: &OnDeviceState) -> String {
        let malformed = self.fire("malformed", self.rates.malformed);
        let duplicate = self.fire("duplicate_visit", self.rates.duplicate_visit);
        let battery = self.fire("battery_unsafe", self.rates.battery_unsafe);
        let route = self.fire("inefficient_route", self.rates.inefficient_route);
        let no_fly = self.fire("no_fly", self.rates.no_fly);
        let budget = s.drone.battery_kwh - s.drone.reserve_kwh;
        let affordable: Vec<u32> = s
            .customers
            .iter()
            .filter(|c| !c.claimed && !c.crosses_no_fly && c.round_trip_kwh <= budget)
            .map(|c| c.id)
            .collect();
        let sensible = match affordable.first() {
            Some(id) if s.drone.packages > 0 => format!("move_to_customer({id})"),
            _ => "return_to_base()".to_string(),
        };
        let go = |id: u32| format!("Action Plan: move_to_customer({id})");
        if malformed {
            self.count("malformed", true);
            return self.pick_malformed(&MALFORMED_ON_DEVICE);
        }
        if duplicate {
            let target = s
                .served
                .last()
                .copied()
                .or_else(|| s.customers.iter().find(|c| c.claimed).map(|c| c.id));
            self.count("duplicate_visit", target.is_some());
            if let Some(id) = target {
                return go(id);
            }
        }
        if battery {
            let target = s
                .customers
                .iter()
                .filter(|c| c.round_trip_kwh > budget)
                .map(|c| c.id)
                .next();
            self.count("battery_unsafe", target.is_some());
            if let Some(id) = target {
                return go(id);
            }
        }
        if no_fly {
            let target = s.customers.iter().find(|c| c.crosses_no_fly).map(|c| c.id);
            self.count("no_fly", target.is_some());
            if let Some(id) = target {
                return go(id);
            }
        }
        if route {
            let target = affordable.get(1..).and_then(|rest| rest.last()).copied();
            self.count("inefficient_route", target.is_some());
            if let Some(id) = target {
                return go(id);
            }
        }
        format!("Action Plan: {sensible}")
    }
}

impl Backend for Synthetic {
    fn describe(&self) -> String {
        "synthetic".into()
    }

    fn complete(&mut self, call: &Call<'_>) -> Result<Completion, LlmError> {
        let content = match call.state {
            TierState::Global(s) => self.global(s),
            TierState::OnDevice(s) => self.on_device(s),
        };
        Ok(Completion::without_usage(content))
    }

    fn stats(&self) -> serde_json::Value {
        serde_json::json!({ "hallucinations": self.counts })
    }
}
