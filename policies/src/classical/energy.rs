//! Battery tests of the `classical` policy, from the aircraft model the engine charges.
//!
//! Every leg is charged its cruise energy over `World::leg_length_m`, every customer one drop
//! hover, every sortie its landing hover (and its take-off hover when planned from the ground);
//! a plan is feasible when it leaves the reserve.

use super::ordering::path_length;
use safegpt_engine::fleet::AircraftModel;
use safegpt_engine::geometry::Point;
use safegpt_engine::policy::DroneView;
use safegpt_engine::routing::MatrixCosts;
use safegpt_engine::world::World;
use safegpt_shield::constraints::path_keeps_reserve;

/// Energy of a whole sortie through `trip` (nodes of `legs`, from node 0, the drone over the
/// warehouse, to the last node, the warehouse), joules: take-off, cruise, drops and landing.
pub(super) fn trip_energy_j(model: &AircraftModel, legs: &MatrixCosts, trip: &[usize]) -> f64 {
    model.takeoff_energy_j()
        + model.leg_energy_j(path_length(legs, trip))
        + model.drop_energy_j() * trip.len() as f64
        + model.landing_energy_j()
}

/// Whether `me` can fly `stops` and land with its reserve kept (the shield's energy budget).
pub(super) fn fits(world: &World, model: &AircraftModel, me: &DroneView, stops: &[Point]) -> bool {
    path_keeps_reserve(world, model, me.battery_j, me.position, stops)
}
