//! What a fleet-routing instance is: a depot, customers with demands, a vehicle capacity and,
//! for drones, a longest trip that depends on how many stops it makes.

use super::super::costs::Costs;
use crate::fleet::AircraftModel;

/// The longest trip allowed, by number of stops.
///
/// A drone's trip must keep the battery reserve: its cruise energy grows with length and each
/// stop adds a drop hover, so the longest feasible trip shrinks as stops are added.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum TripLimit {
    /// Any length (CVRPLIB instances).
    #[default]
    Unlimited,
    /// `by_stops[k]` is the longest trip with `k` stops, in the costs' unit; a trip with more
    /// stops than the table covers is infeasible.
    ByStops(Vec<f64>),
}

impl TripLimit {
    /// The limit of `aircraft` on a full charge: a trip of `k` drops must leave the battery
    /// reserve after take-off, its legs at cruise, `k` drop hovers and landing, so it is at
    /// most `(capacity − reserve − take-off − landing − k · drop) / (cruise energy per metre)`
    /// metres long, for `k` up to the aircraft's packages.
    pub fn of_aircraft(aircraft: &AircraftModel) -> TripLimit {
        let per_m = aircraft.leg_energy_j(1.0);
        let usable = aircraft.capacity_j()
            - aircraft.reserve_j()
            - aircraft.takeoff_energy_j()
            - aircraft.landing_energy_j();
        TripLimit::ByStops(
            (0..=aircraft.spec.capacity_packages)
                .map(|k| (usable - f64::from(k) * aircraft.drop_energy_j()) / per_m)
                .collect(),
        )
    }

    /// The packages and the trip limit a mixed fleet can all fly: the smallest capacity and
    /// the tighter limit of every aircraft in `models`; `None` for no aircraft.
    pub fn of_fleet<'m>(
        models: impl IntoIterator<Item = &'m AircraftModel>,
    ) -> Option<(u32, TripLimit)> {
        models.into_iter().fold(None, |acc, m| {
            let own = (m.spec.capacity_packages, TripLimit::of_aircraft(m));
            Some(match acc {
                None => own,
                Some((c, l)) => (c.min(own.0), l.tighter(own.1)),
            })
        })
    }

    /// The packages and the trip limit of a mixed fleet's largest aircraft: the largest
    /// capacity in `models` and the tighter limit of the aircraft that have it; `None` for no
    /// aircraft. No trip of any aircraft carries more, so the radial bound with this capacity
    /// holds for the whole fleet; a smaller aircraft flies part of such a trip.
    pub fn of_largest<'m>(
        models: impl IntoIterator<Item = &'m AircraftModel>,
    ) -> Option<(u32, TripLimit)> {
        let models: Vec<&AircraftModel> = models.into_iter().collect();
        let largest = models.iter().map(|m| m.spec.capacity_packages).max()?;
        TripLimit::of_fleet(
            models
                .into_iter()
                .filter(|m| m.spec.capacity_packages == largest),
        )
    }

    /// The limit that satisfies both `self` and `other` (for a trip any of two aircraft can
    /// fly).
    pub fn tighter(self, other: TripLimit) -> TripLimit {
        match (self, other) {
            (TripLimit::Unlimited, x) | (x, TripLimit::Unlimited) => x,
            (TripLimit::ByStops(a), TripLimit::ByStops(b)) => {
                TripLimit::ByStops(a.iter().zip(&b).map(|(x, y)| x.min(*y)).collect())
            }
        }
    }

    /// The longest trip with `stops` stops (infinite when unlimited, negative when that many
    /// stops never fit).
    pub fn max_length(&self, stops: usize) -> f64 {
        match self {
            TripLimit::Unlimited => f64::INFINITY,
            TripLimit::ByStops(v) => v.get(stops).copied().unwrap_or(f64::NEG_INFINITY),
        }
    }
}

/// A fleet-routing instance over `costs`: node 0 is the depot, nodes `1..n` the customers.
///
/// Every trip leaves the depot, serves customers whose demands sum to at most `capacity`,
/// comes back, and is at most as long as `limit` allows for its number of stops. Vehicles
/// reload at the depot, so a fleet flies as many trips as the plan needs; which drone flies
/// which trip does not change the distance.
///
/// The objective is the plans' length plus [`VrpProblem::with_trip_cost`]'s fixed cost for
/// every trip (0 unless set: closed-trip distance).
pub struct VrpProblem<'a, C: Costs + ?Sized> {
    pub(crate) costs: &'a C,
    pub(crate) demands: Vec<u32>,
    pub(crate) capacity: u32,
    pub(crate) limit: TripLimit,
    pub(crate) trip_cost: f64,
}

/// Why an instance cannot be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VrpError {
    /// The demand list does not have one entry per node.
    #[error("{demands} demands for {nodes} nodes (one per node, the depot's first)")]
    DemandCount {
        /// Demands given.
        demands: usize,
        /// Nodes in the costs.
        nodes: usize,
    },
    /// The capacity is zero.
    #[error("the vehicle capacity must be at least 1")]
    ZeroCapacity,
    /// A plan handed to [`super::repair`] is not a feasible partial plan.
    #[error("trip {trip} of the plan to repair is not feasible: {why}")]
    BadPlan {
        /// The trip's index.
        trip: usize,
        /// What is wrong.
        why: String,
    },
    /// A stop cannot be reached around the no-fly zones.
    #[error(transparent)]
    Unreachable(crate::routing::PathError),
    /// A coordinate is not finite.
    #[error("a stop's coordinates are not finite")]
    NonFinite,
    /// The fixed cost per trip is negative or not finite.
    #[error("the cost per trip must be a finite number >= 0, got {0}")]
    BadTripCost(f64),
    /// A customer's demand exceeds the capacity.
    #[error("customer {node} demands {demand}, more than the capacity {capacity}")]
    DemandOverCapacity {
        /// The node.
        node: usize,
        /// Its demand.
        demand: u32,
        /// The capacity.
        capacity: u32,
    },
}

impl<'a, C: Costs + ?Sized> VrpProblem<'a, C> {
    /// An instance with the given demands (one per node; the depot's is ignored).
    pub fn new(
        costs: &'a C,
        mut demands: Vec<u32>,
        capacity: u32,
        limit: TripLimit,
    ) -> Result<Self, VrpError> {
        if demands.len() != costs.len() {
            return Err(VrpError::DemandCount {
                demands: demands.len(),
                nodes: costs.len(),
            });
        }
        if capacity == 0 {
            return Err(VrpError::ZeroCapacity);
        }
        if let Some(d) = demands.first_mut() {
            *d = 0;
        }
        if let Some((node, &demand)) = demands.iter().enumerate().find(|(_, d)| **d > capacity) {
            return Err(VrpError::DemandOverCapacity {
                node,
                demand,
                capacity,
            });
        }
        Ok(VrpProblem {
            costs,
            demands,
            capacity,
            limit,
            trip_cost: 0.0,
        })
    }

    /// The same instance with `cost` (in the costs' unit, `>= 0`) added to the objective for
    /// every trip. A trip's length and its limit are unchanged; only which plan is best is.
    /// For a drone, the take-off and landing energy over the cruise energy per metre makes
    /// the objective proportional to the energy flown ([`energy_trip_cost_m`]).
    pub fn with_trip_cost(mut self, cost: f64) -> Result<Self, VrpError> {
        if !(cost.is_finite() && cost >= 0.0) {
            return Err(VrpError::BadTripCost(cost));
        }
        self.trip_cost = cost;
        Ok(self)
    }

    /// The fixed cost per trip, in the costs' unit.
    pub fn trip_cost(&self) -> f64 {
        self.trip_cost
    }

    /// A trip's part of the objective: its `length` and, when it has stops, the trip cost.
    pub(crate) fn trip_objective(&self, stops: usize, length: f64) -> f64 {
        if stops == 0 {
            0.0
        } else {
            length + self.trip_cost
        }
    }

    /// An instance where every customer demands one unit (one package per delivery).
    pub fn unit(costs: &'a C, capacity: u32, limit: TripLimit) -> Result<Self, VrpError> {
        let n = costs.len();
        let demands = (0..n).map(|i| u32::from(i > 0)).collect();
        Self::new(costs, demands, capacity, limit)
    }

    /// Number of customers.
    pub fn customers(&self) -> usize {
        self.costs.len().saturating_sub(1)
    }

    /// Whether `customer` can be served by a trip of its own.
    pub fn servable(&self, customer: usize) -> bool {
        2.0 * self.costs.cost(0, customer) <= self.limit.max_length(1)
    }

    pub(crate) fn cost(&self, i: u32, j: u32) -> f64 {
        if i == j {
            0.0
        } else {
            self.costs.cost(i as usize, j as usize)
        }
    }

    /// Length of the trip depot → `stops` → depot.
    pub(crate) fn trip_length(&self, stops: &[u32]) -> f64 {
        let mut prev = 0u32;
        let mut total = 0.0;
        for &s in stops {
            total += self.cost(prev, s);
            prev = s;
        }
        total + self.cost(prev, 0)
    }

    /// Total demand of `stops`.
    pub(crate) fn load(&self, stops: &[u32]) -> u32 {
        stops.iter().map(|&s| self.demands[s as usize]).sum()
    }

    /// Whether a trip of `stops` stops, `load` units and `length` is allowed.
    pub(crate) fn fits(&self, stops: usize, load: u32, length: f64) -> bool {
        load <= self.capacity && length <= self.limit.max_length(stops) + 1e-9
    }
}

/// The fixed cost per trip, metres, that makes a plan's objective proportional to the energy
/// an aircraft of `model` flies it with: take-off and landing energy over the cruise energy
/// per metre. (The drops add the same energy to every plan that serves the same customers.)
pub fn energy_trip_cost_m(model: &AircraftModel) -> f64 {
    (model.takeoff_energy_j() + model.landing_energy_j()) / model.leg_energy_j(1.0)
}

/// Leg lengths between a world's warehouse (node 0) and stops (nodes `1..`), metres: straight
/// lines computed on the fly, or shortest paths around the no-fly zones (a dense matrix) when
/// the world has any.
#[derive(Clone, Debug)]
pub enum WorldCosts {
    /// No zones: Euclidean distances.
    Straight(crate::routing::EuclideanCosts),
    /// Around the zones.
    AroundZones(crate::routing::MatrixCosts),
}

impl WorldCosts {
    /// The costs from `world`'s warehouse through `stops`; fails when a stop cannot be reached
    /// around the zones.
    pub fn new(
        world: &crate::world::World,
        stops: &[crate::geometry::Point],
    ) -> Result<WorldCosts, VrpError> {
        let home = world.warehouse();
        match world.paths.as_ref() {
            Some(paths) => crate::routing::StopGraph::new(
                home,
                stops,
                crate::routing::StopMetric::Distance,
                Some(paths),
            )
            .map(|g| WorldCosts::AroundZones(g.lengths_m().clone()))
            .map_err(VrpError::Unreachable),
            None => {
                let all: Vec<_> = std::iter::once(home).chain(stops.iter().copied()).collect();
                Ok(WorldCosts::Straight(
                    crate::routing::EuclideanCosts::from_points(&all)
                        .map_err(|_| VrpError::NonFinite)?,
                ))
            }
        }
    }
}

impl Costs for WorldCosts {
    fn len(&self) -> usize {
        match self {
            WorldCosts::Straight(c) => c.len(),
            WorldCosts::AroundZones(c) => c.len(),
        }
    }

    fn cost(&self, i: usize, j: usize) -> f64 {
        match self {
            WorldCosts::Straight(c) => c.cost(i, j),
            WorldCosts::AroundZones(c) => c.cost(i, j),
        }
    }

    fn neighbours(&self, k: usize) -> crate::routing::Neighbours {
        match self {
            WorldCosts::Straight(c) => c.neighbours(k),
            WorldCosts::AroundZones(c) => c.neighbours(k),
        }
    }
}
