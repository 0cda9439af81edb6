//! The fleet's route plan, kept up to date over an episode: what the `planner` baseline flies,
//! what `follow_route` offers the On-Device tier, and what the hard layer's fallback follows
//! when a plan is in use.
//!
//! **The plan.** The waiting orders that no trip in the air covers are planned together as
//! one multi-trip problem by the routing module's fleet planner
//! (`safegpt_engine::routing::vrp`): trips from the warehouse across any sectors, at most the
//! aircraft's packages each, and short enough for their number of drops to keep the battery
//! reserve on a full charge (in a mixed fleet, the largest capacity and that aircraft's
//! limit: a smaller drone boards a trip's first stops, as many as it carries, and the rest
//! stays queued). Leg lengths go around the no-fly zones when there are any.
//! The result is a queue of trips, kept in the planner's order.
//!
//! **Boarding.** At the warehouse a drone takes the first queued trip that its present
//! charge can fly with the reserve kept (take-off, legs, drops, landing, the engine's own
//! energy model), optionally only among trips that start in a given sector. Before that,
//! when orders have appeared that no trip covers, they are inserted into the queued trips and
//! the plan is repaired by local search around them (`routing::vrp::repair`); the first
//! plan, or one after the queue ran dry, is made from scratch. Trips already in the air are
//! never re-planned, so a drone never loses the customers it set off for.
//!
//! **In the air** the drone's next planned stop is the first customer of its trip that is
//! still waiting (and not claimed by another drone), as long as the leg, the drop and the way
//! home keep the reserve. An order that appears is first offered to the trips in the air: it
//! joins the one where it adds the least distance, after the stop the drone is flying to, if
//! that drone has a spare package, the battery keeps the reserve with it, and the detour is
//! cheaper than its cheapest place in the queued trips (or a trip of its own). Orders arrive
//! in id order, so new ones are found without scanning all customers. When a drone lands,
//! the customers its trip did not reach go back to the pool.
//!
//! **Determinism.** The planner runs with an iteration count and no time limit, customers are
//! taken in id order, so the same episode gives the same plan on every machine.

use crate::constraints::path_keeps_reserve;
use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::Point;
use safegpt_engine::ids::{CustomerId, DroneId, SectorId};
use safegpt_engine::policy::Observation;
use safegpt_engine::routing::vrp::{
    TripLimit, VrpOptions, VrpProblem, WorldCosts, repair, solve_vrp,
};

/// Ruin-and-recreate trials per customer planned, and at most in one plan.
const TRIALS_PER_CUSTOMER: u64 = 200;
const MAX_TRIALS: u64 = 20_000;
/// Trials times packages per trip allowed in one plan. The local search prices a move by
/// re-measuring the trips it changes, so a trial costs about the trip length: 20,000 trials
/// of 400-stop trips took 9 s at one take-off. Up to 16 packages (every shipped scenario)
/// the trial cap binds first and nothing changes.
const MAX_TRIAL_STOPS: u64 = MAX_TRIALS * 16;

/// The fleet's plan: queued trips and the trip each drone flies.
#[derive(Clone, Debug, Default)]
pub struct FleetPlan {
    /// Trips not yet flown, in the plan's order.
    queue: Vec<Vec<CustomerId>>,
    /// Per drone: what is left of the trip it flies.
    flying: Vec<Vec<CustomerId>>,
    /// The lowest customer id not yet seen (ids follow arrival order).
    next_id: u32,
    /// Customers a drone brought home unserved, to plan again.
    left_over: Vec<CustomerId>,
    /// Per customer id: when the plan first saw the order, seconds.
    seen_s: Vec<f64>,
    /// When the plan first looked, seconds.
    first_look_s: Option<f64>,
    /// Whether orders have appeared after that first look (they arrive over time).
    arriving: bool,
    /// Running counts.
    pub stats: FleetPlanStats,
}

/// Counts kept by a [`FleetPlan`] over an episode.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FleetPlanStats {
    /// Plans made (from scratch or repaired).
    pub plans: u64,
    /// Of those, repairs of a queue that still held trips.
    pub replans: u64,
    /// New orders that joined a trip in the air.
    pub absorbed: u64,
    /// Take-offs that boarded a queued trip.
    pub boarded: u64,
    /// Of those, trips longer than the drone's load: it took their first stops.
    pub split: u64,
}

impl FleetPlan {
    /// A plan with nothing planned yet.
    pub fn new() -> FleetPlan {
        FleetPlan::default()
    }

    /// What is left of the trip `drone` flies, in order (empty when it has none).
    pub fn trip(&self, drone: DroneId) -> &[CustomerId] {
        self.flying.get(drone.index()).map_or(&[], Vec::as_slice)
    }

    /// Trips queued, not yet flown.
    pub fn queued(&self) -> &[Vec<CustomerId>] {
        &self.queue
    }

    /// `drone` is at the warehouse: what its trip did not reach goes back to the pool.
    pub fn landed(&mut self, drone: DroneId) {
        let slot = drone.index();
        if self.flying.len() <= slot {
            self.flying.resize(slot + 1, Vec::new());
        }
        let left: Vec<CustomerId> = self.flying[slot].drain(..).collect();
        self.left_over.extend(left);
    }

    /// Orders that appeared since the last look, and those brought home unserved.
    fn fresh_orders(&mut self, obs: &Observation<'_>) -> Vec<CustomerId> {
        let mut fresh = std::mem::take(&mut self.left_over);
        let now = obs.now().as_secs_f64();
        let first = *self.first_look_s.get_or_insert(now);
        while let Some(v) = obs.customer(CustomerId(self.next_id)) {
            fresh.push(v.id);
            self.seen_s.push(now);
            self.arriving |= now > first;
            self.next_id += 1;
        }
        fresh.retain(|&c| open(obs, c));
        fresh.sort();
        fresh.dedup();
        fresh
    }

    /// Takes in the orders that appeared: each goes to an airborne drone's trip when that
    /// costs less than its cheapest place in the queued trips (and the drone has the package
    /// and the battery), the rest are inserted into the queue and the queue repaired.
    pub fn refresh(&mut self, obs: &Observation<'_>) {
        let fresh = self.fresh_orders(obs);
        if fresh.is_empty() {
            return;
        }
        let mut rest = Vec::new();
        for c in fresh {
            if !self.absorb(obs, c) {
                rest.push(c);
            }
        }
        if rest.is_empty() {
            return;
        }
        let kept: Vec<Vec<CustomerId>> = self
            .queue
            .drain(..)
            .map(|t| t.into_iter().filter(|&c| open(obs, c)).collect::<Vec<_>>())
            .filter(|t| !t.is_empty())
            .collect();
        let mut pool: Vec<CustomerId> = kept.iter().flatten().copied().collect();
        pool.append(&mut rest);
        pool.sort();
        pool.dedup();
        self.queue = plan(obs, &pool, &kept);
        self.stats.plans += 1;
        self.stats.replans += u64::from(!kept.is_empty());
    }

    /// Puts customer `c` into the trip of an airborne drone if that is cheaper than its
    /// cheapest insertion into the queued trips (or a trip of its own).
    fn absorb(&mut self, obs: &Observation<'_>, c: CustomerId) -> bool {
        let world = obs.world();
        let home = world.warehouse();
        let Some(target) = obs.customer(c).map(|v| v.position) else {
            return false;
        };
        let at = |x: CustomerId| obs.customer(x).map_or(home, |v| v.position);
        let leg = |a: Point, b: Point| world.leg_length_m(&a, &b);
        let insertion = |stops: &[Point], i: usize| {
            let prev = stops[i - 1];
            let next = stops.get(i).copied().unwrap_or(home);
            leg(prev, target) + leg(target, next) - leg(prev, next)
        };
        let capacity = fleet_limits(obs).0 as usize;
        let mut best_queue = 2.0 * leg(home, target);
        for t in self.queue.iter().filter(|t| t.len() < capacity) {
            let stops: Vec<Point> = std::iter::once(home)
                .chain(t.iter().map(|&x| at(x)))
                .collect();
            for i in 1..=t.len() {
                best_queue = best_queue.min(insertion(&stops, i));
            }
        }
        let mut best: Option<(f64, usize, usize)> = None;
        for d in obs.drones() {
            let slot = d.id.index();
            let (Some(trip), Some(model)) = (self.flying.get(slot), obs.aircraft(d.id)) else {
                continue;
            };
            if trip.is_empty() || d.packages as usize <= trip.len() || !d.activity.airborne() {
                continue;
            }
            // The drone's position, then its trip; the new order goes after the stop it is
            // flying to.
            let stops: Vec<Point> = std::iter::once(d.position)
                .chain(trip.iter().map(|&x| at(x)))
                .collect();
            for i in 2..=trip.len() + 1 {
                let delta = insertion(&stops, i);
                if best.is_some_and(|(b, _, _)| b <= delta) || delta >= best_queue {
                    continue;
                }
                let mut route: Vec<Point> = stops[1..].to_vec();
                route.insert(i - 1, target);
                if path_keeps_reserve(world, model, d.battery_j, d.position, &route) {
                    best = Some((delta, slot, i - 1));
                }
            }
        }
        let Some((_, slot, i)) = best else {
            return false;
        };
        self.flying[slot].insert(i, c);
        self.stats.absorbed += 1;
        true
    }

    /// The first queued trip that `drone`, on the ground with its present charge, can fly
    /// with the reserve kept, among those `wanted` accepts; its index in the queue.
    fn first_fitting(
        &self,
        obs: &Observation<'_>,
        drone: DroneId,
        wanted: impl Fn(&[CustomerId]) -> bool,
    ) -> Option<usize> {
        let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
            return None;
        };
        let charge = me.battery_j - model.takeoff_energy_j();
        let load = boarding_load(model);
        let fits = |trip: &Vec<CustomerId>| {
            let part = &trip[..trip.len().min(load)];
            let stops: Vec<Point> = part
                .iter()
                .filter_map(|&c| obs.customer(c).map(|v| v.position))
                .collect();
            stops.len() == part.len()
                && path_keeps_reserve(obs.world(), model, charge, me.position, &stops)
        };
        self.queue
            .iter()
            .position(|t| !t.is_empty() && wanted(t) && fits(t))
    }

    /// Whether `drone` should wait at the warehouse for more orders: orders have been
    /// arriving over time, the trip it would board carries fewer than its packages, and every
    /// order on it was seen less than `hold_s` seconds ago. (With every order known from the
    /// start, waiting gains nothing: never.)
    pub fn worth_waiting(&self, obs: &Observation<'_>, drone: DroneId, hold_s: f64) -> bool {
        if !self.arriving {
            return false;
        }
        let Some(k) = self.first_fitting(obs, drone, |_| true) else {
            return false;
        };
        let trip = &self.queue[k];
        let load = obs.aircraft(drone).map_or(0, boarding_load);
        let now = obs.now().as_secs_f64();
        trip.len() < load
            && trip.iter().all(|c| {
                self.seen_s
                    .get(c.index())
                    .is_some_and(|&t| now - t < hold_s)
            })
    }

    /// `drone` takes off: it boards the first queued trip that fits its charge, among those
    /// that start in `sector` when one is given. Returns the sector of the trip's first
    /// customer, or `None` when no trip was boarded.
    pub fn board(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        sector: Option<SectorId>,
    ) -> Option<SectorId> {
        let k = self.first_fitting(obs, drone, |t| {
            sector.is_none_or(|s| first_sector(obs, t) == s)
        })?;
        let mut trip = self.queue.remove(k);
        let load = obs.aircraft(drone).map_or(trip.len(), boarding_load);
        if trip.len() > load {
            // A smaller aircraft than the plan's: it flies the trip's first stops, and the
            // rest stays queued in the trip's place.
            self.queue.insert(k, trip.split_off(load));
            self.stats.split += 1;
        }
        self.stats.boarded += 1;
        let start = first_sector(obs, &trip);
        let slot = drone.index();
        if self.flying.len() <= slot {
            self.flying.resize(slot + 1, Vec::new());
        }
        self.flying[slot] = trip;
        Some(start)
    }

    /// The next stop of the trip airborne `drone` flies: its first customer still waiting and
    /// not claimed by another drone (passed ones are dropped from the trip), if the drone has
    /// a package and the leg, the drop and the way home keep the reserve. `None` when the trip
    /// is done or the next stop does not fit.
    pub fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> Option<CustomerId> {
        let (me, model) = (obs.drone(drone)?, obs.aircraft(drone)?);
        let trip = self.flying.get_mut(drone.index())?;
        if me.packages == 0 {
            return None;
        }
        while let Some(&c) = trip.first() {
            match obs.customer(c) {
                Some(v) if !v.served && v.claimed_by.is_none_or(|o| o == drone) => {
                    let fits = path_keeps_reserve(
                        obs.world(),
                        model,
                        me.battery_j,
                        me.position,
                        &[v.position],
                    );
                    return fits.then_some(c);
                }
                _ => {
                    trip.remove(0);
                }
            }
        }
        None
    }
}

/// The sector of a trip's first customer (sector 0 when it has none).
fn first_sector(obs: &Observation<'_>, trip: &[CustomerId]) -> SectorId {
    trip.first()
        .and_then(|&c| obs.customer(c))
        .and_then(|v| v.sector)
        .unwrap_or(SectorId(0))
}

/// Whether customer `c` is waiting and unclaimed.
fn open(obs: &Observation<'_>, c: CustomerId) -> bool {
    obs.customer(c)
        .is_some_and(|v| !v.served && v.claimed_by.is_none())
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
        iterations: (TRIALS_PER_CUSTOMER * pool.len() as u64)
            .min(MAX_TRIALS)
            .min(MAX_TRIAL_STOPS / u64::from(capacity.max(1))),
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

/// The trips' size and length limit: the fleet's largest capacity, and the longest trip
/// every aircraft of that capacity can fly on a full charge, by number of drops. A smaller
/// aircraft flies the first stops of a trip ([`FleetPlan::board`]).
fn fleet_limits(obs: &Observation<'_>) -> (u32, TripLimit) {
    TripLimit::of_largest(obs.drones().filter_map(|d| obs.aircraft(d.id)))
        .unwrap_or((0, TripLimit::Unlimited))
}

/// How many stops of a trip an aircraft of `model` boards: the packages it takes off with
/// (at least one).
fn boarding_load(model: &AircraftModel) -> usize {
    (model.spec.capacity_packages as usize).max(1)
}
