//! The hard layer's fallback route: when a stop is overridden, the drone flies on along a
//! planned tour instead of to the nearest customer.
//!
//! The tour runs from the drone through the customers it can still serve on this trip (the
//! ones it has claimed, then its sector's unclaimed ones, nearest first, up to its packages)
//! and home, ordered by the routing module's open-path solver over the flown leg lengths
//! (paths around no-fly zones on the visibility graph): exact for up to [`exact_stops`]
//! stops, the 2-opt family beyond. Customers are dropped, farthest first, until the whole
//! tour keeps the reserve, so the tour is battery-feasible by construction. Tours are cached
//! per drone and rebuilt when the drone's set of customers changes.
//!
//! Cost: the leg lengths are computed once per plan ([`StopLegs`], one matrix for the whole
//! set), and every smaller tour is solved over that matrix. Up to [`exact_stops`] stops the
//! customers are dropped one at a time; beyond, the number kept is found by bisection, so a
//! drone with hundreds of packages needs a logarithmic number of solves, not one per package.

use crate::constraints::nodes_keep_reserve;
use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::Point;
use safegpt_engine::ids::{CustomerId, DroneId};
use safegpt_engine::policy::Observation;
use safegpt_engine::routing::{Costs, MatrixCosts, SolverOptions, solve_open};
use safegpt_engine::smallest::keep_smallest;
use std::collections::BTreeMap;

/// Largest number of stops whose open path is solved exactly: the solver's default exact
/// limit less the start and the warehouse (10). Larger sets are solved by the 2-opt family,
/// and their feasibility and detours are found by the cheaper rules above and in
/// [`crate::learned`]'s route cost.
pub(crate) fn exact_stops() -> usize {
    SolverOptions::default().exact_up_to.saturating_sub(2)
}

/// Planned tours, one per drone.
#[derive(Clone, Debug, Default)]
pub struct Routes {
    cache: BTreeMap<DroneId, (Vec<CustomerId>, Vec<CustomerId>)>,
    /// Tours solved (cache misses).
    pub solved: u64,
}

impl Routes {
    /// The planned tour of airborne `drone`, in visiting order (empty when no customer fits).
    pub fn tour(&mut self, obs: &Observation<'_>, drone: DroneId) -> Vec<CustomerId> {
        let set = candidates(obs, drone);
        let mut key = set.clone();
        key.sort_unstable();
        if let Some((cached_key, order)) = self.cache.get(&drone) {
            if *cached_key == key {
                return order.clone();
            }
        }
        self.solved += 1;
        let order = plan(obs, drone, &set);
        self.cache.insert(drone, (key, order.clone()));
        order
    }
}

/// The customers `drone` can still serve on this trip: its claimed ones first, then its
/// sector's unclaimed ones by flown distance (ties by id), up to its packages. Unreachable
/// customers are left out.
pub(crate) fn candidates(obs: &Observation<'_>, drone: DroneId) -> Vec<CustomerId> {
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

/// The shortest open path from the drone through `set` to the warehouse that keeps the
/// reserve, dropping the last-chosen customers until one does.
fn plan(obs: &Observation<'_>, drone: DroneId, set: &[CustomerId]) -> Vec<CustomerId> {
    let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
        return Vec::new();
    };
    let Some(legs) = StopLegs::of(obs, me.position, set) else {
        return Vec::new();
    };
    // The tour over the first `k` customers of `set`, when it keeps the reserve.
    let keeps = |k: usize| -> Option<Vec<usize>> {
        let through: Vec<usize> = (1..=k).collect();
        let path = legs.open_path(0, &through, None)?;
        legs.keeps_reserve(model, me.battery_j, 0, &path.stops)
            .then_some(path.stops)
    };
    let found = if set.len() > exact_stops() {
        largest_feasible(set.len(), keeps)
    } else {
        None
    };
    let stops = found.or_else(|| (1..=set.len().min(exact_stops())).rev().find_map(keeps));
    stops
        .unwrap_or_default()
        .into_iter()
        .map(|node| set[node - 1])
        .collect()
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
