//! A read-only view of the world at a decision point.

use crate::fleet::{Activity, AircraftModel, Drone};
use crate::geometry::Point;
use crate::ids::{CustomerId, DroneId, SectorId};
use crate::time::SimTime;
use crate::world::{Customer, CustomerStatus, World};

/// Counts kept per sector, updated as orders arrive, are claimed and are served.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct SectorCounts {
    /// Ordered and not yet delivered.
    pub waiting: u32,
    /// Waiting and not claimed by any drone.
    pub unclaimed: u32,
}

/// What a policy may see. Cheap to build; borrows the simulator's state.
pub struct Observation<'a> {
    pub(crate) now: SimTime,
    pub(crate) world: &'a World,
    pub(crate) drones: &'a [Drone],
    pub(crate) customers: &'a [Customer],
    pub(crate) by_sector: &'a [Vec<CustomerId>],
    pub(crate) counts: &'a [SectorCounts],
    pub(crate) unsectored: &'a [CustomerId],
}

/// One drone as seen at the observation time.
#[derive(Clone, Debug, PartialEq)]
pub struct DroneView {
    /// Handle.
    pub id: DroneId,
    /// Position, metres.
    pub position: Point,
    /// State of charge, joules.
    pub battery_j: f64,
    /// State of charge as a fraction of capacity.
    pub battery_fraction: f64,
    /// Packages on board.
    pub packages: u32,
    /// Sector of the current sortie.
    pub sector: Option<SectorId>,
    /// Customer being flown to or served.
    pub target: Option<CustomerId>,
    /// What it is doing.
    pub activity: Activity,
    /// Distance flown so far, metres.
    pub distance_m: f64,
}

/// One customer as seen at the observation time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CustomerView {
    /// Handle.
    pub id: CustomerId,
    /// Delivery point, metres.
    pub position: Point,
    /// Sector.
    pub sector: Option<SectorId>,
    /// Whether it was already delivered.
    pub served: bool,
    /// The drone flying to it, if any.
    pub claimed_by: Option<DroneId>,
}

impl<'a> Observation<'a> {
    /// Simulated time of the decision.
    pub fn now(&self) -> SimTime {
        self.now
    }

    /// The static world (geometry, aircraft, step length).
    pub fn world(&self) -> &'a World {
        self.world
    }

    /// Number of drones.
    pub fn drone_count(&self) -> usize {
        self.drones.len()
    }

    /// Number of sectors.
    pub fn sector_count(&self) -> usize {
        self.counts.len()
    }

    /// Drone `id` at the observation time.
    pub fn drone(&self, id: DroneId) -> Option<DroneView> {
        let d = self.drones.get(id.index())?;
        let capacity = self.world.aircraft[d.aircraft].capacity_j();
        let battery_j = d.battery_at(self.now);
        Some(DroneView {
            id: d.id,
            position: d.position_at(self.now),
            battery_j,
            battery_fraction: battery_j / capacity,
            packages: d.packages,
            sector: d.sector,
            target: d.target,
            activity: d.activity,
            distance_m: d.distance_at(self.now),
        })
    }

    /// Every drone, in id order.
    pub fn drones(&self) -> impl Iterator<Item = DroneView> + '_ {
        self.drones.iter().filter_map(|d| self.drone(d.id))
    }

    /// The aircraft model of drone `id`.
    pub fn aircraft(&self, id: DroneId) -> Option<&'a AircraftModel> {
        let d = self.drones.get(id.index())?;
        self.world.aircraft.get(d.aircraft)
    }

    /// Customer `id`, if it exists and its order is visible (arrived).
    pub fn customer(&self, id: CustomerId) -> Option<CustomerView> {
        let c = self.customers.get(id.index())?;
        if c.status == CustomerStatus::Future {
            return None;
        }
        Some(view(c))
    }

    /// Orders waiting for delivery in `sector` (arrived, not served), in arrival order.
    pub fn waiting_in_sector(&self, sector: SectorId) -> impl Iterator<Item = CustomerView> + '_ {
        self.by_sector
            .get(sector.index())
            .map_or(&[][..], |v| v.as_slice())
            .iter()
            .map(|&c| &self.customers[c.index()])
            .filter(|c| c.is_waiting())
            .map(view)
    }

    /// Orders of `sector` already delivered, in arrival order.
    pub fn served_in_sector(&self, sector: SectorId) -> impl Iterator<Item = CustomerView> + '_ {
        self.by_sector
            .get(sector.index())
            .map_or(&[][..], |v| v.as_slice())
            .iter()
            .map(|&c| &self.customers[c.index()])
            .filter(|c| c.is_served())
            .map(view)
    }

    /// Every waiting order in every sector (and those outside all sectors), sector by sector.
    pub fn waiting(&self) -> impl Iterator<Item = CustomerView> + '_ {
        self.by_sector
            .iter()
            .flatten()
            .chain(self.unsectored.iter())
            .map(|&c| &self.customers[c.index()])
            .filter(|c| c.is_waiting())
            .map(view)
    }

    /// Number of waiting orders in `sector`.
    pub fn waiting_count(&self, sector: SectorId) -> u32 {
        self.counts.get(sector.index()).map_or(0, |c| c.waiting)
    }

    /// Number of waiting orders in `sector` that no drone has claimed.
    pub fn unclaimed_count(&self, sector: SectorId) -> u32 {
        self.counts.get(sector.index()).map_or(0, |c| c.unclaimed)
    }

    /// Number of drones currently assigned to `sector` (on a sortie there).
    pub fn drones_assigned(&self, sector: SectorId) -> usize {
        self.drones
            .iter()
            .filter(|d| d.sector == Some(sector) && !d.activity.out_of_service())
            .count()
    }
}

fn view(c: &Customer) -> CustomerView {
    CustomerView {
        id: c.id,
        position: c.position,
        sector: c.sector,
        served: c.is_served(),
        claimed_by: c.claimed_by,
    }
}
