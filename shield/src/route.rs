//! The hard layer's fallback route: when a stop is overridden, the drone flies on along a
//! planned tour instead of to the nearest customer.
//!
//! The tour runs from the drone through the customers it can still serve on this trip (the
//! ones it has claimed, then its sector's unclaimed ones, nearest first, up to its packages)
//! and home, ordered by the routing module's open-path solver over the flown leg lengths
//! (paths around no-fly zones on the visibility graph): exact for up to 12 stops, the 2-opt
//! family beyond. Customers are dropped, farthest first, until the whole tour keeps the
//! reserve, so the tour is battery-feasible by construction. Tours are cached per drone and
//! rebuilt when the drone's set of customers changes.

use crate::constraints::path_keeps_reserve;
use safegpt_engine::geometry::Point;
use safegpt_engine::ids::{CustomerId, DroneId};
use safegpt_engine::policy::Observation;
use safegpt_engine::routing::{MatrixCosts, SolverOptions, solve_open};
use std::collections::BTreeMap;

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
        let order = plan(obs, drone, set);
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
    open.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let room = (me.packages as usize).saturating_sub(claimed.len());
    claimed.extend(open.into_iter().take(room).map(|(_, c)| c));
    claimed.truncate(me.packages as usize);
    claimed
}

/// The shortest open path from the drone through `set` to the warehouse that keeps the
/// reserve, dropping the last-chosen customers until one does.
fn plan(obs: &Observation<'_>, drone: DroneId, mut set: Vec<CustomerId>) -> Vec<CustomerId> {
    let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
        return Vec::new();
    };
    while !set.is_empty() {
        let Some(path) = OpenPath::solve(obs, me.position, &set) else {
            return Vec::new();
        };
        let corners: Vec<_> = path.stops.iter().map(|&i| path.points[i + 1]).collect();
        if path_keeps_reserve(obs.world(), model, me.battery_j, me.position, &corners) {
            return path.stops.into_iter().map(|i| set[i]).collect();
        }
        set.pop();
    }
    Vec::new()
}

/// The shortest open path from a point through some customers to the warehouse, over the
/// flown leg lengths (paths around no-fly zones), by the routing module's open-path solver.
pub(crate) struct OpenPath {
    /// The start, the customers in the order given, the warehouse; metres.
    pub points: Vec<Point>,
    /// Indexes into the given customers, in visiting order.
    pub stops: Vec<usize>,
    /// Length of the whole path, metres.
    pub length_m: f64,
}

impl OpenPath {
    /// The path from `start` through `stops` to the warehouse; `None` when a customer is
    /// unknown or no path can be solved.
    pub(crate) fn solve(
        obs: &Observation<'_>,
        start: Point,
        stops: &[CustomerId],
    ) -> Option<OpenPath> {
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
        let n = points.len();
        let cells: Vec<f64> = (0..n * n)
            .map(|k| world.leg_length_m(&points[k / n], &points[k % n]))
            .collect();
        let costs = MatrixCosts::new(cells).ok()?;
        let tour = solve_open(&costs, 0, Some(n - 1), &SolverOptions::default()).ok()?;
        let order: Vec<usize> = tour
            .order()
            .iter()
            .copied()
            .filter(|&i| i != 0 && i != n - 1)
            .map(|i| i - 1)
            .collect();
        Some(OpenPath {
            points,
            stops: order,
            length_m: tour.length(),
        })
    }
}
