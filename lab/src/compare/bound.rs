//! A lower bound on the closed-trip distance of any policy that serves every customer of a
//! scenario: the fleet planner's bound (`routing::vrp::lower_bound`, the larger of the radial
//! and spanning-tree bounds) over all its customers, with the fleet's largest capacity (no
//! trip carries more; the smallest, used at first, overstated the bound for a mixed fleet).
//!
//! A policy that leaves customers unserved can fly less than the bound; the table that shows
//! the gap says so.

use safegpt_engine::demand;
use safegpt_engine::geometry::Point;
use safegpt_engine::routing::vrp::{TripLimit, VrpProblem, WorldCosts, lower_bound};
use safegpt_engine::scenario::Scenario;
use safegpt_engine::world::World;

/// Scenarios with more customers get no bound (building leg lengths around no-fly zones is
/// quadratic).
pub const MAX_CUSTOMERS: usize = 2_000;

/// The bound, metres; `None` when the scenario has no customers, too many, or some cannot be
/// reached.
pub fn closed_trip_bound_m(scenario: &Scenario) -> Option<f64> {
    let points: Vec<Point> = demand::generate(scenario)
        .iter()
        .map(|c| c.position)
        .collect();
    if points.is_empty() || points.len() > MAX_CUSTOMERS {
        return None;
    }
    let world = World::new(scenario);
    let (capacity, limit) = TripLimit::of_largest(&world.aircraft)?;
    let costs = WorldCosts::new(&world, &points).ok()?;
    let problem = VrpProblem::unit(&costs, capacity, limit).ok()?;
    Some(lower_bound(&problem).value())
}
