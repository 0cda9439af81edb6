//! Trip building: split a drone's customers into trips it can fly.
//!
//! A trip leaves the warehouse, serves at most `capacity_packages` customers and returns. Its
//! energy is the cruise energy per metre at cruise speed times its length, plus hover power for
//! take-off, landing and one drop per customer ([`trip_energy_j`]); it must fit in the energy
//! the drone starts the trip with, minus the battery reserve.
//!
//! The split is "route first, cluster second": one tour through all customers (the module's
//! solver), then Beasley's optimal split of that sequence into consecutive feasible trips by
//! dynamic programming, `O(n · capacity)` exact trip solves, minimising total energy. Both
//! directions of the tour are split and the cheaper plan kept. Every trip is then ordered
//! optimally (exactly, as a closed tour from the warehouse, for up to 11 customers per trip).

use super::costs::{Costs, MatrixCosts};
use super::visibility::{ObstaclePaths, PathError};
use super::{SolverOptions, solve_closed};
use crate::geometry::{Point, distance};
use crate::scenario::AircraftSpec;

/// One trip: warehouse, the customers in order, warehouse.
#[derive(Clone, Debug, PartialEq)]
pub struct Trip {
    /// Indices into the customer list, in visiting order.
    pub customers: Vec<usize>,
    /// Flight length including obstacle detours, metres.
    pub length_m: f64,
    /// Energy used, joules (cruise plus hover phases).
    pub energy_j: f64,
}

/// The trips for a set of customers.
#[derive(Clone, Debug, PartialEq)]
pub struct TripPlan {
    /// The trips, in the order the split produced them.
    pub trips: Vec<Trip>,
    /// Customers that no trip can serve: even alone they need more than the usable energy.
    pub unservable: Vec<usize>,
}

impl TripPlan {
    /// Total energy of all trips, joules.
    pub fn energy_j(&self) -> f64 {
        self.trips.iter().map(|t| t.energy_j).sum()
    }
}

/// Why trips could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TripError {
    /// The aircraft's parameters make trips meaningless.
    #[error("invalid aircraft `{name}`: {reason}")]
    InvalidAircraft {
        /// The aircraft's name.
        name: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// The energy available is negative or not finite.
    #[error("energy available per trip must be finite and >= 0, got {0} J")]
    BadEnergy(f64),
    /// A customer could not be reached around the no-fly zones.
    #[error(transparent)]
    Path(#[from] PathError),
}

/// Energy of a trip of `length_m` metres with `drops` deliveries, joules: cruise energy per
/// metre at cruise speed times the length, plus hover power for take-off, landing and drops.
pub fn trip_energy_j(aircraft: &AircraftSpec, length_m: f64, drops: usize) -> f64 {
    let per_m = aircraft.rotor.energy_per_metre_j(aircraft.cruise_speed_m_s);
    let hover_s = aircraft.phases.takeoff_s
        + aircraft.phases.landing_s
        + aircraft.phases.drop_s * drops as f64;
    per_m * length_m + aircraft.rotor.hover_power_w() * hover_s
}

/// Splits `customers` (metres) into trips from `warehouse` for `aircraft`.
///
/// `start_energy_j` is the charge at the start of every trip (the drone recharges in between;
/// pass `battery.capacity_j` for a full battery). A trip may use at most
/// `start_energy_j - reserve_fraction * capacity_j`. Leg lengths come from `paths` when given,
/// so trips fly around no-fly zones.
pub fn build_trips(
    warehouse: Point,
    customers: &[Point],
    aircraft: &AircraftSpec,
    start_energy_j: f64,
    paths: Option<&ObstaclePaths>,
) -> Result<TripPlan, TripError> {
    let invalid = |reason| TripError::InvalidAircraft {
        name: aircraft.name.clone(),
        reason,
    };
    if aircraft.capacity_packages == 0 {
        return Err(invalid("capacity_packages must be at least 1"));
    }
    if !(aircraft.cruise_speed_m_s > 0.0 && aircraft.cruise_speed_m_s.is_finite()) {
        return Err(invalid("cruise_speed_m_s must be positive and finite"));
    }
    if !start_energy_j.is_finite() || start_energy_j < 0.0 {
        return Err(TripError::BadEnergy(start_energy_j));
    }
    let usable_j = start_energy_j - aircraft.battery.reserve_fraction * aircraft.battery.capacity_j;
    let mut points = Vec::with_capacity(customers.len() + 1);
    points.push(warehouse);
    points.extend_from_slice(customers);
    let legs = match paths {
        Some(p) => p.distance_matrix(&points)?,
        None => MatrixCosts::from_fn(points.len(), |i, j| distance(&points[i], &points[j])),
    };
    // Node i + 1 of `legs` is customer i.
    let (servable, unservable): (Vec<usize>, Vec<usize>) = (0..customers.len())
        .partition(|&c| trip_energy_j(aircraft, 2.0 * legs.cost(0, c + 1), 1) <= usable_j);
    if servable.is_empty() {
        return Ok(TripPlan {
            trips: Vec::new(),
            unservable,
        });
    }
    // The giant tour over the warehouse and the servable customers.
    let sub: Vec<usize> = std::iter::once(0)
        .chain(servable.iter().map(|&c| c + 1))
        .collect();
    let sub_costs = MatrixCosts::from_fn(sub.len(), |i, j| legs.cost(sub[i], sub[j]));
    let options = SolverOptions {
        iterations: Some(50 * sub.len() as u64),
        ..SolverOptions::default()
    };
    let giant = solve_closed(&sub_costs, &options);
    let sequence: Vec<usize> = giant.order()[1..].iter().map(|&i| sub[i]).collect();
    let capacity = aircraft.capacity_packages as usize;
    let forward = split(&sequence, &legs, aircraft, usable_j, capacity);
    let reversed: Vec<usize> = sequence.iter().rev().copied().collect();
    let backward = split(&reversed, &legs, aircraft, usable_j, capacity);
    let total = |t: &[Trip]| t.iter().map(|t| t.energy_j).sum::<f64>();
    let trips = if total(&backward) < total(&forward) {
        backward
    } else {
        forward
    };
    Ok(TripPlan { trips, unservable })
}

/// The best trip through the warehouse (node 0 of `legs`) and `nodes` (nodes of `legs`).
fn best_trip(nodes: &[usize], legs: &MatrixCosts, aircraft: &AircraftSpec) -> Trip {
    let local: Vec<usize> = std::iter::once(0).chain(nodes.iter().copied()).collect();
    let costs = MatrixCosts::from_fn(local.len(), |i, j| legs.cost(local[i], local[j]));
    let tour = solve_closed(&costs, &SolverOptions::default());
    let length_m = tour.length();
    Trip {
        customers: tour.order()[1..].iter().map(|&i| local[i] - 1).collect(),
        length_m,
        energy_j: trip_energy_j(aircraft, length_m, nodes.len()),
    }
}

/// Optimal split of `sequence` into consecutive trips of at most `capacity` within `usable_j`.
fn split(
    sequence: &[usize],
    legs: &MatrixCosts,
    aircraft: &AircraftSpec,
    usable_j: f64,
    capacity: usize,
) -> Vec<Trip> {
    let m = sequence.len();
    let mut best = vec![f64::INFINITY; m + 1];
    let mut choice: Vec<Option<(usize, Trip)>> = vec![None; m + 1];
    best[0] = 0.0;
    for j in 0..m {
        if !best[j].is_finite() {
            continue;
        }
        for i in j + 1..=(j + capacity).min(m) {
            let trip = best_trip(&sequence[j..i], legs, aircraft);
            // With a metric, adding customers never shortens the best trip: stop at the first
            // infeasible one.
            if trip.energy_j > usable_j {
                break;
            }
            let total = best[j] + trip.energy_j;
            if total < best[i] {
                best[i] = total;
                choice[i] = Some((j, trip));
            }
        }
    }
    let mut trips = Vec::new();
    let mut i = m;
    while i > 0 {
        let (j, trip) = choice[i]
            .take()
            .expect("single-customer trips are feasible");
        trips.push(trip);
        i = j;
    }
    trips.reverse();
    trips
}
