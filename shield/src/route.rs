//! The hard layer's fallback route: when a stop is overridden, the drone flies on along a
//! planned tour instead of to the nearest customer.
//!
//! The tour runs from the drone through the customers it can still serve on this trip (the
//! ones it has claimed, then its sector's unclaimed ones, nearest first, up to its packages)
//! and home, ordered by the routing module's open-path solver over the flown leg lengths
//! (paths around no-fly zones on the visibility graph): exact for up to [`exact_stops`]
//! stops, the 2-opt family beyond. Customers are dropped, farthest first, until the whole
//! tour keeps the reserve, so the tour is battery-feasible by construction. The full tour
//! is the one the learned layer's route cost measures against ([`Routes::planned`]): one
//! cache per drone, kept under the drone's set, position and charge, serves both layers.
//!
//! Cost: the leg lengths are computed once per plan ([`StopLegs`], one matrix for the whole
//! set), and every smaller tour is solved over that matrix. Up to [`exact_stops`] stops the
//! customers are dropped one at a time; beyond, the number kept is found by bisection, so a
//! drone with hundreds of packages needs a logarithmic number of solves, not one per package,
//! over at most the stops whose drops alone fit its charge.

use crate::constraints::nodes_keep_reserve;
use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::Point;
use safegpt_engine::ids::{CustomerId, DroneId};
use safegpt_engine::policy::Observation;
use safegpt_engine::routing::{Costs, MatrixCosts, SolverOptions, repair_open, solve_open};
use safegpt_engine::smallest::keep_smallest;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Largest number of stops whose open path is solved exactly: the solver's default exact
/// limit less the start and the warehouse (10). Larger sets are solved by the 2-opt family,
/// and their feasibility and detours are found by the cheaper rules above and in
/// [`crate::learned`]'s route cost.
pub(crate) fn exact_stops() -> usize {
    SolverOptions::default().exact_up_to.saturating_sub(2)
}

/// A drone's planned open path: from where it stands through a set of customers and home,
/// over the set's legs. The one solve that the hard layer's fallback tour and the learned
/// layer's route cost share ([`Routes::planned`]).
#[derive(Debug)]
pub struct PlannedTour {
    /// The customers, in the order given (node `i + 1` of [`Self::legs`] is `set[i]`).
    pub set: Vec<CustomerId>,
    /// The legs among the start, the set and the warehouse.
    pub(crate) legs: StopLegs,
    /// The visiting order, as [`StopLegs`] nodes.
    pub(crate) nodes: Vec<usize>,
    /// Length from the start through every customer of the set to the warehouse, metres.
    pub length_m: f64,
    /// Repairs since the last solve from scratch (0 for a solved tour).
    pub repairs: u32,
}

impl PlannedTour {
    /// The customers in visiting order.
    pub fn order(&self) -> Vec<CustomerId> {
        self.nodes.iter().map(|&n| self.set[n - 1]).collect()
    }
}

/// How [`Routes`] answered, for the scale report and the cache tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RouteStats {
    /// Open paths solved from scratch.
    pub solved: u64,
    /// Answers derived from the drone's previous tour: a served stop taken off its front
    /// (and, beyond the exact limit, stops added by cheapest insertion), then repaired.
    pub repaired: u64,
    /// Answers given again unchanged (same set, same start).
    pub reused: u64,
}

/// The tours kept for one drone: its last few planned tours, most recent last, and the
/// reserve-keeping tour of the hard layer with the charge it was planned for.
#[derive(Clone, Debug, Default)]
struct Kept {
    planned: Vec<(PointBits, Arc<PlannedTour>)>,
    feasible: Option<(PointBits, u64, Vec<CustomerId>, Vec<CustomerId>)>,
}

/// Planned tours per drone (hard layer and learned layer together).
///
/// A tour depends on the drone's customers (the set and its order), its position, and, for
/// the hard layer's reserve-keeping tour, its charge; an answer is kept under exactly those
/// and given again only when all of them are bit for bit the same. When the drone has served
/// the first stop of its last tour and stands there, the rest of that tour is its new tour:
/// within the exact limit that suffix is itself optimal (a shortest path's tail is a shortest
/// path), beyond it the suffix, with any new customers inserted where they cost least, is
/// repaired by the solver's local search ([`safegpt_engine::routing::repair_open`]) instead
/// of solved again.
#[derive(Clone, Debug, Default)]
pub struct Routes {
    kept: BTreeMap<DroneId, Kept>,
    /// How the answers were found.
    pub stats: RouteStats,
}

/// Tours kept per drone: the hard layer's set and the fleet plan's trip can differ.
const KEPT_PER_DRONE: usize = 2;

type PointBits = (u64, u64);

fn bits(p: &Point) -> PointBits {
    (p.x.to_bits(), p.y.to_bits())
}

impl Routes {
    /// The planned tour of airborne `drone` (the hard layer's: reserve-keeping), in visiting
    /// order; empty when no customer fits.
    pub fn tour(&mut self, obs: &Observation<'_>, drone: DroneId) -> Vec<CustomerId> {
        let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
            return Vec::new();
        };
        let set = candidates(obs, drone);
        let at = bits(&me.position);
        let charge = me.battery_j.to_bits();
        if let Some((p, c, s, order)) = self.kept.get(&drone).and_then(|k| k.feasible.as_ref()) {
            if *p == at && *c == charge && *s == set {
                self.stats.reused += 1;
                return order.clone();
            }
        }
        let cap = most_stops_by_hover(model, me.battery_j);
        let order = if set.len() > cap {
            // Even with no flying between them the drops would not fit: no need to plan the
            // whole set.
            match StopLegs::of(obs, me.position, &set) {
                Some(legs) => keep_reserve(&legs, model, me.battery_j, &set),
                None => Vec::new(),
            }
        } else {
            match self.planned(obs, drone, set.clone()) {
                None => Vec::new(),
                Some(full) if full.legs.keeps_reserve(model, me.battery_j, 0, &full.nodes) => {
                    full.order()
                }
                Some(full) => keep_reserve(&full.legs, model, me.battery_j, &set),
            }
        };
        self.kept.entry(drone).or_default().feasible = Some((at, charge, set, order.clone()));
        order
    }

    /// The shortest open path (exact up to [`exact_stops`] customers, the 2-opt family
    /// beyond) from airborne `drone` through `set` (in this order: node `i + 1` is `set[i]`)
    /// and home; `None` when `set` is empty or some leg has no path around the zones.
    pub fn planned(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        set: Vec<CustomerId>,
    ) -> Option<Arc<PlannedTour>> {
        let me = obs.drone(drone)?;
        if set.is_empty() {
            return None;
        }
        let at = bits(&me.position);
        let kept = self.kept.entry(drone).or_default();
        if let Some((_, hit)) = kept.planned.iter().find(|(p, t)| *p == at && t.set == set) {
            self.stats.reused += 1;
            return Some(hit.clone());
        }
        let legs = StopLegs::of(obs, me.position, &set)?;
        let derived = kept
            .planned
            .iter()
            .rev()
            .find_map(|(_, last)| follow_on(obs, last, &set, &legs));
        let tour = match derived {
            Some((nodes, repairs)) => {
                self.stats.repaired += 1;
                let length_m = path_length(&legs, &nodes);
                PlannedTour {
                    set,
                    legs,
                    nodes,
                    length_m,
                    repairs,
                }
            }
            None => {
                self.stats.solved += 1;
                let all: Vec<usize> = (1..=set.len()).collect();
                let path = legs.open_path(0, &all, None)?;
                PlannedTour {
                    set,
                    legs,
                    nodes: path.stops,
                    length_m: path.length_m,
                    repairs: 0,
                }
            }
        };
        let tour = Arc::new(tour);
        if kept.planned.len() == KEPT_PER_DRONE {
            kept.planned.remove(0);
        }
        kept.planned.push((at, tour.clone()));
        Some(tour)
    }
}

/// The new tour over `set` (from the drone's position, node 0 of `legs`) derived from `last`,
/// when the drone stands at `last`'s first stop, has served it, and keeps the rest: within
/// the exact limit only when `set` is exactly the rest (then the rest of the order is the
/// optimum), beyond it also when customers were added (cheapest insertion, then repair), up
/// to [`MAX_REPAIRS`] repairs in a row and [`MAX_INSERTED`] new customers at a time.
/// Returns the nodes and the repair count.
fn follow_on(
    obs: &Observation<'_>,
    last: &PlannedTour,
    set: &[CustomerId],
    legs: &StopLegs,
) -> Option<(Vec<usize>, u32)> {
    let (&first, rest) = last.nodes.split_first()?;
    let served = last.set[first - 1];
    let here = obs.customer(served)?;
    if !here.served || bits(&here.position) != bits(&legs.points[0]) {
        return None;
    }
    let node_of: BTreeMap<CustomerId, usize> =
        set.iter().enumerate().map(|(i, &c)| (c, i + 1)).collect();
    // The rest of the old order that is still in the set, in the new numbering.
    let mut nodes: Vec<usize> = rest
        .iter()
        .filter_map(|&n| node_of.get(&last.set[n - 1]).copied())
        .collect();
    let dropped = nodes.len() != rest.len();
    let added: Vec<usize> = (1..=set.len()).filter(|n| !nodes.contains(n)).collect();
    if set.len() <= exact_stops() {
        // Exact: only a pure suffix of an exact solve is known to be optimal.
        let exact_before = last.set.len() <= exact_stops();
        return (exact_before && !dropped && added.is_empty()).then_some((nodes, 0));
    }
    if last.repairs >= MAX_REPAIRS || added.len() > MAX_INSERTED {
        return None;
    }
    for n in added {
        insert_cheapest(legs, &mut nodes, n);
    }
    let path: Vec<usize> = std::iter::once(0)
        .chain(nodes)
        .chain(std::iter::once(legs.home()))
        .collect();
    let repaired = repair_open(&legs.legs, path, SolverOptions::default().neighbours);
    let order = repaired.order();
    Some((order[1..order.len() - 1].to_vec(), last.repairs + 1))
}

/// Repairs in a row before a tour beyond the exact limit is solved from scratch again: each
/// repair is a local optimum near the last one, and on issue 32's random episodes a chain of
/// them drifted up to 3.4 % above a fresh solve when it was unbounded.
const MAX_REPAIRS: u32 = 4;
/// Most customers inserted into a tour at once; more and it is solved again.
const MAX_INSERTED: usize = 3;

/// Inserts node `n` into the open path `nodes` (from node 0 to the warehouse) where it
/// lengthens it least (the first such place).
fn insert_cheapest(legs: &StopLegs, nodes: &mut Vec<usize>, n: usize) {
    let home = legs.home();
    let mut best = (f64::INFINITY, 0);
    for i in 0..=nodes.len() {
        let a = if i == 0 { 0 } else { nodes[i - 1] };
        let b = nodes.get(i).copied().unwrap_or(home);
        let delta = legs.leg_m(a, n) + legs.leg_m(n, b) - legs.leg_m(a, b);
        if delta < best.0 {
            best = (delta, i);
        }
    }
    nodes.insert(best.1, n);
}

/// The length of the path from node 0 through `nodes` to the warehouse, metres, summed in
/// visiting order (as the solver sums its tours).
fn path_length(legs: &StopLegs, nodes: &[usize]) -> f64 {
    let mut length = 0.0;
    let mut at = 0;
    for &n in nodes.iter().chain(std::iter::once(&legs.home())) {
        length += legs.leg_m(at, n);
        at = n;
    }
    length
}

/// The customers `drone` can still serve on this trip: its claimed ones first, then its
/// sector's unclaimed ones by flown distance (ties by id), up to its packages. Unreachable
/// customers are left out.
pub fn candidates(obs: &Observation<'_>, drone: DroneId) -> Vec<CustomerId> {
    let Some(me) = obs.drone(drone) else {
        return Vec::new();
    };
    let (Some(sector), true) = (me.sector, me.packages > 0) else {
        return Vec::new();
    };
    let world = obs.world();
    let mut claimed = Vec::new();
    let mut open: Vec<(f64, CustomerId)> = Vec::new();
    for c in obs.waiting_in_sector(sector) {
        let leg = world.leg_length_m(&me.position, &c.position);
        if !leg.is_finite() {
            continue;
        }
        match c.claimed_by {
            Some(d) if d == drone => claimed.push(c.id),
            Some(_) => {}
            None => open.push((leg, c.id)),
        }
    }
    let order =
        |a: &(f64, CustomerId), b: &(f64, CustomerId)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    let room = (me.packages as usize).saturating_sub(claimed.len());
    keep_smallest(&mut open, room, order);
    open.sort_by(order);
    claimed.extend(open.into_iter().take(room).map(|(_, c)| c));
    claimed.truncate(me.packages as usize);
    claimed
}

/// The shortest open path from the drone (node 0 of `legs`) through a prefix of `set` to
/// the warehouse that keeps the reserve, dropping the last-chosen customers until one does;
/// called when the tour over the whole set does not keep it.
fn keep_reserve(
    legs: &StopLegs,
    model: &AircraftModel,
    battery_j: f64,
    set: &[CustomerId],
) -> Vec<CustomerId> {
    // The tour over the first `k` customers of `set`, when it keeps the reserve.
    let keeps = |k: usize| -> Option<Vec<usize>> {
        let through: Vec<usize> = (1..=k).collect();
        let path = legs.open_path(0, &through, None)?;
        legs.keeps_reserve(model, battery_j, 0, &path.stops)
            .then_some(path.stops)
    };
    // The whole set is known not to fit (its planned tour failed the reserve check, or its
    // drops alone exceed the charge), and no more than `cap` stops can.
    let most = set
        .len()
        .saturating_sub(1)
        .min(most_stops_by_hover(model, battery_j));
    let found = if most > exact_stops() {
        largest_feasible(most, keeps)
    } else {
        None
    };
    let below = most.min(exact_stops());
    let stops = found.or_else(|| (1..=below).rev().find_map(keeps));
    stops
        .unwrap_or_default()
        .into_iter()
        .map(|node| set[node - 1])
        .collect()
}

/// The most stops a tour from a drone holding `battery_j` joules can make and still land with
/// the reserve: its drops and landing alone, with no flying between them (a lower bound on any
/// tour's energy, shaded by a relative 1e-9 against rounding), must fit. Tours of more stops
/// are never planned.
fn most_stops_by_hover(model: &AircraftModel, battery_j: f64) -> usize {
    let shade = 1.0 - 1e-9;
    let spare = battery_j - model.reserve_j() - model.landing_energy_j() * shade;
    let per_stop = model.drop_energy_j() * shade;
    if spare < 0.0 {
        return 0;
    }
    if per_stop <= 0.0 {
        return usize::MAX;
    }
    (spare / per_stop).floor().min(usize::MAX as f64 / 2.0) as usize
}

/// The largest `k` in `exact_stops() + 1..=n` for which `keeps(k)` gives a tour, by bisection
/// (feasibility shrinks as customers are added, exactly for exact solves and nearly so for
/// the heuristic); `None` when even `exact_stops() + 1` fails.
fn largest_feasible(n: usize, keeps: impl Fn(usize) -> Option<Vec<usize>>) -> Option<Vec<usize>> {
    if let Some(tour) = keeps(n) {
        return Some(tour);
    }
    // Invariant: `keeps(hi)` fails; `best` is the tour of `lo` when `lo` was feasible.
    let (mut lo, mut hi, mut best) = (exact_stops(), n, None);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        match keeps(mid) {
            Some(tour) => {
                lo = mid;
                best = Some(tour);
            }
            None => hi = mid,
        }
    }
    best
}

/// A solved open path over [`StopLegs`] nodes.
pub(crate) struct OpenPath {
    /// The nodes visited between the start and the warehouse, in order.
    pub stops: Vec<usize>,
    /// Length of the whole path, start to warehouse, metres.
    pub length_m: f64,
}

/// Flown leg lengths among a start point, some customers and the warehouse, computed once
/// ([`safegpt_engine::world::World::leg_lengths_m`]). Node 0 is the start, nodes `1..=n` the
/// customers in the order given, node `n + 1` the warehouse.
#[derive(Debug)]
pub(crate) struct StopLegs {
    /// The nodes' positions, metres.
    pub points: Vec<Point>,
    legs: MatrixCosts,
}

impl StopLegs {
    /// The legs among `start`, `stops` and the warehouse; `None` when a customer is unknown or
    /// some pair has no path around the zones.
    pub(crate) fn of(obs: &Observation<'_>, start: Point, stops: &[CustomerId]) -> Option<Self> {
        let world = obs.world();
        let points: Vec<Point> = std::iter::once(start)
            .chain(
                stops
                    .iter()
                    .filter_map(|c| obs.customer(*c).map(|v| v.position)),
            )
            .chain(std::iter::once(world.warehouse()))
            .collect();
        if points.len() != stops.len() + 2 {
            return None;
        }
        let legs = world.leg_lengths_m(&points)?;
        Some(StopLegs { points, legs })
    }

    /// The warehouse's node.
    pub(crate) fn home(&self) -> usize {
        self.points.len() - 1
    }

    /// The flown length between two nodes, metres.
    pub(crate) fn leg_m(&self, a: usize, b: usize) -> f64 {
        self.legs.cost(a, b)
    }

    /// The shortest open path from node `from` through the nodes `through` to the warehouse.
    /// `from_row`, when given, replaces `from`'s legs: its length to each of `through`, then
    /// to the warehouse, metres (for a start that is not a node).
    pub(crate) fn open_path(
        &self,
        from: usize,
        through: &[usize],
        from_row: Option<&[f64]>,
    ) -> Option<OpenPath> {
        let sub = SubPath {
            legs: self,
            nodes: std::iter::once(from)
                .chain(through.iter().copied())
                .chain(std::iter::once(self.home()))
                .collect(),
            from_row,
        };
        let n = sub.nodes.len();
        let tour = solve_open(&sub, 0, Some(n - 1), &SolverOptions::default()).ok()?;
        let stops = tour
            .order()
            .iter()
            .copied()
            .filter(|&i| i != 0 && i != n - 1)
            .map(|i| sub.nodes[i])
            .collect();
        Some(OpenPath {
            stops,
            length_m: tour.length(),
        })
    }

    /// Whether a drone at node `from` holding `battery_j` joules can fly through `stops` in
    /// order and land with the reserve kept (the energy of
    /// [`crate::constraints::path_energy_j`], over these legs).
    pub(crate) fn keeps_reserve(
        &self,
        model: &AircraftModel,
        battery_j: f64,
        from: usize,
        stops: &[usize],
    ) -> bool {
        nodes_keep_reserve(model, battery_j, from, stops, self.home(), |a, b| {
            self.leg_m(a, b)
        })
    }
}

/// Some nodes of [`StopLegs`] as a cost matrix for the solver, the first with an optional
/// replacement row.
struct SubPath<'a> {
    legs: &'a StopLegs,
    nodes: Vec<usize>,
    from_row: Option<&'a [f64]>,
}

impl Costs for SubPath<'_> {
    fn len(&self) -> usize {
        self.nodes.len()
    }

    fn cost(&self, i: usize, j: usize) -> f64 {
        match (self.from_row, i, j) {
            (_, i, j) if i == j => 0.0,
            (Some(row), 0, j) => row[j - 1],
            (Some(row), i, 0) => row[i - 1],
            _ => self.legs.leg_m(self.nodes[i], self.nodes[j]),
        }
    }
}
