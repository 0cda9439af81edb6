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
//! order, and on `rush_hour.scn` flew 79 sorties instead of 60 for the same deliveries, about
//! 10 % more energy per package. Greedy's over-count batches orders, which pays while take-off
//! and landing hovers dominate the energy.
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

use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::{Point, distance};
use safegpt_engine::ids::{CustomerId, DroneId, SectorId};
use safegpt_engine::policy::{DroneView, Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::routing::{
    Costs, MatrixCosts, SolverOptions, StopGraph, StopMetric, solve_closed, solve_open,
};
use safegpt_engine::world::World;

/// Distance from the warehouse under which a drone counts as over it (right after take-off),
/// metres.
const AT_HOME_M: f64 = 1e-6;

/// Relative gain below which a swap does not count as shortening a path.
const GAIN_EPS: f64 = 1e-9;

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
            world.paths.as_ref(),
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

    /// The trip to fly from the best known partition of the sector's candidates into trips:
    /// a fresh route-first cluster-second split ([`Classical::split`]), or what is left of the
    /// partition the last drone sent here took its trip from, whichever needs less energy.
    /// The trip is the feasible one with the least energy per package (ties: more packages,
    /// then the lowest customer id). Returns nodes of `legs` (candidate `i` is node `i + 1`);
    /// `None` if nothing fits.
    fn trip_from_split(
        &mut self,
        model: &AircraftModel,
        me: &DroneView,
        sector: SectorId,
        candidates: &[(CustomerId, Point)],
        legs: &MatrixCosts,
    ) -> Option<Vec<usize>> {
        let capacity = me.packages as usize;
        // The drone is airborne already: its take-off hover is paid.
        let usable_j = me.battery_j + model.takeoff_energy_j() - model.reserve_j();
        let node_of = |c: CustomerId| {
            candidates
                .binary_search_by_key(&c, |&(id, _)| id)
                .ok()
                .map(|i| i + 1)
        };
        let cached: Option<Vec<Vec<usize>>> = self.partitions.get(sector.index()).and_then(|p| {
            let trips: Vec<Vec<usize>> = p
                .iter()
                .map(|t| t.iter().filter_map(|&c| node_of(c)).collect::<Vec<usize>>())
                .filter(|t| !t.is_empty())
                .collect();
            let covered: usize = trips.iter().map(Vec::len).sum();
            let within_capacity = trips.iter().all(|t| t.len() <= capacity);
            (covered == candidates.len() && within_capacity).then_some(trips)
        });
        let fresh = self.split(legs, model, capacity, usable_j);
        let cached = cached.map(|trips| {
            let trips: Vec<(f64, Vec<usize>)> = trips
                .into_iter()
                .map(|t| {
                    let t = self.closed_order(legs, &t);
                    (trip_energy_j(model, legs, &t), t)
                })
                .collect();
            (trips.iter().map(|t| t.0).sum::<f64>(), trips)
        });
        let mut best = match (fresh, cached) {
            (Some(f), Some(c)) => {
                if c.0 < f.0 {
                    c
                } else {
                    f
                }
            }
            (f, c) => f.or(c)?,
        };
        let pick = best
            .1
            .iter()
            .enumerate()
            .filter(|(_, t)| t.0 <= usable_j && t.1.len() <= capacity)
            .min_by(|(_, a), (_, b)| {
                let per = |t: &(f64, Vec<usize>)| t.0 / t.1.len() as f64;
                per(a)
                    .total_cmp(&per(b))
                    .then(b.1.len().cmp(&a.1.len()))
                    .then(a.1.iter().min().cmp(&b.1.iter().min()))
            })
            .map(|(i, _)| i)?;
        let chosen = best.1.remove(pick).1;
        if self.partitions.len() <= sector.index() {
            self.partitions.resize(sector.index() + 1, Vec::new());
        }
        self.partitions[sector.index()] = best
            .1
            .iter()
            .map(|t| t.1.iter().map(|&n| candidates[n - 1].0).collect())
            .collect();
        Some(chosen)
    }

    /// Route first, cluster second over all candidates (nodes `1..=m` of `legs`, the drone
    /// over the warehouse at node 0, the warehouse itself at node `m + 1`): a giant tour from
    /// the warehouse (`routing::solve_closed`, [`ClassicalParams::split_kicks_per_node`] kicks
    /// per node), then Beasley's optimal split of it, in both directions, into consecutive
    /// trips of at most `capacity` customers and `usable_j` joules, each ordered exactly by
    /// [`Classical::closed_order`]. Returns the total energy and the trips with their energies,
    /// joules; `None` if some customer fits no trip.
    ///
    /// This is `routing::build_trips`'s scheme with the aircraft model's energies and a kick
    /// budget the policy controls (`build_trips` spends 50 kicks per node on its giant tour,
    /// which made episodes 40 times slower for no gain; see `docs/routing.md`).
    fn split(
        &self,
        legs: &MatrixCosts,
        model: &AircraftModel,
        capacity: usize,
        usable_j: f64,
    ) -> Option<Partition> {
        let home = legs.len() - 1;
        let nodes: Vec<usize> = std::iter::once(home).chain(1..home).collect();
        let sub = SubCosts {
            legs,
            nodes: &nodes,
        };
        let options = self.solver(nodes.len(), 1, self.params.split_kicks_per_node);
        let giant: Vec<usize> = solve_closed(&sub, &options).order()[1..]
            .iter()
            .map(|&i| nodes[i])
            .collect();
        let n = giant.len();
        // windows[j][l - 1]: the trip through giant[j..j + l], while it fits the battery (with
        // a metric, a longer window never needs less energy). A trip's energy does not depend
        // on its direction, so the backward split reads the same table.
        let windows: Vec<Vec<(f64, Vec<usize>)>> = (0..n)
            .map(|j| {
                let mut row = Vec::new();
                for i in j + 1..=(j + capacity).min(n) {
                    let trip = self.closed_order(legs, &giant[j..i]);
                    let energy_j = trip_energy_j(model, legs, &trip);
                    if energy_j > usable_j {
                        break;
                    }
                    row.push((energy_j, trip));
                }
                row
            })
            .collect();
        let forward = split_sequence(n, capacity, |j, i| windows[j].get(i - j - 1));
        let backward = split_sequence(n, capacity, |j, i| windows[n - i].get(i - j - 1));
        match (forward, backward) {
            (Some(f), Some(b)) => Some(if b.0 < f.0 { b } else { f }),
            (f, b) => f.or(b),
        }
    }

    /// The shortest closed tour from the warehouse (last node of `legs`) through `trip`
    /// (nodes of `legs`), as the customers in visiting order: exact for up to
    /// [`ClassicalParams::exact_stops`] customers, local search beyond.
    fn closed_order(&self, legs: &MatrixCosts, trip: &[usize]) -> Vec<usize> {
        if trip.len() <= 2 {
            return trip.to_vec();
        }
        let nodes: Vec<usize> = std::iter::once(legs.len() - 1)
            .chain(trip.iter().copied())
            .collect();
        let sub = SubCosts {
            legs,
            nodes: &nodes,
        };
        let options = self.solver(nodes.len(), 1, self.params.kicks_per_node);
        solve_closed(&sub, &options).order()[1..]
            .iter()
            .map(|&i| nodes[i])
            .collect()
    }

    /// Solver options for `nodes` nodes: exact up to [`ClassicalParams::exact_stops`] customers
    /// plus `ends` fixed nodes, otherwise local search and `kicks_per_node` kicks per node.
    fn solver(&self, nodes: usize, ends: usize, kicks_per_node: u64) -> SolverOptions {
        SolverOptions {
            time_limit: None,
            iterations: Some(kicks_per_node * nodes as u64),
            seed: 0,
            exact_up_to: self.params.exact_stops + ends,
            ..SolverOptions::default()
        }
    }

    /// The shortest open path from node 0 through `chosen` (nodes of `legs`) to the last node.
    fn order(&self, legs: &MatrixCosts, chosen: &[usize]) -> Vec<usize> {
        if chosen.len() <= 1 {
            return chosen.to_vec();
        }
        let end = legs.len() - 1;
        let nodes: Vec<usize> = std::iter::once(0)
            .chain(chosen.iter().copied())
            .chain(std::iter::once(end))
            .collect();
        let sub = SubCosts {
            legs,
            nodes: &nodes,
        };
        let options = self.solver(nodes.len(), 2, self.params.kicks_per_node);
        match solve_open(&sub, 0, Some(nodes.len() - 1), &options) {
            Ok(tour) => {
                let order = tour.order();
                order[1..order.len() - 1]
                    .iter()
                    .map(|&i| nodes[i])
                    .collect()
            }
            Err(_) => chosen.to_vec(),
        }
    }
}

impl Policy for Classical {
    fn name(&self) -> &str {
        "classical"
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

    fn episode_stats(&self) -> serde_json::Value {
        serde_json::json!({
            "replans": self.stats.replans,
            "shortened": self.stats.shortened,
            "sortie_plans": self.stats.sortie_plans,
        })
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

/// Energy to fly from `from` through `stops` (dropping at each) to the warehouse and land,
/// joules, from the aircraft model the engine charges.
fn path_energy_j(world: &World, model: &AircraftModel, from: Point, stops: &[Point]) -> f64 {
    let home = world.warehouse();
    let mut at = from;
    let mut energy = model.landing_energy_j();
    for p in stops {
        energy += model.leg_energy_j(world.leg_length_m(&at, p)) + model.drop_energy_j();
        at = *p;
    }
    energy + model.leg_energy_j(world.leg_length_m(&at, &home))
}

/// A partition into trips with its total energy: `(total J, [(trip J, customers in order)])`.
type Partition = (f64, Vec<(f64, Vec<usize>)>);

/// Beasley's split: the cheapest cut of a sequence of `n` customers into consecutive trips of
/// at most `capacity`, by dynamic programming; `window(j, i)` is the trip through positions
/// `j..i` with its energy, or `None` when it does not fit. `None` if no cut exists.
fn split_sequence<'a>(
    n: usize,
    capacity: usize,
    window: impl Fn(usize, usize) -> Option<&'a (f64, Vec<usize>)>,
) -> Option<Partition> {
    let mut best = vec![f64::INFINITY; n + 1];
    let mut from = vec![usize::MAX; n + 1];
    best[0] = 0.0;
    for j in 0..n {
        if !best[j].is_finite() {
            continue;
        }
        for i in j + 1..=(j + capacity).min(n) {
            let Some((energy_j, _)) = window(j, i) else {
                break;
            };
            if best[j] + energy_j < best[i] {
                best[i] = best[j] + energy_j;
                from[i] = j;
            }
        }
    }
    if !best[n].is_finite() {
        return None;
    }
    let mut trips = Vec::new();
    let mut i = n;
    while i > 0 {
        let j = from[i];
        trips.push(window(j, i)?.clone());
        i = j;
    }
    trips.reverse();
    Some((best[n], trips))
}

/// Energy of a whole sortie through `trip` (nodes of `legs`, from node 0, the drone over the
/// warehouse, to the last node, the warehouse), joules: take-off, cruise, drops and landing.
fn trip_energy_j(model: &AircraftModel, legs: &MatrixCosts, trip: &[usize]) -> f64 {
    model.takeoff_energy_j()
        + model.leg_energy_j(path_length(legs, trip))
        + model.drop_energy_j() * trip.len() as f64
        + model.landing_energy_j()
}

/// Whether `me` can fly `stops` and land with its reserve kept.
fn fits(world: &World, model: &AircraftModel, me: &DroneView, stops: &[Point]) -> bool {
    me.battery_j - path_energy_j(world, model, me.position, stops) >= model.reserve_j()
}

/// Whether `drone`, at the warehouse, can take off, serve the nearest unclaimed order of
/// `sector`, fly home and land while keeping its reserve (greedy's test).
fn can_serve_one(obs: &Observation<'_>, drone: DroneId, sector: SectorId) -> bool {
    let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
        return false;
    };
    let world = obs.world();
    let home = world.warehouse();
    obs.waiting_in_sector(sector)
        .filter(unclaimed)
        .map(|c| world.leg_length_m(&home, &c.position))
        .min_by(f64::total_cmp)
        .is_some_and(|leg_m| {
            let need_j = model.takeoff_energy_j()
                + 2.0 * model.leg_energy_j(leg_m)
                + model.drop_energy_j()
                + model.landing_energy_j();
            me.battery_j - need_j >= model.reserve_j()
        })
}

/// Leg lengths between `from` and `stops` one query at a time (the fallback when the stop
/// graph cannot be built), metres.
fn leg_matrix(world: &World, from: Point, stops: &[Point]) -> MatrixCosts {
    let points: Vec<Point> = std::iter::once(from).chain(stops.iter().copied()).collect();
    let n = points.len();
    let mut cells = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            let d = world.leg_length_m(&points[i], &points[j]);
            cells[i * n + j] = d;
            cells[j * n + i] = d;
        }
    }
    MatrixCosts::new(cells).expect("finite, non-negative and symmetric by construction")
}

/// Length of the open path node 0 → `order` → last node of `legs`, metres.
fn path_length(legs: &MatrixCosts, order: &[usize]) -> f64 {
    let end = legs.len() - 1;
    let mut at = 0;
    let mut total = 0.0;
    for &n in order.iter().chain(std::iter::once(&end)) {
        total += legs.cost(at, n);
        at = n;
    }
    total
}

/// Picks `k` of the `m` candidate nodes (`1..=m` of `legs`; node 0 is the drone, `m + 1` the
/// warehouse) for a short open path: cheapest insertion, then best-improvement swaps for at
/// most `passes` rounds. Returns the nodes in path order.
fn select_by_insertion(legs: &MatrixCosts, m: usize, k: usize, passes: usize) -> Vec<usize> {
    let end = m + 1;
    let c = |a: usize, b: usize| legs.cost(a, b);
    let mut path = vec![0, end];
    let mut in_path = vec![false; m + 2];
    // Cheapest place for `node` in `path`: (added length, index to insert at).
    let best_place = |path: &[usize], node: usize| -> (f64, usize) {
        let mut best = (f64::INFINITY, 1);
        for i in 1..path.len() {
            let delta = c(path[i - 1], node) + c(node, path[i]) - c(path[i - 1], path[i]);
            if delta < best.0 {
                best = (delta, i);
            }
        }
        best
    };
    for _ in 0..k {
        let mut best = (f64::INFINITY, 0, 1);
        for node in (1..=m).filter(|&n| !in_path[n]) {
            let (delta, at) = best_place(&path, node);
            if delta < best.0 {
                best = (delta, node, at);
            }
        }
        if best.1 == 0 {
            break;
        }
        path.insert(best.2, best.1);
        in_path[best.1] = true;
    }
    for _ in 0..passes {
        let length = path_length(legs, &path[1..path.len() - 1]);
        let mut best: Option<(f64, usize, usize, usize)> = None;
        let mut threshold = GAIN_EPS * length.max(1.0);
        for i in 1..path.len() - 1 {
            let out = path[i];
            let removed = c(path[i - 1], out) + c(out, path[i + 1]) - c(path[i - 1], path[i + 1]);
            let mut reduced = path.clone();
            reduced.remove(i);
            for node in (1..=m).filter(|&n| !in_path[n]) {
                let (added, at) = best_place(&reduced, node);
                let gain = removed - added;
                if gain > threshold {
                    threshold = gain;
                    best = Some((gain, i, node, at));
                }
            }
        }
        let Some((_, i, node, at)) = best else {
            break;
        };
        in_path[path[i]] = false;
        path.remove(i);
        path.insert(at, node);
        in_path[node] = true;
    }
    path[1..path.len() - 1].to_vec()
}

/// The costs of `legs` restricted to `nodes` (node `i` here is `nodes[i]` there).
struct SubCosts<'a> {
    legs: &'a MatrixCosts,
    nodes: &'a [usize],
}

impl Costs for SubCosts<'_> {
    fn len(&self) -> usize {
        self.nodes.len()
    }

    fn cost(&self, i: usize, j: usize) -> f64 {
        self.legs.cost(self.nodes[i], self.nodes[j])
    }
}
