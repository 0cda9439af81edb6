//! The static world of an episode and its customers.

use crate::demand::CustomerSeed;
use crate::fleet::AircraftModel;
use crate::geometry::{Point, Polyline, distance};
use crate::ids::{CustomerId, DroneId, SectorId};
use crate::scenario::{Scenario, WorldSpec};
use crate::time::SimTime;
use serde::{Deserialize, Serialize};

/// Geometry and aircraft of an episode; never changes while it runs.
#[derive(Clone, Debug)]
pub struct World {
    /// The scenario's geometry.
    pub spec: WorldSpec,
    /// Aircraft types, indexed as in the scenario.
    pub aircraft: Vec<AircraftModel>,
    /// Length of one decision step, seconds.
    pub step_s: f64,
    /// Shortest paths around the no-fly zones (none when there are no zones).
    /// Built once per set of zones in a process and shared ([`crate::routing::ObstaclePaths::shared`]).
    pub paths: Option<std::sync::Arc<crate::routing::ObstaclePaths>>,
    /// The leg lengths around the zones found so far this episode ([`crate::leg_memo`]).
    legs: crate::leg_memo::LegMemo,
}

impl World {
    /// The world of `scenario`.
    pub fn new(scenario: &Scenario) -> World {
        World {
            spec: scenario.world.clone(),
            aircraft: scenario
                .aircraft
                .iter()
                .cloned()
                .map(AircraftModel::new)
                .collect(),
            step_s: scenario.horizon.step_s,
            paths: (!scenario.world.no_fly_zones.is_empty()).then(|| {
                let zones: Vec<_> = scenario
                    .world
                    .no_fly_zones
                    .iter()
                    .map(|z| z.zone.clone())
                    .collect();
                crate::routing::ObstaclePaths::shared(&zones)
            }),
            legs: crate::leg_memo::LegMemo::default(),
        }
    }

    /// What the episode's leg memo holds ([`crate::leg_memo`]; empty without zones).
    pub fn leg_memo_stats(&self) -> crate::leg_memo::MemoStats {
        self.legs.stats()
    }

    /// The warehouse position, metres.
    pub fn warehouse(&self) -> Point {
        self.spec.warehouse
    }

    /// Number of sectors.
    pub fn sector_count(&self) -> usize {
        self.spec.sectors.len()
    }

    /// The name of sector `s`.
    pub fn sector_name(&self, s: SectorId) -> &str {
        self.spec
            .sectors
            .get(s.index())
            .map_or("?", |x| x.name.as_str())
    }

    /// Flown length from `a` to `b`, metres: the straight line, or the shortest path around
    /// the no-fly zones. `f64::INFINITY` when no path exists (an endpoint inside a zone, or
    /// walled in): such a leg cannot be flown, so every energy estimate over it fails.
    pub fn leg_length_m(&self, a: &Point, b: &Point) -> f64 {
        self.reachable_leg_m(a, b).unwrap_or(f64::INFINITY)
    }

    /// Flown length from `a` to `b`, metres, or `None` when no path around the zones exists.
    pub fn reachable_leg_m(&self, a: &Point, b: &Point) -> Option<f64> {
        match &self.paths {
            Some(paths) => self.legs.length_m(paths, a, b),
            None => Some(distance(a, b)),
        }
    }

    /// Flown lengths between every pair of `points`, metres, as a symmetric cost matrix (the
    /// same lengths as [`Self::reachable_leg_m`], to rounding), or `None` when some pair has no
    /// path. Around zones this sees each point's waypoints once, about `O(n V² + n² V)` for
    /// `n` points and `V` zone corners instead of `n²` separate searches.
    pub fn leg_lengths_m(&self, points: &[Point]) -> Option<crate::routing::MatrixCosts> {
        match &self.paths {
            Some(paths) => self.legs.matrix(paths, points),
            None => Some(crate::routing::MatrixCosts::from_fn(
                points.len(),
                |i, j| distance(&points[i], &points[j]),
            )),
        }
    }

    /// The leg from `a` to `b` as it would be flown: its way around the zones and its length
    /// (the same length as [`Self::reachable_leg_m`]), or `None` when no path exists. The
    /// engine flies only legs this returns.
    pub fn leg(&self, a: &Point, b: &Point) -> Option<Leg> {
        match &self.paths {
            Some(paths) => paths.path(a, b).ok().map(|p| Leg {
                way: Polyline::through(&p.waypoints),
                length_m: p.length_m,
            }),
            None => Some(Leg {
                way: Polyline::straight(*a, *b),
                length_m: distance(a, b),
            }),
        }
    }

    /// How many straight pieces of `way` enter a no-fly zone, measured geometrically on what
    /// is flown, independently of any policy; 0 without zones.
    pub fn zone_entries(&self, way: &Polyline) -> u32 {
        let zones = &self.spec.no_fly_zones;
        if zones.is_empty() {
            return 0;
        }
        way.segments()
            .filter(|(a, b)| zones.iter().any(|z| z.zone.blocks_segment(a, b)))
            .count() as u32
    }
}

/// One leg as flown: the way and its length.
#[derive(Clone, Debug, PartialEq)]
pub struct Leg {
    /// Start, corners around the zones, end; metres.
    pub way: Polyline,
    /// Length of the way, metres (the path search's figure, used for time and energy).
    pub length_m: f64,
}

/// Where a customer's order stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CustomerStatus {
    /// Not yet ordered (arrives later); invisible to policies.
    Future,
    /// Ordered and waiting for a drone.
    Waiting,
    /// Delivered.
    Served {
        /// Who delivered.
        by: DroneId,
        /// When, microseconds.
        at: SimTime,
    },
}

/// A customer and its package.
#[derive(Clone, Debug)]
pub struct Customer {
    /// Handle.
    pub id: CustomerId,
    /// Delivery point, metres.
    pub position: Point,
    /// Sector, if the position lies in one.
    pub sector: Option<SectorId>,
    /// When the order appears.
    pub arrival: SimTime,
    /// Optional label from the scenario.
    pub label: Option<String>,
    /// Order status.
    pub status: CustomerStatus,
    /// The drone currently flying to it, if any (a claim, not a guarantee).
    pub claimed_by: Option<DroneId>,
}

impl Customer {
    /// Builds the customer `id` from its seed, with its sector looked up in `world`.
    pub fn new(id: CustomerId, seed: CustomerSeed, world: &WorldSpec) -> Customer {
        Customer {
            id,
            sector: world.sector_of(&seed.position).map(|s| SectorId(s as u32)),
            arrival: SimTime::ZERO + crate::time::SimDuration::from_secs_f64(seed.arrival_s),
            position: seed.position,
            label: seed.label,
            status: CustomerStatus::Future,
            claimed_by: None,
        }
    }

    /// Whether the order is visible and not yet delivered.
    pub fn is_waiting(&self) -> bool {
        self.status == CustomerStatus::Waiting
    }

    /// Whether the package was delivered.
    pub fn is_served(&self) -> bool {
        matches!(self.status, CustomerStatus::Served { .. })
    }
}
