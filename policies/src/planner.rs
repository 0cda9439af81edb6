//! The `planner` baseline: the fleet flies a plan from the routing module's fleet planner
//! (`safegpt_engine::routing::vrp`), no LLM, no learning. It sits beside `classical`, which
//! keeps planning tours one sector and one drone at a time.
//!
//! **The plan.** The waiting orders that no trip in the air covers are planned together as
//! one multi-trip problem: trips from the warehouse across any sectors, at most the
//! aircraft's packages each, and short enough for their number of drops to keep the battery
//! reserve on a full charge (in a mixed fleet, the smallest capacity and the shortest limit,
//! so any drone can fly any trip). Leg lengths go around the no-fly zones when there are any.
//! The result is a queue of trips, kept in the planner's order.
//!
//! **At the warehouse** the drone takes the first queued trip that its present charge can
//! fly with the reserve kept (take-off, legs, drops, landing, the engine's own energy model),
//! and takes off for the sector of the trip's first customer; with none that fits it waits.
//! Before that, when orders have appeared that no trip covers, they are inserted into the
//! queued trips and the plan is repaired by local search around them (`routing::vrp::repair`);
//! the first plan, or one after the queue ran dry, is made from scratch. Trips already in the
//! air are never changed, so a drone never loses the customers it set off for.
//!
//! **In the air** the drone flies its trip's customers in order, skipping any that is no
//! longer waiting, as long as the next leg, the drop and the way home keep the reserve, and
//! returns when the trip is done.
//!
//! **Determinism.** The planner runs with an iteration count and no time limit, customers are
//! taken in id order, so the same episode gives the same plan on every machine.

use safegpt_engine::geometry::Point;
use safegpt_engine::ids::{CustomerId, DroneId, SectorId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::routing::vrp::{
    TripLimit, VrpOptions, VrpProblem, WorldCosts, repair, solve_vrp,
};
use safegpt_shield::constraints::path_keeps_reserve;
use std::collections::BTreeSet;

/// Ruin-and-recreate trials per customer planned, and at most in one plan.
const TRIALS_PER_CUSTOMER: u64 = 200;
const MAX_TRIALS: u64 = 20_000;

/// The fleet-plan policy.
#[derive(Clone, Debug, Default)]
pub struct Planner {
    /// Trips not yet flown, in the plan's order.
    queue: Vec<Vec<CustomerId>>,
    /// Per drone: what is left of the trip it flies.
    flying: Vec<Vec<CustomerId>>,
    stats: PlannerStats,
}

#[derive(Clone, Debug, Default)]
struct PlannerStats {
    plans: u64,
    replans: u64,
}

impl Planner {
    /// A planner with nothing planned yet.
    pub fn new() -> Planner {
        Planner::default()
    }

    /// Re-plans the queue when waiting orders exist that no trip covers.
    fn refresh_plan(&mut self, obs: &Observation<'_>) {
        let covered: BTreeSet<CustomerId> = self
            .queue
            .iter()
            .chain(&self.flying)
            .flatten()
            .copied()
            .collect();
        let mut fresh: Vec<CustomerId> = obs
            .waiting()
            .filter(|c| c.claimed_by.is_none() && !covered.contains(&c.id))
            .map(|c| c.id)
            .collect();
        if fresh.is_empty() {
            return;
        }
        let open = |c: &CustomerId| {
            obs.customer(*c)
                .is_some_and(|v| !v.served && v.claimed_by.is_none())
        };
        let kept: Vec<Vec<CustomerId>> = self
            .queue
            .drain(..)
            .map(|t| t.into_iter().filter(open).collect::<Vec<_>>())
            .filter(|t| !t.is_empty())
            .collect();
        let mut pool: Vec<CustomerId> = kept.iter().flatten().copied().collect();
        pool.append(&mut fresh);
        pool.sort();
        pool.dedup();
        self.queue = plan(obs, &pool, &kept);
        self.stats.plans += 1;
        self.stats.replans += u64::from(!kept.is_empty());
    }
}

/// The trips for `pool`, from the fleet planner: a plan from scratch, or `kept` (trips over
/// customers of `pool`) repaired with the rest inserted.
fn plan(
    obs: &Observation<'_>,
    pool: &[CustomerId],
    kept: &[Vec<CustomerId>],
) -> Vec<Vec<CustomerId>> {
    let world = obs.world();
    let points: Vec<Point> = pool
        .iter()
        .filter_map(|&c| obs.customer(c).map(|v| v.position))
        .collect();
    if points.len() != pool.len() || pool.is_empty() {
        return Vec::new();
    }
    let (capacity, limit) = fleet_limits(obs);
    if capacity == 0 {
        return Vec::new();
    }
    let Ok(costs) = WorldCosts::new(world, &points) else {
        return pool.iter().map(|&c| vec![c]).collect();
    };
    let Ok(problem) = VrpProblem::unit(&costs, capacity, limit) else {
        return Vec::new();
    };
    let options = VrpOptions {
        iterations: (TRIALS_PER_CUSTOMER * pool.len() as u64).min(MAX_TRIALS),
        ..VrpOptions::default()
    };
    let node = |c: &CustomerId| pool.binary_search(c).map(|i| i + 1);
    let kept_nodes: Option<Vec<Vec<usize>>> = kept
        .iter()
        .map(|t| t.iter().map(node).collect::<Result<Vec<_>, _>>().ok())
        .collect();
    let repaired = match kept_nodes {
        Some(trips) if !trips.is_empty() => repair(&problem, &trips, options.neighbours).ok(),
        _ => None,
    };
    let solution = repaired.unwrap_or_else(|| solve_vrp(&problem, &options));
    solution
        .trips
        .iter()
        .map(|t| t.iter().map(|&node| pool[node - 1]).collect())
        .collect()
}

/// The packages every drone can carry and the longest trip every drone can fly on a full
/// charge, by number of drops.
fn fleet_limits(obs: &Observation<'_>) -> (u32, TripLimit) {
    let models: Vec<_> = obs.drones().filter_map(|d| obs.aircraft(d.id)).collect();
    let capacity = models
        .iter()
        .map(|m| m.spec.capacity_packages)
        .min()
        .unwrap_or(0);
    let limit = models
        .iter()
        .map(|m| TripLimit::of_aircraft(m))
        .reduce(TripLimit::tighter)
        .unwrap_or_default();
    (capacity, limit)
}

impl Policy for Planner {
    fn name(&self) -> &str {
        "planner"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        let slot = drone.index();
        if self.flying.len() <= slot {
            self.flying.resize(slot + 1, Vec::new());
        }
        self.flying[slot].clear();
        self.refresh_plan(obs);
        let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
            return SectorDecision::Idle;
        };
        let charge = me.battery_j - model.takeoff_energy_j();
        let fits = |trip: &Vec<CustomerId>| {
            let stops: Vec<Point> = trip
                .iter()
                .filter_map(|&c| obs.customer(c).map(|v| v.position))
                .collect();
            stops.len() == trip.len()
                && path_keeps_reserve(obs.world(), model, charge, me.position, &stops)
        };
        let Some(k) = self.queue.iter().position(|t| !t.is_empty() && fits(t)) else {
            return SectorDecision::Idle;
        };
        let trip = self.queue.remove(k);
        let sector = obs
            .customer(trip[0])
            .and_then(|v| v.sector)
            .unwrap_or(SectorId(0));
        self.flying[slot] = trip;
        SectorDecision::Sector(sector)
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
            return StopDecision::ReturnToBase;
        };
        let Some(trip) = self.flying.get_mut(drone.index()) else {
            return StopDecision::ReturnToBase;
        };
        if me.packages == 0 {
            return StopDecision::ReturnToBase;
        }
        while let Some(&c) = trip.first() {
            match obs.customer(c) {
                Some(v) if !v.served && v.claimed_by.is_none_or(|o| o == drone) => {
                    if path_keeps_reserve(
                        obs.world(),
                        model,
                        me.battery_j,
                        me.position,
                        &[v.position],
                    ) {
                        return StopDecision::MoveToCustomer(c);
                    }
                    return StopDecision::ReturnToBase;
                }
                _ => {
                    trip.remove(0);
                }
            }
        }
        StopDecision::ReturnToBase
    }

    fn episode_stats(&self) -> serde_json::Value {
        crate::PolicyStats {
            replans: Some(self.stats.replans),
            sortie_plans: Some(self.stats.plans),
            ..Default::default()
        }
        .to_value()
    }
}
