//! The `classical` baseline: per-sector vehicle routing, no LLM, no learning.
//!
//! It is the reference the other policies' optimality gaps are measured against: the same
//! decision points, observations and energy model as `greedy`, but every sortie planned with
//! the routing module (`safegpt_engine::routing`) instead of one nearest neighbour at a time.
//!
//! **At the warehouse** ([`Policy::assign_sector`]) the drone takes the sector with the most
//! unclaimed orders not already covered by drones sent there, among those where it can serve at
//! least the nearest order and come back with its battery reserve, exactly as `greedy` does
//! (each drone in a sector, on its way home included, counts as claiming as many orders as it
//! has unclaimed packages); `idle` when there is none. A sharper count (a drone covers only the
//! customers of its plan, none on the way home) was tried: it launches a drone for every new
//! order, and on `rush_hour.scn` (seed 1) flew 79 sorties instead of 60 for the same
//! deliveries (8.82 instead of 8.03 kWh per package over seeds 1-5). Greedy's over-count
//! batches orders, which pays while take-off and landing hovers dominate the energy.
//!
//! **In the air** ([`Policy::next_stop`]) the drone follows a *plan*: the customers it will
//! still visit, in order, before the warehouse. A plan is made in four steps.
//!
//! 1. *Candidates.* The waiting orders of the drone's sector that no drone has claimed and no
//!    other airborne drone has planned (a policy-internal reservation, so two drones in one
//!    sector do not plan the same customers), and whose lone out-and-back from the drone's
//!    position keeps the reserve. Sorted by id.
//! 2. *Selection* of at most `k = min(packages, candidates)` of them.
//!    - Right after take-off (the drone is over the warehouse): route first, cluster second
//!      over the whole sector, the scheme of `routing::build_trips`: a giant tour through all
//!      candidates (`routing::solve_closed`: greedy edge, 2-opt, 3-opt, Or-opt), then
//!      Beasley's optimal split of it, in both directions, into consecutive trips within the
//!      drone's packages and usable energy, each ordered exactly, minimising total energy. The
//!      policy also keeps, per sector, what is left of the partition the previous drone sent
//!      there took its trip from, and uses whichever of the two needs less energy, so
//!      re-splitting a smaller remainder does not make the sector's plan worse. The drone takes
//!      the feasible trip with the least energy per package (ties: more packages, then the
//!      lowest customer id); the rest of the partition is kept for the next drone.
//!    - Mid-sortie (after a replan trigger): cheapest insertion of `k` candidates into the open
//!      path drone → warehouse, then best-improvement swaps (one planned customer out, one
//!      candidate in at its cheapest place) while they shorten the path, at most
//!      [`ClassicalParams::swap_passes`] rounds.
//! 3. *Ordering* as an open path from the drone's position ending at the warehouse,
//!    `routing::solve_open`: exact (the small-instance table or Held-Karp) for up to
//!    [`ClassicalParams::exact_stops`] customers, otherwise greedy edge, 2-opt, 3-opt and Or-opt
//!    followed by an iterated local search bounded by a kick count. Leg lengths come from a
//!    `routing::StopGraph` (around the no-fly zones when the world has any).
//! 4. *Feasibility.* The plan's energy, from the aircraft model the engine charges (each leg's
//!    cruise energy over `World::leg_length_m`, one drop hover per customer, the landing hover),
//!    must leave the reserve. While it does not, the customer whose removal shortens the path
//!    most is dropped and the rest re-ordered.
//!
//! The drone then flies the plan, checking it at every stop and re-planning when a planned
//! customer was served or claimed by someone else, when new orders appeared in the sector, when
//! the plan is used up while packages remain, or when the rest of the plan no longer fits the
//! battery (cheap checks first: a few customer look-ups, one count over the sector, then the
//! plan's legs). With no package left or nothing feasible it returns to base.
//!
//! **Safety.** The drone only ever flies to a waiting, unclaimed customer, and only when the
//! leg there, the drop, the leg home and the landing leave the reserve (the same test as
//! `greedy` and the shield's `battery_unsafe`), so it never strands itself and never visits a
//! customer twice.
//!
//! **Determinism.** Candidates are sorted by id, every tie is broken by index or id, plans and
//! partitions live in `Vec`s indexed by drone and sector, and the solvers run with an iteration
//! bound and no time limit, so the same observations give the same decisions on every machine.
//!
//! **Code map.** This file holds the policy's state, its [`Policy`] impl and the four-step plan
//! (`Classical::make_plan`); the parts live beside it:
//! - `takeoff`: the take-off selection, a giant tour cut into trips (Beasley's split) and the
//!   per-sector partition kept between drones;
//! - `replan`: the mid-sortie selection, cheapest insertion and best-improvement swaps;
//! - `ordering`: exact or local-search ordering of a selection as an open path or closed tour,
//!   over a sub-matrix of the leg lengths;
//! - `energy`: the battery tests, from the aircraft model the engine charges.

/// Most candidates one plan considers: the nearest (straight distance from the drone, ties by
/// id) of the sector's, at least four trips' worth of packages. Every plan builds a leg matrix
/// and a giant tour over its candidates, so without a window a 2,500-customer sector made
/// each take-off cost milliseconds (`metro_scale.scn` took 150 s); no shipped scenario but
/// `metro_scale.scn` has this many waiting in one sector.
pub(crate) const CANDIDATE_WINDOW: usize = 128;

mod energy;
mod ordering;
mod replan;
mod takeoff;

use crate::registry::{Family, PolicyDescriptor};
use energy::fits;
use ordering::{leg_matrix, path_length};
use replan::select_by_insertion;
use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::{Point, distance};
use safegpt_engine::ids::{CustomerId, DroneId, SectorId};
use safegpt_engine::policy::{
    DroneView, Observation, Policy, PolicyData, SectorDecision, StopDecision,
};
use safegpt_engine::routing::{Costs, MatrixCosts, StopGraph, StopMetric};
use safegpt_engine::smallest::keep_smallest;
use safegpt_shield::constraints::{can_serve_one, nodes_keep_reserve};

/// Distance from the warehouse under which a drone counts as over it (right after take-off),
/// metres.
const AT_HOME_M: f64 = 1e-6;

/// Tuning of the [`Classical`] policy.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ClassicalParams {
    /// Plans of at most this many customers are ordered exactly; longer ones by local search.
    /// Range 0 to 14 (the exact solver takes 16 nodes: the drone, the customers and the
    /// warehouse). Default 8.
    pub exact_stops: usize,
    /// Kicks of the iterated local search per node, for plans ordered by local search.
    /// Default 50 (the budget `routing::build_trips` uses for its giant tour).
    pub kicks_per_node: u64,
    /// Kicks of the iterated local search per node for the giant tour of the take-off split.
    /// Default 0: the local optimum (greedy edge, 2-opt, 3-opt, Or-opt) is kept; on
    /// `paper.scn` more kicks changed nothing measurable (see `docs/routing.md`).
    pub split_kicks_per_node: u64,
    /// Most best-improvement swap passes of the mid-sortie selection. Default 16 (untuned: with
    /// four packages the search settles in two or three).
    pub swap_passes: usize,
}

impl Default for ClassicalParams {
    fn default() -> Self {
        ClassicalParams {
            exact_stops: 8,
            kicks_per_node: 50,
            split_kicks_per_node: 0,
            swap_passes: 16,
        }
    }
}

/// What one drone intends to do for the rest of its sortie.
#[derive(Clone, Debug)]
struct Plan {
    /// The sector the plan was made for.
    sector: SectorId,
    /// Customers still to visit after the current target, in order.
    stops: Vec<CustomerId>,
    /// Orders visible in the sector (waiting or served) when the plan was made.
    orders_seen: usize,
}

/// Counters for the episode report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Stats {
    /// Plans made right after take-off.
    sortie_plans: u64,
    /// Plans made mid-sortie.
    replans: u64,
    /// Customers dropped from a selection to fit the battery.
    shortened: u64,
}

/// `classical`'s registry entry.
pub(crate) const DESCRIPTOR: PolicyDescriptor = PolicyDescriptor {
    name: "classical",
    summary: "per-sector exact or 2-opt tours; no LLM",
    family: Family::Baseline { dispatch: false },
    colour: (86, 180, 233),
    build: |_| Ok(Box::new(Classical::new())),
};

/// The classical routing baseline (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct Classical {
    params: ClassicalParams,
    /// Indexed by drone.
    plans: Vec<Option<Plan>>,
    /// Indexed by sector: the trips left of the partition the last sortie plan there took its
    /// trip from (customer ids, each trip in visiting order).
    partitions: Vec<Vec<Vec<CustomerId>>>,
    stats: Stats,
    /// Set by [`Policy::episode_end`]: the next decision belongs to a new episode.
    ended: bool,
}

impl Classical {
    /// The policy with default parameters.
    pub fn new() -> Classical {
        Classical::default()
    }

    /// The policy with `params`.
    pub fn with_params(params: ClassicalParams) -> Classical {
        Classical {
            params,
            ..Classical::default()
        }
    }

    /// Forgets the last episode's counters once a new episode asks for its first decision
    /// (plans and partitions are dropped when the episode ends).
    fn begin_decision(&mut self) {
        if self.ended {
            self.ended = false;
            self.stats = Stats::default();
        }
    }

    fn plan_of(&self, drone: DroneId) -> Option<&Plan> {
        self.plans.get(drone.index()).and_then(Option::as_ref)
    }

    fn set_plan(&mut self, drone: DroneId, plan: Option<Plan>) {
        if self.plans.len() <= drone.index() {
            self.plans.resize(drone.index() + 1, None);
        }
        self.plans[drone.index()] = plan;
    }

    /// Customers planned by airborne drones other than `drone`, sorted.
    fn reserved_by_others(&self, obs: &Observation<'_>, drone: DroneId) -> Vec<CustomerId> {
        let mut out: Vec<CustomerId> = obs
            .drones()
            .filter(|d| d.id != drone && d.activity.airborne())
            .filter_map(|d| {
                self.plan_of(d.id)
                    .filter(|p| d.sector == Some(p.sector))
                    .map(|p| p.stops.iter().copied())
            })
            .flatten()
            .collect();
        out.sort_unstable();
        out
    }

    /// Whether the stored plan can still be followed as it is.
    fn plan_holds(&self, obs: &Observation<'_>, me: &DroneView, model: &AircraftModel) -> bool {
        let Some(plan) = self.plan_of(me.id) else {
            return false;
        };
        if Some(plan.sector) != me.sector
            || plan.stops.is_empty()
            || plan.stops.len() > me.packages as usize
        {
            return false;
        }
        let intact = plan
            .stops
            .iter()
            .all(|&c| obs.customer(c).is_some_and(|v| unclaimed(&v)));
        if !intact || orders_seen(obs, plan.sector) != plan.orders_seen {
            return false;
        }
        let world = obs.world();
        let points: Vec<Point> = plan
            .stops
            .iter()
            .filter_map(|&c| obs.customer(c).map(|v| v.position))
            .collect();
        fits(world, model, me, &points)
    }

    /// A new plan for `me` in `sector` (see the module docs, steps 1-4).
    fn make_plan(
        &mut self,
        obs: &Observation<'_>,
        me: &DroneView,
        model: &AircraftModel,
        sector: SectorId,
    ) -> Plan {
        let world = obs.world();
        let home = world.warehouse();
        let reserved = self.reserved_by_others(obs, me.id);
        let mut candidates: Vec<(CustomerId, Point)> = obs
            .waiting_in_sector(sector)
            .filter(|c| unclaimed(c) && reserved.binary_search(&c.id).is_err())
            .filter(|c| fits(world, model, me, &[c.position]))
            .map(|c| (c.id, c.position))
            .collect();
        let window = CANDIDATE_WINDOW.max(4 * me.packages as usize);
        let key = |c: &(CustomerId, Point)| (distance(&me.position, &c.1), c.0);
        keep_smallest(&mut candidates, window, |a, b| {
            let (a, b) = (key(a), key(b));
            a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
        });
        candidates.sort_by_key(|&(id, _)| id);
        let orders_seen = orders_seen(obs, sector);
        let k = (me.packages as usize).min(candidates.len());
        if k == 0 {
            return Plan {
                sector,
                stops: Vec::new(),
                orders_seen,
            };
        }
        let at_home = distance(&me.position, &home) <= AT_HOME_M;
        if at_home {
            self.stats.sortie_plans += 1;
        } else {
            self.stats.replans += 1;
        }
        // Node 0: the drone; 1..=m: the candidates; m + 1: the warehouse.
        let mut stops: Vec<Point> = candidates.iter().map(|&(_, p)| p).collect();
        stops.push(home);
        let legs = match StopGraph::new(
            me.position,
            &stops,
            StopMetric::Distance,
            world.paths.as_deref(),
        ) {
            Ok(g) => g.lengths_m().clone(),
            Err(_) => leg_matrix(world, me.position, &stops),
        };
        let m = candidates.len();
        let chosen = if at_home {
            self.trip_from_split(model, me, sector, &candidates, &legs)
                .unwrap_or_else(|| select_by_insertion(&legs, m, k, self.params.swap_passes))
        } else {
            select_by_insertion(&legs, m, k, self.params.swap_passes)
        };
        let mut order = self.order(&legs, &chosen);
        if order.len() > self.params.exact_stops {
            // A large plan far over the battery is trimmed over the matrix first, without
            // re-ordering after each customer (a local search per dropped customer made a
            // 400-package drone's plan take seconds), then ordered once.
            let trimmed = trim_to_fit(model, me.battery_j, &legs, order.clone());
            if trimmed.len() < order.len() {
                self.stats.shortened += (order.len() - trimmed.len()) as u64;
                order = self.order(&legs, &trimmed);
            }
        }
        loop {
            let points: Vec<Point> = order.iter().map(|&n| candidates[n - 1].1).collect();
            if order.is_empty() || fits(world, model, me, &points) {
                break;
            }
            // Drop the customer whose removal saves the most length; ties: earliest in order.
            let full = path_length(&legs, &order);
            let mut best = (f64::NEG_INFINITY, 0);
            for i in 0..order.len() {
                let mut rest = order.clone();
                rest.remove(i);
                let saved = full - path_length(&legs, &rest);
                if saved > best.0 {
                    best = (saved, i);
                }
            }
            order.remove(best.1);
            self.stats.shortened += 1;
            order = self.order(&legs, &order);
        }
        Plan {
            sector,
            stops: order.iter().map(|&n| candidates[n - 1].0).collect(),
            orders_seen,
        }
    }
}

/// `order` with customers dropped, each time the one whose removal saves the most length
/// (ties: earliest in order), until it keeps the reserve by the leg lengths of `legs`
/// (node 0 the drone holding `battery_j`, the last node the warehouse); `O(n)` per drop.
fn trim_to_fit(
    model: &AircraftModel,
    battery_j: f64,
    legs: &MatrixCosts,
    mut order: Vec<usize>,
) -> Vec<usize> {
    let end = legs.len() - 1;
    let fits = |order: &[usize]| {
        nodes_keep_reserve(model, battery_j, 0, order, end, |a, b| legs.cost(a, b))
    };
    while !order.is_empty() && !fits(&order) {
        let mut best = (f64::NEG_INFINITY, 0);
        for i in 0..order.len() {
            let prev = if i == 0 { 0 } else { order[i - 1] };
            let next = order.get(i + 1).copied().unwrap_or(end);
            let saved =
                legs.cost(prev, order[i]) + legs.cost(order[i], next) - legs.cost(prev, next);
            if saved > best.0 {
                best = (saved, i);
            }
        }
        order.remove(best.1);
    }
    order
}

impl Policy for Classical {
    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        self.begin_decision();
        self.set_plan(drone, None);
        // Greedy's expectation: every drone sent to a sector claims as many orders there as it
        // has unclaimed packages (see the module docs for why not a sharper count).
        let mut covered = vec![0i64; obs.sector_count()];
        for d in obs.drones() {
            if let (Some(s), false) = (d.sector, d.activity.out_of_service()) {
                if let Some(slot) = covered.get_mut(s.index()) {
                    *slot += d.packages as i64 - d.target.is_some() as i64;
                }
            }
        }
        let mut ranked: Vec<(i64, SectorId)> = (0..obs.sector_count())
            .map(|i| {
                let s = SectorId(i as u32);
                (obs.unclaimed_count(s) as i64 - covered[i], s)
            })
            .filter(|&(score, _)| score > 0)
            .collect();
        // Highest score first; ties go to the lowest sector index.
        ranked.sort_by_key(|&(score, s)| (-score, s));
        ranked
            .into_iter()
            .find(|&(_, s)| can_serve_one(obs, drone, s))
            .map_or(SectorDecision::Idle, |(_, s)| SectorDecision::Sector(s))
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        self.begin_decision();
        let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
            return StopDecision::ReturnToBase;
        };
        let Some(sector) = me.sector.filter(|_| me.packages > 0) else {
            self.set_plan(drone, None);
            return StopDecision::ReturnToBase;
        };
        if !self.plan_holds(obs, &me, model) {
            let plan = self.make_plan(obs, &me, model, sector);
            self.set_plan(drone, Some(plan));
        }
        let next = self
            .plans
            .get_mut(drone.index())
            .and_then(Option::as_mut)
            .and_then(|p| (!p.stops.is_empty()).then(|| p.stops.remove(0)));
        // The plan was checked as a whole; this is the per-leg promise `greedy` makes.
        let safe = next
            .and_then(|c| obs.customer(c))
            .filter(|c| unclaimed(c) && fits(obs.world(), model, &me, &[c.position]));
        match safe {
            Some(c) => StopDecision::MoveToCustomer(c.id),
            None => {
                self.set_plan(drone, None);
                StopDecision::ReturnToBase
            }
        }
    }

    fn episode_end(&mut self) {
        self.plans.clear();
        self.partitions.clear();
        self.ended = true;
    }

    fn episode_stats(&self) -> Option<PolicyData> {
        Some(PolicyData::new(crate::PolicyStats {
            replans: Some(self.stats.replans),
            shortened: Some(self.stats.shortened),
            sortie_plans: Some(self.stats.sortie_plans),
            ..Default::default()
        }))
    }
}

/// Whether a visible customer still needs a drone: waiting and claimed by none.
fn unclaimed(c: &safegpt_engine::policy::CustomerView) -> bool {
    !c.served && c.claimed_by.is_none()
}

/// Orders of `sector` that have arrived (waiting or served).
fn orders_seen(obs: &Observation<'_>, sector: SectorId) -> usize {
    obs.waiting_in_sector(sector).count() + obs.served_in_sector(sector).count()
}
