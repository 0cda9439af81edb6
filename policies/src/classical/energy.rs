//! Battery tests of the `classical` policy, from the aircraft model the engine charges.
//!
//! Every leg is charged its cruise energy over `World::leg_length_m`, every customer one drop
//! hover, every sortie its landing hover (and its take-off hover when planned from the ground);
//! a plan is feasible when it leaves the reserve.

use super::ordering::path_length;
use super::unclaimed;
use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::Point;
use safegpt_engine::ids::{DroneId, SectorId};
use safegpt_engine::policy::{DroneView, Observation};
use safegpt_engine::routing::MatrixCosts;
use safegpt_engine::world::World;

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

/// Energy of a whole sortie through `trip` (nodes of `legs`, from node 0, the drone over the
/// warehouse, to the last node, the warehouse), joules: take-off, cruise, drops and landing.
pub(super) fn trip_energy_j(model: &AircraftModel, legs: &MatrixCosts, trip: &[usize]) -> f64 {
    model.takeoff_energy_j()
        + model.leg_energy_j(path_length(legs, trip))
        + model.drop_energy_j() * trip.len() as f64
        + model.landing_energy_j()
}

/// Whether `me` can fly `stops` and land with its reserve kept.
pub(super) fn fits(world: &World, model: &AircraftModel, me: &DroneView, stops: &[Point]) -> bool {
    me.battery_j - path_energy_j(world, model, me.position, stops) >= model.reserve_j()
}

/// Whether `drone`, at the warehouse, can take off, serve the nearest unclaimed order of
/// `sector`, fly home and land while keeping its reserve (greedy's test).
pub(super) fn can_serve_one(obs: &Observation<'_>, drone: DroneId, sector: SectorId) -> bool {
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
