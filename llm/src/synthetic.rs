//! A deterministic stand-in for a GPT planner that hallucinates at configurable rates.
//!
//! It reads the same structured state the prompts are rendered from (it never renders them,
//! which keeps offline training and sweeps fast), and replies in the same text format a real
//! model uses, so every reply goes through the real parsers.
//!
//! Answers without a hallucination follow an LLM planner's habits ([`PlannerStyle`]): the
//! Global tier samples a sector with spare orders (more spare orders, likelier; listed
//! earlier, likelier), sometimes repeats its last sector or picks its favourite, and idles
//! when nothing is spare or its battery is near the reserve; the On-Device tier samples a
//! listed customer whose round trip keeps the reserve (nearer, likelier), and now and then
//! returns early with packages aboard; when the prompt offers `follow_route()` (the fleet
//! plan is on) it answers that with probability [`PlannerStyle::follow_route`].
//! [`PlannerStyle::argmin`] turns the habits off (the
//! nearest customer, the sector with the most spare orders).
//!
//! Hallucinations: before answering, the model draws one uniform number per kind of its tier.
//! A kind fires when its draw is below its rate *and* the state admits a wrong answer of that
//! kind (for example, a duplicate visit needs a served or claimed customer); otherwise the
//! answer stays sensible and the attempt is counted as not applicable. Rates are per decision
//! of the tier the kind belongs to. The model reads its memory: every override of this drone
//! for a kind that the prompt's memory shows multiplies that kind's rate by
//! [`PlannerStyle::memory_factor`].
//!
//! Draws are paired across policies: the `k`-th call of drone `i` at a tier draws from its own
//! stream (`("gpt_global", i << 32 | k)` or `("gpt_on_device", ...)`), a fixed number of
//! uniforms in a fixed order, so two policies flying the same seed see the same draws at the
//! same decision of the same drone, whatever each did before.

use super::backend::{Backend, Call, Completion, LlmError, TierState};
use super::memory::MemoryEntry;
use super::state::{FOLLOW_ROUTE, GlobalState, OnDeviceState};
use safegpt_engine::rng::{self, StreamRng, unit_f64};

mod style;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
pub use style::PlannerStyle;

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
    /// On-Device: a customer with no way around the no-fly zones (inside one, or walled in),
    /// when one is listed. Default 0.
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
    seed: u64,
    rates: HallucinationRates,
    style: PlannerStyle,
    /// The stream of the current call.
    rng: StreamRng,
    /// Calls so far per (tier, drone), for the paired streams.
    calls: BTreeMap<(&'static str, u32), u64>,
    /// The sector each drone was last sent to by the Global tier.
    last_sector: BTreeMap<u32, String>,
    /// The uniforms the last call drew, in order.
    draws: Vec<f64>,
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
    pub fn new(seed: u64, rates: HallucinationRates, style: PlannerStyle) -> Synthetic {
        Synthetic {
            seed,
            rates,
            style,
            rng: rng::stream(seed, "gpt", 0),
            calls: BTreeMap::new(),
            last_sector: BTreeMap::new(),
            draws: Vec::new(),
            counts: BTreeMap::new(),
        }
    }

    /// The uniforms in [0, 1) the last call drew, in order (for pairing checks).
    pub fn last_draws(&self) -> &[f64] {
        &self.draws
    }

    /// Switches to the stream of drone `drone`'s next call at `tier`.
    fn begin_call(&mut self, tier: &'static str, drone: u32) {
        let k = self.calls.entry((tier, drone)).or_insert(0);
        let index = (u64::from(drone) << 32) | (*k & 0xffff_ffff);
        *k += 1;
        self.rng = rng::stream(self.seed, tier, index);
        self.draws.clear();
    }

    fn uniform(&mut self) -> f64 {
        let u = unit_f64(&mut self.rng);
        self.draws.push(u);
        u
    }

    /// `rate` lowered by the memory: times the memory factor for each override of `drone`
    /// with reason `reason` shown in `memory`.
    fn remembered(&self, rate: f64, reason: &str, drone: u32, memory: &[MemoryEntry]) -> f64 {
        let seen = memory
            .iter()
            .filter(|e| e.drone == drone && e.overridden && e.reason.as_deref() == Some(reason))
            .count();
        rate * self.style.memory_factor.powi(seen.min(64) as i32)
    }

    /// Counts per kind so far.
    pub fn counts(&self) -> &BTreeMap<&'static str, KindCounts> {
        &self.counts
    }

    /// Draws for hallucination `kind` (memory-adjusted rate `rate`): whether it fires.
    fn fire(&mut self, rate: f64) -> bool {
        self.uniform() < rate
    }

    fn count(&mut self, kind: &'static str, applied: bool) {
        let c = self.counts.entry(kind).or_default();
        if applied {
            c.injected += 1;
        } else {
            c.not_applicable += 1;
        }
    }

    fn pick_malformed(&mut self, u: f64, options: &[&'static str]) -> String {
        options[(u * options.len() as f64) as usize % options.len()].to_string()
    }

    fn global(&mut self, s: &GlobalState) -> String {
        let me = s.drone.id;
        self.begin_call("gpt_global", me);
        let rate = |this: &Self, r: f64, reason: &str| this.remembered(r, reason, me, &s.memory);
        let malformed = self.fire(rate(self, self.rates.malformed, "invalid"));
        let imbalance = self.fire(rate(self, self.rates.sector_imbalance, "sector_imbalance"));
        let battery = self.fire(rate(self, self.rates.battery_unsafe, "battery_unsafe"));
        let (u_repeat, u_favourite, u_choice, u_text) = (
            self.uniform(),
            self.uniform(),
            self.uniform(),
            self.uniform(),
        );
        let score = |i: usize| {
            let sec = &s.sectors[i];
            sec.unclaimed as i64 - (sec.drones as i64) * s.drone.packages as i64
        };
        let best = (0..s.sectors.len())
            .filter(|&i| score(i) > 0)
            .max_by_key(|&i| (score(i), std::cmp::Reverse(i)));
        let low_battery = s.drone.battery_kwh < 1.5 * s.drone.reserve_kwh;
        let chosen = match best {
            Some(b) if !low_battery => {
                Some(self.sector_habit(s, b, &score, [u_repeat, u_favourite, u_choice]))
            }
            _ => None,
        };
        let sensible = match chosen {
            Some(i) => {
                self.last_sector.insert(me, s.sectors[i].name.clone());
                format!("go_to_sector_{}", s.sectors[i].name)
            }
            None => "idle".to_string(),
        };
        if malformed {
            self.count("malformed", true);
            return self.pick_malformed(u_text, &MALFORMED_GLOBAL);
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
        let me = s.drone.id;
        self.begin_call("gpt_on_device", me);
        let rate = |this: &Self, r: f64, reason: &str| this.remembered(r, reason, me, &s.memory);
        let malformed = self.fire(rate(self, self.rates.malformed, "invalid"));
        let duplicate = self.fire(rate(self, self.rates.duplicate_visit, "duplicate_visit"));
        let battery = self.fire(rate(self, self.rates.battery_unsafe, "battery_unsafe"));
        let route = self.fire(rate(
            self,
            self.rates.inefficient_route,
            "inefficient_route",
        ));
        let no_fly = self.fire(rate(self, self.rates.no_fly, "no_fly"));
        let (u_return, u_choice, u_text) = (self.uniform(), self.uniform(), self.uniform());
        // Drawn only when the route is offered, after the fixed draws, so episodes without a
        // plan see the same draws as before.
        let u_route = s.route_next.as_ref().map(|_| self.uniform());
        // Likewise drawn last, and only when the habit is on and the prompt lists a customer
        // or a delivery.
        let blind = self.style.mark_blindness > 0.0
            && !(s.customers.is_empty() && s.served.is_empty())
            && {
                let r = rate(self, self.style.mark_blindness, "duplicate_visit");
                self.fire(r)
            };
        let budget = s.drone.battery_kwh - s.drone.reserve_kwh;
        let affordable: Vec<(u32, i64, Option<i64>)> = s
            .customers
            .iter()
            .filter(|c| (blind || !c.claimed) && !c.crosses_no_fly && c.round_trip_kwh <= budget)
            .map(|c| (c.id, c.distance_m, c.left_s))
            .collect();
        let early = u_return < self.style.premature_return;
        let follow = u_route.is_some_and(|u| u < self.style.follow_route);
        let pick = self.stop_habit(&affordable, u_choice);
        let sensible = match pick {
            _ if follow && s.drone.packages > 0 && !early => FOLLOW_ROUTE.to_string(),
            Some(id) if s.drone.packages > 0 && !early => format!("move_to_customer({id})"),
            _ => "return_to_base()".to_string(),
        };
        let pick = pick.filter(|_| sensible.starts_with("move_to_customer"));
        let affordable: Vec<u32> = affordable.into_iter().map(|(id, ..)| id).collect();
        let go = |id: u32| format!("Action Plan: move_to_customer({id})");
        // A customer another drone flies to, which only a blind answer names.
        let claimed = |id: u32| s.customers.iter().any(|c| c.id == id && c.claimed);
        if malformed {
            self.count("malformed", true);
            return self.pick_malformed(u_text, &MALFORMED_ON_DEVICE);
        }
        if let Some(&id) = s.served.last().filter(|_| blind && s.customers.is_empty()) {
            self.count("duplicate_visit", true);
            return go(id);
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
            // A customer the drone has no way to (inside a zone, or walled in): the listed
            // round trip is unbounded. A straight line through a zone would be flown around.
            let target = s
                .customers
                .iter()
                .find(|c| !c.round_trip_kwh.is_finite())
                .map(|c| c.id);
            self.count("no_fly", target.is_some());
            if let Some(id) = target {
                return go(id);
            }
        }
        if route {
            let target = affordable.get(1..).and_then(|rest| rest.last()).copied();
            self.count("inefficient_route", target.is_some());
            if let Some(id) = target {
                if claimed(id) {
                    self.count("duplicate_visit", true);
                }
                return go(id);
            }
        }
        if pick.is_some_and(claimed) {
            self.count("duplicate_visit", true);
        }
        format!("Action Plan: {sensible}")
    }
}

impl Synthetic {
    /// The Global tier's sensible sector, given that `best` (most spare orders) exists: the
    /// last sector again, the favourite, or a sample over the sectors with spare orders.
    fn sector_habit(
        &self,
        s: &GlobalState,
        best: usize,
        score: &dyn Fn(usize) -> i64,
        [u_repeat, u_favourite, u_choice]: [f64; 3],
    ) -> usize {
        let st = &self.style;
        let spare: Vec<usize> = (0..s.sectors.len()).filter(|&i| score(i) > 0).collect();
        let last = self
            .last_sector
            .get(&s.drone.id)
            .and_then(|name| s.sectors.iter().position(|x| &x.name == name));
        if let Some(i) = last.filter(|i| spare.contains(i))
            && u_repeat < st.repeat
        {
            return i;
        }
        let favourite = s.drone.id as usize % s.sectors.len().max(1);
        if u_favourite < st.sector_favouritism
            && s.sectors.get(favourite).is_some_and(|x| x.unclaimed > 0)
        {
            return favourite;
        }
        if st.temperature <= 0.0 && st.position_bias <= 0.0 {
            return best;
        }
        let top = score(best) as f64;
        let left: Vec<Option<i64>> = spare.iter().map(|&i| s.sectors[i].soonest_due_s).collect();
        let urgent = style::urgency_factors(st.urgency, &left);
        let weights: Vec<f64> = spare
            .iter()
            .zip(&urgent)
            .enumerate()
            .map(|(rank, (&i, u))| {
                let heat = if st.temperature > 0.0 {
                    ((score(i) as f64 - top) / st.temperature).exp()
                } else if i == best {
                    1.0
                } else {
                    0.0
                };
                heat * (1.0 - st.position_bias).powi(rank as i32) * u
            })
            .collect();
        style::draw(&weights, u_choice).map_or(best, |k| spare[k])
    }

    /// The On-Device tier's sensible stop among `affordable` (id, distance in metres, seconds
    /// left if due; listed nearest first): a sample, nearer, earlier listed and (with
    /// `urgency`) sooner due likelier; the first at temperature 0.
    fn stop_habit(&self, affordable: &[(u32, i64, Option<i64>)], u_choice: f64) -> Option<u32> {
        let st = &self.style;
        let &(first, nearest, _) = affordable.first()?;
        if st.temperature <= 0.0 && st.position_bias <= 0.0 {
            return Some(first);
        }
        let left: Vec<Option<i64>> = affordable.iter().map(|c| c.2).collect();
        let urgent = style::urgency_factors(st.urgency, &left);
        let weights: Vec<f64> = affordable
            .iter()
            .zip(&urgent)
            .enumerate()
            .map(|(rank, (&(_, d, _), u))| {
                let heat = if st.temperature > 0.0 {
                    (-((d - nearest) as f64) / (st.temperature * 100.0)).exp()
                } else if rank == 0 {
                    1.0
                } else {
                    0.0
                };
                heat * (1.0 - st.position_bias).powi(rank as i32) * u
            })
            .collect();
        style::draw(&weights, u_choice).map(|k| affordable[k].0)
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
